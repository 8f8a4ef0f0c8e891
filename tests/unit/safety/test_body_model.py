"""The ISO/TS 15066 body model as data, and the speed limit v_max = F_max / √(μ k)."""

from __future__ import annotations

import math
from dataclasses import FrozenInstanceError

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from wbc.safety import (
    BODY_MODEL,
    DEFAULT_REGION,
    body_region,
    predicted_peak_force,
    reduced_mass,
    speed_limit,
)


def test_every_region_has_its_limits_and_sources():
    assert len(BODY_MODEL) == 12
    for key, region in BODY_MODEL.items():
        assert region.name == key
        assert region.quasi_static_force > 0 and region.stiffness > 0 and region.human_mass > 0
        assert "Table A.2" in region.force_source and "ISO/TS 15066:2016" in region.force_source
        assert "Table A.3" in region.mass_stiffness_source
        if key in ("skull_forehead", "face"):
            assert region.transient_force is None  # no transient contact allowed
            assert region.force_limit("transient") == region.quasi_static_force
        else:
            assert region.transient_force == 2.0 * region.quasi_static_force


def test_the_forearm_row():
    forearm = body_region("forearm_wrist")
    assert (forearm.quasi_static_force, forearm.transient_force) == (160.0, 320.0)
    assert forearm.stiffness == 40e3  # 40 N/mm
    assert forearm.human_mass == 2.0


def test_the_body_model_is_frozen():
    with pytest.raises(FrozenInstanceError):
        BODY_MODEL["face"].quasi_static_force = 1e3  # type: ignore[misc]


def test_unknown_region_and_contact_kind_raise():
    with pytest.raises(ValueError, match="unknown body region"):
        body_region("elbow")
    with pytest.raises(ValueError, match="contact"):
        BODY_MODEL["chest"].force_limit("clamp")
    with pytest.raises(ValueError, match="masses"):
        reduced_mass(2.0, 0.0)


def test_speed_limit_for_the_forearm_by_hand():
    """320 N, 40 N/mm, m_H = 2 kg against a 2 kg robot: μ = 1 kg, v = 320/√(40000) = 1.6 m/s."""
    assert speed_limit("forearm_wrist", 2.0) == pytest.approx(1.6, rel=1e-12)
    # An infinitely heavy robot: μ = m_H.
    assert speed_limit("forearm_wrist", math.inf) == pytest.approx(320 / math.sqrt(80e3))
    # Quasi-static force instead: half the speed.
    assert speed_limit("forearm_wrist", 2.0, "quasi_static") == pytest.approx(0.8)


@settings(derandomize=True, deadline=None, max_examples=60)
@given(m_u=st.floats(1e-2, 1e3), region=st.sampled_from(sorted(BODY_MODEL)))
def test_the_limit_speed_peaks_at_the_limit_force(m_u: float, region: str):
    """Energy balance ½ μ v² = F²/(2k) both ways, and a heavier robot is slower."""
    v = speed_limit(region, m_u)
    assert predicted_peak_force(region, m_u, v) == pytest.approx(
        BODY_MODEL[region].force_limit("transient"), rel=1e-12
    )
    assert speed_limit(region, 2.0 * m_u) < v


def test_the_default_region_is_the_slowest_everywhere():
    """The documented conservative default has the lowest limit at every robot mass."""
    for m_u in np.geomspace(1e-2, 1e4, 200):
        limits = {key: speed_limit(key, float(m_u)) for key in BODY_MODEL}
        assert min(limits, key=limits.get) == DEFAULT_REGION


def test_the_docs_carry_the_printed_tables():
    """docs/iso15066.md holds exactly what wbc.safety.tables prints (no drift)."""
    from pathlib import Path

    from wbc.safety.tables import body_model_table, speed_limit_table

    doc = (Path(__file__).resolve().parents[3] / "docs" / "iso15066.md").read_text()
    assert body_model_table() in doc
    assert speed_limit_table() in doc
