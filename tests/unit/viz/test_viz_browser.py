"""The view in a real browser: headless Chromium renders the served page and the static page.

Each page is photographed at two animation times (``?t=``, the viewer's time hook); the
robot's purple last link and orange first link must be on screen (and absent from an empty
scene), and the last link must have moved between the two shots.
"""

from __future__ import annotations

import os
import socket
from pathlib import Path

import numpy as np
import pytest
from viz_logs import write_planar4_log

from wbc.viz.runlog import load_replay
from wbc.viz.screenshot import colour_mask, find_chromium, read_rgb, screenshot
from wbc.viz.server import MeshcatServer, write_static_page
from wbc.viz.view import ViewOptions, show

LINK4_PURPLE = (0.6, 0.3, 0.7)  # planar4.urdf's link colours
LINK1_ORANGE = (0.85, 0.45, 0.1)
TIMES = (0.2, 1.0)  # s: arm far from the forearm, then touching it


@pytest.fixture(scope="module")
def chromium() -> str:
    path = find_chromium()
    if path is None:
        if os.environ.get("CI") == "true":
            pytest.fail("headless Chromium is required in CI (apt-get install chromium)")
        pytest.skip("headless Chromium not installed")
    return path


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    """A loopback Meshcat server showing the synthetic run; shut down after the module."""
    tmp = tmp_path_factory.mktemp("served")
    log = load_replay(write_planar4_log(tmp / "run.npz"))
    server = MeshcatServer(port=free_port(), zmq_url=f"tcp://127.0.0.1:{free_port()}")
    try:
        vis = server.visualizer()
        show(vis, log, ViewOptions())
        page = write_static_page(vis, tmp / "view.html")
        yield server, page, tmp
    finally:
        server.close()
    assert not server.alive()


def robot_pixels(png: Path) -> tuple[np.ndarray, int]:
    rgb = read_rgb(png)
    return colour_mask(rgb, LINK4_PURPLE), int(colour_mask(rgb, LINK1_ORANGE).sum())


def assert_two_poses(url_of, tmp: Path, chromium: str, tag: str) -> None:
    masks = []
    for t in TIMES:
        png = screenshot(url_of(t), tmp / f"{tag}_{t}.png", chromium=chromium)
        purple, orange = robot_pixels(png)
        assert purple.sum() > 400, f"{tag} t={t}: last link not visible ({purple.sum()} px)"
        assert orange > 400, f"{tag} t={t}: first link not visible ({orange} px)"
        masks.append(purple)
    centroids = [np.argwhere(m).mean(axis=0) for m in masks]
    moved = float(np.linalg.norm(centroids[1] - centroids[0]))
    overlap = (masks[0] & masks[1]).sum() / min(masks[0].sum(), masks[1].sum())
    assert moved > 40.0, f"{tag}: the last link moved only {moved:.1f} px between the shots"
    assert overlap < 0.5, f"{tag}: the two shots show the same pose (overlap {overlap:.2f})"


def test_empty_scene_has_no_robot_pixels(chromium, tmp_path):
    with MeshcatServer(port=free_port(), zmq_url=f"tcp://127.0.0.1:{free_port()}") as server:
        png = screenshot(server.web_url, tmp_path / "empty.png", chromium=chromium)
    purple, orange = robot_pixels(png)
    assert purple.sum() < 50 and orange < 50


def test_served_page_shows_the_arm_moving(chromium, served):
    server, _, tmp = served
    assert server.web_url.startswith("http://127.0.0.1:") and server.web_url.endswith("/static/")
    assert_two_poses(lambda t: f"{server.web_url}?t={t}", tmp, chromium, "served")


def test_static_page_shows_the_arm_moving_without_a_server(chromium, served):
    _, page, tmp = served
    assert_two_poses(lambda t: f"{page.as_uri()}?t={t}", tmp, chromium, "static")


def test_force_arrow_turns_red_at_the_impact(chromium, served):
    """At the impact (~68 N, over the 50 N threshold) a red arrow is drawn; before, none."""
    _, page, tmp = served
    red = []
    for t in TIMES:
        png = screenshot(f"{page.as_uri()}?t={t}", tmp / f"arrow_{t}.png", chromium=chromium)
        red.append(int(colour_mask(read_rgb(png), (0.9, 0.1, 0.1), hue_tol_deg=8.0).sum()))
    # Before the impact only the thin red x axis of Meshcat's world frame matches.
    assert red[1] > 300 and red[1] > 8 * red[0], red
