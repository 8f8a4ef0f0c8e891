"""The stiffness MuJoCo's solref/solimp give at the peak (wbc.scenarios.surface_stiffness)."""

from __future__ import annotations

import pytest

pytest.importorskip("mujoco")

from wbc.scenarios import surface_stiffness  # noqa: E402


def test_the_fitted_forearm_is_soft_and_a_fixed_default_surface_is_stiff():
    forearm = surface_stiffness.measure("planar4", "forearm")
    wall = surface_stiffness.measure("planar4", "wall")
    # The forearm was fitted to the paper's 67.78 N no-reaction peak (docs/mujoco.md).
    assert forearm.force == pytest.approx(67.78, abs=1.0)
    # 4.06 N/mm printed; the Hunt–Crossley forearm is 1.37 (secant) - 2.05 (tangent) N/mm.
    assert 2.0 < forearm.stiffness < 8.0
    # MuJoCo's default solref/solimp on a fixed capsule: an order of magnitude stiffer.
    assert wall.stiffness > 5.0 * forearm.stiffness
    assert wall.force > 5.0 * forearm.force


def test_an_unknown_surface_is_a_clear_error():
    with pytest.raises(ValueError, match="unknown surface"):
        surface_stiffness.surface_obstacle(None, "jelly")  # type: ignore[arg-type]
