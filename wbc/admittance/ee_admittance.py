"""The end-effector admittance stage of the unified tick (Eqs. 44–46 with Eq. 6).

Per axis, with ``H`` the Heaviside of Eq. 44 (1 autonomous, 0 cooperative)::

    f = M p̈ + [δ C + (1 − δ) C_s] ṗ + H K (p − p_d),   C = H 2ζ√(K M) + (1 − H) C_vi

* ``C_vi``: the intention damping, from the low-pass filtered force rate ``ḟ``
  (:class:`~wbc.admittance.cooperative.ForceRateFilter`);
* ``K``: the variable stiffness of Eq. 16 (:class:`~wbc.admittance.autonomous.VariableStiffness`),
  ``2ζ√(K M)`` the reference damping of Eq. 8;
* ``C_s = (1 + margin) C_c``: ``C_c`` at the stability frontier for the estimated human
  stiffness ``k_h`` (:class:`~wbc.admittance.cooperative.HumanStiffnessEstimator`,
  :class:`~wbc.admittance.stability.StabilityDampingTable`), or for the stiffness the axis
  has shown in contact if that is higher (:mod:`~wbc.admittance.contact_stiffness`), or,
  opt-in (``stiffness_confidence``), for the stiffness the data cannot rule out
  (:mod:`~wbc.admittance.stiffness_belief`);
* ``δ``: the switch of Eqs. 2–5 (``G = I``), tested against the stable floor: ``δ = 1`` iff
  every ``c_i ≥ C_s,i`` (docs/cooperative.md §5: just above ``C_c`` the loop is barely
  damped). One scalar as in the paper (the default) or one per axis (``per_axis_switch``).
  The switch only ever *raises* an axis's damping: with the scalar ``δ = 0`` an axis keeps
  ``max(c_i, C_s,i)``, so every axis has at least its ``C_s`` and none is lowered below what
  it had (the paper's form lowered a well-damped axis to the ``C_s`` of another);
* the **energy tank** (:mod:`wbc.admittance.energy_tank`), the last line of defence: one
  for the port, filled by a share of the admittance's own dissipation and drained by the
  energy the servo creates between the command it was sent and the motion it made. While
  it is empty, an axis that keeps creating energy has the stiffness behind its ``C_c``
  raised (×1.5 per tick, up to ``tank_stiffness``) until the creation stops; held at rest,
  it relaxes to the estimate once the tank is full again (docs/cooperative.md §7).

In autonomous mode a velocity state that leads the measured EE velocity (in its own direction)
by more than ``resume_gap`` is first pulled back toward that gap (time constant
:data:`~wbc.admittance.resume_gap.RESUME_TIME_CONSTANT`): the arm resumes from its measured
state after being held or blocked (:mod:`wbc.admittance.resume_gap`).

The step is the exact ZOH of the mass–spring–damper (or forward Euler, Eq. 22 extended by
the spring). A tick whose state would become non-finite is rolled back and rejected with a
``ValueError`` (:class:`NonFiniteStateError`).

Size: about 420 lines, over the ~300 of the other modules: one object, whose state (``ṗ``,
the ``ḟ`` filter, the ``k_h`` estimate, the tank, the frontier lookup) every term of Eq. 45
reads each tick and a rejected tick rolls back as a whole; the laws themselves live in
:mod:`.cooperative`, :mod:`.autonomous`, :mod:`.stability`, :mod:`.energy_tank`,
:mod:`.resume_gap` and :mod:`.discrete`, the stage's parameters and output in
:mod:`.ee_parameters`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from wbc.admittance.autonomous import VariableStiffness, reference_damping
from wbc.admittance.contact_stiffness import ContactStiffness
from wbc.admittance.cooperative import (
    ForceRateFilter,
    HumanStiffnessEstimator,
    intention_damping,
    switched_damping,
)
from wbc.admittance.discrete import spring_step
from wbc.admittance.ee_parameters import EEAdmittanceOutput, EEAdmittanceParameters
from wbc.admittance.energy_tank import EnergyTank, TankStiffness
from wbc.admittance.resume_gap import RESUME_TIME_CONSTANT, resumed_velocity
from wbc.admittance.stability import StabilityDampingTable
from wbc.admittance.stiffness_belief import StiffnessBelief
from wbc.errors import ConfigError, WbcError

__all__ = [
    "EEAdmittance",
    "EEAdmittanceOutput",
    "EEAdmittanceParameters",
    "NonFiniteStateError",
    "RESUME_TIME_CONSTANT",
]


class NonFiniteStateError(WbcError):
    """A tick would have made the admittance state non-finite; it was rolled back."""


class EEAdmittance:
    """The EE admittance with its state: ``ṗ``, the ``ḟ`` filter and the ``k_h`` estimate."""

    def __init__(self, p: EEAdmittanceParameters) -> None:
        self.parameters = p
        m = p.mass.size
        self._m = m
        lo = float(np.min(p.stiffness_min / p.mass))
        hi = float(np.max(p.stiffness_max / p.mass))
        # One frontier table per distinct b_h/m (axes sharing it share the table).
        b_h = p.human_damping / p.mass
        self._tables = [
            (
                np.flatnonzero(np.isclose(b_h, b)),
                StabilityDampingTable.build((lo, hi), p.period, p.robot_lag, p.delay_samples, b),
            )
            for b in np.unique(b_h)
        ]
        self._rate = ForceRateFilter(m, p.period, p.force_rate_time_constant)
        self._human = HumanStiffnessEstimator(
            m,
            p.stiffness_min,
            p.stiffness_max,
            p.stiffness_initial,
            p.stiffness_forgetting,
            max_rise=p.stiffness_max_rise,
        )
        # With a confidence β the frontier assumes the stiffness the data cannot rule out.
        self._belief = (
            None
            if p.stiffness_confidence is None
            else StiffnessBelief(
                m,
                p.stiffness_min,
                p.stiffness_max,
                p.stiffness_max if p.stiffness_bound_max is None else p.stiffness_bound_max,
                p.stiffness_initial,
                p.stiffness_confidence,
                p.stiffness_noise,
                p.stiffness_forgetting,
            )
        )
        # The stiffness each axis has shown in contact: the frontier assumes at least it.
        resolution = p.stiffness_force_resolution
        self._shown = (
            None
            if resolution is None or not p.stability
            else ContactStiffness(m, resolution, p.stiffness_max, p.period)
        )
        self._stiffness = VariableStiffness(p.mass, p.zeta, p.groups)
        # No tank without the switch either: stability=False is the bare C_vi, for studies.
        self._tank = (
            None
            if p.tank_capacity is None or not p.stability
            else EnergyTank(m, p.tank_capacity, p.tank_refill, p.period)
        )
        # What the tank does: raise the stiffness the frontier assumes on the axes that
        # create energy, up to tank_stiffness (the top of the k_h clamp by default).
        ceiling = p.stiffness_max if p.tank_stiffness is None else p.tank_stiffness
        self._tank_stiffness = TankStiffness(m, ceiling, p.tank_release_time, p.period)
        self._previous_damping = np.zeros(m)
        if p.euler:
            self._check_euler_bounded()
        self._mass_list = p.mass.tolist()
        self._zero_list = [0.0] * m
        self._c_vi = np.zeros(m)
        self._critical_key: list[float] | None = None
        self._critical_cache = (np.zeros(m), np.zeros(m))
        self.reset()
        self._saved = self.snapshot()

    def _check_euler_bounded(self) -> None:
        """``ValueError`` if forward Euler can diverge with the dampings and stiffness in use.

        Per axis, Euler's ``v⁺ = v + T/m (f − c v − k x)`` with the kinematic plant
        ``x⁺ = x + T v⁺`` has the transition matrix of trace ``2 − a − b`` and determinant
        ``1 − a`` (``a = T c/m``, ``b = T² k/m``); by Jury's criterion it is stable iff
        ``0 < a < 2`` and ``2a + b < 4``. Checked for the largest damping the stage may use
        (``max_damping``, ``C_s`` at ``k_h,max``, Eq. 8 at the cap) with the stiffness cap.
        """
        p = self.parameters
        stable_max = (1.0 + p.stability_margin) * self._frontier(p.stiffness_max)
        cap = self._stiffness.cap
        c = np.maximum.reduce([p.max_damping, stable_max, 2.0 * p.zeta * np.sqrt(cap * p.mass)])
        a, b = p.period * c / p.mass, p.period**2 * cap / p.mass
        bad = np.flatnonzero(~((a < 2.0) & (2.0 * a + b < 4.0)))
        if bad.size:
            i = int(bad[0])
            raise ConfigError(
                f"discretization='euler' cannot keep the EE admittance bounded on axis {i}: "
                f"2·T c/m + T² K/m = {2 * a[i] + b[i]:.3g} ≥ 4 with c up to {c[i]:.3g} "
                f"(max_damping, the stability damping at human_stiffness_max, Eq. 8) and K up "
                f"to {cap[i]:.3g} (v_max, zeta, cap_distance); use discretization='zoh', a "
                "larger mass or smaller dampings"
            )

    def _frontier(self, human: np.ndarray) -> np.ndarray:
        """``C_c`` per axis at the estimates ``human`` (the frontier tables)."""
        mass = self.parameters.mass
        critical = np.empty(self._m)
        for axes, table in self._tables:
            critical[axes] = table(mass[axes], human[axes])
        return critical

    def reset(self) -> None:
        """Back to the state of a fresh stage."""
        self._velocity = np.zeros(self._m)
        self._position = np.zeros(self._m)
        self._rate.reset()
        self._human.reset()
        if self._belief is not None:
            self._belief.reset()
        if self._shown is not None:
            self._shown.reset()
        self._critical_key = None
        self._previous_damping = np.zeros(self._m)
        self._sent = np.zeros(self._m)
        if self._tank is not None:
            self._tank.reset()
            self._tank_stiffness.reset()

    @property
    def velocity(self) -> np.ndarray:
        """The velocity state ``ṗ`` (not a copy: read only)."""
        return self._velocity

    def hold_back(self, before: np.ndarray, executed: np.ndarray) -> np.ndarray:
        """Anti-windup (conditional integration) after a tick the arm could not execute.

        ``before`` is the velocity the last solve was given, ``executed`` the ``J q̇_cmd`` it
        returned. Per axis, the part of this tick's change that widens the gap
        ``before − executed`` is dropped: the state can't build motion the arm couldn't
        execute (in contact, at limits), and it stays continuous. Returns the state.
        """
        change = self._velocity - before
        widening = change * (before - executed) > 0.0
        if widening.any():
            self._velocity = np.where(widening, before, self._velocity)
        return self._velocity

    def sent(self, executed: np.ndarray) -> None:
        """The EE velocity the solve sent this tick (``J q̇_cmd``), for the tank's balance."""
        self._sent = np.array(executed, dtype=float)

    def hold_velocity(self, velocity: np.ndarray) -> None:
        """A later stage slowed the task (power-and-force limiting): keep what was commanded.

        The state takes the scaled velocity, so that it does not wind up while held back.
        """
        self._velocity = np.array(velocity, dtype=float)

    def hold(self, displacement: np.ndarray) -> EEAdmittanceOutput:
        """A tick without a usable force sample (a sensor fault): the EE motion stops.

        ``ṗ ← 0``; the estimators (``ḟ``, ``k_h``, the tank) skip the tick, since its force
        is unknown: the next plausible sample is compared with the last one before the
        fault (its increment then spans the fault, with the motion integrated over it).
        Zero force instead, as before, kept a kinematic arm pushing into a wall for
        ``M/C`` (~0.2 s) and read the jump back to zero as a soft environment.
        """
        self._saved = self.snapshot()
        self._position = self._position + displacement
        self._velocity = np.zeros(self._m)
        estimate = self._human.estimate.copy()
        frontier = estimate
        if self._belief is not None:
            frontier = np.maximum(frontier, self._belief.bound)
        if self._shown is not None:
            frontier = np.maximum(frontier, self._shown.held)
        if self._tank is not None:
            frontier = np.maximum(self._tank_stiffness.assumed, frontier)
        critical, stable = self._critical(frontier)
        return EEAdmittanceOutput(
            velocity=self._velocity.copy(),
            delta=1,
            damping=self._previous_damping.copy(),
            intention_damping=self._c_vi.copy(),
            reference_damping=np.zeros(self._m),
            critical_damping=critical.copy(),
            stability_damping=stable.copy(),
            stiffness=np.zeros(self._m),
            human_stiffness=estimate,
            frontier_stiffness=frontier,
            tank_energy=None if self._tank is None else self._tank.per_axis(),
        )

    # ------------------------------------------------------------------ rollback
    def snapshot(self) -> tuple[object, ...]:
        """Everything :meth:`step` changes, to undo a rejected tick (:meth:`restore`)."""
        tank = None
        if self._tank is not None:
            tank = (self._tank.snapshot(), self._tank_stiffness.assumed)
        return (
            self._velocity,
            self._position,
            self._rate.snapshot(),
            self._human.snapshot(),
            None if self._belief is None else self._belief.snapshot(),
            None if self._shown is None else self._shown.snapshot(),
            tank,
            self._previous_damping,
            self._sent,
        )

    def undo(self) -> None:
        """Undo the last :meth:`step` (a later stage of the same tick was rejected)."""
        self.restore(self._saved)

    def restore(self, saved: tuple[Any, ...]) -> None:
        velocity, position, rate, human, belief, shown, tank, previous, self._sent = saved
        self._velocity = velocity
        self._position = position
        self._rate.restore(rate)
        self._human.restore(human)
        if self._belief is not None:
            self._belief.restore(belief)
        if self._shown is not None:
            self._shown.restore(shown)
        if self._tank is not None:
            self._tank.restore(tank[0])
            self._tank_stiffness.assumed = tank[1]
        self._previous_damping = previous

    # ------------------------------------------------------------------ tick
    def step(
        self,
        force: np.ndarray,
        displacement: np.ndarray,
        error: np.ndarray | None,
        task: np.ndarray | None = None,
        commanded: np.ndarray | None = None,
    ) -> EEAdmittanceOutput:
        """Advance one period.

        Args:
            force: measured EE force ``f`` (m).
            displacement: EE motion over the last period ``T_s J q̇`` (m), for ``k_h``.
            error: ``Δ = p − p_d`` in autonomous mode (``H = 1``), ``None`` in cooperative.
            task: if given, ``ṗ_o`` itself: the stage takes it as its velocity state.
            commanded: the EE motion the last command asked for, ``T_s J q̇_cmd`` (m);
                ``None`` if unknown. The resume gap acts only on the part of the lead the
                arm failed to execute (see :meth:`_advance`).

        Raises:
            NonFiniteStateError: the new state would not be finite; the stage is unchanged.
        """
        saved = self._saved = self.snapshot()
        try:
            out = self._advance(force, displacement, error, task, commanded)
        except (ArithmeticError, ValueError) as err:  # e.g. a math-domain/overflow error
            self.restore(saved)
            message = f"EE admittance tick rejected and rolled back: {err}"
            raise NonFiniteStateError(message) from err
        if not (
            math.isfinite(float(out.velocity @ out.velocity))
            and math.isfinite(float(out.human_stiffness.sum()))
            and math.isfinite(float(self._rate.rate @ self._rate.rate))
        ):
            self.restore(saved)
            raise NonFiniteStateError(
                "EE admittance tick rejected and rolled back: its state would become "
                f"non-finite (ṗ = {out.velocity})"
            )
        return out

    def _advance(
        self,
        force: np.ndarray,
        displacement: np.ndarray,
        error: np.ndarray | None,
        task: np.ndarray | None,
        commanded: np.ndarray | None = None,
    ) -> EEAdmittanceOutput:
        p = self.parameters
        rate = self._rate.update(force)
        # The RLS differences positions (Δf = −k_h Δp): it gets the EE position integrated
        # from the measured motion, p ← p + T_s J q̇ (the same on linear and angular axes;
        # feeding the displacement itself made Δp a velocity change and k_h ~10× too soft).
        self._position = self._position + displacement
        human = self._human.update(self._position, force)
        estimate = human
        if self._belief is not None:
            # What the data cannot rule out, never less than their best fit: the stiffness
            # belief or the estimate, whichever is stiffer (docs/cooperative.md §3).
            human = np.maximum(human, self._belief.update(self._position, force))
        if self._shown is not None:
            human = np.maximum(human, self._shown.update(self._position, force))
        if self._tank is not None:
            # The balance of the last tick: what it sent, the motion it produced, its state.
            net = self._tank.update(
                force, self._sent, displacement / p.period, self._velocity, self._previous_damping
            )
            human = self._tank_stiffness.update(human, net, self._tank)
        c_vi = intention_damping(
            p.nominal_damping,
            p.intention_gain,
            self._velocity,
            rate,
            p.min_damping,
            p.max_damping,
            out=self._c_vi,
        )
        critical, stable = self._critical(human)
        if error is not None:
            stiffness = np.array(self._stiffness(error))  # Eq. 16
            c_ref = reference_damping(stiffness, p.mass, p.zeta)  # Eq. 8
            damping = c_ref  # Eq. 46 with H = 1
        else:
            stiffness, c_ref = np.zeros(self._m), np.zeros(self._m)
            damping = c_vi.copy()  # Eq. 46 with H = 0
        delta: int | np.ndarray = 1
        if p.stability:
            damping, delta = switched_damping(damping, stable, p.per_axis_switch)  # Eqs. 2–6
        tank_energy = None if self._tank is None else self._tank.per_axis()
        self._previous_damping = damping.copy()
        if error is not None and p.resume_gap is not None:
            # Resume from the measured state: a lead the arm failed to execute is pulled back
            # (admittance/resume_gap.py).
            commanded_velocity = None if commanded is None else commanded / p.period
            self._velocity = resumed_velocity(
                self._velocity, displacement / p.period, commanded_velocity, p.resume_gap, p.period
            )
        if task is not None:
            velocity = task.copy()
        else:
            # The exact ZOH (or Euler) step per axis, spring_step's float form of
            # spring_zoh_coefficients (its benchmark row and property test: admittance/discrete).
            velocity = np.array(
                spring_step(
                    self._mass_list,
                    damping.tolist(),
                    stiffness.tolist(),
                    p.period,
                    self._zero_list if error is None else error.tolist(),
                    self._velocity.tolist(),
                    force.tolist(),
                    p.euler,
                )
            )
        self._velocity = velocity
        return EEAdmittanceOutput(
            velocity=velocity,
            delta=delta,
            damping=damping.copy(),
            intention_damping=c_vi.copy(),
            reference_damping=c_ref,
            critical_damping=critical.copy(),
            stability_damping=stable.copy(),
            stiffness=stiffness,
            human_stiffness=estimate.copy(),
            frontier_stiffness=human.copy(),
            tank_energy=tank_energy,
        )

    def _critical(self, human: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``C_c`` and ``C_s`` per axis; recomputed only when the ``k_h`` estimate moved."""
        key = human.tolist()
        if key == self._critical_key:
            return self._critical_cache
        mass = self.parameters.mass
        if len(self._tables) == 1:
            critical = self._tables[0][1](mass, human)
        else:
            critical = np.empty(self._m)
            for axes, table in self._tables:
                critical[axes] = table(mass[axes], human[axes])
        stable = (1.0 + self.parameters.stability_margin) * critical
        self._critical_key = key
        self._critical_cache = (critical, stable)
        return critical, stable
