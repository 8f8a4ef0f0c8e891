"""Hunt–Crossley law and capsule overlap geometry."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from wbc.simulation import Capsule, HuntCrossley, capsule_contact, closest_points_segments

coord = st.floats(-1.0, 1.0, allow_nan=False)
point = st.tuples(coord, coord, coord).map(np.array)


def test_hunt_crossley_values():
    law = HuntCrossley(stiffness=1e4, exponent=1.5, alpha=0.4)
    assert law.damping == pytest.approx(1.5 * 0.4 * 1e4)
    assert law.force(-0.01, 1.0) == 0.0  # no overlap, no force
    assert law.force(0.01, 0.0) == pytest.approx(1e4 * 0.01**1.5)
    assert law.force(0.01, 0.5) == pytest.approx(1e4 * 0.01**1.5 * (1 + 6000 / 1e4 * 0.5))
    assert law.force(0.01, -100.0) == 0.0  # separating fast: no pulling


@given(st.floats(1e-5, 0.05), st.floats(-5.0, 5.0))
@settings(max_examples=60)
def test_hunt_crossley_force_is_nonnegative_and_monotone_in_depth(depth, rate):
    law = HuntCrossley(stiffness=2e4)
    f = law.force(depth, rate)
    assert f >= 0.0
    if rate >= 0.0:
        assert law.force(depth * 1.1, rate) >= f


@given(point, point, point, point)
@settings(max_examples=80)
def test_closest_points_beat_random_pairs(p1, q1, p2, q2):
    c1, c2, s, t = closest_points_segments(p1, q1, p2, q2)
    assert 0.0 <= s <= 1.0 and 0.0 <= t <= 1.0
    best = np.linalg.norm(c1 - c2)
    grid = np.linspace(0.0, 1.0, 21)
    sampled = min(
        np.linalg.norm(p1 + a * (q1 - p1) - p2 - b * (q2 - p2)) for a in grid for b in grid
    )
    assert best <= sampled + 1e-9


def test_capsule_contact_normal_points_from_obstacle_to_link():
    link = Capsule(np.array([0.0, 0.0, 0.0]), np.array([1.0, 0.0, 0.0]), 0.04)
    forearm = Capsule(np.array([0.5, 0.07, -0.2]), np.array([0.5, 0.07, 0.2]), 0.04)
    hit = capsule_contact(link, forearm)
    assert hit is not None
    assert hit.depth == pytest.approx(0.01)
    assert np.allclose(hit.normal, [0.0, -1.0, 0.0])
    assert np.allclose(hit.point, [0.5, 0.04, 0.0])
    far = Capsule(np.array([0.5, 0.2, -0.2]), np.array([0.5, 0.2, 0.2]), 0.04)
    assert capsule_contact(link, far) is None


def test_invalid_parameters_are_rejected():
    with pytest.raises(ValueError):
        HuntCrossley(stiffness=-1.0)
    with pytest.raises(ValueError):
        HuntCrossley(stiffness=1.0, alpha=float("nan"))
