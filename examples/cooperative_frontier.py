"""Damping against the stability frontier at the hand's *true* stiffness (docs/cooperative.md §3).

The cooperative scenario's hand (a spring ``k_h`` pulling the EE along a minimum-jerk path)
for ``k_h`` in {2e3, 5e3, 2e4, 5e4, 1e5} N/m and 1 or 2 ticks of command delay. Per run it
prints the ticks on which an axis's damping is under ``C_c(true k_h)`` (per axis), the
smallest margin to it, the damping while guiding, the hand's work, its peak force and
whether the loop came back to rest, for

* the baselines: fixed 5, 30 (the nominal ``c_0``) and 300 N·s/m, ``C_vi`` without Eq. 6;
* the default scheme (Eq. 6 on the least-squares estimate, held stiffness, tank);
* the scheme with the stiffness belief (``stiffness_confidence`` β = 3, a one-sided 3σ
  bound; ``stiffness_noise`` σ_f = 0.5 N) and its ceiling at 1e4 N/m (a plausible human
  arm), 1e5 N/m (the grid's stiffest hand) or ``human_stiffness_max`` (1e6 N/m).

With ``--frontier-check`` it prints instead a fixed damping of 0.9 and 1.1 × ``C_c(true k_h)``
per run: does the simulated loop's frontier sit where :func:`critical_damping` puts it?

    python examples/cooperative_frontier.py [--plant mujoco] [--quick] [--frontier-check]
"""

from __future__ import annotations

import argparse

import numpy as np

import wbc
from wbc.scenarios import cooperative

STIFFNESSES = (2000.0, 5000.0, 20000.0, 50000.0, 100000.0)
BELIEF = {"stiffness_confidence": 3.0}
VARIANTS: dict[str, tuple[str, dict | None]] = {
    "fixed 5": ("fixed_low", None),
    "fixed 30": ("fixed_nominal", None),
    "fixed 300": ("fixed_high", None),
    "C_vi, no switch": ("no_switch", None),
    "scheme (default)": ("scheme", None),
    "belief, ceiling 1e4": ("scheme", BELIEF | {"stiffness_bound_max": 1e4}),
    "belief, ceiling 1e5": ("scheme", BELIEF | {"stiffness_bound_max": 1e5}),
    "belief, ceiling 1e6": ("scheme", BELIEF),
}


def run(robot: wbc.Robot, kind: str, overrides: dict | None, k_h: float, delay: int, plant: str):
    log, hand = cooperative.simulate(
        robot, kind, k_h, delay=delay, plant_kind=plant, cooperative_overrides=overrides
    )
    arrays = log.arrays()
    r = cooperative.energy_and_effort(robot, arrays, hand, delay)
    under = np.sum(arrays["damping"] < r["true_frontier"], axis=0)
    return r | {
        "under_axes": "/".join(str(int(n)) for n in under),
        "margin": float(np.min(arrays["damping"] - r["true_frontier"])),
    }


def frontier_check(robot: wbc.Robot, stiffnesses: tuple[float, ...], plant: str) -> None:
    """A fixed damping just under and just over ``C_c(true k_h)``, no switch."""
    print("| k_h (N/m), delay | C_c(true) | c / C_c | last 0.3 s (J) | peak (J) | hand work (J) |")
    print("|---|---|---|---|---|---|")
    for delay in (1, 2):
        for k_h in stiffnesses:
            critical = cooperative.true_frontier(k_h, delay)
            for factor in (0.9, 1.1):
                c = factor * critical
                fixed = {"nominal_damping": c, "min_damping": c, "max_damping": c}
                r = run(robot, "fixed_low", fixed, k_h, delay, plant)  # 5 N·s/m → c
                rest = "" if cooperative.stable(r) else " UNSTABLE"
                print(
                    f"| {k_h:g}, {delay} | {critical:.1f} | {factor:g} | "
                    f"{r['energy_final']:.3g}{rest} | {r['energy_peak']:.3g} | "
                    f"{r['human_work']:.2f} |",
                    flush=True,
                )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plant", default="pinocchio", choices=("pinocchio", "mujoco"))
    parser.add_argument("--quick", action="store_true", help="5e3 and 1e5 N/m only")
    parser.add_argument("--frontier-check", action="store_true", help="fixed 0.9/1.1 C_c")
    args = parser.parse_args()
    robot = wbc.load_robot("planar4")
    stiffnesses = (5000.0, 100000.0) if args.quick else STIFFNESSES
    if args.frontier_check:
        frontier_check(robot, stiffnesses, args.plant)
        return
    print(
        "| controller | k_h (N/m), delay | C_c(true) | ticks under C_c(true), axis 0/1 "
        "(of 2500) | min margin | guiding damping median / max | hand work (J) | "
        "peak force (N) | energy peak / last 0.3 s (J) |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for delay in (1, 2):
        for k_h in stiffnesses:
            for name, (kind, overrides) in VARIANTS.items():
                r = run(robot, kind, overrides, k_h, delay, args.plant)
                rest = "" if cooperative.stable(r) else " UNSTABLE"
                print(
                    f"| {name} | {k_h:g}, {delay} | {r['true_frontier']:.1f} | "
                    f"{r['ticks_below_true_frontier']} ({r['under_axes']}) | {r['margin']:.1f} | "
                    f"{r['guidance_damping_median']:.0f} / {r['guidance_damping_max']:.0f} | "
                    f"{r['human_work']:.2f} | {r['peak_force']:.1f} | "
                    f"{r['energy_peak']:.3g} / {r['energy_final']:.2g}{rest} |",
                    flush=True,
                )


if __name__ == "__main__":
    main()
