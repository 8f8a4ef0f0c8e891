"""The exceptions wbc raises on bad input, so that a caller can catch ours and only ours.

Every class derives from :class:`WbcError`, which derives from :class:`ValueError`: code that
catches ``ValueError`` (the documented contract of every public function: bad input is a clear
``ValueError``, never a silent NaN) keeps working, and code that wants to tell wbc's errors
from anyone else's catches :class:`WbcError` or one of its children.

This module imports nothing, so every layer of the package may raise these.
"""

from __future__ import annotations

__all__ = [
    "ConfigError",
    "InvalidInputError",
    "RobotModelError",
    "SolverError",
    "UnsupportedRobotError",
    "WbcError",
]


class WbcError(ValueError):
    """Base class of every error wbc raises deliberately."""


class InvalidInputError(WbcError):
    """A per-call input is unusable: wrong shape, NaN or inf, out of range, wrong type.

    Raised by :class:`wbc.Contact`, :class:`wbc.SafetyProblem` and the controller's tick; the
    object that raised it is left exactly as it was.
    """


class ConfigError(WbcError):
    """A configuration value is invalid (raised when the configuration object is built)."""


class RobotModelError(WbcError):
    """A robot cannot be loaded, or a name looked up in its model does not exist
    (unknown robot, missing URDF, unknown EE frame or link)."""


class UnsupportedRobotError(RobotModelError):
    """A scenario does not run on the robot asked for (its set-up is written for other arms).

    ``wbc reproduce all --robot R`` skips such scenarios with one line instead of stopping.
    """


class SolverError(WbcError):
    """A solve method cannot be built or run as asked (unknown method, invalid options)."""
