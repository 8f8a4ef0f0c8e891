"""Build a plant by name: ``"pinocchio"`` (ours) or ``"mujoco"`` (MuJoCo's engine)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from wbc.errors import InvalidInputError
from wbc.robot import Robot
from wbc.simulation.interface import PLANTS, EEForce, SimulatedPlant
from wbc.simulation.obstacle import Obstacle
from wbc.simulation.plant import Plant, PlantConfig


def make_plant(
    kind: str,
    robot: Robot,
    q0: np.ndarray,
    qdot0: np.ndarray | None = None,
    config: PlantConfig | None = None,
    obstacles: Sequence[Obstacle] = (),
    ee_force: EEForce | None = None,
) -> SimulatedPlant:
    """A plant of ``kind`` (one of :data:`~wbc.simulation.interface.PLANTS`).

    Both take the same arguments; the MuJoCo plant imports ``mujoco`` only when asked for.
    """
    if kind == "pinocchio":
        return Plant(robot, q0, qdot0, config, obstacles, ee_force)
    if kind == "mujoco":
        from wbc.simulation.mujoco_plant import MujocoPlant

        return MujocoPlant(robot, q0, qdot0, config, obstacles, ee_force)
    raise InvalidInputError(f"unknown plant {kind!r}; choose from {list(PLANTS)}")
