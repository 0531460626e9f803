"""Does a leaning group rock over when a part lands on it? (ROS-free; the removal search and
the heuristic order's check call :func:`rock_reason` at every step.)

The standing rule (:mod:`.standing`) asks whether a group's centre of mass lies over where it
touches the table; it does not see how the group gets there. A group that leans on supports
a gap above the table (the support rule counts a part ``support.CONTACT_GAP_M`` above the table
as resting on it) tilts onto them until they touch: the chair on its front, seat and legs, leans
1.4 deg onto the legs' fronts 1.5 mm above the table. When the next part moves the centre of
mass back over the strip, the group falls back level when the hand lets go and its centre of
mass drops (:func:`lean_drop_m`); it rocks over the strip's other edge when that drop is more
than the rise it takes to tip over that edge (:func:`tip_barrier_m`). The test counts no loss
at the impact (a rocking block keeps most of its turn at a slender base), so it is safe.
Lengths in metres, angles in radians.

On a model (:func:`rock_reason`): a group's ground vertices (:func:`.standing.group_ground`)
within ``CONTACT_TOLERANCE_M`` of its lowest one touch; those higher (up to the support rule's
``CONTACT_GAP_M``) are near-contacts. A group whose centre of mass lies beyond the touching
hull at all (``LEAN_M``, a float's noise; not the static rules' 1 mm allowance: a centre 0.5 mm
beyond what touches still tilts) leans about that hull's edge onto its nearest near-contact
beyond it, a near-contact being no higher than ``CONTACT_GAP_M`` (what the support rule counts
as resting). When the next part brings the centre back inside, the group falls back level, and
:func:`rocks_over` judges it against the touching hull's edge that the fall carries the centre
towards (the first the ray along the fall meets; a side edge along it is never met).
"""

from __future__ import annotations

import math

import numpy as np

from pr2_assembly.task_planning.standing import (
    group_com,
    group_ground,
    held_by_obstacle,
    model_groups,
    outside_by,
)
from pr2_assembly.task_planning.support import CONTACT_GAP_M, convex_hull
from pr2_assembly.task_planning.sweeps import CONTACT_TOLERANCE_M

LEAN_M = 1e-6  # a centre this far beyond what touches leans (a float's noise does not)
PARALLEL_COS = 1e-6  # an edge whose normal is this close to square to the fall runs along it


def lean_angle_rad(gap_m: float, reach_m: float) -> float:
    """How far a group tilts about its contact edge onto a support ``gap_m`` above the table,
    ``reach_m`` beyond that edge."""
    return math.atan2(gap_m, reach_m)


def lean_drop_m(to_lean_edge_m: float, height_m: float, lean_rad: float) -> float:
    """How far the centre of mass drops when the group falls back level from ``lean_rad``
    about the edge it leans on, the centre ``to_lean_edge_m`` in from that edge and
    ``height_m`` above the table (level)."""
    return to_lean_edge_m * math.sin(lean_rad) + height_m * math.cos(lean_rad) - height_m


def tip_barrier_m(inside_m: float, height_m: float) -> float:
    """How far the centre of mass rises before the group tips over an edge it lies
    ``inside_m`` inside of, ``height_m`` above the table."""
    return math.hypot(inside_m, height_m) - height_m


def rocks_over(inside_m: float, to_lean_edge_m: float, height_m: float, lean_rad: float) -> bool:
    """True when falling back level from ``lean_rad`` tips the group over the other edge."""
    return lean_drop_m(to_lean_edge_m, height_m, lean_rad) > tip_barrier_m(inside_m, height_m)


def needed_inside_m(to_lean_edge_m: float, height_m: float, lean_rad: float) -> float:
    """How far inside the other edge the centre of mass must lie not to rock over it."""
    drop = max(0.0, lean_drop_m(to_lean_edge_m, height_m, lean_rad))
    return math.sqrt((height_m + drop) ** 2 - height_m**2)


def rock_reason(model, before, added: str) -> str:
    """'' unless a group of ``before`` parts (of an :class:`.disassembly.AssemblyModel`) that
    leans on near-contacts falls back level and rocks over once ``added`` is placed, else why;
    remembered per step."""
    key = ("rock", frozenset(before), added)
    if key not in model.standing:
        model.standing[key] = _rock_reason(model, frozenset(before), added)
    return model.standing[key]


def _rock_reason(model, before: frozenset, added: str) -> str:
    after = next(g for g in model_groups(model, before | {added}) if added in g)
    if held_by_obstacle(model, after):
        return ""
    why = []
    for old in model_groups(model, before):
        lean = _lean(model, old) if set(old) <= set(after) and not held_by_obstacle(model, old) else None
        if lean is not None:
            why.append(_fall_back(model, old, after, added, *lean))
    return "; ".join(w for w in why if w)


def _lean(model, group):
    """(edge point (2,), outward normal (2,), lean angle, touching level) when ``group`` leans
    on near-contacts beyond its touching hull's edge, else None."""
    points = group_ground(model, group)
    if len(points) == 0:
        return None
    level = points[:, 2].min()
    touching = points[points[:, 2] <= level + CONTACT_TOLERANCE_M]
    com = group_com(model, group)[:2]
    if outside_by(com, touching[:, :2]) <= LEAN_M:
        return None  # it stands level on what touches
    edge = _farthest_edge(com, _edges(touching[:, :2]))
    if edge is None:
        return None
    a, normal = edge
    reach = (points[:, :2] - a) @ normal
    height = points[:, 2] - level
    beyond = (reach > LEAN_M) & (height > CONTACT_TOLERANCE_M) & (height <= CONTACT_GAP_M)
    if not beyond.any():
        return None  # nothing to lean on: the static rule's topple
    angles = np.arctan2(height[beyond], reach[beyond])
    return a, normal, float(angles.min()), float(level)


def _fall_back(model, old, after, added, a, normal, lean: float, level: float) -> str:
    com = group_com(model, after)
    to_lean_edge = float((a - com[:2]) @ normal)
    if to_lean_edge < -LEAN_M:
        return ""  # it still leans the same way: no fall back
    points = group_ground(model, after)
    touching = points[points[:, 2] <= level + CONTACT_TOLERANCE_M, :2]
    inside = _rolled_over_inside(com[:2], _edges(touching), normal)
    if inside is None:
        return ""
    height = float(com[2] - level)
    if not rocks_over(inside, to_lean_edge, height, lean):
        return ""
    needed = needed_inside_m(to_lean_edge, height, lean)
    return (
        f"{', '.join(old)} lean {math.degrees(lean):.2f} deg on near-contacts and, once {added} is "
        f"placed, fall back level and rock over: {', '.join(after)} have their centre of mass "
        f"{inside * 1000:.1f} mm inside the edge, {needed * 1000:.1f} mm needed"
    )


def _rolled_over_inside(com, edges: list, lean_normal) -> float | None:
    """How far (m) ``com`` (2,) lies inside the edge that falling back from the lean carries it
    towards (the first of ``edges`` the ray from it along ``-lean_normal`` meets), or None; an
    edge along the ray (a side) is never met."""
    ahead = [(b, n, -float(n @ lean_normal)) for b, n in edges]
    met = [(float((b - com) @ n) / cos, float((b - com) @ n)) for b, n, cos in ahead if cos > PARALLEL_COS]
    if not met:
        return None
    return min(met, key=lambda m: (round(m[0], 9), round(m[1], 9)))[1]  # nearest along the ray


def _edges(points: np.ndarray) -> list:
    """(point on the edge (2,), outward unit normal (2,)) of the convex hull of xy ``points``;
    a segment (a line contact) has its line twice, one normal each way; a point none."""
    hull = convex_hull(points)
    if len(hull) < 2:
        return []
    if len(hull) == 2:
        d = (hull[1] - hull[0]) / np.linalg.norm(hull[1] - hull[0])
        n = np.array([d[1], -d[0]])
        return [(hull[0], n), (hull[0], -n)]
    out = []
    for a, b in zip(hull, np.roll(hull, -1, axis=0)):
        d = (b - a) / np.linalg.norm(b - a)
        out.append((a, np.array([d[1], -d[0]])))  # counter-clockwise: outward is to the right
    return out


def _farthest_edge(point, edges: list):
    """The edge of ``edges`` whose line ``point`` lies farthest beyond, or None."""
    if not edges:
        return None
    return max(edges, key=lambda edge: round(float((np.asarray(point) - edge[0]) @ edge[1]), 9))
