"""One contact's rows of the safety-priority constraint, and their validation.

A contact contributes ``S q̇ = ṗ_c`` with ``S = Vᵀ J*`` (Eqs. 23–25): ``J*`` (m × n) the
contact Jacobian with zero columns downstream of the contact (Eq. 24), ``B``'s columns the
upstream joints (Eq. 23), ``V``'s columns the contact-space axes (Eq. 25) and ``ṗ_c`` the
contact admittance velocity (Eq. 21).

User input is checked once, by :func:`parse_contacts` (which :class:`SafetyProblem`'s
constructor calls). The controller builds :class:`ContactRows` itself from Pinocchio's
Jacobian and its validated contact configuration, so it holds the invariant by construction.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from wbc.errors import InvalidInputError


def require_finite(name: str, arr: np.ndarray) -> None:
    """Raise :class:`InvalidInputError` if ``arr`` holds a NaN or an inf."""
    if not np.all(np.isfinite(arr)):
        raise InvalidInputError(f"{name} contains NaN or inf")


@dataclass(frozen=True)
class ContactRows:
    """One contact's share of the constraint: ``Vᵀ J* q̇ = ṗ_c``.

    Invariant (checked by :func:`parse_contacts`, held by the controller's contact set):
    ``J_contact`` is a finite float m × n array, zero on the columns of joints downstream of
    the contact; ``upstream`` holds distinct int indices in ``0..n-1``; ``axes`` holds 1..m
    distinct int indices in ``0..m-1``; ``v_contact`` is finite, one entry per axis.
    """

    J_contact: np.ndarray  # m × n, J*
    upstream: np.ndarray  # velocity indices of the joints upstream (B's columns)
    axes: np.ndarray  # contact-space axes (V's columns), indices into 0..m-1
    v_contact: np.ndarray  # k

    @property
    def rows(self) -> np.ndarray:
        """``S = Vᵀ J*`` (k × n)."""
        return self.J_contact[self.axes]


def parse_contacts(
    m: int,
    n: int,
    J_contact: Any,
    n_upstream: Any,
    contact_axes: Any,
    v_contact: Any,
) -> tuple[ContactRows, ...]:
    """Validate :class:`SafetyProblem`'s four contact fields into :class:`ContactRows`.

    Each field is one contact's value, or a sequence of them (one per contact), or ``None``
    (all four, for no contact). ``n_upstream`` is ``n_c`` (the first ``n_c`` joints) or an
    array of upstream joint indices (trees).

    Raises:
        ValueError: an incomplete description, wrong shapes, NaN/inf, indices out of range
            or repeated, or ``J*`` non-zero downstream of the contact (Eq. 24).
    """
    fields: tuple[Any, ...] = (J_contact, n_upstream, contact_axes, v_contact)
    if all(f is None for f in fields):
        return ()
    if any(f is None for f in fields):
        raise InvalidInputError(
            "J_contact, n_upstream, contact_axes and v_contact must all be given "
            "(or all be None for no contact)"
        )
    several = not (isinstance(J_contact, np.ndarray) and J_contact.ndim == 2) and not (
        len(J_contact) > 0 and np.ndim(J_contact[0]) == 1
    )
    if several:
        try:
            items = list(zip(*fields, strict=True))
        except (TypeError, ValueError) as err:
            raise InvalidInputError(
                "several contacts: J_contact, n_upstream, contact_axes and v_contact must "
                f"be sequences of the same length ({err})"
            ) from None
    else:
        items = [fields]
    return tuple(
        _one_contact(f"contact {c}" if several else "contact", m, n, *item)
        for c, item in enumerate(items)
    )


def _one_contact(tag: str, m: int, n: int, Jstar: Any, up: Any, axes: Any, vc: Any) -> ContactRows:
    Jstar = np.array(Jstar, dtype=float, copy=True)
    if Jstar.shape != (m, n):
        raise InvalidInputError(f"{tag}: J_contact must have shape ({m}, {n}), got {Jstar.shape}")
    require_finite(f"{tag}: J_contact", Jstar)
    if np.ndim(up) == 0:
        n_c = int(up)
        if not 0 < n_c <= n:
            raise InvalidInputError(f"{tag}: n_upstream must be in 1..{n}, got {up}")
        upstream = np.arange(n_c)
    else:
        upstream = np.array(up, dtype=int).reshape(-1)
        if upstream.size == 0 or upstream.min() < 0 or upstream.max() >= n:
            raise InvalidInputError(f"{tag}: upstream joint indices must lie in 0..{n - 1}")
        if len(set(upstream.tolist())) != upstream.size:
            raise InvalidInputError(f"{tag}: upstream joint indices repeat")
    # A boolean mask, not np.setdiff1d: far cheaper per tick (benchmarks/README.md).
    downstream = np.ones(n, dtype=bool)
    downstream[upstream] = False
    if np.any(Jstar[:, downstream] != 0.0):
        raise InvalidInputError(
            f"{tag}: J_contact has non-zero columns for joints downstream of the "
            "contact (Eq. 24 requires them zero)"
        )
    ax = np.array(axes, dtype=int).reshape(-1)
    if ax.size == 0 or ax.size > m or ax.min() < 0 or ax.max() >= m:
        raise InvalidInputError(
            f"{tag}: contact_axes must be 1..{m} distinct indices in 0..{m - 1}"
        )
    if len(set(ax.tolist())) != ax.size:
        raise InvalidInputError(f"{tag}: contact_axes repeat an axis")
    vc = np.array(vc, dtype=float, copy=True).reshape(-1)
    if vc.shape != (ax.size,):
        raise InvalidInputError(
            f"{tag}: v_contact must have one entry per contact axis ({ax.size}), got {vc.shape}"
        )
    require_finite(f"{tag}: v_contact", vc)
    return ContactRows(Jstar, upstream, ax, vc)
