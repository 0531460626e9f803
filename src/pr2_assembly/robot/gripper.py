"""The PR2 gripper's geometry: where the tool frame is, where the fingers open, ray hits.

A grasp is the ``gripper_tool_frame`` pose in the part frame (tool x = approach direction,
fingers close along tool y). Part and tool poses are 4x4 world arrays; units m, rad.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from pr2_assembly.model import Grasp, Task, work_clock
from pr2_assembly.model.geometry import invert
from pr2_assembly.robot import robot_model
from pr2_assembly.robot.kinematic_tree import origin_matrix

APPROACH_CLEARANCE_M = 0.02
"""Fingers open this much wider than the part before the approach."""


def torso_pose(task: Task) -> np.ndarray:
    """torso_lift_link in the world (4x4): base pose, URDF joint origins, torso height.

    ``base_footprint -> base_link -> torso_lift_link`` with the prismatic torso joint at
    ``task.robot.torso_height`` (m); 0.790675 m + height above the footprint, 5 cm back.
    """
    footprint, lift = _torso_chain(float(task.robot.torso_height))
    return task.robot.base_pose @ footprint @ lift  # the same products, in the same order, as uncached


@lru_cache(maxsize=16)
def _torso_chain(torso_height: float) -> tuple[np.ndarray, np.ndarray]:
    """``base_footprint -> base_link`` and ``base_link -> torso_lift_link`` (read-only 4x4s).

    Cached: base planning builds a reach filter for every candidate station and grasp (over
    100,000 for a six-part shelf), and parsing the URDF origins was a third of its time."""
    joints = robot_model.robot_urdf().joint_map
    lift = origin_matrix(joints["torso_lift_joint"].origin)
    lift[:3, 3] += torso_height * np.asarray(joints["torso_lift_joint"].axis, dtype=float)
    footprint = origin_matrix(joints["base_footprint_joint"].origin)
    footprint.flags.writeable = lift.flags.writeable = False
    return footprint, lift


def gripper_poses(part_poses, grasp: Grasp) -> np.ndarray:
    """World tool-frame poses (N, 4, 4) for part poses (N, 4, 4) or one pose (4, 4)."""
    return np.asarray(part_poses, dtype=float) @ grasp.tool_in_part


def gripper_poses_in_torso(task: Task, part_poses, grasp: Grasp) -> np.ndarray:
    """Tool-frame poses in torso_lift_link (N, 4, 4): ``inv(T_world_torso) @ part @ grasp``."""
    return invert(torso_pose(task)) @ gripper_poses(part_poses, grasp)


def offset_along_approach(tool_poses, distance: float) -> np.ndarray:
    """Tool poses moved ``distance`` (m) along their own -x (backed off from the grasp)."""
    back = np.eye(4)
    back[0, 3] = -distance
    return np.asarray(tool_poses, dtype=float) @ back


def open_width(grasp: Grasp) -> float:
    """Finger opening (m) before closing on ``grasp``: width + clearance, within the gripper."""
    return float(min(grasp.width + APPROACH_CLEARANCE_M, 0.09))


def release_widths(grasp: Grasp) -> tuple[float, float]:
    """Finger openings (m) to let go of ``grasp`` by, widest first: :func:`open_width`, then
    half its clearance. A finger under a part held near a surface (a drawer's front panel held
    above and below, 4 cm over the table) meets that surface when it opens the full 2 cm and
    backs out; opened 1 cm it still clears the part by 5 mm a side."""
    return open_width(grasp), float(min(grasp.width + APPROACH_CLEARANCE_M / 2, 0.09))


def ray_hits(triangles: np.ndarray, origin: np.ndarray, direction: np.ndarray):
    """Distances (M,) and triangle indices (ascending) of a ray's hits (Moller-Trumbore, both
    faces), on the triangles whose bounding sphere the ray's line passes through: a hit lies on
    its triangle, so no other triangle can be hit, and the test on those is the full one's."""
    if len(triangles) < _GROUPED_FROM:
        work_clock.tick_geometry(work_clock.RAY_UNITS)  # make_task's limit counts it
        return _moller_trumbore(triangles, origin, direction)
    work_clock.tick_geometry(work_clock.GROUPED_RAY_UNITS)
    near = _near_line(triangles, np.asarray(origin, dtype=float), np.asarray(direction, dtype=float))
    distances, index = _moller_trumbore(triangles[near], origin, direction)
    return distances, near[index]


def _moller_trumbore(triangles: np.ndarray, origin: np.ndarray, direction: np.ndarray):
    v0, e1, e2 = triangles[:, 0], triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0]
    p = np.cross(direction, e2)
    det = np.einsum("ij,ij->i", e1, p)
    ok = np.abs(det) > 1e-12
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = origin - v0
    u = np.einsum("ij,ij->i", s, p) * inv
    qv = np.cross(s, e1)
    v = np.einsum("ij,j->i", qv, direction) * inv
    t = np.einsum("ij,ij->i", e2, qv) * inv
    hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 1e-7)
    index = np.nonzero(hit)[0]
    return t[index], index


_SPHERES: dict = {}  # id(triangles) -> (triangles, _Spheres), kept alive while cached
_SPHERE_SLACK_M = 1e-6  # rounding: a triangle touching the line by its sphere's rim stays in
_GROUPED_FROM = 512  # triangles: fewer are tested all at once, the grouping would cost more
_CELLS = 8  # cells a side of the grid the triangles are grouped by (their centres)


class _Spheres:
    """Bounding spheres of a mesh's triangles, grouped by the cells of a grid over the mesh
    (each cell's own sphere holds its triangles'), so that a ray tests the cells first."""

    def __init__(self, triangles: np.ndarray):
        lo, hi = triangles.min(axis=1), triangles.max(axis=1)
        self.centres = (lo + hi) / 2
        self.radius2 = (np.linalg.norm(hi - lo, axis=1) / 2 + _SPHERE_SLACK_M) ** 2
        low, size = lo.min(axis=0), np.maximum(hi.max(axis=0) - lo.min(axis=0), 1e-9)
        cell = np.minimum((self.centres - low) / size * _CELLS, _CELLS - 1).astype(int)
        key = (cell[:, 0] * _CELLS + cell[:, 1]) * _CELLS + cell[:, 2]
        self.order = np.argsort(key, kind="stable")
        _, self.starts = np.unique(key[self.order], return_index=True)
        self.ends = np.append(self.starts[1:], len(key))
        members = [self.order[a:b] for a, b in zip(self.starts, self.ends)]
        cell_lo = np.array([lo[m].min(axis=0) for m in members])
        cell_hi = np.array([hi[m].max(axis=0) for m in members])
        self.cell_centres = (cell_lo + cell_hi) / 2
        self.cell_radius2 = (np.linalg.norm(cell_hi - cell_lo, axis=1) / 2 + _SPHERE_SLACK_M) ** 2

    def near(self, origin: np.ndarray, unit: np.ndarray) -> np.ndarray:
        """Indices (ascending) of the triangles whose bounding sphere meets the line."""
        cells = np.nonzero(_line_gap2(self.cell_centres, origin, unit) <= self.cell_radius2)[0]
        if len(cells) == 0:
            return cells
        candidates = np.sort(np.concatenate([self.order[self.starts[c] : self.ends[c]] for c in cells]))
        return candidates[_line_gap2(self.centres[candidates], origin, unit) <= self.radius2[candidates]]


def _line_gap2(centres: np.ndarray, origin: np.ndarray, unit: np.ndarray) -> np.ndarray:
    """Squared distances (N,) of ``centres`` (N, 3) from the line through ``origin`` along ``unit``."""
    offset = centres - origin
    along = offset @ unit
    return np.einsum("ij,ij->i", offset, offset) - along**2


def _near_line(triangles: np.ndarray, origin: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """Indices (ascending) of the triangles whose bounding sphere meets the ray's line."""
    cached = _SPHERES.get(id(triangles))
    if cached is None or cached[0] is not triangles:
        if len(_SPHERES) >= 16:  # meshes come and go (a pad probe's moved copy): forget them
            _SPHERES.clear()
        cached = _SPHERES[id(triangles)] = (triangles, _Spheres(triangles))
    return cached[1].near(origin, direction / float(np.linalg.norm(direction)))
