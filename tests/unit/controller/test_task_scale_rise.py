"""The bound on how fast the contact governor's task scale rises (opt-in, default off).

``ContactSafetyConfig.task_scale_rise_time``: after the contact memory or a zone slowed the
EE task, its scale may rise at most ``T_s / t_rise`` a tick; it falls at once.
"""

import math

import numpy as np
import pytest
from contact_loops import RELEASE_Q0 as Q0
from contact_loops import released_contact

import wbc
from wbc.compiled.tick_setup import config_decline
from wbc.controller.config import ContactReleaseConfig, ContactSafetyConfig, ControllerConfig
from wbc.errors import ConfigError

TASK = np.array([1.5, -1.0])  # fast: the remembered point would move at about 1 m/s
MEMORY_TIME = 0.06  # s: the memory ends within the test, and the scale wants back to 1


def _released(planar4, rise_time: float) -> wbc.UnifiedController:
    """A controller whose contact on link 2 has just been released, remembered briefly."""
    cfg = ControllerConfig(
        contact_release=ContactReleaseConfig(hold_time=0.0),
        contact_safety=ContactSafetyConfig(memory_time=MEMORY_TIME, task_scale_rise_time=rise_time),
    )
    return released_contact(planar4, cfg)[0]


def _scales(ctrl: wbc.UnifiedController, ticks: int) -> list[wbc.Command]:
    return [ctrl.step(Q0, np.zeros(4), task_velocity=TASK) for _ in range(ticks)]


@pytest.mark.parametrize("rise_time", [0.01, 0.025, 0.1])
def test_the_scale_rises_no_faster_than_the_bound_and_falls_at_once(planar4, rise_time):
    off = _scales(_released(planar4, 0.0), 200)
    on = _scales(_released(planar4, rise_time), 200)
    step = 1e-3 / rise_time  # T_s / t_rise (T_s = 1 ms)
    s_off = np.array([c.governor_scale for c in off])
    s_on = np.array([c.governor_scale for c in on])
    # Without the bound the memory's end is a step of the task scale (the defect).
    assert s_off[0] < 0.5 and s_off[-1] == 1.0
    assert float(np.max(np.diff(s_off))) > 0.5
    # Falling is immediate: the first tick the memory slows the task, both keep its scale.
    assert s_on[0] == pytest.approx(s_off[0], abs=1e-12)
    # Rising: never more than T_s / t_rise a tick, and the ceiling reported is that bound.
    assert float(np.max(np.diff(s_on))) <= step + 1e-12
    for before, now in zip(on, on[1:], strict=False):
        assert now.governor_ceiling == pytest.approx(min(1.0, before.governor_scale + step))
        assert now.governor_scale <= now.governor_ceiling + 1e-12
    # Never faster than the unbounded governor allows, and it does get back to the task.
    assert np.all(s_on <= s_off + 1e-9)
    assert s_on[-1] == 1.0
    # The task kept is the scaled task (the EE state holds it: no wind-up).
    for cmd in on:
        np.testing.assert_allclose(cmd.ee_velocity, cmd.governor_scale * TASK, atol=1e-9)
    # While rising, the bound (not the memory) set the scale.
    rising = np.flatnonzero((s_on < 1.0) & (s_off == 1.0))
    assert rising.size >= int(0.5 / step)
    assert all(on[k].governor_scale == on[k].governor_ceiling for k in rising)


def test_the_rise_state_is_forgotten_on_reset(planar4):
    ctrl = _released(planar4, 0.5)
    cmds = _scales(ctrl, 80)
    assert cmds[-1].governor_scale < 1.0  # still rising
    ctrl.reset()
    fresh = ctrl.step(Q0, np.zeros(4), task_velocity=TASK)
    assert fresh.governor_scale == 1.0 and fresh.governor_ceiling == 1.0


def test_the_rise_state_is_kept_across_a_live_change(planar4):
    ctrl = _released(planar4, 0.5)
    before = _scales(ctrl, 80)[-1].governor_scale
    assert before < 1.0
    ctrl.update_config(v_max=0.4)
    after = ctrl.step(Q0, np.zeros(4), task_velocity=TASK)
    assert after.governor_ceiling == pytest.approx(before + 1e-3 / 0.5)


def test_off_by_default_and_a_controller_that_never_governs_is_unchanged(planar4):
    assert ContactSafetyConfig().task_scale_rise_time == 0.0
    default = wbc.UnifiedController(planar4)
    bounded = wbc.UnifiedController(
        planar4, ControllerConfig(contact_safety={"task_scale_rise_time": 0.5})
    )
    q, qdot = Q0.copy(), np.zeros(4)
    for k in range(50):
        force = np.array([3.0 * math.sin(0.1 * k), 2.0])
        a, b = default.step(q, qdot, force), bounded.step(q, qdot, force)
        assert np.array_equal(a.qdot, b.qdot) and np.array_equal(a.ee_velocity, b.ee_velocity)
        assert a.governor_ceiling == b.governor_ceiling == 1.0
        q, qdot = q + 1e-3 * a.qdot, a.qdot


@pytest.mark.parametrize("bad", [-0.1, math.nan, math.inf, "0.5", True, None, 1e12])
def test_a_bad_rise_time_is_a_config_error(bad):
    with pytest.raises(ConfigError, match="task_scale_rise_time"):
        ContactSafetyConfig(task_scale_rise_time=bad)
    with pytest.raises(ConfigError, match="task_scale_rise_time"):
        ControllerConfig.from_dict({"contact_safety": {"task_scale_rise_time": bad}})


def test_the_rise_time_round_trips_through_a_dict():
    cfg = ControllerConfig(contact_safety=ContactSafetyConfig(task_scale_rise_time=2))
    assert cfg.contact_safety.task_scale_rise_time == 2.0
    data = cfg.to_dict()
    assert data["contact_safety"]["task_scale_rise_time"] == 2.0
    assert ControllerConfig.from_dict(data) == cfg


def test_the_one_call_tick_declines_the_rise_bound(planar4):
    """The governor's scale is Python state: the compiled tick declines the option (and
    runs as before without it)."""
    on = wbc.UnifiedController(
        planar4, ControllerConfig(contact_safety={"task_scale_rise_time": 1.0})
    )
    assert config_decline(on, False) == "task scale rise bound"
    assert config_decline(wbc.UnifiedController(planar4), False) is None


def test_no_bound_while_a_contact_admittance_is_active(planar4):
    """During a held contact its own rows decelerate the arm: a quiet touch's zone slows the
    task, and when the touch presses again the task is back at once (as without the bound)."""
    cfg = ControllerConfig(
        contact_release=ContactReleaseConfig(hold_time=1.0),
        contact_safety=ContactSafetyConfig(task_scale_rise_time=1.0),
    )
    ctrl = wbc.UnifiedController(planar4, cfg)
    planar4.update(Q0)
    point = planar4.equivalent_point(2) + np.array([-0.02, 0.0, 0.0])
    touch = [wbc.Contact(2, [0.0, 5.0, 0.0], point)]
    ctrl.step(Q0, np.zeros(4), contacts=touch, task_velocity=TASK)
    quiet = ctrl.step(Q0, np.zeros(4), task_velocity=TASK)
    assert quiet.contacts and quiet.governor_scale < 0.5  # the quiet touch's zone
    loud = ctrl.step(Q0, np.zeros(4), contacts=touch, task_velocity=TASK)
    assert loud.contacts and loud.governor_ceiling == 1.0 and loud.governor_scale == 1.0
