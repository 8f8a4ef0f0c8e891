"""ISO/TS 15066 power and force limiting: the same collision, unlimited and limited.

The arm drives its EE in a straight line to a goal at the task's full speed
(:data:`TASK_SPEED`, prescribed every tick as ``ṗ_o``, slowing down over the last
:data:`SLOW_DISTANCE` only). A person's forearm stands in the path of a link: the
*predicted ISO forearm* of ISO/TS 15066:2016 Annex A (Tables A.2/A.3: 2 kg effective mass,
40 N/mm effective spring constant, 320 N transient and 160 N quasi-static limits), modelled
as a free 2 kg capsule with a linear undamped spring surface, held only by a weak
spring-damper (the person yields). It is placed from an obstacle-free rehearsal of the
unlimited run, one link-plus-forearm radius ahead of the contact link's far end at the tick
where the impact force the two-mass model predicts there is largest (head-on).

Two runs, both with the contact reaction on (default contact admittance):

* ``unlimited``: the controller as configured elsewhere: the first force peak is over before
  the reaction can act and exceeds the forearm's transient limit;
* ``limited``: ``ControllerConfig.power_force_limiting`` with the forearm region on every
  link (direction toward the person unknown: every direction is limited). The task is
  slowed wherever a point would hit too hard; the peak stays under 320 N and the EE still
  reaches its goal.

With a closed form (``kkt``, ``paper``) the limit scales the task: the joint path is the
same in both runs (only scaled in time), so the same link meets the same forearm at the same
place. With a QP method the limit is held by inequality rows, which hold back only the
offending motion and so change the joint path: the forearm placed on the unlimited path is
then missed. Each run then meets its own forearm, placed the same way from a rehearsal of
that run (:func:`~wbc.scenarios.iso15066_setup.place_forearm` with ``limited=True``, over
every link's far end but the EE's, since the rows may make another link lead): the unlimited run's
hardest hit against the limited run's hardest hit. The obstacle-free
rehearsals' arrival times give the slowdown by the limit alone.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

import wbc
from wbc.errors import InvalidInputError
from wbc.scenarios.iso15066_report import QUASI_STATIC_AFTER, SETTLED_WINDOW, run_metrics, table
from wbc.scenarios.iso15066_setup import (
    ARRIVAL_TOLERANCE,
    DURATION,
    FOREARM,
    FOREARM_HOLD_DAMPING,
    FOREARM_HOLD_STIFFNESS,
    FOREARM_RADIUS,
    MUJOCO_SKIN_DAMPING,
    MUJOCO_SKIN_MASS,
    PERIOD,
    PLANT_KINDS,
    REGION,
    SETUPS,
    SLOW_DISTANCE,
    Iso15066Setup,
    controller,
    forearm_obstacle,
    load,
    mujoco_surface,
    pfl_config,
    place_forearm,
    rehearse,
    start_velocity,
    task_velocity,
    uses_rows,
)
from wbc.scenarios.provenance import collects_runs
from wbc.scenarios.result import ScenarioResult, progress_bar, write_summary
from wbc.scenarios.runner import LoopConfig, run_loop
from wbc.simulation import REQUIRED_KEYS, RunLog, SimulatedPlant, make_plant

__all__ = [
    "ARRIVAL_TOLERANCE",
    "DURATION",
    "FOREARM",
    "FOREARM_HOLD_DAMPING",
    "FOREARM_HOLD_STIFFNESS",
    "FOREARM_RADIUS",
    "MUJOCO_SKIN_DAMPING",
    "MUJOCO_SKIN_MASS",
    "PERIOD",
    "PLANT_KINDS",
    "QUASI_STATIC_AFTER",
    "REGION",
    "SETTLED_WINDOW",
    "SETUPS",
    "SLOW_DISTANCE",
    "Iso15066Setup",
    "controller",
    "forearm_obstacle",
    "load",
    "mujoco_surface",
    "pfl_config",
    "place_forearm",
    "rehearse",
    "reproduce",
    "run_metrics",
    "save",
    "simulate_run",
    "table",
    "task_velocity",
    "uses_rows",
]


class _Recorder:
    """Passes ``step`` through and keeps each tick's power-and-force-limiting report."""

    def __init__(self, ctrl: wbc.UnifiedController) -> None:
        self.ctrl, self.scale, self.reaction_over, self.fallback = ctrl, [], [], []
        self.qp_missed: list[bool] = []
        self.method: list[str] = []

    def step(self, *args, **kwargs):
        cmd = self.ctrl.step(*args, **kwargs)
        report = cmd.power_force_limit
        self.scale.append(1.0 if report is None else report.scale)
        self.reaction_over.append(False if report is None else report.reaction_over_limit)
        self.fallback.append(cmd.solve.fallback)
        self.qp_missed.append(cmd.solve.qp_missed)
        self.method.append(cmd.solve.method)
        return cmd


def simulate_run(
    setup: Iso15066Setup,
    limited: bool,
    method: str = "kkt",
    progress: Callable[[int], None] | None = None,
    plant_kind: str = "pinocchio",
) -> dict[str, np.ndarray]:
    """One run; the log's arrays (the usual keys plus ``pfl_scale``, ``pfl_reaction_over``,
    ``solver_fallback``, ``qp_missed`` and ``solver_method``: per tick, the method whose
    answer was commanded, and whether the QP backend missed a speed-row QP that the exact
    active set then answered, :mod:`wbc.solvers.speed_level`)."""
    robot = setup.robot
    q0 = SETUPS[robot.name][2]
    obstacle = forearm_obstacle(setup)
    plant = make_plant(
        plant_kind,
        robot,
        q0,
        start_velocity(robot, q0, setup.goal, setup.task_speed, method, limited),
        obstacles=[obstacle],
    )
    recorder = _Recorder(controller(robot, limited, method))
    name = "limited" if limited else "unlimited"
    meta = {
        "robot": robot.name,
        "plant": plant_kind,
        "scenario": "iso15066",
        "run": name,
        "method": method,
        "power_force_limiting": limited,
        "region": REGION,
        "task_speed": setup.task_speed,
        "goal": setup.goal.tolist(),
        "contact_link": setup.contact_link,
        "obstacles": [obstacle.to_dict()],
        "transient_limit": FOREARM.transient_force,
        "quasi_static_limit": FOREARM.quasi_static_force,
        "predicted_peak_unlimited": setup.predicted_peak,
        "predicted_peak": setup.predicted_peak,
        "placed_from": "limited" if setup.limited else "unlimited",
        "impact_time_planned": setup.impact_time,
    }

    def inputs(_t: float, p: SimulatedPlant) -> dict:
        return {
            "mode": "autonomous",
            "target": setup.goal,
            "task_velocity": task_velocity(robot, p.q, setup.goal, setup.task_speed),
        }

    log: RunLog = run_loop(
        robot, recorder, plant, LoopConfig(period=PERIOD, duration=DURATION), inputs, meta, progress
    )
    arrays = log.arrays()
    arrays["pfl_scale"] = np.array(recorder.scale)
    arrays["pfl_reaction_over"] = np.array(recorder.reaction_over)
    arrays["solver_fallback"] = np.array(recorder.fallback)
    arrays["qp_missed"] = np.array(recorder.qp_missed)
    arrays["solver_method"] = np.array(recorder.method)
    peak = getattr(plant, "peak_contact", None)  # MuJoCo: (‖F‖, penetration, t) at the peak
    if peak is not None and peak[1] > 0.0:
        arrays["mujoco_peak_stiffness"] = np.array(peak[0] / peak[1])
    return arrays


def save(arrays: dict[str, np.ndarray], path: Path) -> Path:
    """Write a run's arrays to ``path`` (``.npz``); ``ValueError`` if a required key is missing."""
    missing = [k for k in REQUIRED_KEYS if k not in arrays]
    if missing:
        raise InvalidInputError(f"run log lacks required keys {missing}")
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, **arrays)
    return path


@collects_runs
def reproduce(
    out_dir: Path,
    robot_name: str = "planar4",
    method: str = "kkt",
    quick: bool = False,
    progress: bool = True,
    plant: str = "pinocchio",
) -> ScenarioResult:
    """Both runs on ``plant``; logs under ``out_dir/<robot>-<plant>/``.

    The forearm is placed from a rehearsal on the Pinocchio plant (the two plants follow the
    same joint trajectory until a contact): the unlimited run's for both runs when the limit
    scales the task, each run's own when it is held by QP rows (module docstring).
    """
    del quick  # the runs are as short as the limited arrival allows
    if plant not in PLANT_KINDS:
        raise InvalidInputError(f"unknown plant {plant!r}; choose from {list(PLANT_KINDS)}")
    robot = load(robot_name)
    rows = uses_rows(method)
    setup = place_forearm(robot, method)
    if rows:
        own = place_forearm(robot, method, limited=True, every_link=True)
        setups, limited_arrival = {False: setup, True: own}, own.free_arrival
    else:
        setups = {False: setup, True: setup}
        limited_arrival = rehearse(robot, method, limited=True).arrival
    folder = Path(out_dir) / f"{robot_name}-{plant}"
    files, metrics = [], {}
    ticks = 2 * int(round(DURATION / PERIOD))
    with progress_bar(ticks, "iso15066", progress) as advance:
        for limited in (False, True):
            name = "limited" if limited else "unlimited"
            arrays = simulate_run(setups[limited], limited, method, advance, plant)
            files.append(save(arrays, folder / f"{name}.npz"))
            metrics[name] = run_metrics(arrays, setup.goal, robot.kind == "planar")
            metrics[name]["predicted_peak"] = setups[limited].predicted_peak
            metrics[name]["contact_link"] = setups[limited].contact_link
            if "mujoco_peak_stiffness" in arrays:
                metrics[name]["contact_stiffness_at_peak"] = float(arrays["mujoco_peak_stiffness"])
    summary = {
        "robot": robot_name,
        "plant": plant,
        "method": method,
        "route": "rows" if rows else "scaled",
        "placement": "own" if rows else "unlimited",
        "region": REGION,
        "transient_limit": FOREARM.transient_force,
        "quasi_static_limit": FOREARM.quasi_static_force,
        "forearm_stiffness": FOREARM.stiffness,
        "forearm_mass": FOREARM.human_mass,
        "task_speed": setup.task_speed,
        "contact_link": setup.contact_link,
        "rehearsal": {
            "impact_speed": setup.impact_speed,
            "effective_mass": setup.effective_mass,
            "predicted_peak": setup.predicted_peak,
        },
        "free_arrival": {"unlimited": setup.free_arrival, "limited": limited_arrival},
        "runs": metrics,
    }
    files.append(write_summary(folder / "summary.json", summary))
    return ScenarioResult("iso15066", summary, table(summary), tuple(files))
