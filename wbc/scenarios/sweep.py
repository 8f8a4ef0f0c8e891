"""The paper's Fig. 7: peak impact force at 0.89 m/s over a grid of contact admittances.

Same setup as :mod:`wbc.scenarios.collision` (same forearm, same calibrated stiffness, same
impact), with the reaction on and ``(M_c, C_c)`` swept. Each run lasts until
:data:`AFTER_IMPACT` after the impact, which contains the peak (it comes 30–60 ms after).

What it must show (Section 6.3): lower ``M_c`` and higher ``C_c`` lower the peak, until the
robot's dynamic limits stop the trend. Here those limits are the plant's URDF torque limits:
a stiff contact admittance (small ``M_c / C_c``) asks for a deceleration the servo cannot
deliver, the joints saturate (``tau_saturated`` in the logs, counted per run in the summary)
and the peak stops falling.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import wbc
from wbc.controller.config import DEFAULT_PERIOD
from wbc.scenarios import collision, plots
from wbc.scenarios.result import ScenarioResult, TableRow, progress_bar, write_summary

CONTACT_MASSES = (0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0)
CONTACT_DAMPINGS = (10.0, 25.0, 50.0, 100.0, 200.0, 400.0, 800.0)
QUICK_MASSES = (0.25, 2.0, 16.0)
QUICK_DAMPINGS = (10.0, 100.0, 800.0)
AFTER_IMPACT = 0.12


def sweep(
    robot: wbc.Robot,
    masses: tuple[float, ...],
    dampings: tuple[float, ...],
    method: str = "kkt",
    out_dir: Path | None = None,
    progress: bool = True,
    plant: str = "pinocchio",
) -> dict[str, np.ndarray]:
    """Peak force (N) and saturated ticks over the ``masses × dampings`` grid.

    Returns arrays ``peak`` and ``saturated_ticks`` of shape ``(len(masses), len(dampings))``;
    with ``out_dir`` each run's log is saved as ``M{m}_C{c}.npz``.
    """
    setup = collision.collision_setup(robot, method, plant)
    peak = np.zeros((len(masses), len(dampings)))
    saturated = np.zeros_like(peak, dtype=int)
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
                )
                log.meta["scenario"] = "sweep"
                if out_dir is not None:
                    log.save(out_dir / f"M{m_c:g}_C{c_c:g}.npz")
                metrics = collision.run_metrics(log.arrays())
                peak[i, j] = metrics["peak_force"]
                saturated[i, j] = metrics["servo_saturated_ticks"]
    return {"peak": peak, "saturated_ticks": saturated}


def reproduce(
    out_dir: Path,
    robot_name: str = "planar4",
    method: str = "kkt",
    quick: bool = False,
    progress: bool = True,
    plant: str = "pinocchio",
) -> ScenarioResult:
    """Fig. 7 over the grid (3 × 3 with ``quick``): logs, heat map + line plot, summary."""
    robot = collision.load_arm(robot_name)  # the collision set-ups: planar4 or the Panda
    masses = QUICK_MASSES if quick else CONTACT_MASSES
    dampings = QUICK_DAMPINGS if quick else CONTACT_DAMPINGS
    grid = sweep(robot, masses, dampings, method, out_dir, progress, plant)
    files = list(sorted(out_dir.glob("M*_C*.npz")))
    files.append(
        plots.sweep_figure(
            masses,
            dampings,
            grid["peak"],
            grid["saturated_ticks"],
            collision.PAIN_THRESHOLD,
            out_dir / "fig7_sweep.png",
        )
    )
    peak, sat = grid["peak"], grid["saturated_ticks"]
    summary = {
        "robot": robot_name,
        "method": method,
        "plant": plant,
        "contact_masses": list(masses),
        "contact_dampings": list(dampings),
        "peak_force": peak.tolist(),
        "servo_saturated_ticks": sat.tolist(),
        "pain_threshold": collision.PAIN_THRESHOLD,
    }
    files.append(write_summary(out_dir / "summary.json", summary))
    floor = float(peak.min())
    table = (
        TableRow(
            "heaviest, least damped corner: peak (N)",
            "highest",
            f"{peak[-1, 0]:.1f} (M_c={masses[-1]:g}, C_c={dampings[0]:g})",
        ),
        TableRow(
            "lightest, most damped corner: peak (N)",
            "lowest",
            f"{peak[0, -1]:.1f} (M_c={masses[0]:g}, C_c={dampings[-1]:g})",
        ),
        TableRow("lowest peak on the grid (N)", "flattens (robot limits)", f"{floor:.1f}"),
        TableRow(
            "runs with torque saturation",
            "beyond the limit",
            f"{int((sat > 0).sum())} of {sat.size}",
        ),
    )
    return ScenarioResult("sweep", summary, table, tuple(files))
