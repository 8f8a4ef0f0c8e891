"""Contact configuration: the onset and release rule of a contact admittance (Section 4.1)
and how the contact set keeps touched people safe (merging, memory, onset clipping, force
plausibility; docs/safety_model.md). Validated on construction like every config
(:mod:`wbc.controller.config`).
"""

from __future__ import annotations

from dataclasses import dataclass
from numbers import Real

from wbc.admittance.contact import (
    DEFAULT_FORCE_THRESHOLD,
    DEFAULT_HOLD_TIME,
    DEFAULT_RELEASE_SPEED,
)
from wbc.controller.config_fields import (
    NESTED_CONFIGS,
    DictIO,
    check_non_negative,
    check_positive,
    normalise_fields,
)
from wbc.errors import ConfigError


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
        task_scale_rise_time: after the contact memory or a zone slowed the EE task, its
            governor's task scale (``Command.governor_scale``) may rise from 0 to 1 no
            faster than over this time (s): at most ``T_s / task_scale_rise_time`` a tick;
            it still falls at once (slowing is always safe). Default 0: off, the scale
            returns to 1 in the tick the memory and zones allow it (docs/collision.md,
            "The task's return after a contact zone").
    """

    merge_distance: float = 0.08
    memory_speed: float = 0.25
    memory_time: float = 2.0
    memory_distance: float = 0.15
    clip_onset: bool = False
    force_limit: float = 2000.0
    enforce_rows: bool = True
    task_scale_rise_time: float = 0.0

    def __post_init__(self) -> None:
        for name in ("merge_distance", "memory_speed", "memory_time", "memory_distance"):
            check_non_negative(name, getattr(self, name))
        check_positive("force_limit", self.force_limit)
        rise = self.task_scale_rise_time
        if isinstance(rise, bool) or not isinstance(rise, Real):
            raise ConfigError(f"task_scale_rise_time must be a number (s), got {rise!r}")
        check_non_negative("task_scale_rise_time", rise)
        object.__setattr__(self, "task_scale_rise_time", float(rise))


NESTED_CONFIGS.update(
    {"ContactReleaseConfig": ContactReleaseConfig, "ContactSafetyConfig": ContactSafetyConfig}
)
