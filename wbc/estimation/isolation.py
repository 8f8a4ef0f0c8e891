"""Detection and isolation: *whether* the arm is touched and *which link* is touched.

A contact force ``F_c`` at a point of link ``i`` enters the joints as
``τ_ext = J_c(q)ᵀ F_c``. The point does not move with the joints downstream of link ``i``, so
the columns ``j > i`` of ``J_c`` are zero and, with a perfect model, ``r_j = 0`` for ``j > i``
(De Luca et al., IROS 2006; Haddadin et al., T-RO 2017, Section V). Hence the rule used here:

* **detection**: some ``|r_j| > ε_j``, with per-joint thresholds ``ε_j`` set above the
  residual that model error and torque noise produce in free motion. A relative error ``δ``
  in the link masses makes the residual read about ``−δ τ`` without any contact (the model
  explains ``τ/(1 + δ)`` of the torque), so the threshold has a fixed part and one that
  follows the low-passed joint torque: ``ε_j(t) = ε_{0,j} + ρ |τ̄_j(t)|`` (variable
  thresholds in the spirit of Sotoudehnejad et al., IROS 2012, and Makarov et al., 2014);
* **isolation**: the touched link is the *last* joint whose residual exceeds its threshold.

A contact whose line of action crosses the axis of its own link's joint leaves ``r_i = 0``
and is isolated one link earlier (no torque sensor can see it there). Links are 1-based
like the rest of wbc: link ``i`` is moved by joint ``i`` of a serial chain.

Hysteresis: once detected, the contact is held until every ``|r_j|`` drops below
``release_ratio · ε_j``, so a residual hovering at the threshold does not chatter; while
held, isolation uses the lower release thresholds.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from wbc.errors import InvalidInputError


def isolate_link(residual: np.ndarray, thresholds: np.ndarray) -> int:
    """The 1-based index of the last joint whose ``|r_j|`` exceeds ``ε_j``; 0 when none."""
    above = np.flatnonzero(np.abs(residual) > thresholds)
    return int(above[-1]) + 1 if above.size else 0


@dataclass
class ContactDetector:
    """Thresholded detection with hysteresis and last-joint isolation.

    Args:
        thresholds: ``ε_j`` (N·m or N), one per joint, > 0.
        release_ratio: the contact is released when every ``|r_j| < release_ratio · ε_j``.
    """

    thresholds: np.ndarray
    release_ratio: float = 0.5

    def __post_init__(self) -> None:
        eps = np.asarray(self.thresholds, dtype=float).reshape(-1)
        if eps.size == 0 or np.any(~np.isfinite(eps)) or np.any(eps <= 0.0):
            raise InvalidInputError(
                f"detection thresholds must be finite and > 0, got {self.thresholds!r}"
            )
        if not 0.0 < self.release_ratio <= 1.0:
            raise InvalidInputError(f"release_ratio must be in (0, 1], got {self.release_ratio}")
        self.thresholds = eps
        self.current = eps
        self.detected = False

    def reset(self) -> None:
        self.detected = False

    def update(
        self,
        residual: Sequence[float] | np.ndarray,
        extra: np.ndarray | None = None,
        drift: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> int:
        """Feed one residual; return the isolated link (1-based) or 0 when no contact.

        ``extra`` (≥ 0, per joint) is added to the fixed thresholds for this sample: the
        torque-proportional part ``ρ |τ̄|``. ``drift``: ``(r − r_b, ε^d)``, the drift test
        of :mod:`wbc.estimation.drift`; a contact is then detected when either test fires,
        on the last joint above either, and held while the drift test fires or the absolute
        one is above ``release_ratio`` of its thresholds.
        """
        r = np.asarray(residual, dtype=float)
        if r.shape != self.thresholds.shape:
            raise InvalidInputError(
                f"residual must have shape {self.thresholds.shape}, got {r.shape}"
            )
        eps = self.thresholds if extra is None else self.thresholds + extra
        self.current = eps
        scale = self.release_ratio if self.detected else 1.0
        link = isolate_link(r, scale * eps)
        if drift is not None:
            # No hysteresis on the drift test: its ε^d_0 sits only 1.5× above the free-motion
            # deviation, and a frozen baseline grows stale, so half of it would hold contacts
            # that are gone (and isolate them on the wrong link).
            link = max(link, isolate_link(drift[0], drift[1]))
        self.detected = link > 0
        return link
