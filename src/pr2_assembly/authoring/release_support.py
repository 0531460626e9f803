"""Does a part let go short of its goal stay where it is let go? (make_task's release check.)

A part pushed home (:mod:`.push_release`) is let go at its release pose and lies there until
the closed gripper pushes it: if its centre of mass is past the edge of what it rests on there
(a drawer's container let go with most of it out of its box), it tips over the edge before the
push, and the push wedges it in the opening. The rule: the part's lowest points
(:func:`.task_layout.support_points` within :data:`LOW_BAND_M` of its lowest) that have a body
(the surface, the parts placed before it) at most :data:`SUPPORT_GAP_M` below them support it,
and the part's solid centre of mass must lie inside their convex hull (x, y), at least
:data:`SUPPORT_MARGIN_M` inside its edges. Poses are 4x4 world arrays; units m.
"""

from __future__ import annotations

import numpy as np
import trimesh
from scipy.spatial import ConvexHull, QhullError

from pr2_assembly.model.solids import solid_centre_of_mass

LOW_BAND_M = 0.002  # the points within this of the part's lowest are those it may rest on
SUPPORT_GAP_M = 0.003  # a body this close below a low point bears it (the surface 5 mm below does not)
SUPPORT_MARGIN_M = 0.005  # the centre of mass this far inside the supported points' hull
SAMPLES = 4000  # surface points besides the vertices
_SAMPLES: dict = {}  # mesh content -> points
_RAY_START_M = 0.003  # rays start above the point: a point touching (or in) the body still hits it


def supported(mesh: trimesh.Trimesh, pose: np.ndarray, bodies) -> bool:
    """True if the part ``mesh`` at ``pose`` rests on ``bodies`` ([(trimesh, (4, 4)), ...])
    with its centre of mass inside the points they bear (see the module)."""
    from pr2_assembly.authoring.task_layout import support_points  # the layout's own points

    points = _points(mesh, support_points(mesh)) @ pose[:3, :3].T + pose[:3, 3]
    low = points[points[:, 2] <= points[:, 2].min() + LOW_BAND_M]
    low = np.unique(np.round(low, 4), axis=0)
    borne = np.zeros(len(low), dtype=bool)
    origins = low + np.array([0.0, 0.0, _RAY_START_M])
    down = np.tile([0.0, 0.0, -1.0], (len(low), 1))
    for body, body_pose in bodies:
        placed = body.copy()
        placed.apply_transform(body_pose)
        hits, rays, _ = placed.ray.intersects_location(origins, down, multiple_hits=True)
        if len(rays):
            depth = origins[rays, 2] - hits[:, 2]
            borne[rays[depth <= _RAY_START_M + SUPPORT_GAP_M]] = True
    centre = (pose @ np.append(solid_centre_of_mass(mesh), 1.0))[:2]
    return _inside(low[borne, :2], centre, SUPPORT_MARGIN_M)


def _points(mesh: trimesh.Trimesh, support: np.ndarray) -> np.ndarray:
    """``support`` and seeded samples of the surface: a flat bottom has vertices at its corners
    only, and the corners past an edge say nothing of the face between them."""
    key = (hash(mesh), len(mesh.vertices), len(mesh.faces))
    if key not in _SAMPLES:
        samples, _ = trimesh.sample.sample_surface(mesh, SAMPLES, seed=0)
        _SAMPLES[key] = np.vstack([support, samples])
    return _SAMPLES[key]


def _inside(points: np.ndarray, centre: np.ndarray, margin: float) -> bool:
    """``centre`` (2,) at least ``margin`` inside the convex hull of ``points`` (N, 2)."""
    if len(points) < 3:
        return False
    try:
        hull = ConvexHull(points)
    except QhullError:  # all on a line: no area to stand on
        return False
    # hull.equations rows (a, b, c): a*x + b*y + c <= 0 inside, (a, b) a unit normal
    return bool(np.all(hull.equations[:, :2] @ centre + hull.equations[:, 2] <= -margin))
