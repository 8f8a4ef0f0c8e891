"""The contact stiffness MuJoCo's ``solref``/``solimp`` give at the peak, measured (N/mm).

MuJoCo takes no force law: its soft contact's force per penetration scales with the effective
mass in touch (:mod:`wbc.simulation.soft_contact`), so the stiffness a setting gives is
measured in a run: the strongest contact force divided by MuJoCo's penetration at that
sub-step (:attr:`wbc.simulation.MujocoPlant.peak_contact`).

Each measurement is the collision experiment's strike (:mod:`wbc.scenarios.collision`: the
contact link at its impact speed, no reaction unless a contact admittance is given) against
one of the surfaces the MuJoCo plant uses:

* ``forearm``: the subject's forearm, held on its spring-damper, with
  :data:`wbc.scenarios.collision.FOREARM_SOFT` (fitted, see docs/mujoco.md);
* ``wall``: the same capsule, **fixed**, with MuJoCo's default ``solref``/``solimp`` — the
  stiff fixed surfaces (any :class:`wbc.simulation.Obstacle` without ``soft``).

For the Pinocchio plant the forearm's stiffness follows from its Hunt–Crossley law at the
paper's no-reaction peak (the damping term left out). ``python -m
wbc.scenarios.surface_stiffness`` prints the table of docs/mujoco.md.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from wbc.errors import InvalidInputError
from wbc.scenarios import collision
from wbc.scenarios.runner import LoopConfig, run_loop
from wbc.simulation import Obstacle, PlantConfig
from wbc.simulation.soft_contact import SoftContact

#: Time the strike is simulated after the planned impact (s): every peak comes within 60 ms.
AFTER_IMPACT = 0.15
SURFACES = ("forearm", "wall")


@dataclass(frozen=True)
class PeakStiffness:
    """The strongest contact of one MuJoCo strike and the stiffness there."""

    robot: str
    surface: str
    run: str
    solref: tuple[float, float]
    solimp: tuple[float, float, float, float, float]
    force: float  # N
    depth: float  # m, MuJoCo's penetration at the peak
    time: float  # s

    @property
    def stiffness(self) -> float:
        """Secant stiffness at the peak, N/mm."""
        return self.force / (self.depth * 1e3) if self.depth > 0.0 else float("nan")


def surface_obstacle(setup: collision.CollisionSetup, surface: str) -> Obstacle:
    """The forearm fitted to the paper's 67.78 N, or the same capsule fixed with defaults."""
    if surface not in SURFACES:
        raise InvalidInputError(f"unknown surface {surface!r}: choose from {SURFACES}")
    forearm = collision.forearm_obstacle(setup, forearm="paper-fit")  # the fitted one
    if surface == "wall":
        return replace(
            forearm, name="wall", mass=None, hold_stiffness=0.0, hold_damping=0.0, soft=None
        )
    return forearm


def measure(
    robot_name: str,
    surface: str,
    admittance: tuple[float, float] | None = None,
    method: str = "kkt",
) -> PeakStiffness:
    """One MuJoCo strike of ``robot_name``'s contact link on ``surface``.

    ``admittance``: ``(M_c kg, C_c N·s/m)`` of the paper's reaction, or ``None`` for none.
    """
    from wbc.simulation.mujoco_plant import MujocoPlant  # MuJoCo is optional: import on use

    robot = collision.load_arm(robot_name)
    arm = collision.arm_of(robot)
    setup = collision.collision_setup(robot, method, plant="mujoco")
    obstacle = surface_obstacle(setup, surface)
    plant = MujocoPlant(
        robot,
        arm.start_q,
        collision.initial_velocity(robot, method),
        PlantConfig(link_shape=arm.link_shape),
        obstacles=[obstacle],
    )
    react = admittance is not None
    m_c, c_c = admittance if admittance is not None else (1.0, 100.0)
    controller = collision.collision_controller(robot, method, react, m_c, c_c)
    loop = LoopConfig(duration=setup.impact_time + AFTER_IMPACT)
    run_loop(robot, controller, plant, loop, collision.task_inputs, {"robot": robot.name})
    force, depth, t = plant.peak_contact
    soft = obstacle.soft or SoftContact()
    run = "no reaction" if not react else f"reaction M_c={m_c:g}, C_c={c_c:g}"
    return PeakStiffness(robot_name, surface, run, soft.solref, soft.solimp, force, depth, t)


def hunt_crossley_forearm() -> tuple[float, float, float]:
    """``(depth mm, secant N/mm, tangent N/mm)`` of the Pinocchio plant's forearm at 67.78 N."""
    k, peak = collision.FOREARM_STIFFNESS, collision.PAPER_PEAK_NO_REACTION
    depth = (peak / k) ** (1.0 / collision.FOREARM_EXPONENT)
    tangent = collision.FOREARM_EXPONENT * k * depth ** (collision.FOREARM_EXPONENT - 1.0)
    return depth * 1e3, peak / (depth * 1e3), tangent / 1e3


def table(robots: tuple[str, ...] = ("planar4", "panda")) -> list[PeakStiffness]:
    """Every robot × surface without reaction, plus the planar forearm's two reaction runs."""
    rows = [measure(r, s) for r in robots for s in SURFACES]
    if "planar4" in robots:
        rows += [measure("planar4", "forearm", a) for a in collision.REACTION_SETS]
    return rows


def format_rows(rows: list[PeakStiffness]) -> str:
    """Markdown table of the measurements (what docs/mujoco.md shows)."""
    lines = [
        "| robot | surface | run | solref | solimp | peak (N) | depth (mm) | N/mm at the peak |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r.robot} | {r.surface} | {r.run} | {tuple(float(x) for x in r.solref)} | "
            f"{tuple(float(x) for x in r.solimp)} | {r.force:.2f} | {r.depth * 1e3:.2f} | "
            f"{r.stiffness:.2f} |"
        )
    return "\n".join(lines)


def main() -> None:
    rows = table()
    print(format_rows(rows))
    depth, secant, tangent = hunt_crossley_forearm()
    print(
        f"\npinocchio plant, Hunt–Crossley forearm k = {collision.FOREARM_STIFFNESS:g} "
        f"N/m^{collision.FOREARM_EXPONENT:g}: {collision.PAPER_PEAK_NO_REACTION} N at "
        f"{depth:.1f} mm -> {secant:.2f} N/mm secant, {tangent:.2f} N/mm tangent"
    )
    finite = all(np.isfinite(r.stiffness) for r in rows)
    if not finite:
        print("a run had no contact: its stiffness is nan")


if __name__ == "__main__":
    main()
