"""A push with the fingertips pointing down: the hand reaches over and behind a low part.

The pushes of :mod:`.push_motion` lead with the fingertips along the push direction (level, or
tilted 30-50 deg down), so the wrist trails the part: a push *toward* the robot would have the
hand reach past the part and point back at the shoulder, which no PR2 arm does. A person pulls
a board lying flat on a table toward them by putting the fingers down behind its far edge and
drawing the hand back. :func:`hook_grasp` is that contact: the closed gripper pointing down
(leaning up to :data:`LEANS_RAD` away from the push), its fingertips :data:`CLEAR_M` over the
part's lowest point and touching its rear face. It is a closed (width 0) :class:`Grasp` as
:func:`.push_motion.push_grasp` gives, so :func:`.push_step.push_segments` plans the push the
same way: the approach straight down along the tool's x, the push along the direction, the
retreat back up. Poses are 4x4 (part frame unless named); units m and rad.
"""

from __future__ import annotations

import functools

import fcl
import numpy as np
import trimesh

from pr2_assembly.model import Grasp
from pr2_assembly.robot.link_shapes import gripper_shapes_in_tool

CLEAR_M = 0.005
"""The unpadded fingertips' lowest point this far over the part's lowest point (the surface it
lies on): the planners pad the gripper by 5 mm (at 2-3 mm no push of kit_chair's seat was
planned, at 4 mm only some), and the contact on a 16 mm board's rear face is still 11 mm tall."""
LEANS_RAD = tuple(np.radians((-20.0, -35.0, 0.0, 20.0, 50.0)))
"""How far the downward tool leans back against the push (the wrist nearer the robot when it
pulls), tried in order; a negative lean tips the fingertips forward, under the rear edge: the
arm, pressed back by the part, then rides down onto the surface, not up over a thin board's edge
(kit_chair's 16 mm seat drawn 3 cm moved 22-25 mm so, 0-10 mm leaning back)."""
ASIDES_M = (0.0, 0.03, -0.03)
"""How far to the left of the part's centre line the fingertips push, tried in order (a hand
reaching in between two walls from one side keeps its forearm off the wall on that side)."""
ROLLS_RAD = (0.0, np.pi / 2)
"""Rolls about the downward tool tried: the closed fingertips are symmetric under a half turn,
and the wrist roll turns without limit, so two of the push-home's four (each pusher is
planned anew, and the other arm's move home with it)."""
UP = np.array([0.0, 0.0, 1.0])
CLOSED_GAP_M = 0.002  # the pushing gripper's finger gap (as :data:`.push_step.PUSH_GAP_CLOSED_M`)


def hook_grasp(
    part, goal: np.ndarray, direction: np.ndarray, roll: float, lean: float = 0.0, aside: float = 0.0
) -> Grasp:
    """The downward fingertips' tool pose on ``part`` (part frame) for a push along
    ``direction`` (world, horizontal, at ``goal``): the tool's x straight down, turned by
    ``lean`` (rad) about the horizontal axis across the push so that it points back against
    it, rolled by ``roll`` about the direction; placed so that the closed fingertips touch the
    part's rear face where they meet it (:func:`rear_support`, within the fingertips' reach
    across the push and up; across from the part's centre, ``aside`` (m) to the left of the
    push from there) with their lowest corner :data:`CLEAR_M` over the part's lowest point."""
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    rotation = _down_frame(d, roll, lean)  # world
    corners = fingertip_corners() @ rotation.T  # (N, 3) world offsets from the tool point
    vertices = np.asarray(part.mesh.vertices, dtype=float) @ goal[:3, :3].T  # world offsets from the origin
    centre = goal[:3, :3] @ np.asarray(part.mesh.center_mass, dtype=float)
    across = centre - (centre @ d) * d
    across[2] = 0.0
    left = np.array([-d[1], d[0], 0.0])
    tool = across + aside * left  # through the centre across the push
    tool[2] = float(vertices[:, 2].min()) + CLEAR_M - float(corners[:, 2].min())
    # the fingertips within the part's height (a leaning hand meets the part below its top)
    tips = _cut(trimesh.convex.convex_hull(corners + tool), vertices[:, 2].min(), vertices[:, 2].max())
    band = ((tips @ left).min(), (tips @ left).max()), (tips[:, 2].min(), tips[:, 2].max())
    rear = rear_support(vertices, part.mesh.faces, d, band)
    tool += (rear - float((tips @ d).max())) * d  # the fingertips' front on the rear face
    pose = np.eye(4)
    pose[:3, :3] = goal[:3, :3].T @ rotation
    pose[:3, 3] = goal[:3, :3].T @ tool
    leaning = f"_lean{round(np.degrees(lean))}" if lean else ""
    beside = f"_aside{round(aside * 1000)}" if aside else ""
    return Grasp(f"hook_{round(np.degrees(roll))}{leaning}{beside}", "any", pose, 0.0)


def _cut(hull, low: float, high: float) -> np.ndarray:
    """The points (K, 3) of the convex ``hull`` (a Trimesh) cut to heights ``low``..``high``
    (m); all its vertices when the band misses it."""
    points, _faces = _sliced(hull.vertices, hull.faces, ((UP, UP * low), (-UP, UP * high)))
    return points if len(points) else np.asarray(hull.vertices, dtype=float)


def _sliced(vertices, faces, planes) -> tuple:
    """(the points (K, 3) of the faces of the mesh (``vertices``, ``faces``) on the positive side
    of every plane of ``planes`` ((normal, point on it), ...); their faces)."""
    points, kept = np.asarray(vertices, dtype=float), np.asarray(faces)
    for normal, origin in planes:
        if len(kept) == 0:
            break
        points, kept = trimesh.intersections.slice_faces_plane(points, kept, normal, origin)[:2]
    return (points[np.unique(kept)] if len(kept) else np.empty((0, 3))), kept


def rear_support(vertices: np.ndarray, faces: np.ndarray, direction: np.ndarray, band: tuple) -> float:
    """How far back (m, the least of ``p @ direction``) the surface of the mesh (``vertices``
    (N, 3), ``faces`` (M, 3)) reaches within ``band`` = ((lo, hi) to the left of the horizontal
    ``direction``, (lo, hi) up): the part's rear face where the fingertips meet it, not the plane
    of its farthest point (a board cut at a slant, or round, is farther forward there). The mesh
    is cut to the band's four planes (:func:`trimesh.intersections.slice_faces_plane`); the
    farthest point of the whole mesh when the band misses it."""
    d = np.asarray(direction, dtype=float)
    left = np.array([-d[1], d[0], 0.0])
    (left_lo, left_hi), (up_lo, up_hi) = band
    planes = ((left, left * left_lo), (-left, left * left_hi), (UP, UP * up_lo), (-UP, UP * up_hi))
    points, _faces = _sliced(vertices, faces, planes)
    return float(((points if len(points) else np.asarray(vertices, dtype=float)) @ d).min())


def _down_frame(direction: np.ndarray, roll: float, lean: float) -> np.ndarray:
    """A rotation (3, 3, world) whose x points down, tipped by ``lean`` toward ``-direction``,
    and whose z lies along the push (turned with the lean), rolled by ``roll`` about x."""
    x = np.array([0.0, 0.0, -1.0]) * np.cos(lean) - direction * np.sin(lean)
    z = direction - (direction @ x) * x
    z /= np.linalg.norm(z)
    y = np.cross(z, x)
    c, s = np.cos(roll), np.sin(roll)
    return np.column_stack([x, c * y + s * z, -s * y + c * z])


@functools.lru_cache(maxsize=1)
def _corners() -> tuple:
    points = []
    for geometry, in_tool in gripper_shapes_in_tool(CLOSED_GAP_M, padded=False):
        if not isinstance(geometry, fcl.Box):
            continue
        half = np.asarray(geometry.side, dtype=float) / 2.0
        signs = np.array([[a, b, c] for a in (-1, 1) for b in (-1, 1) for c in (-1, 1)], dtype=float)
        box = (signs * half) @ in_tool[:3, :3].T + in_tool[:3, 3]
        if float(box[:, 0].min()) > -0.02:  # the fingertips: the boxes ahead of the fingers
            points.append(box)
    return tuple(map(tuple, np.vstack(points)))


def fingertip_corners() -> np.ndarray:
    """The corners (N, 3) of the closed, unpadded fingertip boxes in the tool frame (the
    simulator's primitives)."""
    return np.array(_corners())


@functools.lru_cache(maxsize=1)
def hook_pushers() -> tuple:
    """The downward pushes tried, in order: each lean (:data:`LEANS_RAD`), each place aside
    (:data:`ASIDES_M`), each roll of :data:`ROLLS_RAD`; callables
    ``(part, goal, direction) -> Grasp`` for :func:`.push_step.push_segments`."""
    return tuple(
        functools.partial(_hook, roll=roll, lean=lean, aside=aside)
        for lean in LEANS_RAD
        for aside in ASIDES_M
        for roll in ROLLS_RAD
    )


def _hook(part, goal, direction, *, roll: float, lean: float, aside: float) -> Grasp:
    return hook_grasp(part, goal, direction, roll, lean, aside)
