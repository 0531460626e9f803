"""The base planner's reach filter with its station-free part done once a step gives the
carriers' own filter answers at every station (issue 28 item 4: a failing step's candidates)."""

from __future__ import annotations

from dataclasses import replace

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
        station = replace(task, robot=robot)
        for index, carrier in enumerate(found.carriers):
            for margin in (None, placement.STATION_MARGIN_M, 0.0):
                if margin is None:
                    expected = carrier.planning_filter(station, found.fixed) is not None
                else:
                    expected = all(map(carrier.filter(station, margin).pose_ok, found.fixed))
                assert found.bound.passes(station, index, margin) == expected
                asked, passed = asked + 1, passed + expected
    assert len(found.carriers) > 2 and 0 < passed < asked  # both answers were asked


def test_remembered_verdicts_shared_by_a_steps_searches_are_the_filters_own(reach):
    """One memo for the listed grasps' search and the proposals' search (as a step's station
    search shares it), stations asked twice and at the margins in both orders: every answer is
    the carrier's own filter, and the second round computes nothing new."""
    task, found = reach
    memo = {}
    searches = [placement.StepReach(task, found.step, proposals, memo=memo) for proposals in (False, True)]
    rng = np.random.default_rng(1)
    robots = [
        RobotSetup(planar_pose(*(found.step.target[:2, 3] + rng.uniform(-1.0, 1.0, 2)), rng.uniform(-3, 3)),
                   float(rng.choice(placement.TORSO_HEIGHTS_M)))
        for _ in range(25)
    ]  # fmt: skip
    for margins in ((placement.STATION_MARGIN_M, None), (None, placement.STATION_MARGIN_M)):
        before = len(memo)
        for robot in robots:
            station = replace(task, robot=robot)
            for search in searches:
                for index, carrier in enumerate(search.carriers):
                    for margin in margins:
                        if margin is None:
                            expected = carrier.planning_filter(station, search.fixed) is not None
                        else:
                            expected = all(map(carrier.filter(station, margin).pose_ok, search.fixed))
                        assert search.bound.passes(station, index, margin) == expected
        if margins[0] is None:
            assert len(memo) == before  # all remembered from the first round
    assert len(searches[1].carriers) > len(searches[0].carriers) > 0


def test_remembered_stand_checks_are_the_bodies_own():
    """:class:`placement._Stands` answers as the robot bodies it stands for, asked once or twice."""
    task = load_task(WORLDS / "island_table")
    step = task_planning.plan(task).steps[0]
    world = placement.base_world(task, {p.name: p.initial for p in task.parts})
    current = task.robot
    stations = placement.candidates(task, step, current)[::7]
    memo = {}
    stands = placement._Stands(current, world, memo)
    expected = []
    for robot in stations:
        body = placement.RobotBody(robot.torso_height, placement.STAND_CLEARANCE_M).set_pose(robot.base_pose)
        arriving = placement.RobotBody(current.torso_height, placement.DRIVE_CLEARANCE_M)
        ok = not body.collides(world) and (
            robot.torso_height == current.torso_height
            or not arriving.set_pose(robot.base_pose).collides(world)
        )
        expected.append(ok)
    assert [stands(r) for r in stations] == expected
    assert [placement._Stands(current, world, memo)(r) for r in stations] == expected
    assert len(memo) == len(stations) and True in expected and False in expected


def test_a_steps_reach_filter_fits_the_wrist_grids_cache(reach):
    """The bound's tool offsets are read from the grids the filter asks at its margins (8
    entries, 2 arms x 4 margins: the cache's size); a ninth key evicted a 0.1 s grid build."""
    from pr2_assembly.object_planning.reachability import PLANNING_MARGINS_M, wrist_reach

    task, found = reach
    wrist_reach.cache_clear()
    placement.StepReach(task, found.step, proposals=True)  # the station-free part: tool offsets
    built = wrist_reach.cache_info().misses
    for side in ("left", "right"):
        for margin in PLANNING_MARGINS_M:
            wrist_reach(side, margin)
    asked = wrist_reach.cache_info()
    assert built > 0 and asked.misses == 2 * len(PLANNING_MARGINS_M)  # the offsets added none
    placement.StepReach(task, found.step, proposals=True)
    assert wrist_reach.cache_info().misses == asked.misses  # another step's filter: all cached
