"""The base planner's reach filter with its station-free part done once a step gives the
carriers' own filter answers at every station (issue 28 item 4: a failing step's candidates)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import WORLDS

from pr2_assembly import task_planning
from pr2_assembly.base_planning import placement
from pr2_assembly.model import RobotSetup, load_task
from pr2_assembly.robot.base import planar_pose


@pytest.fixture(scope="module")
def reach():
    """worlds/bookshelf's first board, its listed grasps and those proposed on its mesh."""
    task = load_task(WORLDS / "bookshelf")
    step = next(s for s in task_planning.plan(task).steps if s.part == "shelf_1")
    return task, placement.StepReach(task, step, proposals=True)


def test_the_bound_answers_as_each_carriers_filter_at_random_stations(reach):
    task, found = reach
    rng = np.random.default_rng(0)
    centre = found.step.target[:2, 3]
    asked = passed = 0
    for _ in range(60):
        radius, angle = rng.uniform(0.3, 1.2), rng.uniform(-np.pi, np.pi)
        xy = centre + radius * np.array([np.cos(angle), np.sin(angle)])
        torso = float(rng.choice(placement.TORSO_HEIGHTS_M))
        robot = RobotSetup(planar_pose(*xy, angle + np.pi + rng.uniform(-0.5, 0.5)), torso)
        station = placement.replace(task, robot=robot)
        for index, carrier in enumerate(found.carriers):
            for margin in (None, placement.STATION_MARGIN_M, 0.0):
                if margin is None:
                    expected = carrier.planning_filter(station, found.fixed) is not None
                else:
                    expected = all(map(carrier.filter(station, margin).pose_ok, found.fixed))
                assert found.bound.passes(station, index, margin) == expected
                asked, passed = asked + 1, passed + expected
    assert len(found.carriers) > 2 and 0 < passed < asked  # both answers were asked
