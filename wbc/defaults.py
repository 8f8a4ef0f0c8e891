"""Defaults that more than one layer needs, defined once and imported by every user.

This module imports nothing, so that the estimation, the simulation and the controller can all
depend on it without depending on each other (``tests/unit/test_layers.py``).
"""

#: The control period ``T_s`` (s) unless told otherwise: the controller's, the scenarios'
#: loop, the trajectory tracker's, the contact estimator's (docs/conventions.md §3).
DEFAULT_PERIOD = 1e-3
