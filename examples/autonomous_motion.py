"""Autonomous point-to-point motion by variable stiffness (Section 3) on a kinematic plant.

Runs the 4-DOF planar arm to a goal 0.3 m away and prints the peak speed (≤ v_max), the
arrival time of each axis (together, Fig. 2) and the final error.

    python examples/autonomous_motion.py
"""

import numpy as np

import wbc

T = 1e-3


def main() -> None:
    robot = wbc.load_robot("planar4")
    config = wbc.ControllerConfig(period=T, v_max=0.25)
    controller = wbc.UnifiedController(robot, config)
    q, qdot = np.array([0.3, 0.6, 0.5, 0.4]), np.zeros(robot.nv)
    start = robot.ee_pose(q)
    goal = start + np.array([0.24, -0.18])
    speeds, positions = [], []
    for _ in range(3000):
        command = controller.step(q, qdot, mode="autonomous", target=goal)
        qdot = command.qdot
        q = q + T * qdot  # kinematic plant
        speeds.append(np.linalg.norm(command.ee_velocity))
        positions.append(robot.ee_pose(q))
    remaining = (np.array(positions) - goal) / (start - goal)
    arrival = [T * np.argmax(np.abs(remaining[:, i]) < 0.01) for i in range(2)]
    print(f"peak speed {max(speeds):.4f} m/s (v_max {config.v_max} m/s)")
    print(f"99 % of the way: x at {arrival[0]:.3f} s, y at {arrival[1]:.3f} s")
    print(f"final error {np.linalg.norm(positions[-1] - goal):.2e} m")


if __name__ == "__main__":
    main()
