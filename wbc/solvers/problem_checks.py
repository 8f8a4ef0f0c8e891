"""The checks of a user's safety-priority problem: every input validated once, then stacked.

:func:`checked_problem` is what :class:`~wbc.solvers.problem.SafetyProblem`'s constructor
runs on user input: shapes and finiteness of ``J`` and ``ṗ_o``, ``ε ≥ 0``, joint-velocity
bounds that allow some velocity and are ordered (:func:`checked_bound`), inequality rows
given with their lower bounds (:func:`checked_rows`), and each contact's rows
(:func:`~wbc.solvers.contact_rows.parse_contacts`), or, for contacts given as
:class:`ContactRows`, their per-tick part (:func:`~wbc.solvers.contact_rows.checked_contacts`).
It returns validated copies, in the order ``SafetyProblem`` stores them. Every problem goes
through it, the controller's per-tick one too.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from wbc.errors import InvalidInputError
from wbc.solvers.contact_rows import (
    ContactRows,
    checked_contacts,
    parse_contacts,
    require_finite,
)

ArrayLike = np.ndarray | Sequence[float]

#: What :func:`checked_problem` returns: ``J``, ``ṗ_o``, the contacts, their stacked ``S`` and
#: ``ṗ_c``, ``ε``, the bounds, the non-penetration rows ``G, h`` and the speed rows ``G_s, h_s``.
CheckedProblem = tuple[
    np.ndarray,
    np.ndarray,
    tuple[ContactRows, ...],
    np.ndarray,
    np.ndarray,
    float,
    np.ndarray | None,
    np.ndarray | None,
    np.ndarray | None,
    np.ndarray | None,
    np.ndarray | None,
    np.ndarray | None,
]


def checked_problem(
    J: ArrayLike | Sequence[Sequence[float]],
    v_task: ArrayLike,
    J_contact: np.ndarray | Sequence[np.ndarray] | None,
    n_upstream: int | Sequence[int] | np.ndarray | Sequence[np.ndarray] | None,
    contact_axes: Sequence[int] | Sequence[Sequence[int]] | None,
    v_contact: ArrayLike | Sequence[ArrayLike] | None,
    regularization: float,
    qdot_lower: ArrayLike | None,
    qdot_upper: ArrayLike | None,
    normal_rows: np.ndarray | None,
    normal_lower: ArrayLike | None,
    speed_rows: np.ndarray | None,
    speed_lower: ArrayLike | None,
    given_contacts: Sequence[ContactRows] | None = None,
) -> CheckedProblem:
    """Validated copies of ``SafetyProblem``'s inputs (its docstring says what is checked)."""
    J_ = np.array(J, dtype=float, copy=True)
    if J_.ndim != 2 or J_.shape[0] == 0 or J_.shape[1] == 0:
        raise InvalidInputError(f"J must be a non-empty 2-D array (m × n), got shape {J_.shape}")
    require_finite("J", J_)
    m, n = J_.shape
    v = np.array(v_task, dtype=float, copy=True).reshape(-1)
    if v.shape != (m,):
        raise InvalidInputError(f"v_task must have shape ({m},) to match J, got {v.shape}")
    require_finite("v_task", v)
    eps = float(regularization)
    if not np.isfinite(eps) or eps < 0.0:
        raise InvalidInputError(f"regularization must be a finite number ≥ 0, got {regularization}")
    lower = checked_bound("qdot_lower", qdot_lower, n, np.inf)
    upper = checked_bound("qdot_upper", qdot_upper, n, -np.inf)
    if lower is not None and upper is not None and (lower > upper).any():
        raise InvalidInputError("qdot_lower must be ≤ qdot_upper on every joint")
    G, h = checked_rows(normal_rows, normal_lower, n)
    Gs, hs = checked_rows(speed_rows, speed_lower, n, "speed_rows", "speed_lower")
    if given_contacts is None:
        contacts = parse_contacts(m, n, J_contact, n_upstream, contact_axes, v_contact)
    elif any(f is not None for f in (J_contact, n_upstream, contact_axes, v_contact)):
        raise InvalidInputError(
            "give the contacts either as J_contact, n_upstream, contact_axes and v_contact "
            "or as contacts (ContactRows), not both"
        )
    else:
        contacts = checked_contacts(m, n, given_contacts)
    if contacts:
        rows = np.vstack([c.rows for c in contacts])
        rhs = np.concatenate([c.v_contact for c in contacts])
    else:
        rows, rhs = np.zeros((0, n)), np.zeros(0)
    return J_, v, contacts, rows, rhs, eps, lower, upper, G, h, Gs, hs


def checked_bound(
    name: str, bound: ArrayLike | None, n: int, wrong_way: float
) -> np.ndarray | None:
    """A validated copy of one joint-velocity bound (``wrong_way``: the infinity it excludes)."""
    if bound is None:
        return None
    b = np.array(bound, dtype=float, copy=True).reshape(-1)
    if b.shape != (n,):
        raise InvalidInputError(f"{name} must have shape ({n},), got {b.shape}")
    if np.isnan(b).any():
        raise InvalidInputError(f"{name} contains NaN")
    if (b == wrong_way).any():
        raise InvalidInputError(f"{name} contains {wrong_way} (no velocity allowed)")
    return b


def checked_rows(
    G: np.ndarray | None,
    h: ArrayLike | None,
    n: int,
    rows_name: str = "normal_rows",
    lower_name: str = "normal_lower",
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """Validated, read-only copies of inequality rows ``G q̇ ≥ h`` (non-penetration, speed)."""
    if G is None and h is None:
        return None, None
    if G is None or h is None:
        raise InvalidInputError(f"{rows_name} and {lower_name} must be given together")
    G = np.array(G, dtype=float, copy=True)
    if G.ndim == 1 and G.size == n:
        G = G.reshape(1, n)
    if G.ndim != 2 or G.shape[1] != n:
        raise InvalidInputError(f"{rows_name} must have shape (r, {n}), got {G.shape}")
    require_finite(rows_name, G)
    h = np.array(h, dtype=float, copy=True).reshape(-1)
    if h.shape != (G.shape[0],):
        raise InvalidInputError(
            f"{lower_name} must have one entry per {rows_name.split('_')[0]} row "
            f"({G.shape[0]}), got {h.shape}"
        )
    require_finite(lower_name, h)
    G.flags.writeable = False
    h.flags.writeable = False
    return G, h
