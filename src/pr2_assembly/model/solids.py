"""Solid approximations of mesh pieces: exact boxes, convex hulls, CoACD convex decompositions.

The planners' FCL checks use :func:`pr2_assembly.model.shapes.decompose` (boxes and the exact
triangles). Where a *solid* is needed (ODE bodies in the simulator, support and broad-phase
pre-checks), a triangle piece that is not a closed convex shape is replaced by the convex pieces
of a CoACD decomposition (Wei et al., SIGGRAPH 2022), which keeps holes and cavities: a hollow
frame becomes its walls, not a filled block. CoACD takes seconds, so results are cached per mesh
content (SHA-1 of vertices and faces) in memory and under ``~/.cache/pr2_assembly/coacd/``.

:func:`solid_shapes` is the one shape model of a solid: those pieces, each convex one as the box
or cylinder fitted to it. The simulator's ODE geoms are exactly these pieces; the planners'
grown probes read them as boxes that contain them (:func:`solid_boxes`).
"""

from __future__ import annotations

import hashlib
import logging
import math
import multiprocessing
import os
import resource
import signal
import threading
import time
from collections.abc import Callable
from contextvars import ContextVar
from pathlib import Path

import numpy as np
import threadpoolctl
import trimesh

from pr2_assembly.model.errors import AssemblyError, ErrorCode
from pr2_assembly.model.shapes import Piece, decompose
from pr2_assembly.model.solid_fit import enclosing_boxes, fitted_primitives

LOG = logging.getLogger(__name__)
COACD_THRESHOLD = 0.05  # CoACD concavity bound, fraction of the piece's bounding-box diagonal
COACD_SEED = 0  # CoACD's tree search is random: fixed so every node sees the same pieces
COACD_OPTIONS = {"mcts_iterations": 60, "mcts_max_depth": 2, "mcts_nodes": 10, "preprocess_resolution": 40}
CACHE_VERSION = "2"  # bump when the options change, so stale decompositions are not reused
# One decomposition's CPU time (the child's, so a loaded machine does not cut it short): real
# pieces take 0.1-10 s at the kit's size, a porous tangle forever; a detailed piece gets a bound
# that grows with its triangles (the life-size stool's 26,986-triangle seat took 46 s of CPU,
# 1.7 ms a triangle, and 153 s of wall time at load 8: past the old 120 s wall-clock deadline).
COACD_CPU_S = 120.0
COACD_CPU_S_PER_TRIANGLE = 0.005
# A child that has not answered in this much wall time is stuck (a hang uses no CPU, so its
# CPU limit never ends it): outside make_task, whose --time-limit governs the wall clock
# there, this is the only bound. A multiple of the CPU limit (a loaded machine gave the stool's
# seat a third of a core), at most COACD_WALL_S.
COACD_WALL_S = 600.0
COACD_WALL_FACTOR = 5.0
POLL_S = 0.5  # how often the waiting parent looks at the child and calls the waiting hook
# Called with what is being decomposed every POLL_S while a decomposition runs: a caller with
# a wall cap of its own (make_task's --time-limit) sets it, checks the cap there and raises to
# stop the decomposition (the child is killed); it may also print progress. It is called at
# wall-clock moments, so a limit on counted work is not checked there (it would end elsewhere
# on a loaded machine).
WAITING_HOOK: ContextVar[Callable[[str], None] | None] = ContextVar("coacd_waiting", default=None)

_memory: dict[str, list[Piece]] = {}
_shapes: dict[str, tuple[Piece, ...]] = {}  # content key -> solid_shapes
MAX_SHAPES = 512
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


def solid_shapes(mesh: trimesh.Trimesh) -> list[Piece]:
    """The one solid model of ``mesh`` (mesh frame) that the planners and the simulator share.

    :func:`solid_pieces`, with every convex piece replaced by its box or cylinder pieces
    (:func:`pr2_assembly.model.solid_fit.fitted_primitives`, each keeping its convex hull in
    ``mesh``): exact boxes stay exact boxes, a hollow frame stays its walls, a round top is one
    cylinder. The simulator collides it as it is (:mod:`pr2_assembly.simulation.sim_shapes`); a
    stage that takes only boxes reads :func:`solid_boxes`. Cached by mesh content.
    """
    key = content_key(mesh)
    with _lock:
        known = _shapes.get(key)
    if known is not None:
        return list(known)
    shapes = []
    for piece in solid_pieces(mesh):
        shapes += [piece] if piece.kind == "box" else fitted_primitives(piece.mesh)
    with _lock:
        if len(_shapes) >= MAX_SHAPES:  # a long-running node loads task after task
            _shapes.clear()
        _shapes[key] = tuple(shapes)
    return shapes


def solid_boxes(mesh: trimesh.Trimesh) -> list[Piece]:
    """:func:`solid_shapes` as boxes only: the one place a cylinder becomes boxes, and only boxes
    that contain it (:func:`pr2_assembly.model.solid_fit.enclosing_boxes`), so a box-only
    consumer (the planners' grown probes) sees the same solid, never less of it."""
    return [box for piece in solid_shapes(mesh) for box in enclosing_boxes(piece)]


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


def coacd_cpu_limit_s(triangles: int) -> float:
    """CPU seconds one decomposition of a ``triangles``-triangle piece may take: at least
    :data:`COACD_CPU_S`, more for a detailed piece (:data:`COACD_CPU_S_PER_TRIANGLE`)."""
    return max(COACD_CPU_S, COACD_CPU_S_PER_TRIANGLE * triangles)


def _coacd_within_deadline(vertices: np.ndarray, faces: np.ndarray) -> list:
    """CoACD's ``[(vertices, faces), ...]``, run in a child process whose CPU time the kernel
    caps at :func:`coacd_cpu_limit_s` (``RLIMIT_CPU``): CoACD is native code that no Python
    signal interrupts, and its search has no bound of its own (a porous tangle of triangles
    keeps it busy for hours). CPU time, not wall time, so a loaded machine does not fail a
    piece that an idle one decomposes; the caller's :data:`WAITING_HOOK` governs the
    wall clock."""
    import coacd  # heavy native module: only loaded when a non-convex piece needs it

    coacd.set_log_level("error")
    limit_s = coacd_cpu_limit_s(len(faces))
    cap_s = _cpu_cap_s(limit_s)
    what = f"convex decomposition of a {len(faces):,}-triangle piece"
    context = multiprocessing.get_context(_start_method())
    receive, send = context.Pipe(duplex=False)
    child = context.Process(target=_coacd_child, args=(vertices, faces, send, cap_s))
    child.start()
    send.close()
    try:
        _wait_for(receive, min(COACD_WALL_S, COACD_WALL_FACTOR * limit_s), what)
        try:
            return receive.recv()
        except EOFError:  # the child died: past its CPU limit, or CoACD crashed on this input
            child.join()
            if child.exitcode == -signal.SIGXCPU:
                raise AssemblyError(f"{what} ran past {cap_s} s of CPU", ErrorCode.INVALID_MESH) from None
            raise AssemblyError(f"{what} crashed", ErrorCode.INVALID_MESH) from None
    finally:
        child.kill()
        child.join()
        receive.close()


def _wait_for(receive, stuck_s: float, what: str) -> None:
    """Until the child answers or dies, calling the waiting hook; a child that has not
    answered in ``stuck_s`` of wall time is stuck."""
    hook, start = WAITING_HOOK.get(), time.monotonic()
    while not receive.poll(POLL_S):
        if time.monotonic() - start > stuck_s:
            raise AssemblyError(f"{what} got no answer in {stuck_s:g} s", ErrorCode.INVALID_MESH)
        if hook is not None:
            hook(what)


def _start_method() -> str:
    """``fork`` from a single-threaded process (cheap: the child needs only the arrays);
    ``forkserver`` once other threads run (a rospy node's service handlers), since a lock one
    of them held at the fork would stay locked in the child and hang it until its deadline."""
    return "fork" if threading.active_count() == 1 else "forkserver"


def _cpu_cap_s(limit_s: float) -> int:
    """The whole CPU seconds the child's ``RLIMIT_CPU`` soft limit gets for ``limit_s``: below
    the hard limit (past it the kernel sends SIGKILL, which reads as a crash), and never above
    a lower soft limit the user set (the child inherits both from this process)."""
    soft, hard = resource.getrlimit(resource.RLIMIT_CPU)
    cap = math.ceil(limit_s)
    if hard != resource.RLIM_INFINITY:
        cap = min(cap, max(hard - 1, 1))
    if soft != resource.RLIM_INFINITY:
        cap = min(cap, soft)
    return int(cap)


def _coacd_child(vertices: np.ndarray, faces: np.ndarray, send, cap_s: int) -> None:
    import coacd

    hard = resource.getrlimit(resource.RLIMIT_CPU)[1]
    resource.setrlimit(resource.RLIMIT_CPU, (cap_s, hard))  # SIGXCPU ends this process past it
    resource.setrlimit(resource.RLIMIT_CORE, (0, resource.getrlimit(resource.RLIMIT_CORE)[1]))  # no core file

    # lib_coacd runs OpenMP (libgomp) threads and RLIMIT_CPU adds up every thread's CPU: one
    # thread, so the limit (and whether a piece passes it) is the same on any number of cores.
    with threadpoolctl.threadpool_limits(1, user_api="openmp"):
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
