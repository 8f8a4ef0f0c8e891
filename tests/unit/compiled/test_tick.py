"""The one-call tick (``wbc.controller.compiled_tick``): options, declines, state handover.

The compiled backend runs a free-motion ``kkt`` tick in one call of the core and declines
everything else to the Python tick *before acting* (``Command.backend`` says why). Here:

* config variants of every option the one-call tick covers (Euler, per-axis switch, no tank,
  no held stiffness, no switch, no resume gap, no joint limits, no rise limit, a hand
  damping, a given ``ṗ_o``): 60 ticks of mode changes, forces and a sensor fault, each equal
  to the Python reference (``q̇`` 1e-10 relative, states 1e-12, same status and message);
* the state handed over in both directions: compiled → Python at a contact, Python →
  compiled once the contact set is idle again, across a reset and a live config change;
* the config-level declines and their labels;
* bad inputs raise the Python tick's errors, and leave the state unchanged.
"""

from __future__ import annotations

import pickle
from dataclasses import fields, replace
from types import ModuleType
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

import wbc
from wbc.controller.compiled_tick import DECLINE_REASONS
from wbc.controller.config import (
    ContactReleaseConfig,
    ContactSafetyConfig,
    ControllerConfig,
    CooperativeConfig,
)
from wbc.safety.pfl_config import PowerForceLimitingConfig
from wbc.solvers import make_solver

DECLINED = "python (compiled declined: "
STATE_FIELDS = (
    "ee_velocity",
    "damping",
    "intention_damping",
    "reference_damping",
    "critical_damping",
    "stability_damping",
    "stiffness",
    "goal_error",
    "tank_energy",
    "frontier_stiffness",
)


def _same(k: int, got: wbc.Command, ref: wbc.Command) -> None:
    where = f"tick {k}"
    # The compiled tick fills its frozen dataclasses field by field (the Command's
    # diagnostics on first read): every field is set.
    assert isinstance(got, wbc.Command)
    values = {f.name: getattr(got, f.name) for f in fields(wbc.Command)}
    assert vars(got).keys() - {"_lazy"} == vars(ref).keys() == values.keys(), where
    assert vars(got.solve).keys() == vars(ref.solve).keys(), where
    np.testing.assert_allclose(got.qdot, ref.qdot, rtol=1e-10, atol=1e-12, err_msg=where)
    for name in STATE_FIELDS:
        a, b = getattr(got, name), getattr(ref, name)
        if b is None:
            assert a is None, f"{where}: {name}"
            continue
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12, err_msg=f"{where}: {name}")
    np.testing.assert_allclose(got.human_stiffness, ref.human_stiffness, rtol=1e-10)
    assert np.array_equal(got.delta, ref.delta), where
    assert type(got.delta) is type(ref.delta), where
    for name in ("mode", "heaviside", "sensor_faults", "ee_held", "ee_state_limited"):
        assert getattr(got, name) == getattr(ref, name), f"{where}: {name}"
    s, r = got.solve, ref.solve
    for name in ("status", "method", "fallback", "message", "relaxed_level", "priority"):
        assert getattr(s, name) == getattr(r, name), f"{where}: {name}"
    for name in ("task_residual", "bound_violation", "contact_residual"):
        assert abs(getattr(s, name) - getattr(r, name)) <= 1e-10, f"{where}: {name}"


def _pair(robot: wbc.Robot, **options: Any) -> tuple[wbc.UnifiedController, ...]:
    reference = wbc.UnifiedController(robot, ControllerConfig(**options))
    compiled = wbc.UnifiedController(robot, ControllerConfig(**options, backend="compiled"))
    return reference, compiled


def _inputs(robot: wbc.Robot, k: int, home: np.ndarray) -> dict[str, Any]:
    """Tick ``k`` of a deterministic sequence: modes, targets, forces, one sensor fault."""
    m = robot.m
    force = 6.0 * np.sin(0.3 * k + np.arange(m))
    if k == 23:
        force = force + 1e4  # beyond force_limit: a sensor fault
    autonomous = (k // 15) % 2 == 1
    target = (home[:m] if m < 3 else home) + 0.04 * np.cos(0.1 * k) if autonomous else None
    return {
        "ee_force": force,
        "mode": "autonomous" if autonomous else "cooperative",
        "target": target,
    }


VARIANTS = {
    "euler": {"discretization": "euler"},
    "per-axis switch": {"cooperative": CooperativeConfig(per_axis_switch=True)},
    "no tank": {"cooperative": CooperativeConfig(tank_capacity=None)},
    "no held stiffness": {"cooperative": CooperativeConfig(stiffness_force_resolution=None)},
    "no switch": {"cooperative": CooperativeConfig(stability=False)},
    "no rise limit": {"cooperative": CooperativeConfig(stiffness_max_rise=None)},
    "hand damping": {"cooperative": CooperativeConfig(human_damping=20.0)},
    "no resume gap": {"resume_gap": None},
    "no joint limits": {"joint_limits": False},
    "task priority": {"priority": "task"},
    "no adaptive damping": {"solver_options": {"adaptive_damping": None}},
}


@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("name", ["planar4", "panda"])
def test_one_call_tick_equals_python_tick_on_every_option(
    core: ModuleType, name: str, variant: str, request: pytest.FixtureRequest
) -> None:
    robot = request.getfixturevalue(name) if name == "planar4" else wbc.load_robot(name)
    reference, compiled = _pair(robot, **VARIANTS[variant])
    q = robot.neutral() + 0.3
    qdot = np.zeros(robot.nv)
    home = robot.ee_position(q)
    for k in range(60):
        inputs = _inputs(robot, k, home)
        ref, got = reference.step(q, qdot, **inputs), compiled.step(q, qdot, **inputs)
        assert got.backend == "compiled", k
        _same(k, got, ref)
        qdot = ref.qdot
        q = q + reference.config.period * qdot
    np.testing.assert_allclose(compiled.ee_velocity_state, reference.ee_velocity_state, atol=1e-12)


def test_given_task_velocity_is_the_state(core: ModuleType, planar4: wbc.Robot) -> None:
    reference, compiled = _pair(planar4)
    q, qdot = planar4.neutral() + 0.3, np.zeros(planar4.nv)
    for k in range(8):
        task = np.array([0.02 * k, -0.01])
        ref = reference.step(q, qdot, task_velocity=task)
        got = compiled.step(q, qdot, task_velocity=list(task))  # any vector-like, as in Python
        assert got.backend == "compiled"
        _same(k, got, ref)
        q, qdot = q + 1e-3 * ref.qdot, ref.qdot


def test_state_moves_between_the_ticks(core: ModuleType, planar4: wbc.Robot) -> None:
    """Compiled → Python at a contact, Python → compiled once the contact set is idle (a
    quick release without memory), then across a reset and a live config change."""
    options = {
        "contact_release": ContactReleaseConfig(hold_time=0.002, release_speed=1.0),
        "contact_safety": ContactSafetyConfig(memory_time=0.0),
    }
    reference, compiled = _pair(planar4, **options)
    q, qdot = planar4.neutral() + 0.3, np.zeros(planar4.nv)
    home = planar4.ee_position(q)
    labels = []
    for k in range(90):
        if k == 60:
            for controller in (reference, compiled):
                controller.reset()
        if k == 70:
            for controller in (reference, compiled):
                controller.update_config(contact_damping=150.0, v_max=0.2)
        contacts = [wbc.Contact(3, np.array([5.0, -3.0, 0.0]))] if 10 <= k < 14 else []
        inputs = _inputs(planar4, k, home)
        ref = reference.step(q, qdot, contacts=contacts, **inputs)
        got = compiled.step(q, qdot, contacts=contacts, **inputs)
        labels.append(got.backend)
        _same(k, got, ref)
        qdot = ref.qdot
        q = q + reference.config.period * qdot
    assert labels[:10] == ["compiled"] * 10
    assert labels[10:14] == [f"{DECLINED}contacts)"] * 4
    back = labels.index("compiled", 14)  # the contact released: the one-call tick again
    assert set(labels[14:back]) == {f"{DECLINED}contact set active)"}
    assert back < 40 and labels[back:] == ["compiled"] * (90 - back)


def test_config_declines_are_reported(core: ModuleType, planar4: wbc.Robot) -> None:
    pfl = PowerForceLimitingConfig()
    cases = {
        "method paper": ({"method": "paper"}, None),
        "power-and-force limiting": ({"power_force_limiting": pfl}, None),
        "a given solver": ({}, make_solver("kkt")),
        "task scale rise bound": ({"contact_safety": {"task_scale_rise_time": 0.5}}, None),
        "k_h confidence bound": ({"cooperative": {"stiffness_confidence": 3.0}}, None),
    }
    for reason, (options, solver) in cases.items():
        reference = wbc.UnifiedController(planar4, ControllerConfig(**options), solver=solver)
        compiled = wbc.UnifiedController(
            planar4,
            ControllerConfig(**options, backend="compiled"),
            solver=None if solver is None else make_solver("kkt"),
        )
        q, qdot = planar4.neutral() + 0.3, np.zeros(planar4.nv)
        for k in range(5):
            ref = reference.step(q, qdot, np.array([4.0, -1.0]))
            got = compiled.step(q, qdot, np.array([4.0, -1.0]))
            assert got.backend == f"{DECLINED}{reason})", reason
            _same(k, got, ref)
            q, qdot = q + 1e-3 * ref.qdot, ref.qdot


BAD_INPUTS = {
    "q": {"q": np.full(4, np.nan)},
    "qdot": {"qdot": np.zeros(3)},
    "ee_force": {"ee_force": np.array([np.inf, 0.0])},
    "mode": {"mode": "dancing"},
    "target": {"mode": "autonomous"},
    "task_velocity": {"task_velocity": np.array([1.0, 2.0, 3.0])},
}


@pytest.mark.parametrize("bad", BAD_INPUTS)
def test_bad_inputs_raise_like_python(core: ModuleType, planar4: wbc.Robot, bad: str) -> None:
    reference, compiled = _pair(planar4)
    q, qdot = planar4.neutral() + 0.3, np.zeros(planar4.nv)
    force = np.array([3.0, 1.0])
    for k, controller in enumerate((reference, compiled)):
        controller.step(q, qdot, force)
        inputs = {"q": q, "qdot": qdot, "ee_force": force, **BAD_INPUTS[bad]}
        with pytest.raises(ValueError) as raised:
            controller.step(**inputs)
        if k == 0:
            expected = str(raised.value)
        else:
            assert str(raised.value) == expected
    # The state is unchanged: the next ticks agree (and the compiled one is back in the core).
    for k in range(3):
        ref, got = reference.step(q, qdot, force), compiled.step(q.tolist(), qdot, force)
        assert got.backend == "compiled"
        _same(k, got, ref)


def _same_contacts(k: int, got: wbc.Command, ref: wbc.Command) -> None:
    assert len(got.contacts) == len(ref.contacts), k
    for a, b in zip(got.contacts, ref.contacts, strict=True):
        assert (a.link, a.links, a.axes, a.onset, a.age, a.joined) == (
            b.link,
            b.links,
            b.axes,
            b.onset,
            b.age,
            b.joined,
        ), k
        for name in ("point", "force", "velocity", "normal"):
            np.testing.assert_allclose(getattr(a, name), getattr(b, name), atol=1e-12)
    s, r = got.solve, ref.solve
    assert (s.contact_rank, s.rank_deficient) == (r.contact_rank, r.rank_deficient), k
    for name in ("feasible_contact_residual", "normal_violation"):
        assert abs(getattr(s, name) - getattr(r, name)) <= 1e-10, f"tick {k}: {name}"
    assert got.remembered_points == ref.remembered_points, k


@pytest.mark.parametrize("name", ["planar4", "panda"])
def test_steady_contact_runs_in_one_call(
    core: ModuleType, name: str, request: pytest.FixtureRequest
) -> None:
    """Onset in Python, then the steady contact in the core (across a live config change),
    then its quiet end and the memory in Python again; a sensor fault on the contact in
    between is Python's too."""
    robot = request.getfixturevalue(name) if name == "planar4" else wbc.load_robot(name)
    reference, compiled = _pair(robot)
    q = robot.neutral() + 0.3
    qdot = np.zeros(robot.nv)
    link = {"planar4": 3, "panda": 4}[name]  # on the Panda's link 3 S is rank-deficient
    push = np.array([4.0, -3.0, 2.0])
    labels = []
    for k in range(60):
        if k == 20:  # a live change in contact: the core's contact state goes back and forth
            for controller in (reference, compiled):
                controller.update_config(contact_damping=150.0)
        force = push * (1.0 + 0.2 * np.sin(0.2 * k))
        if k == 30:
            force = force + 1e4  # a faulty contact sample
        contacts = []
        if k < 45:
            point = robot.equivalent_point(link, q) + 0.01 * np.sin(0.1 * k)
            contacts = [wbc.Contact(link, force, point)]
        inputs = _inputs(robot, k, robot.ee_position(robot.neutral() + 0.3))
        ref = reference.step(q, qdot, contacts=contacts, **inputs)
        got = compiled.step(q, qdot, contacts=contacts, **inputs)
        labels.append(got.backend)
        _same(k, got, ref)
        _same_contacts(k, got, ref)
        qdot = ref.qdot
        q = q + reference.config.period * qdot
    assert labels[0] == f"{DECLINED}contacts)"  # the onset
    # The core runs the steady contact, except where the closed form misses a bound or the
    # row (the priority levels: Python's).
    assert set(labels[1:30]) <= {"compiled", f"{DECLINED}{DECLINE_REASONS[6]})"}
    assert labels[1:30].count("compiled") >= 20
    assert labels[30] == f"{DECLINED}{DECLINE_REASONS[3]})"  # the faulty sample
    # The fault put the link into the contact memory: Python's from then on.
    assert labels[31:45] == [f"{DECLINED}contacts)"] * 14
    assert labels[45:] == [f"{DECLINED}contact set active)"] * 15


def test_targets_mutated_in_place_are_read_again(core: ModuleType) -> None:
    """The core's tick parses a target once, and again when the same object changes."""
    robot = wbc.load_robot("panda")
    reference, compiled = _pair(robot)
    q, qdot = robot.neutral() + 0.3, np.zeros(robot.nv)
    home = robot.ee_placement(q)
    target = pin.SE3(home.rotation, home.translation + 0.03)
    for k in range(20):
        if k == 8:
            target.translation = target.translation - 0.05  # the same SE3, moved
        if k == 14:
            target = home.translation + 0.02  # a position-only goal: the rotation latched
        if k > 14:
            target += 0.001  # the same array, mutated
        ref = reference.step(q, qdot, mode="autonomous", target=target)
        got = compiled.step(q, qdot, mode="autonomous", target=target)
        assert got.backend == "compiled"
        _same(k, got, ref)
        q, qdot = q + 1e-3 * ref.qdot, ref.qdot


def test_compiled_command_reads_like_a_command(core: ModuleType, planar4: wbc.Robot) -> None:
    """Its diagnostics on first read; repr, pickling and dataclasses.replace work."""
    _, compiled = _pair(planar4)
    q, qdot = planar4.neutral() + 0.3, np.zeros(planar4.nv)
    command = compiled.step(q, qdot, np.array([3.0, 1.0]))
    assert set(vars(command)) == {"qdot", "mode", "heaviside", "backend", "_lazy"}
    # A field with a dataclass default, read first (a class attribute would shadow it).
    held = compiled.step(q, qdot, np.array([3e4, 1.0]))
    assert held.ee_held and held.sensor_faults == ("ee_force",)
    fresh = compiled.step(q, qdot, np.array([3.0, 1.0]))
    assert fresh.tank_energy is not None and fresh.frontier_stiffness is not None
    copy = pickle.loads(pickle.dumps(command))
    assert copy.solve.status == command.solve.status == "solved"
    np.testing.assert_array_equal(copy.damping, command.damping)
    assert "damping=" in repr(command)
    plain = replace(command, mode="cooperative")
    assert isinstance(plain, wbc.Command) and plain.backend == "compiled"
    np.testing.assert_array_equal(plain.human_stiffness, command.human_stiffness)
    with pytest.raises(AttributeError):
        command.no_such_field  # noqa: B018


@pytest.mark.parametrize("with_contact", [False, True])
def test_adaptive_damping_near_a_singularity(
    core: ModuleType, planar4: wbc.Robot, with_contact: bool
) -> None:
    """The stretched planar arm pulled out of reach: σ_min of the task (on the contact's null
    space) below the threshold, so the adaptive damping acts; the core computes σ_min from a
    Gram matrix, Python by an SVD."""
    reference, compiled = _pair(planar4)
    q = np.array([0.0, 1e-3, -1e-3, 2e-3])
    qdot = np.zeros(planar4.nv)
    target = planar4.ee_position(q)[:2] * 1.2
    damped = 0
    for k in range(30):
        contacts = []
        if with_contact:
            point = planar4.equivalent_point(2, q)
            contacts = [wbc.Contact(2, np.array([0.0, 6.0, 0.0]), point)]
        ref = reference.step(q, qdot, contacts=contacts, mode="autonomous", target=target)
        got = compiled.step(q, qdot, contacts=contacts, mode="autonomous", target=target)
        _same(k, got, ref)
        damped += got.backend == "compiled"
        qdot = ref.qdot
        q = q + reference.config.period * qdot
    assert damped >= 10
    sigma = np.linalg.svd(planar4.ee_jacobian(q), compute_uv=False)[-1]
    assert sigma < 0.05  # the damping's threshold (AdaptiveDamping): it acted
