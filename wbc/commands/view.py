"""``wbc view LOG.npz | SCENARIO``: replay a run in Meshcat (browser) or export it as a page."""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from wbc.errors import InvalidInputError


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "view",
        help="replay a run log (or run a scenario) in a Meshcat viewer",
        description=(
            "Show a run: the arm, the forearm, the target, the EE trace and the force arrows "
            "(green → red at the 50 N pain threshold). Prints the viewer URL and serves until "
            "Ctrl-C. Append ?t=SECONDS to the URL to open paused at that time."
        ),
    )
    p.add_argument("run", help="a run log (.npz), a run folder, or a scenario name")
    p.add_argument("--robot", default=None, help="robot name overriding the log's meta")
    p.add_argument("--port", type=int, default=None, help="web port (default: 7000 or next)")
    p.add_argument("--zmq-url", default=None, help="use a running Meshcat server")
    p.add_argument("--speed", type=float, default=1.0, help="playback speed (1 = real time)")
    p.add_argument("--fps", type=float, default=60.0, help="animation frame rate")
    p.add_argument("--html", type=Path, default=None, help="write a self-contained page")
    p.add_argument("--serve", action="store_true", help="with --html: serve afterwards too")
    p.add_argument("--no-open", action="store_true", help="do not open a browser")
    p.set_defaults(func=run)


def resolve_run(run: str, robot: str | None = None, method: str = "kkt") -> Path:
    """A log path for ``run``: an existing file or folder, else a scenario to run now."""
    from wbc.scenarios import SCENARIOS, get_scenario
    from wbc.viz.view import find_log

    path = Path(run)
    if path.is_file() and path.suffix.lower() != ".npz":
        raise InvalidInputError(
            f"{path} is not a run log: wbc view reads the .npz logs of "
            "wbc reproduce (or a run folder, or a scenario name)"
        )
    if path.exists():
        return find_log(path)
    if path.suffix == ".npz":
        raise InvalidInputError(f"run log not found: {path}")
    if run not in SCENARIOS:
        raise InvalidInputError(
            f"{run!r} is neither a run log / run folder nor a scenario ({sorted(SCENARIOS)})"
        )
    out = Path(tempfile.mkdtemp(prefix=f"wbc-view-{run}-"))
    get_scenario(run)(out, robot_name=robot or "planar4", method=method, quick=False, progress=True)
    return find_log(out)


def run(args: argparse.Namespace) -> int:
    from wbc.commands import check_output_file

    if args.html is not None:
        check_output_file(args.html, "--html", (".html", ".htm"))
    from wbc.viz.animation import PlaybackConfig
    from wbc.viz.view import ViewOptions, view_log

    options = ViewOptions(
        robot=args.robot,
        port=args.port,
        zmq_url=args.zmq_url,
        playback=PlaybackConfig(speed=args.speed, fps=args.fps),
        html=args.html,
        serve=args.html is None or args.serve,
        open_browser=not args.no_open,
    )
    return view_log(resolve_run(args.run, args.robot), options)
