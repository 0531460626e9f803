"""Resting contacts, gravity support and the parking orientation (ROS-free; metres).

Bodies are piece boxes (:mod:`.boxes`); lateral confinement is a short sweep (:mod:`.sweeps`).

Support rule (deterministic):

(a) *resting*: the pieces of present bodies whose tops lie within ``CONTACT_GAP_M`` below a piece
    bottom of the part and overlap it in xy give contact rectangles; the part is supported when
    its centre of mass projects into the convex hull of their corners (``HULL_MARGIN_M``);
(b) *held*: it touches something below and is laterally confined - a ``CONFINE_M`` shift is
    blocked both ways along x and along y (a hole), or both ways along one axis (a slot) while
    the centre of mass lies inside the contacts' span along the other axis.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from pr2_assembly.model.solids import solid_centre_of_mass
from pr2_assembly.task_planning.boxes import Boxes
from pr2_assembly.task_planning.sweeps import CONTACT_TOLERANCE_M, sweep_hits

CONTACT_GAP_M = 2e-3  # a top face this far below a bottom face carries it
CONFINE_M = 3e-3  # lateral shift that a hole or slot wall must block
HULL_MARGIN_M = 1e-3


def contact_rects(upper: Boxes, lower: Boxes) -> tuple[np.ndarray, np.ndarray]:
    """Where ``lower`` carries ``upper``: owners (r,) of ``lower`` and xy rectangles (r, 4).

    A rectangle ``[x0, y0, x1, y1]`` is the xy overlap of a piece bottom of ``upper`` with a piece
    top of ``lower`` lying 0..``CONTACT_GAP_M`` below it (or ``CONTACT_TOLERANCE_M`` above).
    """
    ok, (x0, y0, x1, y1) = _contacts(upper, lower)
    i, j = np.nonzero(ok)
    return lower.owner[j], np.stack([x0[i, j], y0[i, j], x1[i, j], y1[i, j]], axis=1).reshape(-1, 4)


def resting_on(upper: Boxes, lower: Boxes) -> set:
    """Owners of ``upper`` that ``lower`` carries (see :func:`contact_rects`)."""
    ok, _ = _contacts(upper, lower)
    return set(upper.owner[np.nonzero(ok.any(axis=1))[0]])


def _contacts(upper: Boxes, lower: Boxes):
    gap = upper.lo[:, None, 2] - lower.hi[None, :, 2]
    x0 = np.maximum(upper.lo[:, None, 0], lower.lo[None, :, 0])
    x1 = np.minimum(upper.hi[:, None, 0], lower.hi[None, :, 0])
    y0 = np.maximum(upper.lo[:, None, 1], lower.lo[None, :, 1])
    y1 = np.minimum(upper.hi[:, None, 1], lower.hi[None, :, 1])
    ok = (gap >= -CONTACT_TOLERANCE_M) & (gap <= CONTACT_GAP_M) & (x1 - x0 > 1e-6) & (y1 - y0 > 1e-6)
    ok &= upper.owner[:, None] != lower.owner[None, :]
    return ok, (x0, y0, x1, y1)


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull (h, 2) of xy ``points`` (k, 2) (monotone chain)."""
    pts = sorted({(round(float(x), 9), round(float(y), 9)) for x, y in points})
    if len(pts) <= 2:
        return np.array(pts).reshape(-1, 2)

    def half(seq):
        out = []
        for p in seq:
            while len(out) >= 2 and _cross(out[-2], out[-1], p) <= 0.0:
                out.pop()
            out.append(p)
        return out[:-1]

    return np.array(half(pts) + half(pts[::-1]))


def _cross(o, a, b) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def inside_hull(point, hull: np.ndarray, margin: float = HULL_MARGIN_M) -> bool:
    """True when xy ``point`` lies in the convex polygon ``hull`` (h, 2), grown by ``margin`` (m)."""
    return len(hull) >= 3 and beyond_edges(point, hull) <= margin


def beyond_edges(point, hull: np.ndarray) -> float:
    """How far (m) xy ``point`` lies outside the counter-clockwise convex polygon ``hull`` (h, 2),
    h >= 3: its distance past the farthest edge line it is outside of, 0 inside."""
    worst = 0.0
    for a, b in zip(hull, np.roll(hull, -1, axis=0)):
        worst = max(worst, -edge_inside_m(a, b, point))
    return worst


def edge_inside_m(a, b, point) -> float:
    """Signed distance (m) of xy ``point`` inside the line of the counter-clockwise hull edge
    ``a`` -> ``b`` (negative outside)."""
    return _cross(a, b, point) / float(np.linalg.norm(np.asarray(b) - np.asarray(a)))


@dataclass(frozen=True, eq=False)
class SupportInfo:
    """What could carry one part at one pose: contacts and the bodies that confine it.

    com : (2,) xy of the centre of mass (m). owners : (r,) str, rects : (r, 4) contacts as in
    :func:`contact_rects`. confiners : ``{"+x": set, "-x": set, "+y": set, "-y": set}`` of
    bodies blocking a ``CONFINE_M`` shift.
    """

    com: np.ndarray
    owners: np.ndarray
    rects: np.ndarray
    confiners: dict

    @property
    def neighbours(self) -> set:
        """Every body this part's support could depend on."""
        return set(self.owners).union(*self.confiners.values())


def support_info(part: Boxes, com_xy, others: Boxes) -> SupportInfo:
    """Contacts and confiners of ``part`` among ``others`` (which may include the part itself)."""
    name = part.owner[0]
    owners, rects = contact_rects(part, others)
    confiners = {}
    for sign, label in ((1.0, "+"), (-1.0, "-")):
        for axis, axis_name in enumerate("xy"):
            direction = np.zeros(3)
            direction[axis] = sign
            confiners[label + axis_name] = sweep_hits(part, direction, CONFINE_M, others, ignore=[name])
    return SupportInfo(np.asarray(com_xy, float), owners, rects, confiners)


def unsupported_reason(info: SupportInfo, present) -> str:
    """'' when the part is supported by the bodies in ``present``, else why not."""
    keep = np.array([owner in present for owner in info.owners], bool)
    if not keep.any():
        return "nothing under it"
    rects = info.rects[keep]
    corners = np.concatenate([rects[:, [0, 1]], rects[:, [2, 1]], rects[:, [2, 3]], rects[:, [0, 3]]])
    if inside_hull(info.com, convex_hull(corners)):
        return ""
    held = {
        a: bool(info.confiners["+" + a] & present) and bool(info.confiners["-" + a] & present) for a in "xy"
    }
    in_x = rects[:, 0].min() - HULL_MARGIN_M <= info.com[0] <= rects[:, 2].max() + HULL_MARGIN_M
    in_y = rects[:, 1].min() - HULL_MARGIN_M <= info.com[1] <= rects[:, 3].max() + HULL_MARGIN_M
    if (held["x"] and held["y"]) or (held["y"] and in_x) or (held["x"] and in_y):
        return ""
    carriers = ", ".join(sorted(set(info.owners[keep])))
    return f"centre of mass outside its support on {carriers}"


# ----------------------------------------------------------------------------- parking orientation


def resting_rotation(part, pose: np.ndarray) -> np.ndarray:
    """(3, 3) rotation for parking: ``pose``'s if the part rests stably on its lowest face there,
    else the one putting the largest convex-hull facet that carries the centre of mass down."""
    rot = pose[:3, :3]
    if _rests_stably(part.mesh, rot):
        return rot
    hull = part.mesh.convex_hull
    for k in np.argsort(-np.round(hull.facets_area, 9), kind="stable"):
        turned = trimesh.geometry.align_vectors(hull.facets_normal[k], [0.0, 0.0, -1.0])[:3, :3]
        if _rests_stably(part.mesh, turned):
            return turned
    return rot


def _rests_stably(mesh, rot: np.ndarray) -> bool:
    vertices = np.asarray(mesh.vertices) @ rot.T
    low = vertices[vertices[:, 2] <= vertices[:, 2].min() + 1e-3, :2]
    return inside_hull((rot @ solid_centre_of_mass(mesh))[:2], convex_hull(low), margin=0.0)
