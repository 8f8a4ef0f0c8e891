"""``wbc reproduce SCENARIO``: rerun one of the paper's experiments (or ``all``) in simulation.

Writes to ``OUT/SCENARIO/``: one ``.npz`` log per run, PNG plots of what the paper plots and
``summary.json`` (each log and the summary record the full controller configuration and the
library versions); prints the paper's figures beside ours.

``--config FILE`` (TOML or JSON, see ``wbc.load_config``) is the base configuration of every
controller; each scenario then sets the fields its experiment is about (e.g. the contact mass
and damping of each collision run), and the command says which of the file's values were
replaced.
"""

from __future__ import annotations

import argparse
import platform
import sys
import time

from wbc.commands import check_output_dir, plain
from wbc.errors import InvalidInputError


def register(subparsers: argparse._SubParsersAction) -> None:
    from wbc.scenarios import SCENARIOS
    from wbc.simulation.interface import PLANTS

    parser = subparsers.add_parser(
        "reproduce",
        help="rerun the paper's experiments in simulation (logs, plots, summary)",
        description=plain(__doc__),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "scenario",
        choices=[*SCENARIOS, "all"],
        help="which experiment: the paper's (collision, sweep, autonomous, resume, "
        "cooperative, unified), reflexes, iso15066, contact1d (Eqs. 26-29 in closed loop), "
        "panda-collision (3-D contact on a 6-D task), robustness (noise floor, control "
        "period, plant step), or all",
    )
    parser.add_argument(
        "--robot",
        default="planar4",
        help="robot name: planar4, panda, ur5 or talos (default planar4); "
        "panda-collision always runs the Panda (its 6-D task)",
    )
    parser.add_argument("--out", default="results", help="output folder (default results)")
    parser.add_argument(
        "--method",
        default=None,
        help="safety-priority solve: kkt, paper, osqp, proxsuite, "
        "qpsolvers:<backend> (default: the config file's, else kkt)",
    )
    parser.add_argument(
        "--config",
        metavar="FILE",
        default=None,
        help="base controller configuration (.toml or .json)",
    )
    parser.add_argument(
        "--plant",
        default="pinocchio",
        choices=list(PLANTS),
        help="simulator: pinocchio (ours) or mujoco (default pinocchio)",
    )
    parser.add_argument(
        "--sensing",
        default="ideal",
        choices=["ideal", "observer"],
        help="contact sensing: ideal force sensor, or the momentum observer "
        "on the joint torques (collision only; default ideal)",
    )
    parser.add_argument(
        "--forearm",
        default="iso",
        choices=["iso", "paper-fit"],
        help="the person's forearm (collision and sweep): iso = predicted from ISO/TS 15066 "
        "(2 kg, 40 N/mm; default), paper-fit = fitted to the paper's 67.78 N",
    )
    parser.add_argument("--quick", action="store_true", help="shorter runs and coarser grids")
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")
    parser.add_argument(
        "--view",
        action="store_true",
        help="afterwards, replay the last run in a Meshcat viewer (Ctrl-C ends)",
    )
    parser.set_defaults(func=run)


def format_table(name: str, rows, elapsed: float) -> str:
    """The paper-vs-ours table as aligned plain text (markdown-compatible)."""
    head: tuple[str, ...] = ("quantity", "paper", "wbc (simulation)")
    cells = [head] + [(r.quantity, r.paper, r.ours) for r in rows]
    if any(getattr(r, "target", "") or getattr(r, "setup", "") for r in rows):
        # Who claims what: the paper's words, the project's own target, the set-up.
        head = ("quantity", "paper (its words)", "wbc (simulation)", "project target", "set-up")
        cells = [head] + [(r.quantity, r.paper, r.ours, r.target, r.setup) for r in rows]
    widths = [max(len(c[i]) for c in cells) for i in range(len(head))]
    lines = [f"## {name}  ({elapsed:.1f} s on {platform.machine()} {platform.system()})"]
    for i, c in enumerate(cells):
        lines.append("| " + " | ".join(x.ljust(w) for x, w in zip(c, widths, strict=True)) + " |")
        if i == 0:
            lines.append("|" + "|".join("-" * (w + 2) for w in widths) + "|")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from wbc._optional import require
    from wbc.controller.config_io import load_config
    from wbc.errors import UnsupportedRobotError
    from wbc.scenarios import SCENARIOS, get_scenario
    from wbc.scenarios.provenance import base_config, overridden

    # Everything that can fail fast does, before any simulation: the output folder, the
    # config file, the optional packages and the scenario modules.
    names = list(SCENARIOS) if args.scenario == "all" else [args.scenario]
    out = check_output_dir(args.out, "--out")
    config = load_config(args.config) if args.config else None
    method = args.method or (config.method if config else "kkt")
    require("tqdm", "wbc reproduce")
    if args.view:
        require("meshcat", "wbc reproduce --view")
    sensing = getattr(args, "sensing", "ideal")
    if sensing != "ideal" and args.scenario not in ("collision", "all"):
        raise InvalidInputError(f"--sensing {sensing} is available for collision only")
    scenarios = {name: get_scenario(name) for name in names}
    skipped: list[str] = []
    for name, reproduce in scenarios.items():
        start = time.perf_counter()
        extra = {}
        if sensing != "ideal":
            if name != "collision":
                continue  # `all` with --sensing: only the collision scenario has sensing
            extra["sensing"] = sensing
        forearm = getattr(args, "forearm", "iso")
        if name in ("collision", "sweep"):
            extra["forearm"] = forearm
        elif forearm != "iso" and args.scenario != "all":
            raise InvalidInputError(
                f"--forearm {forearm} is available for collision and sweep only"
            )
        with base_config(config):
            try:
                result = reproduce(
                    out / name,
                    robot_name=args.robot,
                    method=method,
                    quick=args.quick,
                    progress=not args.no_progress,
                    plant=args.plant,
                    **extra,
                )
            except UnsupportedRobotError as exc:
                if args.scenario != "all":
                    raise
                # `all --robot R` runs what R can run; each scenario checks before simulating.
                print(f"{name}: skipped ({exc})", file=sys.stderr)
                skipped.append(name)
                continue
            replaced = overridden()
        print(format_table(name, result.table, time.perf_counter() - start))
        if replaced:
            print(
                f"{name}: the scenario sets {', '.join(replaced)} itself "
                f"(the config file's values of these were not used)",
                file=sys.stderr,
            )
        print(f"wrote {len(result.files)} files to {out / name}\n")
    if skipped and len(skipped) == len(names):
        raise UnsupportedRobotError(f"no scenario runs on --robot {args.robot}")
    if args.view:
        from wbc.viz import view_run

        return view_run(out / [n for n in names if n not in skipped][-1])
    return 0
