"""The reach filter of a step's carriers at many stations, with the station-free part done once.

:meth:`pr2_assembly.object_planning.Carrier.planning_filter` and ``Carrier.filter(...).pose_ok``
build a :class:`~pr2_assembly.object_planning.reachability.CarryFilter` (the torso pose, its
inverse, each arm's wrist centre in the part frame) for every candidate station and carrier, and
carry each of the step's fixed part poses to the wrist centre in the world again each time. A
base plan asks them for thousands of candidate stations a step (the 8-board shelf's failing
step: 215,804 filters, about a fifth of its time). The wrist centres in the world depend only on
the part pose and the grasp, so they are computed once a step; a station then costs one torso
pose and the bin look-ups. The arithmetic is the filter's own, in its order: the same answers.

A station's torso inverse is computed once for all its carriers (it was computed again for each:
a third of the filter's time on the 32-board shelf), and each carrier's verdict at a station and
margin is remembered (``memo``, shared by a step's searches: its passes ask the same stations at
0.03 m, then at every margin of :data:`PLANNING_MARGINS_M` from 0.03 m down).
Poses are 4x4 world arrays; units m.
"""

from __future__ import annotations

import itertools
import math
from functools import lru_cache

import numpy as np

from pr2_assembly.model import Task
from pr2_assembly.model.geometry import invert
from pr2_assembly.object_planning import BIN_M, PLANNING_MARGINS_M, wrist_reach
from pr2_assembly.robot.base import torso_in_footprint
from pr2_assembly.robot.gripper import torso_pose

TWO_PI = 2.0 * math.pi  # as the filter's grid (object_planning.reachability) measures the pan


class WristBound:
    """For carriers (each with ``grasps``: side -> Grasp) and fixed part poses (K, 4, 4)."""

    def __init__(self, carriers, fixed: np.ndarray, memo: dict | None = None, keys=None):
        self.centres = [
            [(side, _centres(side, grasp, fixed)) for side, grasp in c.grasps.items()] for c in carriers
        ]
        self.memo = {} if memo is None else memo
        # what a verdict is remembered under: the carrier's grasps and the fixed poses (a memo
        # shared by searches of other carrier lists or other lines must not mix them up)
        shape = np.ascontiguousarray(fixed, dtype=float).tobytes()
        self.keys = [(shape, k) for k in (keys if keys is not None else range(len(carriers)))]
        self._torso: tuple | None = None  # (station key, world to torso (4, 4)) of the last station

    def passes(self, station: Task, index: int, margin_m: float | None) -> bool:
        """``carriers[index].filter(station, margin_m)`` passes every fixed pose; with
        ``margin_m`` None, ``planning_filter(station, fixed) is not None`` (some margin of
        :data:`PLANNING_MARGINS_M` passes them all)."""
        where = (
            np.asarray(station.robot.base_pose, dtype=float).tobytes(),
            float(station.robot.torso_height),
        )
        if self._torso is None or self._torso[0] != where:
            self._torso = (where, invert(torso_pose(station)))
        margins = PLANNING_MARGINS_M if margin_m is None else (margin_m,)
        return any(self._remembered(where, index, margin) for margin in margins)

    def may_pass(self, stations) -> np.ndarray:
        """(M,) bool over ``stations`` (RobotSetup): False where surely no carrier passes
        :meth:`passes` at any margin. A wrist centre passes only in a reachable bin of its
        arm's margin-0 grid (the largest set) within the shoulder pan's range: the filter's
        own test (:meth:`WristReach.contains_relative`), with every bin grown by one in rho,
        z and theta and the pan range by a bin at each end, so rounding in this vectorised
        arithmetic cannot turn a pass into a fail. A failing station search of the 16-board
        shelf asked 1,100 candidates near the step and 275 standing clear, and 3 passed the
        filter (the (rho, z) rows alone, without the pan, kept most of the 275)."""
        if not stations:  # np.stack of none raises
            return np.zeros(0, dtype=bool)
        poses = np.stack([np.asarray(s.base_pose, dtype=float) for s in stations])
        yaws = np.arctan2(poses[:, 1, 0], poses[:, 0, 0])  # the torso turns with the base only
        heights = np.array([float(s.torso_height) for s in stations])
        shoulders = {}
        for side in {side for carrier in self.centres for side, _ in carrier}:
            shoulders[side] = np.empty((len(stations), 3))
            for height in set(heights.tolist()):
                at = heights == height
                shoulders[side][at] = (poses[at] @ _shoulder_in_footprint(side, height))[:, :3]
        found = np.zeros(len(stations), dtype=bool)
        for carrier in self.centres:
            inside = ~found
            for side, centres in carrier:
                for centre in centres:
                    inside &= _in_cells(side, centre - shoulders[side], yaws)
            found |= inside
        return found

    def _remembered(self, where: tuple, index: int, margin: float) -> bool:
        key = ("wrist", where, self.keys[index], float(margin))
        if key not in self.memo:
            self.memo[key] = self._all_in(self._torso[1], index, margin)
        return self.memo[key]

    def _all_in(self, world_to_torso: np.ndarray, index: int, margin: float) -> bool:
        rotation = world_to_torso[:3, :3]
        for side, centres in self.centres[index]:
            reach = wrist_reach(side, margin)
            offset = world_to_torso[:3, 3] - reach.shoulder
            for centre in centres:
                x, y, z = (rotation @ centre + offset).tolist()
                if not reach.contains_relative(x, y, z):
                    return False
        return True


@lru_cache(maxsize=32)
def _shoulder_in_footprint(side: str, torso_height: float) -> np.ndarray:
    """The arm's shoulder-pan origin (4,) in base_footprint at ``torso_height`` (m). Read-only."""
    shoulder = torso_in_footprint(torso_height) @ np.append(wrist_reach(side, 0.0).shoulder, 1.0)
    shoulder.flags.writeable = False
    return shoulder


@lru_cache(maxsize=64)
def shoulders_in_footprint(torso_height: float) -> np.ndarray:
    """Homogeneous shoulder-pan origins (4, 2) of the right and left arm in base_footprint at
    ``torso_height`` (m), from :func:`_shoulder_in_footprint` (one source for the reach bounds).
    Cached per torso height (a handful of them): the URDF walk cost more than the bound it
    serves. Read-only."""
    shoulders = np.stack([_shoulder_in_footprint(side, torso_height) for side in ("right", "left")], axis=1)
    shoulders.flags.writeable = False
    return shoulders


@lru_cache(maxsize=2)
def _cells(side: str) -> np.ndarray:
    """(n_rho, n_z, 2 T + 1) int prefix counts along theta, twice round (T theta bins), of the
    arm's margin-0 grid grown by one bin in rho, z and theta (theta round the circle). Read-only."""
    reach = wrist_reach(side, 0.0)
    bins = np.diff(reach.counts, axis=-1) > 0  # (n_rho, n_z, T) reachable bins
    padded = np.pad(bins, ((1, 1), (1, 1), (0, 0)))
    grown = np.zeros_like(padded)
    for di, dk, dt in itertools.product((-1, 0, 1), repeat=3):
        grown |= np.roll(padded, (di, dk, dt), axis=(0, 1, 2))
    twice = np.concatenate([grown[1:-1, 1:-1], grown[1:-1, 1:-1]], axis=-1)
    # int16: a count is at most 2 T + 1 (513); a 62 MB int32 pair of grids a process was 4x the filter's
    counts = np.zeros((*twice.shape[:2], twice.shape[2] + 1), dtype=np.int16)
    counts[..., 1:] = np.cumsum(twice, axis=-1)
    counts.flags.writeable = False
    return counts


def _in_cells(side: str, relative: np.ndarray, yaws: np.ndarray) -> np.ndarray:
    """(M,) bool: wrist centres ``relative`` (M, 3) to the shoulder (world axes; the torso
    frame is turned by ``yaws`` (M,) rad about z) in a grown bin of :func:`_cells` within the
    pan range grown by a bin at each end (:meth:`WristReach.contains_relative`'s arithmetic)."""
    reach, counts = wrist_reach(side, 0.0), _cells(side)
    theta_bins = reach.counts.shape[-1] - 1  # the grid's THETA_BINS
    c, s = np.cos(yaws), np.sin(yaws)
    x = c * relative[:, 0] + s * relative[:, 1]  # in the torso frame
    y = -s * relative[:, 0] + c * relative[:, 1]
    i = np.floor(np.hypot(x, y) / BIN_M)
    k = np.floor((relative[:, 2] - reach.z_min) / BIN_M)
    valid = (i < counts.shape[0]) & (k >= 0) & (k < counts.shape[1])
    phi = np.arctan2(y, x)
    first = np.minimum(np.floor((phi - reach.pan_upper) % TWO_PI / TWO_PI * theta_bins), theta_bins - 1)
    span = math.floor((reach.pan_upper - reach.pan_lower) / TWO_PI * theta_bins) + 2
    # the window's end indexes the grid twice round without wrapping: the range is under a turn
    assert span + 3 <= theta_bins + 1, "pan range of a full turn: the bound's window would wrap"
    start = ((first - 1) % theta_bins).astype(int)  # a bin before the range, a bin after it
    inside = np.zeros(len(relative), dtype=bool)
    iv, kv, ends = i[valid].astype(int), k[valid].astype(int), start[valid]
    inside[valid] = counts[iv, kv, ends + span + 3] > counts[iv, kv, ends]
    return inside


def _centres(side: str, grasp, fixed: np.ndarray) -> list[np.ndarray]:
    """Wrist centres (3,) in the world of ``grasp`` at each fixed part pose (the filter's own
    products: ``rotation @ centre_in_part + translation``)."""
    tool = grasp.tool_in_part
    # asked as (side, 0.0), a key the filter's margins use too: ``wrist_reach(side)`` would be a
    # ninth key of its 8-entry cache (2 sides x 4 margins), evicting a 0.1 s grid at every call
    centre_in_part = tool[:3, 3] - wrist_reach(side, 0.0).tool_offset * tool[:3, 0]
    return [pose[:3, :3] @ centre_in_part + pose[:3, 3] for pose in fixed]
