"""Limits exactly as promised, and a bounded worst-case tick.

* Every command of a QP method is within its velocity bounds bit for bit (an accepted QP
  solution is projected into the box; the closed forms' scaling is projected too).
* OSQP and ProxSuite have a default time budget per tick; past it the solve stops at the next
  chunk boundary and the tick falls back to ``kkt`` (reported). The clock is read only between
  chunks: a tick that converges within its first chunk never depends on timing. No timed
  assertion here: a budget of 1e-9 s is "already spent" at the first look at the clock.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import wbc
from wbc.controller.parameters import joint_bounds
from wbc.defaults import DEFAULT_PERIOD
from wbc.solvers.qp import DEFAULT_TIME_BUDGET

PLANAR = wbc.load_robot("planar4")
PANDA = wbc.load_robot("panda")
T = DEFAULT_PERIOD  # the controller's default T_s
Q_PLANAR = np.array([0.3, 0.6, -0.4, 0.5])
#: Asks ~100 m/s of link 3: infeasible within the velocity limits, though the equality (two
#: rows on three joints) fixes no joint and no row, so only the QP can find that out.
HUGE_PUSH = wbc.Contact(3, [1e5, -6e4, 0.0])
#: The same on link 2: its two rows fix joints 1 and 2, beyond their limits.
FIXED_PUSH = wbc.Contact(2, [1e5, -6e4, 0.0])
#: The push is beyond the default sensor-plausibility limit: these tests trust it.
TRUST = wbc.ContactSafetyConfig(force_limit=1e6)
CONTROLLERS = {
    (robot.name, method): wbc.UnifiedController(robot, wbc.ControllerConfig(method=method))
    for robot in (PLANAR, PANDA)
    for method in ("kkt", "paper", "osqp", "proxsuite")
}


def tick_bounds(robot: wbc.Robot, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The controller's bounds: velocity limits and the position limits over one period,
    pulling back at most at the default ``limit_recovery_speed`` beyond a limit."""
    v_lo, v_hi, p_lo, p_hi = joint_bounds(robot)
    recovery = wbc.ControllerConfig().limit_recovery_speed
    lower = np.minimum(np.maximum(np.minimum((p_lo - q) / T, recovery), v_lo), v_hi)
    upper = np.maximum(np.minimum(np.maximum((p_hi - q) / T, -recovery), v_hi), lower)
    return lower, upper


@settings(max_examples=60, derandomize=True, deadline=None)
@given(
    st.sampled_from(["planar4", "panda"]),
    st.sampled_from(["kkt", "paper", "osqp", "proxsuite"]),
    st.floats(0.0, 1.0),
    st.floats(0.999, 1.0),
    st.floats(-300.0, 300.0),
    st.integers(0, 10**6),
)
def test_every_command_is_within_its_bounds_bit_for_bit(name, method, where, edge, push, seed):
    robot = PLANAR if name == "planar4" else PANDA
    rng = np.random.default_rng(seed)
    lo, hi = robot.position_lower, robot.position_upper
    q = lo + (hi - lo) * rng.uniform(0.0, 1.0, robot.nv)
    q[rng.integers(robot.nv)] = lo[0] + (hi[0] - lo[0]) * edge  # one joint at its limit
    ctrl = CONTROLLERS[(name, method)]
    ctrl.reset()
    link = 1 + int(where * (robot.nv - 1))
    force = rng.uniform(-1.0, 1.0, robot.m) * 50.0
    command = ctrl.step(
        q,
        rng.uniform(-0.5, 0.5, robot.nv),
        ee_force=force,
        contacts=[wbc.Contact(link, [push, -0.5 * push, 0.3 * push])],
    )
    lower, upper = tick_bounds(robot, q)
    assert np.all(command.qdot >= lower) and np.all(command.qdot <= upper)  # no tolerance
    assert np.all(np.abs(command.qdot) <= robot.velocity_limit)


@pytest.mark.parametrize("method", ["osqp", "proxsuite"])
def test_qp_methods_have_a_default_time_budget(method):
    solver = wbc.make_solver(method)
    assert solver.time_budget == DEFAULT_TIME_BUDGET == 2e-3


@pytest.mark.parametrize("method", ["osqp", "proxsuite"])
def test_past_its_budget_an_infeasible_tick_falls_back_after_one_chunk(method):
    ctrl = wbc.UnifiedController(
        PLANAR,
        wbc.ControllerConfig(
            method=method,
            solver_options={"time_budget": 1e-9, "max_iter": 5000},
            contact_safety=TRUST,
        ),
    )
    command = ctrl.step(Q_PLANAR, np.zeros(4), contacts=[HUGE_PUSH])
    result = command.solve
    # The push does not fit the velocity limits: the fallback meets the contact by least
    # squares within them (docs/safety_model.md), reported as such.
    assert result.status == "contact_relaxed" and result.method == "lexicographic"
    assert result.fallback
    if "infeasible" not in result.message:  # OSQP may prove infeasibility within a chunk
        # One chunk, and for OSQP none of the cold retry: no time was left for either.
        assert "time budget" in result.message and "after 1 chunk(s)" in result.message
    lower, upper = tick_bounds(PLANAR, Q_PLANAR)
    assert np.all(command.qdot >= lower) and np.all(command.qdot <= upper)


@pytest.mark.parametrize("method", ["osqp", "proxsuite"])
def test_an_infeasibility_the_contact_equality_alone_shows_is_not_iterated(method):
    # Whatever the budget: the QP is not run, so the result never depends on the clock.
    ctrl = wbc.UnifiedController(
        PLANAR,
        wbc.ControllerConfig(
            method=method, solver_options={"time_budget": 1e-9}, contact_safety=TRUST
        ),
    )
    result = ctrl.step(Q_PLANAR, np.zeros(4), contacts=[FIXED_PUSH]).solve
    assert result.fallback and result.method == "lexicographic"
    assert result.status == "contact_relaxed" and result.iterations is None
    assert f"{method} not run" in result.message and "time budget" not in result.message
    reference = wbc.UnifiedController(
        PLANAR, wbc.ControllerConfig(method="kkt", contact_safety=TRUST)
    ).step(Q_PLANAR, np.zeros(4), contacts=[FIXED_PUSH])
    np.testing.assert_array_equal(result.qdot, reference.qdot)  # kkt's lexicographic solve


def test_without_a_budget_proxsuite_runs_to_its_iteration_limit():
    ctrl = wbc.UnifiedController(
        PLANAR,
        wbc.ControllerConfig(
            method="proxsuite",
            solver_options={"time_budget": None, "max_iter": 400},
            contact_safety=TRUST,
        ),
    )
    result = ctrl.step(Q_PLANAR, np.zeros(4), contacts=[HUGE_PUSH]).solve
    assert result.fallback and result.status == "contact_relaxed"
    assert "time budget" not in result.message
    assert result.iterations >= 400


@pytest.mark.parametrize("method", ["osqp", "proxsuite"])
def test_a_feasible_tick_never_depends_on_the_clock(method):
    # Converged within its first chunk: the clock is never read, even with a spent budget.
    def run(budget):
        ctrl = wbc.UnifiedController(
            PLANAR, wbc.ControllerConfig(method=method, solver_options={"time_budget": budget})
        )
        out = []
        for k in range(50):
            contacts = [wbc.Contact(3, [20.0, -10.0 + k, 0.0])] if k >= 10 else []
            out.append(ctrl.step(Q_PLANAR, np.zeros(4), ee_force=[3.0, 1.0], contacts=contacts))
        return out

    spent, default = run(1e-9), run(DEFAULT_TIME_BUDGET)
    for a, b in zip(spent, default, strict=True):
        assert a.solve.status in ("solved", "scaled") and not a.solve.fallback
        np.testing.assert_array_equal(a.qdot, b.qdot)


@pytest.mark.parametrize("method", ["osqp", "proxsuite"])
@pytest.mark.parametrize("budget", [0.0, -1.0, float("nan"), float("inf"), "fast"])
def test_a_bad_time_budget_is_rejected_at_construction(method, budget):
    with pytest.raises(ValueError, match="time_budget"):
        wbc.UnifiedController(
            PLANAR, wbc.ControllerConfig(method=method, solver_options={"time_budget": budget})
        )


def test_the_worst_case_bench_reports_every_row_it_ran():
    from wbc.bench import worst_case
    from wbc.bench.controller import tick_backends

    rows = worst_case.run(["planar4"], ["kkt", "proxsuite"], ticks=4)
    # Every backend (the compiled one where the core is built), each with every method.
    expected = [("planar4", m, b) for b in tick_backends() for m in ("kkt", "proxsuite")]
    assert [(r.robot, r.method, r.backend) for r in rows] == expected
    assert all(r.worst >= r.p99 >= r.median > 0.0 for r in rows)
    for r in rows:  # infeasible: every QP tick falls back, kkt never
        assert r.fallbacks == (4 if r.method == "proxsuite" else 0), r.label
    text = worst_case.markdown(rows, (1.25, 2.5))
    assert "| planar4 (4) | proxsuite |" in text and "4/4" in text
    assert "load average 1.25 before, 2.50 after" in text
    assert ("| planar4 (4) | kkt, compiled |" in text) == ("compiled" in tick_backends())
