"""The task's return after a contact zone, in closed loop: the run where it struck hardest.

`wbc reproduce collision --sensing observer --plant mujoco`, reaction 1, exact model masses
(the mass sweep's +0 %): after the first strike a contact zone holds the EE task at a scale
of about 0.05; when the last part of the arm leaves the zone the governor's scale returned
to 1 in one tick, the joint command stepped from about 0.1 to 2.5 rad/s, the saturated servo
whipped joint 3 past its velocity limit and link 3 met the forearm (drifted out of the zone)
at 423.6 N (MuJoCo's soft-constraint forearm; with its sprung skin, wbc.simulation.skin,
422.1 N and joint 3 at 1.22 times its limit). With
``ContactSafetyConfig.task_scale_rise_time`` the scale comes back over that time instead
(docs/collision.md, "The task's return after a contact zone").
"""

from __future__ import annotations

import numpy as np
import pytest

from wbc.controller.config import ContactSafetyConfig, ControllerConfig
from wbc.estimation.estimator import EstimatorConfig
from wbc.estimation.sensed import SensingConfig
from wbc.scenarios import collision
from wbc.scenarios.provenance import base_config

#: The window: to 0.9 s after the impact (the re-strike peaks at 0.968 s, the impact ~0.1 s).
AFTER = 0.9
RISE_TIME = 1.0  # s (0.5 s: 137.4 N, joint 3 at 0.98 of its limit; docs/collision.md)


def _run(rise_time: float) -> dict[str, np.ndarray]:
    robot = collision.load_arm("planar4")
    setup = collision.collision_setup(robot, plant="mujoco")
    m_c, c_c = collision.REACTION_SETS[0]
    sensing = SensingConfig(mass_error=0.0, estimator=EstimatorConfig(mass_error=0.0))
    config = ControllerConfig(contact_safety=ContactSafetyConfig(task_scale_rise_time=rise_time))
    with base_config(config):
        log = collision.simulate_run(
            robot,
            setup,
            "reaction_1",
            True,
            m_c,
            c_c,
            after_impact=AFTER,
            plant_kind="mujoco",
            sensing=sensing,
            forearm="iso",
        )
    return log.arrays()


def test_a_bounded_rise_of_the_task_scale_ends_the_whip_and_the_hard_restrike():
    pytest.importorskip("mujoco")
    limits = collision.load_arm("planar4").model.velocityLimit
    off, on = _run(0.0), _run(RISE_TIME)
    peak_off, peak_on = (float(a["contact_force_peak"].max()) for a in (off, on))
    speed_off, speed_on = (float(np.max(np.abs(a["qdot"]) / limits)) for a in (off, on))
    line = (
        f"peak {peak_off:.1f} -> {peak_on:.1f} N, fastest joint {speed_off:.2f} -> "
        f"{speed_on:.2f} of its limit"
    )
    print("\n" + line)
    # The defect without the bound: 422.1 N, joint 3 whipped past its limit (1.22 times it
    # with the sprung-skin forearm; 1.70 with MuJoCo's soft-constraint one, when this bound
    # was 1.5: a different plant, the same defect).
    assert peak_off > 400.0, line
    assert speed_off > 1.1, line
    # With it: the first strike (161.5 N) stays the largest force, no joint past its limit,
    # and the later strike (link 3 on the drifted forearm: 93.4 N over the whole run) is
    # lower, not gone (the zone does not follow the person).
    first = off["t"] < off["t"][int(np.argmax(off["contact_force_peak"] > 0.0))] + 0.05
    assert peak_on <= float(off["contact_force_peak"][first].max()) + 1e-6, line
    assert peak_on < 0.5 * peak_off, line
    assert speed_on <= 1.0, line
    later = on["t"] > on["t"][int(np.argmax(on["contact_force_peak"] > 0.0))] + 0.5
    assert float(on["contact_force_peak"][later].max()) < 120.0, line
