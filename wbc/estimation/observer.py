"""Generalised-momentum observer: external joint torques without acceleration or ``M⁻¹``.

With the generalised momentum ``p = M(q) q̇`` and the skew-symmetry ``Ṁ = C + Cᵀ`` of the
rigid-body dynamics ``M q̈ + C q̇ + g = τ + τ_ext``, the momentum obeys

    ṗ = τ + Cᵀ(q, q̇) q̇ − g(q) + τ_ext.

The observer of De Luca and Mattone (ICRA 2005; De Luca et al., IROS 2006) integrates the
known part of that balance and feeds its own output back,

    r(t) = K_O [ p(t) − ∫₀ᵗ (τ + Cᵀ q̇ − g + r) ds − p(0) ],     K_O = diag(k_i) > 0,

so that ``ṙ = K_O (τ_ext − r)``: each residual ``r_i`` is a first-order low-pass of the
external torque on joint ``i`` with time constant ``1/k_i`` — no joint acceleration is
measured and no inverse of ``M`` is formed (survey: Haddadin, De Luca, Albu-Schäffer,
T-RO 33(6), 2017, Section IV).

Discretisation (forward Euler at the control period ``T``, every term taken at the previous
sample, i.e. the torque held over ``[t_{k−1}, t_k]``):

    β_k = β_{k−1} + T (τ_{k−1} + C_{k−1}ᵀ q̇_{k−1} − g_{k−1} + r_{k−1}),   r_k = K_O (p_k − β_k)

with ``β_0 = p_0`` (so ``r_0 = 0``). When the momentum increment ``p_k − p_{k−1}`` equals
``T`` times the sampled balance, this is exactly the discrete lag
``r_k = (1 − k_i T) r_{k−1} + k_i T τ_ext,k−1``, stable and free of oscillation for
``k_i T < 1`` (the constructor refuses ``k_i T ≥ 1``). Pinocchio supplies ``M`` (``crba``),
``C`` (``computeCoriolisMatrix``) and ``g`` (``computeGeneralizedGravity``); note that
MuJoCo's ``qfrc_bias`` is ``C q̇ + g``, not the ``Cᵀ q̇ − g`` needed here.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from wbc.errors import InvalidInputError


class MomentumObserver:
    """Discrete generalised-momentum observer on a Pinocchio model.

    Args:
        model: the *nominal* model the observer believes in (copied; mass errors of the real
            arm show up in the residual as model error).
        gains: ``k_i`` (1/s), one value or one per joint; ``k_i T < 1`` is required.
        period: sampling period ``T`` (s).
        gravity: world gravity of the model (m/s²); ``None`` keeps the model's own.

    Raises:
        ValueError: non-positive period or gains, ``k_i T ≥ 1``, or ``nq ≠ nv``.
    """

    def __init__(
        self,
        model: pin.Model,
        gains: float | Sequence[float] | np.ndarray,
        period: float,
        gravity: Sequence[float] | np.ndarray | None = None,
    ) -> None:
        if model.nq != model.nv:
            raise InvalidInputError(
                f"the observer needs nq == nv (got nq={model.nq}, nv={model.nv})"
            )
        if not (np.isfinite(period) and period > 0.0):
            raise InvalidInputError(f"observer period must be > 0, got {period}")
        k = np.broadcast_to(np.asarray(gains, dtype=float), (model.nv,)).copy()
        if np.any(~np.isfinite(k)) or np.any(k <= 0.0):
            raise InvalidInputError(f"observer gains must be finite and > 0, got {gains!r}")
        if np.any(k * period >= 1.0):
            raise InvalidInputError(
                f"observer gains k_i T must be < 1 for the discrete observer to be stable "
                f"(T = {period} s, max k_i = {k.max()} 1/s)"
            )
        self.model = pin.Model(model)
        if gravity is not None:
            self.model.gravity.linear = np.asarray(gravity, dtype=float)
        self.data = self.model.createData()
        self.gains = k
        self.period = float(period)
        self.n = model.nv
        self.reset()

    def reset(self) -> None:
        """Forget the history: the next :meth:`update` restarts the integral at ``p``."""
        self.residual = np.zeros(self.n)
        self.momentum = np.zeros(self.n)
        self._beta = np.zeros(self.n)
        self._balance: np.ndarray | None = None  # τ + Cᵀq̇ − g + r at the previous sample
        self._model_part = np.zeros(self.n)
        self.samples = 0

    def momentum_balance(self, q: np.ndarray, qdot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``p = M q̇`` and the model part ``Cᵀ q̇ − g`` of ``ṗ`` at ``(q, q̇)``."""
        model, data = self.model, self.data
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T  # crba fills the upper triangle
        C = pin.computeCoriolisMatrix(model, data, q, qdot)
        g = pin.computeGeneralizedGravity(model, data, q)
        return M @ qdot, C.T @ qdot - g

    def update(self, q: np.ndarray, qdot: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Advance one sample with the measured ``q``, ``q̇`` and the applied joint torque ``τ``.

        ``τ`` is every torque the observer knows acts on the joints over the coming period:
        the drives' torque, plus ``J_eeᵀ F_ee`` of a measured end-effector wrench if that
        force is not to be counted as a contact. Returns the residual ``r_k`` (a copy).
        Same as :meth:`observe` then :meth:`hold`.
        """
        residual = self.observe(q, qdot)
        self.hold(tau)
        return residual

    def observe(self, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """The residual at a new sample, with the torque :meth:`hold` gave for the period.

        For loops that learn the torque of a period only when it is over (a simulated tick's
        mean torque): ``hold(τ over [t_{k−1}, t_k])`` then ``observe(q_k, q̇_k)``.
        """
        q = _finite(q, self.n, "q")
        qdot = _finite(qdot, self.n, "qdot")
        p, model_part = self.momentum_balance(q, qdot)
        if self.samples == 0:
            self._beta = p.copy()
        else:
            if self._balance is None:
                raise InvalidInputError(
                    "observe() twice without hold(): the period's torque is missing"
                )
            self._beta = self._beta + self.period * self._balance
        self.residual = self.gains * (p - self._beta)
        self.momentum = p
        self._model_part = model_part
        self._balance = None
        self.samples += 1
        return self.residual.copy()

    def hold(self, tau: np.ndarray) -> None:
        """The joint torque applied from the last :meth:`observe` until the next one."""
        if self.samples == 0:
            raise InvalidInputError("hold() before the first observe(): no sample to start from")
        tau = _finite(tau, self.n, "tau")
        self._balance = tau + self._model_part + self.residual


def _finite(x: np.ndarray, n: int, name: str) -> np.ndarray:
    arr = np.asarray(x, dtype=float).reshape(-1)
    if arr.shape != (n,):
        raise InvalidInputError(f"{name} must have shape ({n},), got {np.shape(x)}")
    if not np.all(np.isfinite(arr)):
        raise InvalidInputError(f"{name} contains NaN or inf: {arr}")
    return arr
