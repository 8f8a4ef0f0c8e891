"""Closed loops on the simulation plant for the contact-safety tests (issue 10's cases).

:func:`run_contact_loop` runs plant → sensor → controller → plant tick by tick and checks,
in every tick where the controller holds a contact covering a touching link, the
non-penetration guarantee at the plant's *true* contact point ``p`` of that link:

    nᵀ Vᵀ J_p q̇_cmd  ≥  min(0, nᵀ ṗ_c) − 1e-9   (m/s)

with ``n`` the contact's normal (the sensed force's direction) and ``ṗ_c`` its admittance
velocity; on a link that joined the touch after its onset, the lower bound is that link's
own onset transient while it lasts (``ContactState.normal_bound``). It records the worst
margin of the command and, beside it, the plant's actual normal velocity at the same point.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

import wbc
from wbc.controller.config import ControllerConfig
from wbc.defaults import DEFAULT_PERIOD
from wbc.simulation import Capsule, ForceSensor, HuntCrossley, Obstacle, Plant, SensorConfig

T = DEFAULT_PERIOD  # the controller's default T_s


@dataclass
class LoopRecord:
    """What a loop measured."""

    margin: float = np.inf  # least n·J q̇_cmd − min(0, n·ṗ_c) over checked ticks (m/s)
    actual: float = np.inf  # least actual n·J q̇ − min(0, n·ṗ_c) at the same point (m/s)
    checked: int = 0  # ticks × points checked
    worst_tick: int = -1  # the tick of the least commanded margin
    contact_ticks: set[int] = field(default_factory=set)  # ticks with a checked point
    force: list[float] = field(default_factory=list)  # total contact force per tick (N)
    depth_velocity: list[float] = field(default_factory=list)
    commands: list[wbc.Command] = field(default_factory=list)
    ee: list[np.ndarray] = field(default_factory=list)
    q: list[np.ndarray] = field(default_factory=list)  # the plant's q at each tick's start

    @property
    def peak(self) -> float:
        return max(self.force, default=0.0)

    def line(self, name: str) -> str:
        """One report line: the commanded margin beside the plant's actual one."""
        worst = ""
        if 0 <= self.worst_tick < len(self.commands):
            solve = self.commands[self.worst_tick].solve
            worst = f", worst tick {self.worst_tick} ({solve.method}, {solve.status})"
        return (
            f"{name}: commanded margin {self.margin:+.3e} m/s, actual {self.actual:+.3e} m/s, "
            f"{self.checked} checks, peak {self.peak:.1f} N{worst}"
        )


def forearm(
    centre: np.ndarray, radius: float = 0.04, stiffness: float = 6.13e3, half: float = 0.15
) -> Obstacle:
    """A held 2 kg forearm (the collision scenario's) as a vertical capsule at ``centre``.

    ``half`` is its half length; 0 gives a sphere (a fist, for the spatial arm).
    """
    c = np.asarray(centre, dtype=float)
    capsule = Capsule(c - [0, 0, half], c + [0, 0, half], radius)
    return Obstacle(
        "forearm",
        capsule,
        HuntCrossley(stiffness, 1.5, 0.4),
        mass=2.0,
        hold_stiffness=20.0,
        hold_damping=8.0,
    )


def place_in_path(
    robot: wbc.Robot,
    q0: np.ndarray,
    task: np.ndarray,
    link: int,
    ticks: int,
    along: float = 1.0,
    gap: float = 0.08,
    method: str = "kkt",
) -> np.ndarray:
    """Centre of an obstacle that a point of ``link`` meets after about ``ticks`` ticks.

    Rehearses the obstacle-free loop; the centre is ``gap`` ahead of the point (``along``
    the link segment from its joint, 1 = the equivalent point) along its velocity then.
    """
    plant = Plant(robot, q0, _initial(robot, q0, task, method))
    ctrl = wbc.UnifiedController(robot, ControllerConfig(method=method))
    for _ in range(ticks):
        cmd = ctrl.step(plant.q, plant.qdot, task_velocity=task)
        plant.advance(cmd.qdot, T)
    robot.update(plant.q)
    start = robot.data.oMi[link].translation
    point = start + along * (robot.equivalent_point(link) - start)
    J = (
        robot.contact_jacobian(link, point, q=plant.q)[0][:3]
        if robot.kind == "spatial"
        else np.vstack([robot.contact_jacobian(link, point, q=plant.q)[0][:2], np.zeros(4)])
    )
    v = J @ plant.qdot
    return point + gap * v / np.linalg.norm(v)


def _initial(robot: wbc.Robot, q0: np.ndarray, task: np.ndarray, method: str) -> np.ndarray:
    ctrl = wbc.UnifiedController(robot, ControllerConfig(method=method))
    return ctrl.step(q0, np.zeros(robot.nv), task_velocity=task).qdot


def run_contact_loop(
    robot: wbc.Robot,
    config: ControllerConfig,
    q0: np.ndarray,
    obstacles: list[Obstacle],
    ticks: int,
    task: np.ndarray | Callable[[int], np.ndarray] | None = None,
    use_point: bool = True,
    measure: Callable[[int, np.ndarray], np.ndarray] | None = None,
    ee_force: Callable[[int], np.ndarray | None] | None = None,
    mode: str = "cooperative",
    target: np.ndarray | None = None,
    qdot0: np.ndarray | None = None,
    report: Callable[[int, tuple], tuple] | None = None,
) -> LoopRecord:
    """Run the loop and check non-penetration at the true points (module docstring).

    ``measure(k, qdot)`` may corrupt the measured ``q̇`` given to the controller (glitches);
    ``ee_force(k)`` gives the sensed EE force of tick ``k``; ``report(k, contacts)`` may
    change the sensed contact reports (a neighbour's skin, a faulty sample). The loop holds
    the non-penetration rows (``ContactSafetyConfig.enforce_rows``).
    """
    config = dataclasses.replace(
        config, contact_safety=dataclasses.replace(config.contact_safety, enforce_rows=True)
    )
    task_of = (lambda k: task) if not callable(task) else task
    if qdot0 is None:
        qdot0 = (
            np.zeros(robot.nv)
            if task_of(0) is None
            else _initial(robot, q0, task_of(0), config.method)
        )
    plant = Plant(robot, q0, qdot0, obstacles=obstacles)
    sensor = ForceSensor(robot.nv, T, SensorConfig())
    ctrl = wbc.UnifiedController(robot, config)
    index = [0, 1] if robot.kind == "planar" else [0, 1, 2]
    rec, last = LoopRecord(), ()
    for k in range(ticks):
        contacts = sensor.contacts(last, use_point=use_point)
        if report is not None:
            contacts = report(k, contacts)
        qdot = plant.qdot if measure is None else measure(k, plant.qdot.copy())
        cmd = ctrl.step(
            plant.q,
            qdot,
            ee_force=None if ee_force is None else ee_force(k),
            contacts=contacts,
            mode=mode,
            target=target,
            task_velocity=task_of(k),
        )
        rec.commands.append(cmd)
        rec.q.append(plant.q.copy())
        robot.update(plant.q)
        for lf in last:
            state = next((s for s in cmd.contacts if lf.link in (s.links or (s.link,))), None)
            if state is None:
                continue
            n = state.normal
            # min(0, n·ṗ_c), or a member's own onset transient if it joined the touch later.
            bound = state.normal_bound(lf.link)
            row = n @ robot.point_jacobian(lf.link, lf.point)[index]
            margin = float(row @ cmd.qdot) - bound
            if margin < rec.margin:
                rec.margin, rec.worst_tick = margin, k
            rec.actual = min(rec.actual, float(row @ plant.qdot) - bound)
            rec.checked += 1
            rec.contact_ticks.add(k)
        tick = plant.advance(cmd.qdot, T)
        last = tick.link_forces
        rec.force.append(float(np.linalg.norm(tick.contact_force)))
        rec.ee.append(plant.ee_position())
    return rec


RELEASE_Q0 = np.array([0.3, 0.6, 0.5, 0.4])  # planar4: link 2's point is reachable, no limit


def released_contact(
    planar4: wbc.Robot, config: ControllerConfig, behind: float = 0.05
) -> tuple[wbc.UnifiedController, np.ndarray]:
    """A planar4 controller (``config`` with ``hold_time = 0``) whose contact on link 2, at a
    point ``behind`` (m) behind the link's equivalent point, has just been released: one 5 N touch,
    then 30 quiet ticks while the admittance decays. Returns it and the contact point, which
    the contact memory and zone still remember."""
    ctrl = wbc.UnifiedController(planar4, config)
    planar4.update(RELEASE_Q0)
    point = planar4.equivalent_point(2) + np.array([-behind, 0.0, 0.0])
    ctrl.step(RELEASE_Q0, np.zeros(4), contacts=[wbc.Contact(2, [0.0, 5.0, 0.0], point)])
    for _ in range(30):
        ctrl.step(RELEASE_Q0, np.zeros(4), task_velocity=np.zeros(2))
    assert not ctrl.active_contacts
    return ctrl, point
