"""Optional dependencies: imported on first use, with a message that names the extra.

The core (``import wbc``, :func:`wbc.load_robot`, the controller with the ``kkt`` and
``paper`` methods) needs only NumPy, SciPy and Pinocchio. The rest is optional:

======================  ==============================  ===================================
extra                   packages                        what needs them
======================  ==============================  ===================================
``qp``                  osqp, proxsuite, qpsolvers      the ``osqp``/``proxsuite``/
                                                        ``qpsolvers:<backend>`` methods
``sim``                 matplotlib, tqdm                ``wbc reproduce`` (plots, progress)
``viz``                 meshcat                         ``wbc view``, :mod:`wbc.viz`
``bench``               pin-pink, extra QP backends     ``wbc bench``
======================  ==============================  ===================================
"""

from __future__ import annotations

import importlib
from types import ModuleType

#: The extra that provides each optional top-level module.
EXTRAS: dict[str, str] = {
    "osqp": "qp",
    "proxsuite": "qp",
    "qpsolvers": "qp",
    "matplotlib": "sim",
    "tqdm": "sim",
    "mujoco": "sim",
    "meshcat": "viz",
    "pink": "bench",
}


#: pip names of optional modules that no extra provides (the module name differs).
PIP_NAMES: dict[str, str] = {"yaml": "pyyaml"}


class MissingDependencyError(ImportError):
    """An optional dependency is not installed; the message says which extra provides it."""


def require(module: str, purpose: str) -> ModuleType:
    """Import ``module`` or raise :class:`MissingDependencyError` naming the extra to install.

    Args:
        module: importable name, e.g. ``"matplotlib.pyplot"``.
        purpose: what needs it, for the message (e.g. ``"the scenario plots"``).
    """
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as err:
        top = module.split(".")[0]
        if err.name is not None and err.name.split(".")[0] != top:
            raise  # the module exists but one of *its* dependencies is missing: show that
        raise MissingDependencyError(missing_message(top, purpose)) from None


def missing_message(top: str, purpose: str) -> str:
    """``"<purpose> needs <top> (pip install 'wbc[<extra>]')"``."""
    extra = EXTRAS.get(top)
    hint = f"pip install 'wbc[{extra}]'" if extra else f"pip install {PIP_NAMES.get(top, top)}"
    return f"{purpose} needs the optional dependency {top!r} ({hint})"
