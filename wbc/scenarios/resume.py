"""Time-free resume (the paper's Section 3): the arm is held mid-motion, then released.

The autonomous motion of :mod:`wbc.scenarios.autonomous` is run twice on the plant: by the
variable-stiffness controller and by a time-indexed trajectory tracker
(:class:`~wbc.scenarios.tracker.TrajectoryTracker`). From :data:`HOLD_START` to
:data:`HOLD_END` a hand grips the EE: a stiff spring-damper (:data:`HOLD_STIFFNESS`,
:data:`HOLD_DAMPING`) to where the EE was when gripped. Neither controller is told (no force
sensing), as with an unexpected block.

What it must show: the variable-stiffness law generates its motion from the actual state, so
while held its command stays at ≤ ``v_max`` (the hold force stays at the servo's steady
push) and on release it resumes at ≤ ``v_max``; the tracker's reference runs on, its error
and the hold force build up, and on release it lurches far above ``v_max``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from wbc.controller.config import DEFAULT_PERIOD
from wbc.scenarios import autonomous, plots
from wbc.scenarios.result import ScenarioResult, TableRow, progress_bar, write_summary
from wbc.scenarios.runner import LoopConfig, run_loop
from wbc.scenarios.tracker import TrajectoryTracker
from wbc.simulation import RunLog, make_plant

HOLD_START = 0.8
HOLD_END = 1.8
HOLD_STIFFNESS = 2.0e4  # N/m: a firm grip
HOLD_DAMPING = 300.0  # N·s/m


class Hold:
    """EE force of a hand gripping during ``[start, end)``: ``k (p_grip − p) − b ṗ``."""

    def __init__(self, start: float, end: float, stiffness: float, damping: float) -> None:
        self.start, self.end = start, end
        self.stiffness, self.damping = stiffness, damping
        self.grip: np.ndarray | None = None

    def __call__(self, t: float, p: np.ndarray, v: np.ndarray) -> np.ndarray:
        if not self.start <= t < self.end:
            return np.zeros(3)
        if self.grip is None:
            self.grip = p.copy()
        return self.stiffness * (self.grip - p) - self.damping * v


def simulate(
    robot,
    which: str,
    duration: float,
    method: str = "kkt",
    progress=None,
    plant_kind: str = "pinocchio",
) -> tuple[RunLog, np.ndarray]:
    """``which`` = ``"variable_stiffness"`` or ``"tracker"``; returns (log, goal)."""
    q0, offset = autonomous.STARTS[robot.name]
    start = robot.ee_pose(q0)
    goal = start + offset
    plant = make_plant(
        plant_kind, robot, q0, ee_force=Hold(HOLD_START, HOLD_END, HOLD_STIFFNESS, HOLD_DAMPING)
    )
    if which == "variable_stiffness":
        policy = autonomous.controller(robot, method)
    elif which == "tracker":
        policy = TrajectoryTracker(robot, start, goal, autonomous.V_MAX)
    else:
        raise ValueError(f"unknown resume run {which!r}")
    meta = {
        "robot": robot.name,
        "scenario": "resume",
        "run": which,
        "method": method,
        "target": goal.tolist(),
        "v_max": autonomous.V_MAX,
        "obstacles": [],
        "plant": plant_kind,
        "hold": {
            "start": HOLD_START,
            "end": HOLD_END,
            "stiffness": HOLD_STIFFNESS,
            "damping": HOLD_DAMPING,
        },
    }
    loop = LoopConfig(duration=duration, sense_ee_force=False)
    log = run_loop(
        robot,
        policy,
        plant,
        loop,
        lambda t, p: {"mode": "autonomous", "target": goal},
        meta,
        progress,
    )
    return log, goal


def resume_metrics(arrays: dict[str, np.ndarray], m: int) -> dict[str, float]:
    """Hold force early/late in the hold, and speed after the release."""
    t = arrays["t"]
    force = np.linalg.norm(arrays["ee_force"], axis=1)
    speed = np.linalg.norm(arrays["ee_vel"][:, :m], axis=1)
    early = (t > HOLD_START + 0.1) & (t < HOLD_START + 0.2)
    late = (t > HOLD_END - 0.1) & (t < HOLD_END)
    after = (t >= HOLD_END) & (t < HOLD_END + 0.5)
    return {
        "hold_force_early": float(force[early].mean()),
        "hold_force_late": float(force[late].mean()),
        "hold_force_max": float(force[(t >= HOLD_START) & (t < HOLD_END)].max()),
        "peak_speed_after_release": float(speed[after].max()),
        "servo_saturated_ticks": int(np.sum(arrays["tau_saturated"].any(axis=1))),
    }


def reproduce(
    out_dir: Path,
    robot_name: str = "planar4",
    method: str = "kkt",
    quick: bool = False,
    progress: bool = True,
    plant: str = "pinocchio",
) -> ScenarioResult:
    """Both runs, their logs, the force/speed plot and the summary."""
    robot = autonomous.load(robot_name)
    duration = 3.0 if quick else 4.0
    logs, metrics, files = {}, {}, []
    with progress_bar(2 * int(duration / DEFAULT_PERIOD), "resume", progress) as advance:
        for which in ("variable_stiffness", "tracker"):
            log, _ = simulate(robot, which, duration, method, advance, plant_kind=plant)
            files.append(log.save(out_dir / f"{which}.npz"))
            logs[which] = log.arrays()
            metrics[which] = resume_metrics(logs[which], robot.m if robot.m <= 3 else 3)
    files.append(
        plots.resume_figure(logs, HOLD_START, HOLD_END, autonomous.V_MAX, out_dir / "resume.png")
    )
    summary = {
        "robot": robot_name,
        "method": method,
        "plant": plant,
        "v_max": autonomous.V_MAX,
        "hold": [HOLD_START, HOLD_END],
        "runs": metrics,
    }
    files.append(write_summary(out_dir / "summary.json", summary))
    vs, tr = metrics["variable_stiffness"], metrics["tracker"]
    v_max = autonomous.V_MAX
    table = (
        TableRow(
            "held: force early → late (N), variable stiffness",
            "no build-up",
            f"{vs['hold_force_early']:.1f} → {vs['hold_force_late']:.1f}",
        ),
        TableRow(
            "held: force early → late (N), tracker",
            "growing force",
            f"{tr['hold_force_early']:.1f} → {tr['hold_force_late']:.1f}",
        ),
        TableRow(
            "released: peak speed / v_max, variable stiffness",
            "smooth resume (≤ 1)",
            f"{vs['peak_speed_after_release'] / v_max:.2f}",
        ),
        TableRow(
            "released: peak speed / v_max, tracker",
            "brutal motion",
            f"{tr['peak_speed_after_release'] / v_max:.2f}",
        ),
    )
    return ScenarioResult("resume", summary, table, tuple(files))
