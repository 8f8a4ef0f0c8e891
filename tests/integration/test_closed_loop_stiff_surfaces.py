"""Cooperative mode against stiff surfaces, in closed loop: no sustained bouncing.

The planar4 EE is pushed by a hand (a constant 10 N along +x) into a wall 1 cm ahead, of
stiffness 1e4–1e6 N/m (a unilateral spring: it only pushes). The plant is kinematic, ``q ←
q + T q̇`` with the command applied 0, 1 or 2 ticks late (the controller's
``delay_samples`` says so, at least 1), and the measured ``q̇`` is what was applied.

Before this work a 3e5 N/m wall with one tick of delay made the EE bounce without end
(~270 N impacts, ~1 kN at 1e6 N/m). What must hold now, for every stiffness and delay
(docs/cooperative.md §8 has the physics):

* every impact, the first included, is at most what
  :func:`~wbc.admittance.impact.predicted_first_impact` predicts at its own approach speed:
  the one-axis loop with the lowest damping the law may use on the first tick in contact
  and ``C_s`` of the wall from the second on (a prediction from the law, not a fit). No
  controller can keep the first one below ``k v T (d + 1)``;
* every later impact is at most :data:`LATER_IMPACT_FACTOR` times the push, the last one
  starts within :data:`BOUNCING_TICKS` of the first touch, and in the last 1.5 s of 3 s the
  contact is never lost and the force stays within 1 N of the quasi-static 10 N;
* on every tick in contact but the first, the damping into the wall is at least the
  stability frontier ``C_c`` at the wall's *true* stiffness (for the delay the controller is
  told); no axis's damping is ever below its stable floor ``C_s`` (at the stiffness the
  frontier assumes), nor below its intention damping: the switch only raises an axis.

All with the defaults. And the energy tank reports: it emptied on the stiff, delayed cases
(where bouncing used to be sustained) and never on the soft wall without delay; it raised
only the axis that pushes into the wall, and a Panda guided by a hand stays free. An impact
beyond the force sensor's plausibility limit holds the EE.
"""

from __future__ import annotations

import dataclasses
from collections import deque
from functools import cache

import numpy as np
import pytest

import wbc
from wbc.admittance.impact import predicted_first_impact
from wbc.admittance.stability import critical_damping
from wbc.controller.config import CooperativeConfig

PLANAR = wbc.load_robot("planar4")
Q0 = np.array([0.3, 0.6, -0.4, 0.5])
T = 1e-3
PUSH = 10.0  # N, the hand
TICKS = 3000
SETTLED = 1500  # the last 1.5 s
MASS = 5.0  # the default virtual mass M
#: Later impacts stay within this many times the push (the largest measured: 4.1, at 1e5
#: N/m without delay; a chosen bound, docs/cooperative.md §8) ...
LATER_IMPACT_FACTOR = 5.0
#: ... and the last one starts within this many ticks of the first touch (measured: ≤ 286).
BOUNCING_TICKS = 400


@cache
def push_into_wall(
    stiffness: float, delay: int, ceiling: float | None = None
) -> dict[str, np.ndarray]:
    cooperative = CooperativeConfig(delay_samples=max(delay, 1))
    if ceiling is not None:
        cooperative = dataclasses.replace(cooperative, human_stiffness_max=ceiling)
    config = wbc.ControllerConfig(cooperative=cooperative)
    controller = wbc.UnifiedController(PLANAR, config)
    q, qdot = Q0.copy(), np.zeros(4)
    wall = PLANAR.ee_pose(Q0)[0] + 0.01
    queue = deque([np.zeros(4)] * delay)
    names = ("force", "speed", "margin", "lowered", "tank", "side", "held", "fault", "task", "x")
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
        log["x"][k] = command.damping[0]  # the axis into it
        log["held"][k] = command.ee_held
        log["fault"][k] = bool(command.sensor_faults)
        log["task"][k] = np.abs(command.ee_velocity).max()
    return log


def impacts(log: dict[str, np.ndarray]) -> list[tuple[int, float, float]]:
    """Each contact episode: its first tick, its peak force, its approach speed (the
    largest EE speed into the wall since the last episode ended)."""
    touching = log["force"] > 0.0
    starts = np.flatnonzero(touching[1:] & ~touching[:-1]) + 1
    out, free_since = [], 0
    for start in starts:
        gone = np.flatnonzero(~touching[start:])
        end = start + int(gone[0]) if gone.size else touching.size
        out.append(
            (
                int(start),
                float(log["force"][start:end].max()),
                log["speed"][free_since : start + 1].max(),
            )
        )
        free_since = end
    return out


STIFFNESSES = [1e4, 1e5, 3e5, 1e6]


@pytest.mark.parametrize("delay", [0, 1, 2])
@pytest.mark.parametrize("stiffness", STIFFNESSES)
def test_every_impact_is_within_its_prediction_and_the_bouncing_dies(stiffness, delay):
    log = push_into_wall(stiffness, delay)
    hits = impacts(log)
    assert hits, "the EE never reached the wall"
    cooperative = CooperativeConfig()
    stable = (1.0 + cooperative.stability_margin) * critical_damping(
        MASS, stiffness, T, 0.0, max(delay, 1)
    )
    for _, peak, approach in hits:
        predicted = predicted_first_impact(
            stiffness, approach, MASS, T, delay, cooperative.min_damping, stable, PUSH
        )
        assert peak <= predicted, (peak, predicted, approach)
    first = hits[0]
    assert first[1] >= stiffness * first[2] * T * delay  # what no controller can avoid
    assert all(peak <= LATER_IMPACT_FACTOR * PUSH for _, peak, _ in hits[1:]), hits
    assert hits[-1][0] - first[0] <= BOUNCING_TICKS, hits
    settled = log["force"][-SETTLED:]
    assert np.all(settled > 0.0), "the contact was lost after settling (bouncing)"
    assert np.abs(settled - PUSH).max() <= 1.0


@pytest.mark.parametrize("delay", [0, 1, 2])
@pytest.mark.parametrize("stiffness", STIFFNESSES)
def test_in_contact_the_damping_is_above_the_frontier_at_the_true_stiffness(stiffness, delay):
    """The held contact stiffness (docs/cooperative.md §3): from the second tick in contact
    on, the switch sees the wall's stiffness, so the damping into the wall never falls below
    ``C_c(k)``, the frontier at the true stiffness, on any later tick in contact (first
    impact, rebounds, rest). The first tick in contact cannot know the wall. Before, the
    estimate read the wall as soft in every free flight: below ``C_c(k)`` on 71 contact
    ticks at 1e6 N/m with 1 tick of delay."""
    log = push_into_wall(stiffness, delay)
    frontier = critical_damping(MASS, stiffness, T, 0.0, max(delay, 1))
    touching = np.flatnonzero(log["force"] > 0.0)
    below = touching[log["x"][touching] < frontier]
    assert below.size == 0 or (below.size == 1 and below[0] == touching[0]), below[:5]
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


@pytest.mark.parametrize("delay", [1, 2])
def test_a_wall_above_the_ceiling_bounces_unless_the_ceiling_is_raised(delay):
    """``human_stiffness_max`` (1e6 N/m) is the stiffest surface the frontier covers: a 3e6
    N/m wall keeps bouncing with it (the damping is too low by up to ``k/k_max``), and
    settles with the ceiling raised to 1e7 (docs/cooperative.md §3)."""
    default = push_into_wall(3e6, delay)
    assert np.sum(default["force"][-SETTLED:] <= 0.0) > SETTLED // 4  # still bouncing
    raised = push_into_wall(3e6, delay, 1e7)
    settled = raised["force"][-SETTLED:]
    assert np.all(settled > 0.0) and np.abs(settled - PUSH).max() <= 1.0
    assert not raised["fault"].any()  # its impacts stay under the force sensor's limit


def table() -> None:
    """The table of docs/cooperative.md §8: ``PYTHONPATH=. python`` this file."""
    cooperative = CooperativeConfig()
    print(
        "| wall (N/m) | delay | first impact | predicted | no reaction | k v T (d+1) "
        "| later max | last impact after | below C_c(k) |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for stiffness in (1e4, 3e4, *STIFFNESSES[1:]):
        for delay in (0, 1, 2):
            log = push_into_wall(stiffness, delay)
            hits = impacts(log)
            (start, peak, v), later = hits[0], [h[1] for h in hits[1:]]
            frontier = critical_damping(MASS, stiffness, T, 0.0, max(delay, 1))
            stable = (1.0 + cooperative.stability_margin) * frontier
            low = cooperative.min_damping
            predicted = predicted_first_impact(stiffness, v, MASS, T, delay, low, stable, PUSH)
            c_0 = cooperative.nominal_damping
            free = predicted_first_impact(stiffness, v, MASS, T, delay, c_0, c_0, PUSH)
            touching = np.flatnonzero(log["force"] > 0.0)
            below = int(np.sum(log["x"][touching] < frontier))
            print(
                f"| {stiffness:.0e} | {delay} | {peak:.1f} N | {predicted:.1f} N | {free:.1f} N "
                f"| {stiffness * v * T * (delay + 1):.1f} N | {max(later, default=0.0):.1f} N "
                f"({len(later)}) | {hits[-1][0] - start} ticks | {below} of {touching.size} |"
            )


if __name__ == "__main__":
    table()
