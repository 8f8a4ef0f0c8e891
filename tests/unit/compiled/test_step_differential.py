"""Whole ``step()`` sequences, compiled backend against the Python reference.

Two controllers with the same config except ``backend`` get the same inputs every tick
(the plant follows the reference's command): hypothesis sequences of modes, targets, EE
forces, contact onsets, holds and releases, sensor faults (an EE force beyond
``force_limit``), and starts at a joint position limit, on planar4, UR5, Panda and Talos.

Free-motion ticks and the ticks of one steady contact (one report with a point on the link
of the one active contact) run the compiled backend's one-call tick
(``wbc.controller.compiled_tick``); the other contact ticks, and those while the contact set
is otherwise active (the contact memory after a release), are declined to the Python tick,
whose kinematics and direct path are still the core's. In these sequences about 3 in 4
compiled-backend ticks run the one-call tick. Every tick checks which of the two ran, and
the state moves between them. A second config releases a contact 2 ticks after its force
went and forgets it at once (``memory_time = 0``), so that sequences also go back from the
Python tick to the compiled one.

Every tick must agree: ``q̇`` within 1e-10 relative (the ``kkt`` minimiser is unique: the
regularisation ``ε > 0``), the internal states (EE velocity state, contact admittance
states and points, the admittance's damping and stiffness) within 1e-12, the ``k_h`` estimate
and the critical damping from it within 1e-10 (a ratio of small increments),
and the same status, method, fallback, ranks, relaxed level, messages and solve path (the
direct path accepted or declined, recorded at the ``fast_solve`` hook).

The minimiser is unique but not always well determined: with ``ε`` small, a solve's
condition number ``κ`` reaches ~4e7 (a contact on the Talos torso, hypothesis found), and the
kinematics' ~1e-16 round-off becomes ``κ·1e-16`` in ``q̇``, and then in the states fed by
the last command. Those tolerances are therefore ``max(1e-10 or 1e-12, κ·1e-15)``, with
``κ`` measured on the solve's own system, and the solve path is compared where ``κ < 1e5``
(the direct path's guard is a condition estimate, LAPACK's in Python and Eigen's in C++).

Where a tick goes to the priority levels (the lexicographic solve: the closed form misses
the bounds or rows) the level's minimiser need not be unique: hypothesis found a Talos
contact where the two ``q̇`` differ by 3.6e-6 on 5.4 rad/s with the same residuals. There the
test compares the decisions, residuals and violations (1e-9), and ends the sequence, since
the states then follow two different, equally valid commands.
"""

from __future__ import annotations

from functools import cache
from types import ModuleType
from typing import Any

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

import wbc
from wbc.controller.compiled_contact import steady_contact
from wbc.controller.compiled_tick import DECLINE_REASONS, FULL_SOLVE
from wbc.controller.config import ContactReleaseConfig, ContactSafetyConfig, ControllerConfig

ROBOTS = ("planar4", "ur5", "panda", "talos")
QDOT_RTOL = 1e-10
STATE_TOL = 1e-12
#: The ``k_h`` estimate (and the critical damping computed from it) is a ratio of force and
#: displacement increments: a displacement increment of a few µm amplifies the kinematics'
#: round-off (hypothesis found 2.2e-9 on k_h = 1715 N/m on Talos, 1.3e-12 relative).
ESTIMATE_TOL = 1e-10
#: Where the priority levels' minimiser is not unique (a lexicographic solve with the contact
#: equality met by least squares only), the residuals and violations that define it.
RESIDUAL_TOL = 1e-9
#: Kinematics agree to ~1e-16 relative; a solve of condition number κ turns that into
#: ~κ·1e-16 in q̇ (and, through the anti-windup and the contact states, in later states).
ROUND_OFF = 1e-15
#: Below this condition number 1e-10 is far above the round-off, and the direct path's
#: guard (FAST_RCOND = 1e-8) is far away: q̇ to 1e-10, the same path.
WELL_POSED = 1e5
#: The labels of a steady contact's tick the core declines (fault, quiet, null space, levels).
CONTACT_TICK = {f"python (compiled declined: {why})" for why in DECLINE_REASONS.values()}
#: The one-call tick's labels: on the chain (or on an arm's every joint), or the full solve
#: of a robot whose chain leaves joints out (src/wbc_core/chains.hpp).
COMPILED = {"compiled", *FULL_SOLVE.values()}


@cache
def _robot(name: str) -> wbc.Robot:
    return wbc.load_robot(name)


def _condition(A: np.ndarray, C: np.ndarray, damping: float) -> float:
    """Condition number of the system the direct path solves (:class:`FastKKT`'s form)."""
    m, K, n = A.shape[0], C.shape[0], A.shape[1]
    if m + K <= n:
        stacked = np.vstack([A, C])
        G = stacked @ stacked.T + damping * np.diag(np.r_[np.ones(m), np.zeros(K)])
    else:
        G = np.block([[A.T @ A + damping * np.eye(n), C.T], [C, np.zeros((K, K))]])
    return float(np.linalg.cond(G))


def _record_paths(controller: wbc.UnifiedController) -> list[tuple[bool, float]]:
    """Wrap the solver's ``fast_solve`` hook: one entry per call, (answered, condition)."""
    paths: list[tuple[bool, float]] = []
    solver: Any = controller.solver
    hook = solver.fast_solve

    def recorded(A: np.ndarray, b: np.ndarray, C: np.ndarray, d: np.ndarray, eps: float) -> Any:
        x = hook(A, b, C, d, eps)
        paths.append((x is not None, _condition(A, C.reshape(-1, A.shape[1]), eps)))
        return x

    solver.fast_solve = recorded
    return paths


def _close(a: Any, b: Any, tol: float, what: str) -> None:
    if a is None or b is None:
        assert a is None and b is None, what
        return
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    scale = max(1.0, float(np.max(np.abs(b), initial=0.0)))
    assert a.shape == b.shape, what
    assert float(np.max(np.abs(a - b), initial=0.0)) <= tol * scale, what


def _same_tick(k: int, got: wbc.Command, ref: wbc.Command, slack: float) -> None:
    """``slack``: the round-off bound ``cond · 1e-15`` of this tick's solves (and, for the
    states, of every earlier one): where it exceeds the tolerances it replaces them."""
    where = f"tick {k}"
    _close(got.qdot, ref.qdot, max(QDOT_RTOL, slack), f"{where}: qdot")
    for name in ("ee_velocity", "damping", "stiffness", "goal_error", "tank_energy"):
        _close(getattr(got, name), getattr(ref, name), max(STATE_TOL, slack), f"{where}: {name}")
    for name in ("human_stiffness", "critical_damping"):  # from the k_h ratio estimate
        tol = max(ESTIMATE_TOL, slack)
        _close(getattr(got, name), getattr(ref, name), tol, f"{where}: {name}")
    assert np.array_equal(got.delta, ref.delta), f"{where}: delta"
    assert (got.ee_held, got.sensor_faults, got.ee_state_limited) == (
        ref.ee_held,
        ref.sensor_faults,
        ref.ee_state_limited,
    ), where
    assert len(got.contacts) == len(ref.contacts), f"{where}: contacts"
    for a, b in zip(got.contacts, ref.contacts, strict=True):
        assert (a.link, a.links, a.onset, a.age) == (b.link, b.links, b.onset, b.age), where
        _close(a.velocity, b.velocity, max(STATE_TOL, slack), f"{where}: contact velocity")
        _close(a.point, b.point, max(STATE_TOL, slack), f"{where}: contact point")
    s, r = got.solve, ref.solve
    assert (s.status, s.method, s.fallback, s.contact_rank, s.rank_deficient) == (
        r.status,
        r.method,
        r.fallback,
        r.contact_rank,
        r.rank_deficient,
    ), where
    assert (s.relaxed_level, s.message) == (r.relaxed_level, r.message), where


def _levels_differ(got: wbc.Command, ref: wbc.Command, tol: float) -> bool:
    """The tick went to the priority levels (the lexicographic solve) and the two ``q̇``
    differ beyond ``tol``: there the level's minimiser need not be unique."""
    if "lexicographic" not in ref.solve.message:
        return False
    scale = max(1.0, float(np.abs(ref.qdot).max()))
    return float(np.abs(got.qdot - ref.qdot).max()) > tol * scale


def _same_residuals(k: int, got: wbc.Command, ref: wbc.Command) -> None:
    """A non-unique minimiser: the same decisions, residuals and violations (1e-9)."""
    s, r = got.solve, ref.solve
    assert (s.status, s.method, s.relaxed_level, s.message) == (
        r.status,
        r.method,
        r.relaxed_level,
        r.message,
    ), k
    for name in ("contact_residual", "task_residual", "normal_violation", "bound_violation"):
        a, b = getattr(s, name), getattr(r, name)
        assert abs(a - b) <= RESIDUAL_TOL * max(1.0, abs(b)), f"tick {k}: {name}"


def _start(robot: wbc.Robot, fractions: list[float], at_limit: int | None) -> np.ndarray:
    lower = np.where(np.isfinite(robot.position_lower), robot.position_lower, -np.pi)
    upper = np.where(np.isfinite(robot.position_upper), robot.position_upper, np.pi)
    q = lower + (0.2 + 0.6 * np.asarray(fractions[: robot.nv])) * (upper - lower)
    if at_limit is not None:  # one joint exactly at (or just beyond) a position limit
        j = at_limit % robot.nv
        q[j] = upper[j] if at_limit % 2 else lower[j] - 1e-3
    return q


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
#: A tick with nothing happening (cooperative, no force, no contact), for explicit examples.
QUIET = {
    "mode": "cooperative",
    "force": [0.0] * 6,
    "target": [0.0] * 3,
    "contact": None,
    "fault": False,
}
FRACTIONS = st.lists(st.floats(0.0, 1.0), min_size=44, max_size=44)


#: The configs compared: the default, and one whose contact set goes idle 2 ticks after the
#: contact force went (no memory), so the compiled tick takes the state back from Python's.
CONFIGS = {
    "default": {},
    "quick-release": {
        "contact_release": ContactReleaseConfig(hold_time=0.002, release_speed=1.0),
        "contact_safety": ContactSafetyConfig(memory_time=0.0),
    },
}


@pytest.mark.parametrize("config", CONFIGS)
@pytest.mark.parametrize("name", ROBOTS)
@settings(max_examples=12, deadline=None, derandomize=True)
@example(  # found on Talos: a contact on the torso at onset during an EE sensor fault (κ ≈ 4e7)
    sequence=[
        {**QUIET, "ticks": 1},
        {**QUIET, "ticks": 1, "fault": True, "contact": (894, [0.0, 1.0, 8.0], None)},
        {**QUIET, "ticks": 1, "mode": "autonomous"},
        {**QUIET, "ticks": 3},
    ],
    fractions=[0.8125 if i == 14 else 0.0 for i in range(44)],
    at_limit=None,
)
@example(  # found on Talos: the levels' minimiser is not unique (Δq̇ 3.6e-6, same residuals)
    sequence=[
        {**QUIET, "ticks": 3},
        {**QUIET, "ticks": 2, "contact": (118, [0.0, 0.0, 2.0], None)},
    ],
    fractions=[0.25 if i == 28 else 0.0 for i in range(44)],
    at_limit=None,
)
@given(
    sequence=SEQUENCE,
    fractions=FRACTIONS,
    at_limit=st.none() | st.integers(0, 10_000),
)
def test_compiled_step_equals_python_step(
    core: ModuleType,
    name: str,
    config: str,
    sequence: list[dict[str, Any]],
    fractions: list[float],
    at_limit: int | None,
) -> None:
    robot = _robot(name)
    cfg = ControllerConfig(**CONFIGS[config])
    reference = wbc.UnifiedController(robot, cfg)
    compiled = wbc.UnifiedController(robot, ControllerConfig(**CONFIGS[config], backend="compiled"))
    assert compiled.backend == "compiled"
    ref_paths, got_paths = _record_paths(reference), _record_paths(compiled)
    q, qdot = _start(robot, fractions, at_limit), np.zeros(robot.nv)
    home = robot.ee_position(q)
    m, k, worst = robot.m, 0, 1.0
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
            calls = len(ref_paths)
            # Which tick must run, decided before it: free motion always compiled; a steady
            # contact compiled unless the core declines its tick; anything else Python's.
            steady = not isinstance(steady_contact(compiled, contacts), str)
            free = not contacts and compiled._contact_set.idle
            ref = reference.step(*inputs)
            got = compiled.step(*inputs)
            assert ref.backend == "python"
            if free or (steady and got.backend in COMPILED):
                assert got.backend in COMPILED, k
                assert compiled._tick is not None
                got_paths.append((compiled._tick.direct, 0.0))  # the core's one solve
            elif steady:
                assert got.backend in CONTACT_TICK, k
            else:
                reason = "contacts" if contacts else "contact set active"
                assert got.backend == f"python (compiled declined: {reason})", k
            conditions = [c for _, c in ref_paths[calls:]]
            worst = max(worst, max(conditions, default=1.0))
            if _levels_differ(got, ref, max(QDOT_RTOL, ROUND_OFF * worst)):
                _same_residuals(k, got, ref)
                break  # the states now follow two different, equally valid commands
            _same_tick(k, got, ref, ROUND_OFF * worst)
            # The direct path's guard is a condition *estimate* (LAPACK's in Python, Eigen's
            # in C++): the path is compared where the system is far from FAST_RCOND.
            well_posed = max(conditions, default=1.0) < WELL_POSED
            assert not well_posed or [a for a, _ in got_paths] == [a for a, _ in ref_paths], k
            tol = max(STATE_TOL, ROUND_OFF * worst)
            _close(compiled.ee_velocity_state, reference.ee_velocity_state, tol, "state")
            qdot = ref.qdot
            q = q + cfg.period * qdot
            k += 1
