"""The ``kkt`` tick on the chains to the EE and the contacts equals the full tick.

``ControllerConfig(chain_reduction=True)`` solves on :func:`wbc.chains.chain_columns` where
that is exact (:mod:`wbc.controller.chain_solve`). Two controllers that differ only in it get
the same inputs every tick: hypothesis sequences of modes, targets, EE forces and contacts on
any link (with and without a point), from starts anywhere in the limits or beyond one. On
Talos ``q̇`` agrees to 1e-10 relative with the same status, method and residual levels; on the
Panda (its EE chain is every joint) nothing is dropped and the ticks are bit-identical. The
reduction must decline, and the full problem answer, where a bound, a recovery bound or a
row acts outside the chain.
"""

from __future__ import annotations

from functools import cache
from typing import Any

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

import wbc
from wbc.chains import chain_columns
from wbc.controller.config import ControllerConfig
from wbc.solvers import SafetyProblem, make_solver

QDOT_RTOL = 1e-10


@cache
def _robot(name: str) -> wbc.Robot:
    return wbc.load_robot(name)


def _pair(name: str) -> tuple[wbc.UnifiedController, wbc.UnifiedController]:
    robot = _robot(name)
    return (
        wbc.UnifiedController(robot, ControllerConfig()),
        wbc.UnifiedController(robot, ControllerConfig(chain_reduction=True)),
    )


def _start(robot: wbc.Robot, fraction: float, beyond: int | None) -> np.ndarray:
    lower = np.where(np.isfinite(robot.position_lower), robot.position_lower, -np.pi)
    upper = np.where(np.isfinite(robot.position_upper), robot.position_upper, np.pi)
    q = lower + (0.2 + 0.6 * fraction) * (upper - lower)
    if beyond is not None:  # one joint exactly at, or just beyond, a position limit
        j = beyond % robot.nv
        q[j] = upper[j] if beyond % 2 else lower[j] - 1e-3
    return q


def _same_tick(k: int, got: wbc.Command, ref: wbc.Command, exact: bool) -> None:
    if exact:
        assert np.array_equal(got.qdot, ref.qdot), k
    scale = max(1.0, float(np.abs(ref.qdot).max()))
    assert float(np.abs(got.qdot - ref.qdot).max()) <= QDOT_RTOL * scale, k
    s, r = got.solve, ref.solve
    assert (s.status, s.method, s.fallback, s.relaxed_level) == (
        r.status,
        r.method,
        r.fallback,
        r.relaxed_level,
    ), k
    assert (s.contact_rank, s.rank_deficient) == (r.contact_rank, r.rank_deficient), k
    assert abs(s.contact_residual - r.contact_residual) <= QDOT_RTOL * scale, k


TICK = st.fixed_dictionaries(
    {
        "ticks": st.integers(1, 5),
        "mode": st.sampled_from(("cooperative", "autonomous")),
        "force": st.lists(st.floats(-15.0, 15.0), min_size=6, max_size=6),
        "target": st.lists(st.floats(-0.08, 0.08), min_size=3, max_size=3),
        "contact": st.none()
        | st.tuples(
            st.integers(0, 10_000),
            st.lists(st.floats(-25.0, 25.0), min_size=3, max_size=3),
            st.booleans(),
        ),
    }
)
#: The benchmark's case: one contact on the EE's own arm (Talos link 18), at its point.
ARM_CONTACT = {"mode": "autonomous", "force": [0.0] * 6, "target": [0.05, 0.0, 0.02]}


@pytest.mark.parametrize("name", ["talos", "panda"])
@settings(max_examples=10, deadline=None, derandomize=True)
@example(
    sequence=[{**ARM_CONTACT, "ticks": 5, "contact": (17, [0.0, 3.0, 6.0], True)}],
    fraction=0.5,
    beyond=None,
)
@given(
    sequence=st.lists(TICK, min_size=1, max_size=5),
    fraction=st.floats(0.0, 1.0),
    beyond=st.none() | st.integers(0, 10_000),
)
def test_reduced_tick_equals_full_tick(
    name: str, sequence: list[dict[str, Any]], fraction: float, beyond: int | None
) -> None:
    robot = _robot(name)
    full, reduced = _pair(name)
    exact = reduced.chain_reduction is None  # nothing to drop: the very same tick...
    assert exact == (name == "panda")
    q, qdot = _start(robot, fraction, beyond), np.zeros(robot.nv)
    home, m, k = robot.ee_position(q), robot.m, 0
    for segment in sequence:
        target = home + np.array(segment["target"]) if segment["mode"] == "autonomous" else None
        for _ in range(segment["ticks"]):
            contacts = []
            if segment["contact"] is not None:
                pick, push, at_point = segment["contact"]
                link = 1 + pick % robot.nv
                point = robot.equivalent_point(link, q) if at_point else None
                contacts = [wbc.Contact(link, np.array(push), point)]
            inputs = (q, qdot, np.array(segment["force"][:m]), contacts, segment["mode"], target)
            ref, got = full.step(*inputs), reduced.step(*inputs)
            # ...where the same code ran it (on the compiled backend both may run the core's
            # one-call tick, or one of them a declined Python tick).
            _same_tick(k, got, ref, exact and got.backend == ref.backend)
            qdot = ref.qdot
            q = q + full.config.period * qdot
            k += 1


def test_the_benchmark_tick_is_reduced() -> None:
    """One contact on the EE's arm, joints inside their limits: every solve reduced."""
    robot = _robot("talos")
    _, reduced = _pair("talos")
    q = _start(robot, 0.5, None)
    link = robot.link_index("arm_left_4_link")
    contact = wbc.Contact(link, np.array([0.0, 3.0, 6.0]), robot.equivalent_point(link, q))
    command = reduced.step(q, np.zeros(robot.nv), contacts=[contact])
    reduction = reduced.chain_reduction
    assert reduction is not None and reduction.reduced >= 1 and reduction.declined == 0
    outside = np.setdiff1d(np.arange(robot.nv), chain_columns(robot, [link]))
    assert np.all(command.qdot[outside] == 0.0)


@pytest.mark.parametrize("beyond", ["lower", "upper", "at"])
def test_a_bound_acting_outside_the_chain_declines(beyond: str) -> None:
    """A leg joint beyond (or exactly at) its limit: its bound excludes (or sits on) zero,
    so the solve is the full problem's, bit for bit."""
    robot = _robot("talos")
    full, reduced = _pair("talos")
    q = _start(robot, 0.5, None)
    j = robot.model.joints[robot.model.getJointId("leg_left_4_joint")].idx_v
    assert j not in chain_columns(robot)
    lo, hi = robot.position_lower[j], robot.position_upper[j]
    q[j] = {"lower": lo - 1e-3, "upper": hi + 1e-3, "at": hi}[beyond]
    link = robot.link_index("arm_left_4_link")
    contact = wbc.Contact(link, np.array([0.0, 3.0, 6.0]), robot.equivalent_point(link, q))
    inputs = (q, np.zeros(robot.nv), None, [contact])
    ref, got = full.step(*inputs), reduced.step(*inputs)
    reduction = reduced.chain_reduction
    assert reduction is not None and reduction.reduced == 0 and reduction.declined >= 1
    assert np.array_equal(got.qdot, ref.qdot)
    if beyond != "at":  # the recovery moves the leg joint back, which the chain would drop
        assert got.qdot[j] != 0.0


def test_a_row_acting_outside_the_chain_declines() -> None:
    """A non-penetration row on a leg joint: declined, the full problem solved; the same row
    moved onto the arm's chain: reduced, the same minimiser to round-off."""
    robot = _robot("talos")
    _, reduced = _pair("talos")
    reduction = reduced.chain_reduction
    assert reduction is not None
    robot.update(_start(robot, 0.5, None))
    J, v_task = robot.ee_jacobian(), np.full(6, 0.01)
    solver = make_solver("kkt")
    for joint, was_reduced in ((2, False), (14, True)):  # a leg joint, an arm joint
        row = np.zeros((1, robot.nv))
        row[0, joint] = 1.0
        problem = SafetyProblem(J, v_task, normal_rows=row, normal_lower=[-1.0])
        before = reduction.reduced
        got, ref = reduction.solve(solver, problem), solver.solve(problem)
        assert (reduction.reduced > before) == was_reduced
        if not was_reduced:
            assert np.array_equal(got.qdot, ref.qdot)
        assert np.abs(got.qdot - ref.qdot).max() <= QDOT_RTOL * max(1.0, np.abs(ref.qdot).max())


def test_a_live_change_keeps_the_reduction() -> None:
    _, reduced = _pair("talos")
    before = reduced.chain_reduction
    reduced.update_config(contact_damping=150.0)
    assert reduced.chain_reduction is before is not None


def test_chain_reduction_must_be_a_bool() -> None:
    with pytest.raises(ValueError, match="chain_reduction"):
        ControllerConfig(chain_reduction="yes")  # type: ignore[arg-type]


def test_the_bench_rows_solve_the_same_problem() -> None:
    """``wbc bench``'s chain rows (Talos): the same minimiser as the full solve, padded."""
    from wbc.bench.breakdown import _chain_variants
    from wbc.bench.trajectories import make_trajectory, safety_problems

    robot = _robot("talos")
    problems = safety_problems(robot, make_trajectory(robot, 10))
    rows = {v.name: v.tick for v in _chain_variants(robot, problems)}
    assert set(rows) == {"part:kkt solve, chain columns only", "part:kkt solve, chain-reduced"}
    assert _chain_variants(_robot("panda"), problems) == []
    solver = make_solver("kkt")
    for k, problem in enumerate(problems):
        full = solver.solve(problem).qdot
        reduced: Any = rows["part:kkt solve, chain-reduced"](k)
        alone: Any = rows["part:kkt solve, chain columns only"](k)
        scale = max(1.0, float(np.abs(full).max()))
        assert np.abs(reduced.qdot - full).max() <= QDOT_RTOL * scale
        assert alone.qdot.size < robot.nv
