"""Letting go without a kick: the links of the opening arm still inside a part push it only
by how much deeper they go.

While a part is held (or has slipped, until the gripper opens) its contacts with that arm are off
(``SimPart.ignore_side``): the grasp constraint stands for them. Where a link of that arm (a
fingertip, a palm, any link of it) still overlaps the part's pieces when the fingers open (a
fingertip 6 mm inside a chair's back that fell with the finger), turning its contacts back on at
once let ODE push the overlap out at up to ``max_correcting_vel``, an impulse no real release
gives. Such a link keeps a contact margin against that part, per pair of its geoms and the
part's: the pair's depth at the release, shrinking to the smallest depth seen since (a give, as
``sim_contacts.pushed_give`` gives a part pushed home). Its contacts count only past that margin,
so it does not kick the part, but driven deeper it pushes it by the excess (skipping the pair, as
the first version did, let it pass through: 12 mm deeper moved the block 0.0 mm). The margin ends
once the two have been apart (no overlap deeper than :data:`RELEASE_TOLERANCE_M`) for
:data:`RELEASE_CLEAR_S`; the arm's other links collide from the first step, and grasping that part
again ends its margins (the next release measures them afresh).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import ode

_LOG = logging.getLogger(__name__)
RELEASE_TOLERANCE_M = 0.0005  # deeper than this at the opening: the link is inside the part
RELEASE_CLEAR_S = 0.02  # apart this long before the link collides with the part again
MARGIN_SLACK_M = 1e-6  # a pair at its margin is no push: ODE's depth, recomputed, jitters by ulps


@dataclass(eq=False)
class Overlap:
    """A link inside a part since a release: its geoms, the margin (m: the smallest depth seen
    since the release) of each pair of its geoms and the part's that overlapped then, by
    ``(id(link geom), id(part geom))``, and the steps it has been apart."""

    geoms: list
    margins: dict
    clear_steps: int = 0


def keep_overlapping(sim, side: str, part) -> None:
    """Record in ``part.release_overlaps`` the links of arm ``side`` overlapping ``part`` now."""
    boxes = Boxes(part.geoms)
    for link, geoms in _link_geoms(sim, side).items():
        pairs = depths(geoms, part.geoms, boxes)
        deepest = max(pairs.values(), default=0.0)
        if deepest > RELEASE_TOLERANCE_M:
            part.release_overlaps[(side, link)] = Overlap(geoms, pairs)
            message = "t=%.3f s: %s %.1f mm inside %s at the release"
            _LOG.debug(message, sim.time_s, link, 1e3 * deepest, part.name)


def forget(part, side: str) -> None:
    """End the margins of every link of arm ``side`` against ``part`` (the hand grasps it)."""
    for key in [key for key in part.release_overlaps if key[0] == side]:
        del part.release_overlaps[key]


def margin(part, link_geom, part_geom) -> float:
    """The contact margin (m) of a link's geom against a geom of ``part`` since a release (plus
    :data:`MARGIN_SLACK_M`: a contact a ulp past it woke the sleeping part, which then fell
    freely for a step, its table contacts not made), else 0."""
    if not part.release_overlaps:
        return 0.0
    overlap = part.release_overlaps.get((link_geom.side, link_geom.link))
    kept = None if overlap is None else overlap.margins.get((id(link_geom), id(part_geom)))
    return 0.0 if kept is None else kept + MARGIN_SLACK_M


def update(sim) -> None:
    """After a step: shrink each kept link's margin to its depth now and count the steps it has
    been apart from its part; once apart for :data:`RELEASE_CLEAR_S` its margin ends (a link back
    inside starts the count over). The part's boxes are computed once per step for its links."""
    kept = [part for part in sim.parts.values() if part.release_overlaps]
    if not kept:
        return
    needed = max(1, round(RELEASE_CLEAR_S / sim.settings.step_s))
    for part in kept:
        boxes = Boxes(part.geoms)
        for key, overlap in list(part.release_overlaps.items()):
            now = depths(overlap.geoms, part.geoms, boxes)
            overlap.margins = {pair: min(kept, now.get(pair, 0.0)) for pair, kept in overlap.margins.items()}
            deepest = max(now.values(), default=0.0)
            if deepest > RELEASE_TOLERANCE_M:
                overlap.clear_steps = 0
                continue
            overlap.clear_steps += 1
            if overlap.clear_steps >= needed:
                del part.release_overlaps[key]


class Boxes:
    """The axis-aligned bounding boxes of some geoms now, as ODE gives them (min x, max x, min y,
    max y, min z, max z; m): each one's and their union. Plain tuples: numpy's per-call cost
    was most of the update for one fingertip."""

    def __init__(self, geoms: list):
        self.each = [g.getAABB() for g in geoms]
        columns = list(zip(*self.each)) or [(0.0,)] * 6
        self.union = tuple(min(c) if i % 2 == 0 else max(c) for i, c in enumerate(columns))


def _apart(a: tuple, b: tuple) -> bool:
    """True when the boxes ``a`` and ``b`` (ODE's AABB order) do not meet."""
    return a[0] > b[1] or b[0] > a[1] or a[2] > b[3] or b[2] > a[3] or a[4] > b[5] or b[4] > a[5]


def depth(geoms_a: list, geoms_b: list, boxes_b: Boxes | None = None) -> float:
    """Deepest overlap (m) of any geom of ``geoms_a`` with any of ``geoms_b`` (:func:`depths`)."""
    return max(depths(geoms_a, geoms_b, boxes_b).values(), default=0.0)


def depths(geoms_a: list, geoms_b: list, boxes_b: Boxes | None = None) -> dict:
    """Deepest overlap (m) of each pair of a geom of ``geoms_a`` and one of ``geoms_b`` in
    contact, by ``(id(a), id(b))`` (ODE's own collide; pairs whose bounding boxes are apart are
    skipped, and so is a geom of ``geoms_a`` apart from all of ``geoms_b``'s box).
    ``boxes_b``: ``geoms_b``'s :class:`Boxes`, when already known."""
    boxes_b = boxes_b or Boxes(geoms_b)
    found = {}
    for a in geoms_a:
        box_a = a.getAABB()
        if _apart(box_a, boxes_b.union):
            continue
        for b, box_b in zip(geoms_b, boxes_b.each):
            if _apart(box_a, box_b):
                continue
            contacts = ode.collide(a, b)
            if contacts:
                found[(id(a), id(b))] = max(c.getContactGeomParams()[2] for c in contacts)
    return found


def _link_geoms(sim, side: str) -> dict[str, list]:
    """The geoms of arm ``side``, by link name."""
    links: dict[str, list] = {}
    for index in range(sim.space.getNumGeoms()):
        geom = sim.space.getGeom(index)
        if getattr(geom, "side", None) == side:
            links.setdefault(geom.link, []).append(geom)
    return links
