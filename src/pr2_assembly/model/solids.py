"""Solid approximations of mesh pieces: exact boxes, convex hulls, CoACD convex decompositions.

The planners' FCL checks use :func:`pr2_assembly.model.shapes.decompose` (boxes and the exact
triangles). Where a *solid* is needed (ODE bodies in the simulator, support and broad-phase
pre-checks), a triangle piece that is not a closed convex shape is replaced by the convex pieces
of a CoACD decomposition (Wei et al., SIGGRAPH 2022), which keeps holes and cavities: a hollow
frame becomes its walls, not a filled block. CoACD takes seconds, so results are cached per mesh
content (SHA-1 of vertices and faces) in memory and under ``~/.cache/pr2_assembly/coacd/``.
"""

from __future__ import annotations

import hashlib
import itertools
import logging
import multiprocessing
import os
import threading
from pathlib import Path

import numpy as np
import trimesh

from pr2_assembly.model.errors import AssemblyError, ErrorCode
from pr2_assembly.model.shapes import Piece, decompose

LOG = logging.getLogger(__name__)
COACD_THRESHOLD = 0.05  # CoACD concavity bound, fraction of the piece's bounding-box diagonal
COACD_SEED = 0  # CoACD's tree search is random: fixed so every node sees the same pieces
COACD_OPTIONS = {"mcts_iterations": 60, "mcts_max_depth": 2, "mcts_nodes": 10, "preprocess_resolution": 40}
CACHE_VERSION = "2"  # bump when the options change, so stale decompositions are not reused
AABB_SLACK = 1.15  # an axis-aligned box this much larger than the oriented one is preferred
MAX_SLABS = 6  # a slanted piece (a splayed leg) becomes at most this many axis-aligned slabs
ROUND_BOXES = 4  # a round piece (a turned foot, a disc top) collides as this many rotated boxes
ROUND_MIN_CORNERS = 12  # a cross-section with fewer rim corners is a polygon, not a circle
COACD_DEADLINE_S = 120.0  # one decomposition; real pieces take 0.1-10 s, a porous tangle forever

_memory: dict[str, list[Piece]] = {}
_centres: dict[int, tuple] = {}  # id(mesh) -> (mesh, centre): the mesh kept so its id is not reused
MAX_CENTRES = 512
_lock = threading.Lock()


def cache_dir() -> Path:
    """Folder of the on-disk decomposition cache (``PR2_ASSEMBLY_CACHE`` overrides)."""
    base = os.environ.get("PR2_ASSEMBLY_CACHE") or os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "pr2_assembly" / "coacd"


def content_key(mesh: trimesh.Trimesh) -> str:
    """SHA-1 of the vertices (float64) and faces (int64) plus the decomposition options."""
    digest = hashlib.sha1(CACHE_VERSION.encode())
    digest.update(repr([*sorted(COACD_OPTIONS.items()), COACD_THRESHOLD, COACD_SEED]).encode())
    digest.update(np.ascontiguousarray(mesh.vertices, dtype=np.float64).tobytes())
    digest.update(np.ascontiguousarray(mesh.faces, dtype=np.int64).tobytes())
    return digest.hexdigest()


def solid_pieces(mesh: trimesh.Trimesh) -> list[Piece]:
    """Box and convex pieces (mesh frame) that fill the solid of ``mesh``.

    Holes of an open mesh are closed first when that makes it watertight (a board exported without
    one face is a board, a tube without end caps a hollow tube). Boxes and closed convex
    components are kept as they are; the triangle pieces are replaced by their convex
    decomposition. Returns a list of :class:`Piece` of kind ``"box"`` or ``"convex"``.
    """
    if not mesh.is_watertight:
        closed = mesh.copy()
        closed.fill_holes()  # a CAD export missing a face (an open end): the solid it bounds
        mesh = closed if closed.is_watertight else mesh
    pieces = decompose(mesh)
    triangles = [p.mesh for p in pieces if p.kind == "mesh"]
    solids = [p for p in pieces if p.kind != "mesh"]
    # All triangle pieces go in one decomposition: a cavity is a component of its own (the
    # inner wall of a shell), and only together with the outer wall does it bound a solid.
    return solids + (convex_pieces(trimesh.util.concatenate(triangles)) if triangles else [])


def fitted_box(hull: trimesh.Trimesh) -> Piece:
    """The box piece standing for a convex piece where only boxes will do (ODE, grown probes).

    The mesh-frame AABB when it is nearly as tight as the oriented box (furniture is built along
    its axes, and a slightly tilted OBB of a clamped CoACD hull would stand on one edge and tip
    the part over in ODE), else the OBB. Always encloses the hull.
    """
    obb = hull.bounding_box_oriented
    lo, hi = hull.bounds
    if np.prod(hi - lo) <= AABB_SLACK * obb.volume:
        centre = np.eye(4)
        centre[:3, 3] = (lo + hi) / 2.0
        return Piece("box", centre, hi - lo)
    return Piece("box", np.asarray(obb.primitive.transform), np.asarray(obb.primitive.extents, float))


def fitted_boxes(hull: trimesh.Trimesh) -> list[Piece]:
    """Box pieces standing for a convex piece: :func:`fitted_box`; turned boxes for a round piece
    (:func:`_round_boxes`); for a slanted piece whose oriented box is tilted (a splayed leg,
    7 degrees out), a stack of axis-aligned slabs.

    A tilted box would stand on one edge of its end (the leg tips over on the table, and its end
    misses the face it is screwed to); slabs cut across the longest mesh-frame axis keep the flat
    ends where the mesh has them. The fewest slabs (up to :data:`MAX_SLABS`) whose boxes together
    are within :data:`AABB_SLACK` of the oriented box's volume; else the single fitted box.
    """
    axis = round_axis(hull)
    if axis is not None:
        return _round_boxes(hull, axis)
    single = fitted_box(hull)
    lo, hi = hull.bounds
    if np.prod(hi - lo) <= AABB_SLACK * hull.bounding_box_oriented.volume:
        return [single]
    axis = int(np.argmax(hi - lo))
    for count in range(2, MAX_SLABS + 1):
        cuts = np.linspace(lo[axis], hi[axis], count + 1)
        slabs = [_slab_bounds(hull, axis, a, b) for a, b in itertools.pairwise(cuts)]
        volume = sum(float(np.prod(top - bottom)) for bottom, top in slabs)
        if volume <= AABB_SLACK * hull.bounding_box_oriented.volume:
            return [_box_between(bottom, top) for bottom, top in slabs]
    return [single]


def round_axis(hull: trimesh.Trimesh) -> int | None:
    """The mesh axis a piece is round about (its rim a circle: >= :data:`ROUND_MIN_CORNERS`
    corners at the largest radius, no gap over 45 degrees between them), else None."""
    lo, hi = hull.bounds
    centre = (lo + hi) / 2.0
    for axis in range(3):
        plane = [i for i in range(3) if i != axis]
        radial = np.asarray(hull.vertices)[:, plane] - centre[plane]
        radius = np.linalg.norm(radial, axis=1)
        rim = radial[radius > 0.98 * radius.max()]
        angles = np.unique(np.round(np.arctan2(rim[:, 1], rim[:, 0]), 4))
        if len(angles) < ROUND_MIN_CORNERS:
            continue
        gaps = np.diff(np.append(angles, angles[0] + 2.0 * np.pi))
        extents = (hi - lo)[plane]
        if gaps.max() <= np.pi / 4 and abs(extents[0] - extents[1]) <= 0.02 * extents.max():
            return axis
    return None


def _round_boxes(hull: trimesh.Trimesh, axis: int) -> list[Piece]:
    """:data:`ROUND_BOXES` boxes turned about ``axis`` by 180/N degrees each, every one inscribed
    in the rim circle: their union is a 4N-cornered star between 0.92 and 1 times the radius,
    so fingers closing across it at any angle meet about the diameter (a square box would be
    1.41 times wider across its corners, more than the gripper opens on an 8 cm foot)."""
    lo, hi = hull.bounds
    centre = (lo + hi) / 2.0
    plane = [i for i in range(3) if i != axis]
    radius = float(np.linalg.norm(np.asarray(hull.vertices)[:, plane] - centre[plane], axis=1).max())
    half_angle = np.pi / (2 * ROUND_BOXES)
    extents = np.empty(3)
    extents[axis] = hi[axis] - lo[axis]
    extents[plane] = 2.0 * radius * np.array([np.cos(half_angle), np.sin(half_angle)])
    boxes = []
    for k in range(ROUND_BOXES):
        pose = trimesh.transformations.rotation_matrix(2.0 * half_angle * k, np.eye(3)[axis])
        pose[:3, 3] = centre
        boxes.append(Piece("box", pose, extents.copy()))
    return boxes


def _slab_bounds(hull: trimesh.Trimesh, axis: int, low: float, high: float):
    """(lower, upper) corners (3,) of the part of a convex hull between two planes across ``axis``."""
    vertices = np.asarray(hull.vertices)
    inside = vertices[(vertices[:, axis] >= low) & (vertices[:, axis] <= high)]
    normal = np.eye(3)[axis]
    sections = [trimesh.intersections.mesh_plane(hull, normal, normal * h) for h in (low, high)]
    points = np.vstack([inside, *(np.reshape(s, (-1, 3)) for s in sections)])
    return points.min(axis=0), points.max(axis=0)


def _box_between(lower: np.ndarray, upper: np.ndarray) -> Piece:
    centre = np.eye(4)
    centre[:3, 3] = (lower + upper) / 2.0
    return Piece("box", centre, upper - lower)


def solid_boxes(mesh: trimesh.Trimesh) -> list[Piece]:
    """:func:`solid_pieces` with every convex piece replaced by its :func:`fitted_boxes`."""
    return [b for p in solid_pieces(mesh) for b in ([p] if p.kind == "box" else fitted_boxes(p.mesh))]


def solid_centre_of_mass(mesh: trimesh.Trimesh) -> np.ndarray:
    """Centre of mass (3,), mesh frame (m), of the uniform solid that ``mesh`` bounds.

    trimesh's ``center_mass`` of an open mesh (a CAD export with a face left out) integrates over
    a surface that bounds nothing and lands centimetres off (a shelf's 3 cm towards its open
    edge); here the open mesh is closed first, else its solid pieces are weighed by volume,
    as the simulator weighs its boxes. Memoized per mesh object.
    """
    with _lock:
        known = _centres.get(id(mesh))
    if known is not None and known[0] is mesh:
        return known[1].copy()
    if mesh.is_volume:
        centre = np.asarray(mesh.center_mass, dtype=float)
    else:
        closed = mesh.copy()
        closed.fill_holes()
        centre = np.asarray(closed.center_mass, float) if closed.is_volume else _pieces_centre(mesh)
    with _lock:
        if len(_centres) >= MAX_CENTRES:  # a long-running node loads task after task
            _centres.clear()
        _centres[id(mesh)] = (mesh, centre)
    return centre.copy()


def _pieces_centre(mesh: trimesh.Trimesh) -> np.ndarray:
    weighted = []
    for piece in solid_pieces(mesh):
        if piece.kind == "box":
            weighted.append((float(np.prod(piece.extents)), piece.pose[:3, 3]))
        else:
            weighted.append((abs(float(piece.mesh.volume)), np.asarray(piece.mesh.center_mass)))
    volumes = np.array([v for v, _c in weighted])
    return np.sum([v * c for v, c in weighted], axis=0) / volumes.sum()


def solid_volume(mesh: trimesh.Trimesh) -> float:
    """Volume (m^3) of the solid that ``mesh`` bounds; an open mesh counts its convex pieces."""
    if mesh.is_volume:
        return abs(float(mesh.volume))
    total = 0.0
    for piece in solid_pieces(mesh):
        total += float(np.prod(piece.extents)) if piece.kind == "box" else abs(float(piece.mesh.volume))
    return total


def solid_centre(mesh: trimesh.Trimesh) -> np.ndarray:
    """Centre of mass (3,) of the uniform solid ``mesh`` bounds, mesh frame (m).

    trimesh's ``center_mass`` of an open mesh integrates a surface that bounds nothing (a board
    exported without one face has its centre pulled off towards the missing face); the solid
    pieces give the centre of what the mass was computed from.
    """
    if mesh.is_volume:
        return np.asarray(mesh.center_mass, dtype=float)
    weighted, total = np.zeros(3), 0.0
    for piece in solid_pieces(mesh):
        if piece.kind == "box":
            volume, centre = float(np.prod(piece.extents)), np.asarray(piece.pose)[:3, 3]
        else:
            volume, centre = abs(float(piece.mesh.volume)), np.asarray(piece.mesh.center_mass)
        weighted, total = weighted + volume * centre, total + volume
    return weighted / total if total > 0 else np.asarray(mesh.centroid, dtype=float)


def convex_pieces(mesh: trimesh.Trimesh) -> list[Piece]:
    """The CoACD convex pieces of the solid a triangle mesh bounds (cached by content)."""
    key = content_key(mesh)
    with _lock:
        if key in _memory:
            return list(_memory[key])
    hulls = _load(key)
    if hulls is None:
        hulls = _run_coacd(mesh)
        _store(key, hulls)
    pieces = [Piece("convex", np.eye(4), mesh=h) for h in hulls]
    with _lock:
        _memory[key] = pieces
    return list(pieces)


def _run_coacd(mesh: trimesh.Trimesh) -> list[trimesh.Trimesh]:
    LOG.info("convex decomposition of a %d-triangle piece (CoACD) ...", len(mesh.faces))
    parts = _coacd_within_deadline(np.asarray(mesh.vertices, float), np.asarray(mesh.faces))
    # CoACD remeshes an open input on a voxel grid, which grows it by up to a voxel (~1 mm):
    # the solid cannot reach beyond the surface's bounds, so the hulls are clamped into them.
    lo, hi = mesh.bounds
    hulls = [_hull(np.clip(np.asarray(v, float), lo, hi)) for v, _f in parts]
    # An open sheet (a single-sided panel face) has no volume to decompose: keep its hull.
    return [h for h in hulls if len(h.faces)] or [mesh.convex_hull]


def _coacd_within_deadline(vertices: np.ndarray, faces: np.ndarray) -> list:
    """CoACD's ``[(vertices, faces), ...]``, run in a forked child that is killed after
    :data:`COACD_DEADLINE_S`: CoACD is native code that no Python signal interrupts, and its
    search has no bound of its own (a porous tangle of triangles keeps it busy for hours)."""
    import coacd  # heavy native module: only loaded when a non-convex piece needs it

    coacd.set_log_level("error")
    context = multiprocessing.get_context("fork")  # the child needs only the arrays, no imports
    receive, send = context.Pipe(duplex=False)
    child = context.Process(target=_coacd_child, args=(vertices, faces, send))
    child.start()
    send.close()
    try:
        if not receive.poll(COACD_DEADLINE_S):
            problem = (
                f"convex decomposition of a {len(faces):,}-triangle piece ran past {COACD_DEADLINE_S:g} s"
            )
            raise AssemblyError(problem, ErrorCode.INVALID_MESH)
        try:
            parts = receive.recv()
        except EOFError:  # the child died (CoACD crashed on this input)
            raise AssemblyError(f"convex decomposition of a {len(faces):,}-triangle piece crashed") from None
    finally:
        child.kill()
        child.join()
        receive.close()
    return parts


def _coacd_child(vertices: np.ndarray, faces: np.ndarray, send) -> None:
    import coacd

    parts = coacd.run_coacd(
        coacd.Mesh(vertices, faces), threshold=COACD_THRESHOLD, seed=COACD_SEED, **COACD_OPTIONS
    )
    send.send([(np.asarray(v, float), np.asarray(f)) for v, f in parts])
    send.close()


def _hull(points: np.ndarray) -> trimesh.Trimesh:
    try:
        return trimesh.convex.convex_hull(points)
    except Exception:  # qhull on a flattened (clamped) piece: no volume left, drop it
        return trimesh.Trimesh()


def _load(key: str) -> list[trimesh.Trimesh] | None:
    path = cache_dir() / f"{key}.npz"
    if not path.is_file():
        return None
    try:
        data = np.load(path)
        count = int(data["count"])
        return [trimesh.Trimesh(data[f"v{i}"], data[f"f{i}"]) for i in range(count)]
    except (OSError, ValueError, KeyError):  # a truncated cache file: decompose again
        return None


def _store(key: str, hulls: list[trimesh.Trimesh]) -> None:
    folder = cache_dir()
    try:
        folder.mkdir(parents=True, exist_ok=True)
        arrays = {f"v{i}": h.vertices for i, h in enumerate(hulls)}
        arrays.update({f"f{i}": h.faces for i, h in enumerate(hulls)})
        tmp = folder / f"{key}.{os.getpid()}.tmp.npz"
        np.savez(tmp, count=len(hulls), **arrays)
        tmp.replace(folder / f"{key}.npz")  # atomic: parallel nodes never read half a file
    except OSError as exc:  # a read-only home: the memory cache still works
        LOG.warning("cannot write the decomposition cache %s: %s", folder, exc)
