"""The last centimetre of a screw's insertion turns about its thread axis at the thread's pitch.

A part screwed to a partner by a thread (``connections: screw`` with an axis, see
:mod:`pr2_assembly.model.connections`) comes in along the axis. With ``turn_threads`` the object
planner makes its final :data:`TURN_LENGTH_M` a screw motion: at distance ``d`` (m) before the
goal the part is turned back by ``phi(d) = -(approach . axis) d 2 pi / pitch`` about the axis
(through the thread's point at the goal) and moved back by ``d`` along the approach, so it turns
by ``2 pi`` for each pitch it advances and arrives exactly at its goal. Before that, the straight
insert turns it by ``phi(TURN_LENGTH_M)`` wrapped to (-pi, pi], spread over its length, so the
path has no jump. Waypoints every :data:`TURN_STEP_RAD` of the turn. Units: m, rad; poses are
4x4 world arrays.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, replace

import numpy as np

from pr2_assembly.model.fastening import screw_axes

_LOG = logging.getLogger(__name__)
TURN_LENGTH_M = 0.01
TURN_STEP_RAD = math.radians(15.0)


@dataclass(frozen=True, eq=False)
class ScrewTurn:
    """A thread at the goal: ``point`` (3,) on its axis, unit ``axis`` (3,), signed ``pitch_m``."""

    point: np.ndarray
    axis: np.ndarray
    pitch_m: float
    length_m: float = TURN_LENGTH_M

    def angle(self, approach: np.ndarray, back_m: float) -> float:
        """Turn (rad) of the part ``back_m`` before its goal, coming in along unit ``approach``."""
        return -float(approach @ self.axis) * back_m * 2 * math.pi / self.pitch_m

    def pose(self, target: np.ndarray, approach: np.ndarray, back_m: float, angle: float) -> np.ndarray:
        """``target`` turned by ``angle`` about the axis, then moved ``back_m`` back along ``approach``."""
        turn = _about_line(self.point, self.axis, angle)
        turn[:3, 3] -= approach * back_m
        return turn @ target

    def insert(self, line: list[np.ndarray]) -> list[np.ndarray]:
        """The straight insert ``line`` (pre-insertion pose ... target) with the turn (see module)."""
        target = line[-1]
        offset = line[0][:3, 3] - target[:3, 3]
        total = float(np.linalg.norm(offset))
        if total <= 1e-9:
            return line
        approach = -offset / total
        turn_m = min(self.length_m, total)
        wrapped = math.remainder(self.angle(approach, turn_m), 2 * math.pi)
        before = []
        for pose in line:
            back = float(np.linalg.norm(pose[:3, 3] - target[:3, 3]))
            if back > turn_m + 1e-9:  # the straight part: the pre-turn spread over it
                share = (total - back) / (total - turn_m)
                before.append(self.pose(target, approach, back, wrapped * share))
        count = max(1, math.ceil(abs(self.angle(approach, turn_m)) / TURN_STEP_RAD))
        backs = [turn_m * (1 - k / count) for k in range(count + 1)]
        return before + [self.pose(target, approach, b, self.angle(approach, b)) for b in backs]


def _about_line(point: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    """4x4 rotation by ``angle`` (rad) about the line through ``point`` along unit ``axis``."""
    x, y, z = axis
    k = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
    rotation = np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * (k @ k)
    out = np.eye(4)
    out[:3, :3] = rotation
    out[:3, 3] = point - rotation @ point
    return out


def screw_turn_for(task, part: str, world_poses: dict) -> ScrewTurn | None:
    """The thread ``part`` screws into, when its partner is at its goal in ``world_poses``."""
    partners = screw_axes(task).get(part, {})
    for connection in task.contacts.threads():
        if part not in connection.parts:
            continue
        other = next(n for n in connection.parts if n != part)
        if other not in partners or not np.allclose(world_poses.get(other), task.part(other).goal, atol=1e-6):
            continue
        first = connection.parts[0]
        point, axis = connection.thread.in_world(task.part(first).goal)
        return ScrewTurn(point, axis / np.linalg.norm(axis), connection.thread.pitch_m)
    return None


def screwed_lines(probes, part: str, lines, screw: ScrewTurn | None):
    """``lines`` (:class:`.object_lines.Lines`) turning at the thread's pitch when every turned
    insert pose is free under ``probes.contact`` (the contact rules a straight insert is checked
    with), else straight (logged)."""
    if screw is None:
        return lines
    turned = replace(lines, screw=screw)
    if all(probes.contact.free(pose) for pose in turned.insert()):
        return turned
    _LOG.warning("%s: the screw turn collides; inserting straight along the axis", part)
    return lines
