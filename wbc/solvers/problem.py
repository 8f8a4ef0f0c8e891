"""The safety-priority problem and its solution, shared by every solve method.

Notation (the paper's, Section 4.2): ``J`` (m × n) the EE Jacobian, ``ṗ_o`` the EE task
velocity, ``J*`` (m × n) the contact Jacobian with zero columns downstream of the contact
(Eq. 24), ``B`` the selection of the ``n_c`` upstream joints (Eq. 23), ``V`` (m × k) the
selection of the ``k`` contact-space axes (Eq. 25), ``ṗ_c`` the contact admittance velocity
(Eq. 21). The contact rows are ``S = Vᵀ J*`` and the constraint is ``S q̇ = ṗ_c``.

Several simultaneous contacts stack their rows: pass sequences for the four contact fields.

Non-penetration (``normal_rows`` ``G``, ``normal_lower`` ``h``): row ``i`` is ``n_iᵀ J_{p_i}``,
the normal velocity of a protected point ``p_i`` along the unit normal ``n_i`` of the force on
the robot (out of the obstacle); the constraint is ``G q̇ ≥ h``. The priority order every
method holds is documented in ``docs/safety_model.md``: joint velocity bounds, then these
rows, then the contact equality, then the EE task.

Size: over 400 lines because :class:`SafetyProblem` still has two representations (the
user-facing fields validated by the constructor, and the normalised ``ContactRows`` the
controller builds through :meth:`SafetyProblem.trusted`). Issue 14 asks for one, validated
once at contact onset; when that lands, the validation goes to the contact set and this
module shrinks to the problem and the result.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from wbc.errors import InvalidInputError

ArrayLike = np.ndarray | Sequence[float]

#: Upper bound for the default regularisation ε (the brief asks for ≤ 1e-6).
DEFAULT_REGULARIZATION = 1e-9


def _finite(name: str, arr: np.ndarray) -> None:
    if not np.all(np.isfinite(arr)):
        raise InvalidInputError(f"{name} contains NaN or inf")


_CONTACT_FIELDS = ("J_contact", "upstream", "axes", "v_contact")


@dataclass(frozen=True)
class ContactRows:
    """One contact's share of the constraint: ``Vᵀ J* q̇ = ṗ_c`` (validated)."""

    J_contact: np.ndarray  # m × n, J*
    upstream: np.ndarray  # velocity indices of the joints upstream (B's columns)
    axes: np.ndarray  # contact-space axes (V's columns), indices into 0..m-1
    v_contact: np.ndarray  # k

    @property
    def rows(self) -> np.ndarray:
        """``S = Vᵀ J*`` (k × n)."""
        return self.J_contact[self.axes]


@dataclass(frozen=True, eq=False)
class SafetyProblem:
    """Inputs of one safety-priority solve (Eq. 40 / the equality-constrained QP).

    Args:
        J: EE Jacobian, m × n.
        v_task: EE task velocity ``ṗ_o``, m.
        J_contact: contact Jacobian ``J*`` (m × n, zero columns downstream), or a sequence of
            them for several contacts, or ``None`` for no contact.
        n_upstream: ``n_c``, the number of joints upstream of the contact (the first ``n_c``
            columns), or an explicit array of upstream joint indices (trees); a sequence of
            these for several contacts.
        contact_axes: indices of the operational axes that form the contact space (``V``'s
            columns, Eq. 25); a sequence of these for several contacts.
        v_contact: contact admittance velocity ``ṗ_c`` (k), or a sequence of them.
        regularization: ε ≥ 0 in ``½‖J q̇ − ṗ_o‖² + ½ε‖q̇‖²``; every method uses it (the
            singularity-robust inverses use it as their damping ``ε``).
        qdot_lower: optional lower joint-velocity bounds (n), e.g. from the velocity limits
            and the position limits over one period. QP methods add them as inequality rows;
            closed forms keep their exact form when it fits, else scale only the task part
            (see ``docs/safety_model.md``). A bound that excludes zero velocity
            (``qdot_lower > 0`` or ``qdot_upper < 0``: a position-limit recovery) is held
            below the non-penetration rows.
        qdot_upper: optional upper joint-velocity bounds (n), likewise.
        normal_rows: non-penetration rows ``G`` (r × n), ``n_iᵀ J_{p_i}`` per protected point,
            or ``None``. Any other inequality ``G q̇ ≥ h`` of the same priority (e.g. a speed
            limit along a direction) may be stacked here too.
        normal_lower: ``h`` (r): the least normal velocity allowed per row (m/s), typically
            ``min(0, n_iᵀ v_adm)`` or ``0``; given together with ``normal_rows``.

    Raises:
        ValueError: wrong shapes, NaN/inf, negative ε, contact axes out of range, an
            incomplete contact description, or ``normal_rows`` without ``normal_lower`` (or
            the reverse).
    """

    J: np.ndarray
    v_task: np.ndarray
    J_contact: np.ndarray | Sequence[np.ndarray] | None = None
    n_upstream: int | Sequence[int] | np.ndarray | Sequence[np.ndarray] | None = None
    contact_axes: Sequence[int] | Sequence[Sequence[int]] | None = None
    v_contact: ArrayLike | Sequence[ArrayLike] | None = None
    regularization: float = DEFAULT_REGULARIZATION
    qdot_lower: np.ndarray | None = None
    qdot_upper: np.ndarray | None = None
    normal_rows: np.ndarray | None = None
    normal_lower: np.ndarray | None = None
    contacts: tuple[ContactRows, ...] = field(init=False, repr=False)
    _contact_rows: np.ndarray = field(init=False, repr=False)
    _contact_rhs: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        J = np.array(self.J, dtype=float, copy=True)
        if J.ndim != 2 or J.shape[0] == 0 or J.shape[1] == 0:
            raise InvalidInputError(f"J must be a non-empty 2-D array (m × n), got shape {J.shape}")
        _finite("J", J)
        m, n = J.shape
        v_task = np.array(self.v_task, dtype=float, copy=True).reshape(-1)
        if v_task.shape != (m,):
            raise InvalidInputError(f"v_task must have shape ({m},) to match J, got {v_task.shape}")
        _finite("v_task", v_task)
        eps = float(self.regularization)
        if not np.isfinite(eps) or eps < 0.0:
            raise InvalidInputError(
                f"regularization must be a finite number ≥ 0, got {self.regularization}"
            )
        object.__setattr__(self, "J", J)
        object.__setattr__(self, "v_task", v_task)
        object.__setattr__(self, "regularization", eps)
        for name in ("qdot_lower", "qdot_upper"):
            bound = getattr(self, name)
            if bound is not None:
                b = np.array(bound, dtype=float, copy=True).reshape(-1)
                if b.shape != (n,):
                    raise InvalidInputError(f"{name} must have shape ({n},), got {b.shape}")
                if np.any(np.isnan(b)):
                    raise InvalidInputError(f"{name} contains NaN")
                unbounded_wrong_way = np.inf if name == "qdot_lower" else -np.inf
                if np.any(b == unbounded_wrong_way):
                    raise InvalidInputError(
                        f"{name} contains {unbounded_wrong_way} (no velocity allowed)"
                    )
                object.__setattr__(self, name, b)
        if self.qdot_lower is not None and self.qdot_upper is not None:
            if np.any(self.qdot_lower > self.qdot_upper):
                raise InvalidInputError("qdot_lower must be ≤ qdot_upper on every joint")
        self._parse_normal_rows(n)
        contacts = self._parse_contacts(m, n)
        object.__setattr__(self, "contacts", contacts)
        if contacts:
            rows = np.vstack([c.rows for c in contacts])
            rhs = np.concatenate([c.v_contact for c in contacts])
        else:
            rows, rhs = np.zeros((0, n)), np.zeros(0)
        rows.flags.writeable = False
        rhs.flags.writeable = False
        object.__setattr__(self, "_contact_rows", rows)
        object.__setattr__(self, "_contact_rhs", rhs)

    def _parse_normal_rows(self, n: int) -> None:
        G, h = self.normal_rows, self.normal_lower
        if G is None and h is None:
            return
        if G is None or h is None:
            raise InvalidInputError("normal_rows and normal_lower must be given together")
        G = np.array(G, dtype=float, copy=True)
        if G.ndim == 1 and G.size == n:
            G = G.reshape(1, n)
        if G.ndim != 2 or G.shape[1] != n:
            raise InvalidInputError(f"normal_rows must have shape (r, {n}), got {G.shape}")
        _finite("normal_rows", G)
        h = np.array(h, dtype=float, copy=True).reshape(-1)
        if h.shape != (G.shape[0],):
            raise InvalidInputError(
                f"normal_lower must have one entry per normal row ({G.shape[0]}), got {h.shape}"
            )
        _finite("normal_lower", h)
        G.flags.writeable = False
        h.flags.writeable = False
        object.__setattr__(self, "normal_rows", G)
        object.__setattr__(self, "normal_lower", h)

    # ------------------------------------------------------------------ contacts
    def _parse_contacts(self, m: int, n: int) -> tuple[ContactRows, ...]:
        fields: tuple[Any, ...] = (
            self.J_contact,
            self.n_upstream,
            self.contact_axes,
            self.v_contact,
        )
        if all(f is None for f in fields):
            return ()
        if any(f is None for f in fields):
            raise InvalidInputError(
                "J_contact, n_upstream, contact_axes and v_contact must all be given "
                "(or all be None for no contact)"
            )
        Jc = fields[0]
        several = not (isinstance(Jc, np.ndarray) and Jc.ndim == 2) and not (
            len(Jc) > 0 and np.ndim(Jc[0]) == 1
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
            items = [(Jc, self.n_upstream, self.contact_axes, self.v_contact)]
        out = []
        for c, (Jstar, up, axes, vc) in enumerate(items):
            tag = f"contact {c}" if several else "contact"
            Jstar = np.array(Jstar, dtype=float, copy=True)
            if Jstar.shape != (m, n):
                raise InvalidInputError(
                    f"{tag}: J_contact must have shape ({m}, {n}), got {Jstar.shape}"
                )
            _finite(f"{tag}: J_contact", Jstar)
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
                    f"{tag}: v_contact must have one entry per contact axis ({ax.size}), "
                    f"got {vc.shape}"
                )
            _finite(f"{tag}: v_contact", vc)
            out.append(ContactRows(Jstar, upstream, ax, vc))
        return tuple(out)

    @classmethod
    def trusted(
        cls,
        J: np.ndarray,
        v_task: np.ndarray,
        contacts: tuple[ContactRows, ...],
        rows: np.ndarray,
        rhs: np.ndarray,
        regularization: float,
        qdot_lower: np.ndarray | None = None,
        qdot_upper: np.ndarray | None = None,
        normal_rows: np.ndarray | None = None,
        normal_lower: np.ndarray | None = None,
    ) -> SafetyProblem:
        """A problem from inputs the caller has already validated: no checks, no copies.

        For the controller's per-tick problem (its ``J``, ``J*`` come from Pinocchio, its
        velocities and bounds from its own validated state); far cheaper than the validating
        constructor (benchmarks/README.md), which stays the one for user input.

        Args:
            J: as for the constructor (float array of the right shape).
            v_task: as for the constructor (float array of the right shape).
            contacts: one :class:`ContactRows` per contact (``upstream``/``axes`` int arrays).
            rows: the stacked ``S`` of those contacts (``(0, n)`` without contact).
            rhs: the stacked ``ṗ_c`` of those contacts (``(0,)`` without contact).
            regularization: ``ε ≥ 0``.
            qdot_lower: lower bounds (n) or ``None``; ``lower ≤ upper``, no NaN.
            qdot_upper: upper bounds (n) or ``None``.
            normal_rows: ``G`` (r × n), finite, or ``None`` (with ``normal_lower``).
            normal_lower: ``h`` (r), finite, or ``None`` (with ``normal_rows``).
        """
        problem = object.__new__(cls)
        if len(contacts) == 1:
            c = contacts[0]
            fields: tuple[Any, ...] = (c.J_contact, c.upstream, c.axes, c.v_contact)
        elif contacts:
            fields = tuple(tuple(getattr(c, f) for c in contacts) for f in _CONTACT_FIELDS)
        else:
            fields = (None, None, None, None)
        rows.flags.writeable = False
        rhs.flags.writeable = False
        # One dict update instead of a frozen __setattr__ per field (same attributes).
        vars(problem).update(
            J=J,
            v_task=v_task,
            J_contact=fields[0],
            n_upstream=fields[1],
            contact_axes=fields[2],
            v_contact=fields[3],
            regularization=regularization,
            qdot_lower=qdot_lower,
            qdot_upper=qdot_upper,
            normal_rows=normal_rows,
            normal_lower=normal_lower,
            contacts=contacts,
            _contact_rows=rows,
            _contact_rhs=rhs,
        )
        return problem

    # ------------------------------------------------------------------ shorthands
    @property
    def m(self) -> int:
        return self.J.shape[0]

    @property
    def n(self) -> int:
        return self.J.shape[1]

    @property
    def has_contact(self) -> bool:
        return bool(self.contacts)

    def contact_matrix(self) -> tuple[np.ndarray, np.ndarray]:
        """Stacked contact rows ``S`` (K × n) and right-hand side ``ṗ_c`` (K), read-only."""
        return self._contact_rows, self._contact_rhs

    @property
    def has_bounds(self) -> bool:
        return self.qdot_lower is not None or self.qdot_upper is not None

    @property
    def has_normal_rows(self) -> bool:
        return self.normal_rows is not None and self.normal_rows.shape[0] > 0

    def to_qpsolvers(self):  # noqa: ANN201  (qpsolvers.Problem: an optional dependency)
        """This problem as a ``qpsolvers.Problem``, to hand to any backend yourself.

        The safety-priority QP (Eq. 40 as an equality-constrained QP)::

            min ½ q̇ᵀ (JᵀJ + εI) q̇ − (Jᵀ ṗ_o)ᵀ q̇
            s.t.  S q̇ = ṗ_c,   G q̇ ≥ h,   lower ≤ q̇ ≤ upper

        i.e. ``P = JᵀJ + εI``, ``q = −Jᵀ ṗ_o``, ``A = S``, ``b = ṗ_c``, the non-penetration rows
        as qpsolvers' ``−G q̇ ≤ −h``, ``lb``/``ub`` the bounds (``None`` where absent; infinite
        bounds are passed as they are). Without contact ``A``/``b`` are ``None``.
        This is the raw problem: wbc's own methods also handle a
        rank-deficient ``S`` (they meet its feasible part) and QP failures (kkt fallback),
        which a bare backend call does not. Needs the ``qp`` extra.

        Example::

            import qpsolvers
            x = qpsolvers.solve_problem(problem.to_qpsolvers(), solver="daqp").x
        """
        from wbc._optional import require

        qpsolvers = require("qpsolvers", "SafetyProblem.to_qpsolvers")
        J, n = self.J, self.n
        P = J.T @ J + self.regularization * np.eye(n)
        q = -(J.T @ self.v_task)
        S, rhs = self.contact_matrix()
        A, b = (np.array(S), np.array(rhs)) if S.shape[0] else (None, None)
        lb = None if self.qdot_lower is None else np.array(self.qdot_lower, dtype=float)
        ub = None if self.qdot_upper is None else np.array(self.qdot_upper, dtype=float)
        G = h = None
        if self.has_normal_rows:
            G = -np.array(self.normal_rows, dtype=float)
            h = -np.array(self.normal_lower, dtype=float)
        return qpsolvers.Problem(P, q, G=G, h=h, A=A, b=b, lb=lb, ub=ub)


@dataclass(frozen=True)
class SafetyResult:
    """What a solve returns. ``qdot`` is always finite (see ``fallback`` / ``status``).

    Attributes:
        qdot: joint velocity command (n).
        method: the method that produced ``qdot`` (after any fallback).
        requested_method: the method asked for.
        status: ``"solved"``, ``"fallback"`` (the requested solver failed and ``kkt`` was used),
            ``"scaled"`` (closed form's task part scaled into the velocity bounds and rows),
            ``"contact_relaxed"`` / ``"recovery_relaxed"`` / ``"non_penetration_relaxed"``
            (that level of the priority order gave way, see ``relaxed_level``),
            ``"task_unoptimised"`` (the higher levels held, the lexicographic task level
            stopped at its iteration cap) or ``"stopped"`` (no safe command existed;
            ``qdot`` is zero).
        contact_residual: ``‖S q̇ − ṗ_c‖∞`` (0 without contact).
        task_residual: ``‖J q̇ − ṗ_o‖₂``, the EE deviation.
        contact_rank: numerical rank of the stacked contact rows ``S``.
        rank_deficient: the hard constraint's rows (``S`` for safety priority, ``J`` for task
            priority) have fewer independent rows than entries; only the feasible
            (least-squares) part of the constraint can be met.
        iterations: solver iterations, when the solver reports them.
        solve_time: wall time of the solve (s).
        fallback: a fallback was used (``kkt`` after a QP failure, or a stop).
        message: what happened, for logs.
        feasible_contact_residual: ``‖S q̇ − P ṗ_c‖∞`` with ``P`` the projection onto
            ``range(S)``: the residual on the part of the constraint that can be met (equal to
            ``contact_residual`` when ``S`` has full row rank).
        priority: ``"safety"`` (contact hard, EE task soft) or ``"task"`` (the reverse).
        normal_violation: ``max(0, max_i(h_i − G_i q̇))`` (m/s): how far the command goes
            into an obstacle beyond what ``normal_lower`` allows (0 without normal rows).
        bound_violation: largest excess of ``q̇`` over ``qdot_lower``/``qdot_upper`` (rad/s);
            non-zero only where a position-limit recovery bound gave way to (b).
        task_scale: the factor ``α ∈ [0, 1]`` on the task part of a closed form's command
            (1 when the exact form was kept).
        relaxed_level: the highest level of the priority order that gave way: ``""`` (none),
            ``"task"`` (task part scaled), ``"contact"`` (the equality missed by more than
            the tolerance), ``"recovery"`` (a position-limit recovery bound), or
            ``"non_penetration"`` (see ``docs/safety_model.md``).
    """

    qdot: np.ndarray
    method: str
    requested_method: str
    status: str
    contact_residual: float
    task_residual: float
    contact_rank: int
    rank_deficient: bool
    iterations: int | None
    solve_time: float
    fallback: bool
    message: str = ""
    feasible_contact_residual: float = 0.0
    priority: str = "safety"
    normal_violation: float = 0.0
    bound_violation: float = 0.0
    task_scale: float = 1.0
    relaxed_level: str = ""
