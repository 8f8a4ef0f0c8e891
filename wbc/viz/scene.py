"""The Meshcat scene of a run: robot, forearm, target, end-effector trace and force arrows.

Every moving thing is a *group* node that holds its mesh one level down
(``<group>/mesh``). Animations move the groups and never the meshes, so a mesh keeps the
intrinsic transform it was built with (Pinocchio's cylinders are rotated from Three.js' ``y``
to the URDF's ``z``) and a viewer that replays the scene in any order still animates the
right objects.

Everything sits under :data:`ROOT`, shifted so that the centre of the run (the whole arm
over the run, the EE trace, obstacles and target) is at the viewer's origin: Meshcat's orbit
camera looks at the origin and the Python API cannot move its target, so moving the scene is
the way to frame it on any Meshcat page.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import meshcat
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
from pinocchio.visualize import MeshcatVisualizer
from pinocchio.visualize.meshcat_visualizer import Cone, hasMeshFileInfo

from wbc.errors import InvalidInputError
from wbc.robot import Robot
from wbc.viz.geometry import HIDDEN_SCALE, ArrowStyle, force_color, segment_transform
from wbc.viz.runlog import Replay

ROOT = "wbc"
ROBOT = f"{ROOT}/robot"
OBSTACLE = f"{ROOT}/obstacle"
TARGET = f"{ROOT}/target"
TRACE = f"{ROOT}/ee_trace"
FORCES = f"{ROOT}/forces"
CAMERA = "/Cameras/default/rotated/<object>"
BACKGROUND = "/Background"
#: The arrows drawn: the hand's force on the EE and the obstacle's force at the contact.
ARROWS = ("ee", "contact")
#: Meshcat's default perspective camera's vertical field of view (degrees).
CAMERA_FOV_DEG = 75.0


@dataclass(frozen=True)
class SceneStyle:
    """Colours and sizes of everything that is not the robot."""

    arrows: ArrowStyle = field(default_factory=ArrowStyle)
    obstacle_rgb: tuple[float, float, float] = (0.93, 0.72, 0.58)
    target_rgb: tuple[float, float, float] = (0.95, 0.2, 0.6)
    target_radius: float = 0.03
    cooperative_rgb: tuple[float, float, float] = (0.1, 0.35, 0.9)
    autonomous_rgb: tuple[float, float, float] = (0.95, 0.5, 0.05)
    max_trace_points: int = 4000
    background_top: tuple[float, float, float] = (0.97, 0.97, 0.98)
    background_bottom: tuple[float, float, float] = (0.72, 0.76, 0.82)


@dataclass(frozen=True)
class Scene:
    """What :func:`build_scene` put in the viewer (paths relative to the visualizer root)."""

    robot_nodes: tuple[str, ...]
    arrows: tuple[str, ...]
    offset: np.ndarray
    obstacles: int
    has_target: bool
    style: SceneStyle


def rgb_hex(rgb: np.ndarray | tuple[float, ...]) -> int:
    """``0xRRGGBB`` from RGB in ``[0, 1]``."""
    r, g, b = (int(round(255 * float(np.clip(c, 0.0, 1.0)))) for c in rgb[:3])
    return (r << 16) | (g << 8) | b


def arrow_nodes(name: str) -> tuple[str, str]:
    """The shaft and head group paths of arrow ``name``."""
    return f"{FORCES}/{name}/shaft", f"{FORCES}/{name}/head"


class _GroupedMeshcatVisualizer(MeshcatVisualizer):
    """Pinocchio's loader, with each geometry's mesh one level below the node that moves."""

    def getViewerNodeName(self, geometry_object, geometry_type):  # noqa: N802 (Pinocchio API)
        return f"{ROBOT}/{geometry_object.name}/mesh"


def robot_placements(robot: Robot, geometry_data: pin.GeometryData, q: np.ndarray) -> list:
    """World placements (4×4) of every visual geometry at ``q``, in geometry-id order."""
    pin.forwardKinematics(robot.model, robot.data, q)
    pin.updateGeometryPlacements(robot.model, robot.data, robot.visual_model, geometry_data)
    return [M.homogeneous for M in geometry_data.oMg]


#: Arm poses sampled over the run when framing it (every joint origin and the EE of each).
FRAMING_POSES = 60
GRID = "/Grid"


def run_points(robot: Robot, log: Replay, ee_positions: np.ndarray) -> np.ndarray:
    """Every point the view must show: the whole arm at poses spread over the run, the EE
    trace, the obstacles' capsules (radius included) and the target (world, m)."""
    ticks = np.unique(np.linspace(0, len(log.q) - 1, FRAMING_POSES).round().astype(int))
    points = [ee_positions] + [robot_joint_positions(robot, log.q[k]) for k in ticks]
    for ob in log.obstacles:
        ends = np.vstack([ob.a, ob.b])
        points += [ends - ob.radius, ends + ob.radius]
    if log.target is not None:
        points.append(log.target[None, :])
    return np.vstack(points)


def scene_offset(robot: Robot, log: Replay, ee_positions: np.ndarray) -> np.ndarray:
    """Translation putting the centre of the run's bounding box at the origin.

    All three axes: Meshcat's orbit camera looks at the origin, so a tall arm (the Panda
    stands 1 m high) must be centred in height too or its top leaves the page.
    """
    allp = run_points(robot, log, ee_positions)
    return -0.5 * (allp.min(axis=0) + allp.max(axis=0))


def robot_joint_positions(robot: Robot, q: np.ndarray) -> np.ndarray:
    robot.update(q)
    joints = np.array([robot.data.oMi[j].translation for j in range(robot.model.njoints)])
    return np.vstack([joints, robot.ee_position()[None, :]])


#: Margin on the bounding sphere, for link thickness and the page's aspect ratio.
FRAMING_MARGIN = 1.25


def camera_position(robot: Robot, log: Replay, ee_positions: np.ndarray, offset: np.ndarray):
    """Camera position in Meshcat's camera frame (Three.js ``y`` up) that frames the run.

    Planar arms are seen from above and a little in front, spatial arms from a front corner;
    the camera looks at the origin (the run's centre, :func:`scene_offset`) from the distance
    at which the run's bounding sphere fits the vertical field of view.
    """
    points = run_points(robot, log, ee_positions) + offset
    radius = max(float(np.max(np.linalg.norm(points, axis=1))), 0.3)
    direction = np.array([0.0, -0.4, 1.0]) if robot.kind == "planar" else np.array([1.0, -0.9, 0.7])
    direction /= np.linalg.norm(direction)
    distance = FRAMING_MARGIN * radius / np.sin(np.radians(CAMERA_FOV_DEG / 2))
    a, b, c = direction * distance
    return [float(a), float(c), float(-b)]  # Z-up world → Y-up camera frame


def ee_positions_of(robot: Robot, log: Replay) -> np.ndarray:
    """The logged EE positions, or forward kinematics of ``q`` when the log has none."""
    if log.ee_pos is not None:
        return log.ee_pos
    return np.array([robot.ee_position(q) for q in log.q])


def build_scene(
    vis: meshcat.Visualizer, robot: Robot, log: Replay, style: SceneStyle | None = None
) -> Scene:
    """Replace the viewer's ``wbc`` tree by the scene of ``log``, posed at its first tick."""
    style = style or SceneStyle()
    if robot.visual_model is None:
        raise InvalidInputError(f"robot {robot.name!r} has no visual geometry to show")
    if log.q.shape[1] != robot.nv:
        raise InvalidInputError(
            f"log has {log.q.shape[1]} joints but robot {robot.name!r} has {robot.nv}"
        )
    vis[ROOT].delete()
    ee_positions = ee_positions_of(robot, log)
    offset = scene_offset(robot, log, ee_positions)
    root_T = np.eye(4)
    root_T[:3, 3] = offset
    vis[ROOT].set_transform(root_T)

    loader = _GroupedMeshcatVisualizer(robot.model, robot.collision_model, robot.visual_model)
    loader.initViewer(viewer=vis)
    geometry_data = robot.visual_model.createData()
    nodes = []
    for geom, placement in zip(
        robot.visual_model.geometryObjects,
        robot_placements(robot, geometry_data, log.q[0]),
        strict=True,
    ):
        node = f"{ROBOT}/{geom.name}"
        loader.loadViewerGeometryObject(geom, pin.GeometryType.VISUAL)
        scale = np.asarray(geom.meshScale, dtype=float)
        if hasMeshFileInfo(geom) and not np.allclose(scale, 1.0):
            vis[f"{node}/mesh"].set_transform(np.diag([*scale, 1.0]))
        vis[node].set_transform(placement)
        nodes.append(node)

    for i, ob in enumerate(log.obstacles):
        _add_capsule(vis, f"{OBSTACLE}/{i}", ob.a, ob.b, ob.radius, style)
    if log.target is not None:
        material = mg.MeshPhongMaterial(color=rgb_hex(style.target_rgb))
        vis[f"{TARGET}/mesh"].set_object(mg.Sphere(style.target_radius), material)
        T = np.eye(4)
        T[:3, 3] = log.target
        if log.mode[0] != 1:
            T[:3, :3] *= HIDDEN_SCALE
        vis[TARGET].set_transform(T)
    _add_trace(vis, ee_positions, log.mode, style)
    for name in ARROWS:
        _add_arrow(vis, name, style.arrows)
    vis[CAMERA].set_property("position", camera_position(robot, log, ee_positions, offset))
    grid_T = np.eye(4)
    grid_T[2, 3] = offset[2]  # the floor grid stays under the robot's base
    vis[GRID].set_transform(grid_T)
    vis[BACKGROUND].set_property("top_color", list(style.background_top))
    vis[BACKGROUND].set_property("bottom_color", list(style.background_bottom))
    return Scene(
        robot_nodes=tuple(nodes),
        arrows=ARROWS,
        offset=offset,
        obstacles=len(log.obstacles),
        has_target=log.target is not None,
        style=style,
    )


def _add_capsule(
    vis, path: str, p0: np.ndarray, p1: np.ndarray, radius: float, style: SceneStyle
) -> None:
    """A capsule as a cylinder between two spheres."""
    material = mg.MeshPhongMaterial(color=rgb_hex(style.obstacle_rgb))
    vis[f"{path}/cylinder"].set_object(mg.Cylinder(1.0, radius), material)
    vis[f"{path}/cylinder"].set_transform(segment_transform(p0, p1))
    for name, p in (("cap0", p0), ("cap1", p1)):
        vis[f"{path}/{name}"].set_object(mg.Sphere(radius), material)
        T = np.eye(4)
        T[:3, 3] = p
        vis[f"{path}/{name}"].set_transform(T)


def _add_trace(vis, ee_positions: np.ndarray, mode: np.ndarray, style: SceneStyle) -> None:
    """The EE path as one line, blue where cooperative and orange where autonomous."""
    stride = max(1, int(np.ceil(len(ee_positions) / style.max_trace_points)))
    idx = np.unique(np.append(np.arange(0, len(ee_positions), stride), len(ee_positions) - 1))
    colours = np.where(
        (mode[idx] == 1)[:, None], np.array(style.autonomous_rgb), np.array(style.cooperative_rgb)
    )
    geometry = mg.PointsGeometry(
        ee_positions[idx].T.astype(np.float32), color=colours.T.astype(np.float32)
    )
    vis[TRACE].set_object(mg.Line(geometry, mg.LineBasicMaterial(vertexColors=True)))


def _add_arrow(vis, name: str, arrows: ArrowStyle) -> None:
    """A hidden arrow (unit shaft + cone head); the animation sizes, places and colours it."""
    colour = rgb_hex(force_color(0.0, arrows.threshold))
    shaft, head = arrow_nodes(name)
    vis[f"{shaft}/mesh"].set_object(
        mg.Cylinder(1.0, arrows.shaft_radius), mg.MeshPhongMaterial(color=colour)
    )
    vis[f"{head}/mesh"].set_object(
        Cone(arrows.head_length, arrows.head_radius), mg.MeshPhongMaterial(color=colour)
    )
    hidden = np.diag([HIDDEN_SCALE, HIDDEN_SCALE, HIDDEN_SCALE, 1.0])
    vis[shaft].set_transform(hidden)
    vis[head].set_transform(hidden)
