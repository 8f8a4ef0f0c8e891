"""Cooperative mode against stiff surfaces, in closed loop: no sustained bouncing.

The planar4 EE is pushed by a hand (a constant 10 N along +x) into a wall 1 cm ahead, of
stiffness 1e4–1e6 N/m (a unilateral spring: it only pushes). The plant is kinematic, ``q ←
q + T q̇`` with the command applied 0, 1 or 2 ticks late (the controller's
``delay_samples`` says so, at least 1), and the measured ``q̇`` is what was applied.

Before this work a 3e5 N/m wall with one tick of delay made the EE bounce without end
(~270 N impacts, ~1 kN at 1e6 N/m). What must hold now, for every stiffness and delay:

* the first impact is bounded by what the approach speed ``v`` forces: the impact of the
  virtual mass ``M`` itself, ``v √(k M)``, plus the penetration of ``d + 2`` ticks of a
  kinematic arm, ``k v T (d + 2)``, plus twice the hand;
* after it has settled (the last 1.5 s of 3 s), the contact is never lost and the force stays
  within 1 N of the quasi-static 10 N: no sustained bouncing, no re-impact;
* no axis's damping is ever below its stable floor ``C_s = (1 + margin) C_c`` (at the
  stiffness the frontier assumes), nor below its intention damping: the switch (the paper's
  scalar ``δ``, the default) only raises an axis.

All with the defaults. And the energy tank reports: it emptied on the stiff, delayed cases
(where bouncing used to be sustained) and never on the soft wall without delay; it raised
only the axis that pushes into the wall, and a Panda guided by a hand stays free.
"""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest

import wbc
from wbc.controller.config import CooperativeConfig

PLANAR = wbc.load_robot("planar4")
Q0 = np.array([0.3, 0.6, -0.4, 0.5])
T = 1e-3
PUSH = 10.0  # N, the hand
TICKS = 3000
SETTLED = 1500  # the last 1.5 s


def push_into_wall(stiffness: float, delay: int) -> dict[str, np.ndarray]:
    cooperative = CooperativeConfig(delay_samples=max(delay, 1))
    config = wbc.ControllerConfig(cooperative=cooperative)
    controller = wbc.UnifiedController(PLANAR, config)
    q, qdot = Q0.copy(), np.zeros(4)
    wall = PLANAR.ee_pose(Q0)[0] + 0.01
    queue = deque([np.zeros(4)] * delay)
    names = ("force", "speed", "margin", "lowered", "tank", "side", "held", "fault", "task")
    log = {k: np.zeros(TICKS) for k in names}
    for k in range(TICKS):
        x = PLANAR.ee_pose(q)
        depth = x[0] - wall
        wall_force = stiffness * depth if depth > 0.0 else 0.0
        command = controller.step(q, qdot, ee_force=[PUSH - wall_force, 0.0])
        queue.append(command.qdot.copy())
        qdot = queue.popleft()
        log["speed"][k] = (PLANAR.ee_jacobian(q) @ qdot)[0]
        q = q + T * qdot
        log["force"][k] = wall_force
        log["margin"][k] = np.min(command.damping - command.stability_damping)
        log["lowered"][k] = np.min(command.damping - command.intention_damping)
        log["tank"][k] = command.tank_energy.min()
        log["side"][k] = command.damping[1]  # the axis along the wall
        log["held"][k] = command.ee_held
        log["fault"][k] = bool(command.sensor_faults)
        log["task"][k] = np.abs(command.ee_velocity).max()
    return log


@pytest.mark.parametrize("delay", [0, 1, 2])
@pytest.mark.parametrize("stiffness", [1e4, 1e5, 3e5, 1e6])
def test_a_pushed_ee_settles_on_a_stiff_surface_without_bouncing(stiffness, delay):
    log = push_into_wall(stiffness, delay)
    force, speed = log["force"], log["speed"]
    first = int(np.argmax(force > 0.0))
    approach = float(speed[: first + 1].max())
    assert force[first] > 0.0, "the EE never reached the wall"
    mass = 5.0  # the default virtual mass M
    impact = approach * np.sqrt(stiffness * mass) + stiffness * approach * T * (delay + 2)
    assert force.max() <= impact + 2.0 * PUSH
    settled = force[-SETTLED:]
    assert np.all(settled > 0.0), "the contact was lost after settling (bouncing)"
    assert np.abs(settled - PUSH).max() <= 1.0
    assert np.all(log["margin"] >= 0.0)  # never below the stable floor C_s on any axis
    assert np.all(log["lowered"] >= 0.0)  # the switch (scalar δ) never lowers an axis


def test_the_tank_empties_only_where_energy_is_created():
    assert push_into_wall(1e4, 0)["tank"].min() > 0.0
    stiff = push_into_wall(3e5, 1)
    assert stiff["tank"].min() < 0.0
    # It raised the damping of the axis that pushes into the wall, not the one along it
    # (the intention damping there: c_0 = 30 N·s/m, within C_vi's clamp).
    assert stiff["side"].max() <= CooperativeConfig().max_damping


def test_a_hand_guiding_the_panda_does_not_lock_it():
    """Ordinary guidance (a 20 N sinusoidal pull, up to the arm's velocity limits): the tank
    never empties, and the damping felt stays C_vi's (≤ max_damping, 100 N·s/m), where the
    old tank (the damping of the clamp top once empty) gave 1500 N·s/m."""
    panda = wbc.load_robot("panda")
    controller = wbc.UnifiedController(panda, wbc.ControllerConfig(method="kkt"))
    q = np.array([0.1, 0.5, 0.2, -1.5, 0.3, 1.2, 0.4])
    qdot = np.zeros(7)
    damping, tank = [], []
    for k in range(2500):
        force = np.zeros(6)
        force[:3] = 20.0 * np.sin(2 * np.pi * np.array([0.4, 0.8, 1.2]) * k * T)
        command = controller.step(q, qdot, ee_force=force, mode="cooperative")
        qdot = command.qdot
        q = q + T * qdot
        damping.append(command.damping[:3])
        tank.append(command.tank_energy[0])
    assert min(tank) > 0.0
    assert np.max(damping) <= CooperativeConfig().max_damping


@pytest.mark.parametrize("delay", [1, 2])
def test_an_impact_beyond_the_force_limit_holds_the_ee_instead_of_pushing_on(delay):
    """A 1e7 N/m wall: the impact exceeds ``contact_safety.force_limit`` (2000 N), so the EE
    samples are sensor faults. The EE is held on every such tick (``ee_held``, ``ṗ_o = 0``):
    only the ``delay`` commands already sent still move it, so the force stays under the
    limit plus ``delay + 1`` ticks of penetration at the approach speed. Zero force instead
    (before) let the admittance drift on at ``M/C`` and the kinematic arm pushed to ~1e5 N."""
    stiffness = 1e7
    log = push_into_wall(stiffness, delay)
    force, speed, fault = log["force"], log["speed"], log["fault"] > 0
    first = int(np.argmax(force > 0.0))
    approach = float(speed[: first + 1].max())
    limit = wbc.ControllerConfig().contact_safety.force_limit
    assert fault.any(), "the impact never exceeded the force limit: the case is not tested"
    assert np.array_equal(log["held"] > 0, fault)  # held exactly on the faulty ticks
    assert np.all(log["task"][fault] == 0.0)
    assert force.max() <= limit + stiffness * approach * T * (delay + 1)
