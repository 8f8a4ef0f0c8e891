"""What the collision scenario prints: who claims what, and how sensitive the peaks are.

Every row says which robot, plant and forearm produced it (``[planar4, pinocchio, iso]``;
the fitted forearm's rows say "fitted to the paper's 67.78 N"). The ``paper`` column holds
only the paper's own numbers and words (Section 6.3); the ``project target`` column holds
the bounds we set ourselves (the 50 N pain threshold reading, the re-strike limit). Runs in
which a joint reached its torque limit during the impact are flagged: there the peak is the
servo's, not the admittance's.

:func:`sensitivity` re-runs the impact (the first
:data:`~wbc.scenarios.collision_metrics.IMPACT_WINDOW` only) for a few tissue and hold
stiffnesses around the chosen forearm.
"""

from __future__ import annotations

import math
from typing import Any

from wbc.robot import Robot
from wbc.scenarios.forearm import Forearm
from wbc.scenarios.result import TableRow

#: Tissue stiffness factors and hold stiffnesses (N/m) of the sensitivity runs.
STIFFNESS_FACTORS = (0.25, 0.5, 1.0, 2.0)
HOLD_STIFFNESSES = (0.0, 500.0, 2000.0)
#: Runs of the sensitivity study: (name, react, M_c, C_c).
SENSITIVITY_RUNS = (("no_reaction", False, 1.0, 100.0), ("reaction_1", True, 2.0, 50.0))

#: What the paper says (Section 6.3), word for word where it gives no number.
PAPER_NO_REACTION = "67.78 (above the pain threshold)"
PAPER_REMAINING = "a remaining force (clamping)"
PAPER_REACTION = "considerably lower than the pain threshold"
PAPER_RELEASE = "quickly decreases to return to zero"


def prefix(robot: Robot, plant: str, forearm: Forearm) -> str:
    """``[robot, plant, forearm]``: who produced a row."""
    name = f"{forearm.name}: {forearm.label}" if forearm.fitted else forearm.name
    return f"[{robot.name}, {plant}, {name}] "


def _fmt(value: float | None, digits: int = 1) -> str:
    return "—" if value is None or not math.isfinite(value) else f"{value:.{digits}f}"


def _saturation(r: dict[str, Any]) -> str:
    """The impact's saturation flag: ticks in the window, and how many came by the peak
    (only those can have shaped it, :func:`~wbc.scenarios.collision_metrics.run_metrics`)."""
    ticks = int(r.get("impact_saturated_ticks", 0))
    if not ticks:
        return ""
    before = int(r.get("peak_saturated_ticks", ticks))
    return f" (servo saturated {ticks} ticks, {before} by the peak)"


def table(
    metrics: dict[str, dict[str, Any]],
    robot: Robot,
    setup: Any,
    forearm: Forearm,
    plant: str,
    release_rule: str,
    sensitivity: dict[str, Any] | None = None,
) -> list[TableRow]:
    """The printed rows of one collision reproduction (module docstring)."""
    from wbc.scenarios import collision

    p = prefix(robot, plant, forearm)
    nr = metrics["no_reaction"]
    pain = collision.PAIN_THRESHOLD
    link = collision.arm_of(robot).contact_link
    bound = collision.ideal_peak(setup, forearm)
    rows = [
        TableRow(
            f"{p}impact speed of the link-{link} tip (m/s)",
            f"{collision.IMPACT_SPEED}" if robot.name == "planar4" else "—",
            _fmt(nr.get("impact_speed"), 3),
        ),
        TableRow(
            f"{p}arm's effective mass at the impact, along the tip's velocity (kg)",
            "—",
            _fmt(setup.effective_mass, 3),
        ),
        TableRow(
            f"{p}1-D ideal bound v·√(kμ), no controller (N)",
            "—",
            _fmt(bound) if math.isfinite(bound) else "— (non-linear surface)",
        ),
        TableRow(
            f"{p}no reaction: peak force (N)",
            PAPER_NO_REACTION,
            _fmt(nr["peak_force"], 2) + _saturation(nr),
        ),
        TableRow(
            f"{p}no reaction: force 0.5 s after impact (N)",
            PAPER_REMAINING,
            _fmt(nr["force_at_0_5s"]),
        ),
        TableRow(
            f"{p}logged after the impact (s), release rule {release_rule}",
            "—",
            _fmt(nr["logged_after_impact"], 2),
            "≥ 2",
        ),
    ]
    for i, (m_c, c_c) in enumerate(collision.REACTION_SETS, start=1):
        r = metrics[f"reaction_{i}"]
        rows += [
            TableRow(
                f"{p}reaction {i} (M_c={m_c:g}, C_c={c_c:g}): peak force (N)",
                PAPER_REACTION,
                _fmt(r["peak_force"]) + _saturation(r),
                f"< {pain:.0f} and < no reaction",
            ),
            TableRow(
                f"{p}reaction {i}: back under {collision.RELEASE_FORCE:g} N after the peak (s)",
                PAPER_RELEASE,
                _fmt(r["time_to_release"], 3),
            ),
            TableRow(
                f"{p}reaction {i}: largest later force / re-strike limit (N)",
                "—",
                restrike(r),
                "≤ min(50, max(first peak, 10))",
            ),
        ]
    for i in range(1, len(collision.REACTION_SETS) + 1):
        r = metrics.get(f"reaction_{i}_clip")
        if r is None:
            continue
        rows += [
            TableRow(
                f"{p}reaction {i}, onset clipped: peak force (N)",
                "—",
                _fmt(r["peak_force"]) + _saturation(r),
            ),
            TableRow(
                f"{p}reaction {i}, onset clipped: largest later force / limit (N)",
                "—",
                restrike(r),
                "≤ min(50, max(first peak, 10))",
            ),
        ]
    rows.append(
        TableRow(
            f"{p}ticks with a joint at its torque limit, by the peak / impact window / whole run",
            "—",
            ", ".join(
                f"{name} {m.get('peak_saturated_ticks', 0)}/{m.get('impact_saturated_ticks', 0)}"
                f"/{m['servo_saturated_ticks']}"
                for name, m in metrics.items()
            ),
        )
    )
    if sensitivity is not None:
        rows += sensitivity_rows(sensitivity, p)
    return rows


def restrike(r: dict[str, Any]) -> str:
    """``later / limit`` and whether it struck again."""
    verdict = "re-strike" if r["restrike"] else "ok"
    return f"{_fmt(r['restrike_force'])} / {_fmt(r['restrike_limit'])} ({verdict})"


def sensitivity(
    robot: Robot, setup: Any, forearm: Forearm, method: str, plant: str
) -> dict[str, Any]:
    """Impact peaks (N) of :data:`SENSITIVITY_RUNS` against tissue and hold stiffness.

    ``stiffness``: the forearm's own surface stiffness times :data:`STIFFNESS_FACTORS`, at
    its own hold; ``hold``: :data:`HOLD_STIFFNESSES` at its own surface. Each run lasts the
    impact window only (the peak is in it).
    """
    from wbc.scenarios import collision

    def peaks(variant: Forearm) -> dict[str, float]:
        out = {}
        for name, react, m_c, c_c in SENSITIVITY_RUNS:
            log = collision.simulate_run(
                robot,
                setup,
                name,
                react,
                m_c,
                c_c,
                method=method,
                after_impact=collision.IMPACT_WINDOW,
                plant_kind=plant,
                forearm=variant,
            )
            out[name] = collision.run_metrics(log.arrays())["peak_force"]
        return out

    k0 = forearm.surface.stiffness
    stiffness = [k0 * f for f in STIFFNESS_FACTORS]
    by_k = [peaks(forearm.varied(stiffness=k)) for k in stiffness]
    by_hold = [peaks(forearm.varied(hold_stiffness=h)) for h in HOLD_STIFFNESSES]
    names = [name for name, *_ in SENSITIVITY_RUNS]
    return {
        "stiffness": stiffness,
        "stiffness_unit": "N/m" if forearm.surface.exponent == 1.0 else "N/m^1.5",
        "hold_stiffness": list(HOLD_STIFFNESSES),
        "own_stiffness": k0,
        "own_hold": forearm.hold_stiffness,
        "peak_by_stiffness": {n: [p[n] for p in by_k] for n in names},
        "peak_by_hold": {n: [p[n] for p in by_hold] for n in names},
    }


def sensitivity_rows(s: dict[str, Any], p: str) -> list[TableRow]:
    """One row per swept quantity: the peaks at each value."""
    k_unit = s["stiffness_unit"]
    scale = 1e-3 if k_unit == "N/m" else 1.0
    k_label = "N/mm" if k_unit == "N/m" else k_unit
    rows = []
    for name in s["peak_by_stiffness"]:
        pairs = ", ".join(
            f"{k * scale:g}: {f:.1f}"
            for k, f in zip(s["stiffness"], s["peak_by_stiffness"][name], strict=True)
        )
        rows.append(TableRow(f"{p}{name} peak (N) by tissue stiffness ({k_label})", "—", pairs))
    for name in s["peak_by_hold"]:
        pairs = ", ".join(
            f"{h:g}: {f:.1f}"
            for h, f in zip(s["hold_stiffness"], s["peak_by_hold"][name], strict=True)
        )
        rows.append(TableRow(f"{p}{name} peak (N) by hold stiffness (N/m)", "—", pairs))
    return rows
