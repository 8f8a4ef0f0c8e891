"""The momentum observer with a perfect model: a first-order lag of τ_ext, and its limits."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import wbc
from wbc.defaults import DEFAULT_PERIOD
from wbc.estimation import (
    MomentumObserver,
    Touch,
    default_gravity,
    rehearse,
    sinusoid_reference,
)

T = DEFAULT_PERIOD  # the controller's default T_s


def momentum_euler_run(robot, gain, steps, touch_link, touch_point, force, q0=None):
    """The true arm integrated in (q, p) by explicit Euler at the observer's own period.

    ``p_k = p_{k−1} + T (τ + Cᵀq̇ − g + τ_ext)_{k−1}``, ``q_k = q_{k−1} + T q̇_{k−1}``,
    ``q̇_k = M(q_k)⁻¹ p_k``: a consistent first-order integrator of the exact dynamics under
    which the discrete observer must equal the discrete lag of τ_ext to round-off.
    """
    model = pin.Model(robot.model)
    model.gravity.linear = default_gravity(robot)
    data = model.createData()
    q = robot.neutral() + 0.3 if q0 is None else np.array(q0, dtype=float)
    qdot = np.zeros(robot.nv)
    observer = MomentumObserver(robot.model, gain, T, default_gravity(robot))
    residuals, external = [], []
    for k in range(steps):
        # Gravity compensation, light damping (explicit Euler needs D T / m < 2) and a wave.
        g_q = pin.computeGeneralizedGravity(model, data, q)
        tau = g_q - 1.0 * qdot + 2.0 * np.sin(3.0 * k * T + np.arange(robot.nv))
        pin.computeJointJacobians(model, data, q)
        x = data.oMi[touch_link].act(np.asarray(touch_point, dtype=float))
        J = pin.getJointJacobian(model, data, touch_link, pin.LOCAL_WORLD_ALIGNED)
        Jv = J[:3] - pin.skew(x - data.oMi[touch_link].translation) @ J[3:]
        f = force * min(1.0, k * T / 0.05)
        tau_ext = Jv.T @ f
        residuals.append(observer.update(q, qdot, tau))
        external.append(tau_ext)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        C = pin.computeCoriolisMatrix(model, data, q, qdot)
        g = pin.computeGeneralizedGravity(model, data, q)
        p = M @ qdot + T * (tau + C.T @ qdot - g + tau_ext)
        q = q + T * qdot
        M = pin.crba(model, data, q)
        qdot = np.linalg.solve(np.triu(M) + np.triu(M, 1).T, p)
    return np.array(residuals), np.array(external)


def discrete_lag(signal, gain):
    """``ℓ_k = (1 − kT) ℓ_{k−1} + kT s_{k−1}``, ``ℓ_0 = 0``: the lag 1/(1 + s/k) sampled."""
    out = np.zeros_like(signal)
    for k in range(1, len(signal)):
        out[k] = (1.0 - gain * T) * out[k - 1] + gain * T * signal[k - 1]
    return out


@pytest.mark.parametrize("name, link", [("planar4", 2), ("planar4", 4), ("panda", 4), ("panda", 7)])
def test_residual_is_the_first_order_lag_of_the_external_torque(name, link):
    robot = wbc.load_robot(name)
    gain = 150.0
    r, tau_ext = momentum_euler_run(
        robot, gain, 300, link, [0.05, 0.03, 0.02], np.array([12.0, -20.0, 7.0])
    )
    lag = discrete_lag(tau_ext, gain)
    scale = np.abs(tau_ext).max()
    assert scale > 1.0
    assert np.abs(r - lag).max() <= 1e-6 * scale
    # The lag is not the torque itself: the test can tell them apart.
    assert np.abs(r - tau_ext).max() > 1e-2 * scale


def test_residual_converges_to_the_external_torque_on_the_real_dynamics():
    """ABA at 10 sub-steps, the observer at 1 kHz: r is the lag of τ_ext up to O(T).

    On dynamics integrated finer than the observer samples them, the observer's Euler
    quadrature of ``Cᵀq̇ − g`` is only first-order accurate: the gap to the lag halves when
    ``T`` halves (about 1.8 % of the peak torque at 1 kHz for this motion).
    """
    robot = wbc.load_robot("planar4")
    ref = sinusoid_reference(np.array([0.3, 0.6, 0.5, 0.4]), 0.3, 0.5)
    touch = Touch(3, np.array([0.2, 0.04, 0.0]), np.array([0.0, -25.0, 0.0]), onset=0.1, rise=0.03)
    errors = []
    for period in (2e-3, 1e-3):
        log = rehearse(robot, ref, 0.4, period=period, substeps=10, touches=[touch])
        obs = MomentumObserver(robot.model, 100.0, period, default_gravity(robot))
        r = np.array(
            [
                obs.update(q, v, tau)
                for q, v, tau in zip(log.q, log.qdot, log.tau_measured, strict=True)
            ]
        )
        lag = np.zeros_like(r)
        for k in range(1, len(r)):
            lag[k] = (1.0 - 100.0 * period) * lag[k - 1] + 100.0 * period * log.tau_ext[k - 1]
        errors.append(np.abs(r - lag).max())
    scale = np.abs(log.tau_ext).max()
    assert errors[1] < 3e-2 * scale
    assert 0.4 * errors[0] < errors[1] < 0.6 * errors[0]  # first order in T


def test_observer_rejects_unstable_gains_and_bad_input():
    robot = wbc.load_robot("planar4")
    with pytest.raises(ValueError, match="k_i T"):
        MomentumObserver(robot.model, 1000.0, T)
    with pytest.raises(ValueError, match="> 0"):
        MomentumObserver(robot.model, -1.0, T)
    obs = MomentumObserver(robot.model, 100.0, T)
    with pytest.raises(ValueError, match="NaN"):
        obs.update(np.zeros(4), np.array([0.0, np.nan, 0.0, 0.0]), np.zeros(4))
    with pytest.raises(ValueError, match="shape"):
        obs.update(np.zeros(3), np.zeros(4), np.zeros(4))


def test_observe_then_hold_is_update():
    """The split interface (torque known after the period) gives the same residuals."""
    robot = wbc.load_robot("panda")
    ref = sinusoid_reference(np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]), 0.2, 0.7)
    log = rehearse(robot, ref, 0.1, substeps=2)
    a = MomentumObserver(robot.model, 200.0, T, default_gravity(robot))
    b = MomentumObserver(robot.model, 200.0, T, default_gravity(robot))
    for k in range(len(log.t)):
        ra = a.update(log.q[k], log.qdot[k], log.tau_measured[k])
        if k > 0:
            b.hold(log.tau_measured[k - 1])
        rb = b.observe(log.q[k], log.qdot[k])
        assert np.array_equal(ra, rb)
    with pytest.raises(ValueError, match="hold"):
        b.observe(log.q[0], log.qdot[0])
