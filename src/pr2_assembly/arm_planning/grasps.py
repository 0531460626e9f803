"""Grasp transforms and parallel-jaw grasp proposals on part meshes (the choice among them:
:mod:`.grasp_choice`).

A grasp is the PR2 ``gripper_tool_frame`` pose in the part frame (tool x = approach direction,
fingers close along tool y). Along a part path, gripper pose = part pose @ grasp; the node's tf2
static transforms part -> grasp carry the same matrix. The torso frame is where IK works:
``T_torso = inv(T_world_torso) @ T_world_part @ tool_in_part``. Units: m, rad, kg, N.
"""

from __future__ import annotations

import logging
import math

import fcl
import numpy as np

from pr2_assembly.arm_planning.arm_types import GripperCommand
from pr2_assembly.arm_planning.flush_grasps import flush_variant
from pr2_assembly.arm_planning.grasp_load import GRIPPER_FRICTION as GRIPPER_FRICTION  # re-exported
from pr2_assembly.arm_planning.grasp_load import GRIPPER_SQUEEZE_N as GRIPPER_SQUEEZE_N
from pr2_assembly.arm_planning.grasp_load import HOLD_MARGIN as HOLD_MARGIN
from pr2_assembly.arm_planning.grasp_load import grasp_utilisation as grasp_utilisation
from pr2_assembly.arm_planning.outer_grasps import across_hollow, outer_candidate, outer_jaws, tool_frame
from pr2_assembly.model import Grasp, Part, work_clock
from pr2_assembly.model.ordering import quantised
from pr2_assembly.robot.gripper import APPROACH_CLEARANCE_M, open_width, ray_hits

_LOG = logging.getLogger(__name__)

MAX_PROPOSAL_WIDTH_M = 0.088
"""Widest antipodal pair proposed (the gripper opens to 0.09 m; 2 mm margin)."""
MIN_PROPOSAL_WIDTH_M = 0.0035
"""Thinnest wall proposed: 4 mm walls (FurnitureBench's lamp hood, a 4.0 mm shell) measure 3.9 to
4.0 mm on their triangles, and a bound of exactly 4 mm left the hood without a single proposal."""
GRASP_DEPTH_M = 0.015
"""Tool point this far inside the part from the face the fingers come over."""
WIDTH_PROBE_M = 0.005
"""The jaw width is measured at least this far inside the entry face (a shallower or negative
depth, the tool point above the face, still closes on the part below it)."""
CLOSE_INSIDE_M = 0.01
"""The close command aims this far inside the part so the fingers squeeze it."""
SEAM_GAP_M = 0.001
DISTINCT_M = 0.03
"""Proposals closer than this (same axes) count as one."""
ANTIPODAL_COS = math.cos(math.radians(10.0))
PAIR_GRASPS = 8
"""Extra proposals placed for two-arm pairs (a panel too heavy for one gripper)."""
PAIR_PREFIX = "pair"
"""Name prefix of those proposals (``pair_<k>``)."""
PAIR_HALF_SPAN_M = 0.12
"""Where pair proposals go: this far to either side of the centre of mass, across the approach."""


def gripper_commands(grasps: dict) -> tuple[list, list]:
    """(open, close) commands for side -> grasp: open to width + clearance, close 1 cm inside."""
    opened = [GripperCommand(s, open_width(g), GRIPPER_SQUEEZE_N) for s, g in grasps.items()]
    closed = [
        GripperCommand(s, max(0.0, g.width - CLOSE_INSIDE_M), GRIPPER_SQUEEZE_N) for s, g in grasps.items()
    ]
    return opened, closed


def release_commands(grasps: dict, gaps: dict) -> list:
    """Open commands that let go of side -> grasp to side -> ``gaps`` (m): the retreat's
    openings (:func:`arm_paths.release_escape`), the approach's unless that one hit."""
    return [GripperCommand(s, float(gaps[s]), GRIPPER_SQUEEZE_N) for s in grasps]


# ----------------------------------------------------------------------------- proposals


def _first_hit(mesh, origin, direction):
    """(distance, unit normal) where a ray from inside the part leaves it, or None.

    Parts are unions of boxes kept apart by sub-millimetre seams; a gap narrower than
    :data:`SEAM_GAP_M` between an exit and the next entry counts as solid.
    """
    distances, index = ray_hits(np.asarray(mesh.triangles), origin, direction)
    if len(distances) == 0:
        return None
    order = np.lexsort((index, np.rint(distances / 1e-9)))  # a ray through an edge: the lower face
    distances, index = distances[order], index[order]
    k = 0
    while k + 2 < len(distances) and distances[k + 1] - distances[k] < SEAM_GAP_M:
        k += 2
    return float(distances[k]), np.asarray(mesh.face_normals[index[k]])


def _on_seam(mesh, point, normal) -> bool:
    """True for a surface point facing another piece across a seam (an inner face)."""
    distances, _ = ray_hits(np.asarray(mesh.triangles), point + 1e-7 * normal, normal)
    return bool(np.any(distances < SEAM_GAP_M))


def _antipodal_width(mesh, centre, axis):
    """Jaw width (m) and re-centred point for jaws closing along ``axis`` at ``centre``."""
    hits = [_first_hit(mesh, centre, sign * axis) for sign in (1.0, -1.0)]
    if any(h is None for h in hits):
        return None
    (d_pos, n_pos), (d_neg, n_neg) = hits
    if n_pos @ axis < ANTIPODAL_COS or n_neg @ -axis < ANTIPODAL_COS:
        return None
    return d_pos + d_neg, centre + 0.5 * (d_pos - d_neg) * axis


def _candidate(mesh, centre, closing, approach, width, grasp_depth: float = GRASP_DEPTH_M):
    """A tool frame (4x4) for one contact axis and approach direction, or None.

    Rays start off the mid-plane between the jaws (where a seam between two pieces may lie).
    """
    probe = centre + 0.2 * width * closing
    entry = _first_hit(mesh, probe, -approach)
    if entry is None:
        return None
    depth = min(grasp_depth, entry[0])
    point = probe - (entry[0] - depth) * approach
    inside = max(0.0, WIDTH_PROBE_M - grasp_depth)  # a tool point asked above the face: measure in
    found = _antipodal_width(mesh, point + inside * approach if inside else point, closing)
    if found is None or not (MIN_PROPOSAL_WIDTH_M <= found[0] <= MAX_PROPOSAL_WIDTH_M):
        return None
    return tool_frame(approach, closing, found[1] - inside * approach if inside else found[1]), found[0]


def _gripper_clear(mesh_object, tool_pose: np.ndarray, width: float) -> bool:
    """True if the open gripper at ``tool_pose`` and 9 cm back along -x misses the part."""
    from pr2_assembly.robot.arm_collision import gripper_shapes_in_tool

    shapes = gripper_shapes_in_tool(min(width + APPROACH_CLEARANCE_M, 0.09))
    for back in (0.0, 0.045, 0.09):
        pose = tool_pose.copy()
        pose[:3, 3] -= back * tool_pose[:3, 0]
        for geometry, in_tool in shapes:
            frame = pose @ in_tool
            obj = fcl.CollisionObject(geometry, fcl.Transform(frame[:3, :3], frame[:3, 3]))
            if fcl.collide(obj, mesh_object, fcl.CollisionRequest(), fcl.CollisionResult()):
                return False
    return True


def _mesh_object(mesh) -> fcl.CollisionObject:
    model = fcl.BVHModel()
    model.beginModel(len(mesh.vertices), len(mesh.faces))
    model.addSubModel(np.asarray(mesh.vertices, dtype=float), np.asarray(mesh.faces))
    model.endModel()
    return fcl.CollisionObject(model, fcl.Transform())


def _approaches(closing: np.ndarray, count: int) -> np.ndarray:
    """``count`` unit approach directions perpendicular to ``closing`` (M, 3)."""
    helper = np.eye(3)[int(np.argmin(quantised(np.abs(closing))))]  # the first of tied axes
    u = np.cross(closing, helper)
    u /= np.linalg.norm(u)
    w = np.cross(closing, u)
    angles = np.arange(count) * 2.0 * np.pi / count
    return np.cos(angles)[:, None] * u + np.sin(angles)[:, None] * w


def _is_duplicate(pose: np.ndarray, chosen: list[np.ndarray]) -> bool:
    for other in chosen:
        close = np.linalg.norm(pose[:3, 3] - other[:3, 3]) < DISTINCT_M and pose[:3, 0] @ other[:3, 0] > 0.98
        if close and abs(pose[:3, 1] @ other[:3, 1]) > 0.98:
            return True
    return False


def propose_grasps(
    mesh,
    *,
    up_in_part=None,
    samples: int = 200,
    approaches: int = 8,
    max_grasps: int = 8,
    seed: int = 0,
    depth: float = GRASP_DEPTH_M,
    heartbeat=None,
    flush: bool = False,
) -> tuple[Grasp, ...]:
    """Parallel-jaw grasps on a mesh: antipodal pairs <= 0.088 m, approached from free space.

    Surface samples are traced through the part along -normal; a pair of faces with opposite
    normals (within 10 deg) becomes a closing axis. Approach directions around that axis keep the
    tool point ``GRASP_DEPTH_M`` inside the entry face, and are kept when the open gripper, at the
    grasp and backed off 9 cm, misses the part.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        Part geometry in the part frame (m).
    up_in_part : (3,) array_like, optional
        World up expressed in the part frame at pick-up; approaches from above rank first.
    samples, approaches, max_grasps : int
        Surface samples, approach directions per contact axis, grasps returned.
    seed : int
        Seed of the surface sampler.
    depth : float
        How far inside the entry face the tool point goes (m; negative: above it, the finger
        pads reaching 2.6 cm past it; a recovery asks that for a part lying on its side, whose
        fingertips would otherwise reach the table).
    heartbeat : callable, optional
        Called with ``"grasp sample k/N"`` before each surface sample (a caller's progress and
        time limit: a part of 40k triangles takes seconds).
    flush : bool
        Instead, the flush variants of the candidates (:mod:`.flush_grasps`: the padded
        fingertips end at the part's far face), named ``flush_<k>``; only candidates whose
        fingertips reach past it have one.

    Returns
    -------
    tuple of Grasp
        Named ``auto_<k>``, arm ``"any"``; best first (from above, near the centre of mass); then
        ``pair_<k>``, proposals for the two hands of a pair (:func:`candidates` does not try
        them alone).
    """
    found = _found(mesh, samples, approaches, depth, seed, heartbeat)
    up = np.array([0.0, 0.0, 1.0]) if up_in_part is None else np.asarray(up_in_part, dtype=float)
    part_object = _mesh_object(mesh)
    if flush:
        found = [f for f in (flush_variant(mesh, p, w, _WIDTHS) for p, w in found) if f is not None]
        return _rank(found, mesh, up, part_object, max_grasps, heartbeat, prefix="flush")
    return _rank(found, mesh, up, part_object, max_grasps, heartbeat)


# (mesh content, sampling) -> candidates: the flush variants reuse them
_FOUND = work_clock.memo("grasps.found")
_FOUND_KEPT = 32


def _found(mesh, samples: int, approaches: int, depth: float, seed: int, heartbeat) -> list:
    """Candidates (pose, width) at every surface sample: the first wall and across a hollow."""
    key = (hash(mesh), len(mesh.faces), samples, approaches, round(depth, 9), seed)
    cached = _FOUND.get(key)  # one read: a node's other thread may clear the cache meanwhile
    if cached is not None:
        return cached
    rng = np.random.default_rng(seed)
    points, faces = _sample_surface(mesh, samples, rng)
    found = []
    for k, (point, face) in enumerate(zip(points, faces)):
        if heartbeat is not None:
            heartbeat(f"grasp sample {k + 1}/{len(points)}")
        normal = np.asarray(mesh.face_normals[face])
        if _on_seam(mesh, point, normal):
            continue
        found += _wall_candidates(mesh, point, normal, approaches, depth)
        found += _outer_candidates(mesh, point, normal, approaches, depth)
    if len(_FOUND) >= _FOUND_KEPT:
        _FOUND.clear()
    _FOUND[key] = found
    return found


def _first_wall_width(mesh, point, closing):
    found = _antipodal_width(mesh, point, closing)
    return None if found is None else found[0]


def _outer_width(mesh, point, closing):
    found = outer_jaws(mesh, point, closing, ANTIPODAL_COS)
    return None if found is None else found[1]


_WIDTHS = (_first_wall_width, _outer_width)  # how a flush variant re-measures its jaws


def _wall_candidates(mesh, point, normal, approaches: int, depth: float) -> list:
    """Candidates (pose, width) closing on the first wall a ray along ``-normal`` crosses."""
    inner = _first_hit(mesh, point - 1e-6 * normal, -normal)
    if inner is None or inner[0] > MAX_PROPOSAL_WIDTH_M or inner[1] @ normal > -ANTIPODAL_COS:
        return []
    centre = point - 0.5 * inner[0] * normal
    found = [_candidate(mesh, centre, normal, a, inner[0], depth) for a in _approaches(normal, approaches)]
    return [c for c in found if c is not None]


def _outer_candidates(mesh, point, normal, approaches: int, depth: float) -> list:
    """Candidates (pose, width) closing on the outer faces across a hollow
    (:mod:`.outer_grasps`: a shell from outside, a nut across its flats)."""
    hollow = across_hollow(mesh, point, normal, MAX_PROPOSAL_WIDTH_M, ANTIPODAL_COS)
    if hollow is None:
        return []
    limits = (MIN_PROPOSAL_WIDTH_M, MAX_PROPOSAL_WIDTH_M)
    found = [
        outer_candidate(mesh, hollow, a, depth, limits, ANTIPODAL_COS)
        for a in _approaches(hollow[0], approaches)
    ]
    return [c for c in found if c is not None]


def _sample_surface(mesh, count: int, rng):
    areas = np.asarray(mesh.area_faces)
    faces = rng.choice(len(areas), size=count, p=areas / areas.sum())
    r1, r2 = rng.random(count), rng.random(count)
    flip = r1 + r2 > 1.0
    r1[flip], r2[flip] = 1.0 - r1[flip], 1.0 - r2[flip]
    tri = np.asarray(mesh.triangles)[faces]
    points = tri[:, 0] + r1[:, None] * (tri[:, 1] - tri[:, 0]) + r2[:, None] * (tri[:, 2] - tri[:, 0])
    return points, faces


def _rank(found, mesh, up, part_object, max_grasps: int, heartbeat=None, prefix="auto") -> tuple[Grasp, ...]:
    """Singles near the centre of mass (from above first), then for two-arm pairs the best
    singles slid :data:`PAIR_HALF_SPAN_M` either way along their edge (:func:`_pair_poses`);
    ``heartbeat`` as :func:`propose_grasps`'s, before each gripper check."""
    com = np.asarray(mesh.center_mass)

    def score(item) -> int:  # a symmetric part's mirror grasps tie: kept in the order found
        pose, _ = item
        return quantised(-(pose[:3, 0] @ -up) + 2.0 * np.linalg.norm(pose[:3, 3] - com))

    chosen, grasps = [], []

    def keep(pose, width, prefix: str) -> None:
        if heartbeat is not None:
            heartbeat(f"grasp check {len(grasps) + 1}")
        if not _is_duplicate(pose, chosen) and _gripper_clear(part_object, pose, width):
            chosen.append(pose)
            grasps.append(Grasp(f"{prefix}_{len(grasps)}", "any", pose, float(width)))

    for pose, width in sorted(found, key=score):
        if len(grasps) >= max_grasps:
            break
        keep(pose, width, prefix)
    for pose, width in _pair_poses(found, list(grasps), PAIR_GRASPS):
        keep(pose, width, PAIR_PREFIX)
    _LOG.debug("proposed %d grasps from %d candidates", len(grasps), len(found))
    return tuple(grasps)


def _pair_poses(found, singles: list[Grasp], count: int) -> list:
    """Up to ``count`` candidates (pose, width): each single of a new approach direction, slid
    :data:`PAIR_HALF_SPAN_M` to either side along its tool z (the edge the fingers are over)."""
    picked, directions = [], []
    for single in singles:
        base = single.tool_in_part
        if len(picked) >= count or any(base[:3, 0] @ d > 0.98 for d in directions):
            continue
        directions.append(base[:3, 0])
        same = [(p, w) for p, w in found if p[:3, 0] @ base[:3, 0] > 0.98]
        for sign in (1.0, -1.0):
            offsets = [(p[:3, 3] - base[:3, 3]) @ base[:3, :3] for p, _w in same]
            errors = [abs(d[2] - sign * PAIR_HALF_SPAN_M) + 2.0 * np.abs(d[:2]).sum() for d in offsets]
            errors = [quantised(e) for e in errors]  # equal errors: the first found
            if errors and min(errors) < quantised(DISTINCT_M):
                picked.append(same[int(np.argmin(errors))])
    return picked[:count]


PLANNER_PROPOSALS = 16
"""Proposals the arm planner gets a part. With 8 the table's first leg, beside the standing top
board, had no grasp the real-size forearm could take on 3 of 8 seeds (the 8 best all come from
above, where the forearm meets the board); with 16, 12 of 12 (seeds 0-11), at ~40 ms a proposal
that fails at the pick."""


def proposed_grasps(part: Part, pose: np.ndarray | None = None, seed: int = 0) -> tuple[Grasp, ...]:
    """Proposals on a part's mesh, ranked for the part at ``pose`` (default: its initial pose)."""
    pose = part.initial if pose is None else pose
    up = pose[:3, :3].T @ np.array([0.0, 0.0, 1.0])
    return propose_grasps(part.mesh, up_in_part=up, max_grasps=PLANNER_PROPOSALS, seed=seed)


def part_grasps(part: Part, seed: int = 0) -> tuple[Grasp, ...]:
    """The grasps listed for a part, else proposals on its mesh (up taken at the initial pose)."""
    return part.grasps or proposed_grasps(part, seed=seed)
