"""What a collision run's log shows: the impact peak, the release, a re-strike.

:func:`run_metrics` reads a run log of :mod:`wbc.scenarios.collision` (its ``t``,
``contact_force``, ``contact_force_peak``, ``tau_saturated``, ``q``, ``qdot``): the peak of
the impact (the paper's Fig. 6 number), when the first contact ended, and whether the arm
struck again after it.
"""

from __future__ import annotations

import math

import numpy as np

from wbc.controller.config import DEFAULT_PERIOD, ContactReleaseConfig
from wbc.robot import Robot
from wbc.scenarios.collision_arm import PAIN_THRESHOLD, arm_of

#: Force level under which a contact counts as ended (N): the controller's default release
#: threshold. The runs use the controller's default release rule (docs/safety_model.md): the
#: forearm stays in the task's path after the release, and the contact memory, not a long
#: hold, keeps the arm from striking it again.
RELEASE_FORCE = ContactReleaseConfig().force_threshold
#: A contact has ended once its force stayed at or under :data:`RELEASE_FORCE` this long
#: (s): the controller's default release hold.
RELEASE_QUIET = ContactReleaseConfig().hold_time
#: The impact peak (the paper's Fig. 6 number) is the largest force this long after the
#: first touch (s); it comes 30–60 ms after it.
IMPACT_WINDOW = 0.12
#: A later contact is a *re-strike* if its force exceeds the smaller of this (N) ...
RESTRIKE_LIMIT = 50.0
#: ... and the larger of the first peak and this floor (N).
RESTRIKE_FLOOR = 10.0


def run_metrics(arrays: dict[str, np.ndarray], robot: Robot | None = None) -> dict[str, float]:
    """Impact peak, impact time/speed, force 0.5 s after impact, time back under 1 N, re-strike.

    ``peak_force`` is the impact peak (within :data:`IMPACT_WINDOW` of the first touch),
    ``max_force`` the largest force of the whole run.

    The first contact ends where the force is back at or under :data:`RELEASE_FORCE` and
    stays there for :data:`RELEASE_QUIET` (the controller's release hold: a shorter dip is
    the same touch, e.g. MuJoCo's contact flickering at onset, and the controller keeps the
    contact through it); ``restrike_force`` is the largest force after that (0 if
    none), and ``restrike`` says whether it exceeds ``min(RESTRIKE_LIMIT, max(first peak,
    RESTRIKE_FLOOR))``. ``first_peak_force`` is the first contact's peak.

    Saturation is counted three ways: ``servo_saturated_ticks`` (the whole run),
    ``impact_saturated_ticks`` (the impact window) and ``peak_saturated_ticks`` (from the
    start to the peak's tick). The peak depends only on what came before it, so a joint
    that reaches its torque limit only after the peak (e.g. when a contact zone cuts the
    task once the touch went quiet, docs/collision.md) did not shape it.
    """
    t = arrays["t"]
    force = np.linalg.norm(arrays["contact_force"], axis=1)
    peak_series = arrays["contact_force_peak"]
    touching = np.flatnonzero(peak_series > 0.0)
    if touching.size == 0:
        return {"peak_force": 0.0, "impact_time": math.nan}
    first = int(touching[0])
    impact_time = float(t[first])
    window = np.flatnonzero(t <= impact_time + IMPACT_WINDOW)
    peak_index = first + int(np.argmax(peak_series[first : window[-1] + 1]))
    later = t >= impact_time + 0.5
    remaining = float(force[later][0]) if later.any() else math.nan
    loud = np.flatnonzero(peak_series > RELEASE_FORCE)
    start = int(loud[0]) if loud.size else first
    end = _first_quiet_stretch(peak_series, start, _ticks(t, RELEASE_QUIET))
    first_peak = float(np.max(peak_series[start:end]))
    restrike = float(np.max(peak_series[end:])) if end < len(t) else 0.0
    restrike_limit = min(RESTRIKE_LIMIT, max(first_peak, RESTRIKE_FLOOR))
    released = end < len(t)
    out = {
        "peak_force": float(peak_series[peak_index]),
        "max_force": float(np.max(peak_series)),
        "peak_time": float(t[peak_index]),
        "impact_time": impact_time,
        "force_at_0_5s": remaining,
        "mean_force_last_0_2s": float(np.mean(force[t >= t[-1] - 0.2])),
        "time_to_release": float(t[end] - t[peak_index]) if released else math.nan,
        "released": bool(released),
        "time_above_pain": float(np.sum(peak_series > PAIN_THRESHOLD) * (t[1] - t[0])),
        "servo_saturated_ticks": int(np.sum(arrays["tau_saturated"].any(axis=1))),
        # A joint at its torque limit during the impact window.
        "impact_saturated_ticks": int(
            np.sum(arrays["tau_saturated"][first : window[-1] + 1].any(axis=1))
        ),
        # ... and up to the peak (its tick included): only these can have shaped the peak, so
        # a run without them reached its peak with the servo following the command.
        "peak_saturated_ticks": int(np.sum(arrays["tau_saturated"][: peak_index + 1].any(axis=1))),
        "first_peak_force": first_peak,
        "first_contact_end": float(t[end]) if end < len(t) else math.nan,
        "restrike_force": restrike,
        "restrike_limit": restrike_limit,
        "restrike": bool(end < len(t) and restrike > restrike_limit),
        "logged_after_impact": float(t[-1] - impact_time),
    }
    if robot is not None:
        # Speed of the link-2 tip at the tick before first contact.
        k = max(first - 1, 0)
        J, _ = robot.contact_jacobian(arm_of(robot).contact_link, q=arrays["q"][k])
        out["impact_speed"] = float(np.linalg.norm(J @ arrays["qdot"][k]))
    return out


def _ticks(t: np.ndarray, duration: float) -> int:
    """Number of log samples spanning ``duration`` (at least 1)."""
    step = float(t[1] - t[0]) if t.size > 1 else DEFAULT_PERIOD
    return max(1, int(round(duration / step)))


def _first_quiet_stretch(series: np.ndarray, start: int, length: int) -> int:
    """First index ≥ ``start`` opening ``length`` samples at or under :data:`RELEASE_FORCE`.

    A quiet stretch cut short by the end of the log counts too (the contact had ended as far
    as the log shows); ``len(series)`` when the force never drops.
    """
    quiet = series <= RELEASE_FORCE
    run = 0
    for k in range(start, series.size):
        run = run + 1 if quiet[k] else 0
        if run == length or (run and k == series.size - 1):
            return k - run + 1
    return series.size
