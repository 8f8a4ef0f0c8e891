"""The contact memory holds for every method: the task is slowed, never the reaction."""

from types import SimpleNamespace

import numpy as np
import pytest
from contact_loops import RELEASE_Q0 as Q0
from contact_loops import released_contact

import wbc
from wbc.controller.config import ContactReleaseConfig, ContactSafetyConfig, ControllerConfig
from wbc.controller.contact_memory import govern_task, largest_task_scale

TASK = np.array([1.5, -1.0])  # fast: the remembered point would move at about 1 m/s


def _released(
    planar4, method: str, enforce_rows: bool = True
) -> tuple[wbc.UnifiedController, np.ndarray]:
    """A controller whose contact on link 2 (at a point) has just been released."""
    cfg = ControllerConfig(
        method=method,
        contact_release=ContactReleaseConfig(hold_time=0.0),
        contact_safety=ContactSafetyConfig(enforce_rows=enforce_rows),
    )
    return released_contact(planar4, cfg)


@pytest.mark.parametrize("enforce_rows", [True, False], ids=["rows", "governor"])
@pytest.mark.parametrize("method", ["kkt", "paper", "osqp", "proxsuite"])
def test_a_remembered_point_stays_under_the_memory_speed(planar4, method, enforce_rows):
    """With or without the non-penetration rows in the solve, :func:`govern_task` holds the
    memory's box by slowing the task along its own direction (never the reaction)."""
    ctrl, point = _released(planar4, method, enforce_rows)
    free = wbc.UnifiedController(planar4, ControllerConfig(method=method))
    unlimited = free.step(Q0, np.zeros(4), task_velocity=TASK).qdot
    planar4.update(Q0)
    S = planar4.point_jacobian(2, point)[:2]
    bound = ctrl.config.contact_safety.memory_speed / np.sqrt(2)
    assert np.max(np.abs(S @ unlimited)) > 2.0 * bound  # the task alone would break the box
    cmd = ctrl.step(Q0, np.zeros(4), task_velocity=TASK)
    assert cmd.remembered_points == 1
    assert np.max(np.abs(S @ cmd.qdot)) <= bound + 1e-9
    # Slowed, not stopped: the EE still moves along the task, at a fraction of it.
    ee = planar4.ee_jacobian() @ cmd.qdot
    scale = float(ee @ TASK / (TASK @ TASK))
    assert 0.05 < scale < 1.0
    np.testing.assert_allclose(cmd.ee_velocity, scale * TASK, atol=1e-6)
    # The command reports the governor's scale; a controller with nothing to remember, 1.
    assert cmd.governor_scale == pytest.approx(scale, abs=1e-6)
    assert free.step(Q0, np.zeros(4), task_velocity=TASK).governor_scale == 1.0


def test_largest_scale_is_the_tightest_row():
    rows = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0]])
    lower = np.array([-0.2, -0.2, -1.0])
    reaction, full = np.zeros(2), np.array([1.0, 0.5])
    assert largest_task_scale(rows, lower, reaction, full) == pytest.approx(0.2)
    # A row the reaction alone breaks may not get worse: scale 0.
    assert largest_task_scale(rows, lower, np.array([0.3, 0.0]), full) == 0.0


def test_govern_keeps_the_full_solve_when_the_box_holds():
    rows, lower = np.array([[1.0, 0.0], [-1.0, 0.0]]), np.array([-1.0, -1.0])
    full = SimpleNamespace(qdot=np.array([0.5, 3.0]))  # only qdot is read

    def never(scale: float):
        raise AssertionError("no further solve when nothing is too fast")

    result, scale = govern_task(rows, lower, full, never)
    assert result is full and scale == 1.0
