"""A base station is taken only where the drive can end: the robot arrives with its torso at
the height it drove with and moves it there, so the station must be clear at that height too."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from pr2_assembly.base_planning import placement
from pr2_assembly.model import RobotSetup
from pr2_assembly.robot.base import planar_pose

LOW, HIGH = 0.2, 0.325


def _reach(label: str) -> SimpleNamespace:
    """A step's reach that every station reaches with ``label`` (the searches' memo included)."""
    step = SimpleNamespace(start=np.eye(4), target=np.eye(4))
    return SimpleNamespace(
        step=step, memo={}, near=lambda robot: True, label=lambda *a, **kw: label,
        may_pass=lambda stations: [True] * len(stations),
    )  # fmt: skip


class _Body:
    """A robot body that collides at x < 0.3 m with its torso low (arms under a table's lip)."""

    def __init__(self, torso_height: float, clearance: float):
        self.torso_height, self.x = torso_height, 0.0

    def set_pose(self, pose):
        self.x = float(pose[0, 3])
        return self

    def collides(self, world) -> bool:
        return self.torso_height < 0.3 and self.x < 0.3


def test_a_station_clear_only_with_the_torso_raised_is_not_driven_to(monkeypatch):
    under_lip = RobotSetup(planar_pose(0.22, -0.126, 0.0), HIGH)  # as the 16-part table's step 4
    clear = RobotSetup(planar_pose(0.5, -0.126, 0.0), HIGH)
    same_height = RobotSetup(planar_pose(0.22, 0.3, 0.0), LOW)  # the robot's own body collides
    monkeypatch.setattr(placement, "RobotBody", _Body)
    monkeypatch.setattr(placement, "candidates", lambda *a, **kw: [under_lip, same_height, clear])
    reach = _reach("right/g0")
    current = RobotSetup(planar_pose(1.0, -1.0, 1.57), LOW)
    found = placement._reachers(None, reach, current, world=None, margin=None)
    assert [robot for robot, _ in found] == [clear]


def test_a_station_at_the_current_torso_height_needs_no_second_check(monkeypatch):
    station = RobotSetup(planar_pose(0.22, -0.126, 0.0), HIGH)
    monkeypatch.setattr(placement, "RobotBody", _Body)
    monkeypatch.setattr(placement, "candidates", lambda *a, **kw: [station])
    reach = _reach("left/g1")
    current = RobotSetup(planar_pose(1.0, -1.0, 1.57), HIGH)
    assert placement._reachers(None, reach, current, world=None, margin=None) == [(station, "left/g1")]
