"""The station searches' shortcuts change no answer (issue 28 item 4, branch scaleslope).

- :meth:`WristBound.may_pass` drops, all candidates at once, the stations where no carrier's
  reach filter passes at any margin: such a station can never be chosen.
- One arm-collision scene a task's obstacles and parts (:class:`step_reach.ArmScenes`, a base
  plan's), re-stood for every :class:`StepReach`, a task with other grasps (a place search's) included.
- A search's candidate list is built once for its passes (:func:`placement._remembered_candidates`).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from conftest import WORLDS

from pr2_assembly import task_planning
from pr2_assembly.base_planning import carry, placement, step_reach
from pr2_assembly.model import RobotSetup, load_task
from pr2_assembly.robot.base import planar_pose


@pytest.fixture(scope="module")
def bookshelf():
    """worlds/bookshelf, its steps and its first board's reach (listed and proposed grasps)."""
    task = load_task(WORLDS / "bookshelf")
    steps = task_planning.plan(task).steps
    step = next(s for s in steps if s.part == "shelf_1")
    return task, steps, placement.StepReach(task, step, proposals=True)


def _random_stations(centre, count: int, seed: int) -> list[RobotSetup]:
    rng = np.random.default_rng(seed)
    stations = []
    for _ in range(count):
        radius, angle = rng.uniform(0.2, 1.8), rng.uniform(-np.pi, np.pi)
        xy = centre + radius * np.array([np.cos(angle), np.sin(angle)])
        torso = float(rng.choice(placement.TORSO_HEIGHTS_M))
        stations.append(RobotSetup(planar_pose(*xy, angle + np.pi + rng.uniform(-1.0, 1.0)), torso))
    return stations


def test_a_station_the_vectorised_bound_drops_passes_no_carriers_filter(bookshelf):
    task, _, reach = bookshelf
    stations = placement.candidates(task, reach.step, task.robot)
    stations += _random_stations(reach.step.target[:2, 3], 300, 0)
    may = reach.may_pass(stations)
    exact = [
        any(reach.bound.passes(replace(task, robot=r), i, None) for i in range(len(reach.carriers)))
        for r in stations
    ]
    assert not any(e and not m for e, m in zip(exact, may))  # never drops a station that passes
    assert any(exact) and not all(may)  # stations that pass, and some dropped
    assert sum(may) < 0.6 * len(stations)  # it drops most of those that fail


def _found(task, step, current, poses, prune: bool):
    """``placement._reachers`` of ``step`` at both margins (a station search's passes)."""
    reach = placement.StepReach(task, step, False, poses)
    if not prune:
        reach.may_pass = lambda stations: np.ones(len(stations), dtype=bool)
    world = placement.base_world(task, poses)
    found = [placement._reachers(task, reach, current, world, margin) for margin in (0.03, None)]
    return [[(step_reach.station_key(robot), label) for robot, label in f] for f in found]


@pytest.mark.parametrize("world", ["two_tables", "bookshelf"])
def test_the_searches_find_the_same_stations_with_the_prune(world):
    """two_tables' first step is reached from no station (every candidate tried), the
    bookshelf's steps from several: the same stations and labels, in the same order."""
    task = load_task(WORLDS / world)
    steps = task_planning.plan(task).steps[:3]
    poses = {p.name: p.initial for p in task.parts}
    answers = []
    for step in steps:
        pruned = _found(task, step, task.robot, poses, prune=True)
        assert pruned == _found(task, step, task.robot, poses, prune=False)
        answers.append(bool(pruned[1]))
        poses[step.part] = step.target
    assert answers[0] == (world == "bookshelf")


def test_reaches_of_other_tasks_and_poses_share_one_scene_and_answer_as_fresh_ones(bookshelf):
    """A place search's reach (the task with the held grasps only, the part where it hovers)
    and a station search's share one scene; every label is what a scene built anew gives."""
    task, steps, _ = bookshelf
    step = steps[0]  # the first step: every part where it starts
    poses = {p.name: p.initial for p in task.parts}
    only = carry.restrict_grasps(task, step.part, dict(placement.StepReach(task, step).carriers[0].grasps))
    hovering = dict(poses, **{step.part: step.target})
    with step_reach.plan_scenes() as scenes:  # as in a base plan
        searches = [
            (task, placement.StepReach(task, step, False, poses)),
            (only, placement.StepReach(only, step, False, hovering)),
        ]
    stations = placement.candidates(task, step, task.robot)
    stations = [r for r, m in zip(stations, searches[0][1].may_pass(stations)) if m][:16]
    shared = [[s.label(t, r, None, arms=True) for r in stations] for t, s in searches]
    assert len(scenes) == 1 and all(s.scenes is scenes for _, s in searches)
    fresh = []
    for t, search in searches:
        labels = []
        for robot in stations:
            search.scenes.clear()  # built again for every station, as before the cache
            search.memo.clear()
            labels.append(search.label(t, robot, None, arms=True))
        fresh.append(labels)
    assert shared == fresh
    assert any(shared[0]) and "" in shared[0]  # stations that reach and one that does not


def test_a_searchs_passes_share_one_candidate_list(bookshelf):
    task, steps, _ = bookshelf
    poses = {p.name: p.initial for p in task.parts}
    reach = placement.StepReach(task, steps[0], False, poses)
    first = placement._remembered_candidates(task, reach, task.robot, {})
    again = placement._remembered_candidates(task, reach, task.robot, {})
    other = placement._remembered_candidates(task, reach, task.robot, {"laterals": (0.0,)})
    keys = lambda stations: [step_reach.station_key(r) for r in stations]  # noqa: E731
    assert again is first and keys(first) == keys(placement.candidates(task, steps[0], task.robot))
    assert keys(other) == keys(placement.candidates(task, steps[0], task.robot, laterals=(0.0,)))
    assert other is not first  # another list asked: its own entry


@pytest.mark.parametrize("world", ["bookshelf", "wide_table", "tall_shelf"])
def test_the_bound_with_the_pan_drops_no_station_any_single_carrier_passes(world):
    """Carrier by carrier, at every step of three worlds and 200 random stations round each
    step (torso heights of the searches): where :meth:`WristBound.passes` passes at some margin,
    :meth:`WristBound.may_pass` is True (the pan range and the grown bins never reject more)."""
    task = load_task(WORLDS / world)
    dropped = passed = 0
    for k, step in enumerate(task_planning.plan(task).steps[:3]):
        reach = placement.StepReach(task, step, proposals=True)
        centre = 0.5 * (step.start[:2, 3] + step.target[:2, 3])
        stations = _random_stations(centre, 200, k)
        for carrier in reach.carriers:
            single = step_reach.WristBound([carrier], reach.fixed)
            may = single.may_pass(stations)
            exact = np.array([single.passes(replace(task, robot=r), 0, None) for r in stations])
            assert not np.any(exact & ~may), (world, k, carrier.label)
            dropped, passed = dropped + int(np.sum(~may)), passed + int(np.sum(exact))
    assert passed > 0 and dropped > 0
