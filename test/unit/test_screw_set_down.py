"""A screwed part set down short of its target turns along its thread as it slides in
(object_planning/object_lines.py: ``Lines.insert`` with a ``screw``; issue 27, scale 1).

The set-down shortcut (a leg screwed in along the table, set down out of its thread) returns
lines whose hover pose is not the target; the insert ignored the screw turn there, so with
``turn_threads`` the part slid straight in. Now the drop stays straight and the slide along
the axis turns at the thread's pitch, arriving exactly at the goal without a jump."""

from __future__ import annotations

import math
from dataclasses import replace
from itertools import pairwise

import numpy as np

from pr2_assembly.object_planning.object_lines import Lines, shifted
from pr2_assembly.object_planning.scale import WAYPOINT_STEP_M
from pr2_assembly.object_planning.screw_turn import TURN_STEP_RAD, ScrewTurn

PITCH_M = 0.002


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    """The rotation (rad) between two poses."""
    cos = (np.trace(a[:3, :3].T @ b[:3, :3]) - 1) / 2
    return math.acos(max(-1.0, min(1.0, cos)))


def _set_down_lines() -> Lines:
    target = shifted(np.eye(4), (0.5, 0.0, 0.8))
    hover = shifted(target, (-0.03, 0.0, 0.0))  # 3 cm back along the thread (approach +x)
    pre_insert = shifted(hover, (0.0, 0.0, 0.05))  # set down from 5 cm above
    screw = ScrewTurn(target[:3, 3].copy(), np.array([1.0, 0.0, 0.0]), PITCH_M)
    return Lines(pre_insert, pre_insert, pre_insert, hover, target, screw=screw)


def test_a_screwed_part_set_down_short_turns_as_it_slides_in():
    lines = _set_down_lines()
    poses = lines.insert()
    assert poses[0] is lines.pre_insert and np.allclose(poses[-1], lines.target, atol=1e-12)
    drop = [p for p in poses if p[2, 3] > lines.target[2, 3] + 1e-9]
    assert drop and all(_angle(p, np.eye(4)) < 1e-12 for p in drop)  # straight down, unturned
    slide = poses[len(drop) :]
    assert np.allclose(slide[0], lines.hover)  # the slide starts where the part was set down
    for pose in slide:  # on the axis, turned by the screw's angle for its distance to the goal
        back = lines.target[0, 3] - pose[0, 3]
        assert np.allclose(pose[1:3, 3], lines.target[1:3, 3], atol=1e-9) and back >= -1e-12
    last_cm = [p for p in slide if lines.target[0, 3] - p[0, 3] <= lines.screw.length_m + 1e-9]
    assert sum(_angle(a, b) for a, b in pairwise(last_cm)) > math.pi  # it turns (5 turns)
    for a, b in pairwise(poses):  # no jump anywhere
        assert np.linalg.norm(b[:3, 3] - a[:3, 3]) <= WAYPOINT_STEP_M + 1e-9
        assert _angle(a, b) <= TURN_STEP_RAD + 1e-9


def test_without_a_screw_the_set_down_slide_is_straight():
    lines = replace(_set_down_lines(), screw=None)
    assert all(_angle(p, np.eye(4)) < 1e-12 for p in lines.insert())
