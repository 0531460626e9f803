"""Shortcuts of a base station search that change no answer (issue 28 item 4): a station's IK
tracks stop at the first line that fails (:meth:`StepReach._both`), the rise into a carry pose
first for a part kept in hand."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from conftest import WORLDS

from pr2_assembly import task_planning
from pr2_assembly.base_planning import carry, placement
from pr2_assembly.model import RobotSetup, load_task
from pr2_assembly.object_planning import Carrier
from pr2_assembly.robot.base import planar_pose


@pytest.fixture(scope="module")
def board():
    """worlds/bookshelf's first board and its start poses."""
    task = load_task(WORLDS / "bookshelf")
    step = next(s for s in task_planning.plan(task).steps if s.part == "shelf_1")
    return task, step, {p.name: p.initial for p in task.parts}


def _stations(centre, count: int, seed: int) -> list[RobotSetup]:
    rng = np.random.default_rng(seed)
    stations = []
    for _ in range(count):
        angle, radius = rng.uniform(-np.pi, np.pi), rng.uniform(0.4, 0.9)
        xy = centre + radius * np.array([np.cos(angle), np.sin(angle)])
        torso = float(rng.choice(placement.TORSO_HEIGHTS_M))
        stations.append(RobotSetup(planar_pose(*xy, angle + np.pi + rng.uniform(-0.3, 0.3)), torso))
    return stations


@pytest.mark.parametrize("kept", [True, False])  # the pick half of a carry, or a whole step
@pytest.mark.parametrize("lift_m", [0.15, 0.9])  # a carry within reach, one far above it
def test_a_stations_tracks_stop_at_the_first_line_that_fails(board, monkeypatch, lift_m, kept):
    task, step, poses = board
    high = step.start.copy()
    high[2, 3] += lift_m
    pick = carry.halves(step, high, high)[0]
    reach = placement.StepReach(task, pick, poses=poses, kept=kept)
    first, second = (reach.insert, reach.lift) if kept else (reach.lift, reach.insert)
    asked = []
    verify = Carrier.verify
    monkeypatch.setattr(Carrier, "verify", lambda self, *a, **k: asked.append(a[1]) or verify(self, *a, **k))
    reached = 0
    for robot in _stations(step.start[:2, 3], 12, 3):
        station = replace(task, robot=robot)
        for carrier in reach.carriers:
            asked.clear()
            lift, insert = reach._both(station, carrier)
            expected = [verify(carrier, station, line).success for line in (reach.lift, reach.insert)]
            assert (lift.success and insert.success) == all(expected)
            assert asked[0] is first  # kept in hand: the rise into the carry pose first, else the lift
            followed = expected[1] if kept else expected[0]
            assert len(asked) == (2 if followed else 1)  # the second line only after the first is followed
            assert asked[-1] is (second if followed else first)
            reached += all(expected)
    assert (reached > 0) == (lift_m < 0.5)  # the high carry is reached from nowhere
