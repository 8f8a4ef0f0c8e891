"""One contact's rows of the safety-priority constraint, and their validation.

A contact contributes ``S q̇ = ṗ_c`` with ``S = Vᵀ J*`` (Eqs. 23–25): ``J*`` (m × n) the
contact Jacobian with zero columns downstream of the contact (Eq. 24), ``B``'s columns the
upstream joints (Eq. 23), ``V``'s columns the contact-space axes (Eq. 25) and ``ṗ_c`` the
contact admittance velocity (Eq. 21).

A contact's structure (its upstream joints and contact axes) is checked once, where the
contact is described: by :func:`parse_contacts` (what :class:`SafetyProblem`'s constructor
runs on the four contact fields, through :meth:`ContactRows.checked`), or by the controller's
contact set at contact onset (:func:`checked_upstream`, :func:`checked_axes`). What changes
every tick (``J*`` and ``ṗ_c``: shapes, finiteness) the problem's constructor checks each time
(:func:`checked_contacts`), like ``J`` and ``ṗ_o``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from wbc.errors import InvalidInputError


def require_finite(name: str, arr: np.ndarray) -> None:
    """Raise :class:`InvalidInputError` if ``arr`` holds a NaN or an inf."""
    if not np.isfinite(arr).all():
        raise InvalidInputError(f"{name} contains NaN or inf")


@dataclass(frozen=True)
class ContactRows:
    """One contact's share of the constraint: ``Vᵀ J* q̇ = ṗ_c``.

    Invariant (checked by :meth:`checked`, held by the controller's contact set, whose
    indices are checked at contact onset): ``J_contact`` is a finite float m × n array, zero
    on the columns of joints downstream of the contact; ``upstream`` holds distinct int
    indices in ``0..n-1``; ``axes`` holds 1..m distinct int indices in ``0..m-1``;
    ``v_contact`` is finite, one entry per axis.
    """

    J_contact: np.ndarray  # m × n, J*
    upstream: np.ndarray  # velocity indices of the joints upstream (B's columns)
    axes: np.ndarray  # contact-space axes (V's columns), indices into 0..m-1
    v_contact: np.ndarray  # k

    @property
    def rows(self) -> np.ndarray:
        """``S = Vᵀ J*`` (k × n)."""
        return self.J_contact[self.axes]

    @classmethod
    def checked(
        cls, tag: str, m: int, n: int, J_contact: Any, upstream: Any, axes: Any, v_contact: Any
    ) -> ContactRows:
        """One contact from user input, every part of the invariant checked (``tag`` names
        the contact in the errors). ``upstream`` is ``n_c`` or an array of joint indices.

        Raises:
            InvalidInputError: wrong shapes, NaN/inf, indices out of range or repeated, or
                ``J*`` non-zero downstream of the contact (Eq. 24).
        """
        Jstar = np.array(J_contact, dtype=float, copy=True)
        if Jstar.shape != (m, n):
            raise InvalidInputError(
                f"{tag}: J_contact must have shape ({m}, {n}), got {Jstar.shape}"
            )
        require_finite(f"{tag}: J_contact", Jstar)
        up = checked_upstream(tag, n, upstream)
        # A boolean mask, not np.setdiff1d: far cheaper (benchmarks/README.md).
        downstream = np.ones(n, dtype=bool)
        downstream[up] = False
        if np.any(Jstar[:, downstream] != 0.0):
            raise InvalidInputError(
                f"{tag}: J_contact has non-zero columns for joints downstream of the "
                "contact (Eq. 24 requires them zero)"
            )
        ax = checked_axes(tag, m, axes)
        vc = np.array(v_contact, dtype=float, copy=True).reshape(-1)
        _check_velocity(tag, vc, ax.size)
        return cls(Jstar, up, ax, vc)


def checked_upstream(tag: str, n: int, upstream: Any) -> np.ndarray:
    """The upstream joint indices (``B``'s columns, Eq. 23): ``n_c`` (the first ``n_c``
    joints) or an array of distinct indices in ``0..n-1``."""
    if np.ndim(upstream) == 0:
        n_c = int(upstream)
        if not 0 < n_c <= n:
            raise InvalidInputError(f"{tag}: n_upstream must be in 1..{n}, got {upstream}")
        return np.arange(n_c)
    up = np.array(upstream, dtype=int).reshape(-1)
    if up.size == 0 or up.min() < 0 or up.max() >= n:
        raise InvalidInputError(f"{tag}: upstream joint indices must lie in 0..{n - 1}")
    if len(set(up.tolist())) != up.size:
        raise InvalidInputError(f"{tag}: upstream joint indices repeat")
    return up


def checked_axes(tag: str, m: int, axes: Any) -> np.ndarray:
    """The contact-space axes (``V``'s columns, Eq. 25): 1..m distinct indices in ``0..m-1``."""
    ax = np.array(axes, dtype=int).reshape(-1)
    if ax.size == 0 or ax.size > m or ax.min() < 0 or ax.max() >= m:
        raise InvalidInputError(
            f"{tag}: contact_axes must be 1..{m} distinct indices in 0..{m - 1}"
        )
    if len(set(ax.tolist())) != ax.size:
        raise InvalidInputError(f"{tag}: contact_axes repeat an axis")
    return ax


def checked_contacts(m: int, n: int, contacts: Any) -> tuple[ContactRows, ...]:
    """Contacts given as :class:`ContactRows` (their indices checked where they were built):
    each one's ``J*`` and ``ṗ_c`` checked against ``J``'s shape and for NaN/inf."""
    try:
        items = tuple(contacts)
    except TypeError:
        raise InvalidInputError("contacts must be a sequence of ContactRows") from None
    several = len(items) > 1
    for c, item in enumerate(items):
        tag = f"contact {c}" if several else "contact"
        if not isinstance(item, ContactRows):
            raise InvalidInputError(f"{tag}: expected ContactRows, got {type(item).__name__}")
        Jstar = item.J_contact
        if not isinstance(Jstar, np.ndarray) or Jstar.shape != (m, n):
            shape = getattr(Jstar, "shape", None)
            raise InvalidInputError(f"{tag}: J_contact must have shape ({m}, {n}), got {shape}")
        require_finite(f"{tag}: J_contact", Jstar)
        _check_velocity(tag, item.v_contact, item.axes.size)
    return items


def _check_velocity(tag: str, vc: np.ndarray, k: int) -> None:
    if not isinstance(vc, np.ndarray) or vc.shape != (k,):
        raise InvalidInputError(
            f"{tag}: v_contact must have one entry per contact axis ({k}), "
            f"got {getattr(vc, 'shape', None)}"
        )
    require_finite(f"{tag}: v_contact", vc)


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
        ContactRows.checked(f"contact {c}" if several else "contact", m, n, *item)
        for c, item in enumerate(items)
    )
