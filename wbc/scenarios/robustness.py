"""Are the collision claims robust? Sensing noise, control period, plant integration step.

The paper's collision (Fig. 6, :mod:`wbc.scenarios.collision`: its placement, its metrics)
rerun three ways, with each forearm of :data:`FOREARMS` (the predicted one, the collision's
default, and the one fitted to the paper's 67.78 N; every printed row names its forearm):

1. **Sensing noise.** The force sensor adds :data:`NOISE_STD` N of white noise per axis
   before its 200 Hz low-pass. With the default levels (the sensor reports a link above
   0.5 N, a contact starts above 1 N) the reaction engages on noise before the impact.
   :func:`sensing_floor` sets both levels above the noise instead (docs/contact_cases.md):
   ``floor = z σ_f`` with ``σ_f = σ √((1 − a)/(1 + a))`` the noise left per axis after the
   low-pass (``a = exp(−2π f_c T_s)``) and ``z`` = :data:`FLOOR_SIGMAS` (a 3-axis reading's
   norm exceeds ``6 σ_f`` with probability ≈ 8·10⁻⁸ per link and tick). False reactions —
   contact onsets while the plant's true force on every link was zero — are counted.
2. **Control period** ``T_s`` ∈ :data:`PERIODS`: the impact peaks of the three runs.
3. **Plant integration step** halved (:data:`PLANT_DT` → half): the peaks must move by less
   than :data:`CONVERGENCE_TOLERANCE` (relative), else the simulation, not the controller,
   is what the numbers show.

One run is :func:`wbc.scenarios.robustness_run.simulate`; the printed rows are
:mod:`wbc.scenarios.robustness_report`'s (both importable from here).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from wbc.controller.config import DEFAULT_PERIOD, ContactReleaseConfig
from wbc.errors import InvalidInputError, UnsupportedRobotError
from wbc.scenarios import collision
from wbc.scenarios.forearm import DEFAULT_FOREARM, PAPER_FIT
from wbc.scenarios.provenance import collects_runs
from wbc.scenarios.result import ScenarioResult, write_summary
from wbc.scenarios.robustness_report import forearm_label, study_rows, table_rows
from wbc.scenarios.robustness_run import AFTER_IMPACT, PLANT_DT, runs, simulate
from wbc.simulation import SensorConfig

NOISE_STD = 0.5  # N per axis, before the sensor's low-pass
NOISE_CUTOFF = 200.0  # Hz, the sensor's low-pass
FLOOR_SIGMAS = 6.0
PERIODS = (DEFAULT_PERIOD, 2 * DEFAULT_PERIOD, 4 * DEFAULT_PERIOD)
#: Largest relative change of an impact peak when the plant step is halved.
CONVERGENCE_TOLERANCE = 0.01
#: The forearms of these runs: the predicted one (ISO/TS 15066, the collision scenario's
#: default, docs/collision.md) and the one fitted to the paper's 67.78 N (the paper's own
#: numbers), each study run on both.
FOREARMS = (DEFAULT_FOREARM, PAPER_FIT.name)
NOISE_SEEDS = (0, 1, 2)

__all__ = [
    "AFTER_IMPACT",
    "CONVERGENCE_TOLERANCE",
    "FLOOR_SIGMAS",
    "FOREARMS",
    "NOISE_CUTOFF",
    "NOISE_SEEDS",
    "NOISE_STD",
    "PERIODS",
    "PLANT_DT",
    "convergence",
    "filtered_noise_std",
    "forearm_label",
    "noise_study",
    "period_sweep",
    "reproduce",
    "runs",
    "sensing_floor",
    "simulate",
    "study_rows",
    "table_rows",
]


def filtered_noise_std(noise_std: float, cutoff_hz: float, period: float) -> float:
    """Per-axis standard deviation of white noise after the sensor's first-order low-pass."""
    a = math.exp(-2.0 * math.pi * cutoff_hz * period)
    return noise_std * math.sqrt((1.0 - a) / (1.0 + a))


def sensing_floor(
    noise_std: float,
    cutoff_hz: float = NOISE_CUTOFF,
    period: float = DEFAULT_PERIOD,
    sigmas: float = FLOOR_SIGMAS,
    minimum: float = ContactReleaseConfig().force_threshold,
) -> float:
    """The force level (N) under which a reading is noise: ``max(minimum, z σ_f)``."""
    if noise_std < 0.0 or sigmas <= 0.0:
        raise InvalidInputError("noise_std must be ≥ 0 and sigmas > 0")
    return max(minimum, sigmas * filtered_noise_std(noise_std, cutoff_hz, period))


def noise_study(
    robot, setup, plant, method, seeds=NOISE_SEEDS, forearm: str = DEFAULT_FOREARM
) -> dict[str, Any]:
    """Reaction 1 under sensing noise: default levels against the sensing floor, per seed."""
    floor = sensing_floor(NOISE_STD)
    out: dict[str, Any] = {"floor_level": floor, "noise_std": NOISE_STD, "seeds": list(seeds)}
    (_, _, mass, damping) = runs()[1]
    out["ideal"] = simulate(
        robot, setup, True, mass, damping, plant=plant, method=method, forearm=forearm
    )
    for label, level in (("default", None), ("floor", floor)):
        rows = []
        for seed in seeds:
            sensor = SensorConfig(
                kind="filtered",
                noise_std=NOISE_STD,
                cutoff_hz=NOISE_CUTOFF,
                threshold=SensorConfig().threshold if level is None else level,
                seed=seed,
            )
            rows.append(
                simulate(
                    robot,
                    setup,
                    True,
                    mass,
                    damping,
                    sensor=sensor,
                    floor=level,
                    plant=plant,
                    method=method,
                    forearm=forearm,
                )
            )
        out[label] = {
            "false_reactions": [r["false_reactions"] for r in rows],
            "false_reactions_before_impact": [r["false_reactions_before_impact"] for r in rows],
            "peak_force": [r["peak_force"] for r in rows],
        }
    return out


def period_sweep(
    robot, setup, plant, method, periods=PERIODS, forearm: str = DEFAULT_FOREARM
) -> dict[str, dict[str, float]]:
    """Impact peaks of the three runs at each control period."""
    out = {}
    for period in periods:
        out[f"{period * 1e3:g} ms"] = {
            name: simulate(
                robot,
                setup,
                react,
                m,
                c,
                period=period,
                plant=plant,
                method=method,
                forearm=forearm,
            )["peak_force"]
            for name, react, m, c in runs()
        }
    return out


def convergence(
    robot, setup, plant, method, dt=PLANT_DT, forearm: str = DEFAULT_FOREARM
) -> dict[str, dict[str, float]]:
    """Impact peaks with the plant step ``dt`` and ``dt / 2``, and their relative change."""
    out = {}
    kinds = {"plant": plant, "method": method, "forearm": forearm}
    for name, react, m, c in runs():
        coarse = simulate(robot, setup, react, m, c, plant_dt=dt, **kinds)
        fine = simulate(robot, setup, react, m, c, plant_dt=dt / 2, **kinds)
        a, b = coarse["peak_force"], fine["peak_force"]
        out[name] = {"dt": a, "dt_half": b, "relative_change": abs(a - b) / max(abs(b), 1e-9)}
    return out


@collects_runs
def reproduce(
    out_dir: Path,
    robot_name: str = "planar4",
    method: str = "kkt",
    quick: bool = False,
    progress: bool = True,
    plant: str = "pinocchio",
) -> ScenarioResult:
    """The three studies on the paper's collision, per forearm; ``quick`` uses one noise seed.

    ``progress`` is accepted for the common signature; the studies print no bar.
    """
    if robot_name != "planar4":
        raise UnsupportedRobotError(
            "robustness reruns the paper's planar collision: use --robot planar4, "
            f"not {robot_name!r}"
        )
    robot = collision.load_arm("planar4")
    setup = collision.collision_setup(robot, method, plant)
    seeds = NOISE_SEEDS[:1] if quick else NOISE_SEEDS
    studies = {
        forearm: {
            "forearm": forearm_label(forearm),
            "noise": noise_study(robot, setup, plant, method, seeds, forearm),
            "period_sweep": period_sweep(robot, setup, plant, method, forearm=forearm),
            "convergence": convergence(robot, setup, plant, method, forearm=forearm),
        }
        for forearm in FOREARMS
    }
    summary = {
        "plant": plant,
        "method": method,
        "forearms": studies,
        "convergence_tolerance": CONVERGENCE_TOLERANCE,
    }
    files = (write_summary(out_dir / "summary.json", summary),)
    return ScenarioResult("robustness", summary, tuple(table_rows(summary)), files)
