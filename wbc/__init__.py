"""wbc: one variable-admittance law for cooperative motion, autonomous motion and contact
reaction, with the safety-priority solve in closed form and as a QP."""

from wbc.contact import Contact
from wbc.controller import (
    Command,
    ContactSafetyConfig,
    ControllerConfig,
    UnifiedController,
    load_config,
    save_config,
)
from wbc.errors import ConfigError, InvalidInputError, RobotModelError, SolverError, WbcError
from wbc.estimation import ContactEstimate, ContactEstimator, EstimatorConfig
from wbc.robot import Robot
from wbc.robot_loading import load_robot
from wbc.solvers import SafetyProblem, SafetyResult, make_solver, solve_safety_priority

__all__ = [
    "Command",
    "ConfigError",
    "Contact",
    "ContactEstimate",
    "ContactEstimator",
    "ContactSafetyConfig",
    "ControllerConfig",
    "EstimatorConfig",
    "InvalidInputError",
    "Robot",
    "RobotModelError",
    "SafetyProblem",
    "SafetyResult",
    "SolverError",
    "UnifiedController",
    "WbcError",
    "load_config",
    "load_robot",
    "make_solver",
    "save_config",
    "solve_safety_priority",
]
__version__ = "0.1.0"
