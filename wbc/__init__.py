"""wbc: one variable-admittance law for cooperative motion, autonomous motion and contact
reaction, with the safety-priority solve in closed form and as a QP."""

from wbc.controller import (
    Command,
    Contact,
    ContactSafetyConfig,
    ControllerConfig,
    UnifiedController,
)
from wbc.estimation import ContactEstimate, ContactEstimator, EstimatorConfig
from wbc.robot import Robot, load_robot
from wbc.solvers import SafetyProblem, SafetyResult, make_solver, solve_safety_priority

__all__ = [
    "Command",
    "Contact",
    "ContactEstimate",
    "ContactEstimator",
    "ContactSafetyConfig",
    "ControllerConfig",
    "EstimatorConfig",
    "Robot",
    "SafetyProblem",
    "SafetyResult",
    "UnifiedController",
    "load_robot",
    "make_solver",
    "solve_safety_priority",
]
__version__ = "0.1.0"
