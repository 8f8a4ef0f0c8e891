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
``Command.sensor_faults``; an EE one holds the EE motion that tick (``Command.ee_held``,
docs/safety_model.md).

Size: about 410 lines, over the ~300 of the other modules, because the stages that change
the controller's state are methods of the one object that holds it (the EE admittance, the
contact set, the solver and its warm starts, the goal latch, the anti-windup record, the
governor's last task scale), which
:meth:`update_config` carries over; each reads on one screen. What does not need the state
lives apart: the input checks (:mod:`.inputs`), the live changes (:mod:`.live_update`), the
contact set (:mod:`.contact_set`), the goal (:mod:`.goal`), the per-axis constants
(:mod:`.parameters`), the bounds (:mod:`.bounds`), the solve (:mod:`.solve_stage`) and the
``Command`` (:mod:`.command`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from wbc.admittance.ee_admittance import EEAdmittance, EEAdmittanceOutput, NonFiniteStateError
from wbc.compiled.backend import COMPILED, effective_backend
from wbc.compiled.robot_view import CompiledRobot
from wbc.compiled.solver_hook import use_compiled_fast_solve
from wbc.controller.bounds import JointVelocityBounds
from wbc.controller.chain_solve import ChainReduction
from wbc.controller.command import Command, tick_command
from wbc.controller.compiled_contact import contacts_supported
from wbc.controller.compiled_tick import CompiledTick, config_decline, declined_label
from wbc.controller.config import ControllerConfig
from wbc.controller.contact import Contact
from wbc.controller.contact_set import ContactSet, ContactTick
from wbc.controller.goal import Goal, tracked_goal
from wbc.controller.inputs import MODES, InputChecks, TickInputs
from wbc.controller.live_update import adopt_robot_view, live_config
from wbc.controller.parameters import AxisParameters, check_euler, ee_parameters
from wbc.controller.solve_stage import SolveSettings, checked_solver, solve_tick
from wbc.errors import InvalidInputError
from wbc.joint_rules import held_joints, mimic_followers
from wbc.robot import Robot
from wbc.safety.limiter import PowerForceLimiter, PowerForceLimitReport
from wbc.solvers import SafetyResult, SafetySolver

__all__ = ["MODES", "WINDUP_TOLERANCE", "UnifiedController"]

#: State (besides the EE admittance's) that update_config carries over to the new parameters.
_KEPT_STATE = (
    "_goal",
    "_latched",
    "_solver",
    "chain_reduction",  # decided with the solver (a given one: none)
    "_link_index",
    "_last_command",
    "_windup",
    "_governor_scale",
)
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
        solver: the :class:`~wbc.solvers.SafetySolver` to use instead of the one
            ``make_solver`` builds from the config, e.g. a subclass of a wbc method with a
            hook overridden (a custom linear-algebra path, or fault injection in tests:
            ``fast_solve`` or the method's attempt ``_solve``). Its ``method`` and
            ``priority`` must match the config's; ``config.solver_options`` are not applied
            to it (it carries its own). It is kept across :meth:`update_config`.

    Raises:
        ValueError: an invalid robot, config or solver.
    """

    def __init__(
        self,
        robot: Robot,
        config: ControllerConfig | None = None,
        solver: SafetySolver | None = None,
    ) -> None:
        if not isinstance(robot, Robot):
            raise InvalidInputError(f"robot must be a wbc.Robot, got {type(robot).__name__}")
        cfg = ControllerConfig() if config is None else config
        if not isinstance(cfg, ControllerConfig):
            raise InvalidInputError(f"config must be a ControllerConfig, got {type(cfg).__name__}")
        #: The backend running the tick's kernels (``config.backend``, or ``"python"`` with
        #: a warning where the compiled core is not built: :mod:`wbc.compiled.backend`).
        self.backend = effective_backend(cfg.backend)
        compiled = self.backend == COMPILED
        # Its own pinocchio.Data: `robot.data` is scratch space (see Robot.with_own_data).
        self.robot = CompiledRobot.from_robot(robot) if compiled else robot.with_own_data()
        self.config = cfg
        self._p = params = AxisParameters.build(robot, cfg)
        m, T = robot.m, cfg.period
        self._period = T
        self._m = m
        self._ee = EEAdmittance(ee_parameters(params, cfg))
        check_euler(cfg, params)
        self._bounds = JointVelocityBounds(robot, T, cfg.limit_recovery_speed)
        # Held joints (wbc.joint_rules) get zero Jacobian columns: no method asks them to move.
        self._held = held_joints(robot.model, mimic_followers(robot.urdf_path))[0]
        self._held_list = self._held.tolist()
        self._solver = checked_solver(solver, cfg)
        if compiled and solver is None:  # a given solver keeps its own fast_solve hook
            use_compiled_fast_solve(self._solver)
        #: ``config.chain_reduction``: the kkt solve on the chains to the EE and the
        #: contacts, where exact (``None``: off, or nothing to drop, or a given solver).
        self.chain_reduction = (
            ChainReduction(robot, self._held)
            if cfg.chain_reduction and ChainReduction.wanted(robot, cfg.method, solver is not None)
            else None
        )
        pfl = cfg.power_force_limiting
        #: ISO/TS 15066 speed limiting (``set_direction`` tells it where the person is).
        self.power_force_limiter = None if pfl is None else PowerForceLimiter(self.robot, pfl)
        # Per-tick constants, built once (the tick only reads them).
        self._n = robot.nv
        self._zeros = np.zeros(m)
        self._no_contacts = ContactTick.empty(robot.nv)
        contact_index, axes = params.contact_selection()
        self._solve_settings = SolveSettings.of(cfg, axes.size)
        self._link_index: dict[int | str, int] = {}
        self._contact_set = ContactSet(
            self.robot,
            cfg,
            params.contact_mass,
            params.contact_damping,
            contact_index,
            axes,
            self._held_list,
        )
        self._inputs = InputChecks(self.robot, cfg.contact_safety.force_limit)
        # The one-call tick (wbc.controller.compiled_tick): None on the Python backend; on
        # the compiled one, the reason the config declines it (every tick then runs in
        # Python), or the tick.
        self._tick: CompiledTick | None = None
        self._declined = config_decline(self, solver is not None) if compiled else None
        if compiled and self._declined is None:
            self._tick = CompiledTick(self, WINDUP_TOLERANCE)
        self._tick_contacts = contacts_supported(cfg)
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

        Only :data:`~wbc.controller.live_update.LIVE_FIELDS` and, of ``cooperative``,
        :data:`~wbc.controller.live_update.LIVE_COOPERATIVE_FIELDS` may
        change; the rest (period, method, priority, solver options, regularisation, masses,
        discretisation, the ``k_h`` estimator and stability-table parameters) need a new
        controller. Not thread-safe: call it from the thread that calls :meth:`step`.

        Raises:
            ValueError: an invalid value (naming the field) or a field that cannot change
                live; the controller is then unchanged.
        """
        new = live_config(self.config, config, changes)
        # A controller for the new config, built aside: any error leaves this one untouched.
        fresh = UnifiedController(self.robot, new)
        if self._tick is not None:
            self._tick.release(self)  # the state, back in the Python objects
        # Everything must keep reading this controller's robot view (its Data is what step
        # updates), not the view the new controller made for itself.
        adopt_robot_view(fresh, self.robot)
        if fresh._tick is not None:  # its one-call tick on this view's kinematics too
            fresh._tick = CompiledTick(fresh, WINDUP_TOLERANCE)
        fresh._ee.restore(self._ee.snapshot())  # ṗ, the ḟ filter, the k_h estimate
        for name in _KEPT_STATE:
            if name in vars(self):
                setattr(fresh, name, getattr(self, name))
        # The contacts continue: their admittances (retuned) and the contact memory.
        fresh._contact_set.continue_from(self._contact_set)
        self.__dict__.update(fresh.__dict__)

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Forget every state: EE velocity, filters, ``k_h`` estimate, contacts, goal, and the
        solver's warm starts. Afterwards the controller behaves exactly like a fresh one."""
        if self._tick is not None:
            self._tick.owned = False  # the Python objects hold the (fresh) state
            self._tick._core.reset_solver()  # the core's QP solvers start cold, as Python's
        self._solver.reset()
        self._ee.reset()
        self._contact_set.reset()
        self._last_command: np.ndarray | None = None
        self._windup: tuple[np.ndarray, np.ndarray] | None = None
        self._goal: Goal | None = None
        self._latched: np.ndarray | None = None
        # The last tick's governor scale: the rise bound lets the next one rise from it.
        self._governor_scale = 1.0

    @property
    def ee_velocity_state(self) -> np.ndarray:
        """The EE admittance velocity state ``ṗ`` (copy)."""
        if self._tick is not None and self._tick.owned:
            return self._tick.velocity_state()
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
            ValueError: unknown mode, NaN/inf, magnitudes beyond
                :data:`~wbc.controller.inputs.MAGNITUDE_LIMIT` or
                wrong shapes, unknown link, a link reported twice, or a missing target in
                autonomous mode. The state is then unchanged.
        """
        fast = self._tick
        reason: str | None
        if fast is not None:  # the one-call tick, unless it declines (before acting)
            command = fast.run(self, q, qdot, ee_force, contacts, mode, target, task_velocity)
            if command is not None:
                return command
            reason = fast.reason
        else:
            reason = self._declined
        inputs = (q, qdot, ee_force, contacts, mode, target, task_velocity)
        # The stages of the module docstring, in order.
        tick = self._inputs(self._link_index, *inputs)  # 1
        J, error, latched = self._kinematics(tick)  # 2
        # ---- from here on the state changes (a non-finite state is rolled back).
        previous_goal = (self._goal, self._latched)
        ee, velocity = self._ee_admittance(tick, J, error, latched)  # 3 (and 6's hold-back)
        reaction = self._contact_reaction(tick, previous_goal)  # 4
        bounds = self._bounds(tick.q) if self.config.joint_limits else (None, None)  # 5
        result, velocity, pfl, governor = self._solve(J, velocity, reaction, bounds, tick.q)  # 5
        limited = self._anti_windup(J, velocity, result)  # 6, for the next tick
        backend = self.backend if reason is None else declined_label(reason)
        return tick_command(
            tick, ee, velocity, error, reaction, result, limited, pfl, governor, backend
        )

    # ------------------------------------------------------------------ stages
    def _kinematics(self, tick: TickInputs) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """Stage 2: ``J`` (held joints zeroed), the goal error and the latched EE rotation.

        Touches the robot's data only. A 6-D goal without a rotation holds the EE rotation
        latched when the goal was first given (docs/conventions.md).
        """
        robot = self.robot
        robot.update(tick.q)
        J = robot.ee_jacobian()
        if self._held_list:
            J[:, self._held_list] = 0.0
        if not tick.autonomous:
            return J, self._zeros, self._latched
        assert tick.goal is not None  # parsed in stage 1: autonomous mode requires a target
        return J, *tracked_goal(robot, tick.goal, self._goal, self._latched)

    def _ee_admittance(
        self, tick: TickInputs, J: np.ndarray, error: np.ndarray, latched: np.ndarray | None
    ) -> tuple[EEAdmittanceOutput, np.ndarray]:
        """Stage 3: the EE admittance (Eqs. 44–46) gives ``ṗ_o``; the goal is latched.

        After a tick whose solve held the task back, the anti-windup (stage 6) keeps only the
        part of the new velocity that does not widen the gap to what was executed.
        """
        displacement = self._period * (J @ tick.qdot)
        if tick.faults:  # the EE force sample is a sensor fault: hold the EE (no motion)
            ee = self._ee.hold(displacement)
            if tick.autonomous:
                self._goal, self._latched = tick.goal, latched
            return ee, ee.velocity
        ee = self._ee.step(
            force=tick.force,
            displacement=displacement,
            error=error if tick.autonomous else None,
            task=tick.task,
            commanded=None
            if self._last_command is None
            else self._period * (J @ self._last_command),
        )
        if tick.autonomous:
            self._goal, self._latched = tick.goal, latched
        if self._windup is not None and tick.task is None:
            return ee, self._ee.hold_back(*self._windup)
        return ee, ee.velocity

    def _contact_reaction(
        self, tick: TickInputs, previous_goal: tuple[Goal | None, np.ndarray | None]
    ) -> ContactTick:
        """Stage 4: the contact set's rows, or none (it is idle, or contacts are ignored).

        A contact admittance state that would become non-finite rolls the whole tick back
        (contact set, EE admittance, goal) and raises :class:`NonFiniteStateError`.
        """
        contact_set = self._contact_set
        if not (self.config.react_to_contacts and (tick.reports or not contact_set.idle)):
            return self._no_contacts
        saved = contact_set.snapshot()
        reaction = contact_set.update(tick.reports, tick.qdot, self._last_command)
        if not all(math.isfinite(float(c.v_contact @ c.v_contact)) for c in reaction.contacts):
            contact_set.restore(saved)
            self._ee.undo()
            if tick.autonomous:
                self._goal, self._latched = previous_goal
            raise NonFiniteStateError(
                "tick rejected and rolled back: a contact admittance state would become non-finite"
            )
        return reaction

    def _solve(
        self,
        J: np.ndarray,
        velocity: np.ndarray,
        reaction: ContactTick,
        bounds: tuple[np.ndarray | None, np.ndarray | None],
        q: np.ndarray,
    ) -> tuple[SafetyResult, np.ndarray, PowerForceLimitReport | None, tuple[float, float]]:
        """Stage 5 (:func:`wbc.controller.solve_stage.solve_tick`): the safety-priority solve,
        under power-and-force limiting if configured, the contact memory held. Where the task
        was scaled, the EE state keeps the scaled velocity, so that it does not wind up.
        Returns the governor's scale and the rise bound's ceiling with the result; the scale
        is kept for the next tick's bound."""
        solved = solve_tick(
            self._solver,
            self.power_force_limiter,
            self._solve_settings,
            J,
            velocity,
            reaction,
            bounds,
            q,
            self.chain_reduction,
            self._governor_scale,
        )
        if solved.held:
            self._ee.hold_velocity(solved.velocity)
        self._governor_scale = solved.governor_scale
        governor = (solved.governor_scale, solved.ceiling)
        return solved.result, solved.velocity, solved.power_force_limit, governor

    def _anti_windup(self, J: np.ndarray, velocity: np.ndarray, result: SafetyResult) -> bool:
        """Stage 6: remember the command, and whether the solve held the EE task back."""
        self._last_command = result.qdot
        executed = J @ result.qdot
        self._ee.sent(executed)  # the tank's balance compares it with the motion it produces
        limited = result.task_residual > WINDUP_TOLERANCE
        self._windup = (velocity.copy(), executed) if limited else None
        return limited

    def joint_velocity_bounds(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The joint velocity bounds ``(lower, upper)`` the tick gives the solve at ``q``.

        The ones of stage 5 when ``joint_limits`` is on
        (:class:`~wbc.controller.bounds.JointVelocityBounds`); ``q`` is checked like
        :meth:`step`'s.
        """
        return self._bounds(self._inputs.vector(q, "q", self._n))
