"""What the ISO/TS 15066 scenario's runs show: the peaks, later and clamping forces, arrival.

:func:`run_metrics` reads one run's arrays (:func:`wbc.scenarios.iso15066.simulate_run`);
:func:`table` prints ISO's limit beside each run's number.
"""

from __future__ import annotations

import math

import numpy as np

from wbc.scenarios.iso15066_setup import ARRIVAL_TOLERANCE, FOREARM
from wbc.scenarios.result import TableRow

#: After this long past the force peak, a force is a later contact, not the impact (s).
QUASI_STATIC_AFTER = 0.1
#: The quasi-static (clamping) force is the largest force in this last stretch of a run (s).
SETTLED_WINDOW = 0.5


def run_metrics(arrays: dict[str, np.ndarray], goal: np.ndarray, planar: bool) -> dict:
    """Peak force, quasi-static force after it, arrival time, the least task scale."""
    t = arrays["t"]
    peaks = arrays["contact_force_peak"]
    force = np.linalg.norm(arrays["contact_force"], axis=1)
    touching = np.flatnonzero(peaks > 0.0)
    ee = arrays["ee_pos"][:, :2] if planar else arrays["ee_pos"]
    error = np.linalg.norm(ee - goal, axis=1)
    inside = error < ARRIVAL_TOLERANCE
    # Arrival: the first tick from which the EE stays within the tolerance.
    after = np.flatnonzero(~inside)
    arrival = math.nan
    if inside[-1]:
        arrival = float(t[after[-1] + 1]) if after.size else float(t[0])
    out = {
        "peak_force": float(peaks.max()) if touching.size else 0.0,
        "impact_time": float(t[touching[0]]) if touching.size else math.nan,
        "arrival_time": arrival,
        "final_goal_error": float(error[-1]),
        "min_task_scale": float(arrays["pfl_scale"].min()),
        "reaction_over_limit_ticks": int(arrays["pfl_reaction_over"].sum()),
        "solver_fallback_ticks": int(np.sum(arrays.get("solver_fallback", 0))),
    }
    if "solver_method" in arrays:  # which answer each tick commanded
        method = arrays["solver_method"]
        out["kkt_ticks"] = int(np.sum(method == "kkt"))  # a QP's fallback on the rows route
        out["lexicographic_ticks"] = int(np.sum(method == "lexicographic"))
        out["qp_missed_ticks"] = int(np.sum(arrays["qp_missed"]))
    if touching.size:
        k = int(np.argmax(peaks))
        later = t >= t[k] + QUASI_STATIC_AFTER
        out["peak_time"] = float(t[k])
        out["force_after_peak"] = float(force[later].max()) if later.any() else 0.0
    # Quasi-static (clamping) force: what still presses once the motion has settled.
    settled = t >= t[-1] - SETTLED_WINDOW
    out["quasi_static_force"] = float(force[settled].max())
    return out


def _fmt(value: float | None, digits: int = 1) -> str:
    return "—" if value is None or not math.isfinite(value) else f"{value:.{digits}f}"


def table(summary: dict) -> tuple[TableRow, ...]:
    """The printed comparison: ISO's limit beside each run's number."""
    u, lim = summary["runs"]["unlimited"], summary["runs"]["limited"]
    transient, quasi = summary["transient_limit"], summary["quasi_static_limit"]
    rows = summary.get("route") == "rows"
    tag = f"{summary['robot']}, {summary['plant']}"
    if summary.get("method", "kkt") != "kkt":
        tag += f", {summary['method']}"
    slowed = lim["arrival_time"] / u["arrival_time"] if u["arrival_time"] else math.nan
    free = summary.get("free_arrival", {})
    free_u, free_l = free.get("unlimited", math.nan), free.get("limited", math.nan)
    free_ratio = free_l / free_u if free_u else math.nan
    return (
        (
            TableRow(
                f"[{tag}] how the limit is held; where the forearm stands",
                "—",
                "QP inequality rows; each run's hardest hit on its own path"
                if rows
                else "task scaled; the unlimited run's hardest hit (same path)",
            ),
            TableRow(
                f"[{tag}] unlimited: peak force (N)",
                f"≤ {transient:g} (transient)",
                _fmt(u["peak_force"]),
            ),
            TableRow(
                f"[{tag}] limited: peak force (N)",
                f"≤ {transient:g} (transient)",
                _fmt(lim["peak_force"]),
            ),
            TableRow(
                f"[{tag}] unlimited: largest later contact, ≥ {QUASI_STATIC_AFTER:g} s after "
                "the peak (N)",
                f"≤ {transient:g} (transient)",
                _fmt(u.get("force_after_peak")),
            ),
            TableRow(
                f"[{tag}] limited: largest later contact, ≥ {QUASI_STATIC_AFTER:g} s after "
                "the peak (N)",
                f"≤ {transient:g} (transient)",
                _fmt(lim.get("force_after_peak")),
            ),
            TableRow(
                f"[{tag}] unlimited / limited: quasi-static force, last {SETTLED_WINDOW:g} s (N)",
                f"≤ {quasi:g} (quasi-static)",
                f"{_fmt(u['quasi_static_force'])} / {_fmt(lim['quasi_static_force'])}",
            ),
            TableRow(
                f"[{tag}] two-mass prediction of the unlimited peak (N)",
                "—",
                _fmt(summary["rehearsal"]["predicted_peak"]),
            ),
        )
        + (
            (
                TableRow(
                    f"[{tag}] two-mass prediction at the limited run's own forearm "
                    f"(link {lim.get('contact_link')}) (N)",
                    "—",
                    _fmt(lim.get("predicted_peak")),
                ),
            )
            if rows
            else ()
        )
        + (
            TableRow(
                f"[{tag}] free path (no forearm): EE arrival, unlimited / limited (s)",
                "—",
                f"{_fmt(free_u, 3)} / {_fmt(free_l, 3)} ({_fmt(free_ratio, 2)}×)",
            ),
            TableRow(
                f"[{tag}] EE arrival, unlimited / limited (s)",
                "—",
                f"{_fmt(u['arrival_time'], 3)} / {_fmt(lim['arrival_time'], 3)}",
            ),
            TableRow(
                f"[{tag}] task slowed: arrival time ratio, least task "
                + ("share" if rows else "scale"),
                "—",
                f"{_fmt(slowed, 2)}×, {_fmt(lim['min_task_scale'], 3)}",
            ),
            TableRow(
                f"[{tag}] limited: ticks the reaction alone was over a limit (kept)",
                "—",
                f"{lim['reaction_over_limit_ticks']}",
            ),
        )
        + (
            (
                TableRow(
                    f"[{tag}] limited: ticks commanded by the kkt fallback / the lexicographic "
                    "solve (QP infeasible) / the exact active set (QP missed)",
                    "—",
                    f"{lim.get('kkt_ticks', 0)} / {lim.get('lexicographic_ticks', 0)} / "
                    f"{lim.get('qp_missed_ticks', 0)}",
                ),
            )
            if rows
            else (
                TableRow(
                    f"[{tag}] limited: ticks the solver fell back to kkt (limit then held by "
                    "scaling)",
                    "—",
                    f"{lim.get('solver_fallback_ticks', 0)}",
                ),
            )
        )
        + tuple(
            TableRow(
                f"[{tag}] {run}: MuJoCo's contact stiffness at the peak (N/mm)",
                f"{FOREARM.stiffness / 1e3:g} (ISO forearm)",
                _fmt(summary["runs"][run]["contact_stiffness_at_peak"] / 1e3),
            )
            for run in ("unlimited", "limited")
            if "contact_stiffness_at_peak" in summary["runs"][run]
        )
    )
