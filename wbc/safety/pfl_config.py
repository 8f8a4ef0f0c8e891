"""Configuration of power-and-force limiting (ISO/TS 15066): which points, which body regions.

Kept apart from the limiter so that :class:`wbc.ControllerConfig` can hold it without
importing Pinocchio-level code.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from wbc.errors import ConfigError
from wbc.safety.body_model import DEFAULT_REGION, body_region


def _unit3(name: str, value: tuple[float, ...] | None) -> tuple[float, float, float] | None:
    if value is None:
        return None
    try:
        items = tuple(float(v) for v in value)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{name} must be a 3-vector, got {value!r}") from exc
    if len(items) != 3 or not all(math.isfinite(v) for v in items):
        raise ConfigError(f"{name} must be a finite 3-vector, got {value!r}")
    norm = math.sqrt(sum(v * v for v in items))
    if norm == 0.0:
        raise ConfigError(f"{name} must be non-zero")
    return (items[0] / norm, items[1] / norm, items[2] / norm)


def _known_region(region: str) -> None:
    try:
        body_region(region)
    except ValueError as err:
        raise ConfigError(str(err)) from None


@dataclass(frozen=True)
class MonitoredPoint:
    """One point of the arm whose speed is held under its ISO/TS 15066 limit.

    Attributes:
        link: the link the point is fixed on (1-based index or URDF link name).
        offset: the point in the link's joint frame (m); ``None`` = the link's equivalent
            point (the origin of the next joint, or the EE on the last link), its far end.
        region: body region the point may strike (a key of
            :data:`wbc.safety.BODY_MODEL`); ``None`` = the config's ``default_region``.
        direction: unit world direction from the point toward the person, if known (only the
            approach speed along it is limited); ``None`` = unknown, every direction is
            limited. :meth:`wbc.safety.PowerForceLimiter.set_direction` changes it at run time.
    """

    link: int | str
    offset: tuple[float, float, float] | None = None
    region: str | None = None
    direction: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        if isinstance(self.link, bool) or not isinstance(self.link, (int, str)):
            raise ConfigError(f"link must be an int index or a link name, got {self.link!r}")
        if self.offset is not None:
            offset = tuple(float(v) for v in self.offset)
            if len(offset) != 3 or not all(math.isfinite(v) for v in offset):
                raise ConfigError(f"offset must be a finite 3-vector, got {self.offset!r}")
            object.__setattr__(self, "offset", offset)
        if self.region is not None:
            _known_region(self.region)
        object.__setattr__(self, "direction", _unit3("direction", self.direction))


@dataclass(frozen=True)
class PowerForceLimitingConfig:
    """Power-and-force limiting: the speed of each monitored point stays under its limit.

    The limit of a point is ``v_max = F_max / √(μ k)`` with the robot's effective mass at the
    point (``docs/iso15066.md``). The controller scales the EE task so that every monitored
    point holds it; the contact reaction is never scaled.

    Attributes:
        points: the monitored points; empty = the equivalent point of every link (every joint
            origin after the first, and the EE), each with ``default_region``.
        default_region: region of a point with none given. The face, the slowest region at
            every robot mass, is the conservative default.
        contact: ``"transient"`` (the person can recoil; Table A.2's transient limit) or
            ``"quasi_static"`` (a clamping risk: the quasi-static limit).
        speed_factor: fraction of ``v_max`` held (≤ 1: a margin for what the two-mass model
            leaves out).
        refine_iterations: bisection steps when the solve is not linear in the task scale
            (a joint bound became active).
    """

    points: tuple[MonitoredPoint, ...] = ()
    default_region: str = DEFAULT_REGION
    contact: str = "transient"
    speed_factor: float = 1.0
    refine_iterations: int = 12

    def __post_init__(self) -> None:
        if not isinstance(self.points, tuple) or not all(
            isinstance(p, MonitoredPoint) for p in self.points
        ):
            raise ConfigError("points must be a tuple of MonitoredPoint")
        _known_region(self.default_region)
        if self.contact not in ("transient", "quasi_static"):
            raise ConfigError(
                f"contact must be 'transient' or 'quasi_static', got {self.contact!r}"
            )
        if not (math.isfinite(self.speed_factor) and 0.0 < self.speed_factor <= 1.0):
            raise ConfigError(f"speed_factor must be in (0, 1], got {self.speed_factor}")
        if not isinstance(self.refine_iterations, int) or self.refine_iterations < 0:
            raise ConfigError(f"refine_iterations must be an int ≥ 0, got {self.refine_iterations}")
