"""The simulated arm: Pinocchio forward dynamics under a joint velocity servo.

The plant is not the controller (docs/conventions.md §6). Every control period ``T_s`` it receives a
joint velocity command ``q̇_cmd`` (held, zero-order) and integrates the rigid-body dynamics at a
finer step ``dt`` (default 0.1 ms vs 1 ms):

    M(q) q̈ + h(q, q̇) = τ + J_cᵀ F_c + J_eeᵀ F_ee          (ABA, ``pinocchio.aba``)

with the drive's **velocity servo** (P with feed-forward, computed-torque form)

    τ = sat_τmax( M(q) K_v (sat_q̇max(q̇_cmd) − q̇) + h(q, q̇) )   (one ``pinocchio.rnea``)

where ``K_v`` (1/s) is the velocity-loop bandwidth, ``h`` the gravity and Coriolis
feed-forward, and the saturations are the URDF's velocity and effort limits — the robot's
"maximum dynamic capability" that flattens the paper's Fig. 7. Saturated joints are
reported every tick. ``F_c`` are the Hunt–Crossley forces of the obstacles on the link
capsules; ``F_ee`` an optional force on the end effector (a simulated hand, a hold).

One body pressed where two consecutive capsules meet (the sphere at their joint) overlaps
both; ``shared_touch`` says how that overlap is applied and reported. ``"deepest"``
(default): the deeper of the two neighbours carries and reports it alone. ``"split"``: it is
one touch (:func:`~wbc.simulation.contact_model.overlap_groups`), one force, that of the
deepest overlap (the depth of the arm's surface, the union of the capsules), applied once;
every touching link carries and reports its share, in proportion to its depth, at its own
point, as skins on both links would sense it, and the controller merges the reports
(docs/safety_model.md). The MuJoCo plant always reports both links. Why ``"split"`` is not
the default yet: docs/collision.md, "A touch on two links".

Integrators: ``"symplectic_euler"`` (default; semi-implicit: ``q̇ ← q̇ + dt q̈(q, q̇)`` then
``q ← q ⊕ dt q̇`` with ``pinocchio.integrate``; first order, energy error bounded without
drift on conservative systems) or ``"rk4"`` (classical Runge–Kutta, fourth order; the servo
and contacts are evaluated at every stage). Gravity is off for planar arms by default (their
plane is horizontal).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from wbc.errors import InvalidInputError
from wbc.kinematics import point_linear_jacobian
from wbc.robot import Robot
from wbc.simulation.contact_model import CapsuleContact, capsule_contact, overlap_groups
from wbc.simulation.geometry import Capsule, LinkGeometry
from wbc.simulation.interface import EEForce, LinkForce, TickResult
from wbc.simulation.obstacle import Obstacle, ObstacleState

__all__ = ["EEForce", "LinkForce", "Plant", "PlantConfig", "TickResult"]


@dataclass(frozen=True)
class PlantConfig:
    """Simulation settings.

    Args:
        dt: integration step (s).
        servo_gain: velocity-loop bandwidth ``K_v`` (1/s).
        gravity: world gravity (m/s²); ``None`` = off for planar arms, ``(0, 0, −9.81)`` else.
        integrator: ``"symplectic_euler"`` or ``"rk4"``.
        link_radius: capsule radius of every link, or one per link (m).
        link_shape: ``"joints"``: each link the capsule from its joint to the next one with
            ``link_radius``; ``"fitted"``: capsules fitted to the URDF's collision meshes
            (:mod:`wbc.simulation.capsule_fit`, e.g. the Panda's).
        shared_touch: one overlap of two neighbouring capsules: ``"deepest"`` (the deeper
            link carries and reports it) or ``"split"`` (one force shared by depth, every
            touching link reports its share; module docstring).
    """

    dt: float = 1e-4
    servo_gain: float = 150.0
    gravity: tuple[float, float, float] | None = None
    integrator: str = "symplectic_euler"
    link_radius: float | tuple[float, ...] | None = None
    link_shape: str = "joints"
    shared_touch: str = "deepest"

    def __post_init__(self) -> None:
        if not (np.isfinite(self.dt) and self.dt > 0.0):
            raise InvalidInputError(f"dt must be > 0, got {self.dt}")
        if not (np.isfinite(self.servo_gain) and self.servo_gain >= 0.0):
            raise InvalidInputError(f"servo_gain must be ≥ 0, got {self.servo_gain}")
        if self.integrator not in ("symplectic_euler", "rk4"):
            raise InvalidInputError(
                f"unknown integrator {self.integrator!r} (symplectic_euler, rk4)"
            )
        if self.link_shape not in ("joints", "fitted"):
            raise InvalidInputError(f"unknown link_shape {self.link_shape!r} (joints, fitted)")
        if self.shared_touch not in ("deepest", "split"):
            raise InvalidInputError(f"unknown shared_touch {self.shared_touch!r} (deepest, split)")

    def link_geometry(self, robot: Robot) -> LinkGeometry:
        """The link capsules these settings give ``robot``."""
        if self.link_shape == "fitted":
            from wbc.simulation.capsule_fit import fit_link_capsules

            return LinkGeometry(robot, fitted=fit_link_capsules(robot))
        return LinkGeometry(robot, self.link_radius)


class Plant:
    """A velocity-servoed arm with capsule links among obstacles (Pinocchio dynamics).

    Implements :class:`wbc.simulation.interface.SimulatedPlant`.

    Args:
        robot: the arm (its model is copied; the controller's ``robot.data`` is untouched).
        q0, qdot0: initial state.
        config: simulation settings.
        obstacles: capsule obstacles.
        ee_force: optional external force on the end effector.
    """

    def __init__(
        self,
        robot: Robot,
        q0: np.ndarray,
        qdot0: np.ndarray | None = None,
        config: PlantConfig | None = None,
        obstacles: Sequence[Obstacle] = (),
        ee_force: EEForce | None = None,
    ) -> None:
        self.robot = robot
        self.config = config or PlantConfig()
        self.model = pin.Model(robot.model)
        gravity = self.config.gravity
        if gravity is None:
            gravity = (0.0, 0.0, 0.0) if robot.kind == "planar" else (0.0, 0.0, -9.81)
        self.model.gravity.linear = np.asarray(gravity, dtype=float)
        self.data = self.model.createData()
        self.geometry = self.config.link_geometry(robot)
        self.q = robot.check_q(q0, "q0").copy()
        self.qdot = np.zeros(robot.nv) if qdot0 is None else robot.check_q(qdot0, "qdot0").copy()
        self.t = 0.0
        self.obstacles = [ObstacleState(ob) for ob in obstacles]
        self.ee_force_fn = ee_force
        self._ee_id = self.model.getFrameId(robot.ee_frame)
        self._tau_max = robot.effort_limit
        self._v_max = robot.velocity_limit
        self._tau = np.zeros(robot.nv)

    @property
    def joint_torque(self) -> np.ndarray:
        """Joint torque the servo applied during the last sub-step (N·m, after saturation)."""
        return self._tau.copy()

    # ------------------------------------------------------------------ dynamics
    def _evaluate(
        self,
        q: np.ndarray,
        v: np.ndarray,
        cmd: np.ndarray | None,
        t: float,
        states: list[ObstacleState],
        obstacle_capsules: list[Capsule],
        obstacle_velocities: list[np.ndarray],
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[np.ndarray], list[LinkForce], np.ndarray]:
        """Accelerations of arm and obstacles, servo torque, saturation, forces."""
        model, data = self.model, self.data
        if cmd is None:  # unactuated
            tau = np.zeros(self.robot.nv)
            saturated = np.zeros(self.robot.nv, dtype=bool)
        else:
            target = np.clip(cmd, -self._v_max, self._v_max)
            tau = pin.rnea(model, data, q, v, self.config.servo_gain * (target - v)).copy()
            saturated = np.abs(tau) >= self._tau_max
            tau = np.clip(tau, -self._tau_max, self._tau_max)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        tau_ext = np.zeros(self.robot.nv)
        obstacle_forces = [np.zeros(3) for _ in obstacle_capsules]
        link_forces: list[LinkForce] = []
        if obstacle_capsules:
            capsules = self.geometry.capsules(data)
            totals: dict[int, np.ndarray] = {}
            points: dict[int, np.ndarray] = {}
            for k, (ob_capsule, ob_vel) in enumerate(
                zip(obstacle_capsules, obstacle_velocities, strict=True)
            ):
                hits = {i: capsule_contact(c, ob_capsule) for i, c in enumerate(capsules, 1)}
                touching = {i: hit for i, hit in hits.items() if hit is not None}
                for group in self._touches(touching):
                    # One touch, one force (the deepest overlap's), counted once; each link
                    # carries its depth's share of it at its own point.
                    Js = {
                        i: point_linear_jacobian(
                            model, data, i, touching[i].point, "local_world_aligned"
                        )
                        for i in group
                    }
                    deep = max(group, key=lambda i: touching[i].depth)
                    deepest = touching[deep]
                    rate = -float((Js[deep] @ v - ob_vel) @ deepest.normal)
                    total = states[k].obstacle.contact.force(deepest.depth, rate)
                    depth_sum = sum(touching[i].depth for i in group)
                    for link in group:
                        share = 1.0 if len(group) == 1 else touching[link].depth / depth_sum
                        f = total * share * deepest.normal
                        tau_ext += Js[link].T @ f
                        obstacle_forces[k] -= f
                        totals[link] = totals.get(link, np.zeros(3)) + f
                        points[link] = touching[link].point
            link_forces = [LinkForce(i, totals[i], points[i]) for i in sorted(totals)]
        ee_force = np.zeros(3)
        if self.ee_force_fn is not None:
            J6 = pin.getFrameJacobian(model, data, self._ee_id, pin.LOCAL_WORLD_ALIGNED)
            p_ee = data.oMf[self._ee_id].translation
            ee_force = np.asarray(self.ee_force_fn(t, p_ee.copy(), J6[:3] @ v), dtype=float)
            tau_ext += J6[:3].T @ ee_force
        a = pin.aba(model, data, q, v, tau + tau_ext).copy()
        return a, tau, saturated, obstacle_forces, link_forces, ee_force

    def _touches(self, touching: dict[int, CapsuleContact]) -> list[list[int]]:
        """The touching links grouped by touch (``shared_touch``)."""
        if self.config.shared_touch == "split":
            return overlap_groups(touching, self.model.parents, self.geometry.radii)
        # "deepest": of two touching neighbours the deeper one alone carries the overlap.
        kept = []
        for link, hit in touching.items():
            prev, nxt = touching.get(link - 1), touching.get(link + 1)
            if (prev is None or prev.depth < hit.depth) and (nxt is None or nxt.depth <= hit.depth):
                kept.append([link])
        return kept

    def _active(self, t: float) -> list[int]:
        return [k for k, s in enumerate(self.obstacles) if s.obstacle.active(t)]

    def _substep(
        self, cmd: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray, list[LinkForce], np.ndarray]:
        dt = self.config.dt
        states = [self.obstacles[k] for k in self._active(self.t)]

        def deriv(q, v, disp, vel, t):
            # disp, vel: k × 3 obstacle displacements and velocities.
            caps = [s.capsule(d) for s, d in zip(states, disp, strict=True)]
            a, tau, sat, fobs, lf, fee = self._evaluate(q, v, cmd, t, states, caps, list(vel))
            acc = np.array(
                [s.acceleration(disp[i], vel[i], fobs[i]) for i, s in enumerate(states)]
            ).reshape(-1, 3)
            return a, acc, tau, sat, lf, fee

        q, v = self.q, self.qdot
        disp = np.array([s.displacement for s in states]).reshape(-1, 3)
        vel = np.array([s.velocity for s in states]).reshape(-1, 3)
        a, acc, tau, sat, lf, fee = deriv(q, v, disp, vel, self.t)
        if self.config.integrator == "symplectic_euler":
            v_new = v + dt * a
            q_new = pin.integrate(self.model, q, dt * v_new)
            vel_new = vel + dt * acc
            disp_new = disp + dt * vel_new
        else:  # classical RK4 on (q, q̇, u, u̇)
            k1 = (v, a, vel, acc)
            k2 = self._rk_stage(deriv, (q, v, disp, vel), k1, dt / 2)
            k3 = self._rk_stage(deriv, (q, v, disp, vel), k2, dt / 2)
            k4 = self._rk_stage(deriv, (q, v, disp, vel), k3, dt)
            dq, v_new, disp_new, vel_new = (
                dt / 6 * (d1 + 2 * d2 + 2 * d3 + d4)
                for d1, d2, d3, d4 in zip(k1, k2, k3, k4, strict=True)
            )
            # q on its manifold (pin.integrate: continuous joints, nq ≠ nv); the rest in R^n.
            q_new = pin.integrate(self.model, q, dq)
            v_new, disp_new, vel_new = v + v_new, disp + disp_new, vel + vel_new
        self.q, self.qdot = q_new, v_new
        for i, s in enumerate(states):
            s.displacement, s.velocity = disp_new[i], vel_new[i]
        self.t += dt
        return tau, sat, lf, fee

    def _rk_stage(self, deriv, state, k, h):
        """One RK4 stage: the derivative at ``state + h k``."""
        q = pin.integrate(self.model, state[0], h * k[0])
        v, disp, vel = (x + h * d for x, d in zip(state[1:], k[1:], strict=True))
        a, acc, *_ = deriv(q, v, disp, vel, self.t + h)
        return (v, a, vel, acc)

    # ------------------------------------------------------------------ public API
    def advance(self, qdot_cmd: np.ndarray | None, duration: float) -> TickResult:
        """Hold ``qdot_cmd`` (``None`` = no torque) for ``duration`` seconds of sub-steps."""
        if qdot_cmd is not None:
            qdot_cmd = self.robot.check_q(qdot_cmd, "qdot_cmd")
        steps = max(1, int(round(duration / self.config.dt)))
        saturated = np.zeros(self.robot.nv, dtype=bool)
        peak = 0.0
        tau = np.zeros(self.robot.nv)
        link_forces: list[LinkForce] = []
        fee = np.zeros(3)
        tau_sum = np.zeros(self.robot.nv)
        for _ in range(steps):
            tau, sat, link_forces, fee = self._substep(qdot_cmd)
            self._tau = tau
            tau_sum += tau
            saturated |= sat
            if link_forces:
                peak = max(peak, float(np.linalg.norm(sum(f.force for f in link_forces))))
        total = sum((f.force for f in link_forces), np.zeros(3))
        if not (np.all(np.isfinite(self.q)) and np.all(np.isfinite(self.qdot))):
            raise InvalidInputError(
                "plant state diverged (NaN/inf): reduce dt or the contact stiffness"
            )
        return TickResult(tau, saturated, total, peak, tuple(link_forces), fee, tau_sum / steps)

    def ee_position(self) -> np.ndarray:
        """EE position (world, m) at the current state."""
        pin.framesForwardKinematics(self.model, self.data, self.q)
        return self.data.oMf[self._ee_id].translation.copy()

    def ee_velocity(self) -> np.ndarray:
        """EE linear velocity (world, m/s) at the current state."""
        pin.computeJointJacobians(self.model, self.data, self.q)
        pin.updateFramePlacements(self.model, self.data)
        J6 = pin.getFrameJacobian(self.model, self.data, self._ee_id, pin.LOCAL_WORLD_ALIGNED)
        return J6[:3] @ self.qdot

    def link_capsules(self) -> list[Capsule]:
        """The link capsules at the current state."""
        pin.framesForwardKinematics(self.model, self.data, self.q)
        return self.geometry.capsules(self.data)

    def mechanical_energy(self) -> float:
        """Kinetic plus gravitational potential energy of the arm (J)."""
        kinetic = pin.computeKineticEnergy(self.model, self.data, self.q, self.qdot)
        potential = pin.computePotentialEnergy(self.model, self.data, self.q)
        return float(kinetic + potential)
