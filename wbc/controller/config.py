"""Controller configuration: small frozen dataclasses, validated on construction.

Units are SI throughout. Per-axis quantities accept a scalar (every axis) or a sequence (tuple,
list, 1-D array) with one entry per axis, stored as a tuple of floats. Every field is checked
and normalised on construction (:func:`normalise_fields`): a wrong type, a numeric *string*
(``period="0.001"``) or a non-finite value is a ``ValueError`` that names the field. Nested
configs may be given as dicts. :meth:`ControllerConfig.to_dict` / ``from_dict`` and
:mod:`wbc.controller.config_io` (TOML/JSON files) round-trip exactly.

On angular operational axes (planar ``θ``, spatial orientation) a scalar
``mass`` is replaced by ``inertia``, and the cooperative dampings and human stiffnesses are
scaled by ``inertia / mass`` so that their time constants match the linear axes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from wbc.admittance.contact import (
    DEFAULT_FORCE_THRESHOLD,
    DEFAULT_HOLD_TIME,
    DEFAULT_RELEASE_SPEED,
)
from wbc.controller.config_fields import (
    NESTED_CONFIGS,
    DictIO,
    PerAxis,
    axis_values,
    check_non_negative,
    check_positive,
    normalise_fields,
)
from wbc.defaults import DEFAULT_PERIOD  # also importable from here (the scenarios do)
from wbc.errors import ConfigError
from wbc.safety.pfl_config import PowerForceLimitingConfig

#: Largest ``delay_samples``: the stability frontier is an eigenvalue problem of size
#: ``3 + delay`` solved ~2000 times at construction.
MAX_DELAY = 100
#: Default ``ControllerConfig.resume_gap`` (m/s per axis, rad/s on angular axes): how far the
#: autonomous velocity state may lead the motion the arm failed to execute before it is
#: pulled back to it (the ``resume`` scenario's value, docs/departures.md).
RESUME_GAP = 0.005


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
        if self.stiffness_max_rise is not None:
            check_positive("stiffness_max_rise", self.stiffness_max_rise)
            if not self.stiffness_max_rise > 1.0:
                raise ValueError(f"stiffness_max_rise must be > 1, got {self.stiffness_max_rise!r}")
        if not 0.0 <= self.tank_refill < 1.0:
            raise ValueError(f"tank_refill must lie in [0, 1), got {self.tank_refill!r}")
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


@dataclass(frozen=True)
class ContactReleaseConfig(DictIO):
    """Onset and release of a contact admittance (Section 4.1; rule in docs/departures.md §7).

    Attributes:
        force_threshold: a contact starts when ``‖f_c‖`` exceeds it (N).
        hold_time: it is released once the force stayed under the threshold this long (s) ...
        release_speed: ... and its admittance state decayed under this speed (m/s).
    """

    force_threshold: float = DEFAULT_FORCE_THRESHOLD
    hold_time: float = DEFAULT_HOLD_TIME
    release_speed: float = DEFAULT_RELEASE_SPEED

    def __post_init__(self) -> None:
        normalise_fields(self)
        for name in ("force_threshold", "hold_time", "release_speed"):
            check_non_negative(name, getattr(self, name))


@dataclass(frozen=True)
class ContactSafetyConfig:
    """How the contact set keeps touched people safe (docs/safety_model.md).

    Attributes:
        merge_distance: reports on neighbouring links (parent and child) whose loci (point,
            or the link segment when no point is given) lie within this distance (m) and
            whose forces are not opposed are one touch: forces summed, point force-weighted.
            Default 0.08 m: the diameter of a forearm (ISO/TS 15066 body model), the widest
            spread of two skins' reports of one round body part pressed on a joint.
        memory_speed: after a release, the remembered contact point moves at most this fast
            (m/s, in every direction) ... Default 0.25 m/s, the reduced speed of ISO 10218-1.
        memory_time: ... for this long after the release (s) ...
        memory_distance: ... while it is within this distance (m) of where it was released.
            ``memory_speed`` and ``memory_distance`` also make the contact zones
            (:mod:`wbc.controller.contact_zone`): near a quiet held contact, and for
            ``memory_time`` after its release, every part of the arm within this distance
            of it (and as far along the way it pushed the person) moves at most
            ``memory_speed`` relative to it.
        clip_onset: also forbid the onset transient (the contact point's inward motion stops
            at once instead of being decelerated by ``M_c``, ``C_c``).
        force_limit: a force sample (EE or contact) larger than this (N) is a sensor fault:
            it is not used, and the ``Command`` reports it. Default 2000 N: beyond what a
            person or a cobot's drives produce; a real sensor's range belongs here.
        enforce_rows: pass the non-penetration and memory rows to the solve (default on):
            every method holds them above the contact equality (``docs/safety_model.md``).
            ``False`` is the paper's plain Eq. 40 for comparisons: then only the contact
            memory is held (by slowing the task, ``contact_memory.govern_task``), and no
            point is protected against a task or a recovery that drives it inward.
    """

    merge_distance: float = 0.08
    memory_speed: float = 0.25
    memory_time: float = 2.0
    memory_distance: float = 0.15
    clip_onset: bool = False
    force_limit: float = 2000.0
    enforce_rows: bool = True

    def __post_init__(self) -> None:
        for name in ("merge_distance", "memory_speed", "memory_time", "memory_distance"):
            check_non_negative(name, getattr(self, name))
        check_positive("force_limit", self.force_limit)


@dataclass(frozen=True)
class ControllerConfig(DictIO):
    """Everything the unified controller (Eqs. 44–47) needs.

    Attributes:
        period: control period ``T_s`` (s).
        method: safety-priority solve: ``"kkt"``, ``"paper"``, ``"osqp"``, ``"proxsuite"`` or
            ``"qpsolvers:<backend>"``.
        priority: ``"safety"`` (contact hard, the paper) or ``"task"`` (EE task hard).
        solver_options: extra keyword arguments of ``make_solver``.
        regularization: ``ε`` of the solve (None = the problem's default).
        mass: EE virtual mass ``M`` on linear axes (kg), scalar or per axis.
        inertia: EE virtual inertia on angular axes (kg·m²), used when ``mass`` is a scalar.
        discretization: ``"zoh"`` (exact, default) or ``"euler"`` (the paper's Eq. 22).
        v_max: autonomous speed limit (m/s, Eq. 15).
        omega_max: autonomous angular speed limit (rad/s).
        zeta: damping ratio ``ζ`` (Eqs. 7–8).
        cap_distance: distance to the goal at which the stiffness reaches its cap (m).
        angular_cap_distance: the same for the orientation error (rad).
        resume_gap: in autonomous mode the EE velocity state may lead the measured EE
            velocity ``J q̇``, in its own direction, by this much per axis (m/s; rad/s on
            angular axes) before it is pulled back to it (20 ms time constant): a held or
            blocked arm resumes from its measured state, with no built-up command. Only the
            lead the arm failed to execute counts (the last command's ``J q̇_cmd`` minus the
            measured ``J q̇``); a lead the controller chose (the task scaled into limits, a
            contact reaction) is left to the anti-windup. Default :data:`RESUME_GAP`
            (0.005 m/s); ``None`` never reseeds (the state is kept while held).
        contact_mass: contact admittance mass ``M_c`` (kg), scalar or per contact axis.
        contact_damping: contact admittance damping ``C_c`` (N·s/m), scalar or per axis.
        contact_axes: the contact space (``V``'s columns, Eq. 25) as indices of linear
            operational axes; ``()`` (default) is every linear axis (``x, y`` on planar arms,
            ``x, y, z`` on spatial ones). ``(0,)`` on the planar arm is the paper's 1-D
            contact space of Eqs. 26–29 (``V = [1, 0]ᵀ``, ``W = [0, 1]ᵀ``): only the force's
            ``x`` component drives the admittance and the rest is left to the task (``W a``).
        react_to_contacts: False ignores contacts (EE task only, Eq. 47).
        joint_limits: pass URDF velocity limits and position limits over one period as bounds.
        limit_recovery_speed: joint speed (rad/s, m/s for prismatic joints) at which a joint
            found beyond a position limit is pulled back, at most; never faster than its
            velocity limit, and held below non-penetration (``docs/safety_model.md``).
        cooperative: cooperative-motion parameters.
        contact_release: contact onset/release rule.
        contact_safety: merging, contact memory, onset clipping and force plausibility.
        power_force_limiting: ISO/TS 15066 power-and-force limiting (``None`` = off): the EE
            task is scaled so that every monitored point stays under the speed limit of its
            body region at the robot's effective mass there (``docs/iso15066.md``); the
            contact reaction is never scaled. Every method, closed form or QP.
    """

    period: float = DEFAULT_PERIOD
    method: str = "kkt"
    priority: str = "safety"
    solver_options: dict[str, Any] = field(default_factory=dict)
    regularization: float | None = None
    mass: PerAxis = 5.0
    inertia: PerAxis = 0.2
    discretization: str = "zoh"
    v_max: float = 0.25
    omega_max: float = 0.5
    zeta: float = 1.0
    cap_distance: float = 0.02
    angular_cap_distance: float = 0.05
    contact_mass: PerAxis = 1.0
    contact_damping: PerAxis = 100.0
    contact_axes: tuple[int, ...] = ()
    react_to_contacts: bool = True
    joint_limits: bool = True
    limit_recovery_speed: float = 0.1
    cooperative: CooperativeConfig = field(default_factory=CooperativeConfig)
    contact_release: ContactReleaseConfig = field(default_factory=ContactReleaseConfig)
    contact_safety: ContactSafetyConfig = field(default_factory=ContactSafetyConfig)
    power_force_limiting: PowerForceLimitingConfig | None = None
    resume_gap: float | None = RESUME_GAP

    def __post_init__(self) -> None:
        normalise_fields(self)
        if self.resume_gap is not None:
            check_positive("resume_gap", self.resume_gap)
        names = ("period", "v_max", "omega_max", "zeta", "cap_distance", "angular_cap_distance")
        for name in names:
            check_positive(name, getattr(self, name))
        for name in ("mass", "inertia", "contact_mass"):
            check_positive(name, getattr(self, name))
        check_non_negative("contact_damping", self.contact_damping)
        if len(set(self.contact_axes)) != len(self.contact_axes) or any(
            not 0 <= a <= 2 for a in self.contact_axes
        ):
            raise ConfigError(
                f"contact_axes must be distinct linear axis indices (0, 1 or 2), "
                f"got {self.contact_axes!r}"
            )
        check_non_negative("limit_recovery_speed", self.limit_recovery_speed)
        if isinstance(self.limit_recovery_speed, tuple):
            raise ValueError("limit_recovery_speed must be a scalar")
        if self.regularization is not None:
            check_non_negative("regularization", self.regularization)
        if self.discretization not in ("zoh", "euler"):
            raise ConfigError(
                f"discretization must be 'zoh' or 'euler', got {self.discretization!r}"
            )
        if self.priority not in ("safety", "task"):
            raise ConfigError(f"priority must be 'safety' or 'task', got {self.priority!r}")
        if not isinstance(self.method, str) or not self.method:
            raise ConfigError(f"method must be a non-empty string, got {self.method!r}")
        if not isinstance(self.cooperative, CooperativeConfig):
            raise ConfigError("cooperative must be a CooperativeConfig")
        if not isinstance(self.contact_release, ContactReleaseConfig):
            raise ConfigError("contact_release must be a ContactReleaseConfig")
        if not isinstance(self.contact_safety, ContactSafetyConfig):
            raise ConfigError("contact_safety must be a ContactSafetyConfig")
        pfl = self.power_force_limiting
        if pfl is not None and not isinstance(pfl, PowerForceLimitingConfig):
            raise ConfigError("power_force_limiting must be a PowerForceLimitingConfig or None")


NESTED_CONFIGS.update(
    {
        "CooperativeConfig": CooperativeConfig,
        "ContactReleaseConfig": ContactReleaseConfig,
        "ContactSafetyConfig": ContactSafetyConfig,
    }
)
