"""Time-free resume (the paper's Section 3): the arm is held mid-motion, then released.

The autonomous motion of :mod:`wbc.scenarios.autonomous` is run twice on the plant: by the
variable-stiffness controller and by a time-indexed trajectory tracker
(:class:`~wbc.scenarios.tracker.TrajectoryTracker`). From :data:`HOLD_START` to
:data:`HOLD_END` a hand grips the EE: a stiff spring-damper (:data:`HOLD_STIFFNESS`,
:data:`HOLD_DAMPING`) to where the EE was when gripped. Neither controller is told (no force
sensing), as with an unexpected block.

What it must show: the variable-stiffness law generates its motion from the actual state
(the velocity state is reseeded from the measured EE velocity, ``resume_gap``), so while held
its command stays near the measured (zero) speed, the hold force stays at the servo's steady
push, and on release it accelerates from rest with the law's own dynamics: its peak
acceleration after the release is bounded by the same motion's own peak without any hold
(the ``free`` run), its jerk (the grip letting go is itself a force step on the arm) far
below the kept state's. The ``kept_state`` run is the same controller
with ``resume_gap=None`` (the state kept while held, as before): it jumps to the kept
command on release. The tracker's reference runs on, its error and the hold force build up,
and on release it lurches far above ``v_max``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import wbc
from wbc.controller.config import DEFAULT_PERIOD
from wbc.controller.config import RESUME_GAP as CONTROLLER_RESUME_GAP
from wbc.errors import InvalidInputError
from wbc.scenarios import autonomous, plots
from wbc.scenarios.provenance import collects_runs, scenario_config
from wbc.scenarios.result import ScenarioResult, TableRow, progress_bar, write_summary
from wbc.scenarios.runner import LoopConfig, run_loop
from wbc.scenarios.tracker import TrajectoryTracker
from wbc.simulation import RunLog, make_plant

HOLD_START = 0.8
HOLD_END = 1.8
HOLD_STIFFNESS = 2.0e4  # N/m: a firm grip
HOLD_DAMPING = 300.0  # N·s/m
RUNS = ("variable_stiffness", "kept_state", "tracker", "free")
#: ``resume_gap`` of the reseeded runs (m/s per axis): the controller's default.
RESUME_GAP = CONTROLLER_RESUME_GAP
#: After the release, the peak acceleration may exceed the same motion's own peak without a
#: hold by this factor at most (the project's bound; the paper says "resume smoothly").
SMOOTH_FACTOR = 1.5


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
    """``which`` is one of :data:`RUNS`; returns (log, goal)."""
    q0, offset = autonomous.STARTS[robot.name]
    start = robot.ee_pose(q0)
    goal = start + offset
    held = which != "free"
    hold = Hold(HOLD_START, HOLD_END, HOLD_STIFFNESS, HOLD_DAMPING) if held else None
    plant = make_plant(plant_kind, robot, q0, ee_force=hold)
    if which in ("variable_stiffness", "free", "kept_state"):
        gap = None if which == "kept_state" else RESUME_GAP
        policy = wbc.UnifiedController(
            robot,
            scenario_config(
                period=DEFAULT_PERIOD, method=method, v_max=autonomous.V_MAX, resume_gap=gap
            ),
        )
    elif which == "tracker":
        policy = TrajectoryTracker(robot, start, goal, autonomous.V_MAX)
    else:
        raise InvalidInputError(f"unknown resume run {which!r}")
    meta = {
        "robot": robot.name,
        "scenario": "resume",
        "run": which,
        "method": method,
        "target": goal.tolist(),
        "v_max": autonomous.V_MAX,
        "obstacles": [],
        "plant": plant_kind,
        "hold": None
        if not held
        else {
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


def acceleration_and_jerk(arrays: dict[str, np.ndarray], m: int) -> tuple[np.ndarray, np.ndarray]:
    """``|a|`` and ``|j|`` per tick from the plant's measured EE velocity (finite differences)."""
    dt = float(arrays["t"][1] - arrays["t"][0])
    v = arrays["ee_vel"][:, :m]
    a = np.diff(v, axis=0, prepend=v[:1]) / dt
    j = np.diff(a, axis=0, prepend=a[:1]) / dt
    return np.linalg.norm(a, axis=1), np.linalg.norm(j, axis=1)


def resume_metrics(arrays: dict[str, np.ndarray], m: int) -> dict[str, float]:
    """Hold force early/late in the hold; speed, acceleration and jerk after the release
    and over the whole run (the ``free`` run, with no hold, gives the motion's own peaks)."""
    t = arrays["t"]
    force = np.linalg.norm(arrays["ee_force"], axis=1)
    speed = np.linalg.norm(arrays["ee_vel"][:, :m], axis=1)
    command = np.linalg.norm(arrays["ee_vel_cmd"][:, :m], axis=1)
    accel, jerk = acceleration_and_jerk(arrays, m)
    early = (t > HOLD_START + 0.1) & (t < HOLD_START + 0.2)
    late = (t > HOLD_END - 0.1) & (t < HOLD_END)
    after = (t >= HOLD_END) & (t < HOLD_END + 0.5)
    return {
        "hold_force_early": float(force[early].mean()),
        "hold_force_late": float(force[late].mean()),
        "hold_force_max": float(force[(t >= HOLD_START) & (t < HOLD_END)].max()),
        "command_speed_late_in_hold": float(command[late].mean()),
        "peak_speed_after_release": float(speed[after].max()),
        "peak_acceleration_after_release": float(accel[after].max()),
        "peak_jerk_after_release": float(jerk[after].max()),
        "peak_acceleration": float(accel.max()),
        "peak_jerk": float(jerk.max()),
        "servo_saturated_ticks": int(np.sum(arrays["tau_saturated"].any(axis=1))),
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
    """Both runs, their logs, the force/speed plot and the summary."""
    robot = autonomous.load(robot_name)
    duration = 3.0 if quick else 4.0
    logs, metrics, files = {}, {}, []
    with progress_bar(len(RUNS) * int(duration / DEFAULT_PERIOD), "resume", progress) as advance:
        for which in RUNS:
            log, _ = simulate(robot, which, duration, method, advance, plant_kind=plant)
            files.append(log.save(out_dir / f"{which}.npz"))
            logs[which] = log.arrays()
            metrics[which] = resume_metrics(logs[which], robot.m if robot.m <= 3 else 3)
    files.append(
        plots.resume_figure(
            {k: logs[k] for k in ("variable_stiffness", "kept_state", "tracker")},
            HOLD_START,
            HOLD_END,
            autonomous.V_MAX,
            out_dir / "resume.png",
        )
    )
    summary = {
        "robot": robot_name,
        "method": method,
        "plant": plant,
        "v_max": autonomous.V_MAX,
        "hold": [HOLD_START, HOLD_END],
        "smooth_factor": SMOOTH_FACTOR,
        "runs": metrics,
    }
    files.append(write_summary(out_dir / "summary.json", summary))
    return ScenarioResult("resume", summary, table(metrics, robot_name, plant), tuple(files))


def table(
    metrics: dict[str, dict[str, float]], robot_name: str, plant: str
) -> tuple[TableRow, ...]:
    vs, kept, tr, free = (metrics[k] for k in RUNS)
    v_max = autonomous.V_MAX
    setup = (
        f"{robot_name}, {plant} plant, EE gripped {HOLD_START:g}–{HOLD_END:g} s "
        f"({HOLD_STIFFNESS:g} N/m, {HOLD_DAMPING:g} N·s/m), force not sensed"
    )
    a_bound = SMOOTH_FACTOR * free["peak_acceleration"]

    def smooth(r: dict) -> str:
        return (
            f"{r['peak_acceleration_after_release']:.2f} m/s², "
            f"{r['peak_jerk_after_release']:.0f} m/s³"
        )

    return (
        TableRow(
            "held: force early → late (N), variable stiffness",
            "—",
            f"{vs['hold_force_early']:.1f} → {vs['hold_force_late']:.1f} (kept state: "
            f"{kept['hold_force_early']:.1f} → {kept['hold_force_late']:.1f})",
            "late < 0.2 × kept's; growth < 0.25 × kept's",
            setup,
        ),
        TableRow(
            "held: commanded EE speed late in the hold (m/s), reseeded / kept state",
            '"using its actual position and velocity as initial condition"',
            f"{vs['command_speed_late_in_hold']:.3f} / {kept['command_speed_late_in_hold']:.3f}",
            "reseeded (resume_gap=0.005) < 0.1 × kept",
            setup,
        ),
        TableRow(
            "held: force early → late (N), tracker",
            '"a growing force"',
            f"{tr['hold_force_early']:.1f} → {tr['hold_force_late']:.1f}",
            "late > 1.3 × early",
            setup,
        ),
        TableRow(
            "released: peak acceleration, jerk; reseeded",
            '"resume smoothly the movement"',
            smooth(vs),
            f"acceleration ≤ {SMOOTH_FACTOR:g} × the free run's peak ({a_bound:.2f} m/s²); "
            "jerk < 0.1 × the kept state's",
            setup,
        ),
        TableRow(
            "released: peak acceleration, jerk; kept state (resume_gap=None)",
            "—",
            smooth(kept),
            "",
            setup,
        ),
        TableRow(
            "the same motion without a hold: peak acceleration, jerk",
            "—",
            f"{free['peak_acceleration']:.2f} m/s², {free['peak_jerk']:.0f} m/s³",
            "",
            f"{robot_name}, {plant} plant, no hold",
        ),
        TableRow(
            "released: peak speed / v_max, reseeded / tracker",
            'tracker: "a brutal motion when the contact would be released"',
            f"{vs['peak_speed_after_release'] / v_max:.2f} / "
            f"{tr['peak_speed_after_release'] / v_max:.2f}",
            "tracker > 3",
            setup,
        ),
    )
