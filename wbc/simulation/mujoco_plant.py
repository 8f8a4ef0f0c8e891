"""The same arm in MuJoCo: an engine we did not write, behind the same plant interface.

The model is the robot's own MJCF when it was loaded from one (used as is), else the MJCF
generated from its URDF (:mod:`wbc.simulation.mjcf`). Obstacles are added as MuJoCo bodies
(:func:`add_obstacle`): a fixed one is a capsule geom on the world body; a held one (the
forearm) a body of the obstacle's mass on three slide joints whose ``stiffness``/``damping``
are the hold spring-damper. Their surface is MuJoCo's soft contact, set by the obstacle's
``solref``/``solimp`` (:class:`~wbc.simulation.soft_contact.SoftContact`), or a spring
tissue: a light skin body on sprung slide joints behind a hard contact
(:class:`~wbc.simulation.skin.SpringSkin`), whose force is a spring whatever pushes it.

Each sub-step ``dt`` (``PlantConfig.dt``, MuJoCo's ``timestep``):

1. ``mj_step1``: kinematics, collision detection, MuJoCo's mass matrix ``M`` (``qM``) and bias
   forces ``h`` (``qfrc_bias``: Coriolis, centrifugal, gravity);
2. the velocity servo of :mod:`wbc.simulation.plant` with *MuJoCo's* ``M`` and ``h``,
   ``τ = sat_τmax(M K_v (sat_q̇max(q̇_cmd) − q̇) + h)``, written to ``qfrc_applied`` (MuJoCo's
   own actuators are disabled, so a user's MJCF cannot add torque behind our back), plus
   ``J_eeᵀ F_ee`` for an end-effector force;
3. ``mj_step2``: constraint (contact) forces and MuJoCo's semi-implicit Euler step — the same
   integrator as the Pinocchio plant's default (velocity first, then position).

Contact reports come straight from MuJoCo: for every contact between a robot body and
anything else, ``mj_contactForce`` (contact frame) rotated to world by the contact frame, with
the sign of the force **on the robot**, at MuJoCo's contact position (midway between the two
surfaces). No filtering: two links touching the forearm at a joint are two reports.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np
import pinocchio as pin

from wbc.errors import InvalidInputError
from wbc.robot import Robot
from wbc.robot_loading import MJCF_SUFFIXES
from wbc.simulation import mjcf
from wbc.simulation.interface import EEForce, LinkForce, TickResult
from wbc.simulation.mujoco_obstacles import add_obstacle, obstacle_soft_contact
from wbc.simulation.obstacle import Obstacle
from wbc.simulation.plant import PlantConfig
from wbc.simulation.skin import SpringSkin


class MujocoPlant:
    """A velocity-servoed arm among obstacles, integrated by MuJoCo.

    Implements :class:`wbc.simulation.interface.SimulatedPlant`; same arguments as
    :class:`wbc.simulation.Plant` (``config.integrator`` must be ``"symplectic_euler"``,
    which MuJoCo's Euler integrator is).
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
        if self.config.integrator != "symplectic_euler":
            raise InvalidInputError(
                "the MuJoCo plant integrates with MuJoCo's semi-implicit Euler: "
                "use integrator='symplectic_euler'"
            )
        self.geometry = self.config.link_geometry(robot)
        source = robot.urdf_path
        if source.suffix.lower() not in MJCF_SUFFIXES:
            source = mjcf.cached_mjcf(robot, self.geometry)
        self.mjcf_path = source
        spec = mujoco.MjSpec.from_file(str(source))
        self.obstacles = tuple(obstacles)
        geom_names = [add_obstacle(spec, ob, k) for k, ob in enumerate(self.obstacles)]
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        m = self.model
        gravity = self.config.gravity
        if gravity is None:
            gravity = (0.0, 0.0, 0.0) if robot.kind == "planar" else (0.0, 0.0, -9.81)
        m.opt.gravity[:] = gravity
        m.opt.timestep = self.config.dt
        m.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
        m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_ACTUATION
        self._obstacle_geoms = [
            mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, g) for g in geom_names
        ]
        self._geom_types = [
            (int(m.geom_contype[g]), int(m.geom_conaffinity[g])) for g in self._obstacle_geoms
        ]
        # A skin's compression (its slides' qpos) adds to the contact's own penetration.
        self._skin_qpos: dict[int, np.ndarray] = {}
        for k, (ob, g) in enumerate(zip(self.obstacles, self._obstacle_geoms, strict=True)):
            if isinstance(obstacle_soft_contact(ob), SpringSkin):
                prefix = f"obstacle{k}_{ob.name}_skin"
                self._skin_qpos[g] = np.array(
                    [
                        m.jnt_qposadr[
                            mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"{prefix}_{a}")
                        ]
                        for a in "xyz"
                    ]
                )
        # Pinocchio joint j (link j) ↔ MuJoCo joint of the same name.
        pm = robot.model
        self._qadr = np.zeros(robot.nv, dtype=int)
        self._dadr = np.zeros(robot.nv, dtype=int)
        joint_body = {}
        for j in range(1, pm.njoints):
            jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, pm.names[j])
            if jid < 0:
                raise InvalidInputError(
                    f"the MuJoCo model of {robot.name!r} has no joint {pm.names[j]!r}"
                )
            self._qadr[pm.joints[j].idx_q] = m.jnt_qposadr[jid]
            self._dadr[pm.joints[j].idx_v] = m.jnt_dofadr[jid]
            joint_body[int(m.jnt_bodyid[jid])] = j
        # Every MuJoCo body belongs to the link of its nearest jointed ancestor (welded
        # bodies, e.g. a hand, are part of the last link); bodies outside the arm map to 0.
        self._body_link = np.zeros(m.nbody, dtype=int)
        for b in range(1, m.nbody):
            a = b
            while a > 0 and a not in joint_body:
                a = int(m.body_parentid[a])
            self._body_link[b] = joint_body.get(a, 0)
        self._pin_model = pin.Model(pm)
        self._pin_model.gravity.linear = np.asarray(gravity, dtype=float)
        self._pin_data = self._pin_model.createData()
        self._ee_id = pm.getFrameId(robot.ee_frame)
        self.ee_force_fn = ee_force
        self._tau_max = robot.effort_limit
        self._v_max = robot.velocity_limit
        self._tau = np.zeros(robot.nv)
        self._M = np.zeros((m.nv, m.nv))
        self._f6 = np.zeros(6)
        self.data.qpos[self._qadr] = robot.check_q(q0, "q0")
        if qdot0 is not None:
            self.data.qvel[self._dadr] = robot.check_q(qdot0, "qdot0")
        mujoco.mj_forward(m, self.data)
        self.t = 0.0
        #: ``(‖F‖ N, penetration m, t s)`` of the strongest contact so far (the contact
        #: stiffness MuJoCo gave is ``‖F‖ / penetration`` there); a skin's compression
        #: counts as penetration (wbc.simulation.skin).
        self.peak_contact: tuple[float, float, float] = (0.0, 0.0, 0.0)

    # ------------------------------------------------------------------ state
    @property
    def dof_addresses(self) -> np.ndarray:
        """MuJoCo's ``qvel`` index of each of the robot's joints (a copy), in Pinocchio order."""
        return self._dadr.copy()

    @property
    def q(self) -> np.ndarray:
        """Measured joint positions (rad), in the robot's joint order."""
        return self.data.qpos[self._qadr].copy()

    @property
    def qdot(self) -> np.ndarray:
        """Measured joint velocities (rad/s)."""
        return self.data.qvel[self._dadr].copy()

    @property
    def joint_torque(self) -> np.ndarray:
        """Joint torque the servo applied during the last sub-step (N·m, after saturation)."""
        return self._tau.copy()

    def link_of_body(self, body: int) -> int:
        """The link (1-based) a MuJoCo body belongs to, 0 if it is not part of the arm."""
        return int(self._body_link[body])

    # ------------------------------------------------------------------ stepping
    def _set_active(self, t: float) -> None:
        m = self.model
        for ob, g, (contype, conaffinity) in zip(
            self.obstacles, self._obstacle_geoms, self._geom_types, strict=True
        ):
            on = ob.active(t)
            m.geom_contype[g] = contype if on else 0
            m.geom_conaffinity[g] = conaffinity if on else 0

    def _ee_kinematics(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """EE position and linear Jacobian (3 × n, world) from the mirrored Pinocchio model."""
        model, data = self._pin_model, self._pin_data
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        J = pin.getFrameJacobian(model, data, self._ee_id, pin.LOCAL_WORLD_ALIGNED)[:3]
        return data.oMf[self._ee_id].translation.copy(), J

    def contact_reports(self) -> tuple[LinkForce, ...]:
        """The contacts of the last sub-step: link, force on the robot (world, N), point."""
        m, d = self.model, self.data
        out = []
        for i in range(d.ncon):
            c = d.contact[i]
            if c.efc_address < 0:  # excluded: no force
                continue
            link1 = self._body_link[m.geom_bodyid[c.geom1]]
            link2 = self._body_link[m.geom_bodyid[c.geom2]]
            if (link1 > 0) == (link2 > 0):  # not between the arm and something else
                continue
            mujoco.mj_contactForce(m, d, i, self._f6)
            # The contact-frame force acts on geom2, along the normal pointing from geom1 to
            # geom2; the frame's rows are its axes (normal first).
            on_geom2 = c.frame.reshape(3, 3).T @ self._f6[:3]
            force = on_geom2 if link2 > 0 else -on_geom2
            out.append(LinkForce(int(link2 or link1), force, c.pos.copy()))
        return tuple(out)

    def skin_compression(self, geom: int) -> float:
        """How far the skin carrying obstacle geom ``geom`` is pushed in (m; 0 without one)."""
        adr = self._skin_qpos.get(geom)
        return 0.0 if adr is None else float(np.linalg.norm(self.data.qpos[adr]))

    def _deepest(self) -> float:
        """The deepest contact's penetration plus its skin's compression (m)."""
        d = self.data
        depths = [
            -d.contact[i].dist
            + self.skin_compression(int(d.contact[i].geom1))
            + self.skin_compression(int(d.contact[i].geom2))
            for i in range(d.ncon)
        ]
        return max(depths, default=0.0)

    def _substep(
        self, cmd: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray, tuple[LinkForce, ...], np.ndarray]:
        m, d = self.model, self.data
        self._set_active(self.t)
        mujoco.mj_step1(m, d)
        q, v = d.qpos[self._qadr], d.qvel[self._dadr]
        if cmd is None:
            tau = np.zeros(self.robot.nv)
            saturated = np.zeros(self.robot.nv, dtype=bool)
        else:
            mujoco.mj_fullM(m, d, self._M)
            M = self._M[np.ix_(self._dadr, self._dadr)]
            target = np.clip(cmd, -self._v_max, self._v_max)
            tau = M @ (self.config.servo_gain * (target - v)) + d.qfrc_bias[self._dadr]
            saturated = np.abs(tau) >= self._tau_max
            tau = np.clip(tau, -self._tau_max, self._tau_max)
        d.qfrc_applied[:] = 0.0
        d.qfrc_applied[self._dadr] = tau
        ee_force = np.zeros(3)
        if self.ee_force_fn is not None:
            p_ee, J = self._ee_kinematics(q)
            ee_force = np.asarray(self.ee_force_fn(self.t, p_ee, J @ v), dtype=float)
            d.qfrc_applied[self._dadr] += J.T @ ee_force
        mujoco.mj_step2(m, d)
        self.t += self.config.dt
        return tau, saturated, self.contact_reports(), ee_force

    def advance(self, qdot_cmd: np.ndarray | None, duration: float) -> TickResult:
        """Hold ``qdot_cmd`` (``None`` = no torque) for ``duration`` seconds of sub-steps."""
        if qdot_cmd is not None:
            qdot_cmd = self.robot.check_q(qdot_cmd, "qdot_cmd")
        steps = max(1, int(round(duration / self.config.dt)))
        saturated = np.zeros(self.robot.nv, dtype=bool)
        peak = 0.0
        tau = np.zeros(self.robot.nv)
        reports: tuple[LinkForce, ...] = ()
        fee = np.zeros(3)
        tau_sum = np.zeros(self.robot.nv)
        for _ in range(steps):
            tau, sat, reports, fee = self._substep(qdot_cmd)
            self._tau = tau
            tau_sum += tau
            saturated |= sat
            if reports:
                total = float(np.linalg.norm(sum(r.force for r in reports)))
                peak = max(peak, total)
                if total > self.peak_contact[0]:
                    self.peak_contact = (total, self._deepest(), self.t)
        net_force = sum((r.force for r in reports), np.zeros(3))
        if not (np.all(np.isfinite(self.data.qpos)) and np.all(np.isfinite(self.data.qvel))):
            raise InvalidInputError("MuJoCo plant state diverged (NaN/inf): reduce dt or solref")
        return TickResult(tau, saturated, net_force, peak, reports, fee, tau_sum / steps)

    def ee_position(self) -> np.ndarray:
        """EE position (world, m) at the measured ``q`` (the robot's kinematic model)."""
        return self._ee_kinematics(self.q)[0]

    def ee_velocity(self) -> np.ndarray:
        """EE linear velocity (world, m/s) at the measured state."""
        return self._ee_kinematics(self.q)[1] @ self.qdot
