"""The simulated plant: forward dynamics, capsule contacts, force sensing, logs.

The plant is not the controller (docs/conventions.md §6). :class:`SimulatedPlant` is what the
scenario runner drives (:mod:`~wbc.simulation.interface`) and :func:`make_plant` builds one by name:
:class:`Plant` integrates a velocity-servoed arm with Pinocchio at a finer step than the control
period, :mod:`~wbc.simulation.contact_model` gives the Hunt–Crossley force between link capsules and
:class:`Obstacle` capsules, :class:`MujocoPlant` runs the same arm in MuJoCo, :class:`ForceSensor`
turns true forces into the controller's ``wbc.Contact`` readings and :class:`RunLog` records each
run as an ``.npz``.
"""

from wbc.simulation.contact_model import CapsuleContact, HuntCrossley, capsule_contact
from wbc.simulation.factory import make_plant
from wbc.simulation.geometry import Capsule, LinkGeometry, closest_points_segments
from wbc.simulation.interface import PLANTS, LinkForce, SimulatedPlant, TickResult
from wbc.simulation.log import REQUIRED_KEYS, RunLog, load_log
from wbc.simulation.obstacle import Obstacle, ObstacleState
from wbc.simulation.plant import Plant, PlantConfig
from wbc.simulation.sensor import ForceSensor, SensorConfig

__all__ = [
    "PLANTS",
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
    "SimulatedPlant",
    "TickResult",
    "capsule_contact",
    "closest_points_segments",
    "load_log",
    "make_plant",
]
