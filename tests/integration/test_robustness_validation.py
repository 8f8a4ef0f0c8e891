"""Validation that leaves nothing half-applied.

* An SE3 target must be a rotation (``RᵀR ≈ I``, ``det R = +1``): zeros, ``1e-300·I``,
  reflections, scaled and sheared matrices are a ``ValueError`` with the state unchanged.
* ``contacts`` of the wrong type is a ``ValueError``, never a ``TypeError``.
* A tick whose internal state would become non-finite is rejected (``ValueError``) and rolled
  back: the next tick computes what it would have computed without the rejected one.
* Configurations that would overflow or cannot keep a bounded state are rejected when built,
  with the field named.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import wbc
import wbc.admittance.ee_admittance as ee_module
from wbc.admittance.contact import ContactAdmittance
from wbc.controller.config import CooperativeConfig

PANDA = wbc.load_robot("panda")
PLANAR = wbc.load_robot("planar4")
Q_PANDA = np.array([0.1, 0.5, 0.2, -1.5, 0.3, 1.2, 0.4])
Q_PLANAR = np.array([0.3, 0.6, -0.4, 0.5])
GOAL = PANDA.ee_position(Q_PANDA) + np.array([0.05, -0.02, 0.03])


def shear() -> np.ndarray:
    S = np.eye(3)
    S[0, 1] = 0.3
    return S


BAD_ROTATIONS = {
    "zeros": np.zeros((3, 3)),
    "1e-300 I": 1e-300 * np.eye(3),
    "reflection": np.diag([1.0, 1.0, -1.0]),
    "scaled": 2.0 * np.eye(3),
    "sheared": shear(),
    "nearly orthonormal (1e-4 off)": pin.utils.rpyToMatrix(0.1, 0.2, 0.3) * (1.0 + 1e-4),
}


def warm(controller: wbc.UnifiedController) -> None:
    for k in range(20):
        force = np.array([3.0, -2.0, 1.0, 0.0, 0.0, 0.0]) * np.sin(0.1 * k)
        controller.step(Q_PANDA, np.zeros(7), ee_force=force, mode="autonomous", target=GOAL)


@pytest.mark.parametrize("case", list(BAD_ROTATIONS))
def test_a_target_that_is_not_a_rotation_is_rejected_with_the_state_unchanged(case):
    used, twin = wbc.UnifiedController(PANDA), wbc.UnifiedController(PANDA)
    warm(used)
    warm(twin)
    target = pin.SE3(np.eye(3), GOAL)
    target.rotation = BAD_ROTATIONS[case]  # pin.SE3 stores what it is given
    with pytest.raises(ValueError, match="rotation"):
        used.step(Q_PANDA, np.zeros(7), mode="autonomous", target=target)
    a = used.step(Q_PANDA, np.zeros(7), mode="autonomous", target=GOAL)
    b = twin.step(Q_PANDA, np.zeros(7), mode="autonomous", target=GOAL)
    np.testing.assert_array_equal(a.qdot, b.qdot)
    assert np.all(np.isfinite(a.qdot)) and a.solve.status != "stopped"


def test_a_proper_rotation_is_accepted():
    rotation = pin.utils.rpyToMatrix(0.1, -0.2, 0.3)
    command = wbc.UnifiedController(PANDA).step(
        Q_PANDA, np.zeros(7), mode="autonomous", target=pin.SE3(rotation, GOAL)
    )
    assert np.all(np.isfinite(command.goal_error)) and np.any(command.qdot != 0.0)


@pytest.mark.parametrize("contacts", [5, 1.5, object(), "link", b"x", 0, None])
def test_contacts_of_the_wrong_type_are_a_value_error(contacts):
    with pytest.raises(ValueError, match="contacts"):
        wbc.UnifiedController(PLANAR).step(Q_PLANAR, np.zeros(4), contacts=contacts)


def test_a_single_contact_and_any_iterable_of_contacts_are_accepted():
    contact = wbc.Contact(3, [20.0, -10.0, 0.0])
    ctrl = [wbc.UnifiedController(PLANAR) for _ in range(3)]
    a = ctrl[0].step(Q_PLANAR, np.zeros(4), contacts=contact)
    b = ctrl[1].step(Q_PLANAR, np.zeros(4), contacts=iter([contact]))
    c = ctrl[2].step(Q_PLANAR, np.zeros(4), contacts=[contact])
    np.testing.assert_array_equal(a.qdot, c.qdot)
    np.testing.assert_array_equal(b.qdot, c.qdot)


@pytest.mark.parametrize("stage", ["spring", "rls", "contact"])
def test_a_tick_whose_state_would_be_non_finite_is_rejected_and_rolled_back(stage, monkeypatch):
    used, twin = wbc.UnifiedController(PLANAR), wbc.UnifiedController(PLANAR)
    contact = [wbc.Contact(3, [20.0, -10.0, 0.0])]
    for ctrl in (used, twin):  # both with a live contact and a primed k_h estimate
        for k in range(5):
            ctrl.step(Q_PLANAR, np.full(4, 0.01 * k), ee_force=[2.0 * k, 1.0], contacts=contact)
    if stage == "spring":
        monkeypatch.setattr(ee_module, "spring_step", lambda *a, **k: [np.inf, 0.0])
    elif stage == "rls":
        real = ee_module.HumanStiffnessEstimator.update

        def poisoned(self, position, force):
            out = real(self, position, force)
            out[0] = np.nan
            return out

        monkeypatch.setattr(ee_module.HumanStiffnessEstimator, "update", poisoned)
    else:

        def diverging(self, force):  # mutates the state, as a real overflow would
            self.velocity[:] = np.inf
            self.ticks += 1
            return self.velocity

        monkeypatch.setattr(ContactAdmittance, "step", diverging)
    with pytest.raises(ValueError, match="rolled back"):
        used.step(Q_PLANAR, np.full(4, 0.05), ee_force=[9.0, -4.0], contacts=contact)
    monkeypatch.undo()
    np.testing.assert_array_equal(used.ee_velocity_state, twin.ee_velocity_state)
    assert used.active_contacts == twin.active_contacts
    for k in range(5):
        a = used.step(Q_PLANAR, np.full(4, 0.02), ee_force=[3.0, k], contacts=contact)
        b = twin.step(Q_PLANAR, np.full(4, 0.02), ee_force=[3.0, k], contacts=contact)
        np.testing.assert_array_equal(a.qdot, b.qdot)
        np.testing.assert_array_equal(a.human_stiffness, b.human_stiffness)


@pytest.mark.parametrize(
    "field, kwargs",
    [
        ("v_max", {"v_max": 1e160}),
        ("zeta", {"zeta": 1e200}),
        ("mass", {"mass": 1e300}),
        ("mass", {"mass": 1e-300}),
        ("period", {"period": 1e12}),
        ("contact_damping", {"contact_damping": 1e100}),
        ("regularization", {"regularization": 1e50}),
    ],
)
def test_a_config_that_would_overflow_is_rejected_naming_the_field(field, kwargs):
    with pytest.raises(ValueError, match=field):
        wbc.ControllerConfig(**kwargs)


@pytest.mark.parametrize(
    "field, kwargs",
    [
        ("human_stiffness_max", {"human_stiffness_max": 1e300}),
        ("nominal_damping", {"nominal_damping": 1e30}),
        ("delay_samples", {"delay_samples": 10**6}),
    ],
)
def test_a_cooperative_config_that_would_overflow_is_rejected_naming_the_field(field, kwargs):
    with pytest.raises(ValueError, match=field):
        CooperativeConfig(**kwargs)


@pytest.mark.parametrize(
    "kwargs, names",
    [
        ({"mass": 0.01}, "max_damping"),  # T c/m = 10 ≥ 2 at max_damping = 100
        ({"mass": 2.0, "contact_mass": 0.01, "contact_damping": 1000.0}, "contact_damping"),
    ],
)
def test_euler_settings_that_cannot_stay_bounded_are_rejected_when_built(kwargs, names):
    config = wbc.ControllerConfig(discretization="euler", **kwargs)
    with pytest.raises(ValueError, match=names):
        wbc.UnifiedController(PLANAR, config)


def test_accepted_euler_settings_stay_bounded_in_closed_loop():
    # The default config with Euler passes the check: a 2 s kinematic closed loop to a goal
    # with a pulling hand keeps every state finite and small.
    ctrl = wbc.UnifiedController(PLANAR, wbc.ControllerConfig(discretization="euler"))
    q, qdot = Q_PLANAR.copy(), np.zeros(4)
    goal = PLANAR.ee_pose(Q_PLANAR) + np.array([0.05, -0.04])
    for k in range(2000):
        mode = "autonomous" if k < 1000 else "cooperative"
        force = [5.0 * np.sin(0.01 * k), 0.0]
        command = ctrl.step(q, qdot, ee_force=force, mode=mode, target=goal)
        qdot = command.qdot
        q = q + 1e-3 * qdot
        assert np.abs(ctrl.ee_velocity_state).max() < 1.0
