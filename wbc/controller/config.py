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

The nested configs live beside it and are importable from here too:
:class:`~wbc.controller.cooperative_config.CooperativeConfig` and
:class:`~wbc.controller.contact_config.ContactReleaseConfig` /
:class:`~wbc.controller.contact_config.ContactSafetyConfig`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from wbc.controller.config_fields import (
    DictIO,
    PerAxis,
    check_non_negative,
    check_positive,
    normalise_fields,
)
from wbc.controller.contact_config import ContactReleaseConfig, ContactSafetyConfig
from wbc.controller.cooperative_config import MAX_DELAY, CooperativeConfig
from wbc.defaults import DEFAULT_PERIOD  # also importable from here (the scenarios do)
from wbc.errors import ConfigError
from wbc.safety.pfl_config import PowerForceLimitingConfig

#: Default ``ControllerConfig.resume_gap`` (m/s per axis, rad/s on angular axes): how far the
#: autonomous velocity state may lead the motion the arm failed to execute before it is
#: pulled back to it (the ``resume`` scenario's value, docs/departures.md).
RESUME_GAP = 0.005

#: ``ControllerConfig.backend``: the Python reference, or the compiled core's kernels.
BACKENDS = ("python", "compiled")

__all__ = [
    "BACKENDS",
    "MAX_DELAY",
    "RESUME_GAP",
    "ContactReleaseConfig",
    "ContactSafetyConfig",
    "ControllerConfig",
    "CooperativeConfig",
    "DEFAULT_PERIOD",
]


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
        backend: which code runs the tick's kernels (docs/compiled_core.md): ``"python"``
            (default, the readable reference) or ``"compiled"``: a free-motion ``kkt`` tick
            in one call of the compiled core ``_wbc_core``, any other tick in Python with the
            core's kinematics and ``kkt`` direct solve (the supported set and the declines:
            docs/compiled_core.md). Where the core is not built, ``"compiled"`` runs the
            Python reference with a warning; ``Command.backend`` says which ran.
        chain_reduction: solve ``kkt`` on the chains from the base to the EE and the contact
            links only, where that is exact (:mod:`wbc.controller.chain_solve`: a humanoid's
            other limbs dropped). Off by default: the Python solve costs the same on 9 as on
            44 columns (call overhead, not arithmetic), so the reduction's own bookkeeping
            made the Talos tick slower (benchmarks/README.md, "The 44-DOF chain reduction").
            The compiled backend's one-call tick reduces on its own, either way, where that is
            exact (docs/compiled_core.md, "The chain reduction").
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
    backend: str = "python"
    chain_reduction: bool = False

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
            raise ConfigError("limit_recovery_speed must be a scalar")
        if self.regularization is not None:
            check_non_negative("regularization", self.regularization)
        if self.discretization not in ("zoh", "euler"):
            raise ConfigError(
                f"discretization must be 'zoh' or 'euler', got {self.discretization!r}"
            )
        if self.priority not in ("safety", "task"):
            raise ConfigError(f"priority must be 'safety' or 'task', got {self.priority!r}")
        if self.backend not in BACKENDS:
            raise ConfigError(f"backend must be one of {BACKENDS}, got {self.backend!r}")
        if not isinstance(self.chain_reduction, bool):
            raise ConfigError(
                f"chain_reduction must be True or False, got {self.chain_reduction!r}"
            )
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
