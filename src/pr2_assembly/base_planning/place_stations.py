"""Where the place station of a pick, drive, place step may stand: the held part over its target.

Candidates face the yaw that keeps the part's rotation in the base from the carry pose to the
target first (the arm need not turn it), then the edges of the surface under the target, then
all round, and last stand behind a side insertion. Used by :mod:`.carry`.
Poses are 4x4 world arrays; planar poses ``(x, y, yaw)``; units m, rad.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from pr2_assembly.base_planning import placement
from pr2_assembly.base_planning.carry_height import SIDE_APPROACH_Z
from pr2_assembly.model import RobotSetup, Task
from pr2_assembly.model.plan_types import Step
from pr2_assembly.robot.base import wrap_angle

PLACE_OFFSETS_M = ((0.0, 0.0), (-0.1, 0.0), (0.0, -0.1), (0.0, 0.1), (-0.2, 0.0), (0.1, 0.0))
"""Where the held part may hover relative to the target (m, world x, y) at the place station."""
PLACE_YAW_OFFSETS_RAD = (0.0, -0.3, 0.3)
BEHIND_M = (0.3, 0.4)
"""Distances (m) behind the start of a side insertion where the held part may also hover at the
place station (tried after :data:`PLACE_OFFSETS_M`): a part carried low, beside its target's
neighbours, may need the robot to stand farther off than a part carried over them."""
ARM_TURN_COST_M = 1.0
"""Metres of drive one radian of the arm turning the held part relative to the base is worth:
a long part turned in hand sweeps far and slips on insertion, driving a little farther does not."""


def place_candidates(task: Task, step: Step, part_in_base: np.ndarray, pick: RobotSetup) -> list[RobotSetup]:
    """Stations (torso of ``pick``) that put the held part near ``step.target``: the yaw that
    keeps the part's rotation in the base from the carry pose to the target (the arm need not
    turn it) and those facing the edge of a surface under the target first, then from all
    round; each set cheapest first from ``pick``, the arm's turn of the part counted
    (:data:`ARM_TURN_COST_M`)."""
    centre = step.target[:2, 3]
    facing = [
        yaw
        for s in task.surfaces
        if s.holds(step.target[:3, 3])
        for _, yaw in placement._edge_normals(s, centre)
    ]
    ring = list(np.arange(placement.DIRECTIONS) * 2.0 * math.pi / placement.DIRECTIONS)
    kept = kept_yaw(part_in_base, step.target)
    facing = [y for y in facing if abs(wrap_angle(y - kept)) > 1e-6]  # the kept yaw once

    def cost(station: RobotSetup) -> float:
        return ARM_TURN_COST_M * arm_turn(station, part_in_base, step.target)

    groups = [_spread([kept, *facing]), _spread(ring), _spread([kept, *facing], behind(step))]
    return [
        station
        for choices in groups
        for station in placement._cheapest(
            [_holding_over(centre, part_in_base, c, pick) for c in choices], pick, cost
        )
    ]


def behind(step: Step) -> tuple[tuple[float, float], ...]:
    """Offsets (m, world x, y) :data:`BEHIND_M` back along a side insertion's horizontal
    direction (none for an approach from above: :data:`SIDE_APPROACH_Z`)."""
    approach = np.asarray(step.approach, dtype=float)
    across = float(np.linalg.norm(approach[:2]))
    if -approach[2] >= SIDE_APPROACH_Z or across < 1e-9:
        return ()
    back = -approach[:2] / across
    return tuple((round(float(d * back[0]), 6), round(float(d * back[1]), 6)) for d in BEHIND_M)


def kept_yaw(part_in_base: np.ndarray, target: np.ndarray) -> float:
    """Base yaw (rad) whose held part, at ``part_in_base`` (4, 4), comes closest in rotation to
    ``target`` (4, 4): the yaw maximising trace(Rz(yaw)^T M), M = R_target R_in_base^T."""
    m = target[:3, :3] @ part_in_base[:3, :3].T
    return math.atan2(m[1, 0] - m[0, 1], m[0, 0] + m[1, 1])


def arm_turn(station: RobotSetup, part_in_base: np.ndarray, target: np.ndarray) -> float:
    """Angle (rad) the arm turns the held part through, relative to the base, from the carry
    pose at ``station`` to ``target``: 0 when the part sits in the base as it was carried."""
    in_base = station.base_pose[:3, :3].T @ target[:3, :3]
    cos = 0.5 * (np.trace(part_in_base[:3, :3].T @ in_base) - 1.0)
    return math.acos(min(1.0, max(-1.0, cos)))


def _spread(yaws, offsets=PLACE_OFFSETS_M) -> list[tuple[float, tuple[float, float]]]:
    return list(itertools.product([y + d for y in yaws for d in PLACE_YAW_OFFSETS_RAD], offsets))


def _holding_over(centre, part_in_base: np.ndarray, choice, pick: RobotSetup) -> RobotSetup:
    """The station facing ``choice[0]`` (rad) whose held part hovers ``choice[1]`` (m) off ``centre``."""
    yaw, offset = choice
    c, s = math.cos(yaw), math.sin(yaw)
    hx, hy = part_in_base[0, 3], part_in_base[1, 3]
    xy = (centre[0] + offset[0] - (c * hx - s * hy), centre[1] + offset[1] - (s * hx + c * hy))
    return placement._station(xy, yaw, pick.torso_height)


class Remembered:
    """The items of an iterator (``carry.place_stations``: one held part's place stations),
    each found once and then replayed: the pick search asks whether a pick station's held part
    has a place station at all (the first one), and the handoff then drives to them in turn;
    each asked them from the start (the 16-board shelf: 100 searches, 81 needed). Iterating
    resumes the iterator where the last pass over it stopped."""

    def __init__(self, items):
        self._items, self._found = iter(items), []

    def __iter__(self):
        k = 0
        while True:
            if k == len(self._found):
                item = next(self._items, None)
                if item is None:
                    return
                self._found.append(item)
            yield self._found[k]
            k += 1

    def first(self):
        """The first item, or None (found once)."""
        return next(iter(self), None)
