"""Sensorless contact estimation: a momentum observer on the joint torques, isolation of the
touched link, identification of the force and the point on its capsule (``docs/estimation.md``).
"""

from wbc.estimation.drift import DEFAULT_BASELINE_TIME, ResidualBaseline
from wbc.estimation.estimator import (
    DEFAULT_GAIN,
    ContactEstimate,
    ContactEstimator,
    EstimatorConfig,
)
from wbc.estimation.identification import Identification, identify_contact
from wbc.estimation.isolation import ContactDetector, isolate_link
from wbc.estimation.observer import MomentumObserver
from wbc.estimation.rehearsal import (
    RehearsalLog,
    Touch,
    default_gravity,
    rehearse,
    sinusoid_reference,
)
from wbc.estimation.sensing import ModelMismatch, TorqueNoise, mismatch_corners
from wbc.estimation.thresholds import (
    CALIBRATED_DRIFT_THRESHOLDS,
    CALIBRATED_THRESHOLDS,
    MASS_ERROR_LEVELS,
    calibrate_thresholds,
    default_thresholds,
)

__all__ = [
    "CALIBRATED_DRIFT_THRESHOLDS",
    "CALIBRATED_THRESHOLDS",
    "DEFAULT_BASELINE_TIME",
    "DEFAULT_GAIN",
    "MASS_ERROR_LEVELS",
    "ContactDetector",
    "ContactEstimate",
    "ContactEstimator",
    "EstimatorConfig",
    "Identification",
    "ModelMismatch",
    "MomentumObserver",
    "RehearsalLog",
    "ResidualBaseline",
    "TorqueNoise",
    "Touch",
    "calibrate_thresholds",
    "default_gravity",
    "default_thresholds",
    "identify_contact",
    "isolate_link",
    "mismatch_corners",
    "rehearse",
    "sinusoid_reference",
]
