"""ISO/TS 15066 power and force limiting: the body model and the robot's effective mass."""

from wbc.safety.body_model import BODY_MODEL, DEFAULT_REGION, BodyRegion, body_region
from wbc.safety.effective_mass import (
    effective_mass,
    mobility,
    point_linear_jacobian,
    predicted_peak_force,
    reduced_mass,
    speed_limit,
    worst_case_effective_mass,
)

__all__ = [
    "BODY_MODEL",
    "DEFAULT_REGION",
    "BodyRegion",
    "body_region",
    "effective_mass",
    "mobility",
    "point_linear_jacobian",
    "predicted_peak_force",
    "reduced_mass",
    "speed_limit",
    "worst_case_effective_mass",
]
