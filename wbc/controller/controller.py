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
4. the contact set (:mod:`wbc.controller.contact_set`): reports merged into touches, one
   contact admittance per touch (Eq. 19 → ``ṗ_c``, started from the last command), the
   non-penetration rows and the contact memory;
5. the safety-priority solve (Eq. 40 / the QP; ``q̇ = J^I ṗ_o`` without contact, Eq. 47) with
   the URDF joint velocity limits and the position limits over one period as bounds;
6. anti-windup (conditional integration): after a tick whose solve could not give the EE
   task its velocity (contact, limits), the next admittance step keeps, per axis, only the
   part of its change that does not widen the gap to the executed velocity ``J q̇_cmd``: the
   state can't build motion the arm couldn't execute, and it stays continuous (bumpless).

Force samples beyond ``contact_safety.force_limit`` are sensor faults: not used, reported in
``Command.sensor_faults`` (docs/safety_model.md).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from wbc.admittance.autonomous import VariableStiffness
from wbc.admittance.cooperative import (
    ForceRateFilter,
    HumanStiffnessEstimator,
    intention_damping,
)
from wbc.admittance.discrete import spring_step
from wbc.admittance.stability import StabilityDampingTable
from wbc.controller.command import Command
from wbc.controller.config import ControllerConfig
from wbc.controller.contact import Contact
from wbc.controller.contact_set import ContactSet
from wbc.controller.goal import Goal, goal_error, parse_target
from wbc.controller.parameters import AxisParameters, joint_bounds
from wbc.robot import Robot
from wbc.solvers import SafetyProblem, make_solver
from wbc.solvers.problem import DEFAULT_REGULARIZATION

MODES = ("cooperative", "autonomous")

#: Inputs beyond this magnitude (rad, m, m/s, N) are rejected: no arm has them, and squares of
#: them (RLS, norms) would overflow into a non-finite state.
MAGNITUDE_LIMIT = 1e15

#: The EE admittance state is set back to the executed ``J q̇`` (anti-windup) when the solve
#: left the task this far from its velocity (m/s, rad/s): far above solver round-off.
WINDUP_TOLERANCE = 1e-6


class UnifiedController:
    """Variable-admittance control of an arm in its three modes (the paper's Fig. 1).

    Args:
        robot: the arm (:func:`wbc.load_robot`). The controller keeps its own view of it
            (:meth:`wbc.Robot.with_own_data`, :attr:`robot`): its kinematics never touch the
            given robot's ``data``, so controllers sharing one ``Robot`` may run in parallel
            threads.
        config: parameters; ``None`` uses the documented defaults of :class:`ControllerConfig`.
    """

    def __init__(self, robot: Robot, config: ControllerConfig | None = None) -> None:
        if not isinstance(robot, Robot):
            raise ValueError(f"robot must be a wbc.Robot, got {type(robot).__name__}")
        cfg = ControllerConfig() if config is None else config
        if not isinstance(cfg, ControllerConfig):
            raise ValueError(f"config must be a ControllerConfig, got {type(cfg).__name__}")
        # Its own pinocchio.Data: `robot.data` is scratch space (see Robot.with_own_data).
        self.robot, self.config = robot.with_own_data(), cfg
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
        self._eps = (
            DEFAULT_REGULARIZATION if cfg.regularization is None else float(cfg.regularization)
        )
        # Per-tick constants, built once (the tick only reads them).
        self._n = robot.nv
        self._two_zeta = 2.0 * cfg.zeta
        self._zeros = np.zeros(m)
        self._zero_list = [0.0] * m
        self._c_vi = np.zeros(m)
        self._k = k = len(params.contact_axes)
        self._axes_array = np.array(params.contact_axes)
        self._axes_array.flags.writeable = False
        # V selects the first k axes (x, y[, z]): a slice, so that S = Vᵀ J* is a view.
        self._contact_index = (
            slice(0, k) if params.contact_axes == tuple(range(k)) else list(params.contact_axes)
        )
        self._no_rows, self._no_rhs = np.zeros((0, robot.nv)), np.zeros(0)
        self._link_index: dict[int | str, int] = {}
        self._contact_set = ContactSet(
            self.robot, cfg, params.contact_mass, params.contact_damping, self._contact_index,
            self._axes_array,
        )
        self._force_limit = cfg.contact_safety.force_limit
        self._target_memo: tuple[object, object, Goal] | None = None
        self._critical_key: list[float] | None = None
        self._critical_cache: tuple[np.ndarray, np.ndarray] = (self._zeros, self._zeros)
        self._critical_lists: tuple[list[float], list[float]] = ([], [])
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Forget every state: EE velocity, filters, ``k_h`` estimate, contacts, goal, and the
        solver's warm starts. Afterwards the controller behaves exactly like a fresh one."""
        self._solver.reset()
        self._target_memo = None
        self._critical_key = None
        self._velocity = np.zeros(self._m)
        self._rate.reset()
        self._human.reset()
        self._contact_set.reset()
        self._last_command: np.ndarray | None = None
        self._windup: tuple[np.ndarray, np.ndarray] | None = None
        self._goal: Goal | None = None
        self._latched: np.ndarray | None = None

    @property
    def ee_velocity_state(self) -> np.ndarray:
        """The EE admittance velocity state ``ṗ`` (copy)."""
        return self._velocity.copy()

    @property
    def active_contacts(self) -> tuple[int, ...]:
        return self._contact_set.links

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
        robot, cfg, m = self.robot, self.config, self._m
        if mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
        q = self._vector(q, "q", self._n)
        qdot = self._vector(qdot, "qdot", self._n)
        force = self._zeros if ee_force is None else self._vector(ee_force, "ee_force")
        faults: tuple[str, ...] = ()
        if not float(np.sqrt(force @ force)) <= self._force_limit:
            # Sensor fault: the sample is not used (a zero force lets the EE admittance
            # decelerate); reported in the Command.
            force, faults = self._zeros, ("ee_force",)
        task = None if task_velocity is None else self._vector(task_velocity, "task_velocity")
        autonomous = mode == "autonomous"
        goal, memo = self._parse_goal(target) if autonomous or target is not None else (None, None)
        reports, new_links = self._resolve(contacts) if contacts else ({}, None)
        # Every input is valid: only now may the memos learn from it.
        if memo is not None:
            self._target_memo = memo
        if new_links:
            self._link_index.update(new_links)

        # Kinematics: touches the robot's data only.
        robot.update(q)
        J = robot.ee_jacobian()
        latched = self._latched
        if autonomous:
            placement = robot.ee_placement()
            same_goal = goal is self._goal or goal.same_as(self._goal)
            if m == 6 and goal.rotation is None and not (same_goal and latched is not None):
                latched = placement.rotation.copy()
            error = goal_error(robot, placement, goal, latched)
        else:
            error = self._zeros

        # ---- from here on the state changes.
        if autonomous:
            self._goal, self._latched = goal, latched
        rate = self._rate.update(force)
        human = self._human.update(self._period * (J @ qdot), force)
        c_vi = intention_damping(
            self._p.nominal_damping, self._p.intention_gain, self._velocity, rate,
            self._p.min_damping, self._p.max_damping, out=self._c_vi,
        )  # fmt: skip
        critical, stable = self._critical(human)
        if autonomous:
            stiffness = self._stiffness(error)
            # Eq. 8 (Eq. 46 with H = 1), on Python floats: m ≤ 6 axes.
            damping = [
                self._two_zeta * math.sqrt(k * mass)
                for k, mass in zip(stiffness, self._mass_list, strict=True)
            ]
            c_ref = np.array(damping)
        else:
            stiffness, c_ref = self._zero_list, np.zeros(m)
            damping = c_vi.tolist()  # Eq. 46 with H = 0
        delta: int | np.ndarray = 1
        if cfg.cooperative.stability:
            critical_list, stable_list = self._critical_lists
            # Pivots of the diagonal D (Eqs. 2–4, G = I).
            keep = [c >= c_c for c, c_c in zip(damping, critical_list, strict=True)]
            if cfg.cooperative.per_axis_switch:
                delta = np.array(keep, dtype=int)
                damping = [
                    c if k else c_s for c, k, c_s in zip(damping, keep, stable_list, strict=True)
                ]
            else:
                delta = int(all(keep))
                damping = damping if delta else stable_list
        if task is not None:
            velocity = task.copy()
        else:
            velocity = np.array(spring_step(
                self._mass_list, damping, stiffness, self._period, error.tolist(),
                self._velocity.tolist(), force.tolist(), self._euler,
            ))  # fmt: skip
            if self._windup is not None:
                velocity = self._unwind(velocity, *self._windup)
        self._velocity = velocity

        contact_set = self._contact_set
        if cfg.react_to_contacts and (reports or not contact_set.idle):
            tick = contact_set.update(reports, qdot, self._last_command)
            states, problem_contacts = tick.states, tick.contacts
            rows, rhs = tick.rows, tick.rhs
            normal_rows, normal_lower = tick.normal_rows, tick.normal_lower
            faults += tick.faults
            remembered = tick.remembered
        else:
            states, problem_contacts, remembered = (), (), 0
            rows, rhs, normal_rows, normal_lower = self._no_rows, self._no_rhs, None, None
        lower, upper = self._bounds(q) if cfg.joint_limits else (None, None)
        problem = SafetyProblem.trusted(
            J, velocity, problem_contacts, rows, rhs, self._eps, lower, upper
        )
        if normal_rows is not None and normal_rows.shape[0]:
            vars(problem).update(normal_rows=normal_rows, normal_lower=normal_lower)
        result = self._solver.solve(problem)
        self._last_command = result.qdot
        limited = result.task_residual > WINDUP_TOLERANCE
        self._windup = (self._velocity.copy(), J @ result.qdot) if limited else None
        return Command(
            qdot=result.qdot, mode=mode, ee_velocity=velocity.copy(), heaviside=int(autonomous),
            delta=delta, damping=np.array(damping), intention_damping=c_vi.copy(),
            reference_damping=c_ref, critical_damping=critical.copy(),
            stability_damping=stable.copy(), stiffness=np.array(stiffness),
            human_stiffness=human.copy(), goal_error=np.array(error), contacts=states,
            solve=result, sensor_faults=faults, remembered_points=remembered,
            ee_state_limited=limited,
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
        # One reduction accepts the usual input (NaN compares False); the errors are told apart
        # only on the way out.
        if np.abs(arr).max() <= MAGNITUDE_LIMIT:
            return arr
        if not np.isfinite(arr).all():
            raise ValueError(f"{name} contains NaN or inf: {arr}")
        raise ValueError(f"{name} has entries beyond ±{MAGNITUDE_LIMIT:g}: {arr}")

    def _parse_goal(self, target: object) -> tuple[Goal, tuple[object, object, Goal] | None]:
        """:func:`parse_target`, memoised while the same array or SE3 keeps its values.

        Returns the goal and the memo entry to store once the whole tick is known valid.
        """
        memo = self._target_memo
        if memo is not None and target is memo[0] and _snapshot(target) == memo[1]:
            return memo[2], None
        goal = parse_target(self.robot, target)
        self._vector(goal.position, "target", goal.position.size)
        snapshot = _snapshot(target)
        return goal, None if snapshot is None else (target, snapshot, goal)

    def _resolve(
        self, contacts: Sequence[Contact]
    ) -> tuple[dict[int, Contact], dict[int | str, int]]:
        """Contacts by link index, and the link names/indices not yet in the memo."""
        if isinstance(contacts, Contact):
            contacts = (contacts,)
        reports: dict[int, Contact] = {}
        new_links: dict[int | str, int] = {}
        for c in contacts:
            if not isinstance(c, Contact):
                raise ValueError(f"contacts must be wbc.Contact objects, got {type(c).__name__}")
            link = self._link_index.get(c.link)
            if link is None:
                link = new_links[c.link] = self.robot.link_index(c.link)
            # Contact already checked shape and finiteness; the magnitude check is inlined so
            # that the error's name is formatted only on the way out.
            if not np.abs(c.force).max() <= MAGNITUDE_LIMIT:
                self._vector(c.force, f"contact force on link {c.link!r}", 3)
            if c.point is not None and not np.abs(c.point).max() <= MAGNITUDE_LIMIT:
                self._vector(c.point, f"contact point on link {c.link!r}", 3)
            if link in reports:
                raise ValueError(f"link {c.link!r} reported twice: give one resultant per link")
            reports[link] = c
        return reports, new_links

    @staticmethod
    def _unwind(velocity: np.ndarray, before: np.ndarray, executed: np.ndarray) -> np.ndarray:
        """Drop, per axis, the part of this step's change that widens the executed gap.

        ``before`` is the state the last solve was given, ``executed`` its ``J q̇_cmd``.
        """
        change = velocity - before
        widening = change * (before - executed) > 0.0
        if not widening.any():
            return velocity
        return np.where(widening, before, velocity)

    def _critical(self, human: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``C_c`` and ``C_s`` per axis; recomputed only when the ``k_h`` estimate moved."""
        key = human.tolist()
        if key == self._critical_key:
            return self._critical_cache
        if len(self._tables) == 1:
            critical = self._tables[0][1](self._p.mass, human)
        else:
            critical = np.empty(self._m)
            for axes, table in self._tables:
                critical[axes] = table(self._p.mass[axes], human[axes])
        stable = (1.0 + self.config.cooperative.stability_margin) * critical
        self._critical_key = key
        self._critical_cache = (critical, stable)
        self._critical_lists = (critical.tolist(), stable.tolist())
        return critical, stable

    def _bounds(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Velocity bounds: URDF speed limits and the position limits over one period."""
        lower = np.subtract(self._pos_lo, q)
        lower /= self._period
        np.maximum(lower, self._vel_lo, out=lower)
        np.minimum(lower, self._vel_hi, out=lower)
        upper = np.subtract(self._pos_hi, q)
        upper /= self._period
        np.minimum(upper, self._vel_hi, out=upper)
        np.maximum(upper, lower, out=upper)
        return lower, upper


def _snapshot(target: object) -> object:
    """The values of an array or SE3 target (to tell an unchanged goal cheaply), else None.

    An SE3 snapshot is a copy, compared with Pinocchio's exact ``==`` (~0.1 µs).
    """
    if isinstance(target, np.ndarray):
        return target.tolist()
    if isinstance(target, pin.SE3):
        return target.copy()
    return None
