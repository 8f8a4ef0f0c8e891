"""Projection (selection) matrices of the contact reaction, Eqs. 23–29.

* ``B`` (n × n_c, Eq. 23): ``B_ij = δ_ij`` selects the ``n_c`` joints upstream of the contact
  (for a tree, the given upstream joint indices, in increasing order).
* ``L`` (n × (n − n_c)): the missing columns of ``B``; ``range(L) = ker(Bᵀ)``.
* ``V`` (m × k, Eq. 25): ``V_ij = δ_ij`` selects the ``k`` contact-space axes among the ``m``
  operational axes (for a general axis list, column ``j`` is the unit vector of the ``j``-th
  listed axis, so that ``Vᵀ x`` lists the components in the order of ``ṗ_c``).
* ``W`` (m × (m − k)): the missing columns of ``V``; ``range(W) = ker(Vᵀ)``.

Example (Eqs. 26–29): 4-DOF planar arm, contact on the 3rd member, contact space of
dimension 1: ``B = I₄[:, :3]``, ``L = I₄[:, 3:]``, ``V = [1, 0]ᵀ``, ``W = [0, 1]ᵀ``.

Several contacts (the stacked generalisation used by ``wbc.solvers.paper``): ``n_c`` is the
union of the contacts' upstream joints, and ``V``/``W`` become block-diagonal, one block per
contact, over the stacked operational spaces (see :func:`stacked_axes_selection`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from wbc.errors import InvalidInputError


def _indices(size: int, selected: int | Sequence[int] | np.ndarray, what: str) -> np.ndarray:
    """``selected`` as sorted unique indices in ``0..size-1`` (an int ``k`` means ``0..k-1``)."""
    if np.ndim(selected) == 0:
        count = int(selected)  # type: ignore[arg-type]
        if not 0 <= count <= size:
            raise InvalidInputError(f"{what}: count must be in 0..{size}, got {count}")
        return np.arange(count)
    idx = np.asarray(selected, dtype=int).reshape(-1)
    if idx.size and (idx.min() < 0 or idx.max() >= size):
        raise InvalidInputError(f"{what}: indices must lie in 0..{size - 1}, got {idx.tolist()}")
    if np.unique(idx).size != idx.size:
        raise InvalidInputError(f"{what}: indices repeat: {idx.tolist()}")
    return idx


def _columns(size: int, idx: np.ndarray) -> np.ndarray:
    sel = np.zeros((size, idx.size))
    sel[idx, np.arange(idx.size)] = 1.0
    return sel


def upstream_selection(n: int, upstream: int | Sequence[int] | np.ndarray) -> np.ndarray:
    """``B`` (n × n_c, Eq. 23); ``upstream`` is ``n_c`` (first joints) or joint indices."""
    return _columns(n, _indices(n, upstream, "upstream joints"))


def downstream_selection(n: int, upstream: int | Sequence[int] | np.ndarray) -> np.ndarray:
    """``L`` (n × (n − n_c)): the columns of ``I_n`` that ``B`` misses (Eq. 27)."""
    idx = _indices(n, upstream, "upstream joints")
    return _columns(n, np.setdiff1d(np.arange(n), idx))


def contact_axes_selection(m: int, axes: int | Sequence[int] | np.ndarray) -> np.ndarray:
    """``V`` (m × k, Eq. 25); ``axes`` is ``k`` (first axes) or axis indices."""
    return _columns(m, _indices(m, axes, "contact axes"))


def free_axes_selection(m: int, axes: int | Sequence[int] | np.ndarray) -> np.ndarray:
    """``W`` (m × (m − k)): the columns of ``I_m`` that ``V`` misses (Eq. 29)."""
    idx = _indices(m, axes, "contact axes")
    return _columns(m, np.setdiff1d(np.arange(m), idx))


def stacked_axes_selection(
    m: int, axes_per_contact: Sequence[Sequence[int] | np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    """Block-diagonal ``V`` (Nm × K) and ``W`` (Nm × (Nm − K)) for ``N`` stacked contacts.

    Contact ``c`` owns rows ``c·m … c·m + m − 1`` of the stacked operational space; its
    contact axes go to ``V`` and the others to ``W``. For one contact this is Eqs. 25/29.
    """
    offsets = [
        c * m + _indices(m, axes, f"contact {c} axes") for c, axes in enumerate(axes_per_contact)
    ]
    size = m * len(axes_per_contact)
    chosen = np.concatenate(offsets) if offsets else np.zeros(0, dtype=int)
    return _columns(size, chosen), _columns(size, np.setdiff1d(np.arange(size), chosen))


def union_upstream(n: int, upstream_per_contact: Sequence[np.ndarray]) -> np.ndarray:
    """Sorted union of the contacts' upstream joints (the stacked ``n_c``)."""
    if not upstream_per_contact:
        return np.zeros(0, dtype=int)
    return _indices(n, np.unique(np.concatenate(upstream_per_contact)), "upstream joints")
