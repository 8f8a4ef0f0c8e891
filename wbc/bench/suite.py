"""One benchmark run: every row on every robot, side by side, into one result dictionary.

Per robot, all rows — the solve alone per method, the whole controller tick per method and the
pink peer — run interleaved in one :func:`wbc.bench.harness.run_interleaved` call over the
same trajectory, so they share the machine's state. The result (also the JSON schema)::

    {"machine": {...}, "versions": {...}, "timing": {ticks, chunk, rounds, warmup},
     "robots": {name: {"dof", "m", "contact": {...}, "unique_minimiser",
                       "rows": {"solve": {method: ROW}, "tick": {method: ROW},
                                "peer": {name: ROW}, "parts": {part: ROW}}}}}

    ROW = {"median_us", "p99_us", "rounds": {"medians_us", "min_us", "max_us"}, "ticks",
           "contact_residual", "task_residual", "rel_gap_to_kkt", "rel_gap_to_kkt_median",
           "statuses", "speedup_vs_pink"}
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import asdict
from typing import Any

import numpy as np

from wbc.bench.accuracy import accuracy_summary
from wbc.bench.harness import (
    TimingConfig,
    Variant,
    library_versions,
    machine_info,
    run_interleaved,
    timing_stats,
)
from wbc.bench.peer_pink import PINK_SOLVERS, pink_available, pink_variant
from wbc.bench.solvers import METHODS, Recorder, available_methods, solver_variants
from wbc.bench.trajectories import make_trajectory, minimiser_is_unique, safety_problems
from wbc.errors import InvalidInputError
from wbc.robot_loading import load_robot

#: Robots of the DOF-scaling sweep (4, 6, 7 and 44 joints).
ROBOTS = ("planar4", "ur5", "panda", "talos")

#: Label of the peer rows' job, printed wherever they appear.
PEER_JOB = "a simpler job: unconstrained IK velocity, no contact constraint, no admittance"
PEER_CONTACT_JOB = (
    "like for like with the solve: the same task, ε and contact constraint (hard equality, "
    "pink constraints=[...]); no admittance, no joint bounds"
)


def bench_robot(
    name: str,
    config: TimingConfig,
    methods: Sequence[str] = METHODS,
    solve: bool = True,
    controller: bool = True,
    peer: bool = True,
    progress: Callable[[str], None] | None = None,
    parts: bool = True,
) -> dict[str, Any]:
    """Time and check every row on one robot (see the module docstring for the result)."""
    robot = load_robot(name)
    trajectory = make_trajectory(robot, config.ticks)
    problems = safety_problems(robot, trajectory)
    methods = available_methods(methods)
    if "kkt" not in methods:
        raise InvalidInputError("the benchmark needs the 'kkt' method: it is every row's reference")
    variants: list[Variant] = []
    solve_recorders: dict[str, Recorder] = {}
    if solve:
        solve_variants, solve_recorders = solver_variants(problems, methods)
        variants += solve_variants
    tick_recorders: dict[str, Any] = {}
    if controller:
        from wbc.bench import controller as controller_rows

        tick_variants, tick_recorders = controller_rows.controller_variants(
            robot, trajectory, methods
        )
        variants += tick_variants
    peer_recorders: dict[str, np.ndarray] = {}
    if peer and pink_available():
        for contact in (False, True):
            for solver in PINK_SOLVERS:
                store = np.full((trajectory.ticks, robot.nv), np.nan)
                variant = pink_variant(
                    robot, trajectory, solver, observe=_store_into(store), contact=contact
                )
                variants.append(variant)
                peer_recorders[variant.name] = store
    part_names: list[str] = []
    if parts:
        from wbc.bench.breakdown import part_variants
        from wbc.bench.compiled_parts import compiled_part_variants

        # The compiled core's kernels beside their Python references (none without the core).
        extra = part_variants(robot, trajectory, problems)
        extra += compiled_part_variants(robot, trajectory, problems)
        variants += extra
        part_names = [v.name for v in extra]
    if progress:
        progress(f"{name}: {len(variants)} rows × {config.rounds} rounds × {config.ticks} ticks")
    run_interleaved(variants, config)
    by_name = {v.name: v for v in variants}

    solve_rows: dict[str, Any] = {}
    for method, recorder in solve_recorders.items():
        row = timing_stats(by_name[method].samples_ns)
        row.update(accuracy_summary(problems, recorder.qdot, solve_recorders["kkt"].qdot))
        row["statuses"] = dict(recorder.statuses)
        solve_rows[method] = row

    tick_rows: dict[str, Any] = {}
    if tick_recorders:
        tick_reference = tick_recorders["kkt"].qdot
        for method, recorder in tick_recorders.items():
            row = timing_stats(by_name[recorder.row_name].samples_ns)
            row.update(recorder.accuracy(tick_reference))
            tick_rows[method] = row

    peer_rows: dict[str, Any] = {}
    reference = solve_recorders["kkt"].qdot if "kkt" in solve_recorders else None
    for label, store in peer_recorders.items():
        row = timing_stats(by_name[label].samples_ns)
        if label.startswith("pink+contact:"):
            row.update(accuracy_summary(problems, store, reference))
            row["job"] = PEER_CONTACT_JOB
        else:
            row.update(accuracy_summary(problems, store, None, enforces_contact=False))
            row["job"] = PEER_JOB
        peer_rows[label] = row
    part_rows: dict[str, Any] = {}
    for label in part_names:
        row = timing_stats(by_name[label].samples_ns)
        row.update(contact_residual=None, task_residual=None, rel_gap_to_kkt=None)
        part_rows[label.split(":", 1)[1]] = row
    _add_speedups(solve_rows, tick_rows, peer_rows)

    return {
        "dof": robot.nv,
        "m": robot.m,
        "ee_frame": robot.ee_frame,
        "contact": {
            "link": str(trajectory.contact_link),
            "axes": list(trajectory.contact_axes),
            "upstream_joints": int(problems[0].contacts[0].upstream.size),
        },
        "unique_minimiser": all(minimiser_is_unique(p) for p in problems[:: len(problems) // 10]),
        "rows": {"solve": solve_rows, "tick": tick_rows, "peer": peer_rows, "parts": part_rows},
    }


def _store_into(store: np.ndarray) -> Callable[[int, np.ndarray], None]:
    def observe(k: int, qdot: np.ndarray) -> None:
        store[k] = qdot

    return observe


def _add_speedups(*groups: dict[str, Any]) -> None:
    """``speedup_vs_pink``: the fastest unconstrained pink row's median over this row's median;
    ``speedup_vs_pink_contact``: the same against the fastest like-for-like (contact) row."""
    peer = groups[-1]
    simple = [r["median_us"] for name, r in peer.items() if not name.startswith("pink+contact:")]
    alike = [r["median_us"] for name, r in peer.items() if name.startswith("pink+contact:")]
    for group in groups[:-1]:
        for row in group.values():
            if simple:
                row["speedup_vs_pink"] = min(simple) / row["median_us"]
            if alike:
                row["speedup_vs_pink_contact"] = min(alike) / row["median_us"]


def run_suite(
    robots: Sequence[str] = ROBOTS,
    config: TimingConfig | None = None,
    methods: Sequence[str] = METHODS,
    solve: bool = True,
    controller: bool = True,
    peer: bool = True,
    progress: Callable[[str], None] | None = None,
    parts: bool = True,
) -> dict[str, Any]:
    """Run :func:`bench_robot` on each robot; add machine, versions and the timing method."""
    config = config or TimingConfig()
    machine = machine_info()
    results = {
        name: bench_robot(name, config, methods, solve, controller, peer, progress, parts)
        for name in robots
    }
    machine["load_average_end"] = machine_info()["load_average"]
    return {
        "machine": machine,
        "versions": library_versions(),
        "timing": asdict(config),
        "robots": results,
    }
