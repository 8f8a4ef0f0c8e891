"""What the cooperative scenario's runs show: energy and effort, stability, the table.

:func:`energy_and_effort` reads one run's log; :func:`stable` says whether the loop came
back to rest; :func:`switch_matters` where the stability machinery is what keeps the loop
stable; :func:`table` prints the comparison with the paper's words.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

import wbc
from wbc.admittance.stability import critical_damping
from wbc.controller.config import DEFAULT_PERIOD
from wbc.scenarios.cooperative_setup import (
    COMMAND_DELAY,
    DELAYS,
    HAND_DURATION,
    NOMINAL_DAMPING,
    SERVO_GAIN,
    UNSTABLE_ENERGY,
    VIRTUAL_MASS,
    Hand,
)
from wbc.scenarios.result import TableRow


def true_frontier(human_stiffness: float, delay: int) -> float:
    """``C_c`` (N·s/m) of this loop at the true ``k_h`` (virtual mass, servo lag, delay)."""
    return critical_damping(VIRTUAL_MASS, human_stiffness, DEFAULT_PERIOD, 1.0 / SERVO_GAIN, delay)


def energy_and_effort(
    robot: wbc.Robot,
    arrays: dict[str, np.ndarray],
    hand: Hand,
    delay: int = COMMAND_DELAY,
) -> dict:
    """Energy series and its growth, the hand's work, the peak force, damping vs frontier."""
    t = arrays["t"]
    data = robot.model.createData()
    kinetic = np.array(
        [
            pin.computeKineticEnergy(robot.model, data, q, v)
            for q, v in zip(arrays["q"], arrays["qdot"], strict=True)
        ]
    )
    hand_pos = np.array([hand.path(ti)[0] for ti in t])
    hand_vel = np.array([hand.path(ti)[1] for ti in t])
    spring = 0.5 * hand.stiffness * np.sum((hand_pos - arrays["ee_pos"]) ** 2, axis=1)
    energy = kinetic + spring
    force = arrays["ee_force"]
    # The hand's own motion stores at most ½ m_arm v² + spring energy; an unstable loop
    # pumps far more in, then sustains a limit cycle (velocity and torque limits) after the
    # hand has stopped, where a stable one decays to rest.
    final = t >= t[-1] - 0.3
    damping = arrays["damping"]
    frontier = true_frontier(hand.stiffness, delay)
    k_true = hand.stiffness
    return {
        "energy": energy,
        "energy_peak": float(energy.max()),
        "energy_final": float(energy[final].mean()),
        "human_work": float(np.sum(np.sum(force * hand_vel, axis=1)) * (t[1] - t[0])),
        "peak_force": float(np.linalg.norm(force, axis=1).max()),
        "stability_switch_ticks": int(np.sum(arrays["delta"] < 1.0)),
        "true_frontier": frontier,
        # Ticks where some axis's damping is under the frontier at the true k_h, and the
        # smallest margin to the frontier the controller itself computed (its k_h estimate).
        "ticks_below_true_frontier": int(np.sum(np.any(damping < frontier, axis=1))),
        # ... of which those where the frontier the controller used assumed at least the true
        # k_h on that axis: zero unless the switch missed the frontier it was given.
        "ticks_below_true_frontier_assuming_it": int(
            np.sum(np.any((damping < frontier) & (arrays["frontier_stiffness"] >= k_true), axis=1))
        ),
        "min_margin_to_own_frontier": float(np.min(damping - arrays["critical_damping"])),
        # ... and to the stable floor C_s = (1 + margin) C_c the switch holds every axis to.
        "min_margin_to_own_floor": float(np.min(damping - arrays["stability_damping"])),
        "min_damping": float(damping.min()),
        # The damping the hand feels while it guides (t ≤ HAND_DURATION), over both axes.
        "guidance_damping_median": float(np.median(damping[t <= HAND_DURATION])),
        "guidance_damping_max": float(damping[t <= HAND_DURATION].max()),
        "frontier_stiffness_max": float(arrays["frontier_stiffness"].max()),
    }


def stable(run: dict) -> bool:
    return run["energy_final"] < UNSTABLE_ENERGY


def switch_matters(results: dict, conditions: list[tuple[float, int]]) -> list[tuple[float, int]]:
    """Conditions where the scheme is stable and both the nominal damping and ``C_vi`` without
    the switch are not: there, and only there, the stability machinery (Eq. 6 and the tank)
    is what keeps the loop stable."""
    return [
        c
        for c in conditions
        if stable(results["scheme"][c])
        and not stable(results["fixed_nominal"][c])
        and not stable(results["no_switch"][c])
    ]


def table(results: dict, conditions: list[tuple[float, int]], plant: str) -> tuple[TableRow, ...]:
    setup = f"planar4, {plant} plant, M = {VIRTUAL_MASS:g} kg, K_v = {SERVO_GAIN:g}/s, hand spring"

    def verdict(kind: str, c: tuple[float, int]) -> str:
        r = results[kind][c]
        word = "stable" if stable(r) else "UNSTABLE"
        return f"{word} (peak {r['energy_peak']:.3g} J, last 0.3 s {r['energy_final']:.2g} J)"

    rows = []
    for c in conditions:
        k_h, d = c
        scheme = results["scheme"][c]
        where = (
            f"{setup}, k_h = {k_h:g} N/m, delay {d} tick(s), C_c = {scheme['true_frontier']:.1f}"
        )
        rows.append(
            TableRow(
                f"k_h={k_h:g}, d={d}: fixed nominal c_0 = {NOMINAL_DAMPING:g} / C_vi, no switch",
                'admittance control "unstable when facing a stiff environment"',
                f"{verdict('fixed_nominal', c)} / {verdict('no_switch', c)}",
                "",
                where,
            )
        )
        rows.append(
            TableRow(
                f"k_h={k_h:g}, d={d}: scheme (Eq. 6 + energy tank, defaults)",
                '"safe, stable and intuitive"; "prevent energy build-up"',
                f"{verdict('scheme', c)}; switch on {scheme['stability_switch_ticks']} ticks; "
                f"under C_c(true k_h) on {scheme['ticks_below_true_frontier']} ticks; "
                f"damping while guiding: median {scheme['guidance_damping_median']:.0f}, "
                f"max {scheme['guidance_damping_max']:.0f} N·s/m",
                "back to rest (last 0.3 s < "
                f"{UNSTABLE_ENERGY:g} J); damping ≥ its own C_s on every axis",
                where,
            )
        )
    for c in conditions:
        r = results["switch_only"][c]
        if not stable(r) or r["stability_switch_ticks"]:
            rows.append(
                TableRow(
                    f"k_h={c[0]:g}, d={c[1]}: Eq. 6 alone (no energy tank)",
                    "—",
                    f"{verdict('switch_only', c)}; switch on {r['stability_switch_ticks']} ticks",
                    "",
                    f"{setup}, k_h = {c[0]:g} N/m, delay {c[1]} tick(s)",
                )
            )
    matters = switch_matters(results, conditions)
    rows.append(
        TableRow(
            "where Eq. 6 + tank is what keeps the loop stable",
            "—",
            ", ".join(f"k_h={k:g}/d={d}" for k, d in matters) or "nowhere in this grid",
            "not empty",
            setup,
        )
    )
    stiff = conditions[len(conditions) // len(DELAYS) - 1]
    high, scheme = results["fixed_high"][stiff], results["scheme"][stiff]
    rows.append(
        TableRow(
            f"k_h={stiff[0]:g}, d={stiff[1]}: human work (J), high damping vs scheme",
            'low damping: "easily accelerate"; high: "the opposite effect"',
            f"{high['human_work']:.2f} vs {scheme['human_work']:.2f}",
            "",
            setup,
        )
    )
    return tuple(rows)
