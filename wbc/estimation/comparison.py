"""Observer sensing against ideal sensing: what the logs of the two runs say.

Given the log of a run whose controller was fed by the observer (``estimated_force``,
``estimated_link``, ``detected``, the true ``contact_force`` / ``contact_link`` /
``contact_point``) and, optionally, the same run with the ideal force sensor:

* **detection delay**: first ``detected`` tick at or after the first true contact, minus that
  contact's time;
* **false detections**: rising edges of ``detected`` at a tick without any true contact;
* **right link**: the share of ticks with a true contact and a detection where the estimated
  link is the touched one;
* **point error** and **force error**: ``‖x̂ − x‖`` and ``‖F̂ − F‖`` over those ticks (median)
  and at the tick of the peak force;
* the same three over the **strike** alone (suffix ``_strike``): the ticks within
  :data:`STRIKE_WINDOW` of the first true contact. A reacting arm may rest against the person
  at a few newtons for seconds after the strike (the collision scenario's forearm yields to
  a sustained push); that light contact is isolated and located far worse than the strike
  and, being longer, sets the whole-run medians;
* **peaks and re-strikes**: the peak force of each run, and how many separate contact
  episodes followed the first one (a gap of at least :data:`RESTRIKE_GAP` without force)
  with the largest force among them.
"""

from __future__ import annotations

import math

import numpy as np

from wbc.defaults import DEFAULT_PERIOD

#: Contact episodes closer than this (s) count as one.
RESTRIKE_GAP = 0.01
#: The strike: the ticks this long after the first true contact (s), as the collision
#: scenario's impact window (its peak comes 30–60 ms after the touch).
STRIKE_WINDOW = 0.12


def contact_episodes(t: np.ndarray, peak: np.ndarray) -> list[tuple[int, int]]:
    """``(first, last)`` tick indices of each contact episode (force > 0)."""
    touching = np.flatnonzero(peak > 0.0)
    if touching.size == 0:
        return []
    dt = float(t[1] - t[0]) if len(t) > 1 else DEFAULT_PERIOD
    gap = max(1, int(round(RESTRIKE_GAP / dt)))
    episodes = [[int(touching[0]), int(touching[0])]]
    for k in touching[1:]:
        if k - episodes[-1][1] > gap:
            episodes.append([int(k), int(k)])
        else:
            episodes[-1][1] = int(k)
    return [(a, b) for a, b in episodes]


def strike_metrics(arrays: dict[str, np.ndarray]) -> dict[str, float]:
    """Peak force, number of re-strikes and the largest re-strike force of one run."""
    t, peak = arrays["t"], arrays["contact_force_peak"]
    episodes = contact_episodes(t, peak)
    restrikes = episodes[1:]
    return {
        "peak_force": float(peak.max()) if len(peak) else 0.0,
        "restrikes": len(restrikes),
        "restrike_peak": max((float(peak[a : b + 1].max()) for a, b in restrikes), default=0.0),
    }


def _right_link(arrays: dict[str, np.ndarray], both: np.ndarray, tolerance: float) -> np.ndarray:
    """Estimated link = true link, or a neighbour with the point at their shared joint.

    Consecutive capsules share the sphere around the joint between them: a touch there
    belongs to either link, and the plant reports whichever is deeper.
    """
    est, true = arrays["estimated_link"][both], arrays["contact_link"][both]
    near = (
        np.linalg.norm(arrays["estimated_point"][both] - arrays["contact_point"][both], axis=1)
        < tolerance
    )
    return (est == true) | ((np.abs(est - true) == 1) & near)


def _isolation(arrays: dict[str, np.ndarray], ticks: np.ndarray, tolerance: float) -> dict:
    """Right-link share and median point and force errors over ``ticks`` (nan if none)."""
    if not ticks.any():
        return dict.fromkeys(
            ("right_link_share", "point_error_median", "force_error_median"), math.nan
        )
    point_err = np.linalg.norm(
        arrays["estimated_point"][ticks] - arrays["contact_point"][ticks], axis=1
    )
    force_err = np.linalg.norm(
        arrays["estimated_force"][ticks] - arrays["contact_force"][ticks], axis=1
    )
    return {
        "right_link_share": float(np.mean(_right_link(arrays, ticks, tolerance))),
        "point_error_median": (
            float(np.nanmedian(point_err)) if np.isfinite(point_err).any() else math.nan
        ),
        "force_error_median": float(np.median(force_err)),
    }


def observer_metrics(arrays: dict[str, np.ndarray], tolerance: float = 0.05) -> dict[str, float]:
    """Detection, isolation and identification quality of one observer-sensed run.

    ``tolerance`` (m): how close the estimated point must be to the true one for a touch on
    the sphere shared by two neighbouring links to count for either.
    """
    t = arrays["t"]
    peak = arrays["contact_force_peak"]
    detected = arrays["detected"].astype(bool)
    touching = peak > 0.0
    rising = np.flatnonzero(detected & ~np.concatenate(([False], detected[:-1])))
    false = [int(k) for k in rising if not touching[k]]
    out: dict[str, float] = {"false_detections": len(false)}
    onset = np.flatnonzero(touching)
    if onset.size == 0:
        out["detection_delay"] = math.nan
        return out
    first = int(onset[0])
    after = np.flatnonzero(detected[first:])
    out["detection_delay"] = float(t[first + after[0]] - t[first]) if after.size else math.nan
    # A force felt within the tick but gone at its end has no reported point: skip those.
    both = touching & detected & np.all(np.isfinite(arrays["contact_point"]), axis=1)
    out["ticks_in_contact"] = int(touching.sum())
    out["ticks_detected_in_contact"] = int(both.sum())
    strike = both & (t <= t[first] + STRIKE_WINDOW + 1e-9)
    out["ticks_detected_in_strike"] = int(strike.sum())
    if both.any():
        out |= _isolation(arrays, both, tolerance)
        out |= {f"{k}_strike": v for k, v in _isolation(arrays, strike, tolerance).items()}
        k = int(np.argmax(np.where(both, peak, -1.0)))
        out["point_error_at_peak"] = float(
            np.linalg.norm(arrays["estimated_point"][k] - arrays["contact_point"][k])
        )
        out["force_error_at_peak"] = float(
            np.linalg.norm(arrays["estimated_force"][k] - arrays["contact_force"][k])
        )
        out["force_at_peak"] = float(np.linalg.norm(arrays["contact_force"][k]))
    return out


def compare_sensing(
    ideal: dict[str, np.ndarray], observer: dict[str, np.ndarray]
) -> dict[str, float]:
    """Everything above for one run under both sensings; ``peak_ratio`` = observer / ideal."""
    a, b = strike_metrics(ideal), strike_metrics(observer)
    out = observer_metrics(observer)
    out |= {f"ideal_{k}": v for k, v in a.items()}
    out |= {f"observer_{k}": v for k, v in b.items()}
    out["peak_ratio"] = b["peak_force"] / a["peak_force"] if a["peak_force"] > 0 else math.nan
    return out
