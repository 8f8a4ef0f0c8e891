"""``ControllerConfig.backend``: which code the controller's tick kernels run in.

``"python"`` is the readable reference. ``"compiled"`` gives the controller a
:class:`~wbc.compiled.robot_view.CompiledRobot` view (the tick's kinematics by the core) and
the core's ``kkt`` direct path as its solver's ``fast_solve`` hook
(:mod:`wbc.compiled.solver_hook`); everything else of the tick is the same Python code, so
every feature works on either backend. Where the core is not built, ``"compiled"`` runs the
Python reference and warns once (:class:`~wbc.compiled.loader.CoreMissingWarning`); the
controller's ``backend`` and every ``Command.backend`` say which ran.
"""

from __future__ import annotations

from wbc.compiled.loader import require_core
from wbc.errors import ConfigError

#: The backends a controller can run (``ControllerConfig.backend``).
PYTHON, COMPILED = "python", "compiled"


def effective_backend(requested: str) -> str:
    """The backend that will run: ``requested``, or ``"python"`` (warned) without the core."""
    if requested == COMPILED and require_core("ControllerConfig.backend='compiled'") is None:
        return PYTHON
    if requested not in (PYTHON, COMPILED):
        raise ConfigError(f"backend must be {PYTHON!r} or {COMPILED!r}, got {requested!r}")
    return requested
