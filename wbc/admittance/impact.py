"""The first impact of the cooperative EE on an unknown stiff surface, predicted.

A position-servoed (kinematic) arm does what it was told ``d`` ticks ago, so it cannot feel
a wall before it touches it, nor stop on the tick it does. Per axis, with the approach
speed ``v``, the wall stiffness ``k``, the period ``T`` and ``d`` ticks of delay:

* the first force sample ``f_0 = k δ_0`` finds the EE anywhere in the first tick's travel,
  ``0 < δ_0 ≤ v T``;
* the ``d`` commands already sent still move it at about ``v``: no controller can keep the
  force below ``k (δ_0 + d v T) ≤ k v T (d + 1)``;
* what the admittance does next decides the rest. The EE's virtual mass ``M`` carries the
  momentum ``M v``: if the law did not change in contact, the wall would have to take it
  as a mass–spring impact, ``≈ v √(k M)`` on top of the delay's share. The held contact
  stiffness (:mod:`.contact_stiffness`) gives the switch the wall's stiffness from the
  second sample in contact (its increment is all in contact, ``−Δf/Δp = k``), so from
  then on the damping is at least ``C_s(k)``, about ``1.5 k T (d + ½)``: the virtual mass
  is brought to rest within a few ticks.

:func:`predicted_first_impact` runs exactly that one-axis loop (the exact ZOH admittance of
Eq. 45 with ``H = 0``, the hand's push, the unilateral wall, the command queue) with the
lowest damping the first contact tick may have and ``C_s(k)`` after it, and returns its
largest force over the first-sample depths ``δ_0``: a prediction from the law and the
stiffness, not a fit (docs/cooperative.md §8).
"""

from __future__ import annotations

from collections import deque

from wbc.admittance.discrete import spring_zoh_scalar
from wbc.errors import InvalidInputError


def predicted_first_impact(
    stiffness: float,
    speed: float,
    mass: float,
    period: float,
    delay: int,
    first_damping: float,
    contact_damping: float,
    push: float = 0.0,
    phases: int = 32,
    ticks: int = 200,
) -> float:
    """Largest wall force (N) of the first impact of one axis (module docstring).

    Args:
        stiffness: the wall's ``k`` (N/m), a unilateral spring at the origin.
        speed: approach speed ``v`` (m/s), also the admittance state and every queued
            command when the EE reaches the wall.
        mass: the virtual mass ``M`` (kg).
        period: ``T`` (s).
        delay: ``d``, ticks between a command and the motion it makes.
        first_damping: the damping on the first tick in contact (N·s/m): the lowest the
            law may use then (``min_damping``) bounds every tick.
        contact_damping: the damping from the second tick in contact on (``C_s(k)``).
        push: the hand's constant force along the approach (N).
        phases: depths ``δ_0 = v T j/phases``, ``j = 1 … phases``, tried.
        ticks: length of each run (s·T); the first impact is over long before.
    """
    if not (stiffness > 0.0 and speed > 0.0 and mass > 0.0 and period > 0.0 and delay >= 0):
        raise InvalidInputError("predicted_first_impact needs k, v, M, T > 0 and delay ≥ 0")
    free = spring_zoh_scalar(mass, first_damping, 0.0, period)
    held = spring_zoh_scalar(mass, contact_damping, 0.0, period)
    worst = 0.0
    for j in range(1, phases + 1):
        depth = speed * period * j / phases  # the first sample in contact
        state = speed
        queue = deque([speed] * delay)
        peak, in_contact = 0.0, 0
        for _ in range(ticks):
            wall = stiffness * depth if depth > 0.0 else 0.0
            if wall <= 0.0 and in_contact:
                break  # the EE left the wall: the first impact is over
            peak = max(peak, wall)
            _, a_v, b = free if in_contact == 0 else held
            in_contact += 1
            state = a_v * state + b * (push - wall)
            queue.append(state)
            depth += period * queue.popleft()
        worst = max(worst, peak)
    return worst
