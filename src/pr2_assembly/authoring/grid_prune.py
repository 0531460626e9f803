"""Grid positions where a hold's open gripper is known to hit the work surface's top: the
layout's walk skips them without a collision check (:func:`doomed`).

A part lying flat whose best grasp closes the fingers under it fails the gripper clearance at
every grid point of the surface, and the layout (the best tier at every position before the
next) asked FCL once a point, on a grid that grows with the table. The surface's top is a box
with a vertical axis: a vertical prism. Where the gripper's footprint (in x, y) lies inside the
prism's cross-section, the gripper meets the prism exactly where it meets the unbounded
horizontal slab between the prism's bottom and top, and that does not change as the gripper
moves in x, y. So a hold whose gripper hits the slab at one position hits the surface's box at
every position whose footprint lies inside, and fails there whatever else the check would find.
The slab is tested with its top :data:`DEPTH_M` lower, so that only a clear hit is pruned (a
gripper just touching the top is checked at every point, as before). Poses are 4x4 world
arrays; units m.
"""

from __future__ import annotations

import fcl
import numpy as np

from pr2_assembly.authoring.grasp_reach import approach_of
from pr2_assembly.model.collision import shared_geometries
from pr2_assembly.robot.gripper import offset_along_approach, open_width

DEPTH_M = 1e-3
"""How far (m) below the surface's top the gripper must reach for a position to be skipped."""
VERTICAL_COS = 1.0 - 1e-9  # a box axis this close to world z makes the box a vertical prism
TOP_TOLERANCE_M = 1e-6  # a box whose top is this close to the surface's z is the surface's top
SLAB_HALF_M = 100.0  # half the test slab's extent in x, y: far beyond any gripper


class SurfaceTop:
    """The box of ``resting`` (``[(trimesh, (4, 4) pose)]``) whose top is the surface at
    height ``z`` (m), a vertical prism; None from :meth:`of` when there is none."""

    def __init__(self, pose: np.ndarray, extents: np.ndarray, axis: int):
        self.pose, self.extents, self.axis = pose, extents, axis
        self.across = [k for k in range(3) if k != axis]  # the box axes that lie level
        self._slab: dict[tuple, fcl.CollisionObject] = {}

    @classmethod
    def of(cls, resting, z: float) -> SurfaceTop | None:
        found = []
        for mesh, pose in resting:
            pieces, _ = shared_geometries(mesh)
            for piece in pieces:
                if piece.kind != "box":
                    continue
                world = np.asarray(pose, float) @ piece.pose
                axis = int(np.argmax(np.abs(world[2, :3])))
                top = world[2, 3] + piece.extents[axis] / 2
                if abs(world[2, axis]) >= VERTICAL_COS and abs(top - z) <= TOP_TOLERANCE_M:
                    area = float(np.prod([piece.extents[k] for k in range(3) if k != axis]))
                    found.append((area, world, np.asarray(piece.extents, float), axis))
        if not found:
            return None
        _, world, extents, axis = max(found, key=lambda f: f[0])  # the first of equals
        return cls(world, extents, axis)

    def hit(self, objects) -> bool:
        """Whether FCL ``objects`` meet the slab below the top (lowered by :data:`DEPTH_M`),
        unbounded in x, y (a box centred under the objects, :data:`SLAB_HALF_M` each way)."""
        centre = np.mean([o.getTranslation() for o in objects], axis=0)
        slab = self._slab_at(centre[:2])
        request, result = fcl.CollisionRequest(), fcl.CollisionResult()
        return any(fcl.collide(o, slab, request, result) for o in objects)

    def _slab_at(self, xy: np.ndarray) -> fcl.CollisionObject:
        height = self.extents[self.axis] - DEPTH_M
        sides = [2 * SLAB_HALF_M] * 3
        sides[self.axis] = height
        pose = self.pose.copy()
        pose[:2, 3] = xy
        pose[2, 3] -= DEPTH_M / 2
        return fcl.CollisionObject(fcl.Box(*sides), fcl.Transform(pose[:3, :3], pose[:3, 3]))

    def inside(self, corners: np.ndarray) -> np.ndarray:
        """``(P,)`` bool: the ``(P, 4, 2)`` footprint corners (world x, y) all lie in the
        prism's cross-section (its level axes have no z component)."""
        ok = np.ones(corners.shape[0], dtype=bool)
        for k in self.across:
            along = (corners - self.pose[:2, 3]) @ self.pose[:2, k]
            ok &= np.all(np.abs(along) <= self.extents[k] / 2, axis=1)
        return ok


def bounding_radius(geometry) -> float:
    """Radius (m) of a sphere round an FCL primitive's centre that holds it (inf: unknown)."""
    if isinstance(geometry, fcl.Box):
        return float(np.linalg.norm(geometry.side) / 2)
    if isinstance(geometry, fcl.Cylinder):
        return float(np.hypot(geometry.radius, geometry.lz / 2))
    if isinstance(geometry, fcl.Capsule):
        return float(geometry.radius + geometry.lz / 2)
    if isinstance(geometry, fcl.Sphere):
        return float(geometry.radius)
    return np.inf


def doomed(reach, options, top: SurfaceTop | None, positions: np.ndarray) -> list[np.ndarray]:
    """For each option ``(pose, lo, hi, holds, probability)`` (:func:`.task_layout.pick_options`,
    posed at the origin), ``(H, P)`` bool: hold ``h`` is known to fail at ``positions[p]``
    (``(P, 2)`` x, y added to the pose) because a gripper of it hits the surface's top there."""
    found = []
    for pose, _, _, holds, _ in options:
        rows = [_doomed_hold(reach, hold, pose, top, positions) for hold in holds]
        found.append(np.array(rows, dtype=bool).reshape(len(holds), len(positions)))
    return found


def _doomed_hold(reach, hold, pose: np.ndarray, top: SurfaceTop | None, positions: np.ndarray):
    none = np.zeros(len(positions), dtype=bool)
    if top is None:
        return none
    back = approach_of(hold)
    for _, grasp in hold.grasps:
        objects = reach.gripper_at(pose, grasp, back)
        if not top.hit(objects):
            continue
        corners = _footprint_corners(reach, pose, grasp, back)
        if corners is None:
            return none
        return top.inside(corners[None] + positions[:, None, :])
    return none


def _footprint_corners(reach, pose: np.ndarray, grasp, back: float) -> np.ndarray | None:
    """(4, 2) corners of an x, y box round the gripper at the grasp and the pre-grasp ``back``
    m behind it (each shape's bounding sphere), or None for a shape of unknown size."""
    tool = pose @ grasp.tool_in_part
    shapes = reach.gripper_shapes(open_width(grasp))
    radii = np.array([bounding_radius(g) for g, _ in shapes])
    if not np.all(np.isfinite(radii)):
        return None
    offsets = np.array([offset for _, offset in shapes])
    centres = np.concatenate([(t @ offsets)[:, :2, 3] for t in (tool, offset_along_approach(tool, back))])
    radii = np.concatenate([radii, radii])[:, None]
    lo, hi = (centres - radii).min(axis=0), (centres + radii).max(axis=0)
    return np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
