"""UnifiedController.update_config: gains change between ticks, the state is kept."""

from __future__ import annotations

import numpy as np
import pytest

import wbc
from wbc.admittance.discrete import zoh_coefficients
from wbc.controller.config import ControllerConfig

Q0 = np.array([0.3, 0.6, 0.5, 0.4])
PUSH = [wbc.Contact("link2", force=[0.0, 20.0, 0.0])]


def _in_contact(config: ControllerConfig | None = None) -> wbc.UnifiedController:
    controller = wbc.UnifiedController(wbc.load_robot("planar4"), config)
    for _ in range(20):
        controller.step(
            Q0, np.zeros(4), contacts=PUSH, mode="autonomous", target=np.array([0.9, 0.9])
        )
    return controller


def test_contact_gains_change_live_and_the_contact_continues_from_its_velocity():
    controller = _in_contact()
    before = controller.step(
        Q0, np.zeros(4), contacts=PUSH, mode="autonomous", target=np.array([0.9, 0.9])
    )
    ee_state = controller.ee_velocity_state
    controller.update_config(contact_mass=2.0, contact_damping=(50.0, 80.0), v_max=0.1)
    assert controller.config.contact_damping == (50.0, 80.0) and controller.config.v_max == 0.1
    np.testing.assert_array_equal(controller.ee_velocity_state, ee_state)
    assert controller.active_contacts == (2,)
    after = controller.step(
        Q0, np.zeros(4), contacts=PUSH, mode="autonomous", target=np.array([0.9, 0.9])
    )
    (state,) = after.contacts
    assert not state.onset and state.age == before.contacts[0].age + 1
    # One tick of Eq. 19 with the new M_c, C_c from the kept velocity (no restart at onset).
    A, b = zoh_coefficients(2.0, np.array([50.0, 80.0]), 1e-3)
    expected = A * before.contacts[0].velocity + b * state.force
    np.testing.assert_allclose(state.velocity, expected, rtol=1e-12)


def test_a_new_config_object_and_nested_cooperative_changes_are_accepted():
    controller = _in_contact()
    controller.update_config(cooperative={"min_damping": 10.0, "stability_margin": 0.2})
    assert controller.config.cooperative.min_damping == 10.0
    assert controller.config.cooperative.stability_margin == 0.2
    assert controller.config.cooperative.max_damping == 100.0  # merged, not replaced
    new = ControllerConfig(contact_damping=300.0, cooperative=controller.config.cooperative)
    controller.update_config(new)
    assert controller.config == new and controller.active_contacts == (2,)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"period": 2e-3}, "period cannot change live"),
        ({"method": "paper"}, "method cannot change live"),
        ({"mass": 3.0}, "mass cannot change live"),
        ({"cooperative": {"robot_lag": 0.01}}, "cooperative.robot_lag cannot change live"),
        ({"contact_damping": -1.0}, "contact_damping must be ≥ 0"),
        ({"contact_damping": (1.0, 2.0, 3.0)}, "contact_damping has 3 entries"),
        ({"v_max": "fast"}, "v_max must be a number"),
        ({"gain": 1.0}, "unknown field gain"),
    ],
)
def test_bad_or_non_live_changes_leave_the_controller_unchanged(changes, message):
    controller = _in_contact()
    config, state = controller.config, controller.ee_velocity_state
    with pytest.raises(ValueError, match=message):
        controller.update_config(**changes)
    assert controller.config is config
    np.testing.assert_array_equal(controller.ee_velocity_state, state)
    assert controller.active_contacts == (2,)


def test_unchanged_gains_give_bit_identical_commands():
    a, b = _in_contact(), _in_contact()
    b.update_config(contact_damping=100.0)  # the default: nothing changes
    for _ in range(50):
        ca = a.step(Q0, np.zeros(4), contacts=PUSH, mode="autonomous", target=np.array([0.9, 0.9]))
        cb = b.step(Q0, np.zeros(4), contacts=PUSH, mode="autonomous", target=np.array([0.9, 0.9]))
        np.testing.assert_array_equal(ca.qdot, cb.qdot)
