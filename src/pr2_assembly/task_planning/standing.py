"""Does a partial assembly stand? Groups of parts fastened or resting together (ROS-free; metres).

The per-part support rule (:mod:`.support`) asks whether each part is carried; a group of parts
fastened or resting on each other can still topple as one: a chair's back standing on its edge
carries itself, but with the seat fastened to it their joint centre of mass lies beyond the
strip it stands on. A group (the connected parts over "fastened to" and "resting on") stands
when its centre of mass (each part's loader centre, weighted by its mass, as the simulator
weighs it) projects into the convex hull of its contact points with the obstacles, within
``HULL_MARGIN_M``. The contact points are the mesh vertices of a part within ``LOW_BAND_M`` of
its lowest vertex over a carrying obstacle's contact rectangle (the real touching strip, not
the piece boxes, which may be wider than the mesh that touches). A group held sideways by an
obstacle (a hole or slot in it), or touching no obstacle, is left to the per-part rule.

Tip margin: a group must also tilt ``MIN_TIP_ANGLE_RAD`` about its contact hull's nearest edge
before its centre passes over it (:func:`tip_angle_rad`): the centre inside by its height times
tan 2 deg. A hull of one or two points (a point or line contact) cannot tilt at all and is
refused. The chair on its front found a group 0.13 mm inside a 30 mm strip, 69 mm up
(0.11 deg), which only the simulator's pieces and soft contacts decide. So here the 1 mm
allowance ``HULL_MARGIN_M`` lets nothing through; it only picks the wording: a centre more than
1 mm beyond topples, one 0-1 mm beyond (or on a line contact) stands on a knife edge, said as
how far beyond it lies rather than as a negative angle.

Not covered: the margin judges only whole groups of two or more parts on the obstacles. A
single part on the table, or a tall part standing on another part's narrow edge (a group's
inner contact), is judged only by the per-part rule's 1 mm hull allowance
(:func:`.support.unsupported_reason`). Applying the margin there could refuse shipped worlds,
so it waits for their tests.
"""

from __future__ import annotations

import numpy as np

from pr2_assembly.model.solids import solid_centre_of_mass
from pr2_assembly.task_planning.support import HULL_MARGIN_M, beyond_edges, convex_hull, edge_inside_m

LOW_BAND_M = 1e-3  # vertices this far above a part's lowest one over a carrier touch it
# A standing group must tilt this far before its centre of mass passes over its support's edge:
# the simulator's pieces, their soft contacts and a release's nudge are not exact to 0.1 mm.
MIN_TIP_ANGLE_RAD = np.radians(2.0)


def groups(names, linked) -> list[list[str]]:
    """Connected components (sorted lists) of ``names`` over ``linked(name) -> set`` of names."""
    left, out = set(names), []
    for start in sorted(names):
        if start not in left:
            continue
        group, todo = set(), [start]
        while todo:
            name = todo.pop()
            if name in left:
                left.discard(name)
                group.add(name)
                todo.extend(linked(name) & left)
        out.append(sorted(group))
    return out


def ground_points(mesh, pose: np.ndarray, rects: np.ndarray) -> np.ndarray:
    """(k, 2) xy of ``mesh``'s vertices at ``pose`` (4x4) that touch the carriers' contact
    ``rects`` (r, 4) ``[x0, y0, x1, y1]``: over a rectangle and within ``LOW_BAND_M`` of the
    lowest such vertex."""
    return ground_vertices(mesh, pose, rects)[:, :2]


def ground_vertices(mesh, pose: np.ndarray, rects: np.ndarray) -> np.ndarray:
    """(k, 3) the vertices of :func:`ground_points`, with their heights."""
    vertices = np.asarray(mesh.vertices) @ pose[:3, :3].T + pose[:3, 3]
    over = np.zeros(len(vertices), bool)
    for x0, y0, x1, y1 in rects:
        over |= (
            (vertices[:, 0] >= x0 - HULL_MARGIN_M)
            & (vertices[:, 0] <= x1 + HULL_MARGIN_M)
            & (vertices[:, 1] >= y0 - HULL_MARGIN_M)
            & (vertices[:, 1] <= y1 + HULL_MARGIN_M)
        )
    if not over.any():
        return np.zeros((0, 3))
    low = vertices[over]
    return low[low[:, 2] <= low[:, 2].min() + LOW_BAND_M]


def outside_by(point, points: np.ndarray) -> float:
    """How far (m) xy ``point`` lies beyond the convex hull of ``points`` (k, 2): 0 inside, else
    its distance past the farthest edge line it is outside of (a hull of one or two points, a
    line contact such as a rod lying down, is a point or a segment); inf without points."""
    hull = convex_hull(points)
    point = np.asarray(point, float)
    if len(hull) == 0:
        return np.inf
    if len(hull) < 3:
        a, b = hull[0], hull[-1]
        edge = b - a
        t = float(np.clip((point - a) @ edge / max(float(edge @ edge), 1e-18), 0.0, 1.0))
        return float(np.linalg.norm(point - (a + t * edge)))
    return beyond_edges(point, hull)


def topple_reason(model, present) -> str:
    """'' when every group of ``present`` parts stands on the obstacles of ``model`` (an
    :class:`.disassembly.AssemblyModel`), else why not; remembered per set of parts."""
    present = frozenset(present)
    cache = model.standing
    if present not in cache:
        cache[present] = _topple_reason(model, present)
    return cache[present]


def _topple_reason(model, present: frozenset) -> str:
    why = [_group_reason(model, group) for group in model_groups(model, present) if len(group) > 1]
    return "; ".join(w for w in why if w)


def model_groups(model, present) -> list[list[str]]:
    """The groups of ``present`` parts of ``model``: connected over "fastened to" and "resting on"."""
    links = {name: set() for name in present}
    for name in present:
        for other in (model.fastened[name] | set(model.support[name].owners)) & present:
            links[name].add(other)
            links[other].add(name)
    return groups(present, links.__getitem__)


def held_by_obstacle(model, group) -> bool:
    """True when a part of ``group`` sits in an obstacle's hole or slot (the per-part rule judges it)."""
    infos = [model.support[name] for name in group]
    return any(set().union(*info.confiners.values()) & model.obstacle_names for info in infos)


def group_ground(model, group) -> np.ndarray:
    """(k, 3) the vertices where ``group``'s parts touch (or nearly touch) their carrying obstacles."""
    return np.concatenate([_ground_points(model, name) for name in group])


def group_com(model, group) -> np.ndarray:
    """(3,) the mass-weighted centre of mass of ``group``'s parts at their goals."""
    masses = np.array([model.task.part(name).mass for name in group])
    centres = []
    for name in group:
        part = model.task.part(name)
        centres.append(part.goal[:3, :3] @ solid_centre_of_mass(part.mesh) + part.goal[:3, 3])
    return masses @ np.array(centres) / masses.sum()


def _group_reason(model, group: list) -> str:
    if held_by_obstacle(model, group):
        return ""  # held in an obstacle's hole or slot: the per-part rule judges it
    ground = group_ground(model, group)
    if not len(ground):
        return ""
    com = group_com(model, group)
    carriers = ", ".join(
        sorted({o for n in group for o in model.support[n].owners if o in model.obstacle_names})
    )
    beyond = outside_by(com[:2], ground[:, :2])
    if beyond > HULL_MARGIN_M:
        return (
            f"{', '.join(group)} topple together: their centre of mass lies {beyond * 1000:.1f} mm "
            f"beyond where they touch {carriers}"
        )
    return _knife_edge_reason(group, com, ground, carriers)


def tip_angle_rad(com, ground: np.ndarray) -> float:
    """How far (rad) a group with centre of mass ``com`` (3,) on its ``ground`` vertices (k, 3)
    tilts about the nearest edge of their hull before its centre passes over it (negative
    outside). A hull of fewer than three points (a point, or a line such as a rod lying down)
    is a knife edge: 0 or less (minus its distance from the point or segment), so refused."""
    hull = convex_hull(ground[:, :2])
    height = max(float(com[2] - ground[:, 2].min()), 1e-9)
    if len(hull) < 3:
        return float(np.arctan2(-outside_by(com[:2], ground[:, :2]), height))
    inside = min(edge_inside_m(a, b, com[:2]) for a, b in zip(hull, np.roll(hull, -1, axis=0)))
    return float(np.arctan2(inside, height))


def _knife_edge_reason(group, com, ground: np.ndarray, carriers: str) -> str:
    angle = tip_angle_rad(com, ground)
    if round(angle, 9) >= round(MIN_TIP_ANGLE_RAD, 9):  # not on a float's last bits
        return ""
    height = float(com[2] - ground[:, 2].min())
    head = f"{', '.join(group)} stand on a knife edge on {carriers}: their centre of mass, "
    head += f"{height * 1000:.0f} mm up,"
    needed = f"{np.degrees(MIN_TIP_ANGLE_RAD):.0f} deg needed"
    if angle <= 0.0:  # on or just beyond the edge (a line contact has no inside)
        beyond = outside_by(com[:2], ground[:, :2])
        return f"{head} lies {beyond * 1000:.1f} mm beyond the edge of where they touch, {needed}"
    return f"{head} tips over at {np.degrees(angle):.2f} deg of tilt, {needed}"


def _ground_points(model, name: str) -> np.ndarray:
    key = ("points", name)
    if key not in model.standing:
        info, part = model.support[name], model.task.part(name)
        keep = np.array([owner in model.obstacle_names for owner in info.owners], bool)
        rects = info.rects[keep] if len(keep) else np.zeros((0, 4))
        model.standing[key] = ground_vertices(part.mesh, part.goal, rects)
    return model.standing[key]
