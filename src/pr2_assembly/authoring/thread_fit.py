"""Find a screw thread between two parts of an assembled model, from their meshes alone.

A thread is where two parts meet on a *helical* surface: one that a screw motion (turn by an
angle about an axis while advancing ``lead / 2 pi`` per radian along it) maps onto itself. The
rule is geometric and knows nothing of the model:

1. **Region**: the faces of each part whose centres lie within :data:`REGION_M` of the other
   part's surface (the thread flanks, crests and roots that meet, and any shoulder that touches).
   A thread's flank clearance grows with its size (life size, 4 x, the square table's legs
   clear their hole's flanks by more than 1 mm and meet only on half a turn), so when no thread
   is found the region doubles while it stays under :data:`MAX_REGION_SIZE` of the smaller
   part's size; a thread found is refitted on a region of :data:`REGION_PER_LEAD` of its lead
   when that is wider (so its length does not depend on which region found it).
2. **Axis**: the normal lines of a surface invariant under a screw motion belong to one linear
   line complex (Pottmann & Randrup 1998, *Rotational and helical surface approximation for
   reverse engineering*): ``c . (p x n) + c_bar . n = 0`` for every point ``p`` and normal ``n``.
   The area-weighted least-squares complex with ``|c| = 1`` gives the axis direction ``c`` and
   its point ``c x c_bar``. Planes across the axis and cylinders about it satisfy it too.
3. **Pitch**: on the axis, a face with normal ``n`` at ``p`` is helical with parameter
   ``h = -n . (a x (p - a0)) / (n . a)``; only faces slanted to the axis (flanks) measure it.
   The area-weighted median ``h`` of the slanted faces is the thread's; ``lead = 2 pi h``.
4. **Verdict**: a thread when the slanted faces that agree with that ``h`` (within
   :data:`PITCH_AGREE`) cover at least :data:`MIN_TURN` of a turn about the axis, hold at least
   :data:`MIN_HELICAL_SHARE` of the region's area, and the lead is in
   [:data:`MIN_LEAD_M`, :data:`MAX_LEAD_RADII`] x radius. Touching planes have no slanted faces,
   a dowel's cylinder and a chamfer's cone measure ``h = 0``: neither is a thread.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from pr2_assembly.model.connections import Connection, ThreadAxis
from pr2_assembly.model.geometry import invert

REGION_M = 1e-3  # a face within this of the other part takes part in the joint
SLANT_RANGE = (0.15, 0.97)  # |n . a| of faces that measure the pitch (flanks)
PITCH_AGREE = 0.15  # relative spread of h accepted as one helix
MIN_TURN = 0.9  # angular coverage (turns) of the agreeing flanks
MIN_HELICAL_SHARE = 0.05  # of the region's area (shoulders and flats are the rest)
MIN_LEAD_M = 2e-4  # finer than this is a chamfer's numerical noise, not a thread
MAX_LEAD_RADII = 4.0  # a lead above 4 radii is a twisted prism, not a thread
MIN_FLANK_FACES = 20
MAX_REGION_FACES = 20000  # subsample (seeded) above this, for speed
REFITS = 8  # the axis settles to 0.1 deg within these on FurnitureBench's threads
SAMPLE_SPACING = 1 / 4  # of the other part's surface points, in regions
MAX_REGION_SIZE = 1 / 50  # of the smaller part's bounding-box diagonal: the widest region tried
REGION_PER_LEAD = 0.1  # a thread's own region: scale 1 threads (lead 5.9 to 9.5 mm) keep 1 mm
MAX_SAMPLES = 400_000


@dataclass(frozen=True)
class Thread:
    """A thread's axis, lead and extent, in the frame the meshes were given in.

    point : (3,) m, on the axis at the middle of the thread region.
    direction : (3,) unit axis direction (sign arbitrary; insertion runs along either way).
    lead_m : axial advance per turn (m); positive for a right-handed thread about ``direction``.
    radii_m : (inner, outer) radii (m) of the agreeing flanks about the axis (5th/95th percentile).
    length_m : axial extent (m) of the agreeing flanks.
    """

    point: np.ndarray
    direction: np.ndarray
    lead_m: float
    radii_m: tuple[float, float]
    length_m: float


def region_faces(
    mesh: trimesh.Trimesh, other: trimesh.Trimesh, seed: int = 0, region: float = REGION_M
) -> np.ndarray:
    """Indices of ``mesh``'s faces whose centres lie within ``region`` (m) of ``other``'s surface.

    The distance is to points sampled on ``other`` every :data:`SAMPLE_SPACING` regions (seeded), plus
    its vertices (a KD-tree: exact point-to-triangle queries took 30 s on the lamp's 40,000
    triangles), so it errs by at most that spacing.
    """
    centres = mesh.triangles_center
    candidates = np.nonzero(_in_box(centres, other.bounds, region))[0]
    near_faces = np.nonzero(_in_box(other.triangles_center, mesh.bounds, region))[0]
    if len(candidates) == 0 or len(near_faces) == 0:
        return candidates[:0]
    patch = other.submesh([near_faces], append=True)
    count = int(min(MAX_SAMPLES, patch.area / (SAMPLE_SPACING * region) ** 2))
    samples = trimesh.sample.sample_surface(patch, max(count, 1), seed=seed)[0]
    tree = cKDTree(np.vstack([samples, patch.vertices]))
    distance, _ = tree.query(centres[candidates], distance_upper_bound=region)
    return candidates[distance <= region]


def _in_box(points: np.ndarray, bounds: np.ndarray, region: float) -> np.ndarray:
    return np.all((points >= bounds[0] - region) & (points <= bounds[1] + region), axis=1)


def fit_screw_axis(points: np.ndarray, normals: np.ndarray, weights: np.ndarray):
    """(direction (3,), point (3,), h (m/rad)) of the least-squares linear line complex.

    Minimises ``sum w (c . (p x n) + c_bar . n)^2`` over ``|c| = 1``: ``c_bar`` is eliminated in
    closed form and ``c`` is the eigenvector of the smallest eigenvalue of the Schur complement.
    """
    lines = np.hstack([np.cross(points, normals), normals]) * np.sqrt(weights)[:, None]
    m = lines.T @ lines
    m_cc, m_cb, m_bb = m[:3, :3], m[:3, 3:], m[3:, 3:]
    reduce = np.linalg.lstsq(m_bb, m_cb.T, rcond=None)[0]
    _, vectors = np.linalg.eigh(m_cc - m_cb @ reduce)
    c = vectors[:, 0]
    c_bar = -reduce @ c
    return c, np.cross(c, c_bar), float(c @ c_bar)


def find_thread(mesh_a: trimesh.Trimesh, mesh_b: trimesh.Trimesh, seed: int = 0) -> Thread | None:
    """The thread where posed meshes ``a`` and ``b`` meet (one frame), or None when they do not
    meet on a helical surface (see the module's rule: the region grows, then fits the lead)."""
    widest = MAX_REGION_SIZE * min(np.linalg.norm(m.extents) for m in (mesh_a, mesh_b))
    region = REGION_M
    found = _thread_in_region(mesh_a, mesh_b, seed, region)
    while found is None and 2 * region <= widest:
        region *= 2
        found = _thread_in_region(mesh_a, mesh_b, seed, region)
    if found is not None and REGION_PER_LEAD * abs(found.lead_m) > region:
        found = _thread_in_region(mesh_a, mesh_b, seed, REGION_PER_LEAD * abs(found.lead_m)) or found
    return found


def _thread_in_region(mesh_a, mesh_b, seed: int, region: float) -> Thread | None:
    """The thread fitted to the faces within ``region`` (m) of the other part, or None."""
    points, normals, areas = _region(mesh_a, mesh_b, seed, region)
    if len(points) < 50:
        return None
    helical = np.ones(len(points), bool)
    for _ in range(REFITS):  # refit on the faces that agree: shoulders and flats drop out
        fit = _helix(points, normals, areas, helical)
        if fit is None:
            return None
        direction, point, h, helical = fit
    radii = np.linalg.norm(np.cross(points[helical] - point, direction), axis=1)
    outer = float(np.percentile(radii, 95))
    lead = 2 * np.pi * h
    if not MIN_LEAD_M <= abs(lead) <= MAX_LEAD_RADII * outer:
        return None
    flank_points = points[helical]
    share = areas[helical].sum() / areas.sum()
    if share < MIN_HELICAL_SHARE or _turns(flank_points, point, direction) < MIN_TURN:
        return None
    axial = (flank_points - point) @ direction
    middle = point + direction * (axial.min() + axial.max()) / 2
    inner = float(np.percentile(radii, 5))
    return Thread(middle, direction, float(lead), (inner, outer), float(np.ptp(axial)))


def _helix(points, normals, areas, used):
    """(direction, point, h, agreeing faces) of the screw motion fitted to the ``used`` faces,
    or None without slanted faces."""
    direction, point, _ = fit_screw_axis(points[used], normals[used], areas[used])
    direction = _canonical(direction)
    slant = normals @ direction
    flank = (np.abs(slant) >= SLANT_RANGE[0]) & (np.abs(slant) <= SLANT_RANGE[1])
    if not flank.any():
        return None
    arm = np.cross(direction, points[flank] - point)
    h_face = np.full(len(points), np.nan)
    h_face[flank] = -np.einsum("ij,ij->i", normals[flank], arm) / slant[flank]
    h = _weighted_median(h_face[flank], areas[flank])
    agree = flank & (np.abs(h_face - h) <= PITCH_AGREE * abs(h))
    if agree.sum() < MIN_FLANK_FACES:  # too few to fit the next axis to
        return None
    return direction, point, h, agree


def _region(mesh_a, mesh_b, seed: int, region: float):
    faces_a = region_faces(mesh_a, mesh_b, seed, region)
    faces_b = region_faces(mesh_b, mesh_a, seed, region)
    points = np.vstack([mesh_a.triangles_center[faces_a], mesh_b.triangles_center[faces_b]])
    normals = np.vstack([mesh_a.face_normals[faces_a], mesh_b.face_normals[faces_b]])
    areas = np.concatenate([mesh_a.area_faces[faces_a], mesh_b.area_faces[faces_b]])
    if len(points) > MAX_REGION_FACES:
        keep = np.random.default_rng(seed).choice(len(points), MAX_REGION_FACES, replace=False)
        points, normals, areas = points[keep], normals[keep], areas[keep]
    return points, normals, areas


def _canonical(direction: np.ndarray) -> np.ndarray:
    """The unit direction with its largest component positive (one sign for one axis)."""
    direction = direction / np.linalg.norm(direction)
    return direction if direction[np.argmax(np.abs(direction))] > 0 else -direction


def _weighted_median(values: np.ndarray, weights: np.ndarray) -> float:
    order = np.argsort(values)
    cumulative = np.cumsum(weights[order])
    return float(values[order][np.searchsorted(cumulative, cumulative[-1] / 2)])


def _turns(points: np.ndarray, point: np.ndarray, direction: np.ndarray) -> float:
    """Angular coverage (turns) about the axis: 1 minus the largest empty gap of angles."""
    u = np.cross(direction, [1.0, 0, 0] if abs(direction[0]) < 0.9 else [0, 1.0, 0])
    u /= np.linalg.norm(u)
    v = np.cross(direction, u)
    angles = np.sort(np.arctan2((points - point) @ v, (points - point) @ u))
    gaps = np.diff(np.concatenate([angles, angles[:1] + 2 * np.pi]))
    return float(1.0 - gaps.max() / (2 * np.pi))


def with_threads(contacts: list, sources) -> list:
    """``contacts`` (:class:`.assembled_contacts.PairContact`) with the thread of every meeting
    pair that meets on one, in the first part's frame (``sources``: the assembled parts)."""
    by_name = {s.name: s for s in sources}
    out = []
    for contact in contacts:
        a, b = (by_name[n] for n in contact.parts)
        found = find_thread(a.world_mesh(np.eye(4)), b.world_mesh(np.eye(4))) if contact.gap_m == 0 else None
        out.append(contact if found is None else replace(contact, thread=thread_axis(found, a.assembled)))
    return out


def screw_connections(contacts) -> tuple[Connection, ...]:
    """The ``screw`` connections of the contacts that meet on a thread."""
    return tuple(Connection(c.parts, "screw", c.thread) for c in contacts if c.thread is not None)


def thread_axis(thread: Thread, frame: np.ndarray) -> ThreadAxis:
    """``thread`` (assembled frame) as a :class:`ThreadAxis` in the part frame ``frame`` (4, 4)."""
    to_part = invert(frame)
    point = to_part[:3, :3] @ thread.point + to_part[:3, 3]
    axis = to_part[:3, :3] @ thread.direction
    return ThreadAxis(
        tuple(np.round(axis, 6).tolist()),
        tuple(np.round(point, 6).tolist()),
        round(thread.lead_m, 6),
        round(thread.radii_m[1], 6),
        round(thread.length_m, 6),
    )
