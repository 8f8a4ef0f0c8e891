"""The ISO/TS 15066 body model (Annex A, Tables A.2 and A.3) as frozen data.

Each body region carries the biomechanical limits of power-and-force limiting (PFL):

* the **quasi-static** contact force limit (clamping, the body part cannot recoil), Table A.2;
* the **transient** contact force limit, twice the quasi-static value where the standard
  allows transient contact (Table A.2's multiplier ×2), ``None`` for the skull/forehead and the
  face, where no transient contact is allowed;
* the **effective spring constant** ``k`` of the region, Table A.3 (stored in N/m);
* the **effective mass** ``m_H`` of the human body region, Table A.3 (kg).

Source of every number: ISO/TS 15066:2016, *Robots and robotic devices — Collaborative
robots*, Annex A, Table A.2 (force limits) and Table A.3 (effective spring constants and
masses). The numbers were taken from secondary transcriptions of those tables and
cross-checked between them; they were not read from the official text. See
``docs/iso15066.md`` for the tables and how the limits are used.
"""

from __future__ import annotations

from dataclasses import dataclass

from wbc.errors import InvalidInputError

#: Where every number of :data:`BODY_MODEL` comes from.
SOURCE_FORCES = (
    "ISO/TS 15066:2016 Annex A, Table A.2 (quasi-static force; transient = 2x quasi-static); "
    "secondary transcription, cross-checked"
)
SOURCE_MASS_STIFFNESS = (
    "ISO/TS 15066:2016 Annex A, Table A.3 (effective spring constant, effective mass); "
    "secondary transcription, cross-checked"
)

#: Multiplier from the quasi-static to the transient force limit (Table A.2).
TRANSIENT_FACTOR = 2.0


@dataclass(frozen=True)
class BodyRegion:
    """Biomechanical limits of one body region.

    Attributes:
        name: the region's key in :data:`BODY_MODEL`.
        description: the region as Table A.2 names it.
        quasi_static_force: maximum permissible quasi-static contact force (N).
        transient_force: maximum permissible transient contact force (N), ``None`` where
            transient contact is not allowed.
        stiffness: effective spring constant ``k`` (N/m; the table gives N/mm).
        human_mass: effective mass ``m_H`` of the region (kg).
        force_source, mass_stiffness_source: where the numbers come from.
    """

    name: str
    description: str
    quasi_static_force: float
    transient_force: float | None
    stiffness: float
    human_mass: float
    force_source: str = SOURCE_FORCES
    mass_stiffness_source: str = SOURCE_MASS_STIFFNESS

    def force_limit(self, contact: str = "transient") -> float:
        """The permissible force (N) for a ``"transient"`` or ``"quasi_static"`` contact.

        Where the standard allows no transient contact (skull, face), the transient limit
        falls back to the quasi-static one: the conservative reading, since such a contact
        must then be held to the clamping limit.
        """
        if contact == "quasi_static":
            return self.quasi_static_force
        if contact == "transient":
            if self.transient_force is None:
                return self.quasi_static_force
            return self.transient_force
        raise InvalidInputError(f"contact must be 'transient' or 'quasi_static', got {contact!r}")


def _region(
    name: str,
    description: str,
    quasi_static: float,
    transient_allowed: bool,
    k_n_per_mm: float,
    m_h: float,
) -> BodyRegion:
    return BodyRegion(
        name=name,
        description=description,
        quasi_static_force=quasi_static,
        transient_force=TRANSIENT_FACTOR * quasi_static if transient_allowed else None,
        stiffness=k_n_per_mm * 1e3,
        human_mass=m_h,
    )


#: Annex A, Tables A.2 and A.3, by region key (see the module docstring for the source).
BODY_MODEL: dict[str, BodyRegion] = {
    r.name: r
    for r in (
        _region("skull_forehead", "skull and forehead", 130.0, False, 150.0, 4.4),
        _region("face", "face", 65.0, False, 75.0, 4.4),
        _region("neck", "neck", 150.0, True, 50.0, 1.2),
        _region("back_shoulders", "back and shoulders", 210.0, True, 35.0, 40.0),
        _region("chest", "chest", 140.0, True, 25.0, 40.0),
        _region("abdomen", "abdomen", 110.0, True, 10.0, 40.0),
        _region("pelvis", "pelvis", 180.0, True, 25.0, 40.0),
        _region("upper_arm_elbow", "upper arms and elbow joints", 150.0, True, 30.0, 3.0),
        _region("forearm_wrist", "lower arms and wrist joints", 160.0, True, 40.0, 2.0),
        _region("hand_fingers", "hands and fingers", 140.0, True, 75.0, 0.6),
        _region("thigh_knee", "thighs and knees", 220.0, True, 50.0, 75.0),
        _region("lower_leg", "lower legs", 130.0, True, 60.0, 75.0),
    )
}

#: Region assumed for a monitored link with no region given. The face has the lowest speed
#: limit of every region at every robot effective mass (its transient limit falls back to
#: its 65 N quasi-static one), so it is the conservative default; see ``docs/iso15066.md``.
DEFAULT_REGION = "face"


def body_region(region: str | BodyRegion) -> BodyRegion:
    """Look a region up by key (a :class:`BodyRegion` passes through); ``ValueError`` if unknown."""
    if isinstance(region, BodyRegion):
        return region
    if region not in BODY_MODEL:
        raise InvalidInputError(f"unknown body region {region!r}; known: {sorted(BODY_MODEL)}")
    return BODY_MODEL[region]
