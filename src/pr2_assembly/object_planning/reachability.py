"""Can the PR2 carry a part at a pose? A fast conservative filter and an exact IK check.

**Filter.** The PR2 arm has a spherical wrist: the wrist centre (tool position minus
``tool_offset`` times the tool x-axis) depends on the shoulder pan, shoulder lift, upper-arm roll
and elbow flex only. With the pan at zero those three joints sweep a set ``S0`` of wrist centres;
the pan turns ``S0`` about the vertical pan axis. So a wrist centre at cylindrical coordinates
``(rho, phi, z)`` about that axis is reachable iff ``(rho, phi - pan, z)`` lies in ``S0`` for some
pan inside its limits. :class:`WristReach` stores ``S0`` as a boolean grid over
``(rho, theta, z)`` bins with prefix counts along ``theta``, so a query is a few float operations
and one range count: about 2 microseconds, against ~0.5 ms for an IK query.

The grid is built from a joint grid of ``(lift, roll, elbow)`` and grown by the grid's covering
radius (each joint moves the wrist centre by at most its lever arm times the angle), so it never
rejects a reachable wrist centre; it accepts some poses that fail IK (the wrist-flex limits, the
joint coupling inside one bin). Soft joint limits are used, as by :mod:`pr2_assembly.robot.kinematics`.

**Carriers.** A :class:`Carrier` is one grasp/arm choice of the arm planner (one grasp per
arm); :func:`carriers` lists those whose filter passes at a step's fixed poses, in the arm
planner's trial order, and :meth:`Carrier.verify` runs the exact check of
:func:`pr2_assembly.arm_planning.follow_path` (IK at every pose, no branch jumps).

Frames: part poses and filter inputs are world (4x4 / rotation + translation); IK works in
``torso_lift_link``. Units: m, rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from pr2_assembly.arm_planning import (
    PathCheck,
    candidates,
    follow_path,
    held_squeeze,
    hold_carry,
    proposed_grasps,
)
from pr2_assembly.model.geometry import invert
from pr2_assembly.robot.gripper import torso_pose
from pr2_assembly.robot.kinematics import ArmKinematics

__all__ = [
    "PLANNING_MARGINS_M",
    "Carrier",
    "CarryFilter",
    "WristReach",
    "carriers",
    "squeeze_filter",
    "wrist_reach",
]

BIN_M = 0.01
THETA_BINS = 256
JOINT_STEP_RAD = 0.03
"""Joint grid step of the filter's construction (covering radius ~2 cm)."""
TWO_PI = 2.0 * math.pi


@dataclass(frozen=True, eq=False)
class WristReach:
    """Reachable wrist centres of one arm, relative to its shoulder-pan joint origin.

    Attributes
    ----------
    side : str
    shoulder : (3,) ndarray
        Shoulder-pan joint origin in torso_lift_link (m); the pan axis is torso z.
    tool_offset : float
        Wrist centre to tool point along tool x (m).
    pan_lower, pan_upper : float
        Shoulder-pan limits (rad).
    counts : (n_rho, n_z, THETA_BINS + 1) ndarray
        Prefix counts of the reachable bins along theta (``counts[..., 0] == 0``).
    z_min : float
        Lower edge of the first z bin (m).
    """

    side: str
    shoulder: np.ndarray
    tool_offset: float
    pan_lower: float
    pan_upper: float
    counts: np.ndarray
    z_min: float

    def contains(self, centre: np.ndarray) -> bool:
        """True unless the wrist centre (3,) in torso_lift_link surely is out of reach."""
        x, y, z = (float(v) for v in centre - self.shoulder)
        return self.contains_relative(x, y, z)

    def contains_relative(self, x: float, y: float, z: float) -> bool:
        """:meth:`contains` for a centre given relative to :attr:`shoulder` (floats, m)."""
        i = int(math.hypot(x, y) / BIN_M)
        k = math.floor((z - self.z_min) / BIN_M)
        n_rho, n_z, _ = self.counts.shape
        if i >= n_rho or not 0 <= k < n_z:
            return False
        row = self.counts[i, k]
        if row[THETA_BINS] == 0:
            return False
        phi = math.atan2(y, x)
        first = min(math.floor((phi - self.pan_upper) % TWO_PI / TWO_PI * THETA_BINS), THETA_BINS - 1)
        span = math.floor((self.pan_upper - self.pan_lower) / TWO_PI * THETA_BINS) + 2
        last = first + span  # inclusive; one bin extra covers the floor of the far end
        if last < THETA_BINS:
            return bool(row[last + 1] > row[first])
        return bool(row[THETA_BINS] > row[first] or row[last - THETA_BINS + 1] > 0)


def _wrist_points(kin: ArmKinematics, step: float) -> np.ndarray:
    """Wrist centres (M, 3) at pan 0, relative to the pan origin, on a (lift, roll, elbow) grid."""
    g = kin.geometry
    lo, hi = kin.lower, kin.upper
    grids = [np.linspace(lo[j], hi[j], math.ceil((hi[j] - lo[j]) / step) + 1) for j in (1, 2, 3)]
    q2, q3, q4 = grids
    c3, s3, c4, s4 = np.cos(q3)[:, None], np.sin(q3)[:, None], np.cos(q4)[None, :], np.sin(q4)[None, :]
    # Rx(q3) Ry(q4) (forearm, 0, 0) + (upper_arm, 0, 0), in the frame of the shoulder-lift link.
    ex = np.broadcast_to(g.upper_arm + g.forearm * c4, (q3.size, q4.size))
    ey, ez = g.forearm * s3 * s4, -g.forearm * c3 * s4
    points = []
    for c2, s2 in zip(np.cos(q2), np.sin(q2)):  # Ry(q2), then the lift offset along x
        points.append(np.stack([g.lift_offset + c2 * ex + s2 * ez, ey, -s2 * ex + c2 * ez], axis=-1))
    return np.concatenate(points).reshape(-1, 3)


def _covering_radius(kin: ArmKinematics, step: float) -> float:
    """Largest distance (m) of a reachable wrist centre from the nearest grid sample."""
    g = kin.geometry
    return 0.5 * step * ((g.upper_arm + g.forearm) + 2.0 * g.forearm)


def _dilate_theta(grid: np.ndarray, radius: float) -> np.ndarray:
    """Grow each rho row of the (rho, z, theta) grid by the angle a ``radius`` ball subtends."""
    out = grid.copy()
    for i in range(grid.shape[0]):
        inner = i * BIN_M - radius  # smallest rho of a sample within ``radius`` of this row
        if inner <= radius:
            out[i] = np.any(grid[i], axis=-1, keepdims=True)
            continue
        shift = math.ceil(math.asin(radius / inner) / (TWO_PI / THETA_BINS))
        for s in range(1, shift + 1):
            out[i] |= np.roll(grid[i], s, axis=-1) | np.roll(grid[i], -s, axis=-1)
    return out


def _dilate(grid: np.ndarray, axis: int, cells: int) -> np.ndarray:
    out = grid.copy()
    n = grid.shape[axis]
    for s in range(1, cells + 1):
        ahead = [slice(None)] * 3
        behind = [slice(None)] * 3
        ahead[axis], behind[axis] = slice(s, n), slice(0, n - s)
        out[tuple(behind)] |= grid[tuple(ahead)]
        out[tuple(ahead)] |= grid[tuple(behind)]
    return out


def _grow(grid: np.ndarray, radius: float) -> np.ndarray:
    """Every bin within ``radius`` (m) of a marked bin's points, in (rho, z, theta)."""
    cells = math.ceil(radius / BIN_M - 1e-9)
    return _dilate_theta(_dilate(_dilate(grid, 0, cells), 1, cells), radius)


@lru_cache(maxsize=2)
def _reachable_bins(side: str) -> tuple[np.ndarray, float]:
    """Conservative (rho, z, theta) grid of one arm's wrist centres at pan 0, and its z_min."""
    kin = ArmKinematics(side)
    points = _wrist_points(kin, JOINT_STEP_RAD)
    radius = _covering_radius(kin, JOINT_STEP_RAD)
    reach = kin.geometry.lift_offset + kin.geometry.upper_arm + kin.geometry.forearm + radius
    n_rho, n_z = math.ceil(reach / BIN_M) + 2, 2 * math.ceil(reach / BIN_M) + 4
    z_min = -(n_z // 2) * BIN_M
    theta = np.arctan2(points[:, 1], points[:, 0]) % TWO_PI
    grid = np.zeros((n_rho, n_z, THETA_BINS), dtype=bool)
    index = (
        (np.hypot(points[:, 0], points[:, 1]) / BIN_M).astype(int),
        ((points[:, 2] - z_min) / BIN_M).astype(int),
        np.minimum((theta / TWO_PI * THETA_BINS).astype(int), THETA_BINS - 1),
    )
    grid[index] = True
    return _grow(grid, radius), z_min


@lru_cache(maxsize=8)
def wrist_reach(side: str, margin_m: float = 0.0) -> WristReach:
    """The :class:`WristReach` of one arm (built once per process, ~0.2 s).

    ``margin_m`` > 0 shrinks the set: a bin is kept only if every bin within the margin is
    reachable too. That version may reject reachable poses near the boundary of the reach; the
    planner uses it to keep paths away from that boundary, as a clearance keeps them off obstacles.
    """
    kin = ArmKinematics(side)
    grid, z_min = _reachable_bins(kin.side)
    if margin_m > 0.0:
        grid = grid & ~_grow(~grid, margin_m)
    counts = np.zeros((*grid.shape[:2], THETA_BINS + 1), dtype=np.int16)
    counts[..., 1:] = np.cumsum(grid, axis=-1, dtype=np.int16)
    return WristReach(
        kin.side, kin.geometry.shoulder.copy(), kin.geometry.tool_offset,
        float(kin.lower[0]), float(kin.upper[0]), counts, z_min,
    )  # fmt: skip


class CarryFilter:
    """``filter(rotation, translation) -> bool`` for a part held with one grasp per arm.

    True unless some holding arm surely cannot put its wrist where the grasp needs it; the
    arguments are the part's world rotation (3, 3) and translation (3,), as OMPL gives them.

    Parameters
    ----------
    task : Task
        Its robot base pose and torso height place the shoulders.
    grasps : dict of str -> Grasp
        Side -> grasp (tool frame in the part frame).
    margin_m : float
        Shrink the reach by this much (m; see :func:`wrist_reach`); 0 is conservative.
    squeeze : callable or None
        ``squeeze(rotation) -> bool`` of a squeezed part (:func:`~pr2_assembly.arm_planning.
        hold_carry`): the filter also rejects an orientation at which the squeeze lets go.
    """

    def __init__(self, task, grasps: dict, margin_m: float = 0.0, squeeze=None):
        self._squeeze = squeeze
        world_to_torso = invert(torso_pose(task))
        self._rotation = world_to_torso[:3, :3]
        self._arms = []
        for side, grasp in grasps.items():
            reach = wrist_reach(side, margin_m)
            tool = grasp.tool_in_part
            centre_in_part = tool[:3, 3] - reach.tool_offset * tool[:3, 0]
            offset = world_to_torso[:3, 3] - reach.shoulder
            self._arms.append((reach, centre_in_part, offset))

    def __call__(self, rotation: np.ndarray, translation: np.ndarray) -> bool:
        if self._squeeze is not None and not self._squeeze(rotation):
            return False
        for reach, centre_in_part, offset in self._arms:
            x, y, z = (self._rotation @ (rotation @ centre_in_part + translation) + offset).tolist()
            if not reach.contains_relative(x, y, z):
                return False
        return True

    def pose_ok(self, pose: np.ndarray) -> bool:
        """The filter for a part pose (4, 4)."""
        return self(pose[:3, :3], pose[:3, 3])


PLANNING_MARGINS_M = (0.03, 0.02, 0.01, 0.0)
"""Reach margins tried for planning, widest first (see :meth:`Carrier.planning_filter`)."""


@dataclass(frozen=True, eq=False)
class Carrier:
    """One way of carrying a part: a grasp per arm (side -> Grasp), named like the arm planner's."""

    label: str
    grasps: dict
    squeeze: object = None  # a squeeze's per-pose hold (arm_planning.SqueezeCarry), None for pinches

    def filter(self, task, margin_m: float = 0.0) -> CarryFilter:
        """The :class:`CarryFilter` of these grasps (and of the squeeze's hold)."""
        return CarryFilter(task, self.grasps, margin_m, self.squeeze)

    def planning_filter(self, task, fixed) -> CarryFilter | None:
        """The filter with the widest of :data:`PLANNING_MARGINS_M` that passes all ``fixed`` poses.

        None if even the conservative filter rejects one of them (the carrier cannot work).
        """
        for margin in PLANNING_MARGINS_M:
            carry = self.filter(task, margin)
            if all(carry.pose_ok(p) for p in fixed):
                return carry
        return None

    def verify(self, task, poses: np.ndarray, current=None, exact: bool = False, accept=None) -> PathCheck:
        """:func:`follow_path` for this carrier's grasps along part poses (N, 4, 4).

        ``current``: side -> (7,) configuration of each arm before the step (default HOME);
        ``accept``: see :func:`follow_path`.
        """
        return follow_path(task, poses, self.grasps, current, exact, accept)


def _carrier(part, candidate) -> Carrier:
    """The Carrier of an arm-planner candidate; a squeeze's keeps its hold's per-pose verdict, so
    the planner's paths keep the part at orientations the squeeze holds it in."""
    hold = held_squeeze(part, candidate.grasps) if part.squeezes else None
    squeeze = None if hold is None else hold_carry(part, hold)
    return Carrier(candidate.label, dict(candidate.grasps), squeeze)


def squeeze_filter(task, part_name: str, fixed):
    """The first of a squeeze-only part's squeezes (the arm planner's order) that holds it at
    every ``fixed`` pose (a ``(rotation, translation) -> bool`` filter without the arms' reach,
    :class:`~pr2_assembly.arm_planning.SqueezeCarry`); None for any other part (the
    fallback transfer planned without the arms keeps a squeeze's hold this way)."""
    part = task.part(part_name)
    if part.grasps or not part.squeezes:
        return None
    for hold in part.squeezes:
        carry = hold_carry(part, hold)
        if carry.first_slip(np.asarray(fixed)) is None:
            return carry
    return None


def _grasp_sets(part, pose: np.ndarray):
    """The listed grasps, then proposals on the mesh (the arm planner's order); a part with
    squeezes gets no proposals (its squeezes come with the listed set: ``candidates``)."""
    if part.grasps or part.squeezes:
        yield part.grasps
    if not part.squeezes:
        yield proposed_grasps(part, pose)


def carriers(task, part_name: str, poses) -> list[Carrier]:
    """Grasp/arm choices in the arm planner's trial order whose filter passes at all ``poses``.

    Parameters
    ----------
    poses : sequence of (4, 4) ndarray
        Part poses every carrier must pass (start, lift-off, pre-insertion, target); the first
        decides which arm is tried first and, with the last, which grasps one arm can hold.
        Proposed grasps are considered only when no listed grasp passes.
    """
    part, poses = task.part(part_name), np.asarray(poses, dtype=float)
    for grasps in _grasp_sets(part, poses[0]):
        found = [_carrier(part, c) for c in candidates(task, part, grasps, poses)[0]]
        found = [c for c in found if c.planning_filter(task, poses) is not None]
        if found:
            return found
    return []
