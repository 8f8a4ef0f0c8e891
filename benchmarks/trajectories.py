"""The test trajectory lives in :mod:`wbc.bench.trajectories`; this script summarises it per
robot (joint excursion, speeds, contact) so that its "slowly varying" claim can be checked.

Usage: ``.venv/bin/python benchmarks/trajectories.py [ROBOT ...]``.
"""

import sys

import numpy as np

from wbc import load_robot
from wbc.bench.suite import ROBOTS
from wbc.bench.trajectories import make_trajectory

if __name__ == "__main__":
    for name in sys.argv[1:] or ROBOTS:
        robot = load_robot(name)
        traj = make_trajectory(robot, ticks=2000)
        step = np.max(np.abs(np.diff(traj.q, axis=0)))
        print(
            f"{name}: {robot.nv} DOF, contact on {traj.contact_link} axes {traj.contact_axes}; "
            f"max |Δq| per tick {step:.2e} rad, max |q̇| {np.max(np.abs(traj.qdot)):.3f} rad/s, "
            f"max |ṗ_o| {np.max(np.abs(traj.v_task)):.3f}, max |ṗ_c| "
            f"{np.max(np.abs(traj.v_contact)):.3f}, force "
            f"{np.min(np.linalg.norm(traj.contact_force, axis=1)):.1f}–"
            f"{np.max(np.linalg.norm(traj.contact_force, axis=1)):.1f} N"
        )
