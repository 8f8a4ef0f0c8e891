"""The safety-priority problem, shared by every solve method.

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
rows, then the contact equality, then the speed rows, then the EE task.

Speed rows (``speed_rows`` ``G_s``, ``speed_lower`` ``h_s``): inequalities ``G_s q̇ ≥ h_s``
that may slow the task but never the contact reaction (e.g. ISO/TS 15066 speed limits of
monitored points, ``docs/iso15066.md``): held below the contact equality and above the task.
Where the reaction alone (the solve with ``ṗ_o = 0``) misses a row, that row gives way to it.

One representation, one constructor: the problem holds its contacts as
:class:`ContactRows` (the four contact fields read back as views of them), and every problem,
the user's and the controller's per-tick one alike, is built by the validating constructor.
A contact comes either as the four fields (checked whole by
:func:`wbc.solvers.contact_rows.parse_contacts`) or as ``contacts``, :class:`ContactRows`
whose indices were checked where they were built (the controller's contact set checks them
at contact onset); the constructor then checks only what changes each tick, ``J*`` and
``ṗ_c``. The checks themselves are in :mod:`wbc.solvers.problem_checks`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import FrozenInstanceError

import numpy as np

from wbc.solvers.contact_rows import ContactRows
from wbc.solvers.problem_checks import ArrayLike, checked_problem

__all__ = ["DEFAULT_REGULARIZATION", "ContactRows", "SafetyProblem"]

#: Upper bound for the default regularisation ε (the brief asks for ≤ 1e-6).
DEFAULT_REGULARIZATION = 1e-9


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
            closed forms keep their exact form when it fits, else solve the priority levels
            in order (see ``docs/safety_model.md``). A bound that excludes zero velocity
            (``qdot_lower > 0`` or ``qdot_upper < 0``: a position-limit recovery) is held
            below the non-penetration rows.
        qdot_upper: optional upper joint-velocity bounds (n), likewise.
        normal_rows: non-penetration rows ``G`` (r × n), ``n_iᵀ J_{p_i}`` per protected point,
            or ``None``. Any other inequality ``G q̇ ≥ h`` of the same priority (e.g. a speed
            limit along a direction) may be stacked here too.
        normal_lower: ``h`` (r): the least normal velocity allowed per row (m/s), typically
            ``min(0, n_iᵀ v_adm)`` or ``0``; given together with ``normal_rows``.
        speed_rows: rows ``G_s`` (r_s × n) of inequalities ``G_s q̇ ≥ h_s`` held below the
            contact equality and above the task (module docstring), or ``None``.
        speed_lower: ``h_s`` (r_s); given together with ``speed_rows``.
        contacts: the contacts as :class:`ContactRows` instead of the four contact fields
            (which must then be ``None``): e.g. another problem's ``contacts``, or
            :meth:`ContactRows.checked`'s.

    Raises:
        ValueError: (:class:`~wbc.errors.InvalidInputError`) wrong shapes, NaN/inf, negative
            ε, contact axes out of range, an incomplete contact description, both the
            contact fields and ``contacts``, or ``normal_rows`` without ``normal_lower`` (or
            the reverse).
    """

    J: np.ndarray
    v_task: np.ndarray
    contacts: tuple[ContactRows, ...]
    regularization: float
    qdot_lower: np.ndarray | None
    qdot_upper: np.ndarray | None
    normal_rows: np.ndarray | None
    normal_lower: np.ndarray | None
    speed_rows: np.ndarray | None
    speed_lower: np.ndarray | None
    _contact_rows: np.ndarray  # the stacked S, read-only
    _contact_rhs: np.ndarray  # the stacked ṗ_c, read-only

    def __init__(
        self,
        J: ArrayLike | Sequence[Sequence[float]],
        v_task: ArrayLike,
        J_contact: np.ndarray | Sequence[np.ndarray] | None = None,
        n_upstream: int | Sequence[int] | np.ndarray | Sequence[np.ndarray] | None = None,
        contact_axes: Sequence[int] | Sequence[Sequence[int]] | None = None,
        v_contact: ArrayLike | Sequence[ArrayLike] | None = None,
        regularization: float = DEFAULT_REGULARIZATION,
        qdot_lower: ArrayLike | None = None,
        qdot_upper: ArrayLike | None = None,
        normal_rows: np.ndarray | None = None,
        normal_lower: ArrayLike | None = None,
        speed_rows: np.ndarray | None = None,
        speed_lower: ArrayLike | None = None,
        contacts: Sequence[ContactRows] | None = None,
    ) -> None:
        self._assign(
            *checked_problem(
                J,
                v_task,
                J_contact,
                n_upstream,
                contact_axes,
                v_contact,
                regularization,
                qdot_lower,
                qdot_upper,
                normal_rows,
                normal_lower,
                speed_rows,
                speed_lower,
                contacts,
            )
        )

    def replaced(
        self,
        v_task: np.ndarray | None = None,
        speed_rows: np.ndarray | None = None,
        speed_lower: np.ndarray | None = None,
        drop_speed_rows: bool = False,
    ) -> SafetyProblem:
        """This problem with another task velocity and/or speed rows (checked like any)."""
        if drop_speed_rows:
            speed_rows = speed_lower = None
        elif speed_rows is None and speed_lower is None:
            speed_rows, speed_lower = self.speed_rows, self.speed_lower
        elif speed_rows is None:
            speed_rows = self.speed_rows
        return SafetyProblem(
            self.J,
            self.v_task if v_task is None else v_task,
            regularization=self.regularization,
            qdot_lower=self.qdot_lower,
            qdot_upper=self.qdot_upper,
            normal_rows=self.normal_rows,
            normal_lower=self.normal_lower,
            speed_rows=speed_rows,
            speed_lower=speed_lower,
            contacts=self.contacts,
        )

    def _assign(
        self,
        J: np.ndarray,
        v_task: np.ndarray,
        contacts: tuple[ContactRows, ...],
        rows: np.ndarray,
        rhs: np.ndarray,
        regularization: float,
        qdot_lower: np.ndarray | None,
        qdot_upper: np.ndarray | None,
        normal_rows: np.ndarray | None,
        normal_lower: np.ndarray | None,
        speed_rows: np.ndarray | None = None,
        speed_lower: np.ndarray | None = None,
    ) -> None:
        """The one place the (otherwise frozen) attributes are written: by the constructor,
        with what :func:`checked_problem` returned."""
        rows.flags.writeable = False
        rhs.flags.writeable = False
        put = object.__setattr__
        put(self, "J", J)
        put(self, "v_task", v_task)
        put(self, "contacts", contacts)
        put(self, "regularization", regularization)
        put(self, "qdot_lower", qdot_lower)
        put(self, "qdot_upper", qdot_upper)
        put(self, "normal_rows", normal_rows)
        put(self, "normal_lower", normal_lower)
        put(self, "speed_rows", speed_rows)
        put(self, "speed_lower", speed_lower)
        put(self, "_contact_rows", rows)
        put(self, "_contact_rhs", rhs)

    def __setattr__(self, name: str, value: object) -> None:
        raise FrozenInstanceError(f"cannot assign to field {name!r}: SafetyProblem is frozen")

    def __delattr__(self, name: str) -> None:
        raise FrozenInstanceError(f"cannot delete field {name!r}: SafetyProblem is frozen")

    def __repr__(self) -> str:
        return (
            f"SafetyProblem(m={self.m}, n={self.n}, contacts={len(self.contacts)}, "
            f"regularization={self.regularization!r}, bounds={self.has_bounds}, "
            f"normal_rows={0 if self.normal_rows is None else self.normal_rows.shape[0]}, "
            f"speed_rows={0 if self.speed_rows is None else self.speed_rows.shape[0]})"
        )

    # ------------------------------------------------------------------ the contact fields
    # Views of ``contacts`` in the constructor's shape: one contact's value, a tuple of them
    # (several contacts) or ``None``. ``n_upstream`` reads back as the upstream index array.
    @property
    def J_contact(self) -> np.ndarray | tuple[np.ndarray, ...] | None:
        return self._per_contact("J_contact")

    @property
    def n_upstream(self) -> np.ndarray | tuple[np.ndarray, ...] | None:
        return self._per_contact("upstream")

    @property
    def contact_axes(self) -> np.ndarray | tuple[np.ndarray, ...] | None:
        return self._per_contact("axes")

    @property
    def v_contact(self) -> np.ndarray | tuple[np.ndarray, ...] | None:
        return self._per_contact("v_contact")

    def _per_contact(self, name: str) -> np.ndarray | tuple[np.ndarray, ...] | None:
        if not self.contacts:
            return None
        if len(self.contacts) == 1:
            return getattr(self.contacts[0], name)
        return tuple(getattr(c, name) for c in self.contacts)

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

    @property
    def has_speed_rows(self) -> bool:
        return self.speed_rows is not None and self.speed_rows.shape[0] > 0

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


def __getattr__(name: str) -> object:
    """``SafetyResult`` moved to :mod:`wbc.solvers.result`; the old import still works."""
    if name == "SafetyResult":
        from wbc.solvers.result import SafetyResult

        return SafetyResult
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
