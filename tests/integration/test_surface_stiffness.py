"""The stiffness MuJoCo's surfaces give: the fitted solref/solimp at the peak
(wbc.scenarios.surface_stiffness), and ISO's 40 N/mm pushed slowly on both plants."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

pytest.importorskip("mujoco")

from wbc.scenarios import surface_stiffness  # noqa: E402
from wbc.scenarios.forearm import ISO  # noqa: E402
from wbc.simulation import Capsule, Obstacle, capsule_contact, make_plant  # noqa: E402
from wbc.simulation.geometry import LinkGeometry  # noqa: E402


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


def _quasi_static_push(planar4, plant_kind: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Link 2's middle pressed slowly into a fixed ISO forearm (40 N/mm): per tick the
    penetration of the link's capsule into the forearm's rest capsule (m, from the robot's
    kinematics, not from the plant), the contact force (N) and the MuJoCo contact's own
    penetration (m; the skin's compression is the rest)."""
    q0 = np.array([0.3, 0.5, -0.2, 0.4])
    data = planar4.model.createData()
    pin.framesForwardKinematics(planar4.model, data, q0)
    a, b = data.oMi[2].translation.copy(), data.oMi[3].translation.copy()
    mid = 0.5 * (a + b)
    normal = np.array([-(b - a)[1], (b - a)[0], 0.0]) / np.linalg.norm(b - a)
    geometry = LinkGeometry(planar4)
    reach = geometry.radii[1] + ISO.radius + 1e-3  # 1 mm of free travel first
    centre = mid + reach * normal
    rest = Capsule(centre - [0, 0, 0.1], centre + [0, 0, 0.1], ISO.radius)
    wall = Obstacle("forearm", rest, ISO.surface, soft=ISO.mujoco_surface())
    plant = make_plant(plant_kind, planar4, q0, obstacles=[wall])
    depth, force, own = [], [], []
    for k in range(2500):
        # The velocity servo pushes with ``μ K_v`` times its velocity error: a command
        # ramping to 0.25 m/s presses ever harder while the spring holds the link nearly
        # still (about 1.5 mm/s once in touch).
        q = plant.q
        J, _ = planar4.contact_jacobian(2, point=mid, q=q)
        speed = 0.25 * k / 2500
        tick = plant.advance(np.linalg.pinv(J[:2]) @ (speed * normal[:2]), 1e-3)
        pin.framesForwardKinematics(planar4.model, data, plant.q)
        hit = capsule_contact(geometry.capsules(data)[1], rest)
        depth.append(0.0 if hit is None else hit.depth)
        force.append(float(np.linalg.norm(tick.contact_force)))
        if plant_kind == "mujoco":  # the deepest MuJoCo contact's own penetration
            own.append(
                max((-plant.data.contact[i].dist for i in range(plant.data.ncon)), default=0.0)
            )
    return np.array(depth), np.array(force), np.array(own)


@pytest.mark.parametrize("plant_kind", ["pinocchio", "mujoco"])
def test_the_iso_forearm_is_40_n_per_mm_pushed_slowly(planar4, plant_kind):
    """Quasi-static: force over penetration is ISO's 40 N/mm (± 2 %) at every depth from
    0.5 to 2.5 mm on both plants. On MuJoCo the spring is the skin's joint spring; the hard
    arm–skin contact's own penetration is under 2 % of the total (its compliance in
    series; wbc.simulation.skin)."""
    depth, force, own = _quasi_static_push(planar4, plant_kind)
    pushed = (depth > 0.5e-3) & (depth < 2.5e-3)
    assert pushed.sum() > 500 and depth.max() > 2.5e-3
    stiffness = force[pushed] / depth[pushed]
    assert np.all(np.abs(stiffness / 40e3 - 1.0) < 0.02), (stiffness.min(), stiffness.max())
    if plant_kind == "mujoco":
        assert np.all(own[pushed] < 0.02 * depth[pushed])
        assert np.all(own[pushed] > 0.0)  # still a contact: the skin stays touched
