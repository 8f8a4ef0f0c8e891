"""``wbc bench``: time the solvers and the whole control tick, side by side with pink.

Prints a short summary (median µs per tick of each row, per robot) and, with ``--full``, the
whole markdown report (machine, versions, every figure); optionally writes the JSON, the
markdown and the µs-per-tick-vs-DOF plot. ``--quick`` runs a short schedule (for CI and the
smoke test); the full run takes minutes and wants a quiet machine.
"""

from __future__ import annotations

import argparse
import os
import sys
from dataclasses import replace
from pathlib import Path

from wbc.commands import check_output_file, plain
from wbc.errors import InvalidInputError


def register(subparsers: argparse._SubParsersAction) -> None:
    from wbc.bench.solvers import METHODS
    from wbc.bench.suite import ROBOTS

    parser = subparsers.add_parser(
        "bench",
        help="benchmark the solvers and the controller tick (and pink as a peer)",
        description=plain(__doc__),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--quick", action="store_true", help="short schedule (seconds)")
    parser.add_argument(
        "--robots",
        nargs="+",
        default=list(ROBOTS),
        metavar="ROBOT",
        choices=ROBOTS,
        help=f"robots to time (from: {', '.join(ROBOTS)})",
    )
    parser.add_argument(
        "--methods",
        nargs="+",
        default=list(METHODS),
        metavar="METHOD",
        choices=METHODS,
        help=f"methods to time; kkt is always included, as every row's "
        f"reference (from: {', '.join(METHODS)})",
    )
    parser.add_argument("--ticks", type=int, help="ticks per round (overrides the schedule)")
    parser.add_argument("--rounds", type=int, help="timed rounds (overrides the schedule)")
    parser.add_argument("--no-solve", action="store_true", help="skip the solve-alone rows")
    parser.add_argument("--no-controller", action="store_true", help="skip the tick rows")
    parser.add_argument("--no-peer", action="store_true", help="skip the pink rows")
    parser.add_argument("--no-parts", action="store_true", help="skip the tick breakdown rows")
    parser.add_argument(
        "--full",
        action="store_true",
        help="print the whole markdown report instead of the short summary",
    )
    parser.add_argument("--json", metavar="OUT.json", help="write the results as JSON")
    parser.add_argument("--markdown", metavar="OUT.md", help="write the markdown report")
    parser.add_argument("--plot", metavar="OUT.png", help="write the µs-vs-DOF plot")
    parser.add_argument(
        "--worst-case",
        action="store_true",
        help="only the worst-case tick on adversarial infeasible ticks (every robot and method)",
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.worst_case:
        from wbc.bench import worst_case

        methods = [m for m in args.methods if m in worst_case.METHODS] or worst_case.METHODS
        before = os.getloadavg()[0]
        rows = worst_case.run(
            args.robots,
            methods,
            ticks=args.ticks or 40,
            progress=lambda line: print(line, file=sys.stderr, flush=True),
        )
        text = worst_case.markdown(rows, (before, os.getloadavg()[0]))
        print(text, end="")
        if args.markdown:
            with open(args.markdown, "w", encoding="utf-8") as handle:
                handle.write(text)
        return 0
    from wbc.bench import report
    from wbc.bench.harness import QUICK, TimingConfig
    from wbc.bench.suite import run_suite

    # Every output is checked before minutes of timing, so a bad path costs nothing.
    outputs = {
        "json": args.json and check_output_file(args.json, "--json", (".json",)),
        "markdown": args.markdown and check_output_file(args.markdown, "--markdown", (".md",)),
        "plot": args.plot and check_output_file(args.plot, "--plot", (".png", ".svg", ".pdf")),
    }
    for name in ("ticks", "rounds"):
        value = getattr(args, name)
        if value is not None and value < 1:
            raise InvalidInputError(f"--{name} must be ≥ 1, got {value}")
    if args.plot:
        from wbc._optional import require

        require("matplotlib", "wbc bench --plot")
    config = QUICK if args.quick else TimingConfig()
    if args.ticks is not None:
        config = replace(config, ticks=args.ticks, warmup=min(config.warmup, args.ticks))
    if args.rounds is not None:
        config = replace(config, rounds=args.rounds)
    methods = list(dict.fromkeys(["kkt", *args.methods]))  # kkt: every row's reference
    robots = list(dict.fromkeys(args.robots))

    def progress(line: str) -> None:
        print(line, file=sys.stderr, flush=True)

    progress(
        f"wbc bench: {len(robots)} robot(s) × {len(methods)} method(s), "
        f"{config.rounds} rounds × {config.ticks} ticks"
    )
    results = run_suite(
        robots=robots,
        config=config,
        methods=methods,
        solve=not args.no_solve,
        controller=not args.no_controller,
        peer=not args.no_peer,
        parts=not args.no_parts,
        progress=progress,
    )
    text = report.markdown(results)
    print(text if args.full else report.short_summary(results), end="")
    written: list[Path] = []
    if outputs["json"]:
        written.append(_mkparent(outputs["json"]))
        report.write_json(results, outputs["json"])
    if outputs["markdown"]:
        written.append(_mkparent(outputs["markdown"]))
        outputs["markdown"].write_text(text, encoding="utf-8")
    if outputs["plot"]:
        written.append(_mkparent(outputs["plot"]))
        report.plot(results, outputs["plot"])
    for path in written:
        print(f"wrote {path}", file=sys.stderr)
    return 0


def _mkparent(path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    return path
