"""Replaying a run log as a Meshcat animation: robot poses, force arrows, target marker.

The log is sampled at the viewer's frame rate, not the control rate: frame ``k`` shows the
log at ``t₀ + k · speed / fps``. The robot takes the pose of the last tick at or before that
time; each force arrow shows the *largest* force within the frame's window
``[t_k − h/2, t_k + h/2)``, ``h = speed / fps``, so a 1 ms impact peak is never skipped by a
16 ms frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import meshcat
import numpy as np
from meshcat.animation import Animation
from meshcat.commands import SetAnimation
from meshcat.transformations import quaternion_from_matrix

from wbc.errors import InvalidInputError
from wbc.robot import Robot
from wbc.simulation.geometry import closest_points_segments
from wbc.viz.geometry import HIDDEN_SCALE, arrow_transforms, force_color
from wbc.viz.runlog import Replay
from wbc.viz.scene import ROOT, TARGET, Scene, arrow_nodes, robot_placements

#: Where the animation is stored on the Meshcat server: a node created after the scene, so a
#: browser that connects later receives the objects before the animation that moves them.
ANIMATION_NODE = f"/meshcat/{ROOT}_animation"


@dataclass(frozen=True)
class PlaybackConfig:
    """Replay speed (1 = real time), frame rate of the animation and a cap on its frames."""

    speed: float = 1.0
    fps: float = 60.0
    max_frames: int = 20_000

    def __post_init__(self) -> None:
        if not (np.isfinite(self.speed) and self.speed > 0):
            raise InvalidInputError(f"speed must be a positive number, got {self.speed}")
        if not (np.isfinite(self.fps) and self.fps > 0):
            raise InvalidInputError(f"fps must be a positive number, got {self.fps}")


def frame_times(t: np.ndarray, config: PlaybackConfig) -> tuple[np.ndarray, float]:
    """Log times shown by each frame and the animation's frame rate.

    The rate is ``config.fps`` unless that would show the same tick twice (a log coarser than
    the frames) or exceed ``max_frames``; then it is lowered.
    """
    duration = float(t[-1] - t[0])
    fps = config.fps
    if len(t) > 1:
        dt = float(np.median(np.diff(t)))
        if dt > 0:
            fps = min(fps, config.speed / dt)
    fps = min(fps, (config.max_frames - 1) * config.speed / max(duration, 1e-12))
    n_frames = int(np.floor(duration * fps / config.speed + 1e-9)) + 1
    return t[0] + np.arange(n_frames) * (config.speed / fps), fps


def sample_indices(t: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Index of the last tick at or before each time."""
    return np.clip(np.searchsorted(t, times, side="right") - 1, 0, len(t) - 1)


def peak_indices(t: np.ndarray, times: np.ndarray, magnitude: np.ndarray, h: float) -> np.ndarray:
    """Per frame, the tick of largest ``magnitude`` in ``[time − h/2, time + h/2)``."""
    lo = np.searchsorted(t, times - 0.5 * h, side="left")
    hi = np.searchsorted(t, times + 0.5 * h, side="left")
    out = sample_indices(t, times)
    for k, (a, b) in enumerate(zip(lo, hi, strict=True)):
        if b > a:
            out[k] = a + int(np.argmax(magnitude[a:b]))
    return out


def contact_point(robot: Robot, log: Replay, k: int) -> np.ndarray:
    """Where the obstacle force of tick ``k`` is drawn.

    The logged ``contact_point`` if any; else the point of the robot's link axes nearest the
    obstacles' axes (links as segments joint ``i`` → equivalent point ``i``); else the EE.
    """
    if log.contact_point is not None:
        return log.contact_point[k]
    robot.update(log.q[k])
    best, best_gap = robot.ee_position(), np.inf
    for ob in log.obstacles:
        for link in range(1, robot.nv + 1):
            a0 = robot.data.oMi[link].translation
            a1 = robot.equivalent_point(link)
            p, o, _, _ = closest_points_segments(a0, a1, ob.a, ob.b)
            gap = float(np.linalg.norm(p - o)) - ob.radius
            if gap < best_gap:
                best, best_gap = p, gap
    return best


def _set_pose(node, T: np.ndarray) -> None:
    """Position, rotation and per-axis scale of a 4×4 ``R·diag(s)`` transform as tracks."""
    scale = np.linalg.norm(T[:3, :3], axis=0)
    R = np.eye(4)
    R[:3, :3] = T[:3, :3] / scale
    w, x, y, z = quaternion_from_matrix(R)
    node.set_property("position", "vector3", [float(v) for v in T[:3, 3]])
    node.set_property("quaternion", "quaternion", [float(x), float(y), float(z), float(w)])
    node.set_property("scale", "vector3", [float(v) for v in scale])


def build_animation(
    vis: meshcat.Visualizer,
    robot: Robot,
    log: Replay,
    scene: Scene,
    config: PlaybackConfig | None = None,
) -> Animation:
    """The animation of ``log`` over the nodes of ``scene`` (see the module docstring)."""
    config = config or PlaybackConfig()
    times, fps = frame_times(log.t, config)
    pose_idx = sample_indices(log.t, times)
    h = config.speed / fps
    style = scene.style.arrows
    forces = {"ee": log.ee_force, "contact": log.contact_force}
    peaks = {
        name: peak_indices(log.t, times, np.linalg.norm(f, axis=1), h) for name, f in forces.items()
    }
    geometry_data = robot.visual_model.createData()
    anim = Animation(default_framerate=fps)
    for frame_no, k in enumerate(pose_idx):
        frame = anim.at_frame(vis, frame_no)
        for node, T in zip(
            scene.robot_nodes, robot_placements(robot, geometry_data, log.q[k]), strict=True
        ):
            _set_pose(frame[node], T)
        for name in scene.arrows:
            j = int(peaks[name][frame_no])
            # The logged obstacle force is physical: draw it whether or not the controller
            # reacted (the no-reaction run is the one whose force matters most).
            force = forces[name][j]
            point = robot.ee_position(log.q[j]) if name == "ee" else contact_point(robot, log, j)
            shaft_T, head_T, _ = arrow_transforms(point, force, style)
            shaft, head = arrow_nodes(name)
            _set_pose(frame[shaft], shaft_T)
            _set_pose(frame[head], head_T)
            rgb = [float(c) for c in force_color(float(np.linalg.norm(force)), style.threshold)]
            frame[f"{shaft}/mesh/<object>"].set_property("material.color", "color", rgb)
            frame[f"{head}/mesh/<object>"].set_property("material.color", "color", rgb)
        if scene.has_target:
            shown = 1.0 if log.mode[k] == 1 else HIDDEN_SCALE
            frame[TARGET].set_property("scale", "vector3", [shown, shown, shown])
    return anim


class _StoredLastAnimation(SetAnimation):
    """``SetAnimation`` addressed to :data:`ANIMATION_NODE` instead of the scene root."""

    __slots__ = ()

    def lower(self) -> dict:
        data = super().lower()
        data["path"] = ANIMATION_NODE
        return data


def send_animation(vis: meshcat.Visualizer, animation: Animation, loop: bool = True) -> None:
    """Start ``animation`` in the viewer, repeating forever when ``loop``."""
    repetitions = float("inf") if loop else 1
    vis.window.send(_StoredLastAnimation(animation, play=True, repetitions=repetitions))
