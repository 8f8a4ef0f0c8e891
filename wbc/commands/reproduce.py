"""``wbc reproduce SCENARIO``: rerun one of the paper's experiments (or ``all``) in simulation.

Writes to ``OUT/SCENARIO/``: one ``.npz`` log per run, PNG plots of what the paper plots and
``summary.json``; prints the paper's figures beside ours.
"""

from __future__ import annotations

import argparse
import platform
import time
from pathlib import Path


def register(subparsers: argparse._SubParsersAction) -> None:
    from wbc.scenarios import SCENARIOS
    from wbc.simulation.interface import PLANTS

    parser = subparsers.add_parser(
        "reproduce",
        help="rerun the paper's experiments in simulation (logs, plots, summary)",
        description=__doc__,
    )
    parser.add_argument("scenario", choices=[*SCENARIOS, "all"], help="which experiment")
    parser.add_argument("--robot", default="planar4", help="robot name (default planar4)")
    parser.add_argument("--out", default="results", help="output folder (default results)")
    parser.add_argument("--method", default="kkt",
                        help="safety-priority solve: kkt, paper, osqp, proxsuite, "
                             "qpsolvers:<backend> (default kkt)")
    parser.add_argument("--plant", default="pinocchio", choices=list(PLANTS),
                        help="simulator: pinocchio (ours) or mujoco (default pinocchio)")
    parser.add_argument("--sensing", default="ideal", choices=["ideal", "observer"],
                        help="contact sensing: ideal force sensor, or the momentum observer "
                             "on the joint torques (collision only; default ideal)")
    parser.add_argument("--quick", action="store_true", help="shorter runs and coarser grids")
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")
    parser.add_argument("--view", action="store_true",
                        help="afterwards, replay the last run in a Meshcat viewer (Ctrl-C ends)")
    parser.set_defaults(func=run)


def format_table(name: str, rows, elapsed: float) -> str:
    """The paper-vs-ours table as aligned plain text (markdown-compatible)."""
    head = ("quantity", "paper", "wbc (simulation)")
    cells = [head] + [(r.quantity, r.paper, r.ours) for r in rows]
    widths = [max(len(c[i]) for c in cells) for i in range(3)]
    lines = [f"## {name}  ({elapsed:.1f} s on {platform.machine()} {platform.system()})"]
    for i, c in enumerate(cells):
        lines.append("| " + " | ".join(x.ljust(w) for x, w in zip(c, widths, strict=True)) + " |")
        if i == 0:
            lines.append("|" + "|".join("-" * (w + 2) for w in widths) + "|")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from wbc.scenarios import SCENARIOS, get_scenario

    names = list(SCENARIOS) if args.scenario == "all" else [args.scenario]
    out = Path(args.out)
    for name in names:
        reproduce = get_scenario(name)
        start = time.perf_counter()
        extra = {}
        if getattr(args, "sensing", "ideal") != "ideal":
            if name != "collision":
                if args.scenario == "all":
                    continue
                raise SystemExit(f"--sensing {args.sensing} is available for collision only")
            extra["sensing"] = args.sensing
        result = reproduce(out / name, robot_name=args.robot, method=args.method,
                           quick=args.quick, progress=not args.no_progress,
                           plant=args.plant, **extra)
        print(format_table(name, result.table, time.perf_counter() - start))
        print(f"wrote {len(result.files)} files to {out / name}\n")
    if args.view:
        from wbc.viz import view_run

        return view_run(out / names[-1])
    return 0
