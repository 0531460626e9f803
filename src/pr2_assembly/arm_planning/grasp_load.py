"""Will one gripper hold a part? The simulator's grasp model (:mod:`sim_grasp`), without ODE.

The contact patch is found as the simulator finds it: rays cast across the gap from both finger
pads (the URDF tip boxes at the grasp width), on a 7 x 3 grid over the pads, keep the points
where both rays meet the part. What two pads squeezed with force ``F`` (friction ``mu``) hold
about the patch centre, tool frame (x approach, y closing, z along the pads):

- friction, limit surface as an ellipse: ``hypot(|F_x, F_z| / (2 mu F), |T_y| / (2 mu F r_eff))``
  with ``r_eff = sqrt((L_x^2 + L_z^2) / 12)``;
- tilt out of the pads: ``|T_x| / (F L_z)`` and ``|T_z| / (F L_x)``.

The largest ratio is the utilisation (> 1 slips). The load is what the gripper applies to the
part, ``m (a - g)`` at the centre of mass of its solid (an open CAD export closed first, as the
simulator weighs it), so a carry's accelerations count as well as gravity; along a carry also
the torque that turns the part, ``I alpha + omega x I omega`` (a long panel turned in hand).
Units: m, kg, N, s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from pr2_assembly.model import work_clock
from pr2_assembly.model.geometry import invert
from pr2_assembly.model.solids import solid_centre_of_mass
from pr2_assembly.robot import robot_model
from pr2_assembly.robot.arm_collision import gripper_links_in_tool
from pr2_assembly.robot.gripper import open_width, ray_hits

GRAVITY = 9.81
GRIPPER_SQUEEZE_N = 50.0
"""Squeeze force of a closing PR2 gripper: the ``max_effort`` the planner commands, N."""
GRIPPER_FRICTION = 1.0
"""Pad friction coefficient (the simulator's ``SimSettings.pad_mu``)."""
HOLD_MARGIN = 0.8
"""Largest static load ratio accepted for one arm (headroom for the accelerations of the carry)."""
MAX_CARRY_UTILISATION = 0.9
"""Largest load ratio accepted along a timed one-arm carry (gravity and accelerations)."""
PROBE_SAMPLES = (7, 3)
"""Rays along tool x and tool z over one pad (as :data:`sim_grasp.PROBE_SAMPLES`)."""
RAY_MARGIN_M = 0.004


@dataclass(frozen=True)
class Patch:
    """Contact patch, tool frame: centre (3,) m and extents ``lx`` (along x), ``lz`` (along z) m."""

    centre: np.ndarray
    lx: float
    lz: float


def pad_faces(gap: float) -> tuple[float, float, float, float, float, float]:
    """(x0, x1, z0, z1, y_left, y_right): overlap of the two tip pads and their inner faces (m)."""
    in_tool = gripper_links_in_tool(gap)
    faces = {}
    for side in ("l", "r"):
        link = f"r_gripper_{side}_finger_tip_link"
        (box,) = robot_model.collision_primitives(link)
        frame = in_tool[link] @ box.origin
        half = np.abs(frame[:3, :3]) @ (np.asarray(box.size) / 2.0)
        faces[side] = (frame[:3, 3] - half, frame[:3, 3] + half)
    (lo_l, hi_l), (lo_r, hi_r) = faces["l"], faces["r"]
    x0, x1 = max(lo_l[0], lo_r[0]), min(hi_l[0], hi_r[0])
    z0, z1 = max(lo_l[2], lo_r[2]), min(hi_l[2], hi_r[2])
    return float(x0), float(x1), float(z0), float(z1), float(lo_l[1]), float(hi_r[1])


def _first_distance(triangles, origin, direction) -> float | None:
    distances, _ = ray_hits(triangles, origin, direction)
    return float(distances.min()) if len(distances) else None


_PATCHES = work_clock.memo("grasp_load.patches")
_PATCH_CACHE_SIZE = 4096


def contact_patch(mesh, grasp) -> Patch | None:
    """Where the pads of ``grasp`` meet the part, probed as the simulator does when the gripper,
    opened for the approach, starts to close.

    Cached by the mesh's content and the grasp's frame and width (all the probe depends on):
    base planning asks again for every candidate station, 578 times for a six-part shelf."""
    tool = np.asarray(grasp.tool_in_part, dtype=float)
    key = (hash(mesh), len(mesh.vertices), len(mesh.faces), tool.tobytes(), open_width(grasp))
    if key in _PATCHES:  # a cached None (no patch) is an answer too
        try:
            return _PATCHES[key]
        except KeyError:  # another thread cleared the cache between the test and the read
            pass
    if len(_PATCHES) >= _PATCH_CACHE_SIZE:
        _PATCHES.clear()
    patch = _PATCHES[key] = _probe_patch(mesh, grasp)
    return patch


def _probe_patch(mesh, grasp) -> Patch | None:
    x0, x1, z0, z1, y_left, y_right = pad_faces(open_width(grasp))
    tool = grasp.tool_in_part
    triangles = np.asarray(mesh.triangles)
    down, up = -tool[:3, 1], tool[:3, 1]
    hits = []
    for x in np.linspace(x0, x1, PROBE_SAMPLES[0]):
        for z in np.linspace(z0, z1, PROBE_SAMPLES[1]):
            top = _first_distance(triangles, tool[:3, :3] @ (x, y_left + RAY_MARGIN_M, z) + tool[:3, 3], down)
            low = _first_distance(triangles, tool[:3, :3] @ (x, y_right - RAY_MARGIN_M, z) + tool[:3, 3], up)
            if top is not None and low is not None:
                hits.append((x, z, y_left + RAY_MARGIN_M - top, y_right - RAY_MARGIN_M + low))
    if not hits:
        return None
    h = np.asarray(hits)
    dx, dz = (x1 - x0) / (2 * (PROBE_SAMPLES[0] - 1)), (z1 - z0) / (2 * (PROBE_SAMPLES[1] - 1))
    lo_x, hi_x = max(x0, h[:, 0].min() - dx), min(x1, h[:, 0].max() + dx)
    lo_z, hi_z = max(z0, h[:, 1].min() - dz), min(z1, h[:, 1].max() + dz)
    centre = np.array([(lo_x + hi_x) / 2.0, (h[:, 2].max() + h[:, 3].min()) / 2.0, (lo_z + hi_z) / 2.0])
    centre.flags.writeable = False  # shared by every caller of the cache
    return Patch(centre, float(hi_x - lo_x), float(hi_z - lo_z))


def utilisation(patch: Patch, wrench, squeeze_n: float = GRIPPER_SQUEEZE_N, mu: float = GRIPPER_FRICTION):
    """Load ratios (M,) of tool-frame wrenches (M, 6) ``(Fx, Fy, Fz, Tx, Ty, Tz)`` about the patch."""
    w = np.abs(np.atleast_2d(wrench))
    force = 2.0 * mu * squeeze_n
    r_eff = math.sqrt((patch.lx**2 + patch.lz**2) / 12.0)
    friction = np.hypot(np.hypot(w[:, 0], w[:, 2]) / force, w[:, 4] / (force * r_eff))
    tilt = np.maximum(w[:, 3] / (squeeze_n * patch.lz), w[:, 5] / (squeeze_n * patch.lx))
    return np.maximum(friction, tilt)


def load_wrench(part, grasp, patch: Patch, tool_rotations, accelerations=None, torques=None) -> np.ndarray:
    """Wrenches (M, 6) the gripper applies to the part, about the patch centre in tool axes.

    Parameters
    ----------
    tool_rotations : (M, 3, 3) array_like
        World rotations of the tool frame.
    accelerations : (M, 3) array_like, optional
        World accelerations of the part's centre of mass (m/s^2); default at rest.
    torques : (M, 3) array_like, optional
        World torques (N m) about the centre of mass that turn the part; default none.
    """
    rotations = np.asarray(tool_rotations, dtype=float).reshape(-1, 3, 3)
    acc = np.zeros((len(rotations), 3)) if accelerations is None else np.asarray(accelerations, float)
    force_world = part.mass * (acc - np.array([0.0, 0.0, -GRAVITY]))
    force = np.einsum("mji,mj->mi", rotations, force_world)
    com_in_tool = (invert(grasp.tool_in_part) @ np.append(solid_centre_of_mass(part.mesh), 1.0))[:3]
    torque = np.cross((com_in_tool - patch.centre)[None, :], force)
    if torques is not None:
        torque = torque + np.einsum("mji,mj->mi", rotations, np.asarray(torques, dtype=float))
    return np.hstack([force, torque])


def unit_inertia(mesh) -> np.ndarray:
    """Inertia (3, 3) per kilogram (m^2) about the centre of mass, mesh axes: of the solid the
    mesh bounds, or of its convex hull for an open export (the bound the planner can trust)."""
    solid = mesh if mesh.is_volume else mesh.convex_hull
    return np.asarray(solid.moment_inertia, dtype=float) / float(solid.mass)


def turning_torques(part, grasp, tool_rotations, dt: float) -> np.ndarray:
    """World torques (M, 3), N m, that turn the part held in ``grasp`` as the tool turns through
    ``tool_rotations`` (M, 3, 3) sampled every ``dt`` s: ``I alpha + omega x I omega`` (central
    differences; zero at both ends, where a timed segment is at rest)."""
    rotations = np.asarray(tool_rotations, dtype=float) @ invert(grasp.tool_in_part)[:3, :3]
    steps = Rotation.from_matrix(rotations[1:] @ np.swapaxes(rotations[:-1], 1, 2)).as_rotvec() / dt
    omega, alpha = np.zeros((len(rotations), 3)), np.zeros((len(rotations), 3))
    omega[1:-1] = 0.5 * (steps[1:] + steps[:-1])
    alpha[1:-1] = (steps[1:] - steps[:-1]) / dt
    inertia = part.mass * rotations @ unit_inertia(part.mesh) @ np.swapaxes(rotations, 1, 2)
    spin = np.einsum("mij,mj->mi", inertia, omega)
    return np.einsum("mij,mj->mi", inertia, alpha) + np.cross(omega, spin)


def grasp_utilisation(part, grasp, orientations=None, squeeze_n: float = GRIPPER_SQUEEZE_N) -> float:
    """Largest static load ratio of one gripper holding the part (> 1 slips), worst orientation.

    Parameters
    ----------
    orientations : (M, 3, 3) array_like, optional
        World rotations of the part; default: its initial and goal orientations.
    """
    patch = contact_patch(part.mesh, grasp)
    if patch is None:
        return math.inf
    if orientations is None:
        orientations = np.stack([part.initial[:3, :3], part.goal[:3, :3]])
    tools = np.asarray(orientations) @ grasp.tool_in_part[:3, :3]
    return float(np.max(utilisation(patch, load_wrench(part, grasp, patch, tools), squeeze_n)))


def one_arm_can_hold(part, grasp, orientations=None) -> bool:
    """True if one gripper holds the part over the orientations with :data:`HOLD_MARGIN` to spare."""
    return grasp_utilisation(part, grasp, orientations) <= HOLD_MARGIN


def carry_utilisation(part, grasp, times, tool_poses) -> float:
    """Largest load ratio along a timed carry: gravity, the accelerations of the part and the
    torques that turn it.

    Parameters
    ----------
    times : (M,) array_like
        Uniformly spaced sample times (s), M >= 3.
    tool_poses : (M, 4, 4) array_like
        World poses of the holding tool frame at those times.
    """
    patch = contact_patch(part.mesh, grasp)
    if patch is None:
        return math.inf
    poses = np.asarray(tool_poses, dtype=float)
    acc, dt = _com_accelerations(part, poses @ invert(grasp.tool_in_part), times)
    torques = turning_torques(part, grasp, poses[:, :3, :3], dt)
    wrench = load_wrench(part, grasp, patch, poses[:, :3, :3], acc, torques)
    return float(np.max(utilisation(patch, wrench)))


def pair_utilisation(part, grasps: dict, orientations=None) -> float:
    """Largest static load ratio of either gripper when two hold the part (> 1 slips).

    The weight is shared by the lever rule along the line between the two contact patches (a
    beam on two supports: each gripper carries the share of the weight its patch is nearer to),
    and the moment of the weight about that line, which no force on it can balance, is split
    equally between the two grippers as torques about their patches.

    Parameters
    ----------
    grasps : dict
        Side -> Grasp of the two arms.
    orientations : (M, 3, 3) array_like, optional
        World rotations of the part; default: its initial and goal orientations.
    """
    held = [(g, contact_patch(part.mesh, g)) for g in grasps.values()]
    if len(held) != 2 or any(patch is None for _g, patch in held):
        return math.inf
    if orientations is None:
        orientations = np.stack([part.initial[:3, :3], part.goal[:3, :3]])
    rotations = np.asarray(orientations, dtype=float).reshape(-1, 3, 3)
    forces = np.tile(part.mass * GRAVITY * np.array([0.0, 0.0, 1.0]), (len(rotations), 1))
    return _pair_load(part, held, rotations, forces, np.zeros_like(forces))


def pair_carry_utilisation(part, grasps: dict, times, part_poses) -> float:
    """Largest load ratio of either gripper along a timed two-arm carry: gravity, the part's
    accelerations and the torques that turn it, shared as :func:`pair_utilisation` shares the
    weight (the turning torque split equally, as the moment about the line between the patches).

    Parameters
    ----------
    grasps : dict
        Side -> Grasp of the two arms.
    times : (M,) array_like
        Uniformly spaced sample times (s), M >= 3.
    part_poses : (M, 4, 4) array_like
        World poses of the part at those times.
    """
    held = [(g, contact_patch(part.mesh, g)) for g in grasps.values()]
    if len(held) != 2 or any(patch is None for _g, patch in held):
        return math.inf
    poses = np.asarray(part_poses, dtype=float)
    acc, dt = _com_accelerations(part, poses, times)
    forces = part.mass * (acc - np.array([0.0, 0.0, -GRAVITY]))
    any_grasp = held[0][0]
    torques = turning_torques(part, any_grasp, poses[:, :3, :3] @ any_grasp.tool_in_part[:3, :3], dt)
    return _pair_load(part, held, poses[:, :3, :3], forces, torques)


def _com_accelerations(part, part_poses: np.ndarray, times) -> tuple[np.ndarray, float]:
    """World accelerations (M, 3) of the solid's centre of mass at uniformly spaced ``times``
    (central differences; zero at both ends, where a timed segment is at rest) and the step (s)."""
    com = (part_poses @ np.append(solid_centre_of_mass(part.mesh), 1.0))[:, :3]
    dt = float(times[1] - times[0])
    acc = np.zeros_like(com)
    acc[1:-1] = (com[2:] - 2.0 * com[1:-1] + com[:-2]) / dt**2
    return acc, dt


def _pair_load(part, held, rotations: np.ndarray, forces: np.ndarray, torques: np.ndarray) -> float:
    """Worst utilisation of two grippers whose patches share the world ``forces`` (M, 3) by the
    lever rule along the line between them, and split equally the moment of the force about that
    line plus the turning ``torques`` (M, 3), at the part's world ``rotations`` (M, 3, 3)."""
    worst = 0.0
    com_in_part = np.asarray(part.mesh.center_mass)
    for rotation, force, turning in zip(rotations, forces, torques):
        centres = [rotation @ (g.tool_in_part[:3, :3] @ p.centre + g.tool_in_part[:3, 3]) for g, p in held]
        com = rotation @ com_in_part
        span = centres[1] - centres[0]
        t = float(np.clip((com - centres[0]) @ span / max(span @ span, 1e-12), 0.0, 1.0))
        torque = 0.5 * (np.cross(com - (centres[0] + t * span), force) + turning)
        for (grasp, patch), share in zip(held, (1.0 - t, t)):
            tool = rotation @ grasp.tool_in_part[:3, :3]
            wrench = np.hstack([tool.T @ (share * force), tool.T @ torque])
            worst = max(worst, float(utilisation(patch, wrench)[0]))
    return worst


def pair_can_hold(part, grasps: dict, orientations=None) -> bool:
    """True if two grippers hold the part over the orientations with :data:`HOLD_MARGIN` to spare."""
    return pair_utilisation(part, grasps, orientations) <= HOLD_MARGIN
