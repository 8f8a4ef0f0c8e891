"""QP failures inside the controller's tick: reported, ``kkt`` fallback, always a safe command.

The solver options travel through ``ControllerConfig.solver_options`` to ``make_solver``. The
policy under test (:mod:`wbc.solvers`): a QP that does not return ``SOLVED`` (iteration or
time limit, infeasible), raises, or returns a solution off the hard constraint by more than
``constraint_tol`` is reported in ``Command.solve`` (``status="fallback"``, ``fallback=True``,
``requested_method`` kept, ``message`` says why) and the ``kkt`` closed form provides the
command, scaled into the joint bounds. If even that is not finite, the command is zero
(``status="stopped"``).
"""

from __future__ import annotations

import numpy as np
import pytest

import wbc
from wbc.solvers.closed_form import KKTSolver
from wbc.solvers.hard_soft import Attempt, HardSoftProblem
from wbc.solvers.solve import solver_class

PLANAR = wbc.load_robot("planar4")
PANDA = wbc.load_robot("panda")
Q_PLANAR = np.array([0.3, 0.6, -0.4, 0.5])
Q_PANDA = np.array([0.1, 0.5, 0.2, -1.5, 0.3, 1.2, 0.4])
PUSH = wbc.Contact(2, [0.0, 10000.0, 0.0])
#: The 10 kN push is beyond the default sensor-plausibility limit (a fault, not a force):
#: these solver tests raise the limit to exercise the infeasible solve itself.
TRUST_PUSH = wbc.ContactSafetyConfig(force_limit=1e5)

FORCED_FAILURES = [
    ("osqp", {"max_iter": 1, "polishing": False}, "OSQP status"),
    ("osqp", {"time_limit": 1e-9}, "OSQP status"),
    ("proxsuite", {"max_iter": 1}, "ProxSuite status"),
    # A loose solve that the acceptance check rejects: off the contact by more than 1e-12.
    (
        "osqp",
        {"eps_abs": 1e-2, "eps_rel": 1e-2, "polishing": False, "constraint_tol": 1e-12},
        "hard-constraint residual",
    ),
]


def ticks(robot: wbc.Robot, q: np.ndarray, count: int = 5):
    """Inputs of a few ticks with a contact (link 2 for planar4, link 4 for the Panda)."""
    link = 2 if robot.kind == "planar" else 4
    for k in range(count):
        force = np.array([20.0 + k, -10.0, 5.0])
        # At the equivalent point: a point-less contact also holds its link's proximal end,
        # which conflicts with the exact admittance here, and a QP that the hard constraint
        # alone shows infeasible is not run at all (so could not fail as forced).
        point = robot.equivalent_point(link, q=q + 0.01 * k)
        yield {
            "q": q + 0.01 * k,
            "qdot": np.full(robot.nv, 0.05),
            "contacts": [wbc.Contact(link, force, point=point)],
            "task_velocity": np.full(robot.m, 0.1),
        }


def assert_safe(robot: wbc.Robot, command: wbc.Command) -> None:
    assert np.all(np.isfinite(command.qdot))
    assert np.all(np.abs(command.qdot) <= robot.velocity_limit + 1e-9)


@pytest.mark.parametrize(
    ("robot", "q"), [(PLANAR, Q_PLANAR), (PANDA, Q_PANDA)], ids=["planar4", "panda"]
)
@pytest.mark.parametrize(("method", "options", "reason"), FORCED_FAILURES)
def test_forced_qp_failure_in_the_tick_is_reported_and_kkt_is_used(
    robot, q, method, options, reason
):
    failing = wbc.UnifiedController(
        robot, wbc.ControllerConfig(method=method, solver_options=options)
    )
    exact = wbc.UnifiedController(robot, wbc.ControllerConfig(method="kkt"))
    for inputs in ticks(robot, q):
        command, reference = failing.step(**inputs), exact.step(**inputs)
        result = command.solve
        assert result.status == "fallback" and result.fallback
        # kkt's closed form, or (where it misses a bound) the lexicographic solve kkt itself
        # gives on this tick.
        assert result.method == reference.solve.method in ("kkt", "lexicographic")
        assert result.requested_method == method
        assert f"{method} failed" in result.message and reason in result.message
        assert_safe(robot, command)
        # The fallback is the kkt closed form itself, bit for bit (same problem, same SVD) on
        # the same code path. On the compiled backend the kkt controller's tick may run in
        # the core's one-call tick while the QP's fallback runs the Python tick: round-off.
        if command.backend == reference.backend:
            np.testing.assert_array_equal(command.qdot, reference.qdot)
            assert result.contact_residual == reference.solve.contact_residual
        else:
            np.testing.assert_allclose(command.qdot, reference.qdot, rtol=1e-10, atol=1e-12)
            assert abs(result.contact_residual - reference.solve.contact_residual) <= 1e-12


@pytest.mark.parametrize("method", ["osqp", "proxsuite"])
def test_contact_infeasible_with_the_velocity_limits_falls_back_within_them(method):
    # A 10 kN push on link 2: its admittance asks the joint-3 origin for ~10 m/s, beyond what
    # 6 rad/s on joints 1 and 2 can give (< 0.8 m · 6 + 0.4 m · 6 = 7.2 m/s): infeasible.
    # Without the time budget, so that the solver's own verdict is reported whatever the
    # machine's load (the budget's fallback is tested in test_robustness_time_budget.py).
    config = wbc.ControllerConfig(
        method=method, solver_options={"time_budget": None}, contact_safety=TRUST_PUSH
    )
    ctrl = wbc.UnifiedController(PLANAR, config)
    command = ctrl.step(Q_PLANAR, np.zeros(4), contacts=[PUSH])
    result = command.solve
    # The QP reports infeasibility; the fallback keeps the limits and misses the contact by
    # the least squares it can: reported as such, never "solved".
    assert result.fallback and result.status == "contact_relaxed"
    assert result.method == "lexicographic" and result.relaxed_level == "contact"
    assert "infeasible" in result.message.lower()
    assert_safe(PLANAR, command)
    # Least squares within the limits: no worse than the direction-keeping uniform scaling.
    velocity = command.contacts[0].velocity
    J_star, _ = PLANAR.contact_jacobian(2, q=Q_PLANAR)
    moved = J_star[:2] @ command.qdot
    assert moved @ velocity[:2] > 0.0  # still reacting along the admittance velocity
    free = wbc.UnifiedController(
        PLANAR, wbc.ControllerConfig(method="kkt", joint_limits=False, contact_safety=TRUST_PUSH)
    )
    unbounded = free.step(Q_PLANAR, np.zeros(4), contacts=[PUSH]).qdot
    uniform = unbounded / np.max(np.abs(unbounded) / PLANAR.velocity_limit)
    assert (
        np.linalg.norm(moved - velocity[:2])
        <= np.linalg.norm(J_star[:2] @ uniform - velocity[:2]) + 1e-9
    )


@pytest.mark.parametrize("method", ["kkt", "paper"])
def test_closed_forms_scale_the_same_infeasible_contact(method):
    ctrl = wbc.UnifiedController(
        PLANAR, wbc.ControllerConfig(method=method, contact_safety=TRUST_PUSH)
    )
    command = ctrl.step(Q_PLANAR, np.zeros(4), contacts=[PUSH])
    assert command.solve.status == "contact_relaxed" and not command.solve.fallback
    assert command.solve.relaxed_level == "contact"
    assert_safe(PLANAR, command)


def crashing_qp(method: str, **options: object) -> wbc.solvers.SafetySolver:
    """Fault injection through the public seam: a ``method`` solver whose QP library raises
    (its attempt, ``_solve``, is the subclass hook of :class:`~wbc.solvers.base.SafetySolver`)."""

    class CrashingQP(solver_class(method)):  # type: ignore[misc]
        def _solve(self, problem: wbc.SafetyProblem, hard_soft: HardSoftProblem) -> Attempt:
            raise RuntimeError("simulated solver crash")

    return CrashingQP(**options)


@pytest.mark.parametrize("method", ["osqp", "proxsuite"])
def test_solver_exception_in_the_tick_is_a_reported_fallback(method):
    config = wbc.ControllerConfig(method=method)
    ctrl = wbc.UnifiedController(PANDA, config, solver=crashing_qp(method))
    for inputs in ticks(PANDA, Q_PANDA, 2):
        command = ctrl.step(**inputs)
        assert command.solve.status == "fallback"
        assert "simulated solver crash" in command.solve.message
        assert_safe(PANDA, command)


@pytest.mark.parametrize("method", ["osqp", "proxsuite"])
def test_a_failing_tick_does_not_poison_the_next(method):
    # The 10 kN push makes the first ticks infeasible; once the contact admittance has slowed
    # the point (C_c/M_c = 100 /s) the same live solver solves again, contact exact.
    ctrl = wbc.UnifiedController(
        PLANAR, wbc.ControllerConfig(method=method, contact_safety=TRUST_PUSH)
    )
    statuses = []
    for k in range(40):
        contact = PUSH if k == 0 else wbc.Contact(2, [0.0, 5.0, 0.0])
        command = ctrl.step(Q_PLANAR, np.zeros(4), contacts=[contact])
        statuses.append(command.solve.status)
        assert_safe(PLANAR, command)
    assert statuses[0] == "contact_relaxed"
    assert statuses[-1] == "solved" and command.solve.contact_residual <= 1e-6
    recovered = statuses.index("solved")
    assert all(s == "solved" for s in statuses[recovered:])


def broken_closed_forms(method: str, **options: object) -> wbc.solvers.SafetySolver:
    """Fault injection through the public seam: a ``method`` solver whose closed-form path
    (``fast_solve``, which the kkt fallback and Eq. 47 without contact try first) gives NaN."""

    class BrokenClosedForms(solver_class(method)):  # type: ignore[misc]
        def fast_solve(self, A: np.ndarray, *args: object) -> np.ndarray:
            return np.full(A.shape[1], np.nan)

    return BrokenClosedForms(**options)


class NonFiniteKKT(KKTSolver):
    """A ``kkt`` solver whose attempt gives NaN while ``broken`` is set."""

    broken = True

    def _solve(self, problem: wbc.SafetyProblem, hard_soft: HardSoftProblem) -> Attempt:
        if self.broken:
            return Attempt(np.full(problem.n, np.nan))
        return super()._solve(problem, hard_soft)


@pytest.mark.parametrize("method", ["osqp", "proxsuite"])
def test_qp_failure_with_a_non_finite_fallback_stops(method):
    # Both the QP (iteration limit) and its kkt fallback fail: the documented last resort is
    # a zero command, status "stopped".
    config = wbc.ControllerConfig(method=method, solver_options={"max_iter": 1})
    ctrl = wbc.UnifiedController(PANDA, config, solver=broken_closed_forms(method, max_iter=1))
    for inputs in ticks(PANDA, Q_PANDA, 2):
        command = ctrl.step(**inputs)
        assert command.solve.status == "stopped" and command.solve.method == "stop"
        assert command.solve.fallback
        np.testing.assert_array_equal(command.qdot, np.zeros(7))
        assert "stopped" in command.solve.message and "failed" in command.solve.message


def test_closed_form_that_cannot_be_finite_stops():
    solver = NonFiniteKKT()
    ctrl = wbc.UnifiedController(PANDA, wbc.ControllerConfig(method="kkt"), solver=solver)
    command = ctrl.step(**next(ticks(PANDA, Q_PANDA, 1)))
    assert command.solve.status == "stopped"
    np.testing.assert_array_equal(command.qdot, np.zeros(7))
    # The stop is per tick: the controller's state stays finite and usable.
    solver.broken = False
    again = ctrl.step(**next(ticks(PANDA, Q_PANDA, 1)))
    assert again.solve.status in ("solved", "scaled")
    assert np.all(np.isfinite(again.qdot)) and np.any(again.qdot != 0.0)


def test_no_contact_tick_that_cannot_be_finite_stops():
    ctrl = wbc.UnifiedController(
        PLANAR, wbc.ControllerConfig(method="kkt"), solver=broken_closed_forms("kkt")
    )
    with np.errstate(invalid="ignore"):
        command = ctrl.step(Q_PLANAR, np.zeros(4), task_velocity=[0.1, 0.0])
    assert command.solve.status == "stopped"
    np.testing.assert_array_equal(command.qdot, np.zeros(4))


def test_a_solver_that_does_not_match_the_config_is_refused():
    with pytest.raises(ValueError, match="does not match the config"):
        wbc.UnifiedController(PANDA, wbc.ControllerConfig(method="osqp"), solver=NonFiniteKKT())
    with pytest.raises(ValueError, match="does not match the config"):
        wbc.UnifiedController(
            PANDA, wbc.ControllerConfig(method="kkt", priority="task"), solver=NonFiniteKKT()
        )
    with pytest.raises(ValueError, match="SafetySolver"):
        wbc.UnifiedController(PANDA, solver="kkt")  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("method", "options"),
    [
        ("osqp", {"no_such_setting": 1}),
        ("proxsuite", {"no_such_setting": 1}),
        ("kkt", {"max_iter": 3}),
        ("osqp", {"constraint_tol": -1.0}),
        ("simplex", {}),
    ],
)
def test_bad_solver_options_fail_at_construction_not_in_a_tick(method, options):
    config = wbc.ControllerConfig(method=method, solver_options=options)
    with pytest.raises(ValueError):
        wbc.UnifiedController(PLANAR, config)


@pytest.mark.parametrize("method", ["osqp", "proxsuite"])
def test_a_feasible_tick_after_an_infeasible_one_solves_like_a_fresh_solver(method):
    # Regression: ProxSuite warm-started the next tick from the iterates of an infeasible
    # solve and then failed (14 000 iterations) or, in the fuzz, spun for 10⁷ iterations.
    J = PANDA.ee_jacobian(Q_PANDA)
    rows = [PANDA.contact_jacobian(link) for link in (4, 6, 7)]
    bound = PANDA.velocity_limit

    def problem(v_contact):
        return wbc.SafetyProblem(
            J,
            np.full(6, 0.1),
            [r for r, _ in rows],
            [u for _, u in rows],
            [(0, 1, 2)] * 3,
            [np.array(v_contact)] * 3,
            qdot_lower=-bound,
            qdot_upper=bound,
        )

    live = wbc.make_solver(method)
    assert live.solve(problem([0.1, 0.0, 0.0])).status == "solved"
    infeasible = live.solve(problem([1e9, 0.0, 0.0]))
    assert infeasible.fallback and infeasible.status == "contact_relaxed"
    after = live.solve(problem([0.1, 0.05, 0.0]))
    fresh = wbc.make_solver(method).solve(problem([0.1, 0.05, 0.0]))
    assert after.status == "solved", after.message
    assert after.iterations <= 2 * fresh.iterations + 50
    np.testing.assert_allclose(after.qdot, fresh.qdot, atol=1e-6)
