"""A Panda collision with a 3-D contact on a 6-D task, in both plants (not in the paper).

The paper's collision (Fig. 6) is planar: a 2-D contact on a 2-D task, where ``W a`` of
Eqs. 32–41 is empty. Here the Panda (7 joints) follows a full 6-D EE task — the EE sweeps
along ``+y`` at :data:`TASK_SPEED` with its orientation held — and its forearm (link 5,
the capsule fitted to its collision mesh) strikes a subject's forearm. The contact space is
3-D (``x, y, z``), so ``W`` keeps the three angular axes of the contact point free (Eq. 29)
and the solve (Eq. 41) spends them and the two wrist joints downstream (``L q̇_r``) on the
task.

The subject's forearm is predicted, not fitted: ISO/TS 15066 Annex A's 2 kg and 40 N/mm
(linear surface, Hunt–Crossley damping :data:`FOREARM_ALPHA`), held by the subject with
:data:`FOREARM_HOLD_STIFFNESS` (a braced arm; assumed). MuJoCo takes no force law: its
surface (:data:`FOREARM_SOFT`) starts soft at the surface (``solimp`` 0.001, so the first
touch carries no damping impulse) and the stiffness it gives is measured in the run and
printed (N/mm at the largest force). The forearm is placed once, from an obstacle-free
rehearsal in the Pinocchio plant, so both plants meet the same obstacle.

Runs: ``no_reaction`` (contacts ignored, Eq. 47) and ``reaction_1``/``reaction_2`` with the
paper's two contact admittances (:data:`wbc.scenarios.collision.REACTION_SETS`). Metrics
are :func:`wbc.scenarios.collision.run_metrics` (impact peak within its window, re-strike,
servo saturation) and :func:`wbc.scenarios.recorder.contact_claims`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

import wbc
from wbc.controller.config import DEFAULT_PERIOD
from wbc.robot import Robot
from wbc.scenarios.collision import REACTION_SETS, run_metrics
from wbc.scenarios.provenance import collects_runs, reaction_config
from wbc.scenarios.recorder import RecordingController, contact_claims
from wbc.scenarios.result import ScenarioResult, TableRow, progress_bar, write_summary
from wbc.scenarios.runner import LoopConfig, moving_start, run_loop
from wbc.simulation import (
    Capsule,
    HuntCrossley,
    Obstacle,
    Plant,
    PlantConfig,
    RunLog,
    make_plant,
)
from wbc.simulation.soft_contact import SoftContact

START_Q = np.array([-0.6, 0.4, 0.0, -1.6, 0.0, 2.0, 0.8])
TASK_SPEED = 0.4  # m/s along +y
TASK_VELOCITY = np.array([0.0, TASK_SPEED, 0.0, 0.0, 0.0, 0.0])
CONTACT_LINK = 5
#: The forearm stands where the middle of link 5's capsule is this long into the rehearsal.
REHEARSAL_TIME = 0.15
AFTER_IMPACT = 0.25
FOREARM_MASS = 2.0  # kg, ISO/TS 15066 Annex A
FOREARM_STIFFNESS = 4.0e4  # N/m = 40 N/mm, ISO/TS 15066 Annex A (forearm)
FOREARM_ALPHA = 0.4  # s/m
FOREARM_RADIUS = 0.04
FOREARM_HOLD_STIFFNESS = 2000.0  # N/m, assumed (a braced arm)
FOREARM_HOLD_DAMPING = 50.0  # N·s/m, assumed
FOREARM_SOFT = SoftContact(solref=(0.01, 1.0), solimp=(0.001, 0.95, 0.005, 0.5, 1.0))
PLANT_CONFIG = PlantConfig(link_shape="fitted")
FOREARM_LABEL = "ISO forearm (2 kg, 40 N/mm)"


def load_panda() -> Robot:
    """The Panda with its full 6-D EE task (position and orientation)."""
    return wbc.load_robot("panda", m=6)


def _controller(robot: Robot, react: bool, mass: float, damping: float, method: str, **extra):
    return wbc.UnifiedController(robot, reaction_config(method, react, mass, damping, **extra))


def initial_velocity(robot: Robot, method: str = "kkt") -> np.ndarray:
    """``q̇ = J^I ṗ_o`` at the start: the arm is already moving with the task."""
    return moving_start(_controller(robot, False, 1.0, 100.0, method), START_Q, TASK_VELOCITY)


def place_forearm(robot: Robot, method: str = "kkt") -> tuple[Obstacle, float]:
    """The forearm one ``link + forearm radius`` ahead of link 5's capsule middle, and the
    speed of that point (m/s), from an obstacle-free rehearsal (Pinocchio plant)."""
    plant = Plant(robot, START_Q, initial_velocity(robot, method), PLANT_CONFIG)
    controller = _controller(robot, False, 1.0, 100.0, method)
    for _ in range(int(round(REHEARSAL_TIME / DEFAULT_PERIOD))):
        cmd = controller.step(plant.q, plant.qdot, task_velocity=TASK_VELOCITY)
        plant.advance(cmd.qdot, DEFAULT_PERIOD)
    plant.ee_position()  # placements at the current q
    capsule = plant.geometry.capsules(plant.data)[CONTACT_LINK - 1]
    middle = 0.5 * (capsule.a + capsule.b)
    J, _ = robot.contact_jacobian(CONTACT_LINK, point=middle, q=plant.q)
    velocity = J[:3] @ plant.qdot
    speed = float(np.linalg.norm(velocity))
    centre = middle + (capsule.radius + FOREARM_RADIUS) * velocity / speed
    post = Capsule(centre - [0, 0, 0.15], centre + [0, 0, 0.15], FOREARM_RADIUS)
    obstacle = Obstacle(
        "forearm",
        post,
        HuntCrossley(FOREARM_STIFFNESS, 1.0, FOREARM_ALPHA),
        mass=FOREARM_MASS,
        hold_stiffness=FOREARM_HOLD_STIFFNESS,
        hold_damping=FOREARM_HOLD_DAMPING,
        soft=FOREARM_SOFT,
    )
    return obstacle, speed


def simulate(
    robot: Robot,
    obstacle: Obstacle,
    name: str,
    react: bool,
    mass: float = 1.0,
    damping: float = 100.0,
    method: str = "kkt",
    plant: str = "pinocchio",
    progress=None,
    duration: float = REHEARSAL_TIME + AFTER_IMPACT,
) -> tuple[RunLog, list[dict[str, Any]], Any]:
    """One run: its log, the controller's per-tick record and the plant (for its stats)."""
    sim = make_plant(
        plant, robot, START_Q, initial_velocity(robot, method), PLANT_CONFIG, [obstacle]
    )
    recorder = RecordingController(_controller(robot, react, mass, damping, method))
    meta = {
        "robot": robot.name,
        "m": robot.m,
        "scenario": "panda-collision",
        "run": name,
        "plant": plant,
        "forearm": FOREARM_LABEL,
        "obstacles": [obstacle.to_dict()],
        "task_velocity": TASK_VELOCITY.tolist(),
        "contact_link": CONTACT_LINK,
        "link_shape": PLANT_CONFIG.link_shape,
    }

    def inputs(t: float, p: Any) -> dict[str, Any]:
        return {"mode": "cooperative", "task_velocity": TASK_VELOCITY}

    log = run_loop(robot, recorder, sim, LoopConfig(duration=duration), inputs, meta, progress)
    return log, recorder.ticks, sim


def runs() -> list[tuple[str, bool, float, float]]:
    """``(name, react, M_c, C_c)`` of the three runs."""
    return [("no_reaction", False, 1.0, 100.0)] + [
        (f"reaction_{i}", True, m, c) for i, (m, c) in enumerate(REACTION_SETS, start=1)
    ]


def run_all(
    robot: Robot, obstacle: Obstacle, plant: str, method: str = "kkt", progress=None
) -> tuple[dict[str, dict[str, Any]], list[RunLog]]:
    """Every run's metrics (and logs) in one plant."""
    metrics: dict[str, dict[str, Any]] = {}
    logs = []
    for name, react, mass, damping in runs():
        log, ticks, sim = simulate(
            robot, obstacle, name, react, mass, damping, method, plant, progress
        )
        arrays = log.arrays()
        first = np.flatnonzero(arrays["contact_force_peak"] > 0.0)
        links = arrays["contact_link"][first] if first.size else np.zeros(0)
        entry: dict[str, Any] = run_metrics(arrays) | {
            "first_contact_link": int(links[links > 0][0]) if np.any(links > 0) else 0,
            "contact_links": sorted({int(x) for x in links if x}),
            "contact_mass": mass if react else None,
            "contact_damping": damping if react else None,
            "ee_error_max": float(np.abs(arrays["ee_vel"] - TASK_VELOCITY[:3]).max(axis=1).max()),
        }
        if react:
            entry |= contact_claims(robot, ticks, CONTACT_LINK, mass, damping)
            entry["contact_axes"] = sorted(
                {a for t in ticks for c in t["contacts"] for a in c.axes}
            )
        if plant == "mujoco":
            force, depth, _ = sim.peak_contact
            entry["mujoco_stiffness_n_per_mm"] = force / depth / 1e3 if depth > 0 else None
        metrics[name] = entry
        logs.append(log)
    return metrics, logs


@collects_runs
def reproduce(
    out_dir: Path,
    robot_name: str = "panda",
    method: str = "kkt",
    quick: bool = False,
    progress: bool = True,
    plant: str = "pinocchio",
) -> ScenarioResult:
    """The three runs in ``plant``: logs, summary and table. The robot is always the Panda
    (``--robot`` does not apply: this scenario is about its 6-D task)."""
    robot = load_panda()
    obstacle, speed = place_forearm(robot, method)
    ticks = int(round((REHEARSAL_TIME + AFTER_IMPACT) / DEFAULT_PERIOD)) * len(runs())
    with progress_bar(ticks, "panda-collision", progress) as advance:
        metrics, logs = run_all(robot, obstacle, plant, method, advance)
    files = [
        log.save(out_dir / f"{name}.npz") for log, (name, *_) in zip(logs, runs(), strict=True)
    ]
    summary = {
        "robot": "panda",
        "m": robot.m,
        "plant": plant,
        "forearm": FOREARM_LABEL,
        "obstacle": obstacle.to_dict(),
        "planned_impact_speed": speed,
        "runs": metrics,
    }
    files.append(write_summary(out_dir / "summary.json", summary))
    return ScenarioResult(
        "panda-collision", summary, tuple(table_rows(metrics, plant)), tuple(files)
    )


def table_rows(metrics: dict[str, dict[str, Any]], plant: str) -> list[TableRow]:
    """The printed rows, each naming the plant and the forearm."""
    where = f"{plant} · ISO forearm"
    nr = metrics["no_reaction"]
    rows = [
        TableRow(
            f"[{where}] Panda 6-D task, 3-D contact on link {CONTACT_LINK}: no reaction, peak (N)",
            "— (not in the paper)",
            f"{nr['peak_force']:.1f}",
        )
    ]
    for i, (m_c, c_c) in enumerate(REACTION_SETS, start=1):
        r = metrics[f"reaction_{i}"]
        rows.append(
            TableRow(
                f"[{where}] reaction {i} (M_c={m_c:g}, C_c={c_c:g}): peak (N) / vs none",
                "—",
                f"{r['peak_force']:.1f} / {100 * (r['peak_force'] / nr['peak_force'] - 1):+.0f} %",
                "< no reaction",
            )
        )
        rows.append(
            TableRow(
                f"[{where}] reaction {i}: max |Vᵀ J* q̇ − ṗ_c| (m/s) / contact ticks scaled "
                "into joint limits / servo-saturated ticks",
                "0 (Eq. 41) / — / —",
                f"{r['admittance_residual']:.1e} / {r['limited_ticks']} of {r['contact_ticks']}"
                f" / {r['servo_saturated_ticks']}",
            )
        )
        rows.append(
            TableRow(
                f"[{where}] reaction {i}: later force / re-strike limit (N)",
                "—",
                f"{r['restrike_force']:.1f} / {r['restrike_limit']:.1f}"
                f" ({'re-strike' if r['restrike'] else 'ok'})",
                "≤ min(50, max(first peak, 10))",
            )
        )
    if plant == "mujoco":
        rows.append(
            TableRow(
                f"[{where}] MuJoCo surface stiffness at the largest force (N/mm)",
                "—",
                f"{nr.get('mujoco_stiffness_n_per_mm') or float('nan'):.0f}",
                "≈ 40 (ISO/TS 15066's forearm)",
            )
        )
    return rows
