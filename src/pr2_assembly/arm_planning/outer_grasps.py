"""Parallel-jaw proposals on a part's outer faces across a hollow: a shell, a nut, a ring.

:func:`.grasps.propose_grasps` closes the jaws on the first wall a ray from a surface sample
meets, so a lamp hood (a 4 mm cone around its bulb) is only ever taken across its rim, one
finger inside the shade where the bulb is, and a nut only across the wall between a flat and
its hole. Here the jaws close on the outermost faces along the axis instead (the ray passes
the hollow), the tool point :data:`.grasps.GRASP_DEPTH_M` inside the lower of the two walls'
edges along the approach: both fingers stay outside the part, clear of what fills it. Units m;
poses are 4x4 arrays in the part frame.
"""

from __future__ import annotations

import numpy as np

from pr2_assembly.robot.gripper import ray_hits

INSIDE_WALL_M = 1e-4
"""Contact points are taken this far inside the outer faces (rays start inside the wall)."""


def tool_frame(approach, closing, point) -> np.ndarray:
    """The tool frame (4x4): x along ``approach``, y along ``closing``, at ``point``."""
    pose = np.eye(4)
    pose[:3, 0], pose[:3, 1] = approach, closing
    pose[:3, 2] = np.cross(approach, closing)
    pose[:3, 3] = point
    return pose


def outermost_hit(mesh, origin, direction):
    """(distance, unit face normal) of a ray's last hit on the mesh (where it finally leaves
    the part), or None when it hits nothing."""
    distances, index = ray_hits(np.asarray(mesh.triangles), origin, direction)
    if len(distances) == 0:
        return None
    last = int(np.lexsort((index, -np.rint(distances / 1e-9)))[0])  # ties: the lower face
    return float(distances[last]), np.asarray(mesh.face_normals[index[last]])


def across_hollow(mesh, point, normal, max_width: float, antipodal_cos: float):
    """``(axis, centre, width)`` of jaws on the outer faces of the part from the surface
    ``point`` (outward ``normal``) to where a ray along ``-normal`` last leaves it, or None: no
    hollow on the way (the ray leaves the part once: :func:`.grasps.propose_grasps` has that
    grasp), wider than ``max_width``, or faces more than ``acos(antipodal_cos)`` off the axis.

    The axis bisects the two faces' normals: the two sides of a cone (a hood narrowing 8 deg)
    are 16 deg from opposite, but each is 8 deg off the line across it."""
    start = point - INSIDE_WALL_M * normal
    distances, _ = ray_hits(np.asarray(mesh.triangles), start, -normal)
    if len(distances) < 3:  # leaves, re-enters, leaves: at least three crossings
        return None
    far = outermost_hit(mesh, start, -normal)
    axis = normal - far[1]
    axis /= np.linalg.norm(axis)
    centre = point - 0.5 * (far[0] + INSIDE_WALL_M) * normal
    jaws = outer_jaws(mesh, centre, axis, antipodal_cos)
    if jaws is None or jaws[1] > max_width:
        return None
    return axis, jaws[0], jaws[1]


def outer_jaws(mesh, centre, axis, antipodal_cos: float):
    """``(centre, width)`` of the outermost faces along ``axis`` through ``centre``, both
    within ``acos(antipodal_cos)`` of it, or None."""
    sides = [outermost_hit(mesh, centre, sign * axis) for sign in (1.0, -1.0)]
    if any(s is None for s in sides):
        return None
    (d_pos, n_pos), (d_neg, n_neg) = sides
    if n_pos @ axis < antipodal_cos or n_neg @ -axis < antipodal_cos:
        return None
    return centre + 0.5 * (d_pos - d_neg) * axis, d_pos + d_neg


def outer_candidate(mesh, hollow, approach, depth, width_range, antipodal_cos):
    """(tool frame 4x4, jaw width m) for jaws closing along the axis of ``hollow``
    (:func:`across_hollow`) on the outer faces, the tool point ``depth`` inside the lower wall
    edge along ``approach``; or None."""
    axis, centre, width = hollow
    half = 0.5 * width - INSIDE_WALL_M
    edges = [outermost_hit(mesh, centre + sign * half * axis, -approach) for sign in (1.0, -1.0)]
    if any(e is None for e in edges):
        return None
    entry = min(e[0] for e in edges)  # the wall whose edge the fingers pass first
    jaws = outer_jaws(mesh, centre - (entry - min(depth, entry)) * approach, axis, antipodal_cos)
    if jaws is None or not width_range[0] <= jaws[1] <= width_range[1]:
        return None
    return tool_frame(approach, axis, jaws[0]), jaws[1]
