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
from dataclasses import fields, replace
from typing import Any

import numpy as np
import pinocchio as pin

from wbc.admittance.ee_admittance import EEAdmittance, NonFiniteStateError
from wbc.controller.command import Command
from wbc.controller.config import ControllerConfig
from wbc.controller.contact import Contact
from wbc.controller.contact_memory import govern_task
from wbc.controller.contact_set import ContactSet
from wbc.controller.goal import Goal, goal_error, parse_target
from wbc.controller.parameters import AxisParameters, ee_parameters, joint_bounds
from wbc.joint_rules import held_joints, mimic_followers
from wbc.robot import Robot
from wbc.safety.limiter import PowerForceLimiter
from wbc.solvers import SafetyProblem, SafetySolver, make_solver
from wbc.solvers.problem import DEFAULT_REGULARIZATION

MODES = ("cooperative", "autonomous")

#: Fields :meth:`UnifiedController.update_config` changes live (the state is kept). The others
#: define the solver, the discretisation, the filters, the ``k_h`` estimator or the stability
#: tables, whose state would not mean the same under new values: they need a new controller.
LIVE_FIELDS = (
    "v_max",
    "omega_max",
    "zeta",
    "cap_distance",
    "angular_cap_distance",
    "contact_mass",
    "contact_damping",
    "react_to_contacts",
    "joint_limits",
    "contact_release",
)
#: State (besides the EE admittance's) that update_config carries over to the new parameters.
_KEPT_STATE = (
    "_goal",
    "_latched",
    "_solver",
    "_link_index",
    "_upstream",
    "_target_memo",
    "_last_command",
    "_windup",
)
LIVE_COOPERATIVE_FIELDS = (
    "nominal_damping",
    "min_damping",
    "max_damping",
    "intention_gain",
    "stability",
    "stability_margin",
    "per_axis_switch",
)

#: Inputs beyond this magnitude (rad, m, m/s, N) are rejected: no arm has them, and squares of
#: them (RLS, norms) would overflow into a non-finite state.
MAGNITUDE_LIMIT = 1e15

#: The EE admittance state is held back (anti-windup) after a tick whose solve left the task
#: this far from its velocity (m/s, rad/s): far above solver round-off.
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
        m, T = robot.m, cfg.period
        self._period = T
        self._m = m
        self._ee = EEAdmittance(ee_parameters(params, cfg))
        if cfg.discretization == "euler":
            ratio = T * params.contact_damping / params.contact_mass
            if np.any(ratio >= 2.0):
                raise ValueError(
                    "discretization='euler' makes the contact admittance diverge: "
                    f"T·contact_damping/contact_mass = {ratio.max():.3g} ≥ 2 (Eq. 22); use "
                    "'zoh', a larger contact_mass or a smaller contact_damping"
                )
        self._vel_lo, self._vel_hi, self._pos_lo, self._pos_hi = joint_bounds(robot)
        # Held joints (wbc.joint_rules) get zero Jacobian columns: no method asks them to move.
        self._held = held_joints(robot.model, mimic_followers(robot.urdf_path))[0]
        self._held_list = self._held.tolist()
        self._solver = make_solver(cfg.method, priority=cfg.priority, **cfg.solver_options)
        pfl = cfg.power_force_limiting
        #: ISO/TS 15066 speed limiting (``set_direction`` tells it where the person is).
        self.power_force_limiter = None if pfl is None else PowerForceLimiter(self.robot, pfl)
        self._eps = (
            DEFAULT_REGULARIZATION if cfg.regularization is None else float(cfg.regularization)
        )
        # Per-tick constants, built once (the tick only reads them).
        self._n = robot.nv
        self._zeros = np.zeros(m)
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
            self.robot,
            cfg,
            params.contact_mass,
            params.contact_damping,
            self._contact_index,
            self._axes_array,
            self._held_list,
        )
        self._force_limit = cfg.contact_safety.force_limit
        self._target_memo: tuple[object, object, Goal] | None = None
        self.reset()

    # ------------------------------------------------------------------ live changes
    def update_config(self, config: ControllerConfig | None = None, **changes: Any) -> None:
        """Change gains between ticks without losing the controller's state.

        Give a whole new ``config`` or the fields to change (``contact_damping=200.0``,
        ``cooperative={"min_damping": 10.0}`` merges into the current cooperative config).
        The EE velocity state, the force-rate filter, the ``k_h`` estimate, the goal and the
        active contacts are kept; an active contact continues from its current velocity with
        the new ``M_c``/``C_c`` (no jump in the command), and the new release rule applies
        from the next tick.

        Only :data:`LIVE_FIELDS` and, of ``cooperative``, :data:`LIVE_COOPERATIVE_FIELDS` may
        change; the rest (period, method, priority, solver options, regularisation, masses,
        discretisation, the ``k_h`` estimator and stability-table parameters) need a new
        controller. Not thread-safe: call it from the thread that calls :meth:`step`.

        Raises:
            ValueError: an invalid value (naming the field) or a field that cannot change
                live; the controller is then unchanged.
        """
        current = self.config
        if config is None:
            coop = changes.get("cooperative")
            if isinstance(coop, dict):
                changes["cooperative"] = replace(current.cooperative, **coop)
            release = changes.get("contact_release")
            if isinstance(release, dict):
                changes["contact_release"] = replace(current.contact_release, **release)
            unknown = sorted(set(changes) - {f.name for f in fields(ControllerConfig)})
            if unknown:
                raise ValueError(f"unknown field {unknown[0]} in ControllerConfig")
            new = replace(current, **changes)  # validates every field
        elif isinstance(config, ControllerConfig):
            if changes:
                raise ValueError("give either a config or the fields to change, not both")
            new = config
        else:
            raise ValueError(f"config must be a ControllerConfig, got {type(config).__name__}")
        fixed = [
            f.name
            for f in fields(ControllerConfig)
            if f.name not in LIVE_FIELDS
            and f.name != "cooperative"
            and getattr(new, f.name) != getattr(current, f.name)
        ]
        fixed += [
            f"cooperative.{f.name}"
            for f in fields(type(new.cooperative))
            if f.name not in LIVE_COOPERATIVE_FIELDS
            and getattr(new.cooperative, f.name) != getattr(current.cooperative, f.name)
        ]
        if fixed:
            raise ValueError(
                f"{', '.join(fixed)} cannot change live (the controller's state "
                "depends on it): build a new UnifiedController"
            )
        # A controller for the new config, built aside: any error leaves this one untouched.
        fresh = UnifiedController(self.robot, new)
        # Everything must keep reading this controller's robot view (its Data is what step
        # updates), not the view the new controller made for itself.
        view = fresh.robot
        fresh.robot = self.robot
        for part in list(vars(fresh).values()):
            for key, value in list(getattr(part, "__dict__", {}).items()):
                if value is view:
                    setattr(part, key, self.robot)
        fresh._ee.restore(self._ee.snapshot())  # ṗ, the ḟ filter, the k_h estimate
        for name in _KEPT_STATE:
            if name in vars(self):
                setattr(fresh, name, getattr(self, name))
        # The contacts continue: their admittances (retuned below) and the contact memory.
        old_set, new_set = self._contact_set, fresh._contact_set
        for name in ("_active", "_memory", "_upstream"):
            if name in vars(old_set):
                setattr(new_set, name, getattr(old_set, name))
        rule, params = new.contact_release, fresh._p
        for active in new_set._active:
            active.admittance.retune(
                params.contact_mass,
                params.contact_damping,
                rule.force_threshold,
                rule.hold_time,
                rule.release_speed,
            )
        self.__dict__.update(fresh.__dict__)

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Forget every state: EE velocity, filters, ``k_h`` estimate, contacts, goal, and the
        solver's warm starts. Afterwards the controller behaves exactly like a fresh one."""
        self._solver.reset()
        self._target_memo = None
        self._ee.reset()
        self._contact_set.reset()
        self._last_command: np.ndarray | None = None
        self._windup: tuple[np.ndarray, np.ndarray] | None = None
        self._goal: Goal | None = None
        self._latched: np.ndarray | None = None

    @property
    def ee_velocity_state(self) -> np.ndarray:
        """The EE admittance velocity state ``ṗ`` (copy)."""
        return self._ee.velocity.copy()

    @property
    def active_contacts(self) -> tuple[int, ...]:
        return self._contact_set.links

    @property
    def solver(self) -> SafetySolver:
        """The safety-priority solver this controller holds (built once, from the config)."""
        return self._solver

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
            q: measured joint positions (n).
            qdot: measured joint velocities (n).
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
        if not isinstance(contacts, (tuple, list)):
            contacts = _contact_sequence(contacts)
        reports, new_links = self._resolve(contacts) if contacts else ({}, None)
        # Every input is valid: only now may the memos learn from it.
        if memo is not None:
            self._target_memo = memo
        if new_links:
            self._link_index.update(new_links)

        # Kinematics: touches the robot's data only.
        robot.update(q)
        J = robot.ee_jacobian()
        if self._held_list:
            J[:, self._held_list] = 0.0
        latched = self._latched
        if autonomous:
            assert goal is not None  # parsed above: autonomous mode requires a target
            placement = robot.ee_placement()
            same_goal = goal is self._goal or goal.same_as(self._goal)
            if m == 6 and goal.rotation is None and not (same_goal and latched is not None):
                latched = placement.rotation.copy()
            error = goal_error(robot, placement, goal, latched)
        else:
            error = self._zeros

        # ---- from here on the state changes (a non-finite state is rolled back).
        ee = self._ee.step(force, self._period * (J @ qdot), error if autonomous else None, task)
        previous_goal = (self._goal, self._latched)
        if autonomous:
            self._goal, self._latched = goal, latched
        velocity = ee.velocity
        if self._windup is not None and task is None:
            velocity = self._ee.hold_back(*self._windup)

        contact_set = self._contact_set
        if cfg.react_to_contacts and (reports or not contact_set.idle):
            saved = contact_set.snapshot()
            tick = contact_set.update(reports, qdot, self._last_command)
            if not all(math.isfinite(float(c.v_contact @ c.v_contact)) for c in tick.contacts):
                contact_set.restore(saved)
                self._ee.undo()
                if autonomous:
                    self._goal, self._latched = previous_goal
                raise NonFiniteStateError(
                    "tick rejected and rolled back: a contact admittance state would become "
                    "non-finite"
                )
            states, problem_contacts = tick.states, tick.contacts
            rows, rhs = tick.rows, tick.rhs
            normal_rows, normal_lower = tick.normal_rows, tick.normal_lower
            faults += tick.faults
            remembered = tick.remembered
            memory_rows, memory_lower = tick.memory_rows, tick.memory_lower
        else:
            states, problem_contacts, remembered = (), (), 0
            memory_rows = memory_lower = None
            rows, rhs, normal_rows, normal_lower = self._no_rows, self._no_rhs, None, None
        lower, upper = self._bounds(q) if cfg.joint_limits else (None, None)
        if not cfg.contact_safety.enforce_rows or (
            normal_rows is not None and not normal_rows.shape[0]
        ):
            normal_rows = normal_lower = None
        problem = SafetyProblem.trusted(
            J,
            velocity,
            problem_contacts,
            rows,
            rhs,
            self._eps,
            lower,
            upper,
            normal_rows,
            normal_lower,
        )
        limiter, pfl = self.power_force_limiter, None
        if limiter is None:
            result = self._solver.solve(problem)
        else:
            # Power-and-force limiting scales the task only (never the reaction); the EE
            # state keeps the scaled velocity, so that it does not wind up while held.
            def solve_scaled(scale: float):
                if scale == 1.0:
                    return self._solver.solve(problem)
                return self._solver.solve(
                    SafetyProblem.trusted(
                        J,
                        scale * velocity,
                        problem_contacts,
                        rows,
                        rhs,
                        self._eps,
                        lower,
                        upper,
                        normal_rows,
                        normal_lower,
                    )
                )

            result, pfl, scale = limiter.limit(q, solve_scaled)
            if scale < 1.0:
                velocity = scale * velocity
                self._ee.hold_velocity(velocity)
        if memory_rows is not None and memory_rows.shape[0]:
            # The contact memory holds for every method: where a remembered point would go
            # too fast the task (never the reaction) is slowed (docs/safety_model.md).
            def solve_memory(scale: float, base: np.ndarray = velocity):
                return self._solver.solve(
                    SafetyProblem.trusted(
                        J,
                        scale * base,
                        problem_contacts,
                        rows,
                        rhs,
                        self._eps,
                        lower,
                        upper,
                        normal_rows,
                        normal_lower,
                    )
                )

            result, memory_scale = govern_task(memory_rows, memory_lower, result, solve_memory)
            if memory_scale < 1.0:
                velocity = memory_scale * velocity
                self._ee.hold_velocity(velocity)
        self._last_command = result.qdot
        limited = result.task_residual > WINDUP_TOLERANCE
        self._windup = (velocity.copy(), J @ result.qdot) if limited else None
        return Command(
            qdot=result.qdot,
            mode=mode,
            ee_velocity=velocity.copy(),
            heaviside=int(autonomous),
            delta=ee.delta,
            damping=ee.damping,
            intention_damping=ee.intention_damping,
            reference_damping=ee.reference_damping,
            critical_damping=ee.critical_damping,
            stability_damping=ee.stability_damping,
            stiffness=ee.stiffness,
            human_stiffness=ee.human_stiffness,
            goal_error=np.array(error),
            contacts=states,
            solve=result,
            sensor_faults=faults,
            remembered_points=remembered,
            ee_state_limited=limited,
            tank_energy=ee.tank_energy,
            power_force_limit=pfl,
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


def _contact_sequence(contacts: object) -> Sequence[Contact]:
    """A lone :class:`Contact` or any iterable of them as a tuple; ``ValueError`` otherwise."""
    if isinstance(contacts, Contact):
        return (contacts,)
    if isinstance(contacts, (str, bytes)) or not hasattr(contacts, "__iter__"):
        raise ValueError(
            f"contacts must be a sequence of wbc.Contact, got {type(contacts).__name__}"
        )
    return tuple(contacts)


def _snapshot(target: object) -> object:
    """The values of an array or SE3 target (to tell an unchanged goal cheaply), else None.

    An SE3 snapshot is a copy, compared with Pinocchio's exact ``==`` (cheap: benchmarks/README.md).
    """
    if isinstance(target, np.ndarray):
        return target.tolist()
    if isinstance(target, pin.SE3):
        return target.copy()
    return None
