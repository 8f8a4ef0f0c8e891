"""Singular configurations: bounded commands, reported rank loss, feasible part of the contact.

* planar4 stretched out (``q = 0``) and folded (``q₃ = π``): the EE Jacobian has rank 1. The
  singularity-robust inverse of Eq. 47, ``J^I = (JᵀJ + εI)⁻¹Jᵀ``, inverts a singular value
  ``σ`` as ``σ/(σ² + ε) ≤ 1/(2√ε)``, so ``‖q̇‖ ≤ ‖ṗ_o‖/(2√ε)`` however close ``q`` is to the
  singularity (the plain pseudo-inverse grows like ``1/σ``).
* A contact at the tip of the stretched arm has contact rows ``S = J`` of rank 1 for 2 rows:
  the solve reports ``rank_deficient`` and ``contact_rank = 1`` and meets the feasible part.
* Panda: axes 5 and 7 parallel (``q₆ = 0``, wrist) and axes 1 and 3 collinear (``q₂ = 0``,
  shoulder). The 7-DOF arm keeps a rank-6 EE Jacobian there (redundancy absorbs the lost
  joint), but contacts whose point lies on intersecting joint axes lose rank: the joint-2
  origin lies on axis 1 (link 1: ``S = 0``), the joint-3 and joint-4 origins on axes 2 and 3
  (links 2, 3: rank 2 for 3 rows).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import wbc
from wbc.linalg import matrix_rank
from wbc.solvers.damping import DEFAULT_MAX_DAMPING
from wbc.solvers.problem import DEFAULT_REGULARIZATION

PLANAR = wbc.load_robot("planar4")
PANDA = wbc.load_robot("panda")
METHODS = ("kkt", "paper", "osqp", "proxsuite")
QP_METHODS = ("osqp", "proxsuite")
STRETCHED = np.zeros(4)
FOLDED = np.array([0.0, 0.0, np.pi, 0.0])
PANDA_WRIST = np.array([0.1, 0.5, 0.2, -1.5, 0.3, 0.0, 0.4])  # q6 = 0: axes 5 ∥ 7
PANDA_SHOULDER = np.array([0.0, 0.0, 0.0, -1.5, 0.3, 1.2, 0.4])  # q2 = 0: axes 1, 3 collinear


def controller(robot, method="kkt", **config) -> wbc.UnifiedController:
    return wbc.UnifiedController(robot, wbc.ControllerConfig(method=method, **config))


def axis(robot: wbc.Robot, q: np.ndarray, joint: int) -> np.ndarray:
    robot.update(q)
    return robot.data.oMi[joint].rotation[:, 2]


@pytest.mark.parametrize("q", [STRETCHED, FOLDED], ids=["stretched", "folded"])
def test_planar_configurations_are_singular(q):
    J = PLANAR.ee_jacobian(q)
    assert matrix_rank(J) == 1
    assert np.allclose(J[0], 0.0)  # all links along x: no EE velocity along x


@pytest.mark.parametrize("q", [STRETCHED, FOLDED], ids=["stretched", "folded"])
@pytest.mark.parametrize("method", METHODS)
def test_unreachable_task_direction_gives_zero_not_infinity(q, method):
    # Eq. 47 at the singularity: the x task is unreachable; the SR inverse drops it.
    ctrl = controller(PLANAR, method, joint_limits=False)
    command = ctrl.step(q, np.zeros(4), task_velocity=[1.0, 0.0])
    assert np.all(np.isfinite(command.qdot))
    np.testing.assert_allclose(command.qdot, 0.0, atol=1e-9)
    # The reachable direction (y) is tracked, short only by the controller's default damping
    # at the singularity (wbc.solvers.damping: σ_min = 0, so ε + λ²_max), σ²/(σ² + ε + λ²).
    command = ctrl.step(q, np.zeros(4), task_velocity=[0.0, 0.3])
    sigma2 = float(np.sum(PLANAR.ee_jacobian(q)[1] ** 2))
    tracked = 0.3 * sigma2 / (sigma2 + DEFAULT_REGULARIZATION + DEFAULT_MAX_DAMPING)
    np.testing.assert_allclose(PLANAR.ee_jacobian(q) @ command.qdot, [0.0, tracked], atol=1e-6)
    # Without the damping (the constant ε) it is tracked exactly.
    undamped = controller(
        PLANAR, method, joint_limits=False, solver_options={"adaptive_damping": None}
    )
    command = undamped.step(q, np.zeros(4), task_velocity=[0.0, 0.3])
    np.testing.assert_allclose(PLANAR.ee_jacobian(q) @ command.qdot, [0.0, 0.3], atol=1e-6)


@settings(max_examples=200)
@given(
    log_distance=st.floats(-12.0, -1.0),
    joint=st.integers(1, 3),
    direction=st.floats(0.0, 2 * np.pi),
    folded=st.booleans(),
)
def test_sr_inverse_keeps_the_command_bounded_near_the_singularity(
    log_distance, joint, direction, folded
):
    """``‖q̇‖ ≤ ‖ṗ_o‖/(2√ε)`` on the way into the singularity, where ``J⁺`` blows up."""
    eps = 1e-4
    q = (FOLDED if folded else STRETCHED).copy()
    q[joint] += 10.0**log_distance
    v = np.array([np.cos(direction), np.sin(direction)])
    ctrl = controller(PLANAR, joint_limits=False, regularization=eps)
    command = ctrl.step(q, np.zeros(4), task_velocity=v)
    bound = 1.0 / (2.0 * np.sqrt(eps))
    assert np.linalg.norm(command.qdot) <= bound * (1 + 1e-9)
    # ... and the bound is the SR inverse's doing: the pseudo-inverse exceeds it near q = 0.
    plain = np.linalg.pinv(PLANAR.ee_jacobian(q), rcond=1e-15) @ v
    if log_distance < -6 and abs(v[0]) > 0.1:
        assert np.linalg.norm(plain) > 10 * bound


@pytest.mark.parametrize("method", METHODS)
def test_joint_limits_bound_the_command_at_the_folded_singularity(method):
    # q3 = π lies beyond the URDF limit (±2.9 rad): the bounds drive it back at most at the
    # velocity limit, and the singular task does not make the command unbounded.
    ctrl = controller(PLANAR, method)
    command = ctrl.step(FOLDED, np.zeros(4), task_velocity=[2.5, 0.0])
    assert np.all(np.isfinite(command.qdot))
    assert np.all(np.abs(command.qdot) <= PLANAR.velocity_limit + 1e-6)
    assert command.qdot[2] < 0.0  # back toward the limit


@pytest.mark.parametrize("q", [STRETCHED, FOLDED], ids=["stretched", "folded"])
@pytest.mark.parametrize("method", METHODS)
def test_contact_at_the_tip_of_a_singular_arm_reports_rank_loss(q, method):
    ctrl = controller(PLANAR, method, joint_limits=False)
    command = ctrl.step(
        q, np.zeros(4), contacts=[wbc.Contact(4, [30.0, 20.0, 0.0])], task_velocity=[0.5, 0.2]
    )
    result = command.solve
    assert result.rank_deficient and result.contact_rank == 1
    assert "rank 1 < 2" in result.message
    assert np.all(np.isfinite(command.qdot))
    # The x component of the contact velocity cannot be met (no x motion exists) ...
    assert result.contact_residual > 1e-3
    # ... the feasible (y) part is met by the exact and the QP methods.
    if method != "paper":
        assert result.feasible_contact_residual <= 1e-6, result.message


def test_task_priority_reports_the_task_jacobian_rank_loss():
    # With the EE task as the hard constraint, the rank loss of J itself is reported.
    ctrl = controller(PLANAR, priority="task", joint_limits=False)
    command = ctrl.step(
        STRETCHED,
        np.zeros(4),
        contacts=[wbc.Contact(2, [0.0, 30.0, 0.0])],
        task_velocity=[0.5, 0.2],
    )
    assert command.solve.priority == "task"
    assert command.solve.rank_deficient
    assert np.all(np.isfinite(command.qdot))


def test_panda_wrist_and_shoulder_alignments():
    a5, a7 = axis(PANDA, PANDA_WRIST, 5), axis(PANDA, PANDA_WRIST, 7)
    assert abs(abs(a5 @ a7) - 1.0) < 1e-12  # axes 5 and 7 parallel
    J = PANDA.ee_jacobian(PANDA_SHOULDER)
    np.testing.assert_allclose(J[:, 0], J[:, 2], atol=1e-12)  # axes 1 and 3 the same line
    # Redundancy: the 6 × 7 EE Jacobian keeps rank 6 at both.
    assert matrix_rank(PANDA.ee_jacobian(PANDA_WRIST)) == 6
    assert matrix_rank(J) == 6


@pytest.mark.parametrize("q", [PANDA_WRIST, PANDA_SHOULDER], ids=["wrist", "shoulder"])
@pytest.mark.parametrize("method", METHODS)
def test_panda_at_wrist_and_shoulder_alignment_tracks_the_task(q, method):
    ctrl = controller(PANDA, method, joint_limits=False)
    v = np.array([0.1, -0.05, 0.08, 0.2, -0.1, 0.3])
    command = ctrl.step(q, np.zeros(7), task_velocity=v)
    assert np.all(np.isfinite(command.qdot))
    np.testing.assert_allclose(PANDA.ee_jacobian(q) @ command.qdot, v, atol=1e-5)
    if q is PANDA_SHOULDER:
        # Joints 1 and 3 do the same thing: the minimum-norm solution shares it equally.
        assert command.qdot[0] == pytest.approx(command.qdot[2], abs=1e-6)


@pytest.mark.parametrize(
    ("q", "link", "rank"),
    [
        (PANDA_WRIST, 1, 0),  # joint-2 origin on axis 1: no joint moves the point
        (PANDA_WRIST, 2, 2),  # joint-3 origin on axis 2 (and 3): rank 2 for 3 rows
        (PANDA_WRIST, 3, 2),  # joint-4 origin: axes 1–3 leave a 2-D velocity space
        (PANDA_SHOULDER, 1, 0),
        (PANDA_SHOULDER, 2, 1),  # q2 = 0: the joint-3 origin is on axis 1 as well
        (PANDA_SHOULDER, 3, 2),
    ],
    ids=["wrist-1", "wrist-2", "wrist-3", "shoulder-1", "shoulder-2", "shoulder-3"],
)
@pytest.mark.parametrize("method", METHODS)
def test_contact_on_intersecting_axes_meets_its_feasible_part(q, link, rank, method):
    ctrl = controller(PANDA, method, joint_limits=False)
    v = np.array([0.1, -0.05, 0.08, 0.0, 0.0, 0.1])
    contact = wbc.Contact(link, [40.0, -25.0, 30.0])
    command = ctrl.step(q, np.zeros(7), contacts=[contact], task_velocity=v)
    result = command.solve
    assert result.rank_deficient and result.contact_rank == rank, result.message
    assert np.all(np.isfinite(command.qdot))
    if method != "paper":
        assert result.feasible_contact_residual <= 1e-6, result.message
        assert not result.fallback, result.message
    if rank == 0:
        # No contact direction can be influenced: the EE task gets every joint (Eq. 47;
        # J has a null space here, so compare the EE error, not q̇).
        free = controller(PANDA, method, joint_limits=False).step(q, np.zeros(7), task_velocity=v)
        assert result.task_residual <= free.solve.task_residual + 1e-6
