"""The paper's Fig. 7: peak impact force at 0.89 m/s over a grid of contact admittances.

Same setup as :mod:`wbc.scenarios.collision` (same forearm, same calibrated stiffness, same
impact), with the reaction on and ``(M_c, C_c)`` swept. Each run lasts until
:data:`AFTER_IMPACT` after the impact, which contains the peak (it comes 30–60 ms after).

What it must show (Section 6.3): lower ``M_c`` and higher ``C_c`` lower the peak, until the
robot's dynamic limits stop the trend. Here those limits are the plant's URDF torque limits:
a stiff contact admittance (small ``M_c / C_c``) asks for a deceleration the servo cannot
deliver, the joints saturate (``tau_saturated`` in the logs, counted per run in the summary)
and the peak stops falling.

Beside the grid the table prints the 1-D ideal bound ``v √(k μ)`` of the forearm (the peak of
an undamped spring between the forearm and the arm's effective mass, no controller): a
peak near it means the reaction did nothing yet when the peak came.

Saturation is flagged per cell two ways. *Before the peak* (``*`` in the heat map): a joint
reached its torque limit at or before the peak's tick, so the peak may be the servo's, not
the admittance's. *After the peak only* (``+``): the peak was reached with the servo
following the command, and the saturation came later (on both plants mostly when the touch
went quiet and its contact zone cut the EE task in one tick, docs/collision.md); a peak
depends only on what came before it, so these cells still test the paper's trend. The
monotonicity the paper claims is checked on the cells without saturation before the peak
(:func:`monotonicity_violations`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import wbc
from wbc.controller.config import DEFAULT_PERIOD
from wbc.scenarios import collision, plots
from wbc.scenarios.collision_report import prefix
from wbc.scenarios.forearm import DEFAULT_FOREARM, Forearm, forearm_named
from wbc.scenarios.provenance import collects_runs
from wbc.scenarios.result import ScenarioResult, TableRow, progress_bar, write_summary

CONTACT_MASSES = (0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0)
CONTACT_DAMPINGS = (10.0, 25.0, 50.0, 100.0, 200.0, 400.0, 800.0)
QUICK_MASSES = (0.25, 2.0, 16.0)
QUICK_DAMPINGS = (10.0, 100.0, 800.0)
AFTER_IMPACT = 0.12
#: Two peaks differing by less than this (N) count as equal in the monotonicity check.
MONOTONE_TOLERANCE = 0.5


def sweep(
    robot: wbc.Robot,
    masses: tuple[float, ...],
    dampings: tuple[float, ...],
    method: str = "kkt",
    out_dir: Path | None = None,
    progress: bool = True,
    plant: str = "pinocchio",
    forearm: str | Forearm = DEFAULT_FOREARM,
) -> dict[str, np.ndarray]:
    """Peak force (N) and saturated ticks over the ``masses × dampings`` grid.

    Returns arrays ``peak``, ``saturated_ticks`` (whole run) and ``peak_saturated_ticks``
    (up to the peak, :func:`wbc.scenarios.collision_metrics.run_metrics`) of shape
    ``(len(masses), len(dampings))`` and ``ideal_peak`` (the 1-D bound, N; ``nan`` for a
    non-linear surface); with ``out_dir`` each run's log is saved as ``M{m}_C{c}.npz``.
    """
    chosen = forearm_named(forearm)
    setup = collision.collision_setup(robot, method, plant)
    peak = np.zeros((len(masses), len(dampings)))
    saturated = np.zeros_like(peak, dtype=int)
    before_peak = np.zeros_like(peak, dtype=int)
    ticks = int(round((setup.impact_time + AFTER_IMPACT) / DEFAULT_PERIOD)) * peak.size
    with progress_bar(ticks, "sweep", progress) as advance:
        for i, m_c in enumerate(masses):
            for j, c_c in enumerate(dampings):
                log = collision.simulate_run(
                    robot,
                    setup,
                    f"M{m_c:g}_C{c_c:g}",
                    True,
                    m_c,
                    c_c,
                    method=method,
                    after_impact=AFTER_IMPACT,
                    progress=advance,
                    plant_kind=plant,
                    forearm=chosen,
                )
                log.meta["scenario"] = "sweep"
                if out_dir is not None:
                    log.save(out_dir / f"M{m_c:g}_C{c_c:g}.npz")
                metrics = collision.run_metrics(log.arrays())
                peak[i, j] = metrics["peak_force"]
                saturated[i, j] = metrics["servo_saturated_ticks"]
                before_peak[i, j] = metrics["peak_saturated_ticks"]
    return {
        "peak": peak,
        "saturated_ticks": saturated,
        "peak_saturated_ticks": before_peak,
        "ideal_peak": np.array(collision.ideal_peak(setup, chosen)),
    }


def monotonicity_violations(
    peak: np.ndarray, saturated: np.ndarray, tolerance: float = MONOTONE_TOLERANCE
) -> list[str]:
    """Neighbouring cells outside saturation where the paper's trend breaks.

    The paper's claim: a lower ``M_c`` (row index) and a higher ``C_c`` (column index) give
    a lower peak. Each pair of neighbours (along ``M_c`` and along ``C_c``) with neither
    cell saturated must follow it to ``tolerance``; returns the pairs that do not.
    ``saturated``: the ticks that count (the sweep passes those up to each cell's peak).
    """
    out = []
    free = saturated == 0
    for i in range(peak.shape[0]):
        for j in range(peak.shape[1]):
            if i + 1 < peak.shape[0] and free[i, j] and free[i + 1, j]:
                if peak[i + 1, j] < peak[i, j] - tolerance:
                    out.append(f"M_c row {i}->{i + 1} at C_c column {j}")
            if j + 1 < peak.shape[1] and free[i, j] and free[i, j + 1]:
                if peak[i, j + 1] > peak[i, j] + tolerance:
                    out.append(f"C_c column {j}->{j + 1} at M_c row {i}")
    return out


@collects_runs
def reproduce(
    out_dir: Path,
    robot_name: str = "planar4",
    method: str = "kkt",
    quick: bool = False,
    progress: bool = True,
    plant: str = "pinocchio",
    forearm: str = DEFAULT_FOREARM,
) -> ScenarioResult:
    """Fig. 7 over the grid (3 × 3 with ``quick``): logs, heat map + line plot, summary."""
    robot = collision.load_arm(robot_name)  # the collision set-ups: planar4 or the Panda
    masses = QUICK_MASSES if quick else CONTACT_MASSES
    dampings = QUICK_DAMPINGS if quick else CONTACT_DAMPINGS
    chosen = forearm_named(forearm)
    grid = sweep(robot, masses, dampings, method, out_dir, progress, plant, chosen)
    bound = float(grid["ideal_peak"])
    files = list(sorted(out_dir.glob("M*_C*.npz")))
    files.append(
        plots.sweep_figure(
            masses,
            dampings,
            grid["peak"],
            grid["peak_saturated_ticks"],
            collision.PAIN_THRESHOLD,
            out_dir / "fig7_sweep.png",
            ideal_peak=bound,
            forearm_label=chosen.label,
            later_saturated_ticks=grid["saturated_ticks"],
        )
    )
    peak, sat, whole = grid["peak"], grid["peak_saturated_ticks"], grid["saturated_ticks"]
    summary = {
        "robot": robot_name,
        "method": method,
        "plant": plant,
        "contact_masses": list(masses),
        "contact_dampings": list(dampings),
        "peak_force": peak.tolist(),
        "servo_saturated_ticks": whole.tolist(),
        "peak_saturated_ticks": sat.tolist(),
        "pain_threshold": collision.PAIN_THRESHOLD,
        "forearm": chosen.describe(),
        "ideal_peak": bound,
        "monotonicity_violations": monotonicity_violations(peak, sat),
    }
    files.append(write_summary(out_dir / "summary.json", summary))
    floor = float(peak.min())
    p = prefix(robot, plant, chosen)
    free_cells = [
        f"{masses[i]:g}/{dampings[j]:g}"
        for i in range(len(masses))
        for j in range(len(dampings))
        if sat[i, j] == 0
    ]
    later_only = int(((sat == 0) & (whole > 0)).sum())
    violations = summary["monotonicity_violations"]
    table = (
        TableRow(
            f"{p}1-D ideal bound v·√(kμ), no controller (N)",
            "—",
            f"{bound:.1f}" if np.isfinite(bound) else "— (non-linear surface)",
        ),
        TableRow(
            f"{p}heaviest, least damped corner: peak (N)",
            "—",
            f"{peak[-1, 0]:.1f}{_flag(sat[-1, 0])} (M_c={masses[-1]:g}, C_c={dampings[0]:g})",
            "highest on the grid",
        ),
        TableRow(
            f"{p}lightest, most damped corner: peak (N)",
            "—",
            f"{peak[0, -1]:.1f}{_flag(sat[0, -1])} (M_c={masses[0]:g}, C_c={dampings[-1]:g})",
        ),
        TableRow(
            f"{p}lowest peak on the grid (N)",
            "stops dropping (the robot's dynamic capabilities)",
            f"{floor:.1f}",
        ),
        TableRow(
            f"{p}cells with a joint at its torque limit before the peak; the others (M_c/C_c)",
            "—",
            f"{int((sat > 0).sum())} of {sat.size}; " + (", ".join(free_cells) or "none"),
        ),
        TableRow(
            f"{p}cells saturated only after the peak; saturated anywhere in the run",
            "—",
            f"{later_only}; {int((whole > 0).sum())} of {whole.size}",
        ),
        TableRow(
            f"{p}neighbours against the trend, outside saturation before the peak",
            "lower M_c and higher C_c give a lower peak",
            f"{len(violations)}" + (f" ({'; '.join(violations)})" if violations else ""),
            "0",
        ),
    )
    return ScenarioResult("sweep", summary, table, tuple(files))


def _flag(saturated_ticks: int) -> str:
    return " (servo saturated before the peak)" if saturated_ticks > 0 else ""
