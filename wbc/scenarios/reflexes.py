"""Reaction strategies after a sensorless detection, side by side (``wbc reproduce reflexes``).

The paper's collision (Fig. 6: the link-2 tip meets a held forearm at 0.89 m/s) with contacts
sensed by the momentum observer (:mod:`wbc.estimation.sensed`, the shipped set-up). Once the
observer detects the contact, each run reacts differently (survey: Haddadin, De Luca,
Albu-Schäffer, T-RO 2017, Section VII; De Luca et al., IROS 2006):

* ``scheme`` — the paper's contact admittance at the estimated contact point (Eq. 19, reaction
  1's ``M_c = 2 kg``, ``C_c = 50 N·s/m``), the EE task kept at the lower priority (Eq. 41);
* ``stop`` — the arm holds still (``q̇_cmd = 0``) and stays stopped;
* ``zero_gravity`` — torque mode ``τ = g(q)``: the arm goes limp;
* ``reflex_torque`` — ``τ = g(q) + K_R r``: pushed away along the residual;
* ``admittance_reflex`` — a joint-space mass-damper driven by the residual,
  ``M_r q̈_r + D_r q̇_r = r``, in velocity control.

The policies and how each is commanded (the joint admittance reflex as a reference the drives
can follow, the resumed task ramped in) are in :mod:`wbc.scenarios.reflex_policy`.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from wbc.defaults import DEFAULT_PERIOD
from wbc.errors import InvalidInputError
from wbc.estimation.comparison import contact_episodes, observer_metrics
from wbc.estimation.sensed import ObserverSensing, SensingConfig
from wbc.robot import Robot
from wbc.scenarios import collision
from wbc.scenarios.provenance import collects_runs
from wbc.scenarios.reflex_policy import (
    JOINT_ADMITTANCE,
    REFLEX_TORQUE_GAIN,
    RESUME_HOLD,
    RESUME_RAMP,
    STRATEGIES,
    ReflexPolicy,
)
from wbc.scenarios.result import ScenarioResult, TableRow, progress_bar, write_summary
from wbc.scenarios.runner import LoopConfig, run_loop
from wbc.simulation import PlantConfig, make_plant

#: What the literature says each does (the table's "paper" column).
EXPECTED = {
    "scheme": "soft reaction, task kept",
    "stop": "clamped stays clamped",
    "zero_gravity": "floats away",
    "reflex_torque": "pushed away",
    "admittance_reflex": "yields along r",
}
#: Time after the impact every run lasts (s).
AFTER_IMPACT = 1.0


def simulate_strategy(
    robot: Robot,
    setup: collision.CollisionSetup,
    strategy: str,
    method: str = "kkt",
    plant: str = "pinocchio",
    after_impact: float = AFTER_IMPACT,
    progress=None,
):
    """One run: returns ``(log, policy or None)``."""
    if strategy not in STRATEGIES:
        raise InvalidInputError(f"unknown strategy {strategy!r}: choose from {STRATEGIES}")
    arm = collision.arm_of(robot)
    plant_config = PlantConfig(link_shape=arm.link_shape)
    sensing = ObserverSensing(robot, SensingConfig(), plant_config.link_geometry(robot))
    obstacle = collision.forearm_obstacle(setup, forearm="paper-fit")
    sim = make_plant(
        plant,
        robot,
        arm.start_q,
        collision.initial_velocity(robot, method),
        plant_config,
        obstacles=[obstacle],
    )
    m_c, c_c = collision.REACTION_SETS[0]
    policy = None
    if strategy == "scheme":
        controller = collision.collision_controller(robot, method, True, m_c, c_c)
    else:
        task = collision.collision_controller(robot, method, False)
        policy = ReflexPolicy(robot, strategy, sensing, task, plant_config.servo_gain)
        controller = policy
    meta = {
        "robot": robot.name,
        "scenario": "reflexes",
        "run": strategy,
        "method": method,
        "plant": plant,
        "sensing": "observer",
        "observer": sensing.config.describe(),
        "obstacles": [obstacle.to_dict()],
        "task_velocity": arm.task_velocity.tolist(),
    }
    loop = LoopConfig(duration=setup.impact_time + after_impact)
    log = run_loop(
        robot, controller, sim, loop, collision.task_inputs, meta, progress, sensing=sensing
    )
    return log, policy


def strategy_metrics(
    arrays: dict[str, np.ndarray], free_x: float, policy, axis: int = 0
) -> dict[str, float]:
    """Peak, clamping 0.5 s later, re-strikes, task progress and resume time of one run.

    Task progress is the EE's advance along world ``axis`` (the task's direction) against
    ``free_x``, where an obstacle-free run ends on that axis.
    """
    t, peak = arrays["t"], arrays["contact_force_peak"]
    force = np.linalg.norm(arrays["contact_force"], axis=1)
    episodes = contact_episodes(t, peak)
    onset = t[episodes[0][0]] if episodes else math.nan
    later = t >= onset + 0.5
    x0 = arrays["ee_pos"][0, axis]
    progress = (arrays["ee_pos"][-1, axis] - x0) / (free_x - x0)
    out = {
        "peak_force": float(peak.max()),
        "force_at_0_5s": float(force[later][0]) if later.any() else math.nan,
        "restrikes": len(episodes) - 1,
        "restrike_peak": max((float(peak[a : b + 1].max()) for a, b in episodes[1:]), default=0.0),
        "task_progress": float(progress),
        "impact_time": float(onset),
        # Detections that start while nothing touches the arm (the shipped set-up's).
        "false_detections": observer_metrics(arrays)["false_detections"],
    }
    if policy is None:
        out["resume_after"] = 0.0  # the EE task never stops (kept in the null space)
    else:
        out["resume_after"] = (
            float(policy.resumed_at - onset) if math.isfinite(policy.resumed_at) else math.nan
        )
        out["detected_after"] = float(policy.detected_at - onset)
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
    """The five strategies on the collision, their logs, a plot, the table and summary."""
    robot = collision.load_arm(robot_name)  # the collision set-ups: planar4 or the Panda
    arm = collision.arm_of(robot)
    axis = int(np.argmax(np.abs(arm.task_velocity)))  # the task's direction
    setup = collision.collision_setup(robot, method, plant)
    after = 0.6 if quick else AFTER_IMPACT
    free = make_plant(
        plant,
        robot,
        arm.start_q,
        collision.initial_velocity(robot, method),
        PlantConfig(link_shape=arm.link_shape),
    )
    task = collision.collision_controller(robot, method, False)
    for _ in range(int(round((setup.impact_time + after) / DEFAULT_PERIOD))):
        free.advance(
            task.step(free.q, free.qdot, task_velocity=arm.task_velocity).qdot, DEFAULT_PERIOD
        )
    free_x = float(free.ee_position()[axis])
    ticks = int(round((setup.impact_time + after) / DEFAULT_PERIOD)) * len(STRATEGIES)
    metrics, files, logs = {}, [], []
    with progress_bar(ticks, "reflexes", progress) as advance:
        for strategy in STRATEGIES:
            log, policy = simulate_strategy(robot, setup, strategy, method, plant, after, advance)
            files.append(log.save(out_dir / f"{strategy}.npz"))
            arrays = log.arrays()
            logs.append((strategy, arrays))
            metrics[strategy] = strategy_metrics(arrays, free_x, policy, axis)
    files.append(_plot(logs, out_dir / "reflexes_force.png", robot_name))
    summary = {
        "robot": robot_name,
        "method": method,
        "plant": plant,
        "sensing": "observer",
        "strategies": metrics,
        "resume_hold": RESUME_HOLD,
        "resume_ramp": RESUME_RAMP,
        "reflex_torque_gain": REFLEX_TORQUE_GAIN,
        "joint_admittance": JOINT_ADMITTANCE,
    }
    files.append(write_summary(out_dir / "summary.json", summary))
    table = []
    for strategy in STRATEGIES:
        m = metrics[strategy]
        resume = (
            "kept"
            if strategy == "scheme"
            else ("never" if not math.isfinite(m["resume_after"]) else f"{m['resume_after']:.2f} s")
        )
        table.append(
            TableRow(
                f"{strategy}: peak / 0.5 s later / re-strikes (largest) / task progress / "
                "resumes / false detections",
                EXPECTED[strategy],
                f"{m['peak_force']:.1f} N / {m['force_at_0_5s']:.1f} N / {m['restrikes']} "
                f"({m['restrike_peak']:.1f} N) / {100 * m['task_progress']:.0f} % / {resume} / "
                f"{m['false_detections']}",
            )
        )
    return ScenarioResult("reflexes", summary, tuple(table), tuple(files))


def _plot(logs, path: Path, robot_name: str = "planar4") -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4))
    for name, arrays in logs:
        ax.plot(arrays["t"], arrays["contact_force_peak"], label=name)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("contact force (N)")
    ax.set_title(f"Reaction strategies after sensorless detection ({robot_name}, observer sensing)")
    ax.legend()
    ax.grid(alpha=0.3)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
