"""The optional compiled core ``_wbc_core`` and its readable Python references.

The core (C++17, nanobind, Pinocchio's and Eigen's headers; ``docs/compiled_core.md``) holds
kernels of the tick: the kinematics of :mod:`wbc.robot` (:mod:`.kinematics`) and the ``kkt``
closed-form solve of :mod:`wbc.solvers.kkt` (:mod:`.kkt`). Each has a Python reference it is
tested equal to; the Python tick stays the default and works without the core.

The extension is a top-level module, so a core installed in ``site-packages`` is found even
when ``wbc`` itself is imported from a source checkout on ``PYTHONPATH``.
"""

from wbc.compiled.loader import CORE_MODULE, core_available, load_core, require_core

__all__ = ["CORE_MODULE", "core_available", "load_core", "require_core"]
