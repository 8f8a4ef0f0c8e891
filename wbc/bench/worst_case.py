"""Worst-case tick time on adversarial, infeasible ticks (``wbc bench --worst-case``).

A p99 over a smooth trajectory says nothing about the tick that blocks: here every robot gets
ticks built to be expensive. Per robot and method, from the benchmark's home configuration:

* a push of ~1e5 N on the benchmark's contact link, turning a little every tick: its contact
  admittance asks for ~100 m/s, jointly infeasible with the URDF velocity limits, so a QP
  method runs until it proves infeasibility, hits its iteration limit or its time budget;
* every fourth tick the contact is released and another starts (a new structure: cold start);
* the EE is pulled at the same time (cooperative mode).

Reported: the worst, the 99th percentile and the median of the whole tick (``step``), and how
many ticks fell back, on every backend (``ControllerConfig.backend``: the compiled one too where
the core is built, :func:`wbc.bench.controller.tick_backends`), with the machine's load average
before and after the run. Wall-clock times on a shared machine include preemption: the worst case
is an upper bound of what the code needs, not a measure of the code alone.
"""

from __future__ import annotations

import platform
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from time import perf_counter

import numpy as np

from wbc.bench.controller import tick_backends
from wbc.bench.trajectories import CONTACT_LINK, HOME
from wbc.controller.config import ContactSafetyConfig, ControllerConfig
from wbc.controller.contact import Contact
from wbc.controller.controller import UnifiedController
from wbc.robot import Robot
from wbc.robot_loading import load_robot
from wbc.solvers.qp import DEFAULT_TIME_BUDGET

METHODS = ("kkt", "paper", "osqp", "proxsuite")


@dataclass(frozen=True)
class WorstCase:
    robot: str
    n: int
    method: str
    ticks: int
    worst: float  # s
    p99: float
    median: float
    fallbacks: int
    backend: str = "python"

    @property
    def label(self) -> str:
        """The method, with ``", compiled"`` on the compiled backend."""
        return self.method if self.backend == "python" else f"{self.method}, {self.backend}"


def home(robot: Robot) -> np.ndarray:
    """The benchmark's home configuration (mid-range for joints it does not name)."""
    lo = np.where(np.isfinite(robot.position_lower), robot.position_lower, -1.0)
    hi = np.where(np.isfinite(robot.position_upper), robot.position_upper, 1.0)
    q = 0.5 * (lo + hi)
    for name, value in HOME.get(robot.name, {}).items():
        q[robot.model.joints[robot.model.getJointId(name)].idx_q] = value
    return q


def adversarial_ticks(robot: Robot, ticks: int) -> list[tuple[np.ndarray, list[Contact]]]:
    """EE force and contacts of each tick (a pure function of the robot and ``ticks``)."""
    link = CONTACT_LINK.get(robot.name, max(1, robot.nv // 2))
    other = 1 + robot.nv // 3
    out = []
    for k in range(ticks):
        angle = 0.05 * k
        push = 1e5 * np.array([np.cos(angle), np.sin(angle), 0.3])
        force = np.zeros(robot.m)
        force[:2] = 20.0 * np.array([np.sin(0.1 * k), np.cos(0.1 * k)])
        where = other if k % 8 >= 4 else link  # a new contact (structure) every 4 ticks
        out.append((force, [Contact(where, push)]))
    return out


def measure(robot: Robot, method: str, ticks: int = 40, backend: str = "python") -> WorstCase:
    # The pushes are beyond the sensor-plausibility limit on purpose: trust them here.
    safety = ContactSafetyConfig(force_limit=1e9)
    config = ControllerConfig(method=method, contact_safety=safety, backend=backend)
    controller = UnifiedController(robot, config)
    q, qdot = home(robot), np.zeros(robot.nv)
    times, fallbacks = [], 0
    for force, contacts in adversarial_ticks(robot, ticks):
        start = perf_counter()
        command = controller.step(q, qdot, ee_force=force, contacts=contacts)
        times.append(perf_counter() - start)
        fallbacks += int(command.solve.fallback)
    t = np.array(times)
    return WorstCase(
        robot.name,
        robot.nv,
        method,
        ticks,
        float(t.max()),
        float(np.percentile(t, 99)),
        float(np.median(t)),
        fallbacks,
        controller.backend,
    )


def run(
    robots: Sequence[str],
    methods: Sequence[str] = METHODS,
    ticks: int = 40,
    progress: Callable[[str], None] | None = None,
) -> list[WorstCase]:
    rows = []
    for name in robots:
        robot = load_robot(name)
        for backend in tick_backends():
            for method in methods:
                rows.append(measure(robot, method, ticks, backend))
                if progress is not None:
                    label = rows[-1].label
                    progress(f"worst case {name} {label}: {1e3 * rows[-1].worst:.2f} ms")
    return rows


def markdown(rows: Sequence[WorstCase], load: tuple[float, float] | None = None) -> str:
    """The table; ``load``: the 1-min load average before and after the run."""
    loaded = (
        "" if load is None else f" 1-min load average {load[0]:.2f} before, {load[1]:.2f} after."
    )
    lines = [
        "## Worst-case tick on adversarial infeasible ticks",
        "",
        f"Machine: {platform.machine()} {platform.system()}, {_cores()} cores.{loaded} "
        f"QP time budget {1e3 * DEFAULT_TIME_BUDGET:g} ms (the default). "
        f"{rows[0].ticks if rows else 0} ticks per row: a ~1e5 N push (infeasible with the "
        "velocity limits), a new contact every 4 ticks, the EE pulled.",
        "",
        "| robot (n) | method | worst tick | p99 | median | fallbacks |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r.robot} ({r.n}) | {r.label} | {1e3 * r.worst:.2f} ms | {1e3 * r.p99:.2f} ms "
            f"| {1e3 * r.median:.2f} ms | {r.fallbacks}/{r.ticks} |"
        )
    return "\n".join(lines) + "\n"


def _cores() -> int:
    import os

    return os.cpu_count() or 1
