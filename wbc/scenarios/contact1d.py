"""The paper's 1-D contact example (Eqs. 26–29) in closed loop on the planar 4-DOF arm.

The paper's example: a contact on the *third* member and a contact space of dimension 1, so

    B = I₄[:, :3],  L = I₄[:, 3:],  V = [1, 0]ᵀ,  W = [0, 1]ᵀ            (Eqs. 26–29)

and the ``W a`` part of Eqs. 32–41 is not empty: the contact admittance fixes only the
``x`` velocity of the contact point, its ``y`` velocity ``a`` is free, and the solve spends
it (with the fourth joint, ``L q̇_r``) on the EE task.

Set-up (ours; the paper gives none for this example): the EE follows ``ṗ_o`` =
:data:`TASK_VELOCITY` from :data:`START_Q`; a subject's forearm (ISO/TS 15066's 2 kg and
40 N/mm, :data:`HAND_HOLD_STIFFNESS` behind it) stands where a point of member 3
(:data:`CONTACT_FRACTION` of the way up the member) arrives after :data:`REHEARSAL_TIME`.
The controller senses only the force's ``x`` component (``contact_axes=(0,)``). Three runs:

* ``contact_1d`` — the paper's example, ``V = [1, 0]ᵀ``;
* ``contact_2d`` — the same touch with a 2-D contact space (``W`` empty), the comparator:
  the whole contact-point velocity is the admittance's, and the EE task must give way;
* ``no_reaction`` — contacts ignored (Eq. 47).

What is checked on every tick the contact is active (:func:`contact_metrics`):

* the contact direction follows the admittance: ``Vᵀ J* q̇_cmd = ṗ_c`` and ``ṗ_c`` is the
  discrete Eq. 19 of the sensed force, recomputed here independently;
* the task continues in the contact's null space: the commanded EE error
  ``c = J q̇_cmd − ṗ_o`` (Eq. 35) is small with the 1-D contact, not with the 2-D one;
* the task error is orthogonal to what the contact leaves free (Eq. 39, ``Mᵀ c = 0``): in the
  null-space form of the constraint, ``Jᵀ c ⊥ ker(Vᵀ J*)``.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

import wbc
from wbc.controller.config import DEFAULT_PERIOD
from wbc.errors import UnsupportedRobotError
from wbc.robot import Robot
from wbc.scenarios.provenance import collects_runs, reaction_config
from wbc.scenarios.recorder import RecordingController, contact_claims
from wbc.scenarios.result import ScenarioResult, TableRow, progress_bar, write_summary
from wbc.scenarios.runner import LoopConfig, moving_start, run_loop
from wbc.simulation import Capsule, HuntCrossley, Obstacle, PlantConfig, RunLog, make_plant
from wbc.simulation.soft_contact import SoftContact

START_Q = np.array([0.3, 0.6, 0.6, 0.5])
TASK_VELOCITY = np.array([0.5, 0.0])
CONTACT_LINK = 3
CONTACT_FRACTION = 0.7
REHEARSAL_TIME = 0.1
DURATION = 0.4
#: The subject's forearm: ISO/TS 15066 Annex A's 2 kg and 40 N/mm (linear, exponent 1).
HAND_MASS = 2.0
HAND_STIFFNESS = 4.0e4
HAND_ALPHA = 0.4
HAND_RADIUS = 0.04
#: The subject holds the forearm in place (assumed: a braced arm, N/m and N·s/m).
HAND_HOLD_STIFFNESS = 2000.0
HAND_HOLD_DAMPING = 50.0
#: MuJoCo's surface: ``solref`` time constant picked so that ``d k`` times ~1.5 kg of
#: effective mass is ~40 N/mm (the run reports what it measured).
HAND_SOFT = SoftContact(solref=(0.0065, 1.0), solimp=(0.9, 0.95, 0.001, 0.5, 2.0))
CONTACT_MASS = 1.0
CONTACT_DAMPING = 100.0
#: (run name, contact axes, react).
RUNS = (("contact_1d", (0,), True), ("contact_2d", (0, 1), True), ("no_reaction", (0,), False))


def hand_obstacle(robot: Robot, plant: str = "pinocchio", method: str = "kkt") -> Obstacle:
    """Rehearse the free motion and put the forearm one reach ahead of the member-3 point."""
    controller = _controller(robot, (0,), False, method)
    qdot0 = _initial_velocity(robot, method)
    sim = make_plant(plant, robot, START_Q, qdot0, PlantConfig())
    for _ in range(int(round(REHEARSAL_TIME / DEFAULT_PERIOD))):
        sim.advance(
            controller.step(sim.q, sim.qdot, task_velocity=TASK_VELOCITY).qdot, DEFAULT_PERIOD
        )
    a = robot.equivalent_point(CONTACT_LINK - 1, q=sim.q)
    b = robot.equivalent_point(CONTACT_LINK, q=sim.q)
    point = a + CONTACT_FRACTION * (b - a)
    J, _ = robot.contact_jacobian(CONTACT_LINK, point=point, q=sim.q)
    velocity = np.zeros(3)
    velocity[:2] = J @ sim.qdot
    reach = PlantConfig().link_geometry(robot).radii[CONTACT_LINK - 1] + HAND_RADIUS
    centre = point + reach * velocity / np.linalg.norm(velocity)
    capsule = Capsule(centre - [0, 0, 0.15], centre + [0, 0, 0.15], HAND_RADIUS)
    return Obstacle(
        "forearm",
        capsule,
        HuntCrossley(HAND_STIFFNESS, 1.0, HAND_ALPHA),
        mass=HAND_MASS,
        hold_stiffness=HAND_HOLD_STIFFNESS,
        hold_damping=HAND_HOLD_DAMPING,
        soft=HAND_SOFT,
    )


def _controller(robot: Robot, axes: tuple[int, ...], react: bool, method: str):
    config = reaction_config(method, react, CONTACT_MASS, CONTACT_DAMPING, contact_axes=axes)
    # The paper's least squares exactly (the constant ε): Eq. 39's orthogonality is its
    # optimality condition, which the controller's default damping near singular
    # configurations (docs/safety_model.md) would shift by ε_eff Nᵀ q̇ (the 2-D contact's
    # task on the contact null space comes below σ₀ here).
    options = {**config.solver_options, "adaptive_damping": None}
    return wbc.UnifiedController(robot, replace(config, solver_options=options))


def _initial_velocity(robot: Robot, method: str) -> np.ndarray:
    return moving_start(_controller(robot, (0,), False, method), START_Q, TASK_VELOCITY)


def simulate(
    robot: Robot,
    obstacle: Obstacle,
    name: str,
    axes: tuple[int, ...],
    react: bool,
    method: str = "kkt",
    plant: str = "pinocchio",
    progress=None,
) -> tuple[RunLog, list[dict[str, Any]]]:
    """One run: the log and the controller's per-tick record."""
    sim = make_plant(
        plant, robot, START_Q, _initial_velocity(robot, method), PlantConfig(), [obstacle]
    )
    recorder = RecordingController(_controller(robot, axes, react, method))
    meta = {
        "robot": robot.name,
        "scenario": "contact1d",
        "run": name,
        "contact_axes": list(axes),
        "plant": plant,
        "obstacles": [obstacle.to_dict()],
        "task_velocity": TASK_VELOCITY.tolist(),
    }
    inputs = lambda t, p: {"mode": "cooperative", "task_velocity": TASK_VELOCITY}  # noqa: E731
    log = run_loop(robot, recorder, sim, LoopConfig(duration=DURATION), inputs, meta, progress)
    return log, recorder.ticks


def contact_metrics(robot: Robot, ticks: list[dict[str, Any]]) -> dict[str, float]:
    """:func:`wbc.scenarios.recorder.contact_claims` for member 3 and this run's admittance."""
    return contact_claims(robot, ticks, CONTACT_LINK, CONTACT_MASS, CONTACT_DAMPING)


def tracking_metrics(arrays: dict[str, np.ndarray]) -> dict[str, Any]:
    """Peak force and the EE's measured deviation from ``ṗ_o`` after the first touch."""
    peak = arrays["contact_force_peak"]
    touching = np.flatnonzero(peak > 0.0)
    if touching.size == 0:
        return {"peak_force": 0.0, "ee_error_max": math.nan, "ee_error_rms": math.nan}
    after = slice(int(touching[0]), None)
    error = np.linalg.norm(arrays["ee_vel"][after, :2] - TASK_VELOCITY, axis=1)
    return {
        "peak_force": float(peak.max()),
        "impact_time": float(arrays["t"][touching[0]]),
        "ee_error_max": float(error.max()),
        "ee_error_rms": float(np.sqrt(np.mean(error**2))),
        "contact_links": sorted({int(x) for x in arrays["contact_link"][after] if x}),
    }


@collects_runs
def reproduce(
    out_dir: Path,
    robot_name: str = "planar4",
    method: str = "kkt",
    quick: bool = False,
    progress: bool = True,
    plant: str = "pinocchio",
) -> ScenarioResult:
    """The three runs, their logs and the table (the paper's example has no numbers)."""
    if robot_name != "planar4":
        raise UnsupportedRobotError(
            "contact1d is the paper's planar 4-DOF example: use --robot planar4, "
            f"not {robot_name!r}"
        )
    robot = wbc.load_robot("planar4")
    obstacle = hand_obstacle(robot, plant, method)
    metrics: dict[str, dict[str, Any]] = {}
    files = []
    ticks = int(round(DURATION / DEFAULT_PERIOD)) * len(RUNS)
    with progress_bar(ticks, "contact1d", progress) as advance:
        for name, axes, react in RUNS:
            log, record = simulate(robot, obstacle, name, axes, react, method, plant, advance)
            files.append(log.save(out_dir / f"{name}.npz"))
            arrays = log.arrays()
            metrics[name] = tracking_metrics(arrays) | (
                contact_metrics(robot, record) if react else {}
            )
    files.append(
        write_summary(
            out_dir / "summary.json",
            {"plant": plant, "method": method, "forearm": obstacle.to_dict(), "runs": metrics},
        )
    )
    one, two, none = metrics["contact_1d"], metrics["contact_2d"], metrics["no_reaction"]
    where = f"{plant} · ISO forearm"
    table = (
        TableRow(
            f"[{where}] 1-D contact: max |Vᵀ J* q̇ − ṗ_c| (m/s)",
            "0 (Eq. 41 meets ṗ_c)",
            f"{one['admittance_residual']:.1e}",
        ),
        TableRow(
            f"[{where}] 1-D contact: max |ṗ_c − Eq. 19 of f_c| (m/s)",
            "0 (Eq. 19)",
            f"{one['admittance_model_error']:.1e}",
        ),
        TableRow(
            f"[{where}] 1-D contact: max free contact speed |a| = |Wᵀ J* q̇| (m/s)",
            "a ≠ 0 (Eq. 32)",
            f"{one['free_speed']:.3f}",
        ),
        TableRow(
            f"[{where}] commanded EE error max ‖J q̇ − ṗ_o‖, 1-D / 2-D contact (m/s)",
            "task continued (Section 4.2)",
            f"{one['task_error']:.1e} / {two['task_error']:.3f}",
        ),
        TableRow(
            f"[{where}] measured EE error after impact, max: 1-D / 2-D / none (m/s)",
            "—",
            f"{one['ee_error_max']:.3f} / {two['ee_error_max']:.3f} / {none['ee_error_max']:.3f}",
        ),
        TableRow(
            f"[{where}] task error ⊥ ker(Vᵀ J*): max relative ‖Nᵀ Jᵀ c‖, 2-D contact",
            "0 (Eq. 39)",
            f"{two['orthogonality']:.1e}",
        ),
        TableRow(
            f"[{where}] peak force: 1-D / 2-D / no reaction (N)",
            "—",
            f"{one['peak_force']:.1f} / {two['peak_force']:.1f} / {none['peak_force']:.1f}",
        ),
    )
    return ScenarioResult("contact1d", {"runs": metrics}, table, tuple(files))
