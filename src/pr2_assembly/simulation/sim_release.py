"""Letting go without a kick: the links of an opening hand still inside the part stay out of its contacts.

While a part is held (or has slipped, until the gripper opens) its contacts with that arm are off
(``SimPart.ignore_side``): the grasp constraint stands for them. Where a link of that hand still
overlaps the part's pieces when the fingers open (a fingertip 6 mm inside a chair's back that fell
with the finger), turning its contacts back on at once let ODE push the overlap out at up to
``max_correcting_vel``, an impulse no real release gives. Such a link stays ignored against that
part until the two have been apart (no overlap deeper than :data:`RELEASE_TOLERANCE_M`) for
:data:`RELEASE_CLEAR_S`; the hand's other links collide from the first step, and closing that
hand again ends the ignoring (as the offset fault's ``released_off`` does for the whole hand).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import ode

_LOG = logging.getLogger(__name__)
RELEASE_TOLERANCE_M = 0.0005  # deeper than this at the opening: the link is inside the part
RELEASE_CLEAR_S = 0.02  # apart this long before the link collides with the part again


@dataclass(eq=False)
class Overlap:
    """A link ignored by a part since a release: its geoms, and the steps it has been apart."""

    geoms: list
    clear_steps: int = 0


def keep_overlapping(sim, side: str, part) -> None:
    """Record in ``part.release_overlaps`` the links of arm ``side`` overlapping ``part`` now."""
    for link, geoms in _link_geoms(sim, side).items():
        deepest = depth(geoms, part.geoms)
        if deepest > RELEASE_TOLERANCE_M:
            part.release_overlaps[(side, link)] = Overlap(geoms)
            message = "t=%.3f s: %s %.1f mm inside %s at the release"
            _LOG.debug(message, sim.time_s, link, 1e3 * deepest, part.name)


def forget(sim, side: str) -> None:
    """End the ignoring of every link of arm ``side`` (its fingers close again)."""
    for part in sim.parts.values():
        for key in [key for key in part.release_overlaps if key[0] == side]:
            del part.release_overlaps[key]


def ignored(part, link_geom) -> bool:
    """True while ``link_geom``'s link is kept out of ``part``'s contacts since a release."""
    return bool(part.release_overlaps) and (link_geom.side, link_geom.link) in part.release_overlaps


def update(sim) -> None:
    """After a step: count the steps each ignored link has been apart from its part; once apart
    for :data:`RELEASE_CLEAR_S` it collides again (a link back inside starts the count over)."""
    needed = max(1, round(RELEASE_CLEAR_S / sim.settings.step_s))
    for part in sim.parts.values():
        for key, overlap in list(part.release_overlaps.items()):
            if depth(overlap.geoms, part.geoms) > RELEASE_TOLERANCE_M:
                overlap.clear_steps = 0
                continue
            overlap.clear_steps += 1
            if overlap.clear_steps >= needed:
                del part.release_overlaps[key]


def depth(geoms_a: list, geoms_b: list) -> float:
    """Deepest overlap (m) of any geom of ``geoms_a`` with any of ``geoms_b`` (ODE's own collide;
    pairs whose bounding boxes are apart are skipped)."""
    boxes_b = [np.reshape(g.getAABB(), (3, 2)) for g in geoms_b]
    deepest = 0.0
    for a in geoms_a:
        box_a = np.reshape(a.getAABB(), (3, 2))
        for b, box_b in zip(geoms_b, boxes_b):
            if np.any(box_a[:, 0] > box_b[:, 1]) or np.any(box_b[:, 0] > box_a[:, 1]):
                continue
            for contact in ode.collide(a, b):
                deepest = max(deepest, contact.getContactGeomParams()[2])
    return deepest


def _link_geoms(sim, side: str) -> dict[str, list]:
    """The geoms of arm ``side``, by link name."""
    links: dict[str, list] = {}
    for index in range(sim.space.getNumGeoms()):
        geom = sim.space.getGeom(index)
        if getattr(geom, "side", None) == side:
            links.setdefault(geom.link, []).append(geom)
    return links
