"""Shared fixtures and the hypothesis profiles.

Every run is derandomised (the examples are a fixed function of each test), with or without
``CI=true``, so that ``make test`` cannot be flaky. To hunt for new counterexamples run a
random profile with explicit seeds, e.g.::

    HYPOTHESIS_PROFILE=random pytest tests --hypothesis-seed=1

Hypothesis also draws, now and then, the numeric literals of the *local* modules imported so
far (its "constants" heuristic, which skips test files). Which ``wbc`` modules are imported
depends on which tests were collected, so the same derandomised test could draw different
examples alone and in the whole suite. Importing every ``wbc`` module here, before any test
runs, makes that set the same for every selection: a failure seen in CI reproduces with the
one test.
"""

import importlib
import os
import pkgutil

import pytest
from hypothesis import HealthCheck, settings

import wbc

settings.register_profile(
    "deterministic", derandomize=True, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.register_profile("ci", parent=settings.get_profile("deterministic"))
settings.register_profile(
    "random",
    derandomize=False,
    database=None,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "deterministic"))

for _module in pkgutil.walk_packages(wbc.__path__, "wbc."):
    importlib.import_module(_module.name)


@pytest.fixture(scope="module")
def planar4() -> wbc.Robot:
    """The paper's 4-DOF planar arm (``m = 2``), one per test module (module-scoped fixtures use
    it). Tests only read it; every controller takes its own Pinocchio ``data``."""
    return wbc.load_robot("planar4")
