"""Which parts of an assembled model touch, and how deep the ones that overlap go.

Measured on the exact triangles (FCL BVH models), so open and hollow CAD meshes are judged by
their surfaces: a pair is *in contact* when the surfaces come within the contact tolerance (a
gap up to it, a touch, or an overlap). An overlap's depth is measured by the task loader's
measure (:meth:`pr2_assembly.model.collision.CollisionWorld.contact_depths` on the parts'
pieces, both ways round, the deeper kept), but in the assembled frame with the pair alone: FCL
caps its contact list between detailed meshes, so the loader's goal world can find a pair
deeper. ``make_task`` measures again at the written goals and lists the deeper depth
(:func:`.task_writer.goal_depths`), so what it lists under ``overlaps`` loads.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import fcl
import numpy as np

from pr2_assembly.model.collision import CollisionBody, CollisionWorld
from pr2_assembly.model.connections import ThreadAxis


@dataclass(frozen=True)
class PairContact:
    """Two parts (names, sorted), their surface gap (m, 0 when they meet), overlap depth (m) and,
    when they meet on a screw thread, its axis in the first part's frame (:mod:`.thread_fit`)."""

    parts: tuple[str, str]
    gap_m: float
    depth_m: float
    thread: ThreadAxis | None = None


def _bvh(mesh) -> fcl.BVHModel:
    model = fcl.BVHModel()
    model.beginModel(len(mesh.vertices), len(mesh.faces))
    model.addSubModel(np.asarray(mesh.vertices, float), np.asarray(mesh.faces, np.int32))
    model.endModel()
    return model


def _overlap_depths(meshes: dict, names: set) -> dict:
    """``{(a, b): depth (m)}`` for the colliding pairs, measured as the loader measures them."""
    world = CollisionWorld()
    for name in sorted(names):  # a set's order varies by process; FCL's tree and its capped
        world.add(name, meshes[name], np.eye(4))  # contact list follow the order bodies came in
    depths: dict = {}
    for name in sorted(names):
        query = CollisionBody(world.body(name).pieces, np.eye(4))
        for other, depth in world.contact_depths(query, ignore=[name]).items():
            key = tuple(sorted((name, other)))
            depths[key] = max(depths.get(key, 0.0), float(depth))
    return depths


def pair_contacts(meshes: dict, tolerance: float) -> list[PairContact]:
    """Contacts between posed meshes (name -> trimesh in one frame) within ``tolerance`` (m).

    Returns
    -------
    list of PairContact
        Every pair whose surfaces come within ``tolerance``, sorted by names.
    """
    objects = {name: fcl.CollisionObject(_bvh(mesh)) for name, mesh in meshes.items()}
    gaps = {}
    for a, b in itertools.combinations(sorted(meshes), 2):
        if _boxes_near(meshes[a], meshes[b], tolerance):
            gap = fcl.distance(objects[a], objects[b], fcl.DistanceRequest(), fcl.DistanceResult())
            if gap <= tolerance:
                gaps[(a, b)] = max(float(gap), 0.0)
    meeting = {name for pair, gap in gaps.items() if gap == 0.0 for name in pair}
    depths = _overlap_depths(meshes, meeting) if meeting else {}
    return [
        PairContact(pair, gap, depths.get(pair, 0.0) if gap == 0.0 else 0.0) for pair, gap in gaps.items()
    ]


def _boxes_near(mesh_a, mesh_b, tolerance: float) -> bool:
    (lo_a, hi_a), (lo_b, hi_b) = mesh_a.bounds, mesh_b.bounds
    return bool(np.all(lo_a <= hi_b + tolerance) and np.all(lo_b <= hi_a + tolerance))
