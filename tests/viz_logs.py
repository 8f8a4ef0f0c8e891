"""Synthetic run logs for the viewer tests: a kinematic planar4 motion that hits a forearm.

The arm swings toward a vertical forearm capsule, touches it at ``t = 1 s`` and swings back.
The obstacle force is a Hunt–Crossley-like ``k δ^1.5`` from the penetration ``δ`` of link 2's
tip segment into the capsule, so the force, its point and the poses agree.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from wbc.robot_loading import load_robot
from wbc.simulation.geometry import closest_points_segments

Q_START = np.array([0.9, -0.6, -0.5, -0.4])
Q_HIT = np.array([0.2, 0.5, 0.3, 0.2])
LINK_RADIUS = 0.04
FOREARM_RADIUS = 0.05
PENETRATION = 0.01
PEAK_FORCE = 67.78  # N, the paper's no-reaction peak


def planar4_trajectory(t: np.ndarray) -> np.ndarray:
    """``q(t)``: ``Q_START`` at 0 s, ``Q_HIT`` at 1 s, back to ``Q_START`` at 2 s."""
    s = np.sin(0.5 * np.pi * t) ** 2
    return Q_START + np.outer(s, Q_HIT - Q_START)


def write_planar4_log(path: Path, dt: float = 0.002, optional: bool = True) -> Path:
    """Write the log; ``optional=False`` leaves out every key the viewer can do without."""
    robot = load_robot("planar4")
    t = np.arange(0.0, 2.0 + 0.5 * dt, dt)
    q = planar4_trajectory(t)
    qdot = np.gradient(q, dt, axis=0)
    hit = robot.equivalent_point(2, q=Q_HIT)
    prev = robot.equivalent_point(2, q=planar4_trajectory(np.array([0.9]))[0])
    direction = (hit - prev) / np.linalg.norm(hit - prev)
    centre = hit + direction * (FOREARM_RADIUS + LINK_RADIUS - PENETRATION)
    p0, p1 = centre - [0, 0, 0.12], centre + [0, 0, 0.12]
    ee_pos, ee_vel = np.zeros((len(t), 3)), np.zeros((len(t), 3))
    depth, normal, point = np.zeros(len(t)), np.zeros((len(t), 3)), np.zeros((len(t), 3))
    for k, qk in enumerate(q):
        robot.update(qk)
        ee_pos[k] = robot.ee_position()
        ee_vel[k, :2] = robot.ee_jacobian() @ qdot[k]
        a0, a1 = robot.data.oMi[2].translation, robot.equivalent_point(2)
        on_link, on_axis, _, _ = closest_points_segments(a0, a1, p0, p1)
        gap = np.linalg.norm(on_link - on_axis)
        depth[k] = max(FOREARM_RADIUS + LINK_RADIUS - gap, 0.0)
        normal[k] = (on_link - on_axis) / gap
        point[k] = on_link
    # Stiffness chosen so that the deepest penetration gives the peak force.
    force = PEAK_FORCE * (depth / depth.max())[:, None] ** 1.5 * normal
    active = np.linalg.norm(force, axis=1) > 0
    mode = (t < 1.0).astype(int)  # autonomous toward the target, then hand guided
    hand = np.where((t >= 1.2)[:, None], np.array([-20.0, 5.0, 0.0]), 0.0)
    meta = {
        "robot": "planar4",
        "scenario": "synthetic",
        "run": "viewer-test",
        "contact_link": 2,
    }
    arrays = {"t": t, "q": q, "meta": None}
    if optional:
        meta |= {
            "obstacle": {"p0": p0.tolist(), "p1": p1.tolist(), "radius": FOREARM_RADIUS},
            "target": robot.ee_position(Q_HIT).tolist(),
        }
        arrays |= {
            "qdot": qdot,
            "qdot_cmd": qdot,
            "ee_pos": ee_pos,
            "ee_vel": ee_vel,
            "contact_force": force,
            "contact_active": active,
            "mode": mode,
            "ee_force": hand,
            "contact_point": point,
        }
    arrays["meta"] = np.array(json.dumps(meta))
    np.savez(path, **arrays)
    return path
