"""One physical touch = one contact: merging the reports of neighbouring links.

A person pressing on a joint is felt by the skins (or the torque estimate) of both links that
meet there: two reports for one touch. Treated as two contacts, the second admittance would
start at that point's velocity *into* the person and the stacked rows lose rank. So reports
are grouped first (docs/safety_model.md, "Merging"):

* two reports are **one touch** when their links are neighbours (one is the other's parent),
  their loci lie within ``merge_distance`` and their forces are not opposed
  (``f_i · f_j > 0``; opposed forces on neighbours are two bodies: a pinch);
* the locus of a report is its point, or without a point its whole link segment (from the
  link's joint to its equivalent point), so two point-less neighbours always touch at their
  shared joint;
* a touch's force is the sum ``f = Σ f_i``; its point the force-weighted mean
  ``p = Σ ‖f_i‖ p_i / Σ ‖f_i‖``, held by the member with the largest force. If a member had
  no point, the touch has none either: it sits at the proximal member's equivalent point
  (the shared joint) and protects every member's segment; with points, each member's own
  point is protected beside the merged one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Report:
    """One link's report, resolved: 1-based link, world force (3), world point or None."""

    link: int
    force: np.ndarray
    point: np.ndarray | None


@dataclass(frozen=True)
class Touch:
    """One physical touch.

    Attributes:
        link: the link that holds the touch's point (its anchor).
        links: every member link (sorted).
        force: summed world force on the robot (3, N).
        point: force-weighted world point, or ``None`` (the anchor's equivalent point; every
            member's segment is protected).
        reported: each member's ``(link, point)`` as reported (protected too: the merged
            point alone does not bound the members' own points).
    """

    link: int
    links: tuple[int, ...]
    force: np.ndarray
    point: np.ndarray | None
    reported: tuple[tuple[int, np.ndarray], ...] = ()


def segment_distance(a1: np.ndarray, b1: np.ndarray, a2: np.ndarray, b2: np.ndarray) -> float:
    """Least distance between segments ``[a1, b1]`` and ``[a2, b2]`` (points: ``a = b``).

    Minimises ``‖a1 + s d1 − a2 − t d2‖`` over ``s, t ∈ [0, 1]``: the unconstrained ``s``
    clamped, ``t`` solved and clamped, ``s`` re-solved for the clamped ``t``.
    """
    d1, d2, r = b1 - a1, b2 - a2, a1 - a2
    a, e, f = float(d1 @ d1), float(d2 @ d2), float(d2 @ r)
    tiny = 1e-18
    if a <= tiny and e <= tiny:
        return float(np.linalg.norm(r))
    if a <= tiny:
        s, t = 0.0, min(max(f / e, 0.0), 1.0)
    else:
        c = float(d1 @ r)
        if e <= tiny:
            s, t = min(max(-c / a, 0.0), 1.0), 0.0
        else:
            b = float(d1 @ d2)
            denom = a * e - b * b
            s = min(max((b * f - c * e) / denom, 0.0), 1.0) if denom > tiny else 0.0
            t = (b * s + f) / e
            if t < 0.0 or t > 1.0:
                t = min(max(t, 0.0), 1.0)
                s = min(max((b * t - c) / a, 0.0), 1.0)
    return float(np.linalg.norm(a1 + s * d1 - a2 - t * d2))


def merge_reports(
    reports: list[Report],
    segments: dict[int, tuple[np.ndarray, np.ndarray]],
    parents: list[int] | tuple[int, ...],
    merge_distance: float,
) -> list[Touch]:
    """Group ``reports`` into touches (rule in the module docstring).

    Args:
        reports: at most one per link.
        segments: world segment ``(joint origin, equivalent point)`` of every reported link.
        parents: ``parents[i]`` is the parent joint of joint ``i`` (Pinocchio's ``parents``).
        merge_distance: largest locus distance of one touch (m).
    """
    group = list(range(len(reports)))  # union-find over report indices

    def find(i: int) -> int:
        while group[i] != i:
            group[i] = group[group[i]]
            i = group[i]
        return i

    def locus(r: Report) -> tuple[np.ndarray, np.ndarray]:
        return (r.point, r.point) if r.point is not None else segments[r.link]

    for i, ri in enumerate(reports):
        for j in range(i + 1, len(reports)):
            rj = reports[j]
            if parents[ri.link] != rj.link and parents[rj.link] != ri.link:
                continue
            if float(ri.force @ rj.force) <= 0.0:
                continue
            if segment_distance(*locus(ri), *locus(rj)) <= merge_distance:
                group[find(i)] = find(j)
    clusters: dict[int, list[Report]] = {}
    for i, r in enumerate(reports):
        clusters.setdefault(find(i), []).append(r)
    touches = []
    for members in clusters.values():
        links = tuple(sorted(r.link for r in members))
        force = np.sum([r.force for r in members], axis=0)
        if len(members) == 1:
            r = members[0]
            touches.append(Touch(r.link, links, r.force, r.point))
        elif any(r.point is None for r in members):
            proximal = next(r.link for r in members if parents[r.link] not in links)
            touches.append(Touch(proximal, links, force, None))
        else:
            weights = np.array([float(np.linalg.norm(r.force)) for r in members])
            points = np.array([r.point for r in members])
            point = weights @ points / weights.sum()
            anchor = members[int(np.argmax(weights))].link
            reported = tuple((r.link, r.point) for r in members if r.point is not None)
            touches.append(Touch(anchor, links, force, point, reported))
    return touches
