"""What one control tick returns: the joint command and its diagnostics.

:class:`Command` is the tick's answer, :class:`ContactState` one contact's part of it, and
:func:`tick_command` gathers it from the stages' outputs (the last step of
:meth:`wbc.UnifiedController.step`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from wbc.safety.limiter import PowerForceLimitReport
from wbc.solvers.result import SafetyResult

if TYPE_CHECKING:  # the stages' outputs (those modules import ContactState from here)
    from wbc.admittance.ee_admittance import EEAdmittanceOutput
    from wbc.controller.contact_tick import ContactTick
    from wbc.controller.inputs import TickInputs


@dataclass(frozen=True)
class ContactState:
    """One active contact admittance after this tick.

    Attributes:
        link: 1-based link index.
        point: world contact point used for ``J*`` (m).
        axes: contact-space axes (indices into the operational axes, ``V``'s columns).
        force: force projected on the contact axes ``f_c`` (N).
        velocity: contact admittance velocity ``ṗ_c`` commanded at the point (m/s).
        onset: this tick started the contact (state initialised at ``Vᵀ J_c q̇``).
        age: ticks since onset.
        links: every link whose report was merged into this contact (one touch).
        normal: unit contact normal on the contact axes (the force on the robot's direction).
        joined: ``(link, speed)`` for each member link that joined the touch after its
            onset, still in its own onset transient: its points may move inward along
            ``normal`` at most at ``speed`` (m/s, < 0) this tick.
    """

    link: int
    point: np.ndarray
    axes: tuple[int, ...]
    force: np.ndarray
    velocity: np.ndarray
    onset: bool
    age: int
    links: tuple[int, ...] = ()
    normal: np.ndarray | None = None
    joined: tuple[tuple[int, float], ...] = ()

    def normal_bound(self, link: int) -> float:
        """The least normal velocity the rows allow at a point of ``link`` (m/s, ≤ 0):
        ``min(0, nᵀ ṗ_c)``, or a joined member's own onset transient where that is lower."""
        n = self.normal
        bound = 0.0 if n is None else min(0.0, float(n @ self.velocity))
        return min([bound] + [speed for member, speed in self.joined if member == link])


@dataclass(frozen=True)
class Command:
    """Output of :meth:`wbc.UnifiedController.step`.

    Attributes:
        qdot: joint velocity command (n), always finite.
        mode: ``"cooperative"`` or ``"autonomous"``.
        ee_velocity: the EE task velocity ``ṗ_o`` given to the solve (m).
        heaviside: ``H`` of Eq. 44.
        delta: ``δ_{e,e*}`` of Eq. 5 (1 = ``C`` kept, 0 = stability damping ``C_s``); per axis
            if so configured.
        damping: damping applied this tick, ``δ C + (1 − δ) C_s`` (Eq. 45).
        intention_damping: ``C_vi`` (cooperative, N·s/m).
        reference_damping: ``2ζ√(K M)`` (autonomous, Eq. 8).
        critical_damping: ``C_c`` at the stability frontier; ``stability_damping`` = ``C_s``.
        stiffness: ``H K`` (N/m).
        human_stiffness: the ``k_h`` estimate (N/m).
        goal_error: ``p − p_d`` (autonomous; zeros in cooperative mode).
        contacts: the active contact admittances.
        solve: the safety-priority solve result.
        sensor_faults: force samples rejected this tick as implausible (beyond
            ``contact_safety.force_limit``), e.g. ``("ee_force",)``; see
            docs/safety_model.md for the reaction.
        ee_held: the EE motion was held this tick (``ee_velocity`` zero, the admittance
            state reset to rest) because the EE force sample was a sensor fault: what the EE
            pushes into is unknown, so it is not driven further (docs/safety_model.md).
        remembered_points: points held slow by the contact memory this tick.
        governor_scale: the factor the contact governor applied to the EE task this tick to
            hold the contact memory and the contact zones (1 = the task as asked, 0 = the
            reaction alone; :func:`wbc.controller.contact_memory.govern_task`). Not
            ``solve.task_scale`` (the solve's own scale into the bounds); power-and-force
            limiting reports its scale in ``power_force_limit``; ``ee_velocity`` is the task
            after all of them.
        governor_ceiling: the largest ``governor_scale`` the rise bound allowed this tick
            (``ContactSafetyConfig.task_scale_rise_time``: the last tick's scale plus
            ``T_s / t_rise``, at most 1; 1 when the option is off). ``governor_scale`` equals
            it where the bound, not the memory or a zone, set the scale.
        ee_state_limited: the EE admittance state was set back to the motion the arm
            executed (anti-windup: in contact, at limits).
        tank_energy: the passivity monitor's energy (J; one tank for the port, repeated per
            axis); ``None`` without a tank.
        power_force_limit: what power-and-force limiting did (which point's limit bound, by
            how much, the task scale), ``None`` when the option is off.
        frontier_stiffness: the ``k_h`` behind ``critical_damping`` (N/m): the estimate, or
            the higher one the energy tank raised it to (docs/cooperative.md §7).
        backend: what ran this tick: ``"python"``, ``"compiled"`` (the one-call tick;
            ``"compiled (full solve: <reason>)"`` where it solved on every joint of a robot
            whose chains leave joints out, docs/compiled_core.md "The chain reduction"), or
            ``"python (compiled declined: <reason>)"`` on the compiled backend where the
            one-call tick does not cover the tick (docs/compiled_core.md);
            ``ControllerConfig.backend``, ``"python"`` where the core is not built.
    """

    qdot: np.ndarray
    mode: str
    ee_velocity: np.ndarray
    heaviside: int
    delta: int | np.ndarray
    damping: np.ndarray
    intention_damping: np.ndarray
    reference_damping: np.ndarray
    critical_damping: np.ndarray
    stability_damping: np.ndarray
    stiffness: np.ndarray
    human_stiffness: np.ndarray
    goal_error: np.ndarray
    contacts: tuple[ContactState, ...]
    solve: SafetyResult
    sensor_faults: tuple[str, ...] = ()
    ee_held: bool = False
    remembered_points: int = 0
    governor_scale: float = 1.0
    governor_ceiling: float = 1.0
    ee_state_limited: bool = False
    tank_energy: np.ndarray | None = None
    power_force_limit: PowerForceLimitReport | None = None
    frontier_stiffness: np.ndarray | None = None
    backend: str = "python"


def tick_command(
    tick: TickInputs,
    ee: EEAdmittanceOutput,
    velocity: np.ndarray,
    error: np.ndarray,
    reaction: ContactTick,
    result: SafetyResult,
    limited: bool,
    pfl: PowerForceLimitReport | None,
    governor: tuple[float, float],
    backend: str = "python",
) -> Command:
    """The :class:`Command` of a tick: the solve and every stage's diagnostics.

    Args:
        tick: the checked inputs (stage 1).
        ee: the EE admittance's output (stage 3).
        velocity: the EE task velocity ``ṗ_o`` the solve was given (after any scaling).
        error: the goal error ``Δ`` (zeros in cooperative mode).
        reaction: the contact set's tick (stage 4).
        result: the safety-priority solve (stage 5).
        limited: the solve held the EE task back (stage 6's anti-windup record).
        pfl: the power-and-force limiter's report, ``None`` when it is off.
        governor: the contact governor's task scale (1.0: it did nothing) and the rise
            bound's ceiling on it (stage 5).
        backend: the backend that ran the tick's kernels (``UnifiedController.backend``).
    """
    return Command(
        qdot=result.qdot,
        mode=tick.mode,
        ee_velocity=velocity.copy(),
        heaviside=int(tick.autonomous),
        delta=ee.delta,
        damping=ee.damping,
        intention_damping=ee.intention_damping,
        reference_damping=ee.reference_damping,
        critical_damping=ee.critical_damping,
        stability_damping=ee.stability_damping,
        stiffness=ee.stiffness,
        human_stiffness=ee.human_stiffness,
        goal_error=np.array(error),
        contacts=reaction.states,
        solve=result,
        sensor_faults=tick.faults + reaction.faults,
        ee_held=bool(tick.faults),
        remembered_points=reaction.remembered,
        governor_scale=governor[0],
        governor_ceiling=governor[1],
        ee_state_limited=limited,
        tank_energy=ee.tank_energy,
        power_force_limit=pfl,
        frontier_stiffness=ee.frontier_stiffness,
        backend=backend,
    )
