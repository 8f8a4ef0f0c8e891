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
* no axis's damping is ever below its stability frontier ``C_c``, nor below its intention
  damping: the switch (the paper's scalar ``δ``, the default) only raises an axis.

And the energy tank reports: it emptied on the stiff, delayed cases (where bouncing used to
be sustained) and never on the soft wall without delay.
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


#: The stiff-surface setting: the k_h estimate reaches 1e6 N/m by default; an empty energy
#: tank must assume that stiffness too (tank_stiffness=None: the clamp top; its default, 2e4
#: N/m, is a stiff human arm, with which the 1e5 N/m wall with one tick of delay keeps
#: bouncing: Eq. 6 on the estimate, C_s = 1.1 C_c, is too little against a unilateral wall).
STIFF = {"tank_stiffness": None}


def push_into_wall(stiffness: float, delay: int) -> dict[str, np.ndarray]:
    cooperative = CooperativeConfig(delay_samples=max(delay, 1), **STIFF)
    config = wbc.ControllerConfig(cooperative=cooperative)
    controller = wbc.UnifiedController(PLANAR, config)
    q, qdot = Q0.copy(), np.zeros(4)
    wall = PLANAR.ee_pose(Q0)[0] + 0.01
    queue = deque([np.zeros(4)] * delay)
    log = {k: np.zeros(TICKS) for k in ("force", "speed", "margin", "lowered")}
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
        log["margin"][k] = np.min(command.damping - command.critical_damping)
        log["lowered"][k] = np.min(command.damping - command.intention_damping)
        log.setdefault("tank", np.zeros(TICKS))[k] = command.tank_energy.min()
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
    assert np.all(log["margin"] >= 0.0)  # never below the frontier C_c on any axis
    assert np.all(log["lowered"] >= 0.0)  # the switch (scalar δ) never lowers an axis


def test_the_tank_empties_only_where_energy_is_created():
    assert push_into_wall(1e4, 0)["tank"].min() > 0.0
    assert push_into_wall(3e5, 1)["tank"].min() < 0.0
