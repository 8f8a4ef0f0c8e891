"""Shared fixtures and the hypothesis profiles (derandomised in CI)."""

import os

import pytest
from hypothesis import HealthCheck, settings

import wbc

settings.register_profile(
    "ci", derandomize=True, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.register_profile("dev", deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("ci" if os.environ.get("CI") == "true" else "dev")


@pytest.fixture
def planar4() -> wbc.Robot:
    """The paper's 4-DOF planar arm (``m = 2``), loaded fresh for each test (~10 ms): no test
    sees another's Pinocchio ``data``."""
    return wbc.load_robot("planar4")
