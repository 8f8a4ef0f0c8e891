"""The contact stiffness each plant gives the forearm at the peak of the collision runs (N/mm).

MuJoCo takes ``solref``/``solimp``, not a force law, so the stiffness they give depends on the
effective mass in touch and is measured here: the strongest contact force of each run divided
by MuJoCo's penetration at that sub-step. For the Pinocchio plant it follows from the
Hunt–Crossley law at the no-reaction peak force (the damping term left out).

    PYTHONPATH=. python examples/mujoco_contact_stiffness.py
"""

from __future__ import annotations

import wbc
from wbc.scenarios import collision
from wbc.scenarios.runner import LoopConfig, run_loop
from wbc.simulation import make_plant


def main() -> None:
    robot = wbc.load_robot("planar4")
    setup = collision.collision_setup(robot, plant="mujoco")
    soft = collision.FOREARM_SOFT
    print(f"forearm in MuJoCo: solref={soft.solref}, solimp={soft.solimp}")
    runs = [("no_reaction", False, 1.0, 100.0)] + [
        (f"reaction_{i}", True, m, c) for i, (m, c) in enumerate(collision.REACTION_SETS, 1)
    ]
    for name, react, m_c, c_c in runs:
        plant = make_plant(
            "mujoco",
            robot,
            collision.START_Q,
            collision._initial_velocity(robot, "kkt"),
            obstacles=[collision.forearm_obstacle(setup)],
        )
        controller = collision._controller(robot, "kkt", react, m_c, c_c)
        run_loop(
            robot,
            controller,
            plant,
            LoopConfig(duration=setup.impact_time + 0.2),
            collision._inputs,
            {"robot": robot.name},
        )
        force, depth, t = plant.peak_contact
        print(
            f"mujoco {name:12s} peak {force:6.2f} N at {depth * 1e3:5.2f} mm "
            f"-> {force / (depth * 1e3):.2f} N/mm (t = {t:.4f} s)"
        )
    k, peak = collision.FOREARM_STIFFNESS, collision.PAPER_PEAK_NO_REACTION
    depth = (peak / k) ** (2 / 3)
    print(
        f"pinocchio    Hunt–Crossley k = {k:g} N/m^1.5: {peak} N at {depth * 1e3:.1f} mm -> "
        f"{peak / (depth * 1e3):.2f} N/mm secant, {1.5 * k * depth**0.5 / 1e3:.2f} N/mm "
        "tangent"
    )


if __name__ == "__main__":
    main()
