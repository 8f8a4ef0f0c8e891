"""Cooperative-motion configuration (Section 2, Eqs. 2–6): the intention damping, the Eq. 6
switch, the human-stiffness estimate, the energy tank and the robot model of the stability
frontier. Validated on construction like every config (:mod:`wbc.controller.config`).
"""

from __future__ import annotations

from dataclasses import dataclass

from wbc.controller.config_fields import (
    NESTED_CONFIGS,
    DictIO,
    PerAxis,
    axis_values,
    check_non_negative,
    check_positive,
    normalise_fields,
)
from wbc.errors import ConfigError

#: Largest ``delay_samples``: the stability frontier is an eigenvalue problem of size
#: ``3 + delay`` solved ~2000 times at construction.
MAX_DELAY = 100


@dataclass(frozen=True)
class CooperativeConfig(DictIO):
    """Cooperative motion (Section 2, Eqs. 2–6; a reconstruction, see docs/cooperative.md).

    Attributes:
        nominal_damping: ``c_0`` of the intention damping (N·s/m).
        min_damping, max_damping: clamp of ``C_vi`` (N·s/m).
        intention_gain: ``α`` in ``c_vi = c_0 − α sign(ṗ) ḟ`` (N·s/m per N/s = s²/m).
        force_rate_time_constant: low-pass time constant of ``ḟ`` (s).
        stability: apply the Eq. 6 switch to ``C_s`` (False = ``C_vi`` always, for studies).
        stability_margin: ``C_s = (1 + margin) C_c``, the stable floor the switch tests
            ``C_vi`` against (0.5: a disturbance at the floor decays in ≤ ~0.2 s, where at
            1.1 ``C_c`` it took ~1 s; docs/cooperative.md §5).
        per_axis_switch: one ``δ`` per axis instead of the paper's single scalar (which,
            with ``δ = 0``, keeps ``max(c_i, C_s,i)`` per axis: it never lowers an axis).
        human_stiffness_min, human_stiffness_max: clamp of the ``k_h`` estimate (N/m); the
            maximum is the stiffest surface the stability damping covers (1e6 N/m; set it
            at least as stiff as anything the EE may push into, docs/cooperative.md §3).
        human_stiffness_initial: ``k_h`` before any estimate (N/m).
        human_damping: hand damping ``b_h`` assumed in the stability frontier (N·s/m).
        stiffness_forgetting: RLS forgetting factor ``λ`` (per tick).
        stiffness_max_rise: largest growth factor of the ``k_h`` estimate per tick (``None``:
            unlimited), so that one force step is not taken for a stiff environment.
        stiffness_force_resolution: force increments (N per tick) below this show no
            stiffness: above it, a force rising against the motion is held as the stiffness
            the frontier assumes at least (docs/cooperative.md §3; set it above the force
            sensor's noise). ``None``: no held stiffness (the paper's Eq. 6 on the RLS
            estimate alone).
        stiffness_confidence: ``β``: the frontier assumes the upper confidence bound
            ``k̂ + β σ_f √P`` of the ``k_h`` estimate instead of ``k̂`` (``P`` its RLS
            covariance; docs/cooperative.md §3). ``None`` (default): ``k̂``.
        stiffness_noise: ``σ_f``, the standard deviation of a force increment (N) in that
            bound.
        stiffness_bound_max: the highest ``k_h`` (N/m) that bound assumes (``None``:
            ``human_stiffness_max``), e.g. a plausible maximum for a human arm.
        tank_capacity: the EE port's energy tank (J; one for all axes), the passivity
            monitor; ``None`` = no tank
            (nor is there one with ``stability=False``).
        tank_refill: share ``β`` of the admittance's dissipation that refills the tank.
        tank_stiffness: the highest ``k_h`` (N/m) the tank may make the frontier assume
            (capped at ``human_stiffness_max``; ``None``, the default: that maximum). While
            the tank is empty, an axis that creates energy has its assumed stiffness raised
            ×1.5 per tick until the creation stops (docs/cooperative.md §7).
        tank_release_time: time constant (s) with which a raised stiffness relaxes back to
            the estimate once the tank is full again.
        robot_lag: first-order lag ``τ`` of the velocity-controlled robot (s).
        delay_samples: ticks between a command and its application by the robot.
    """

    nominal_damping: PerAxis = 30.0
    min_damping: PerAxis = 5.0
    max_damping: PerAxis = 100.0
    intention_gain: PerAxis = 0.5
    force_rate_time_constant: float = 0.02
    stability: bool = True
    stability_margin: float = 0.5
    per_axis_switch: bool = False
    human_stiffness_min: float = 100.0
    human_stiffness_max: float = 1e6
    human_stiffness_initial: float = 2000.0
    human_damping: float = 0.0
    stiffness_forgetting: float = 0.99
    robot_lag: float = 0.0
    delay_samples: int = 1
    stiffness_max_rise: float | None = 1.5
    stiffness_force_resolution: float | None = 0.5
    stiffness_confidence: float | None = None
    stiffness_noise: float = 0.5
    stiffness_bound_max: float | None = None
    tank_capacity: float | None = 0.01
    tank_refill: float = 0.5
    tank_stiffness: float | None = None
    tank_release_time: float = 1.0

    def __post_init__(self) -> None:
        normalise_fields(self)
        if self.tank_capacity is not None:
            check_positive("tank_capacity", self.tank_capacity)
        if self.stiffness_force_resolution is not None:
            check_positive("stiffness_force_resolution", self.stiffness_force_resolution)
        if self.stiffness_confidence is not None:
            check_positive("stiffness_confidence", self.stiffness_confidence)
        check_positive("stiffness_noise", self.stiffness_noise)
        if self.stiffness_bound_max is not None:
            check_positive("stiffness_bound_max", self.stiffness_bound_max)
        if self.stiffness_max_rise is not None:
            check_positive("stiffness_max_rise", self.stiffness_max_rise)
            if not self.stiffness_max_rise > 1.0:
                raise ConfigError(
                    f"stiffness_max_rise must be > 1, got {self.stiffness_max_rise!r}"
                )
        if not 0.0 <= self.tank_refill < 1.0:
            raise ConfigError(f"tank_refill must lie in [0, 1), got {self.tank_refill!r}")
        for name in ("nominal_damping", "min_damping", "max_damping", "intention_gain"):
            check_non_negative(name, getattr(self, name))
        for name in ("force_rate_time_constant", "stability_margin", "human_damping", "robot_lag"):
            check_non_negative(name, getattr(self, name))
        check_positive("human_stiffness_min", self.human_stiffness_min)
        check_positive("human_stiffness_max", self.human_stiffness_max)
        check_positive("human_stiffness_initial", self.human_stiffness_initial)
        if not self.human_stiffness_min < self.human_stiffness_max:
            raise ConfigError("human_stiffness_max must be > human_stiffness_min")
        if not self.human_stiffness_min <= self.human_stiffness_initial <= self.human_stiffness_max:
            raise ConfigError("human_stiffness_initial must lie in [human_stiffness_min, max]")
        if self.tank_stiffness is not None:
            check_positive("tank_stiffness", self.tank_stiffness)
        check_positive("tank_release_time", self.tank_release_time)
        if not 0.0 < self.stiffness_forgetting <= 1.0:
            raise ConfigError(
                f"stiffness_forgetting must be in (0, 1], got {self.stiffness_forgetting}"
            )
        if not isinstance(self.delay_samples, int) or not 0 <= self.delay_samples <= MAX_DELAY:
            raise ConfigError(
                f"delay_samples must be an int in [0, {MAX_DELAY}], got {self.delay_samples!r}"
            )
        lo, hi = (
            axis_values("min_damping", self.min_damping),
            axis_values("max_damping", self.max_damping),
        )
        if len(lo) == len(hi) and any(a > b for a, b in zip(lo, hi, strict=True)):
            raise ConfigError("min_damping must be ≤ max_damping")


NESTED_CONFIGS["CooperativeConfig"] = CooperativeConfig
