"""Solver rows: the safety-priority solve alone, one :class:`SafetyProblem` per tick.

The problems are built before the timed loops (:func:`wbc.bench.trajectories.safety_problems`)
so that a row times ``solver.solve(problem)`` only. ``paper``, ``kkt``, ``osqp`` and
``proxsuite`` are the solver objects of :func:`wbc.make_solver` kept alive across ticks (set up
once, then update + warm start); ``qpsolvers:<backend>`` makes a fresh ``qpsolvers`` call
each tick, which is what a user of that library pays.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from typing import Any

import numpy as np

from wbc.bench.harness import Variant
from wbc.solvers.problem import SafetyProblem
from wbc.solvers.result import SafetyResult

#: Fresh-call backends compared through ``qpsolvers``.
QPSOLVERS_BACKENDS = ("proxqp", "osqp", "daqp", "quadprog", "clarabel", "piqp")

#: Every method the benchmark times, kept-alive ones first.
METHODS = ("paper", "kkt", "osqp", "proxsuite") + tuple(
    f"qpsolvers:{backend}" for backend in QPSOLVERS_BACKENDS
)

#: Methods whose figures are exact (closed forms); the rest are iterative QP solvers.
CLOSED_FORMS = ("paper", "kkt")


class Recorder:
    """Collects, untimed, the joint velocities and statuses a row produced on each tick."""

    def __init__(self, ticks: int, n: int) -> None:
        self.qdot = np.full((ticks, n), np.nan)
        self.statuses: Counter[str] = Counter()

    def __call__(self, k: int, result: SafetyResult) -> None:
        self.qdot[k] = result.qdot
        self.statuses[result.status] += 1


def available_methods(methods: Sequence[str] = METHODS) -> list[str]:
    """The methods whose backends are installed (a missing ``qpsolvers`` backend is skipped)."""
    import qpsolvers

    installed = set(qpsolvers.available_solvers)
    return [m for m in methods if not m.startswith("qpsolvers:") or m.split(":", 1)[1] in installed]


def solver_variants(
    problems: Sequence[SafetyProblem], methods: Sequence[str]
) -> tuple[list[Variant], dict[str, Recorder]]:
    """One timed row per method, each with its own recorder."""
    from wbc import make_solver

    variants, recorders = [], {}
    n = problems[0].n
    for method in methods:
        solve = make_solver(method).solve
        recorder = Recorder(len(problems), n)

        def tick(k: int, solve=solve) -> SafetyResult:
            return solve(problems[k])

        variants.append(Variant(name=method, tick=tick, observe=recorder))
        recorders[method] = recorder
    return variants, recorders


def status_summary(recorder: Recorder) -> dict[str, Any]:
    """How often each status occurred (``solved``, ``fallback``, …) in the recorded round."""
    return {"statuses": dict(recorder.statuses)}
