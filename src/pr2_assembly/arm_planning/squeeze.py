"""A two-handed squeeze: a part wider than the PR2's jaws, pressed between both closed grippers.

The PR2's jaws open at most :data:`JAW_MAX_M` (``r_gripper_joint`` soft upper, 8.8 cm), so a
12 cm square leg offers no pinch grasp except at its thread, which is inside its socket at the
goal. A human holds such a box with two hands pressing on two opposite faces. Here the two
closed grippers do the same: each presses the front of its closed fingertips (3 x 2 cm, the
simulator's fingertip boxes at gap 0) on one of two opposite parallel faces, along the line
through the centre of mass (so gravity has no lever about the squeeze axis), tool x (approach)
along the inward face normal. The force along tool x passes through the wrist centre, so it
loads the shoulder and elbow, not the 10 N m wrist motors.

Friction must carry the weight: two contacts of friction ``mu`` pressed with ``F`` hold
``2 mu F``, so ``F = safety m g / (2 mu)`` (:func:`squeeze_force_n`). The arms make that force,
not the gripper motor: a position-controlled arm commanded a depth ``d`` into the face presses
with ``F = K d``, ``K`` its stiffness along the squeeze axis from the joint gains
(:func:`squeeze_depth_m`), and every joint torque ``J^T F`` must stay inside the URDF effort
limits (:func:`joint_torques`). A proposal is two :class:`~pr2_assembly.model.Grasp` (width 0:
closed) whose tool frames put the fingertip fronts on the faces; :func:`pressed` moves one into
its face by the squeeze depth. Poses are 4x4 arrays in the part frame; units m, N, N m, kg.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import trimesh
from scipy import ndimage

from pr2_assembly.arm_planning.curved_squeeze import curved_squeezes
from pr2_assembly.model import Grasp
from pr2_assembly.model.geometry import across_axes
from pr2_assembly.model.solids import solid_centre_of_mass
from pr2_assembly.model.squeeze_hold import Pad
from pr2_assembly.robot import robot_model
from pr2_assembly.robot.squeeze_pads import fingertip_front, torsion_capacity_nm

JAW_MAX_M = 0.088  # r_gripper_joint soft upper (reference 1.4): wider parts need the squeeze
MAX_WIDTH_M = 0.6  # both tool points within the two arms' common reach across the torso
PARALLEL_COS = math.cos(math.radians(3.0))  # opposite faces, as flat as a printed part's sides
ON_SURFACE_M = 1e-3  # a pad corner this near the exact mesh is on a real face, not a hull bridge
PAD_MARGIN_M = 0.005  # the fingertip front stays this far inside its face's edges
GRAVITY = 9.81
EDGE_TOL = 1e-6  # barycentric slack: a lattice node on a shared edge is in one of its triangles
TOPPLE_HEIGHT_M = 0.005  # a centre of mass higher above the squeeze axis topples the part
SAFETY = 2.0  # force margin over the weight: the carry's accelerations and a tilt of the faces
ROLLS_RAD = (0.0, math.pi / 2)  # closed fingertips across or along the face's main direction
OFFSET_STEP_M = 0.005  # grid of squeeze lines tried round the centre of mass's
MAX_OFFSET_M = 0.12  # farther out, the weight's lever about the squeeze axis outgrows the pads
MIN_FACET_M2 = 0.0006  # smaller facets cannot hold the grown fingertip front (4 x 3 cm)
SECTORS = 8  # directions round the centre of mass in which the nearest fitting line is kept
SECTOR_RAD = 2 * math.pi / SECTORS


@dataclass(frozen=True)
class Squeeze:
    """Two opposite faces pressed through the centre of mass.

    ``grasps``: the two closed-gripper grasps (the fingertip fronts on the faces, not yet
    pressed), one a face; ``normals`` (2, 3): the faces' outward normals; ``points`` (2, 3):
    the contact centres; ``width``: the faces' distance (m); ``offset`` (3,): how far the
    squeeze axis passes from the centre of mass (0 where the faces are whole there). Part frame.
    """

    grasps: tuple[Grasp, Grasp]
    normals: np.ndarray
    points: np.ndarray
    width: float
    offset: np.ndarray


def squeeze_proposals(mesh: trimesh.Trimesh, max_width: float = MAX_WIDTH_M) -> tuple[Squeeze, ...]:
    """Every squeeze of a part wider than the jaws (part frame), in the hull's facet order.

    A pair of the convex hull's facets with opposite normals, farther apart than
    :data:`JAW_MAX_M` and at most ``max_width``, pressed along their normal through the centre
    of mass, or, where that line meets a recess (a printed part's 5 mm deep label pocket), along
    the nearest parallel lines (one offset for both faces, :data:`OFFSET_STEP_M` grid,
    :func:`_offsets`) where the fingertip fronts lie on the exact faces. A part with no such
    pair presses its curved surface (:mod:`.curved_squeeze`).
    """
    hull = mesh.convex_hull
    com = solid_centre_of_mass(mesh)  # the simulator's, not the hull's (9 mm apart on a leg)
    facets = [
        (np.asarray(n, float), hull.triangles[f])
        for f, n, area in zip(hull.facets, hull.facets_normal, hull.facets_area)
        if area >= MIN_FACET_M2
    ]
    found = []
    for i, (n_a, tri_a) in enumerate(facets):
        for n_b, tri_b in facets[i + 1 :]:
            if n_a @ n_b > -PARALLEL_COS:
                continue
            axis = (n_a - n_b) / np.linalg.norm(n_a - n_b)
            p_a, p_b = _on_plane(com, axis, n_a, tri_a[0, 0]), _on_plane(com, -axis, n_b, tri_b[0, 0])
            width = float(np.linalg.norm(p_a - p_b))
            if not JAW_MAX_M < width <= max_width:
                continue
            faces = ((n_a, p_a, tri_a), (n_b, p_b, tri_b))
            for roll in ROLLS_RAD:
                for offset in _offsets(mesh, faces, roll, axis):
                    found.append(_squeeze(len(found), faces, roll, offset, width))
    # A round part (a column, a bulb) has no flat faces to press: its curved surface is pressed.
    limits = {"parallel_cos": PARALLEL_COS, "on_surface_m": ON_SURFACE_M, "min_width": JAW_MAX_M}
    limits.update(max_width=max_width, rolls=ROLLS_RAD, step=OFFSET_STEP_M, max_offset=MAX_OFFSET_M)
    return tuple(found) or tuple(curved_squeezes(mesh, _squeeze, limits))


def _offsets(mesh, faces, roll: float, axis: np.ndarray) -> list[np.ndarray]:
    """In-plane offsets (3,) from the centre of mass's line at which both fingertip fronts
    (grown by :data:`PAD_MARGIN_M`) lie on the exact faces: the line itself if it fits, else the
    nearest within :data:`MAX_OFFSET_M` in each of :data:`SECTORS` directions round it (which
    one carries the part depends on how it lies: :func:`squeeze_carries`).

    Each face is rastered on a :data:`OFFSET_STEP_M` lattice round its point (a node is on the
    face when it lies in one of the exact mesh's triangles in the facet's plane), and eroded by
    the grown fingertip front: a node left is a squeeze line whose pad fits. A gap of one node
    (an engraved ring or a seam of the exported mesh, under 5 mm wide) is closed first: the pad
    bridges it; the 10 cm label pocket stays open."""
    u, v = across_axes(axis)
    reach = MAX_OFFSET_M + 0.05
    steps = np.round(np.arange(-reach, reach + 1e-9, OFFSET_STEP_M), 9)
    _front, half_y, half_z = fingertip_front()
    half_u, half_v = (half_z, half_y) if roll == 0.0 else (half_y, half_z)
    size = [2 * math.ceil((h + PAD_MARGIN_M) / OFFSET_STEP_M) + 1 for h in (half_u, half_v)]
    fits = np.ones((len(steps), len(steps)), dtype=bool)
    for normal, point, _triangles in faces:
        on_face = ndimage.binary_closing(_face_raster(mesh, normal, point, (u, v), steps), border_value=1)
        fits &= ndimage.binary_erosion(on_face, np.ones(size, dtype=bool), border_value=0)
    grid = sorted((round(math.hypot(steps[i], steps[j]), 6), i, j) for i, j in np.argwhere(fits))
    kept: dict[int, np.ndarray] = {}
    for norm, i, j in grid:
        if norm > MAX_OFFSET_M:
            break
        angle = math.atan2(steps[j], steps[i])
        sector = -1 if norm < OFFSET_STEP_M / 2 else round(angle / SECTOR_RAD) % SECTORS
        if sector not in kept and -1 not in kept:
            kept[sector] = steps[i] * u + steps[j] * v
    return list(kept.values())


def _face_raster(mesh, normal: np.ndarray, point: np.ndarray, frame, steps: np.ndarray) -> np.ndarray:
    """(k, k) bool: which lattice nodes ``point + steps[i] u + steps[j] v`` lie on the exact
    mesh's triangles that face along ``normal`` in the plane through ``point``."""
    u, v = frame
    facing = mesh.face_normals @ normal > PARALLEL_COS
    heights = np.abs((mesh.triangles[facing] - point) @ normal)
    triangles = mesh.triangles[facing][np.all(heights <= ON_SURFACE_M, axis=1)]
    flat = np.stack([(triangles - point) @ u, (triangles - point) @ v], axis=-1)  # (m, 3, 2)
    a, b = np.meshgrid(steps, steps, indexing="ij")
    nodes = np.column_stack([a.ravel(), b.ravel()])
    inside = np.zeros(len(nodes), dtype=bool)
    for chunk in range(0, len(flat), 256):  # (nodes x triangles) at a time, a few MB
        inside |= _in_triangles(nodes, flat[chunk : chunk + 256])
    return inside.reshape(a.shape)


def _in_triangles(points: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(n,) bool: which 2-D ``points`` (n, 2) lie in one of ``triangles`` (m, 3, 2)."""
    o, e1, e2 = triangles[:, 0], triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0]
    det = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    keep = np.abs(det) > 1e-14
    o, e1, e2, det = o[keep], e1[keep], e2[keep], det[keep]
    d = points[:, None, :] - o[None]
    s = (d[..., 0] * e2[:, 1] - d[..., 1] * e2[:, 0]) / det
    t = (e1[:, 0] * d[..., 1] - e1[:, 1] * d[..., 0]) / det
    return np.any((s >= -EDGE_TOL) & (t >= -EDGE_TOL) & (s + t <= 1 + EDGE_TOL), axis=1)


def _on_plane(origin: np.ndarray, direction: np.ndarray, normal: np.ndarray, point: np.ndarray) -> np.ndarray:
    """Where the ray ``origin + t direction`` meets the plane through ``point`` with ``normal``."""
    return origin + direction * float((point - origin) @ normal) / float(direction @ normal)


def _squeeze(index: int, faces, roll: float, offset: np.ndarray, width: float) -> Squeeze:
    """The squeeze of one facet pair at one fingertip roll and in-plane offset."""
    tools = [_tool(n, p + offset, roll) for n, p, _t in faces]
    grasps = tuple(Grasp(f"squeeze_{index}_{end}", "any", tool, 0.0) for end, tool in zip("ab", tools))
    normals = np.array([n for n, _p, _t in faces])
    points = np.array([p + offset for _n, p, _t in faces])
    return Squeeze(grasps, normals, points, round(width, 9), np.round(offset, 9))


def _tool(normal: np.ndarray, point: np.ndarray, roll: float) -> np.ndarray:
    """Tool frame (4, 4) whose closed fingertip front is centred on ``point``, approaching
    along ``-normal``; tool z is the face direction nearest the part frame's z (or x), turned
    by ``roll`` about the approach."""
    x = -normal
    z0, y0 = across_axes(x)
    z = math.cos(roll) * z0 + math.sin(roll) * y0
    tool = np.eye(4)
    tool[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    tool[:3, 3] = point - x * fingertip_front()[0]
    return tool


def pressed(grasp: Grasp, depth: float) -> Grasp:
    """The grasp with its tool pushed ``depth`` (m) into the face along its approach."""
    tool = np.array(grasp.tool_in_part, dtype=float)
    tool[:3, 3] += tool[:3, 0] * depth
    return Grasp(grasp.name, grasp.arm, tool, grasp.width)


def squeeze_force_n(mass: float, mu: float, safety: float = SAFETY) -> float:
    """Force (N) each gripper presses with so that two contacts of friction ``mu`` carry
    ``safety`` times the weight of ``mass`` (kg): ``safety m g / (2 mu)``."""
    return safety * mass * GRAVITY / (2.0 * mu)


def contact_jacobian(kin, q: np.ndarray, step: float = 1e-6) -> np.ndarray:
    """Position Jacobian (3, 7) of the closed fingertip front's centre in torso_lift_link."""
    front = np.eye(4)
    front[0, 3] = fingertip_front()[0]
    origin = (kin.fk(q) @ front)[:3, 3]
    columns = []
    for k in range(7):
        dq = np.array(q, dtype=float)
        dq[k] += step
        columns.append(((kin.fk(dq) @ front)[:3, 3] - origin) / step)
    return np.column_stack(columns)


def joint_torques(kin, q: np.ndarray, force: np.ndarray) -> np.ndarray:
    """Joint torques (7,) N m that press ``force`` (3,) N, torso frame, at the fingertip front."""
    return contact_jacobian(kin, q).T @ np.asarray(force, dtype=float)


def effort_limits(kin) -> np.ndarray:
    """URDF effort limits (7,) N m of the arm's joints (reference 1.3: 30, and 10 at the wrist)."""
    return np.array([robot_model.joint_limits(name).effort for name in kin.joint_names])


def squeeze_depth_m(kin, q: np.ndarray, axis: np.ndarray, force: float, gains) -> float:
    """Depth (m) into the face along ``axis`` (3,) torso frame, the inward normal, at which the
    arm's position controller (joint stiffness ``gains`` (7,) N m/rad) presses with ``force`` N:
    ``force * a^T J K^-1 J^T a``."""
    jac = contact_jacobian(kin, q)
    along = jac.T @ np.asarray(axis, dtype=float)
    return float(force * along @ (along / np.asarray(gains, dtype=float)))


def squeeze_carries(squeeze: Squeeze, mass: float, mu: float, rotations: np.ndarray) -> bool:
    """True if the squeeze holds the part at every world rotation (M, 3, 3) of its carry.

    Friction carries the weight at the force of :func:`squeeze_force_n`. About the squeeze
    axis the weight has the lever of the axis's offset from the centre of mass, which the pads'
    torsion (:func:`torsion_capacity_nm`, over :data:`SAFETY`) must resist, and the centre of
    mass must not sit above the axis (it would topple at the first jolt: measured in ODE with
    the leg's centre of mass 4 cm above it); below it the part hangs and swings back.
    """
    carry = SqueezeCarry.of(squeeze.normals[0], squeeze.offset, mass, mu)
    return all(carry.holds(r) for r in np.asarray(rotations, dtype=float).reshape(-1, 3, 3))


@dataclass(frozen=True, eq=False)
class SqueezeCarry:
    """The verdict of :func:`squeeze_carries` at one pose, its constants computed once (the
    planners ask it at every pose of a path: a few float operations, ~5 us).

    ``axis`` (3,): the squeeze axis (part frame); ``offset`` (3,): the axis's offset from the
    centre of mass across it (part frame, m); ``weight`` (N); ``allowed`` (N m): the torque
    about the axis the pads resist over :data:`SAFETY`.
    """

    axis: np.ndarray
    offset: np.ndarray
    weight: float
    allowed: float

    @classmethod
    def of(cls, axis: np.ndarray, offset: np.ndarray, mass: float, mu: float) -> SqueezeCarry:
        force = squeeze_force_n(mass, mu)
        axis, offset = np.asarray(axis, dtype=float), np.asarray(offset, dtype=float)
        return cls(axis, offset, mass * GRAVITY, torsion_capacity_nm(force, mu) / SAFETY)

    def holds(self, rotation: np.ndarray) -> bool:
        """True if the squeeze holds the part at world rotation (3, 3)."""
        com_from_axis = -(rotation @ self.offset)
        lever = abs(np.cross(com_from_axis, [0.0, 0.0, -1.0]) @ (rotation @ self.axis))
        return not (self.weight * lever > self.allowed or com_from_axis[2] > TOPPLE_HEIGHT_M)

    def __call__(self, rotation: np.ndarray, _translation=None) -> bool:
        """:meth:`holds`, with OMPL's validity arguments (rotation (3, 3), translation (3,))."""
        return self.holds(rotation)

    def first_slip(self, poses: np.ndarray) -> int | None:
        """Index of the first part pose (N, 4, 4) at which the squeeze does not hold, or None."""
        return next((k for k, pose in enumerate(np.asarray(poses)) if not self.holds(pose[:3, :3])), None)


def pad_tool(pad, depth: float = 0.0) -> np.ndarray:
    """Tool frame (4, 4, part frame) whose closed fingertip front is centred on a task's pad
    (:class:`pr2_assembly.model.squeeze_hold.Pad`), pushed ``depth`` (m) into its face: tool x
    along ``-normal``, tool z along the pad's ``along``."""
    x = -np.asarray(pad.normal, dtype=float)
    z = np.asarray(pad.along, dtype=float)
    tool = np.eye(4)
    tool[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    tool[:3, 3] = np.asarray(pad.point, dtype=float) + x * (depth - fingertip_front()[0])
    return tool


def pad_of(grasp: Grasp):
    """The task pad (:class:`~pr2_assembly.model.squeeze_hold.Pad`) of a squeeze's unpressed
    closed-gripper grasp: the inverse of :func:`pad_tool`."""
    tool = np.asarray(grasp.tool_in_part, dtype=float)
    point = tool[:3, 3] + tool[:3, 0] * fingertip_front()[0]
    return Pad(point, -tool[:3, 0].copy(), tool[:3, 2].copy())


def squeeze_grasps(hold) -> dict:
    """Side -> the pressed closed-gripper :class:`Grasp` (width 0) of a task's squeeze hold."""
    return {
        side: Grasp(f"{hold.name}_{side}", side, pad_tool(hold.pad(side), hold.depth_m), 0.0)
        for side in ("right", "left")
    }
