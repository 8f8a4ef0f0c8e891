"""Stage 5 on the joints that matter: the ``kkt`` solve on the chains to the EE and contacts.

A 44-DOF humanoid (Talos) with its EE on one arm moves only the joints that support the EE
and the contact links (:func:`wbc.chains.chain_columns`); every other column of ``J``
(Eq. 20) and of each ``J*`` (Eq. 24) is exactly zero. The solve's cost
``½‖J q̇ − ṗ_o‖² + ½ε‖q̇‖²`` then reaches those other joints through ``½ε‖q̇‖²`` only, so
with ``ε > 0`` its minimiser is zero on them, and the problem restricted to the chain
columns has the same minimiser, padded with zeros (``tests/unit/test_chains.py``).

That holds only while nothing else acts on a joint outside the chain, so
:meth:`ChainReduction.solve` reduces a problem only when:

* every non-penetration and speed row is exactly zero outside the chain (a merged contact's
  member on a further link, or an ISO/TS 15066 speed row on another limb, acts there);
* every joint-velocity bound outside the chain strictly contains zero (``lower < 0 <
  upper``): a position-limit recovery bound excludes zero and asks the joint to move, and a
  bound at zero is one the command would sit on. Held joints (:mod:`wbc.joint_rules`) are
  exempt: their bound is ``[0, 0]`` and their columns are zeroed everywhere, by design;
* the chain has at least ``m + K`` columns (``K`` contact rows). The solve then takes the
  same decisions on both sets: :class:`~wbc.solvers.kkt.FastKKT`'s range-space form on both
  (``Â Âᵀ`` is the same matrix: the dropped columns are zero), and the adaptive damping's
  ``σ_min`` over the same ``m`` singular values of ``J N`` (:mod:`wbc.solvers.damping`;
  on fewer columns it would miss the zero ones of the full problem).

Otherwise the whole problem is solved. So it is where the reduced closed form misses the
bounds or rows and goes to the priority levels (:mod:`wbc.solvers.lexicographic`): each
level there is fixed to within tolerances (active sets, least-squares ranks), so the two
solves could settle on different, equally valid commands (1.5e-8 relative, on a Talos
contact that the bounds keep from being met, in a 300-tick probe). Such a tick costs the
reduced attempt and the full solve. Elsewhere the reduced result differs from the full one
by round-off only (``tests/unit/controller/test_chain_solve.py``: ``q̇`` to 1e-10 and the
same status on Talos sequences). Arms whose EE chain is every joint (planar4, UR5, Panda)
have nothing to drop: the controller builds no reduction for them, and their tick is the
full one, bit for bit.

The controller uses it with ``ControllerConfig.chain_reduction`` (off by default) for the
``kkt`` method it builds itself; the QP methods (warm starts per problem shape) and a solver
given with ``solver=`` (its hooks see the problem as given) solve the whole problem.

Speed: in the Python tick the solve is call overhead, not arithmetic: it costs about the
same on the 9 chain columns as on all 44, and the reduction's checks, slices and padding
cost more than the difference, so it stays off by default (benchmarks/README.md, "The
44-DOF chain reduction"). It is for a solve whose cost grows with the columns.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from wbc.chains import chain_columns
from wbc.robot import Robot
from wbc.solvers import SafetyProblem, SafetyResult, SafetySolver
from wbc.solvers.contact_rows import ContactRows

#: The method a result names when the priority levels answered.
LEXICOGRAPHIC = "lexicographic"


class ChainReduction:
    """Solves a tick's problem on its chain columns where that is exact (module docstring).

    Args:
        robot: the arm (its EE chain, read once).
        held: the held joints (:func:`wbc.joint_rules.held_joints`), exempt from the bound
            rule.
    """

    def __init__(self, robot: Robot, held: np.ndarray) -> None:
        self._n = robot.nv
        self._ee_chain = chain_columns(robot)
        self._free = np.ones(robot.nv, dtype=bool)
        self._free[np.asarray(held, dtype=int)] = False
        # Per set of contacts (their upstream arrays, cached and kept alive by the contact
        # set, so their ids identify them): the columns, the others, and the others that
        # are not held. The arrays are kept here too, so an id can never be reused.
        self._chains: dict[tuple[int, ...], tuple[tuple[np.ndarray, ...], _Chain | None]] = {}
        #: How many solves were reduced and how many declined (for tests and the bench).
        self.reduced = 0
        self.declined = 0

    @staticmethod
    def wanted(robot: Robot, method: str, given_solver: bool) -> bool:
        """Whether a controller should use one: the ``kkt`` method it builds itself, on a
        robot whose EE chain leaves joints out."""
        return method == "kkt" and not given_solver and chain_columns(robot).size < robot.nv

    def solve(self, solver: SafetySolver, problem: SafetyProblem) -> SafetyResult:
        """``solver.solve(problem)``, on the chain columns where that is exact."""
        chain = self._chain(problem.contacts)
        if chain is None or not self._exact(problem, chain):
            self.declined += 1
            return solver.solve(problem)
        result = solver.solve(_restricted(problem, chain.columns, chain.position))
        if result.method == LEXICOGRAPHIC:  # tolerance-based levels: the full problem's own
            self.declined += 1
            return solver.solve(problem)
        self.reduced += 1
        qdot = np.zeros(self._n)
        qdot[chain.columns] = result.qdot
        return replace(result, qdot=qdot)

    def _chain(self, contacts: tuple[ContactRows, ...]) -> _Chain | None:
        """The chain of the EE and these contacts (``None``: it is every joint)."""
        key = tuple(id(c.upstream) for c in contacts)
        found = self._chains.get(key)
        if found is None:
            columns = np.unique(np.concatenate([self._ee_chain, *(c.upstream for c in contacts)]))
            chain = None if columns.size == self._n else _Chain.of(columns, self._free)
            found = self._chains[key] = (tuple(c.upstream for c in contacts), chain)
        return found[1]

    @staticmethod
    def _exact(problem: SafetyProblem, chain: _Chain) -> bool:
        """The rules of the module docstring, on this problem."""
        rows = sum(c.axes.size for c in problem.contacts)
        if chain.columns.size < problem.m + rows:
            return False
        for G in (problem.normal_rows, problem.speed_rows):
            if G is not None and G.shape[0] and G[:, chain.outside].any():
                return False
        free = chain.free_outside
        lower, upper = problem.qdot_lower, problem.qdot_upper
        if lower is not None and not (lower[free] < 0.0).all():
            return False
        return upper is None or bool((upper[free] > 0.0).all())


class _Chain:
    """One chain's columns, the joints outside it, and those of them not held."""

    __slots__ = ("columns", "outside", "free_outside", "position")

    def __init__(self, columns: np.ndarray, outside: np.ndarray, free_outside: np.ndarray) -> None:
        self.columns, self.outside, self.free_outside = columns, outside, free_outside
        #: Joint index → its column in the reduced problem (−1 outside the chain).
        self.position = np.full(columns.size + outside.size, -1, dtype=int)
        self.position[columns] = np.arange(columns.size)

    @classmethod
    def of(cls, columns: np.ndarray, free: np.ndarray) -> _Chain:
        inside = np.zeros(free.size, dtype=bool)
        inside[columns] = True
        return cls(columns, np.flatnonzero(~inside), np.flatnonzero(~inside & free))


def restricted_problem(problem: SafetyProblem, columns: np.ndarray) -> SafetyProblem:
    """``problem`` on ``columns`` only (which must hold every contact's upstream joints)."""
    position = np.full(problem.n, -1, dtype=int)
    position[columns] = np.arange(columns.size)
    return _restricted(problem, columns, position)


def _restricted(problem: SafetyProblem, columns: np.ndarray, position: np.ndarray) -> SafetyProblem:
    """``problem`` on ``columns`` only (the contacts' upstream joints renumbered).

    Built without the constructor's checks: every part is a column slice of a problem that
    passed them (finite, shaped, ordered bounds), so it passes them too.
    """

    def cut(a: np.ndarray | None) -> np.ndarray | None:
        return None if a is None else a[..., columns]

    contacts = tuple(
        ContactRows(c.J_contact[:, columns], position[c.upstream], c.axes, c.v_contact)
        for c in problem.contacts
    )
    S, rhs = problem.contact_matrix()
    reduced = object.__new__(SafetyProblem)
    reduced._assign(
        problem.J[:, columns],
        problem.v_task,
        contacts,
        S[:, columns],
        rhs,
        problem.regularization,
        cut(problem.qdot_lower),
        cut(problem.qdot_upper),
        cut(problem.normal_rows),
        problem.normal_lower,
        cut(problem.speed_rows),
        problem.speed_lower,
    )
    return reduced
