"""The one-call tick on the chains to the EE and the contact link equals the full tick.

On Talos (44 joints, the EE on the left arm) the core runs the kinematics along the chain
from the base to the EE and the contact link only, and solves on those columns
(src/wbc_core/chains.hpp; docs/compiled_core.md, "The chain reduction"). Three controllers
get the same inputs every tick: the Python reference (the full solve), the Python tick with
its own reduction (``chain_reduction=True``), and the compiled backend (the core's reduction,
on by default). Hypothesis sequences of modes, targets, EE forces and contacts on any link
(with a point, so that steady contacts run in the core), from starts inside the limits or at
or beyond one. ``q̇`` agrees within 1e-10 relative, the EE velocity state, damping and
stiffness within 1e-12 (or ``κ·1e-15`` where the solve's condition number κ makes round-off
larger), with the same status, method, fallback and levels, and every core tick takes the
reference's solve path. Where a (declined, Python) tick goes to the priority levels, whose
minimiser need not be unique, the decisions and residuals are compared and the sequence ends
(as in test_step_differential.py). On the Panda (its
EE chain is every joint) the core builds no chain, and ``chain_reduction=True`` runs in the
core too.

The reduction must stay exact where a bound acts off the chain (a leg joint at or beyond its
limit): the direct path's ``q̇`` is zero there on both problems, and the bounds are checked on
every joint; where the SVD path answers instead, the core solves on every joint and
``Command.backend`` says so. And no query may read kinematics of an earlier ``q``: what the
chain's update leaves out is brought up to date when it is read.

Every reference names ``backend="python"``, so the file means the same under ``pytest
--backend compiled``.
"""

from __future__ import annotations

from functools import cache
from types import ModuleType
from typing import Any

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

import wbc
from wbc.chains import chain_columns
from wbc.compiled import tick_setup
from wbc.controller.compiled_tick import FULL_SOLVE
from wbc.controller.config import ControllerConfig
from wbc.solvers.damping import AdaptiveDamping

QDOT_RTOL = 1e-10
STATE_TOL = 1e-12
#: Kinematics agree to ~1e-16 relative; a solve of condition number κ turns that into
#: ~κ·1e-16 (a contact on the torso reaches κ ~ 4e7: test_step_differential.py).
ROUND_OFF = 1e-15
COMPILED = {"compiled", *FULL_SOLVE.values()}


@cache
def _robot(name: str) -> wbc.Robot:
    return wbc.load_robot(name)


def _start(robot: wbc.Robot, fraction: float, beyond: int | None) -> np.ndarray:
    lower = np.where(np.isfinite(robot.position_lower), robot.position_lower, -np.pi)
    upper = np.where(np.isfinite(robot.position_upper), robot.position_upper, np.pi)
    q = lower + (0.2 + 0.6 * fraction) * (upper - lower)
    if beyond is not None:  # one joint exactly at, or just beyond, a position limit
        j = beyond % robot.nv
        q[j] = upper[j] if beyond % 2 else lower[j] - 1e-3
    return q


def _close(a: Any, b: Any, tol: float) -> bool:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return a.shape == b.shape and bool(np.all(np.abs(a - b) <= tol * np.maximum(1.0, np.abs(b))))


def _same_tick(k: int, got: wbc.Command, ref: wbc.Command, slack: float = 0.0) -> None:
    """``slack``: the round-off bound ``κ·1e-15`` of the solves so far, where it exceeds the
    tolerances (tests/unit/compiled/test_step_differential.py explains it)."""
    scale = max(1.0, float(np.abs(ref.qdot).max()))
    assert float(np.abs(got.qdot - ref.qdot).max()) <= max(QDOT_RTOL, slack) * scale, k
    for name in ("ee_velocity", "damping", "stiffness"):
        assert _close(getattr(got, name), getattr(ref, name), max(STATE_TOL, slack)), (k, name)
    s, r = got.solve, ref.solve
    assert (s.status, s.method, s.fallback, s.relaxed_level) == (
        r.status,
        r.method,
        r.fallback,
        r.relaxed_level,
    ), k
    assert abs(s.contact_residual - r.contact_residual) <= max(QDOT_RTOL, slack) * scale, k
    assert len(got.contacts) == len(ref.contacts), k
    for c, d in zip(got.contacts, ref.contacts, strict=True):
        assert _close(c.velocity, d.velocity, max(STATE_TOL, slack)), k


def _levels_differ(got: wbc.Command, ref: wbc.Command) -> bool:
    """The tick went to the priority levels (the lexicographic solve, Python's on either
    backend) and the two ``q̇`` differ beyond 1e-10: the level's minimiser need not be
    unique. Then the decisions and residuals must agree (1e-9)."""
    if "lexicographic" not in ref.solve.message:
        return False
    scale = max(1.0, float(np.abs(ref.qdot).max()))
    if float(np.abs(got.qdot - ref.qdot).max()) <= QDOT_RTOL * scale:
        return False
    s, r = got.solve, ref.solve
    assert (s.status, s.method, s.relaxed_level, s.message) == (
        r.status,
        r.method,
        r.relaxed_level,
        r.message,
    )
    for name in ("contact_residual", "task_residual", "normal_violation", "bound_violation"):
        assert abs(getattr(s, name) - getattr(r, name)) <= 1e-9 * max(1.0, abs(getattr(r, name)))
    return True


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


TICK = st.fixed_dictionaries(
    {
        "ticks": st.integers(1, 6),
        "mode": st.sampled_from(("cooperative", "autonomous")),
        "force": st.lists(st.floats(-15.0, 15.0), min_size=6, max_size=6),
        "target": st.lists(st.floats(-0.08, 0.08), min_size=3, max_size=3),
        "contact": st.none()
        | st.tuples(
            st.integers(0, 10_000), st.lists(st.floats(-25.0, 25.0), min_size=3, max_size=3)
        ),
    }
)
#: The benchmark's case: one contact on the EE's own arm (Talos link 18), at its point.
ARM_CONTACT = {"mode": "autonomous", "force": [1.0, -2.0, 0.5, 0.1, 0.0, 0.2]}


@pytest.mark.parametrize("name", ["talos", "panda"])
@settings(max_examples=30, deadline=None, derandomize=True)
@example(
    sequence=[
        {**ARM_CONTACT, "ticks": 4, "target": [0.05, 0.0, 0.02], "contact": None},
        {**ARM_CONTACT, "ticks": 6, "target": [0.05, 0.0, 0.02], "contact": (17, [0, 3, 6])},
    ],
    fraction=0.5,
    beyond=None,
)
@example(  # a torso contact that goes to the priority levels (hypothesis found it)
    sequence=[
        {"ticks": 3, "mode": "cooperative", "force": [0.0] * 6, "target": [0.0] * 3}
        | {"contact": (2565, [0.0, 0.0, 21.0])}
    ],
    fraction=0.0,
    beyond=None,
)
@given(
    sequence=st.lists(TICK, min_size=1, max_size=6),
    fraction=st.floats(0.0, 1.0),
    beyond=st.none() | st.integers(0, 10_000),
)
def test_compiled_chains_equal_the_python_ticks(
    core: ModuleType,
    name: str,
    sequence: list[dict[str, Any]],
    fraction: float,
    beyond: int | None,
) -> None:
    robot = _robot(name)
    full = wbc.UnifiedController(robot, ControllerConfig(backend="python"))
    reduced = wbc.UnifiedController(robot, ControllerConfig(backend="python", chain_reduction=True))
    compiled = wbc.UnifiedController(
        robot, ControllerConfig(backend="compiled", chain_reduction=fraction > 0.5)
    )
    tick = compiled._tick
    assert tick is not None  # chain_reduction runs in the core (no config decline)
    assert tick._core.has_chain == (name == "talos")
    ref_paths = _record_paths(full)
    q, qdot = _start(robot, fraction, beyond), np.zeros(robot.nv)
    home, m, k, worst = robot.ee_position(q), robot.m, 0, 1.0
    for segment in sequence:
        target = home + np.array(segment["target"]) if segment["mode"] == "autonomous" else None
        for _ in range(segment["ticks"]):
            contacts = []
            if segment["contact"] is not None:
                pick, push = segment["contact"]
                link = 1 + pick % robot.nv
                point = robot.equivalent_point(link, q)
                contacts = [wbc.Contact(link, np.array(push, dtype=float), point)]
            inputs = (q, qdot, np.array(segment["force"][:m]), contacts, segment["mode"], target)
            calls = len(ref_paths)
            ref, alt, got = full.step(*inputs), reduced.step(*inputs), compiled.step(*inputs)
            worst = max(worst, max((c for _, c in ref_paths[calls:]), default=1.0))
            if _levels_differ(got, ref) or _levels_differ(got, alt):
                return  # the states now follow two different, equally valid commands
            _same_tick(k, got, ref, ROUND_OFF * worst)
            _same_tick(k, got, alt, ROUND_OFF * worst)
            if got.backend in COMPILED:
                paths = [answered for answered, _ in ref_paths[calls:]]
                assert paths == [tick.direct], k  # the same solve path
                solved_on = tick._core.reduced
                if name == "panda":
                    assert got.backend == "compiled" and solved_on == 0, k
                elif got.backend == "compiled":  # on the chain
                    links = [c.link for c in contacts]
                    outside = np.setdiff1d(np.arange(robot.nv), chain_columns(robot, links))
                    assert solved_on == robot.nv - outside.size, k
                    if tick.direct:  # q̇ = 0 off it on both (then into the same bounds)
                        assert np.array_equal(got.qdot[outside], ref.qdot[outside]), k
                else:
                    assert got.backend == FULL_SOLVE[solved_on], k
            qdot = ref.qdot
            q = q + full.config.period * qdot
            k += 1


def test_the_benchmark_tick_is_reduced(core: ModuleType) -> None:
    """Talos with one contact on the EE's arm: every compiled tick on the 9 chain columns
    (the torso's 2 and the arm's 7), q̇ the Python reference's."""
    robot = _robot("talos")
    full = wbc.UnifiedController(robot, ControllerConfig(backend="python"))
    compiled = wbc.UnifiedController(robot, ControllerConfig(backend="compiled"))
    assert compiled._tick is not None
    q, qdot = _start(robot, 0.5, None), np.zeros(robot.nv)
    link = robot.link_index("arm_left_4_link")
    columns = chain_columns(robot, [link])
    assert columns.size == 9 and np.array_equal(columns, chain_columns(robot))
    labels = []
    for k in range(20):
        point = robot.equivalent_point(link, q)
        contacts = [wbc.Contact(link, np.array([0.0, 3.0, 6.0]), point)]
        force = np.array([2.0, -1.0, 0.5, 0.0, 0.1, 0.0])
        ref = full.step(q, qdot, force, contacts)
        got = compiled.step(q, qdot, force, contacts)
        labels.append(got.backend)
        _same_tick(k, got, ref)
        if got.backend == "compiled":
            assert compiled._tick._core.reduced == columns.size
        qdot = ref.qdot
        q = q + full.config.period * qdot
    assert labels[0] == "python (compiled declined: contacts)"  # the onset is Python's
    assert labels[1:] == ["compiled"] * 19


@pytest.mark.parametrize("contact", [False, True])
@pytest.mark.parametrize("beyond", ["lower", "upper", "at"])
def test_a_bound_off_the_chain_stays_exact(core: ModuleType, beyond: str, contact: bool) -> None:
    """A leg joint beyond (or exactly at) its limit: a recovery bound that asks it to move
    (or a bound at zero). The direct path's q̇ is zero there on the full problem too, and the
    bounds are checked on every joint: the core still solves on the chain, and the tick is
    the full reference's (the recovery clips the free-motion command; with the contact the
    closed form misses the bound, and the priority levels run in Python)."""
    robot = _robot("talos")
    full = wbc.UnifiedController(robot, ControllerConfig(backend="python"))
    compiled = wbc.UnifiedController(robot, ControllerConfig(backend="compiled"))
    q = _start(robot, 0.5, None)
    j = robot.model.joints[robot.model.getJointId("leg_left_4_joint")].idx_v
    assert j not in chain_columns(robot)
    lo, hi = robot.position_lower[j], robot.position_upper[j]
    q[j] = {"lower": lo - 1e-3, "upper": hi + 1e-3, "at": hi}[beyond]
    link = robot.link_index("arm_left_4_link")
    force = np.array([2.0, -1.0, 0.5, 0.0, 0.1, 0.0])
    qdot = np.zeros(robot.nv)
    for k in range(4):
        contacts = []
        if contact:
            contacts = [
                wbc.Contact(link, np.array([0.0, 3.0, 6.0]), robot.equivalent_point(link, q))
            ]
        ref = full.step(q, qdot, force, contacts)
        got = compiled.step(q, qdot, force, contacts)
        _same_tick(k, got, ref)
        if beyond != "at":  # the recovery moves the leg joint back
            assert got.qdot[j] != 0.0
        if not contact or k > 0:
            expected = "python (compiled declined: priority levels)" if contact else "compiled"
            if beyond == "at" and contact:
                expected = "compiled"  # the bound at zero is met by the chain's q̇ = 0
            assert got.backend == expected, k
        if got.backend == "compiled":
            assert compiled._tick._core.reduced == 9
        qdot = ref.qdot
        q = q + full.config.period * qdot


def test_the_svd_path_with_a_bound_off_the_chain_solves_every_joint(core: ModuleType) -> None:
    """Where the direct path declines (no regularisation, four wrist joints held: J loses
    rank), the SVD answers; it leaves round-off on the full problem's zero columns, which a
    bound at zero there (a knee at its lower limit 0) would turn into a scaled command. The
    core then solves on every joint, the reference's tick, and says so in ``Command.backend``."""
    robot = wbc.load_robot("talos")  # its own model: the velocity limits change
    limits = robot.model.velocityLimit.copy()
    for name in ("arm_left_4_joint", "arm_left_5_joint", "arm_left_6_joint", "arm_left_7_joint"):
        limits[robot.model.joints[robot.model.getJointId(name)].idx_v] = 0.0  # held
    robot.model.velocityLimit = limits
    off = AdaptiveDamping(threshold=0.0)
    options: dict[str, Any] = {"regularization": 0.0, "solver_options": {"adaptive_damping": off}}
    full = wbc.UnifiedController(robot, ControllerConfig(**options, backend="python"))
    compiled = wbc.UnifiedController(robot, ControllerConfig(**options, backend="compiled"))
    q = np.zeros(robot.nv)
    outside = np.setdiff1d(np.arange(robot.nv), chain_columns(robot))
    assert np.any(robot.position_lower[outside] == q[outside])  # a bound at zero off the chain
    force = np.array([2.0, -1.0, 0.5, 0.0, 0.1, 0.0])
    ref = full.step(q, np.zeros(robot.nv), force)
    got = compiled.step(q, np.zeros(robot.nv), force)
    assert compiled._tick is not None and not compiled._tick.direct  # the SVD answered
    assert got.backend == FULL_SOLVE[-1]
    _same_tick(0, got, ref)


def test_chain_kinematics_never_serve_an_earlier_q(core: ModuleType) -> None:
    """After chain ticks at two configurations, every placement and Jacobian a query reads is
    Pinocchio's at the last one (what the chain's update left out is brought up to date)."""
    robot = _robot("talos")
    compiled = wbc.UnifiedController(robot, ControllerConfig(backend="compiled"))
    q1 = _start(robot, 0.3, None)
    q2 = _start(robot, 0.7, None)
    for q in (q1, q2):
        got = compiled.step(q, np.zeros(robot.nv), np.zeros(robot.m))
        assert got.backend == "compiled" and compiled._tick._core.reduced == 9
    view = compiled.robot
    model = robot.model
    data = model.createData()
    pin.computeJointJacobians(model, data, q2)
    pin.updateFramePlacements(model, data)
    kinematics = view._kinematics
    leg = model.getJointId("leg_right_6_joint")
    # The first query is off the chain: it must bring the whole model up to q2.
    assert np.allclose(kinematics.joint_placement(leg), data.oMi[leg].homogeneous, atol=1e-14)
    for joint in range(1, model.njoints):
        assert np.allclose(
            kinematics.joint_placement(joint), data.oMi[joint].homogeneous, atol=1e-14
        ), joint
        J = pin.getJointJacobian(model, data, joint, pin.LOCAL_WORLD_ALIGNED)
        assert np.allclose(kinematics.joint_jacobian(joint, 2), J, atol=1e-14), joint
    for frame in range(model.nframes):
        assert np.allclose(
            kinematics.frame_placement(frame), data.oMf[frame].homogeneous, atol=1e-14
        ), frame
    assert np.allclose(view.data.oMi[leg].homogeneous, data.oMi[leg].homogeneous, atol=1e-14)


def test_the_core_full_solve_is_the_reduced_one(core: ModuleType, monkeypatch: Any) -> None:
    """The core with the reduction off (``tick_setup.CORE_CHAINS``) against the core with
    it: the same ticks to round-off, and the reduced one with q̇ = 0 off the chain."""
    robot = _robot("talos")
    reduced = wbc.UnifiedController(robot, ControllerConfig(backend="compiled"))
    monkeypatch.setattr(tick_setup, "CORE_CHAINS", False)
    whole = wbc.UnifiedController(robot, ControllerConfig(backend="compiled"))
    assert reduced._tick._core.has_chain and not whole._tick._core.has_chain
    q, qdot = _start(robot, 0.4, None), np.zeros(robot.nv)
    target = robot.ee_position(q) + np.array([0.04, -0.02, 0.03])
    outside = np.setdiff1d(np.arange(robot.nv), chain_columns(robot))
    for k in range(30):
        force = np.array([3.0, -1.0, 0.5, 0.1, 0.0, -0.1]) * np.cos(k / 7)
        a = whole.step(q, qdot, force, [], "autonomous", target)
        b = reduced.step(q, qdot, force, [], "autonomous", target)
        assert a.backend == b.backend == "compiled"
        _same_tick(k, b, a)
        assert np.all(b.qdot[outside] == 0.0)
        qdot = a.qdot
        q = q + whole.config.period * qdot
