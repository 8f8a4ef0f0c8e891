"""The unified controller (Section 5, Eqs. 44–47): one object, one :meth:`step` per tick.

Per tick:

1. validate every input (nothing is mutated before the whole call is known to be valid);
2. kinematics at ``q`` (Pinocchio): ``J``, the EE placement, each contact's ``J*`` (Eq. 24);
3. the EE admittance, Eq. 45 with Eq. 46::

       f = M p̈ + [δ C + (1 − δ) C_s] ṗ + H K (p − p_d),   C = H 2ζ√(K M) + (1 − H) C_vi

   with ``H`` of Eq. 44, ``C_vi`` the intention damping, ``K`` the variable stiffness of
   Eq. 16 and ``δ`` the switch of Eqs. 2–5; discretised exactly (ZOH, or Eq. 22 as an option)
   to give the EE task velocity ``ṗ_o``. The velocity state is kept across mode changes
   (bumpless);
4. one contact admittance per contact (Eq. 19 → ``ṗ_c``), started at ``Vᵀ J_c q̇``;
5. the safety-priority solve (Eq. 40 / the QP; ``q̇ = J^I ṗ_o`` without contact, Eq. 47) with
   the URDF joint velocity limits and the position limits over one period as bounds.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from wbc.admittance.autonomous import VariableStiffness, reference_damping
from wbc.admittance.contact import ContactAdmittance
from wbc.admittance.cooperative import (
    ForceRateFilter,
    HumanStiffnessEstimator,
    intention_damping,
)
from wbc.admittance.discrete import spring_step
from wbc.admittance.stability import StabilityDampingTable
from wbc.controller.command import Command, ContactState
from wbc.controller.config import ControllerConfig
from wbc.controller.contact import Contact
from wbc.controller.goal import Goal, goal_error, parse_target
from wbc.controller.parameters import AxisParameters, joint_bounds
from wbc.robot import Robot
from wbc.solvers import SafetyProblem, make_solver

MODES = ("cooperative", "autonomous")

#: Inputs beyond this magnitude (rad, m, m/s, N) are rejected: no arm has them, and squares of
#: them (RLS, norms) would overflow into a non-finite state.
MAGNITUDE_LIMIT = 1e15


class _ActiveContact:
    """A contact admittance plus where it sits on its link."""

    def __init__(self, admittance: ContactAdmittance, local_point: np.ndarray | None) -> None:
        self.admittance = admittance
        self.local_point = local_point  # in the joint frame of the link; None = equivalent point


class UnifiedController:
    """Variable-admittance control of an arm in its three modes (the paper's Fig. 1).

    Args:
        robot: the arm (:func:`wbc.load_robot`).
        config: parameters; ``None`` uses the documented defaults of :class:`ControllerConfig`.
    """

    def __init__(self, robot: Robot, config: ControllerConfig | None = None) -> None:
        if not isinstance(robot, Robot):
            raise ValueError(f"robot must be a wbc.Robot, got {type(robot).__name__}")
        cfg = ControllerConfig() if config is None else config
        if not isinstance(cfg, ControllerConfig):
            raise ValueError(f"config must be a ControllerConfig, got {type(cfg).__name__}")
        self.robot, self.config = robot, cfg
        self._p = params = AxisParameters.build(robot, cfg)
        m, coop, T = robot.m, cfg.cooperative, cfg.period
        self._period = T
        self._m = m
        lo = float(np.min(params.stiffness_min / params.mass))
        hi = float(np.max(params.stiffness_max / params.mass))
        b_h = np.unique(coop.human_damping * params.angular_scale / params.mass)
        self._tables = [
            (np.flatnonzero(np.isclose(coop.human_damping * params.angular_scale / params.mass, b)),
             StabilityDampingTable.build((lo, hi), T, coop.robot_lag, coop.delay_samples, b))
            for b in b_h
        ]
        self._rate = ForceRateFilter(m, T, coop.force_rate_time_constant)
        self._human = HumanStiffnessEstimator(
            m, params.stiffness_min, params.stiffness_max, params.stiffness_initial,
            coop.stiffness_forgetting,
        )
        self._stiffness = VariableStiffness(params.mass, cfg.zeta, params.groups)
        self._mass_list = params.mass.tolist()
        self._euler = cfg.discretization == "euler"
        self._vel_lo, self._vel_hi, self._pos_lo, self._pos_hi = joint_bounds(robot)
        self._solver = make_solver(cfg.method, priority=cfg.priority, **cfg.solver_options)
        self._regularization = {} if cfg.regularization is None else {
            "regularization": cfg.regularization
        }
        self._zeros = np.zeros(m)
        self._c_vi = np.zeros(m)
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Forget every state: EE velocity, filters, ``k_h`` estimate, contacts, goal."""
        self._velocity = np.zeros(self._m)
        self._rate.reset()
        self._human.reset()
        self._contacts: dict[int, _ActiveContact] = {}
        self._goal: Goal | None = None
        self._latched: np.ndarray | None = None

    @property
    def ee_velocity_state(self) -> np.ndarray:
        """The EE admittance velocity state ``ṗ`` (copy)."""
        return self._velocity.copy()

    @property
    def active_contacts(self) -> tuple[int, ...]:
        return tuple(self._contacts)

    # ------------------------------------------------------------------ tick
    def step(
        self,
        q: np.ndarray,
        qdot: np.ndarray,
        ee_force: np.ndarray | None = None,
        contacts: Sequence[Contact] = (),
        mode: str = "cooperative",
        target: object = None,
        task_velocity: np.ndarray | None = None,
    ) -> Command:
        """One control tick; returns the joint velocity command and its diagnostics.

        Args:
            q, qdot: measured joint positions and velocities (n).
            ee_force: external force (wrench for ``m = 6``) on the EE, world axes (m).
            contacts: the contacts on the body this tick (:class:`wbc.Contact`).
            mode: ``"cooperative"`` (H = 0) or ``"autonomous"`` (H = 1).
            target: autonomous goal ``p_d`` (m-vector; spatial: 3-vector or ``pinocchio.SE3``).
            task_velocity: if given, used directly as ``ṗ_o`` (m) instead of the EE admittance
                (which then takes it as its state); the contact reaction still applies.

        Raises:
            ValueError: unknown mode, NaN/inf, magnitudes beyond :data:`MAGNITUDE_LIMIT` or
                wrong shapes, unknown link, a link reported twice, or a missing target in
                autonomous mode. The state is then unchanged.
        """
        robot, cfg, params, m = self.robot, self.config, self._p, self._m
        if mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
        q = self._joint_vector(q, "q")
        qdot = self._joint_vector(qdot, "qdot")
        force = self._zeros if ee_force is None else self._vector(ee_force, "ee_force")
        task = None if task_velocity is None else self._vector(task_velocity, "task_velocity")
        autonomous = mode == "autonomous"
        goal = parse_target(robot, target) if autonomous or target is not None else None
        if goal is not None:
            self._vector(goal.position, "target", goal.position.size)
        reports = self._resolve(contacts)

        # Kinematics: touches the robot's data only.
        robot.update(q)
        J = robot.ee_jacobian()
        placement = robot.ee_placement()
        latched = self._latched
        if autonomous and robot.m == 6 and goal.rotation is None and not (
            goal.same_as(self._goal) and latched is not None
        ):
            latched = placement.rotation.copy()
        error = goal_error(robot, placement, goal, latched) if autonomous else self._zeros

        # ---- from here on the state changes.
        if autonomous:
            self._goal, self._latched = goal, latched
        rate = self._rate.update(force)
        human = self._human.update(self._period * (J @ qdot), force)
        c_vi = intention_damping(
            params.nominal_damping, params.intention_gain, self._velocity, rate,
            params.min_damping, params.max_damping, out=self._c_vi,
        )
        critical = self._critical(human)
        stable = (1.0 + cfg.cooperative.stability_margin) * critical
        if autonomous:
            stiffness = np.array(self._stiffness(error))
            c_ref = reference_damping(stiffness, params.mass, cfg.zeta)
            damping = c_ref  # Eq. 46 with H = 1
        else:
            stiffness, c_ref = np.zeros(m), np.zeros(m)
            damping = c_vi  # Eq. 46 with H = 0
        delta: int | np.ndarray = 1
        if cfg.cooperative.stability:
            keep = damping >= critical  # pivots of the diagonal D (Eqs. 2–4, G = I)
            if cfg.cooperative.per_axis_switch:
                delta = keep.astype(int)
                damping = np.where(keep, damping, stable)
            else:
                delta = int(keep.all())
                damping = damping.copy() if delta else stable.copy()
        else:
            damping = damping.copy()
        if task is not None:
            velocity = task.copy()
        else:
            velocity = np.array(spring_step(
                self._mass_list, damping.tolist(), stiffness.tolist(), self._period,
                error.tolist(), self._velocity.tolist(), force.tolist(), self._euler,
            ))
        self._velocity = velocity

        states, problem_rows = self._update_contacts(reports, qdot) if cfg.react_to_contacts else (
            (), None
        )
        problem = SafetyProblem(
            J, velocity, *(problem_rows or (None, None, None, None)),
            qdot_lower=self._lower(q), qdot_upper=self._upper(q), **self._regularization,
        ) if cfg.joint_limits else SafetyProblem(
            J, velocity, *(problem_rows or (None, None, None, None)), **self._regularization
        )
        result = self._solver.solve(problem)
        return Command(
            qdot=result.qdot, mode=mode, ee_velocity=velocity.copy(), heaviside=int(autonomous),
            delta=delta, damping=damping, intention_damping=c_vi.copy(),
            reference_damping=c_ref, critical_damping=critical, stability_damping=stable,
            stiffness=stiffness, human_stiffness=human.copy(), goal_error=np.array(error),
            contacts=states, solve=result,
        )

    # ------------------------------------------------------------------ helpers
    def _vector(self, value: object, name: str, size: int | None = None) -> np.ndarray:
        size = self._m if size is None else size
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{name} must be a {size}-vector, got {value!r}") from exc
        if arr.shape != (size,):
            raise ValueError(f"{name} must have shape ({size},), got {arr.shape}")
        if not np.isfinite(arr).all():
            raise ValueError(f"{name} contains NaN or inf: {arr}")
        if np.abs(arr).max(initial=0.0) > MAGNITUDE_LIMIT:
            raise ValueError(f"{name} has entries beyond ±{MAGNITUDE_LIMIT:g}: {arr}")
        return arr

    def _joint_vector(self, value: object, name: str) -> np.ndarray:
        return self._vector(value, name, self.robot.nv)

    def _resolve(self, contacts: Sequence[Contact]) -> dict[int, Contact]:
        if isinstance(contacts, Contact):
            contacts = (contacts,)
        reports: dict[int, Contact] = {}
        for c in contacts:
            if not isinstance(c, Contact):
                raise ValueError(f"contacts must be wbc.Contact objects, got {type(c).__name__}")
            link = self.robot.link_index(c.link)
            self._vector(c.force, f"contact force on link {c.link!r}", 3)
            if c.point is not None:
                self._vector(c.point, f"contact point on link {c.link!r}", 3)
            if link in reports:
                raise ValueError(f"link {c.link!r} reported twice: give one resultant per link")
            reports[link] = c
        return reports

    def _critical(self, human: np.ndarray) -> np.ndarray:
        if len(self._tables) == 1:
            return self._tables[0][1](self._p.mass, human)
        out = np.empty(self._m)
        for axes, table in self._tables:
            out[axes] = table(self._p.mass[axes], human[axes])
        return out

    def _lower(self, q: np.ndarray) -> np.ndarray:
        lower = np.maximum(self._vel_lo, (self._pos_lo - q) / self._period)
        return np.minimum(lower, self._vel_hi)

    def _upper(self, q: np.ndarray) -> np.ndarray:
        upper = np.minimum(self._vel_hi, (self._pos_hi - q) / self._period)
        return np.maximum(upper, self._lower(q))

    def _update_contacts(self, reports: dict[int, Contact], qdot: np.ndarray):
        """Onset, update and release of the contact admittances; rows for the solve."""
        cfg, robot, axes = self.config, self.robot, self._p.contact_axes
        rule = cfg.contact_release
        data = robot.data
        states, rows = [], ([], [], [], [])
        for link in sorted(set(self._contacts) | set(reports)):
            report = reports.get(link)
            active = self._contacts.get(link)
            f_c = None if report is None else report.force[list(axes)]
            if active is None:
                if f_c is None or float(np.linalg.norm(f_c)) <= rule.force_threshold:
                    continue
                active = _ActiveContact(
                    ContactAdmittance(
                        self._p.contact_mass, self._p.contact_damping, self._period, len(axes),
                        cfg.discretization, rule.force_threshold, rule.hold_time,
                        rule.release_speed,
                    ),
                    None,
                )
                onset = True
            else:
                onset = False
            if report is not None:
                active.local_point = (
                    None if report.point is None else data.oMi[link].actInv(report.point)
                )
            point = (
                robot.equivalent_point(link) if active.local_point is None
                else data.oMi[link].act(active.local_point)
            )
            J_star, upstream = robot.contact_jacobian(link, point)
            if onset:
                active.admittance.start((J_star @ qdot)[list(axes)])  # Vᵀ J_c q̇
                self._contacts[link] = active
            velocity = active.admittance.step(f_c)
            if active.admittance.released:
                del self._contacts[link]
                continue
            states.append(ContactState(
                link, point, axes, np.zeros(len(axes)) if f_c is None else f_c,
                velocity.copy(), onset, active.admittance.ticks,
            ))
            for bucket, item in zip(rows, (J_star, upstream, axes, velocity.copy()), strict=True):
                bucket.append(item)
        return tuple(states), (rows if states else None)
