"""The QP methods (``proxsuite``, ``osqp``) in the one-call tick, against the Python tick.

Two controllers with ``method="proxsuite"`` (or ``"osqp"``) differ only in ``backend``; they
get the same hypothesis sequences of modes, targets, EE forces, contact onsets, holds and
releases (with or without a point), sensor faults and starts at a joint limit as
``test_step_differential.py``, on planar4, UR5, Panda and Talos, the plant following the
reference's command.

**What must agree, and to what.** The QP's minimiser is unique (its cost has ``μ ≥ ε > 0``),
but ProxSuite only finds it to its ``eps_abs`` (1e-9), and on both sides from different warm
starts (the core's ProxQP has not seen the ticks the Python tick ran, e.g. the onset) and
different builds (the wheel's is vectorised). OSQP (to its 1e-7) runs as the Python
solver's own live OSQP, fed the core's arrays (``wbc/controller/compiled_qp.py``), so its
warm starts are shared, but it polishes. Both pipelines therefore finish the answer
exactly (``wbc/solvers/exact_finish.py``): ProxSuite's answer only names the active set
(rows within ``GUESS_TOL`` = 1e-6 of their bound), and ``q̇`` is the equality minimiser on
it. Where both report that finish (``exact_finish`` "active set" or "active-set method"), and
on the ``kkt`` fallback, ``q̇`` is a closed form on both sides, computed by different
factorisations (the core's KKT solve, Python's SVD and least squares): it must agree to
:data:`QDOT_RTOL` relative, ``κ·1e-16`` with the condition numbers met here (≤ 1e7), and
the states fed by it to the same. Where a finish failed (``exact_finish == "failed"``, the
backend's answer kept) or the levels' lexicographic solve ran, the minimiser is ProxSuite's
to its ``eps_abs``, or not unique: there the residuals and violations must agree to
:data:`RESIDUAL_TOL` (the pipeline's ``constraint_tol``, 1e-6, bounds how far either may
miss) and the sequence ends, since the states then follow two commands that are equally valid.

Every tick must also give the same status, method, requested method, fallback, relaxed level
and message, and run where it should: free motion and a steady contact in the core unless the
core declines the tick (a label of :data:`DECLINE_REASONS`), anything else in Python.
ProxSuite's iteration count is not compared (the warm starts differ), nor, between the two
exact finishes, which one found the minimiser: the active set is read off ProxSuite's answer,
and hypothesis found a Panda bound 5e-7 from its answer (``GUESS_TOL`` · 1.1 = 1.1e-6), on
one side of the threshold from one warm start and on the other from another; the guess then
fails on one side ("active-set method") and both give the same minimiser. ProxSuite runs with
:data:`DETERMINISTIC` settings: its default 2 ms time budget would make a failing tick's
outcome depend on the wall clock (hypothesis found a Talos tick that converged within the
budget in one run and not in another).
"""

from __future__ import annotations

import re
from functools import cache
from types import ModuleType
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import wbc
from wbc.bench.trajectories import CONTACT_LINK
from wbc.compiled.tick_setup import config_decline
from wbc.controller.compiled_contact import steady_contact
from wbc.controller.compiled_tick import DECLINE_REASONS
from wbc.controller.config import ContactReleaseConfig, ContactSafetyConfig, ControllerConfig

ROBOTS = ("planar4", "ur5", "panda", "talos")
#: q̇ and the states fed by it, where both sides finish the QP exactly (module docstring).
QDOT_RTOL = 1e-9
#: Residuals and violations where the minimiser is ProxSuite's to its eps (or not unique).
RESIDUAL_TOL = 1e-6
CONTACT_TICK = {f"python (compiled declined: {why})" for why in DECLINE_REASONS.values()}
EXACT = ("active set", "active-set method")

TICK = st.fixed_dictionaries(
    {
        "ticks": st.integers(1, 6),
        "mode": st.sampled_from(("cooperative", "autonomous")),
        "force": st.lists(st.floats(-15.0, 15.0), min_size=6, max_size=6),
        "target": st.lists(st.floats(-0.08, 0.08), min_size=3, max_size=3),
        "contact": st.none()
        | st.tuples(
            st.integers(0, 10_000),
            st.lists(st.floats(-25.0, 25.0), min_size=3, max_size=3),
            st.none() | st.lists(st.floats(-0.02, 0.02), min_size=3, max_size=3),
        ),
        "fault": st.sampled_from((False, False, False, False, True)),
    }
)
SEQUENCE = st.lists(TICK, min_size=1, max_size=6)
FRACTIONS = st.lists(st.floats(0.0, 1.0), min_size=44, max_size=44)
CONFIGS = {
    "default": {},
    "quick-release": {
        "contact_release": ContactReleaseConfig(hold_time=0.002, release_speed=1.0),
        "contact_safety": ContactSafetyConfig(memory_time=0.0),
    },
}


@cache
def _robot(name: str) -> wbc.Robot:
    return wbc.load_robot(name)


#: Deterministic settings: no wall-clock budget (its chunks end where the clock says, so two
#: runs of one infeasible tick differ), and bounded iterations instead, so that a failing
#: solve stops at the same iteration on both sides.
DETERMINISTIC = {
    "proxsuite": {"time_budget": None, "max_iter": 100, "max_iter_in": 50},
    "osqp": {"time_budget": None, "max_iter": 4000},
}
METHODS = tuple(DETERMINISTIC)


def _pair(
    name: str, method: str = "proxsuite", **fields: Any
) -> tuple[wbc.UnifiedController, wbc.UnifiedController]:
    robot = _robot(name)
    fields = {"solver_options": DETERMINISTIC[method], **fields}
    reference = wbc.UnifiedController(robot, ControllerConfig(method=method, **fields))
    compiled = wbc.UnifiedController(
        robot, ControllerConfig(method=method, backend="compiled", **fields)
    )
    assert compiled._tick is not None, compiled._declined
    return reference, compiled


def _close(a: Any, b: Any, tol: float, what: str) -> None:
    if a is None or b is None:
        assert a is None and b is None, what
        return
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    scale = max(1.0, float(np.max(np.abs(b), initial=0.0)))
    assert a.shape == b.shape, what
    assert float(np.max(np.abs(a - b), initial=0.0)) <= tol * scale, what


def _same_decisions(where: str, got: wbc.Command, ref: wbc.Command) -> None:
    s, r = got.solve, ref.solve
    fields = ("status", "method", "requested_method", "fallback", "relaxed_level")
    assert [getattr(s, f) for f in fields] == [getattr(r, f) for f in fields], where
    # The two finishes of the same minimiser (module docstring) may differ: the active set
    # is read off ProxSuite's answer, whose distance to a bound depends on its warm start.
    assert (s.exact_finish in EXACT, s.contact_rank) == (r.exact_finish in EXACT, r.contact_rank)
    if not (s.exact_finish in EXACT and r.exact_finish in EXACT):
        assert s.exact_finish == r.exact_finish, where
    assert _iterations_masked(s.message) == _iterations_masked(r.message), where
    assert (got.ee_held, got.sensor_faults, len(got.contacts)) == (
        ref.ee_held,
        ref.sensor_faults,
        len(ref.contacts),
    ), where


def _iterations_masked(message: str) -> str:
    """A failed ProxSuite's message without its iteration count (the warm starts differ)."""
    return re.sub(r"after \d+ iterations", "after N iterations", message)


def _unique(ref: wbc.Command) -> bool:
    """Both sides computed the QP's minimiser as a closed form (module docstring)."""
    s = ref.solve
    if "lexicographic" in s.message:
        return False
    return s.exact_finish in EXACT or s.method == "kkt" or s.iterations is None


def _same_residuals(where: str, got: wbc.Command, ref: wbc.Command) -> None:
    for name in ("contact_residual", "normal_violation", "bound_violation"):
        a, b = getattr(got.solve, name), getattr(ref.solve, name)
        assert abs(a - b) <= RESIDUAL_TOL * max(1.0, abs(b)), f"{where}: {name}"


def _start(robot: wbc.Robot, fractions: list[float], at_limit: int | None) -> np.ndarray:
    lower = np.where(np.isfinite(robot.position_lower), robot.position_lower, -np.pi)
    upper = np.where(np.isfinite(robot.position_upper), robot.position_upper, np.pi)
    q = lower + (0.2 + 0.6 * np.asarray(fractions[: robot.nv])) * (upper - lower)
    if at_limit is not None:
        j = at_limit % robot.nv
        q[j] = upper[j] if at_limit % 2 else lower[j] - 1e-3
    return q


def _run(
    name: str, method: str, config: str, sequence: list[dict[str, Any]], q: np.ndarray
) -> tuple[int, int]:
    """Drive both controllers; return (ticks compared, ticks the core ran)."""
    robot = _robot(name)
    reference, compiled = _pair(name, method, **CONFIGS[config])
    qdot = np.zeros(robot.nv)
    home = robot.ee_position(q)
    m, k, in_core = robot.m, 0, 0
    for segment in sequence:
        force = np.array(segment["force"][:m])
        if segment["fault"]:
            force = force + 1e4  # beyond force_limit: a sensor fault
        target = None
        if segment["mode"] == "autonomous":
            target = (home[:m] if m < 3 else home) + np.array(segment["target"][: min(m, 3)])
        for _ in range(segment["ticks"]):
            contacts = []
            if segment["contact"] is not None:
                pick, push, offset = segment["contact"]
                link = 1 + pick % robot.nv
                point = None
                if offset is not None:
                    point = robot.equivalent_point(link, q) + np.array(offset)
                contacts = [wbc.Contact(link, np.array(push), point)]
            inputs = (q, qdot, force, contacts, segment["mode"], target)
            steady = not isinstance(steady_contact(compiled, contacts), str)
            free = not contacts and compiled._contact_set.idle
            ref = reference.step(*inputs)
            got = compiled.step(*inputs)
            where = f"{name} tick {k}"
            if got.backend == "compiled":
                assert free or steady, where
                in_core += 1
                assert got.solve.iterations is None or got.solve.iterations >= 0, where
            elif free or steady:
                assert got.backend in CONTACT_TICK, (where, got.backend)
            else:
                reason = "contacts" if contacts else "contact set active"
                assert got.backend == f"python (compiled declined: {reason})", where
            _same_decisions(where, got, ref)
            if not _unique(ref):
                _same_residuals(where, got, ref)
                return k + 1, in_core  # two equally valid commands: the states part
            _close(got.qdot, ref.qdot, QDOT_RTOL, f"{where}: qdot")
            for field in ("ee_velocity", "damping", "stiffness", "goal_error"):
                _close(getattr(got, field), getattr(ref, field), QDOT_RTOL, f"{where}: {field}")
            for a, b in zip(got.contacts, ref.contacts, strict=True):
                assert (a.link, a.onset, a.age) == (b.link, b.onset, b.age), where
                _close(a.velocity, b.velocity, QDOT_RTOL, f"{where}: contact velocity")
            qdot = ref.qdot
            q = q + reference.config.period * qdot
            k += 1
    return k, in_core


@pytest.mark.parametrize("config", CONFIGS)
@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("method", METHODS)
@settings(max_examples=8, deadline=None, derandomize=True)
@given(sequence=SEQUENCE, fractions=FRACTIONS, at_limit=st.none() | st.integers(0, 10_000))
def test_compiled_qp_step_equals_python_step(
    core: ModuleType,
    method: str,
    name: str,
    config: str,
    sequence: list[dict[str, Any]],
    fractions: list[float],
    at_limit: int | None,
) -> None:
    _run(name, method, config, sequence, _start(_robot(name), fractions, at_limit))


# ---------------------------------------------------------------------- steady contact
def _steady_contact_ticks(
    name: str, ticks: int, method: str = "proxsuite", **fields: Any
) -> list[tuple[Any, Any]]:
    """An onset, then ``ticks`` of one steady contact (the bench's kind): both commands."""
    robot = _robot(name)
    reference, compiled = _pair(name, method, **fields)
    q = _start(robot, list(np.linspace(0.2, 0.8, 44)[::-1]), None)  # away from singularities
    link = CONTACT_LINK[name]  # the bench's contact link: a contact of full rank
    target = robot.ee_position(q)[: min(robot.m, 3)] + 0.02
    pairs, qdot = [], np.zeros(robot.nv)
    for k in range(ticks + 1):
        push = np.array([6.0 * np.cos(0.01 * k), 6.0 * np.sin(0.01 * k), 3.0])
        contacts = [wbc.Contact(link, push, robot.equivalent_point(link, q))]
        inputs = (q, qdot, None, contacts, "autonomous", target)
        ref, got = reference.step(*inputs), compiled.step(*inputs)
        pairs.append((got, ref))
        qdot = ref.qdot
        q = q + reference.config.period * qdot
    return pairs


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("method", METHODS)
def test_steady_contact_runs_in_the_core(core: ModuleType, method: str, name: str) -> None:
    """After the onset a steady contact's tick runs in the core (Talos: its zero-width
    bounds make the active set dependent, so Python's active-set method), equal to Python's."""
    pairs = _steady_contact_ticks(name, 20, method, solver_options={})  # the default budget
    assert pairs[0][0].backend == "python (compiled declined: contacts)"
    for k, (got, ref) in enumerate(pairs):
        _same_decisions(f"tick {k}", got, ref)
        _close(got.qdot, ref.qdot, QDOT_RTOL, f"tick {k}")
    backends = {got.backend for got, _ in pairs[1:]}
    if name == "talos":
        assert backends <= {"compiled", "python (compiled declined: QP active-set method)"}
    else:
        assert backends == {"compiled"}
        assert {got.solve.exact_finish for got, _ in pairs[1:]} == {"active set"}
        assert all(got.solve.iterations >= 1 for got, _ in pairs[1:])


def test_a_failing_proxsuite_gives_python_fallback(core: ModuleType) -> None:
    """ProxSuite stopped after one iteration: the core declines the tick, and the Python
    tick's ``kkt`` fallback runs, reported (the same as the Python backend's)."""
    pairs = _steady_contact_ticks("panda", 5, solver_options={"max_iter": 1})
    for k, (got, ref) in enumerate(pairs[1:]):
        assert got.backend == "python (compiled declined: QP attempt failed)", k
        assert (got.solve.method, got.solve.status, got.solve.fallback) == ("kkt", "fallback", True)
        assert "proxsuite failed" in got.solve.message
        _same_decisions(f"tick {k}", got, ref)
        np.testing.assert_allclose(got.qdot, ref.qdot, rtol=0, atol=1e-12)


def test_reset_makes_the_core_solver_cold(core: ModuleType) -> None:
    """``reset()`` drops the core's live ProxQP as Python's: the same ticks repeat the same
    iterations (cold on the first core tick after the onset, then warm-started)."""
    robot = _robot("panda")
    _, compiled = _pair("panda")
    q = _start(robot, list(np.linspace(0.2, 0.8, 44)[::-1]), None)
    link = CONTACT_LINK["panda"]
    contacts = [wbc.Contact(link, np.array([6.0, 0.0, 3.0]), robot.equivalent_point(link, q))]
    target = robot.ee_position(q) + 0.02

    def run() -> list[Any]:
        commands = [
            compiled.step(q, np.zeros(7), contacts=contacts, mode="autonomous", target=target)
            for _ in range(4)
        ]
        assert [c.backend for c in commands[1:]] == ["compiled"] * 3
        return [c.solve.iterations for c in commands]

    first = run()
    compiled.reset()
    assert run() == first
    assert first[1] > first[2]  # cold, then warm: a missed reset would show


@pytest.mark.parametrize(
    ("options", "reason"),
    [
        ({}, None),
        ({"eps_abs": 1e-8, "max_iter": 50, "time_budget": None}, None),
        ({"verbose": True}, "solver option verbose"),
        ({"check_duality_gap": True}, "solver option check_duality_gap"),
    ],
)
def test_config_decline_for_proxsuite(options: dict[str, Any], reason: str | None) -> None:
    controller = wbc.UnifiedController(
        _robot("panda"), ControllerConfig(method="proxsuite", solver_options=options)
    )
    assert config_decline(controller, False) == reason


@pytest.mark.parametrize(
    ("method", "options", "reason"),
    [
        ("osqp", {}, None),
        ("osqp", {"polishing": False, "adaptive_rho": False}, None),  # Python's own OSQP runs
        ("qpsolvers:proxqp", {}, "method qpsolvers:proxqp"),
    ],
)
def test_config_decline_for_other_methods(
    method: str, options: dict[str, Any], reason: str | None
) -> None:
    controller = wbc.UnifiedController(
        _robot("panda"), ControllerConfig(method=method, solver_options=options)
    )
    assert config_decline(controller, False) == reason


def test_osqp_attempt_shares_the_python_live_solver(core: ModuleType) -> None:
    """The core's OSQP attempt is the controller's own live OSQP: the compiled and the Python
    tick warm-start each other, so the iterations match on every tick (ProxSuite's do not)."""
    pairs = _steady_contact_ticks("panda", 10, "osqp", solver_options={})
    assert {got.backend for got, _ in pairs[1:]} == {"compiled"}
    assert [got.solve.iterations for got, _ in pairs] == [r.solve.iterations for _, r in pairs]
    _, compiled = _pair("panda", "osqp")
    assert len(compiled.solver.live_solvers) == 0  # nothing before the first QP tick
