"""Which parts a part is fastened to once seated: the task's ``connections`` (both ways) and,
with ``fasten: contact``, every part it touches at its goal (within the contact tolerance).

One definition for the task planner (a fastened neighbour carries the part) and the simulator
(an ODE fixed joint once the part is seated).

A screw with a thread axis also says how its two parts come apart: only along the axis
(:func:`screw_axes`), the way a threaded leg turns out of its hole; and a part threaded on two
axis lines never turns (:func:`unturnable_partners`).
"""

from __future__ import annotations

import numpy as np

from pr2_assembly.model.collision import CollisionBody, min_distance
from pr2_assembly.model.connections import ThreadPair
from pr2_assembly.model.geometry import invert, pose_error

# A part this close to its goal is seated (the evaluation allows 10 mm): the simulator fastens
# it there, and a replan predicts that it will (one rule for both)
SEAT_POSITION_M = 0.005
SEAT_ORIENTATION_RAD = 0.05

SAME_LINE_M = 0.003
"""Two threads of a part lie on one axis line when they are parallel (within 2.6 deg) and this
near each other (a bolt through two nuts on one line: one turn drives both)."""
SAME_LINE_COS = 0.999


def fastened_partners(task) -> dict[str, frozenset]:
    """``{part name: frozenset of part names}`` it is fastened to (symmetric)."""
    partners: dict[str, set] = {p.name: set() for p in task.parts}
    for connection in task.contacts.connections:
        a, b = connection.parts
        partners[a].add(b)
        partners[b].add(a)
    if task.contacts.fasten == "contact":
        for a, b in touching_at_goal(task):
            partners[a].add(b)
            partners[b].add(a)
    return {name: frozenset(others) for name, others in partners.items()}


def touching_at_goal(task) -> list[tuple[str, str]]:
    """Pairs of parts closer than the contact tolerance (m) to each other at their goals.

    Measured with FCL distances (triangle pieces cannot be grown to find neighbours), for the
    pairs whose world bounds, grown by the tolerance, overlap.
    """
    tolerance = task.contact_tolerance_m
    bodies = {p.name: CollisionBody(p.mesh, p.goal, shared=True) for p in task.parts}  # BVHs built once
    bounds = {p.name: p.mesh.copy().apply_transform(p.goal).bounds for p in task.parts}
    names = list(bodies)
    pairs = []
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            (lo_a, hi_a), (lo_b, hi_b) = bounds[a], bounds[b]
            if np.any(lo_a > hi_b + tolerance) or np.any(lo_b > hi_a + tolerance):
                continue
            if min_distance(bodies[a], bodies[b]) <= tolerance + 1e-9:
                pairs.append((a, b))
    return pairs


def screw_axes(task) -> dict[str, dict[str, np.ndarray]]:
    """``{part: {partner: (3,) world unit axis at the goals}}`` of the threaded screws (symmetric)."""
    goals = {p.name: p.goal for p in task.parts}
    axes: dict[str, dict[str, np.ndarray]] = {p.name: {} for p in task.parts}
    for connection in task.contacts.threads():
        a, b = connection.parts
        _, axis = connection.thread.in_world(goals[a])
        axes[a][b] = axes[b][a] = axis / np.linalg.norm(axis)
    return axes


def thread_pairs(task) -> dict[str, dict[str, ThreadPair]]:
    """``{part: {partner: ThreadPair}}`` of the threaded screws (symmetric)."""
    goals = {p.name: p.goal for p in task.parts}
    pairs: dict[str, dict] = {p.name: {} for p in task.parts}
    for connection in task.contacts.threads():
        a, b = connection.parts
        pair = ThreadPair(a, b, connection.thread, invert(goals[b]) @ goals[a])
        pairs[a][b] = pairs[b][a] = pair
    return pairs


def within_seat(error) -> bool:
    """True when ``error`` (position m, rotation rad; :func:`.geometry.pose_error`) is within
    the seat tolerances."""
    return error[0] <= SEAT_POSITION_M and error[1] <= SEAT_ORIENTATION_RAD


def seated_pair(pose, goal, other_pose, other_goal) -> bool:
    """True when a part at ``pose`` (4x4, world) is fastened to a partner at ``other_pose``:
    both within the seat tolerances of their goals, or the part seated against the partner
    (its pose in the partner's frame within the tolerances of the goals': the holes line up
    wherever the pair is)."""
    both = within_seat(pose_error(pose, goal)) and within_seat(pose_error(other_pose, other_goal))
    return both or within_seat(pose_error(invert(other_pose) @ pose, invert(other_goal) @ goal))


def unturnable_partners(task) -> dict[str, frozenset]:
    """``{part: its thread partners}`` for a part threaded on more than one axis line (a seat
    with two threaded legs and two bolts); an empty set for every other part.

    A part leaves a thread by turning about its axis, and a rigid part cannot turn about two
    lines at once: such a part never screws in or out, its partners do. So every thread partner
    that is there blocks it along every direction, its axes too (the nuts on a seat's two bolts
    go on after the seat, not before it with the seat screwed into both)."""
    lines: dict[str, dict] = {p.name: {} for p in task.parts}
    goals = {p.name: p.goal for p in task.parts}
    for connection in task.contacts.threads():
        a, b = connection.parts
        point, axis = connection.thread.in_world(goals[a])
        lines[a][b] = lines[b][a] = (np.asarray(point), np.asarray(axis) / np.linalg.norm(axis))
    return {
        name: frozenset(found) if _several_lines(list(found.values())) else frozenset()
        for name, found in lines.items()
    }


def _several_lines(lines: list) -> bool:
    """Do the (point, unit axis) lines (world) not all lie on the first one?"""
    if not lines:
        return False
    point, axis = lines[0]
    for other, other_axis in lines[1:]:
        offset = other - point
        if (
            abs(float(axis @ other_axis)) < SAME_LINE_COS
            or np.linalg.norm(offset - (offset @ axis) * axis) > SAME_LINE_M
        ):
            return True
    return False
