"""The QP methods in the one-call tick: why the core declines their ticks, and OSQP's attempt
(the core's QP arrays fed to the controller's own live OSQP).

``method="proxsuite"`` runs ProxSuite's C++ API inside the core; ``method="osqp"`` cannot (OSQP
stays in Python), so its attempt is called back from the tick.

The core (``src/wbc_core/qp_proxsuite.cpp``) poses a QP method's QP as the Python tick does
(``wbc/solvers/qp.py``): ``H = JᵀJ + μI``, ``g = −Jᵀ ṗ_o``, the contact rows ``E q̇ = e``, the
non-penetration row ``G q̇ ≥ h`` and the velocity bounds. For ``method="osqp"`` its attempt is
:func:`osqp_attempt`, called from within the tick: the arrays go into the workspace of the
controller's **own** live OSQP solver for that structure (the one the Python tick uses, so
both backends share its warm starts and its settings), which loads its fixed CSC patterns
(``_LiveOSQP.load_work``) and runs ``update`` + ``solve`` exactly as the Python tick's attempt
does (its chunks within the time budget, its cold retry). The answer goes back to the core,
which checks it, finishes it exactly on its active set and runs the rest of the tick; where it
cannot (a failed attempt, the active-set method, the polish) it declines, and the Python tick
runs, on the same live solver.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

#: Why the core declined a QP method's tick (``TickCode`` 7-9 of ``src/wbc_core/tick.hpp``).
QP_DECLINE_REASONS = {
    7: "QP attempt failed",  # not solved (ProxSuite: in one chunk), or its checks: the fallback
    8: "QP active-set method",  # the active set's minimiser is not the KKT point
    9: "QP contact rank",  # the contact rows are not clearly of full row rank
}

#: What a failed attempt returns (an error inside OSQP's Python API included).
_FAILED: tuple[np.ndarray, bool, int] = (np.zeros(0), False, 0)

Attempt = Callable[..., tuple[np.ndarray, bool, int]]


def qp_setup(core_tick: Any, controller: Any) -> tuple[str, bool]:
    """The method's name and whether its QP runs without a contact (a QP method with bounds);
    for ``osqp``, the tick's attempt set to :func:`osqp_attempt`."""
    method = controller.config.method
    if method == "osqp":
        core_tick.set_qp_attempt(osqp_attempt(controller.solver))
    return method, method != "kkt" and bool(controller.config.joint_limits)


def osqp_attempt(solver: Any) -> Attempt:
    """The attempt ``(H, g, E, e, G, h, bounded, lower, upper) -> (q̇, solved, iterations)``
    of ``solver`` (an :class:`~wbc.solvers.osqp_solver.OSQPSolver`) on the core's arrays."""

    def attempt(
        H: np.ndarray,
        g: np.ndarray,
        E: np.ndarray,
        e: np.ndarray,
        G: np.ndarray,
        h: np.ndarray,
        bounded: bool,
        lower: np.ndarray,
        upper: np.ndarray,
    ) -> tuple[np.ndarray, bool, int]:
        try:
            structure = (H.shape[0], E.shape[0], bool(bounded), G.shape[0])
            live = solver._live.get(structure)
            if live is None:  # LiveQPSolver._solve's cache, so the Python tick finds it too
                live = solver._live[structure] = solver._new_live(structure)
            work = live.work
            work.H[...] = H
            work.g[...] = g
            work.A[...] = E
            work.b[...] = e
            work.G[...] = G
            work.h[...] = h
            if bounded:
                work.lower[...] = lower
                work.upper[...] = upper
            live.load_work()
            result = live.run()
        except Exception:  # noqa: BLE001 - as SafetySolver._attempt: a failed attempt
            return _FAILED
        return result.qdot, bool(result.converged), int(result.iterations or 0)

    return attempt
