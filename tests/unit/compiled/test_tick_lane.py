"""The one-call tick's lane (``CompiledTick.run``): ticks of the last core tick's structure
skip the Python checks, every other tick takes the checked path, and nothing else differs.

* the lane is taken exactly where the structure repeats (the same mode, the same target
  object with the same values, no ``ṗ_o``, the same steady contact or none), and the
  checked path runs on each change (a new target, a target mutated in place, a mode change,
  a contact, a given ``ṗ_o``, a ``reset()``), every tick equal to the Python reference;
* a bad input on the lane raises the Python tick's error and changes nothing; vectors that
  are not contiguous float64 arrays (lists, strided views, ints) go through the checked path;
* the frames the core's tick leaves out are brought up to its ``q`` when read.
"""

from __future__ import annotations

from types import ModuleType
from typing import Any

import numpy as np
import pinocchio as pin
import pytest
from test_tick import _pair, _same, _same_contacts

import wbc
from wbc.controller import compiled_tick
from wbc.controller.config import ControllerConfig


def _counting(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """Count the checked path's calls (``CompiledTick._run_checked``)."""
    calls = [0]
    checked = compiled_tick.CompiledTick._run_checked

    def counted(*args: Any) -> Any:
        calls[0] += 1
        return checked(*args)

    monkeypatch.setattr(compiled_tick.CompiledTick, "_run_checked", counted)
    return calls


def test_the_lane_is_taken_where_the_structure_repeats(
    core: ModuleType, monkeypatch: pytest.MonkeyPatch
) -> None:
    robot = wbc.load_robot("panda")
    reference, compiled = _pair(robot)
    calls = _counting(monkeypatch)
    q, qdot = robot.neutral() + 0.3, np.zeros(robot.nv)
    home = robot.ee_placement(q)
    target: Any = pin.SE3(home.rotation, home.translation + 0.03)
    link = 4
    checked = []  # the ticks that took the checked path
    for k in range(40):
        mode, task, contacts = "autonomous", None, []
        if k == 6:
            target = pin.SE3(home.rotation, home.translation + 0.02)  # a new target object
        if k == 10:
            target.translation = target.translation + 0.01  # the same SE3, mutated
        if 14 <= k < 18:
            mode = "cooperative"
        if k == 20:
            task = np.full(robot.m, 0.01)  # a given ṗ_o
        if k == 24:
            target = home.translation + 0.02  # a position-only goal: the rotation latched
        if 30 <= k < 36:  # a contact: its onset is Python's, then the core's
            point = robot.equivalent_point(link, q)
            contacts = [wbc.Contact(link, np.array([4.0, -3.0, 2.0]), point)]
        if k == 36:
            for controller in (reference, compiled):
                controller.reset()
        before = calls[0]
        inputs = {"contacts": contacts, "mode": mode, "target": target, "task_velocity": task}
        ref = reference.step(q, qdot, **inputs)
        got = compiled.step(q, qdot, **inputs)
        _same(k, got, ref)
        _same_contacts(k, got, ref)
        if calls[0] > before:
            checked.append(k)
        q, qdot = q + 1e-3 * ref.qdot, ref.qdot
    # The first tick, each change and the tick after it (a given ṗ_o sets no lane), the
    # contact's onset (declined) and its first core tick, the end of the contact (declined
    # while the contact set is active), the reset.
    assert checked[:8] == [0, 6, 10, 14, 18, 20, 21, 24]
    assert {30, 31}.issubset(checked) and set(range(32, 36)).isdisjoint(checked)
    assert 36 in checked and set(range(37, 40)).isdisjoint(checked)


BAD_INPUTS = {
    "q": {"q": np.full(7, np.nan)},
    "qdot": {"qdot": np.zeros(3)},
    "ee_force": {"ee_force": np.array([np.inf, 0.0, 0.0, 0.0, 0.0, 0.0])},
    "contact force": {"contact": np.array([1e300, 0.0, 0.0])},
}


@pytest.mark.parametrize("bad", BAD_INPUTS)
def test_bad_inputs_on_the_lane_raise_like_python(core: ModuleType, bad: str) -> None:
    robot = wbc.load_robot("panda")
    reference, compiled = _pair(robot)
    q, qdot = robot.neutral() + 0.3, np.zeros(robot.nv)
    point = robot.equivalent_point(4, q)
    force = np.array([4.0, -3.0, 2.0])

    with_contact = bad == "contact force"

    def inputs(**change: Any) -> dict[str, Any]:
        contact = wbc.Contact(4, force, point)
        if "contact" in change:
            object.__setattr__(contact, "force", change.pop("contact"))
        return {"q": q, "qdot": qdot, "contacts": [contact] if with_contact else [], **change}

    for k in range(3):  # (the contact's onset is Python's) then the core's ticks on the lane
        _same(k, compiled.step(**inputs()), reference.step(**inputs()))
    messages = []
    for controller in (reference, compiled):
        with pytest.raises(ValueError) as raised:
            controller.step(**inputs(**BAD_INPUTS[bad]))
        messages.append(str(raised.value))
    assert messages[0] == messages[1]
    for k in range(3):  # the state is unchanged, and the core runs the ticks again
        ref, got = reference.step(**inputs()), compiled.step(**inputs())
        if not with_contact:  # (a contact tick may go to the priority levels: Python's)
            assert got.backend == "compiled"
        _same(k, got, ref)
        _same_contacts(k, got, ref)


def test_vectors_that_are_not_contiguous_floats_take_the_checked_path(core: ModuleType) -> None:
    robot = wbc.load_robot("panda")
    reference, compiled = _pair(robot)
    rows = np.tile(robot.neutral() + 0.3, (2, 1)).T.copy()  # q as a strided column view
    qdot = np.zeros(robot.nv)
    forms = [
        lambda: rows[:, 0],
        lambda: rows[:, 0].tolist(),
        lambda: np.round(rows[:, 0] * 0).astype(int),
        lambda: rows[:, 0].astype(np.float32).astype(float),
    ]
    for k in range(12):
        q = forms[k % len(forms)]()
        force = [1.0, 2.0, 0.0, 0.0, 0.0, 0.0] if k % 3 else np.zeros(6)
        ref = reference.step(q, qdot, force)
        got = compiled.step(q, qdot, force)
        assert got.backend == "compiled"
        _same(k, got, ref)


def test_frames_left_out_by_the_tick_are_read_at_its_q(core: ModuleType) -> None:
    robot = wbc.load_robot("panda")
    compiled = wbc.UnifiedController(robot, ControllerConfig(backend="compiled"))
    q = robot.neutral() + 0.2
    assert compiled.step(q, np.zeros(robot.nv)).backend == "compiled"
    kinematics = compiled.robot._kinematics
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    for frame in range(robot.model.nframes):
        np.testing.assert_allclose(
            kinematics.frame_placement(frame), data.oMf[frame].homogeneous, atol=1e-12
        )
