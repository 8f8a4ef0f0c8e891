"""Where ``wbc reproduce iso15066`` stands the forearm (:mod:`wbc.scenarios.iso15066_setup`):
the hardest predicted hit whose own link meets the forearm first, and, when the contact link
has no such place on the run's path, the hardest among every link's but the EE's."""

from __future__ import annotations

import numpy as np
import pytest

from wbc.scenarios import iso15066_setup as setup
from wbc.simulation import Capsule

LINK_RADIUS = 0.06
REACH = LINK_RADIUS + setup.FOREARM_RADIUS


def _sweep(ticks: int = 12) -> list[list[Capsule]]:
    """Two parallel links moving along +y; link 2 runs 0.2 m ahead of link 1, so any
    forearm standing ahead of link 1 is met by link 2 first."""
    sweep = []
    for k in range(ticks):
        y = 0.1 * k
        sweep.append(
            [
                Capsule(np.array([0.0, y, 0.0]), np.array([1.0, y, 0.0]), LINK_RADIUS),
                Capsule(np.array([0.0, y + 0.2, 0.0]), np.array([1.0, y + 0.2, 0.0]), LINK_RADIUS),
            ]
        )
    return sweep


def _candidate(link: int, tick: int, force: float) -> setup.Candidate:
    y = 0.1 * tick + (0.2 if link == 2 else 0.0)
    point, direction = np.array([0.5, y, 0.0]), np.array([0.0, 1.0, 0.0])
    return setup.Candidate(force, tick, link, point, direction, 1.0, 3.0)


def _rehearsal(candidates: list[setup.Candidate]) -> setup.Rehearsal:
    return setup.Rehearsal(np.zeros(2), candidates, _sweep(), 1.0, (REACH, REACH))


def test_a_candidate_met_first_by_another_link_is_skipped(planar4):
    shadowed, own = _candidate(1, 5, 500.0), _candidate(2, 5, 300.0)
    place = setup.hardest_place(planar4, _rehearsal([shadowed, own]))
    assert place is not None and place[0] is own
    assert setup.hardest_place(planar4, _rehearsal([shadowed])) is None


def test_without_a_place_for_the_contact_link_every_link_is_ranked(planar4, monkeypatch):
    """The contact link's rehearsal has no place (link 1 always shadowed): the forearm goes
    to the hardest hit among every link's candidates instead of the scenario failing."""
    calls = []

    def rehearse(robot, method, limited, every_link):
        calls.append(every_link)
        shadowed = [_candidate(1, 5, 500.0), _candidate(1, 7, 450.0)]
        return _rehearsal(shadowed + ([_candidate(2, 6, 300.0)] if every_link else []))

    monkeypatch.setattr(setup, "rehearse", rehearse)
    placed = setup.place_forearm(planar4, "osqp")
    assert calls == [False, True]
    assert placed.contact_link == 2 and placed.predicted_peak == 300.0
    assert placed.impact_time == pytest.approx(6 * setup.PERIOD)
    # With no place on any link it is still a clear error.
    monkeypatch.setattr(setup, "rehearse", lambda *a, **k: _rehearsal([_candidate(1, 5, 1.0)]))
    with pytest.raises(ValueError, match="meets the forearm first"):
        setup.place_forearm(planar4, "osqp")
