"""What the view sends to Meshcat: the scene tree, the animation tracks, the log checks.

A fake window records every lowered command the real ``meshcat.Visualizer`` would send, so
the tests read exactly what a browser would receive.
"""

from __future__ import annotations

import json

import meshcat
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from viz_logs import FOREARM_RADIUS, LINK_RADIUS, write_planar4_log

from wbc.cli import main as cli_main
from wbc.robot_loading import load_robot
from wbc.viz.animation import (
    ANIMATION_NODE,
    PlaybackConfig,
    build_animation,
    contact_point,
    frame_times,
    peak_indices,
    send_animation,
)
from wbc.viz.geometry import HIDDEN_SCALE, ArrowStyle, arrow_transforms, force_color
from wbc.viz.runlog import load_replay, replay_from_arrays
from wbc.viz.scene import build_scene


class RecordingWindow:
    """Stands in for ``meshcat.visualizer.ViewerWindow``: keeps the lowered commands."""

    def __init__(self) -> None:
        self.commands: list[dict] = []

    def send(self, command) -> None:
        self.commands.append(command.lower())

    def of(self, kind: str) -> dict[str, dict]:
        return {c["path"]: c for c in self.commands if c["type"] == kind}


def recording_visualizer() -> tuple[meshcat.Visualizer, RecordingWindow]:
    window = RecordingWindow()
    return meshcat.Visualizer(window=window), window


@pytest.fixture(scope="module")
def planar_log(tmp_path_factory):
    return load_replay(write_planar4_log(tmp_path_factory.mktemp("log") / "run.npz"))


def tracks_of(animation_cmd: dict) -> dict[tuple[str, str], np.ndarray]:
    """``(path, property) → values per frame`` from a lowered ``set_animation``."""
    out = {}
    for entry in animation_cmd["animations"]:
        for track in entry["clip"]["tracks"]:
            out[(entry["path"], track["name"])] = np.array([k["value"] for k in track["keys"]])
    return out


def shown(planar_log, config=None):
    robot = load_robot("planar4")
    vis, window = recording_visualizer()
    scene = build_scene(vis, robot, planar_log)
    send_animation(vis, build_animation(vis, robot, planar_log, scene, config))
    return robot, scene, window


def test_scene_tree_holds_links_obstacle_target_trace_and_arrows(planar_log):
    _, scene, window = shown(planar_log)
    objects = window.of("set_object")
    for link in ("base_link", "link1", "link2", "link3", "link4"):
        assert f"/meshcat/wbc/robot/{link}_0/mesh" in objects
    cylinder = objects["/meshcat/wbc/obstacle/0/cylinder"]["object"]["geometries"][0]
    assert cylinder["type"] == "CylinderGeometry"
    assert cylinder["radiusTop"] == pytest.approx(FOREARM_RADIUS)
    for cap in ("cap0", "cap1"):
        sphere = objects[f"/meshcat/wbc/obstacle/0/{cap}"]["object"]["geometries"][0]
        assert sphere["radius"] == pytest.approx(FOREARM_RADIUS)
    assert "/meshcat/wbc/target/mesh" in objects
    trace = objects["/meshcat/wbc/ee_trace"]["object"]["object"]
    assert trace["type"] == "Line"
    for name in ("ee", "contact"):
        kinds = {
            objects[f"/meshcat/wbc/forces/{name}/{part}/mesh"]["object"]["geometries"][0]["type"]
            for part in ("shaft", "head")
        }
        assert kinds == {"CylinderGeometry", "ConeGeometry"}
    assert scene.obstacles == 1 and scene.has_target
    # The animation comes last, on its own node, so replays load objects first.
    assert window.commands[-1]["type"] == "set_animation"
    assert window.commands[-1]["path"] == ANIMATION_NODE


def test_obstacle_cylinder_spans_the_capsule_axis(planar_log):
    _, _, window = shown(planar_log)
    ob = planar_log.obstacle
    M = np.array(window.of("set_transform")["/meshcat/wbc/obstacle/0/cylinder"]["matrix"])
    M = M.reshape(4, 4).T  # Meshcat sends column-major
    np.testing.assert_allclose(M[:3, 3], 0.5 * (ob.a + ob.b), atol=1e-12)
    axis = M[:3, 1]  # the unit cylinder's y axis, scaled to the capsule's length
    np.testing.assert_allclose(axis, ob.b - ob.a, atol=1e-12)


def test_contact_arrow_length_follows_the_logged_force(planar_log):
    _, scene, window = shown(planar_log)
    tracks = tracks_of(window.commands[-1])
    scale = tracks[("/meshcat/wbc/forces/contact/shaft", ".scale")][:, 1]
    times, fps = frame_times(planar_log.t, PlaybackConfig())
    magnitude = np.linalg.norm(planar_log.contact_force, axis=1)
    j = peak_indices(planar_log.t, times, magnitude, 1.0 / fps)
    style = scene.style.arrows
    expected = np.where(magnitude[j] >= style.min_force, style.metres_per_newton * magnitude[j], 0)
    drawn = np.where(scale > 10 * HIDDEN_SCALE, scale, 0.0)
    np.testing.assert_allclose(drawn, expected, rtol=1e-9, atol=1e-12)
    # The largest drawn arrow is the logged peak (67.78 N), not a neighbouring frame's force.
    assert drawn.max() == pytest.approx(style.metres_per_newton * magnitude.max())
    assert drawn[0] == 0.0  # no contact at the start
    colours = tracks[("/meshcat/wbc/forces/contact/shaft/mesh/<object>", ".material.color")]
    np.testing.assert_allclose(colours[np.argmax(drawn)], force_color(magnitude.max()))


def test_target_shown_only_in_autonomous_frames(planar_log):
    _, _, window = shown(planar_log)
    scale = tracks_of(window.commands[-1])[("/meshcat/wbc/target", ".scale")][:, 0]
    times, _ = frame_times(planar_log.t, PlaybackConfig())
    autonomous = times < 1.0 - 1e-9  # the synthetic run is autonomous until 1 s
    assert np.all(scale[autonomous] == 1.0)
    assert np.all(scale[~autonomous] == HIDDEN_SCALE)


def test_speed_changes_the_number_of_frames_not_the_shown_span(planar_log):
    t = planar_log.t
    real, fps = frame_times(t, PlaybackConfig(speed=1.0, fps=50.0))
    fast, _ = frame_times(t, PlaybackConfig(speed=2.0, fps=50.0))
    assert fps == 50.0
    assert len(real) == 101 and len(fast) == 51  # 2 s at 50 fps, at 1× then 2×
    assert real[-1] == pytest.approx(t[-1]) and fast[-1] == pytest.approx(t[-1])
    # Never finer than the log itself: 2 ms ticks at 0.01× would repeat ticks.
    _, slow_fps = frame_times(t, PlaybackConfig(speed=0.01, fps=60.0))
    assert slow_fps == pytest.approx(0.01 / 0.002)


@settings(max_examples=40)
@given(
    st.lists(st.floats(-200, 200), min_size=3, max_size=3),
    st.lists(st.floats(-2, 2), min_size=3, max_size=3),
)
def test_arrow_starts_at_the_point_and_points_along_the_force(force, point):
    force, point = np.array(force), np.array(point)
    style = ArrowStyle()
    shaft, head, length = arrow_transforms(point, force, style)
    magnitude = np.linalg.norm(force)
    tail = (shaft @ [0.0, -0.5, 0.0, 1.0])[:3]
    tip = (shaft @ [0.0, 0.5, 0.0, 1.0])[:3]
    if magnitude < style.min_force:
        assert length == 0.0  # collapsed to a point-sized speck
        assert np.allclose(tail, point, atol=1e-5) and np.allclose(tip, point, atol=1e-5)
        return
    assert length == pytest.approx(style.metres_per_newton * magnitude)
    np.testing.assert_allclose(tail, point, atol=1e-9)
    np.testing.assert_allclose(tip - tail, force * style.metres_per_newton, atol=1e-9)
    np.testing.assert_allclose(head[:3, 1], force / magnitude, atol=1e-9)
    np.testing.assert_allclose(head[:3, :3].T @ head[:3, :3], np.eye(3), atol=1e-9)


def test_force_colour_goes_green_to_red_at_the_pain_threshold():
    redness = [force_color(f)[0] - force_color(f)[1] for f in np.linspace(0, 50, 11)]
    assert np.all(np.diff(redness) > 0)
    assert force_color(0)[1] > 0.7 > force_color(0)[0]
    np.testing.assert_allclose(force_color(50), force_color(500))
    assert force_color(50)[0] > 0.85 and force_color(50)[1] < 0.15


def test_one_tick_spike_is_never_skipped_by_the_frames():
    t = np.arange(0, 1.0, 0.001)
    magnitude = np.zeros_like(t)
    magnitude[517] = 80.0
    times, fps = frame_times(t, PlaybackConfig(fps=60.0))
    j = peak_indices(t, times, magnitude, 1.0 / fps)
    assert 517 in j and np.count_nonzero(magnitude[j]) == 1


def test_contact_point_estimated_on_link2_at_the_forearm(planar_log, tmp_path):
    """Without a logged ``contact_point`` the arrow sits where link 2 meets the forearm."""
    with np.load(write_planar4_log(tmp_path / "run.npz")) as npz:
        arrays = {k: npz[k] for k in npz.files if k != "contact_point"}
    log = replay_from_arrays(arrays, json.loads(str(arrays["meta"])))
    robot = load_robot("planar4")
    k = int(np.argmax(np.linalg.norm(log.contact_force, axis=1)))
    p = contact_point(robot, log, k)
    np.testing.assert_allclose(p, planar_log.contact_point[k], atol=1e-9)
    ob = log.obstacle
    axis_point = ob.a + np.clip((p - ob.a) @ (ob.b - ob.a) / np.sum((ob.b - ob.a) ** 2), 0, 1) * (
        ob.b - ob.a
    )
    assert np.linalg.norm(p - axis_point) < FOREARM_RADIUS + LINK_RADIUS


def test_log_without_optional_keys_still_builds_a_scene(tmp_path):
    log = load_replay(write_planar4_log(tmp_path / "bare.npz", optional=False))
    assert log.obstacle is None and log.target is None and not log.contact_active.any()
    robot = load_robot("planar4")
    vis, window = recording_visualizer()
    scene = build_scene(vis, robot, log)
    send_animation(vis, build_animation(vis, robot, log, scene))
    assert scene.obstacles == 0 and not scene.has_target
    scale = tracks_of(window.commands[-1])[("/meshcat/wbc/forces/contact/shaft", ".scale")]
    assert np.all(scale == HIDDEN_SCALE)


def test_panda_scene_loads_its_meshes():
    robot = load_robot("panda")
    t = np.linspace(0, 0.1, 6)
    q = robot.neutral() + np.outer(t, np.full(robot.nv, 0.5))
    log = replay_from_arrays({"t": t, "q": q}, {"robot": "panda"})
    vis, window = recording_visualizer()
    scene = build_scene(vis, robot, log)
    send_animation(vis, build_animation(vis, robot, log, scene))
    sent = {c["path"] for c in window.commands}
    for i in range(8):
        assert any(p.startswith(f"/meshcat/wbc/robot/panda_link{i}_") for p in sent), i
    tracks = tracks_of(window.commands[-1])
    link7 = [v for (p, n), v in tracks.items() if "panda_link7" in p and n == ".position"][0]
    assert np.linalg.norm(link7[-1] - link7[0]) > 0.01  # the animation moves the arm


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda a, m: a.__setitem__("q", np.full_like(a["q"], np.nan)), "finite"),
        (lambda a, m: a.__setitem__("q", a["q"][:, :3]), "joints"),
        (lambda a, m: m.pop("robot"), "robot"),
        (lambda a, m: a.__setitem__("t", a["t"][::-1]), "non-decreasing"),
        (lambda a, m: m["obstacle"].__setitem__("radius", -1.0), "radius"),
    ],
)
def test_bad_logs_raise_clear_errors(tmp_path, change, message):
    with np.load(write_planar4_log(tmp_path / "run.npz")) as npz:
        arrays = {k: npz[k] for k in npz.files}
    meta = json.loads(str(arrays["meta"]))
    change(arrays, meta)
    with pytest.raises(ValueError, match=message):
        log = replay_from_arrays(arrays, meta)
        build_scene(recording_visualizer()[0], load_robot("planar4"), log)


def test_cli_writes_a_static_page_and_rejects_a_missing_log(tmp_path, capsys):
    log = write_planar4_log(tmp_path / "run.npz")
    out = tmp_path / "view.html"
    assert cli_main(["view", str(log), "--html", str(out), "--no-open"]) == 0
    html = out.read_text()
    # One base64 msgpack command per node, the scene's and the animation's.
    assert html.count('fetch("data:application/octet-binary;base64,') > 20
    assert "URLSearchParams" in html  # the ?t= time hook
    assert cli_main(["view", str(tmp_path / "nope.npz"), "--no-open"]) == 2
    assert "not found" in capsys.readouterr().err


def test_view_of_a_scenario_name_runs_it_and_writes_the_page(tmp_path):
    from wbc.cli import main

    page = tmp_path / "collision.html"
    assert main(["view", "collision", "--html", str(page), "--no-open"]) == 0
    html = page.read_text()
    assert "<html" in html.lower() and len(html) > 10_000  # the animation is embedded


def test_view_of_an_unknown_name_is_a_clear_error(capsys):
    from wbc.cli import main

    assert main(["view", "no-such-scenario-or-log"]) == 2
    assert "neither a run log" in capsys.readouterr().err


@pytest.mark.parametrize("name", ["planar4", "panda"])
def test_camera_frames_the_whole_arm_over_the_whole_run(name):
    from wbc.viz.scene import CAMERA_FOV_DEG, camera_position, run_points, scene_offset

    robot = load_robot(name)
    t = np.linspace(0.0, 2.0, 41)
    sweep = np.outer(np.sin(np.pi * t / 2.0), np.linspace(0.6, -0.6, robot.nv))
    log = replay_from_arrays({"t": t, "q": robot.neutral() + sweep}, {"robot": name})
    ee = np.array([robot.ee_position(q) for q in log.q])
    offset = scene_offset(robot, log, ee)
    cam = np.array(camera_position(robot, log, ee, offset))
    eye = np.array([cam[0], -cam[2], cam[1]])  # Meshcat's Y-up camera frame → Z-up world
    # Every joint origin of every pose, seen from the eye, is inside the vertical field of
    # view around the line of sight to the origin (the orbit target) — with a margin.
    points = run_points(robot, log, ee) + offset
    rays = points - eye
    cosines = rays @ (-eye) / (np.linalg.norm(rays, axis=1) * np.linalg.norm(eye))
    assert np.degrees(np.arccos(cosines.clip(-1, 1))).max() < 0.9 * CAMERA_FOV_DEG / 2
    if name == "panda":  # the arm stands ~1 m tall: its height is centred, not kept
        assert offset[2] < -0.2


@pytest.mark.parametrize("plant", ["pinocchio", "mujoco"])
def test_view_replays_a_collision_log_from_either_plant(plant, tmp_path):
    from wbc.scenarios import collision

    robot = load_robot("planar4")
    setup = collision.collision_setup(robot, plant=plant)
    path = collision.simulate_run(
        robot, setup, "no_reaction", False, after_impact=0.05, plant_kind=plant
    ).save(tmp_path / "run.npz")
    log = load_replay(path)
    assert log.meta["plant"] == plant
    vis, window = recording_visualizer()
    scene = build_scene(vis, robot, log)
    send_animation(vis, build_animation(vis, robot, log, scene))
    assert scene.obstacles == 1
    scale = tracks_of(window.commands[-1])[("/meshcat/wbc/forces/contact/shaft", ".scale")]
    assert scale.max() > 0.1  # the contact arrow is drawn once the forearm is hit
