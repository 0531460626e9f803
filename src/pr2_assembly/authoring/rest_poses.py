"""How a part rests on a surface: its support points, footprint and stable resting rotations.

The support points are what the task checker and the simulator see of a part (its vertices and
the corners of its box pieces); its resting rotations are its convex hull's stable poses
(trimesh's quasi-static analysis), levelled to a yaw of the layout's own and ordered so that
every look of the part, and the rest it has at its goal, is among the few tried
(:mod:`.task_layout` lays the parts out with them). Units m, rad; poses 4x4.
"""

from __future__ import annotations

import numpy as np
import trimesh

from pr2_assembly.model import Part, work_clock
from pr2_assembly.model.ordering import quantised
from pr2_assembly.model.shapes import decompose

MAX_STABLE_POSES = 6
GOAL_REST_COS = float(np.cos(np.radians(10.0)))  # a rest "as at the goal": up within 10 degrees
_SUPPORT = work_clock.memo("rest_poses.support")  # mesh content -> support points


def rotation(axis: str, angle: float) -> np.ndarray:
    """4x4 rotation about a world axis ``"x"``/``"z"`` by ``angle`` (rad)."""
    c, s = np.cos(angle), np.sin(angle)
    m = np.eye(4)
    i, j = (1, 2) if axis == "x" else (0, 1)
    m[i, i], m[i, j], m[j, i], m[j, j] = c, -s, s, c
    return m


def support_points(mesh: trimesh.Trimesh) -> np.ndarray:
    """(N, 3) points of the part as the task checker and the simulator see it (mesh frame):
    its vertices and the corners of its box pieces (:func:`pr2_assembly.model.shapes.decompose`
    takes a board with small chamfers for its box, whose corners stand out of the chamfers)."""
    key = (hash(mesh), len(mesh.vertices), len(mesh.faces))  # shapes.decompose's content key
    if key not in _SUPPORT:
        corners = [
            (piece.pose @ np.append((np.asarray(signs) * 2 - 1) * piece.extents / 2, 1.0))[:3]
            for piece in decompose(mesh)
            if piece.kind == "box"
            for signs in np.ndindex(2, 2, 2)
        ]
        _SUPPORT[key] = np.vstack([mesh.vertices, *([np.asarray(corners)] if corners else [])])
    return _SUPPORT[key]


def footprint(mesh: trimesh.Trimesh, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """(x, y) lower and upper corners and lowest z of ``mesh`` at ``pose`` (:func:`support_points`)."""
    points = support_points(mesh) @ pose[:3, :3].T + pose[:3, 3]
    return points[:, :2].min(axis=0), points[:, :2].max(axis=0), float(points[:, 2].min())


def stable_rotations(part: Part, goal_up=None) -> list[tuple[np.ndarray, float]]:
    """Resting rotations (4x4, no translation) of the part's convex hull and their probabilities.

    At most :data:`MAX_STABLE_POSES`: first one of each look (height and footprint to the
    millimetre), most likely first, then each of those upside down (a leg on its other end, to
    match how it stands at its goal), then the rest by probability; so the rolls of a dowel lying
    down do not crowd out the dowel on its end. With ``goal_up`` (world up in the part frame at
    its goal, (3,)), the rest standing as at the goal (within :data:`GOAL_REST_COS`) is added
    when those missed it: a round leg's hull is a prism of many faces, each roll a look of its
    own, and they crowd out the leg on its narrow end, the one end it stands on at its goal.
    """
    hull = trimesh.convex.convex_hull(support_points(part.mesh))
    poses = []
    for rest, probability in _canonical_stable_poses(hull):
        extents = np.ptp(hull.vertices @ rest[:3, :3].T, axis=0)
        look = (round(extents[2], 3), round(extents[0] * extents[1], 6))
        poses.append((rest, float(probability), look, rest[2, :3]))  # row 2: world up in the part frame
    first, seen = [], set()
    for pose in poses:
        if pose[2] not in seen:
            seen.add(pose[2])
            first.append(pose)
    order = [i for i, p in enumerate(poses) if p is first[0] or any(p is f for f in first)]
    order += [i for i, p in enumerate(poses) if i not in order and any(_flip_of(p, f) for f in first)]
    order += [i for i in range(len(poses)) if i not in order]
    chosen = order[:MAX_STABLE_POSES]
    if goal_up is not None:
        up = np.asarray(goal_up, dtype=float) / np.linalg.norm(goal_up)
        as_at_goal = [i for i in order if float(poses[i][3] @ up) >= GOAL_REST_COS]
        if as_at_goal and not any(i in chosen for i in as_at_goal):
            chosen.append(as_at_goal[0])
    return [poses[i][:2] for i in chosen]


def _canonical_stable_poses(hull: trimesh.Trimesh) -> list[tuple[np.ndarray, float]]:
    """trimesh's stable poses as :func:`_level_rotation` of their up direction, most likely
    first, equally likely ones (a box's opposite faces, whose probabilities differ in the last
    bits from one CPU to another) by their rotation."""
    transforms, probabilities = trimesh.poses.compute_stable_poses(hull)
    poses = [(_level_rotation(t[2, :3]), float(p)) for t, p in zip(transforms, probabilities)]
    return sorted(poses, key=lambda p: (-quantised(p[1], 1e-6), quantised(p[0][:3, :3], 1e-6)))


def _level_rotation(up: np.ndarray) -> np.ndarray:
    """The rotation (4x4) that turns part-frame direction ``up`` to world up, with the part axis
    most nearly level (the first of equals) along world x.

    trimesh's own stable transforms turn a part about the vertical by whatever its analysis of
    the resting face gives: for a leg on its square end, a degenerate choice that swung by 17 or
    88 degrees when the vertices moved by 1e-14 m. The layout tries its own yaws from this one.
    """
    up = np.asarray(up, dtype=float) / np.linalg.norm(up)
    axis = np.eye(3)[int(np.argmin(quantised(np.abs(up))))]
    x = axis - (axis @ up) * up
    x /= np.linalg.norm(x)
    rest = np.eye(4)
    rest[:3, :3] = np.vstack([x, np.cross(up, x), up])  # rows: the world axes in the part frame
    return rest


def _flip_of(pose, other) -> bool:
    return pose[2] == other[2] and float(pose[3] @ other[3]) < -0.99
