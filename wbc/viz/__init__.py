"""Meshcat view of a run: the arm, the forearm it hits, the forces (``wbc view``)."""

from wbc.viz.animation import PlaybackConfig, build_animation, send_animation
from wbc.viz.geometry import PAIN_THRESHOLD, ArrowStyle, arrow_transforms, force_color
from wbc.viz.runlog import Capsule, Replay, load_replay
from wbc.viz.scene import Scene, SceneStyle, build_scene
from wbc.viz.server import MeshcatServer, static_page, write_static_page
from wbc.viz.view import ViewOptions, find_log, show, view_log, view_run

__all__ = [
    "PAIN_THRESHOLD",
    "ArrowStyle",
    "Capsule",
    "MeshcatServer",
    "PlaybackConfig",
    "Replay",
    "Scene",
    "SceneStyle",
    "ViewOptions",
    "arrow_transforms",
    "build_animation",
    "build_scene",
    "find_log",
    "force_color",
    "load_replay",
    "send_animation",
    "show",
    "static_page",
    "view_log",
    "view_run",
    "write_static_page",
]
