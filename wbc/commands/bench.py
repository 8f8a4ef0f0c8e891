"""``wbc bench``: time the solvers and the whole control tick, side by side with pink.

Prints the markdown report (machine, versions, tables) and optionally writes the JSON, the
markdown and the µs-per-tick-vs-DOF plot. ``--quick`` runs a short schedule (for CI and the
smoke test); the full run takes minutes and wants a quiet machine.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace


def register(subparsers: argparse._SubParsersAction) -> None:
    from wbc.bench.solvers import METHODS
    from wbc.bench.suite import ROBOTS

    parser = subparsers.add_parser(
        "bench",
        help="benchmark the solvers and the controller tick (and pink as a peer)",
        description=__doc__,
    )
    parser.add_argument("--quick", action="store_true", help="short schedule (seconds)")
    parser.add_argument("--robots", nargs="+", default=list(ROBOTS), metavar="ROBOT")
    parser.add_argument("--methods", nargs="+", default=list(METHODS), metavar="METHOD")
    parser.add_argument("--ticks", type=int, help="ticks per round (overrides the schedule)")
    parser.add_argument("--rounds", type=int, help="timed rounds (overrides the schedule)")
    parser.add_argument("--no-solve", action="store_true", help="skip the solve-alone rows")
    parser.add_argument("--no-controller", action="store_true", help="skip the tick rows")
    parser.add_argument("--no-peer", action="store_true", help="skip the pink rows")
    parser.add_argument("--no-parts", action="store_true", help="skip the tick breakdown rows")
    parser.add_argument("--json", metavar="OUT", help="write the results as JSON")
    parser.add_argument("--markdown", metavar="OUT.md", help="write the markdown report")
    parser.add_argument("--plot", metavar="OUT.png", help="write the µs-vs-DOF plot")
    parser.add_argument(
        "--worst-case", action="store_true",
        help="only the worst-case tick on adversarial infeasible ticks (every robot and method)",
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.worst_case:
        from wbc.bench import worst_case

        methods = [m for m in args.methods if m in worst_case.METHODS] or worst_case.METHODS
        rows = worst_case.run(
            args.robots, methods, ticks=args.ticks or 40,
            progress=lambda line: print(line, file=sys.stderr, flush=True),
        )
        text = worst_case.markdown(rows)
        print(text, end="")
        if args.markdown:
            with open(args.markdown, "w", encoding="utf-8") as handle:
                handle.write(text)
        return 0
    from wbc.bench import report
    from wbc.bench.harness import QUICK, TimingConfig
    from wbc.bench.suite import run_suite

    config = QUICK if args.quick else TimingConfig()
    if args.ticks is not None:
        config = replace(config, ticks=args.ticks, warmup=min(config.warmup, args.ticks))
    if args.rounds is not None:
        config = replace(config, rounds=args.rounds)
    results = run_suite(
        robots=args.robots,
        config=config,
        methods=args.methods,
        solve=not args.no_solve,
        controller=not args.no_controller,
        peer=not args.no_peer,
        parts=not args.no_parts,
        progress=lambda line: print(line, file=sys.stderr, flush=True),
    )
    text = report.markdown(results)
    print(text, end="")
    if args.json:
        report.write_json(results, args.json)
    if args.markdown:
        with open(args.markdown, "w", encoding="utf-8") as handle:
            handle.write(text)
    if args.plot:
        report.plot(results, args.plot)
    return 0
