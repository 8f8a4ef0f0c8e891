"""The simulated plant: Pinocchio forward dynamics, capsule contacts, force sensing, logs.

The plant is not the controller (docs/conventions.md §6): :class:`Plant` integrates a
velocity-servoed arm at a finer step than the control period, :mod:`~wbc.simulation.contact_model`
gives the Hunt–Crossley force between link capsules and :class:`Obstacle` capsules,
:class:`ForceSensor` turns true forces into the controller's ``wbc.Contact`` readings and
:class:`RunLog` records each run as an ``.npz``.
"""

from wbc.simulation.contact_model import CapsuleContact, HuntCrossley, capsule_contact
from wbc.simulation.geometry import Capsule, LinkGeometry, closest_points_segments
from wbc.simulation.log import REQUIRED_KEYS, RunLog, load_log
from wbc.simulation.obstacle import Obstacle, ObstacleState
from wbc.simulation.plant import LinkForce, Plant, PlantConfig, TickResult
from wbc.simulation.sensor import ForceSensor, SensorConfig

__all__ = [
    "REQUIRED_KEYS",
    "Capsule",
    "CapsuleContact",
    "ForceSensor",
    "HuntCrossley",
    "LinkForce",
    "LinkGeometry",
    "Obstacle",
    "ObstacleState",
    "Plant",
    "PlantConfig",
    "RunLog",
    "SensorConfig",
    "TickResult",
    "capsule_contact",
    "closest_points_segments",
    "load_log",
]
