"""Contact reaction (Section 4) while the EE keeps its task, on a kinematic plant.

The EE is asked to move at 0.3 m/s along x; a push of 20 N on link 2 (at the joint joining
links 2 and 3, the paper's equivalent point) lasts 0.15 s. The contact point renders the
contact admittance exactly (residual printed) while the two joints downstream keep the EE
task; after the push the contact is released and the task continues.

    python examples/contact_reaction.py
"""

import numpy as np

import wbc

T = 1e-3


def main(method: str = "kkt") -> None:
    robot = wbc.load_robot("planar4")
    config = wbc.ControllerConfig(period=T, contact_mass=1.0, contact_damping=100.0, method=method)
    controller = wbc.UnifiedController(robot, config)
    q, qdot = np.array([0.3, 0.6, 0.5, 0.4]), np.zeros(robot.nv)
    task = np.array([0.3, 0.0])
    for k in range(600):
        pushing = 100 <= k < 250
        contacts = [wbc.Contact("link2", [0.0, 20.0, 0.0])] if pushing else []
        command = controller.step(q, qdot, contacts=contacts, task_velocity=task)
        if k % 50 == 0:
            state = command.contacts[0] if command.contacts else None
            print(
                f"t={k * T:.2f} s  contact={'yes' if state else 'no ':3s}  "
                f"v_c={np.round(state.velocity, 3) if state else '-'}  "
                f"contact residual={command.solve.contact_residual:.1e}  "
                f"EE error={command.solve.task_residual:.1e}  ({command.solve.status})"
            )
        qdot = command.qdot
        q = q + T * qdot


if __name__ == "__main__":
    main()
