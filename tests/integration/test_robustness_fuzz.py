"""Fuzzing ``UnifiedController.step``: every call is a clear ``ValueError`` or a safe command.

Inputs are drawn over the whole float line (NaN, ±inf, float max, 1e12 N, ±0, denormals, and
ordinary values), contacts on every link (the base-most and the last, by index or name, with
or without an explicit point, duplicated, unknown), more contact rows than the arm has joints,
targets inside and far outside the workspace, bad modes and shapes. The property:

* a ``ValueError`` with a message, and the controller's state exactly as before the call;
* or a finite command within the URDF joint velocity limits (and, when ``q`` is inside its
  position limits, ``q + T_s q̇`` inside them too), with a finite state afterwards;
* either way, the next valid tick still returns such a command (one bad input never
  poisons the controller).

One controller per (robot, method) is reused: :meth:`UnifiedController.reset` between
examples, then two valid warm-up ticks so that the state (EE velocity, filters, active
contacts) is non-trivial when the fuzzed call arrives.
"""

from __future__ import annotations

import copy
import math
import os

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

import wbc

METHODS = ("kkt", "paper", "osqp", "proxsuite")
ROBOTS = {name: wbc.load_robot(name) for name in ("planar4", "panda")}
#: The QP iteration limits are lowered (defaults: 20 000 / 10 000) so that the many
#: infeasible ticks the fuzz provokes (contacts against the velocity limits) stay cheap; the
#: path they exercise, failure → kkt fallback, is the same.
FUZZ_SOLVER_OPTIONS = {
    "kkt": {},
    "paper": {},
    "osqp": {"max_iter": 500},
    "proxsuite": {"max_iter": 500},
}
CONTROLLERS = {
    (name, method): wbc.UnifiedController(
        robot, wbc.ControllerConfig(method=method, solver_options=FUZZ_SOLVER_OPTIONS[method])
    )
    for name, robot in ROBOTS.items()
    for method in METHODS
}
#: Parts of the controller that are configuration, solver internals or per-tick scratch
#: buffers (overwritten before being read): not state.
NOT_STATE = {
    "robot",
    "config",
    "_solver",
    "_tables",
    "_p",
    "_stiffness",
    "_mass_list",
    "_euler",
    "_vel_lo",
    "_vel_hi",
    "_pos_lo",
    "_pos_hi",
    "_regularization",
    "_zeros",
    "_c_vi",
    "_scratch",
    "_phi",
    "_gain",
    "_err",
    "_period",
    "_m",
    "_saved",
    "parameters",
    "_robot",
    "_cfg",
}
TOL = 1e-6  # the QP acceptance tolerance on bounds (constraint_tol)

SPECIAL = [
    0.0,
    -0.0,
    5e-324,
    -5e-324,
    2.2250738585072014e-308,
    1e12,
    -1e12,
    1e300,
    -1e300,
    1.7976931348623157e308,
    -1.7976931348623157e308,
    math.nan,
    math.inf,
    -math.inf,
]
special = st.sampled_from(SPECIAL)


def snapshot(obj: object, depth: int = 0) -> object:
    """Deep copy of the controller's state (arrays, scalars, contacts, goal)."""
    if isinstance(obj, np.ndarray):
        return obj.copy()
    if isinstance(obj, dict):
        return {k: snapshot(v, depth + 1) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return type(obj)(snapshot(v, depth + 1) for v in obj)
    if hasattr(obj, "__dict__") and depth < 6:
        return {k: snapshot(v, depth + 1) for k, v in vars(obj).items() if k not in NOT_STATE}
    return copy.deepcopy(obj)


def same(a: object, b: object) -> bool:
    if isinstance(a, np.ndarray):
        return isinstance(b, np.ndarray) and np.array_equal(a, b, equal_nan=True)
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def all_finite(state: object) -> bool:
    if isinstance(state, np.ndarray):
        return state.dtype.kind not in "fc" or bool(np.all(np.isfinite(state)))
    if isinstance(state, dict):
        return all(all_finite(v) for v in state.values())
    if isinstance(state, (list, tuple)):
        return all(all_finite(v) for v in state)
    if isinstance(state, float):
        return math.isfinite(state)
    return True


def valid_inputs(robot: wbc.Robot, rng: np.random.Generator) -> dict:
    """A well-formed tick (warm-up and follow-up): q within its limits, moderate forces."""
    n, m = robot.nv, robot.m
    mode = "autonomous" if rng.random() < 0.5 else "cooperative"
    links = rng.permutation(np.arange(1, n + 1))[: rng.integers(0, n + 1)]
    size = m if robot.kind == "planar" else 3
    return {
        "q": rng.uniform(robot.position_lower, robot.position_upper),
        "qdot": rng.uniform(-0.3, 0.3, n),
        "ee_force": rng.uniform(-50.0, 50.0, m),
        "mode": mode,
        "target": rng.uniform(-1.0, 1.0, size) if mode == "autonomous" else None,
        "contacts": [
            {"link": int(k), "force": rng.uniform(-100.0, 100.0, 3), "point": None} for k in links
        ],
    }


VALUE = st.one_of(special, st.floats(), st.floats(-1e3, 1e3))
FIELDS = (
    "q",
    "q_outside",
    "qdot",
    "ee_force",
    "ee_force_shape",
    "contact_force",
    "contact_point",
    "contact_link",
    "every_link",
    "target",
    "target_far",
    "target_shape",
    "mode",
    "task_velocity",
)


def corrupt(vector: np.ndarray, draw) -> np.ndarray:
    """``vector`` with one entry replaced by a drawn value (extreme, special or ordinary)."""
    out = np.array(vector, dtype=float, copy=True)
    out[draw(st.integers(0, out.size - 1))] = draw(VALUE)
    return out


@st.composite
def fuzzed_inputs(draw, robot: wbc.Robot, base: dict) -> dict:
    """``base`` (a valid tick) with zero to three fields corrupted or pushed to extremes."""
    n, m = robot.nv, robot.m
    kwargs = copy.deepcopy(base)
    for field in draw(st.lists(st.sampled_from(FIELDS), max_size=3)):
        if field in ("q", "qdot"):
            kwargs[field] = corrupt(kwargs[field], draw)
        elif field == "q_outside":
            i = draw(st.integers(0, n - 1))
            kwargs["q"][i] = draw(
                st.floats(robot.position_lower[i] - 2.0, robot.position_upper[i] + 2.0)
            )
        elif field == "ee_force":
            force = kwargs["ee_force"]
            if not isinstance(force, np.ndarray) or force.shape != (m,):
                force = np.zeros(m)
            kwargs["ee_force"] = corrupt(force, draw)
        elif field == "ee_force_shape":
            kwargs["ee_force"] = draw(st.sampled_from([None, np.zeros(m + 1), np.zeros((m, 1))]))
        elif field in ("contact_force", "contact_point"):
            link = draw(
                st.one_of(
                    st.sampled_from([1, n]), st.integers(1, n), st.sampled_from(robot.link_names)
                )
            )
            force = corrupt(np.zeros(3), draw) if field == "contact_force" else np.ones(3) * 20
            point = (
                None
                if field == "contact_force"
                else draw(
                    st.one_of(
                        st.just(corrupt(np.zeros(3), draw)),
                        st.just(np.zeros(2)),
                        st.lists(st.floats(-1.5, 1.5), min_size=3, max_size=3).map(np.array),
                    )
                )
            )
            kwargs["contacts"].append({"link": link, "force": force, "point": point})
        elif field == "contact_link":
            bad = draw(st.sampled_from([0, n + 1, -1, "nope", 2.0, True, None]))
            kwargs["contacts"].append({"link": bad, "force": np.ones(3), "point": None})
        elif field == "every_link":
            forces = [corrupt(np.full(3, 30.0), draw) for _ in range(n)]
            kwargs["contacts"] = [
                {"link": i + 1, "force": f, "point": None} for i, f in enumerate(forces)
            ]
        elif field == "target":
            kwargs["mode"] = "autonomous"
            size = m if robot.kind == "planar" else 3
            target = kwargs.get("target")
            if not isinstance(target, np.ndarray) or target.shape != (size,):
                target = np.zeros(size)
            kwargs["target"] = corrupt(target, draw)
        elif field == "target_far":
            kwargs["mode"] = "autonomous"
            size = m if robot.kind == "planar" else 3
            far = np.array(draw(st.lists(st.floats(-1e6, 1e6), min_size=size, max_size=size)))
            if robot.kind == "spatial" and draw(st.booleans()):
                axis_angle = np.array(draw(st.lists(st.floats(-4, 4), min_size=3, max_size=3)))
                far = pin.SE3(pin.exp3(axis_angle), far)
            kwargs["target"] = far
        elif field == "target_shape":
            kwargs["mode"] = "autonomous"
            kwargs["target"] = draw(st.sampled_from([None, np.zeros(m + 2), "goal", np.zeros(1)]))
        elif field == "mode":
            kwargs["mode"] = draw(st.sampled_from(["hover", "", "Autonomous", None]))
        elif field == "task_velocity":
            kwargs["task_velocity"] = corrupt(np.zeros(m), draw)
    return kwargs


def call(controller: wbc.UnifiedController, kwargs: dict) -> wbc.Command:
    contacts = [wbc.Contact(c["link"], c["force"], c["point"]) for c in kwargs["contacts"]]
    return controller.step(**{**kwargs, "contacts": contacts})


def assert_safe(controller: wbc.UnifiedController, command: wbc.Command, q: np.ndarray) -> None:
    robot = controller.robot
    qdot = command.qdot
    assert qdot.shape == (robot.nv,)
    assert np.all(np.isfinite(qdot)), command.solve.message
    assert np.all(np.abs(qdot) <= robot.velocity_limit + TOL), (qdot, command.solve.message)
    assert command.solve.status in (
        "solved",
        "scaled",
        "fallback",
        "stopped",
        "contact_relaxed",
        "recovery_relaxed",
        "non_penetration_relaxed",
        "task_unoptimised",
    )
    if command.solve.status == "stopped":
        assert np.all(qdot == 0.0)
    lo, hi = robot.position_lower, robot.position_upper
    if np.all((q >= lo) & (q <= hi)):
        step = q + controller.config.period * qdot
        assert np.all(step >= lo - TOL * controller.config.period)
        assert np.all(step <= hi + TOL * controller.config.period)
    assert all_finite(snapshot(controller)), "a non-finite value entered the controller state"


def check_property(robot_name: str, data) -> None:
    robot = ROBOTS[robot_name]
    method = data.draw(st.sampled_from(METHODS), label="method")
    rng = np.random.default_rng(data.draw(st.integers(0, 2**32 - 1), label="seed"))
    controller = CONTROLLERS[(robot_name, method)]
    controller.reset()
    for _ in range(2):
        warm = valid_inputs(robot, rng)
        assert_safe(controller, call(controller, warm), warm["q"])
    kwargs = data.draw(fuzzed_inputs(robot, valid_inputs(robot, rng)), label="fuzzed tick")
    before = snapshot(controller)
    try:
        with np.errstate(all="ignore"):
            command = call(controller, kwargs)
    except ValueError as err:
        event("ValueError")
        assert str(err), "a ValueError must say what is wrong"
        assert same(snapshot(controller), before), f"state changed before raising: {err}"
    else:
        event(f"command, status {command.solve.status}")
        assert_safe(controller, command, np.asarray(kwargs["q"], dtype=float))
    after = valid_inputs(robot, rng)
    assert_safe(controller, call(controller, after), after["q"])


#: Examples per property; FUZZ_EXAMPLES scales them (e.g. 0.1 for a quick local run).
SCALE = float(os.environ.get("FUZZ_EXAMPLES", 1.0))


def fuzz(examples: int) -> settings:
    return settings(
        max_examples=max(1, int(examples * SCALE)), suppress_health_check=[HealthCheck.too_slow]
    )


@fuzz(2000)
@given(data=st.data())
def test_planar4_step_is_a_clear_error_or_a_safe_command(data):
    check_property("planar4", data)


@fuzz(2000)
@given(data=st.data())
def test_panda_step_is_a_clear_error_or_a_safe_command(data):
    check_property("panda", data)


@pytest.mark.parametrize("robot_name", ["planar4", "panda"])
@fuzz(200)
@given(data=st.data())
def test_more_contact_rows_than_joints_on_every_link_stay_safe(robot_name, data):
    """Every link in contact at once (``k·n`` rows for ``n`` joints): a safe command."""
    robot = ROBOTS[robot_name]
    method = data.draw(st.sampled_from(METHODS), label="method")
    controller = CONTROLLERS[(robot_name, method)]
    controller.reset()
    q = np.array(
        [
            data.draw(st.floats(a, b))
            for a, b in zip(robot.position_lower, robot.position_upper, strict=True)
        ]
    )
    forces = data.draw(
        st.lists(
            st.lists(
                st.one_of(st.floats(-300, 300), st.sampled_from([0.0, 5e-324, 1e12])),
                min_size=3,
                max_size=3,
            ),
            min_size=robot.nv,
            max_size=robot.nv,
        )
    )
    contacts = [wbc.Contact(i + 1, f) for i, f in enumerate(forces)]
    for _ in range(3):
        command = controller.step(q, np.zeros(robot.nv), contacts=contacts)
        assert_safe(controller, command, q)
    rows = sum(len(c.axes) for c in command.contacts)
    active = len(command.contacts)
    if active == robot.nv:  # every force above the onset threshold
        assert rows > robot.nv
        assert command.solve.rank_deficient
