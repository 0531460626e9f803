"""Does a part let go short of its goal stay where it is let go? (make_task's release check.)

A part pushed home (:mod:`.push_release`) is let go at its release pose and lies there until
the closed gripper pushes it: if its centre of mass is past the edge of what it rests on there
(a drawer's container let go with most of it out of its box), it tips over the edge before the
push, and the push wedges it in the opening. The rule: the part's lowest points
(:func:`.rest_poses.support_points` within :data:`LOW_BAND_M` of its lowest) that have a body
(the surface, the parts placed before it) at most :data:`SUPPORT_GAP_M` below them support it;
when the part's solid centre of mass lies outside their convex hull (x, y) it tips about the
hull's edge until a low point past the edge meets the body under it, and it must not tip more
than :data:`MAX_TILT_RAD`. Poses are 4x4 world arrays; units m.
"""

from __future__ import annotations

import numpy as np
import trimesh
from scipy.spatial import ConvexHull, QhullError

from pr2_assembly.model import work_clock
from pr2_assembly.model.solids import solid_centre_of_mass

LOW_BAND_M = 0.002  # the points within this of the part's lowest are those it may rest on
SUPPORT_GAP_M = 0.003  # a body this close below a low point bears it (the surface 5 mm below does not)
SUPPORT_MARGIN_M = 0.005  # the centre of mass this far inside the supported points' hull
MAX_TILT_RAD = 0.1
"""The most a part let go may tip and still be pushed home: the drawer's bottom container let
go 7 cm out of its box tips 0.07 rad onto the table 5 mm below and is pushed home within
tolerance (test_push_home); the top one 4 cm out tips 0.30 rad into the opening below it."""
SAMPLES = 4000  # surface points besides the vertices
_SAMPLES = work_clock.memo("release_support.samples")  # mesh content -> points
_RAY_START_M = 0.003  # rays start above the point: a point touching (or in) the body still hits it


def supported(mesh: trimesh.Trimesh, pose: np.ndarray, bodies) -> bool:
    """True if the part ``mesh`` at ``pose`` let go on ``bodies`` ([(trimesh, (4, 4)), ...])
    stays within :data:`MAX_TILT_RAD` of how it was let go (see the module)."""
    return release_tilt(mesh, pose, bodies) <= MAX_TILT_RAD


def release_tilt(mesh: trimesh.Trimesh, pose: np.ndarray, bodies) -> float:
    """How far (rad) the part let go at ``pose`` tips before a body bears it: 0 when its centre
    of mass lies over the points borne where it is let go, else the smallest turn about the
    edge of those points (the one the centre lies past) that brings a low point past the edge
    down onto the body under it; inf when nothing is under them (it falls)."""
    from pr2_assembly.authoring.rest_poses import support_points  # the layout's own points

    points = _points(mesh, support_points(mesh)) @ pose[:3, :3].T + pose[:3, 3]
    low = np.unique(np.round(points[points[:, 2] <= points[:, 2].min() + LOW_BAND_M], 4), axis=0)
    drop = _drops(low, bodies)
    centre = (pose @ np.append(solid_centre_of_mass(mesh), 1.0))[:2]
    edges = _hull_edges(low[drop <= SUPPORT_GAP_M, :2])
    if edges is None:
        return float("inf")
    beyond = edges[:, :2] @ centre + edges[:, 2]  # > 0: the centre lies past that edge
    if np.all(beyond <= -SUPPORT_MARGIN_M):
        return 0.0
    edge = edges[int(np.argmax(beyond))]
    past = low[:, :2] @ edge[:2] + edge[2]  # how far each low point lies past the pivot edge
    tipping = (past > SUPPORT_MARGIN_M) & np.isfinite(drop)
    if not np.any(tipping):
        return float("inf")
    return float(np.min(np.arctan2(drop[tipping], past[tipping])))


def _drops(low: np.ndarray, bodies) -> np.ndarray:
    """The gap (m) from each point (N, 3) down to the nearest of ``bodies`` (inf: none)."""
    drop = np.full(len(low), np.inf)
    origins = low + np.array([0.0, 0.0, _RAY_START_M])
    down = np.tile([0.0, 0.0, -1.0], (len(low), 1))
    for body, body_pose in bodies:  # cast in the body's frame: its ray tree is built once a mesh
        inverse = np.linalg.inv(body_pose)
        local = origins @ inverse[:3, :3].T + inverse[:3, 3]
        hits, rays, _ = body.ray.intersects_location(local, down @ inverse[:3, :3].T, multiple_hits=True)
        if len(rays):
            heights = hits @ body_pose[2, :3] + body_pose[2, 3]  # the hits' world z
            gaps = np.maximum(origins[rays, 2] - heights - _RAY_START_M, 0.0)
            np.minimum.at(drop, rays, gaps)
    return drop


def _hull_edges(points: np.ndarray) -> np.ndarray | None:
    """Rows (a, b, c) of the convex hull of ``points`` (N, 2): a*x + b*y + c <= 0 inside, (a, b)
    a unit normal; None for fewer than 3 points or all on a line (no area to stand on)."""
    if len(points) < 3:
        return None
    try:
        return ConvexHull(points).equations
    except QhullError:
        return None


def _points(mesh: trimesh.Trimesh, support: np.ndarray) -> np.ndarray:
    """``support`` and seeded samples of the surface: a flat bottom has vertices at its corners
    only, and the corners past an edge say nothing of the face between them."""
    key = (hash(mesh), len(mesh.vertices), len(mesh.faces))
    if key not in _SAMPLES:
        samples, _ = trimesh.sample.sample_surface(mesh, SAMPLES, seed=0)
        _SAMPLES[key] = np.vstack([support, samples])
    return _SAMPLES[key]
