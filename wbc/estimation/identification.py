"""Identification: the contact force and the contact point on the isolated link's capsule.

Once the touched link ``i`` is known, the residual of its upstream joints is
``r_{1..i} = J_c(x)ᵀ F`` with the unknown point ``x`` and force ``F`` (world frame, on the
robot). The point is *not* observable from ``r`` alone for a general point force (Haddadin
et al., T-RO 2017, Section VI); wbc adds the two facts its capsule model makes true:

1. **Frictionless contact.** The force is along the capsule's inward surface normal, so its
   line of action crosses the capsule's axis segment ``[a, b]`` at a point ``c``, and
   ``x = c − R F/‖F‖``. Since ``x − c`` is parallel to ``F``, a force at ``x`` and the same
   force at ``c`` give the same joint torques: the fit only needs ``c``.
2. **Three shapes of contact.** On the cylinder part ``c = a + s (b − a)``, ``0 < s < 1``, and
   ``F ⊥ (b − a)``; on the end cap at ``b`` (the paper's equivalent point of link ``i``,
   Section 4.1.2) ``c = b`` and ``F`` is free but points back along the link
   (``F·(b − a) ≤ 0``); on the start cap ``c = a`` and ``F·(b − a) ≥ 0``.

Each hypothesis has ``d`` unknowns (``d = 2`` for a planar arm, whose forces lie in the plane;
``d = 3`` for a spatial one): the cap's force, or the cylinder's ``s`` and its force across
the axis. For each, ``F̂ = (J_cᵀ)^# r`` in least squares (the cylinder's ``s`` by a grid and a
bounded scalar search). The point is **observable** when the link has more upstream joints
than unknowns (``i > d``): a hypothesis fitting the ``i`` residuals exactly is then certified,
and the best fit is taken. Otherwise (planar link 1–2, spatial link 1–3) every hypothesis can
fit, and wbc applies the paper's rule: the force acts at the equivalent point ``b``,
``F̂ = (J_c(b)ᵀ)^# r`` (minimum-norm when ``i < d``) and ``x = b − R F̂/‖F̂‖``. That rule is exact
for any contact on the end cap — the paper's collision experiment — and wrong by up to the
link length for a contact elsewhere on the link, which the estimate reports as
``observable=False``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.optimize import minimize_scalar

#: Grid of the cylinder's axial parameter before the bounded refinement.
_GRID = np.linspace(0.0, 1.0, 41)


@dataclass(frozen=True)
class Identification:
    """The identified contact on one link.

    Attributes:
        link: 1-based link index.
        force: estimated force on the robot, world frame (3, N).
        point: estimated contact point on the capsule surface, world frame (3, m).
        axis_point: where the force's line of action crosses the capsule axis (3, m).
        hypothesis: ``"end_cap"``, ``"cylinder"``, ``"start_cap"`` or ``"equivalent_point"``.
        fit_error: ``‖J_c(c)ᵀ F̂ − r‖`` over the upstream joints (N·m): 0 for an exact fit.
        observable: whether the residual pins the point down (``i > d``, see above).
    """

    link: int
    force: np.ndarray
    point: np.ndarray
    axis_point: np.ndarray
    hypothesis: str
    fit_error: float
    observable: bool


def identify_contact(
    link_jacobian: np.ndarray,
    link_origin: np.ndarray,
    upstream: np.ndarray,
    residual: np.ndarray,
    segment: tuple[np.ndarray, np.ndarray],
    radius: float,
    planar: bool,
    link: int,
) -> Identification:
    """Force and point of a single frictionless contact on a capsule link.

    Args:
        link_jacobian: 6 × n Jacobian of link ``i``'s joint frame, world-aligned axes.
        link_origin: world position of that frame (the joint's origin).
        upstream: velocity indices of the joints that move link ``i``.
        residual: observer residual ``r`` (n,).
        segment: the capsule's axis ``(a, b)``, world frame.
        radius: capsule radius ``R`` (m).
        planar: forces restricted to the world ``x, y`` plane.
        link: the 1-based link index (reported back).
    """
    a, b = (np.asarray(p, dtype=float) for p in segment)
    r = np.asarray(residual, dtype=float)[upstream]
    basis = np.eye(3)[:, :2] if planar else np.eye(3)
    d = basis.shape[1]
    lin, ang = link_jacobian[:3][:, upstream], link_jacobian[3:][:, upstream]

    def torque_map(c: np.ndarray, directions: np.ndarray) -> np.ndarray:
        # Jv(c)ᵀ D with Jv(c) = Jv(o) − [c − o]× Jω:  Jv(c)ᵀ = Jvᵀ + Jωᵀ [c − o]×.
        return lin.T @ directions + ang.T @ (pin.skew(c - link_origin) @ directions)

    def fit(c: np.ndarray, directions: np.ndarray) -> tuple[np.ndarray, float]:
        A = torque_map(c, directions)
        coeffs = np.linalg.lstsq(A, r, rcond=1e-10)[0]
        return directions @ coeffs, float(np.linalg.norm(A @ coeffs - r))

    axis = b - a
    length = float(np.linalg.norm(axis))
    observable = len(upstream) > d
    candidates: list[tuple[float, int, str, np.ndarray, np.ndarray]] = []
    force_b, err_b = fit(b, basis)
    if not observable or length < 1e-9:
        name = "equivalent_point" if not observable else "end_cap"
        return _result(link, force_b, b, radius, name, err_b, observable)
    u = axis / length
    scale = 1e-9 * (1.0 + float(np.linalg.norm(r)))  # ties go to the earlier hypothesis
    if force_b @ u <= scale:
        candidates.append((err_b, 0, "end_cap", force_b, b))
    across = _orthonormal_complement(u, basis)

    def cylinder_error(s: float) -> float:
        return fit(a + s * axis, across)[1]

    errors = np.array([cylinder_error(s) for s in _GRID])
    k = int(np.argmin(errors))
    lo, hi = _GRID[max(k - 1, 0)], _GRID[min(k + 1, len(_GRID) - 1)]
    best = minimize_scalar(
        cylinder_error, bounds=(lo, hi), method="bounded", options={"xatol": 1e-9}
    )
    s = float(best.x) if best.fun <= errors[k] else float(_GRID[k])
    c = a + s * axis
    force_c, err_c = fit(c, across)
    candidates.append((err_c, 1, "cylinder", force_c, c))
    force_a, err_a = fit(a, basis)
    if force_a @ u >= -scale:
        candidates.append((err_a, 2, "start_cap", force_a, a))
    err, _, name, force, c = min(candidates, key=lambda x: (round(x[0] / scale), x[1]))
    return _result(link, force, c, radius, name, err, observable)


def _orthonormal_complement(u: np.ndarray, basis: np.ndarray) -> np.ndarray:
    """Orthonormal directions of span(basis) perpendicular to ``u`` (3 × (d − 1))."""
    projected = basis - np.outer(u, u @ basis)
    U, S, _ = np.linalg.svd(projected, full_matrices=False)
    return U[:, S > 1e-9 * max(S.max(), 1.0)][:, : basis.shape[1] - 1]


def _result(
    link: int,
    force: np.ndarray,
    c: np.ndarray,
    radius: float,
    name: str,
    err: float,
    observable: bool,
) -> Identification:
    norm = float(np.linalg.norm(force))
    point = c - radius * force / norm if norm > 0.0 else c.copy()
    return Identification(link, force, point, c.copy(), name, err, observable)
