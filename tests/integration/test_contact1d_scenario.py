"""The paper's 1-D contact example (Eqs. 26–29) in closed loop: the claims with bounds."""

from __future__ import annotations

import pytest

from wbc.scenarios import contact1d


@pytest.fixture(scope="module")
def runs(planar4):
    robot = planar4
    obstacle = contact1d.hand_obstacle(robot)
    out = {}
    for name, axes, react in contact1d.RUNS:
        log, record = contact1d.simulate(robot, obstacle, name, axes, react)
        arrays = log.arrays()
        out[name] = contact1d.tracking_metrics(arrays) | (
            contact1d.contact_metrics(robot, record) if react else {}
        )
    return out


def test_the_touch_is_on_the_third_member_and_lasts(runs):
    for name in ("contact_1d", "contact_2d", "no_reaction"):
        assert runs[name]["contact_links"] == [3], name
    assert runs["contact_1d"]["contact_ticks"] > 50


def test_contact_direction_follows_the_admittance(runs):
    one = runs["contact_1d"]
    # Eq. 41 meets the contact constraint on the contact axis, every contact tick ...
    assert one["admittance_residual"] < 1e-9
    # ... and ṗ_c is the exact ZOH of Eq. 19 driven by the sensed x force.
    assert one["admittance_model_error"] < 1e-12


def test_the_free_direction_is_used_by_the_task(runs):
    # W a of Eq. 32 is not empty: the contact point slides along y for the task.
    assert runs["contact_1d"]["free_speed"] > 0.05
    assert runs["contact_2d"]["free_speed"] == 0.0


def test_task_continued_in_the_contact_null_space(runs):
    one, two = runs["contact_1d"], runs["contact_2d"]
    # With V = [1, 0]ᵀ the 4-DOF arm keeps the whole 2-D task (3 constraints, 4 joints) ...
    assert one["task_error"] < 1e-6
    # ... while the 2-D contact (W empty) leaves only joint 4 to the task: it must give way.
    assert two["task_error"] > 0.05
    # Measured on the plant too (servo lag included).
    assert one["ee_error_rms"] < 0.5 * two["ee_error_rms"]


def test_task_error_orthogonal_to_what_the_contact_leaves_free(runs):
    # Eq. 39 (Mᵀ c = 0) in null-space form: Jᵀ c ⊥ ker(Vᵀ J*), where c is not zero.
    assert runs["contact_2d"]["orthogonality"] < 1e-4


def test_reaction_lowers_the_peak(runs):
    assert runs["contact_1d"]["peak_force"] < runs["no_reaction"]["peak_force"]
