"""``wbc view``: put a run in a Meshcat viewer, export it as a page, serve until Ctrl-C."""

from __future__ import annotations

import time
import webbrowser
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import meshcat

from wbc.errors import InvalidInputError
from wbc.robot_loading import load_robot
from wbc.viz.animation import PlaybackConfig, build_animation, send_animation
from wbc.viz.runlog import Replay, load_replay
from wbc.viz.scene import Scene, SceneStyle, build_scene
from wbc.viz.server import MeshcatServer, connect, viewer_url, write_static_page


@dataclass(frozen=True)
class ViewOptions:
    """How to show a run: where the server is, how fast to play, what to write."""

    robot: str | None = None
    port: int | None = None
    zmq_url: str | None = None
    playback: PlaybackConfig = PlaybackConfig()
    html: Path | None = None
    serve: bool = True
    open_browser: bool = True
    loop: bool = True


def show(
    vis: meshcat.Visualizer,
    log: Replay,
    options: ViewOptions,
    style: SceneStyle | None = None,
) -> Scene:
    """Build the scene of ``log`` in ``vis`` and start its animation."""
    robot = load_robot(log.robot)
    scene = build_scene(vis, robot, log, style)
    send_animation(vis, build_animation(vis, robot, log, scene, options.playback), options.loop)
    return scene


def find_log(out_dir_or_log: str | Path) -> Path:
    """The log to show: the file itself, or the newest ``.npz`` under a run folder."""
    path = Path(out_dir_or_log)
    if path.is_file():
        return path
    if path.is_dir():
        logs = sorted(path.rglob("*.npz"), key=lambda p: p.stat().st_mtime)
        if logs:
            return logs[-1]
        raise InvalidInputError(f"no run log (*.npz) under {path}")
    raise InvalidInputError(f"no such run log or folder: {path}")


def view_log(log_path: str | Path, options: ViewOptions, say: Callable[[str], None] = print) -> int:
    """Show the run in ``log_path``; return the exit code.

    Connects to ``options.zmq_url`` if given, else starts a server on 127.0.0.1. Writes
    ``options.html`` if given; then serves until Ctrl-C when ``options.serve``.
    """
    log = load_replay(log_path, options.robot)
    server = None if options.zmq_url else MeshcatServer(port=options.port)
    try:
        vis = connect(options.zmq_url) if server is None else server.visualizer()
        show(vis, log, options)
        if options.html is not None:
            say(f"wrote {write_static_page(vis, options.html)}")
        if not options.serve:
            return 0
        url = viewer_url(vis.url())
        say(f"Meshcat viewer: {url}  (Ctrl-C to stop)")
        if options.open_browser:
            webbrowser.open(url, new=2)
        _wait(server)
        return 0
    finally:
        if server is not None:
            server.close()


def view_run(out_dir_or_log: str | Path, **options) -> int:
    """Hook for ``wbc reproduce --view``: show the newest log of a run folder (or a log).

    Keyword arguments are :class:`ViewOptions` fields.
    """
    return view_log(find_log(out_dir_or_log), ViewOptions(**options))


def _wait(server: MeshcatServer | None) -> None:
    """Block until Ctrl-C (or until our server process dies)."""
    try:
        while server is None or server.alive():
            time.sleep(0.5)
    except KeyboardInterrupt:
        pass
