"""The paper's closed form of the safety-priority solve, Eqs. 32–43.

One contact (the paper's case). With ``B``, ``L``, ``V``, ``W`` of Eqs. 23–29 and
``J_c = J* B`` (Eq. 24), the contact manipulator's joint velocity is parametrised by the free
components ``a`` (m − k) of the contact-point velocity:

    q̇_c = J_c^I (V ṗ_c + W a)                                        (Eq. 32, corrected)

Eq. 32 prints ``J_cᵀ``; with a transpose the contact constraint is not met, so the
singularity-robust inverse ``J_c^I`` (damping ``ε``, :func:`wbc.linalg.damped_pinv`) is used,
as docs/departures.md §1 explains. Then ``q̇ = B q̇_c + L q̇_r`` (Eq. 33),
``u = [a; q̇_r]`` (Eq. 36),

    M = [J B J_c^I W   J L]                                           (Eq. 38)
    u = −M⁺ (J B J_c^I V ṗ_c − ṗ_o)                                   (Eq. 40)
    q̇ = B J_c^I (V ṗ_c + W a) + L q̇_r                                (Eq. 41)

with ``a`` the first ``m − k`` entries of ``u`` and ``q̇_r`` the rest (Eqs. 42–43). Eq. 40's
``(MᵀM)⁻¹Mᵀ`` is replaced by the pseudo-inverse ``M⁺`` (equal when ``M`` has full column
rank; the minimum-norm ``u`` when ``MᵀM`` is singular; singular values under
:data:`M_RCOND` · σ_max count as zero).

This meets the constraint whenever ``J_c`` has full row rank (``J_c J_c^I ≈ I``) and equals
the exact QP solution when Eq. 32 spans the whole feasible set and Eq. 40 has one solution:
``n_c = m``, ``J_c`` invertible and ``(m − k) + (n − n_c) ≤ m`` (docs/equivalences.md §2).

Several contacts (stacked generalisation): stack the contact Jacobians
``Ĵ = [J*_1; …; J*_N]`` (Nm × n), let ``B``/``L`` select the union of the contacts' upstream
joints and ``V``/``W`` be block-diagonal (:func:`wbc.projection.stacked_axes_selection`).
Then ``J_c = Ĵ B`` (Nm × n_c), ``a`` has ``Nm − K`` entries and Eqs. 32–43 read unchanged;
for ``N = 1`` this is exactly the paper's form.

Task priority (``priority="task"``, the alternative of Section 4.2.2 that the paper names but
does not write out): Nakamura's task-priority form with the SR inverse,
``q̇ = J^I ṗ_o + P_J (S P_J)^I (ṗ_c − S J^I ṗ_o)``, ``P_J = I − J⁺J``.
"""

from __future__ import annotations

import numpy as np

from wbc.linalg import DEFAULT_RCOND, damped_lstsq, damped_pinv
from wbc.projection import (
    downstream_selection,
    stacked_axes_selection,
    union_upstream,
    upstream_selection,
)
from wbc.solvers.problem import SafetyProblem

#: Relative threshold for the singular values of ``M`` in Eq. 40. ``M`` is built from the
#: damped ``J_c^I``, whose relative error ``ε / σ_min(J_c)²`` would otherwise turn a
#: structurally zero singular value of ``M`` into a huge ``u``.
M_RCOND = 1e-6


def paper_safety_qdot(
    problem: SafetyProblem, rcond: float = DEFAULT_RCOND, task_damping: float = 0.0
) -> np.ndarray:
    """Eqs. 32–43 (stacked over the problem's contacts); Eq. 47 without contact.

    ``task_damping``: the adaptive ``λ²`` (:mod:`wbc.solvers.damping`) on Eq. 40's ``M``
    (Eq. 47's ``J`` without contact), which inverts the task on the contact's free motions.
    """
    J, v_task, eps = problem.J, problem.v_task, problem.regularization
    if not problem.has_contact:
        return damped_lstsq(J, v_task, eps + task_damping, rcond)  # Eq. 47
    n, m = problem.n, problem.m
    contacts = problem.contacts
    upstream = union_upstream(n, [c.upstream for c in contacts])
    B = upstream_selection(n, upstream)
    L = downstream_selection(n, upstream)
    V, W = stacked_axes_selection(m, [c.axes for c in contacts])
    J_star = np.vstack([c.J_contact for c in contacts])
    _, v_contact = problem.contact_matrix()

    Jc_inv = damped_pinv(J_star @ B, eps, rcond)  # J_c^I, Eq. 32 corrected
    JBJc = J @ B @ Jc_inv
    M = np.hstack([JBJc @ W, J @ L])  # Eq. 38
    known = JBJc @ (V @ v_contact) - v_task  # the constant part of c, Eq. 37
    u = -damped_lstsq(M, known, task_damping, max(rcond, M_RCOND))  # Eq. 40 with M⁺
    n_free = W.shape[1]
    a, qdot_r = u[:n_free], u[n_free:]  # Eqs. 42–43
    return B @ (Jc_inv @ (V @ v_contact + W @ a)) + L @ qdot_r  # Eq. 41


def paper_task_qdot(
    problem: SafetyProblem, rcond: float = DEFAULT_RCOND, task_damping: float = 0.0
) -> np.ndarray:
    """Task priority: ``J^I ṗ_o + P_J (S P_J)^I (ṗ_c − S J^I ṗ_o)`` (Eq. 47 without contact).

    ``task_damping``: the adaptive ``λ²`` on the soft rows ``S P_J``.
    """
    J, v_task, eps = problem.J, problem.v_task, problem.regularization
    if not problem.has_contact:
        return damped_lstsq(J, v_task, eps + task_damping, rcond)
    qdot_task = damped_lstsq(J, v_task, eps, rcond)
    S, v_contact = problem.contact_matrix()
    # An exact projector (undamped J⁺): the contact correction must not disturb the task.
    P_J = np.eye(problem.n) - damped_pinv(J, 0.0, rcond) @ J
    SP = S @ P_J
    return qdot_task + P_J @ damped_lstsq(SP, v_contact - S @ qdot_task, eps + task_damping, rcond)
