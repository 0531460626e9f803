"""Base plans at once share no arm scene (the scaleslope review's must-fix, branch ssfix).

The task planner node serves two ``~plan_base`` calls at once, each in its own thread, on one
loaded task. An arm scene is stood at a station and then asked, so two searches sharing one
asked each other's stations: worlds/bookshelf's first step, 40 stations, two threads gave other
labels than one search alone. Each plan now has its own scenes (:func:`step_reach.plan_scenes`).
"""

from __future__ import annotations

import gc
import sys
import threading
import weakref
from contextlib import nullcontext

import numpy as np
import pytest
from conftest import WORLDS

from pr2_assembly import task_planning
from pr2_assembly.base_planning import placement, step_reach, wrist_bound
from pr2_assembly.model import load_task


@pytest.fixture(scope="module")
def first_step():
    """worlds/bookshelf, its first step, the parts where they start, 40 stations near it."""
    task = load_task(WORLDS / "bookshelf")
    step = task_planning.plan(task).steps[0]
    poses = {p.name: p.initial for p in task.parts}
    reach = placement.StepReach(task, step, False, poses)
    stations = placement.candidates(task, step, task.robot)
    stations = [r for r, m in zip(stations, reach.may_pass(stations)) if m and reach.near(r)][:40]
    return task, step, poses, stations


def _labels(first_step, order, in_plan: bool) -> dict:
    task, step, poses, stations = first_step
    with step_reach.plan_scenes() if in_plan else nullcontext():
        reach = placement.StepReach(task, step, False, poses)
        return {i: reach.label(task, stations[i], None, arms=True) for i in order}


@pytest.mark.parametrize("in_plan", [True, False])
def test_two_searches_at_once_give_the_labels_of_one_alone(first_step, in_plan):
    """In a plan's scenes or each its own: forward and backward at once, switching threads
    every 0.1 ms (the race showed at the default 5 ms too), each label as asked alone."""
    count = len(first_step[3])
    serial = _labels(first_step, range(count), in_plan)
    orders = {"forward": list(range(count)), "backward": list(reversed(range(count)))}
    results: dict = {}

    def run(name):
        results[name] = _labels(first_step, orders[name], in_plan)

    interval = sys.getswitchinterval()
    sys.setswitchinterval(1e-4)
    try:
        threads = [threading.Thread(target=run, args=(name,)) for name in orders]
        [t.start() for t in threads]
        [t.join() for t in threads]
    finally:
        sys.setswitchinterval(interval)
    assert results["forward"] == serial and results["backward"] == serial
    assert "" in serial.values() and len(set(serial.values())) > 1  # reaching and not


def test_a_plans_scenes_are_its_own_and_end_with_it(first_step):
    """Two plans open at once, in two threads: each one's reaches share its scenes only; a
    reach made after the plan ended has scenes of its own (the plan's, and their BVHs, gone)."""
    task, step, poses, _ = first_step
    seen = {}

    def plan(name, opened, release):
        with step_reach.plan_scenes() as scenes:
            seen[name] = (scenes, placement.StepReach(task, step, False, poses).scenes)
            opened.set()
            release.wait(30)

    opened, release, done = threading.Event(), threading.Event(), threading.Event()
    done.set()
    other = threading.Thread(target=plan, args=("other", opened, release))
    other.start()
    try:
        assert opened.wait(30)  # the other thread's plan is open while this thread plans
        outside = placement.StepReach(task, step, False, poses).scenes
        plan("mine", threading.Event(), done)
    finally:
        release.set()
        other.join()
    assert seen["mine"][0] is seen["mine"][1] and seen["other"][0] is seen["other"][1]
    assert seen["mine"][0] is not seen["other"][0] and outside is not seen["other"][0]
    after = placement.StepReach(task, step, False, poses).scenes
    assert after is not seen["mine"][0] and len(after) == 0


def test_the_scenes_and_their_bvhs_end_with_the_plan(first_step):
    """A module-wide cache kept the scenes (and the tasks they hold) after the node's task cache
    dropped the task; a plan's go with it."""
    task, step, poses, stations = first_step
    with step_reach.plan_scenes() as scenes:
        reach = placement.StepReach(task, step, False, poses)
        reach.label(task, stations[0], None, arms=True)
        assert len(scenes) == 1
        scene = weakref.ref(reach.arm_scene(task, stations[0]))
    del reach, scenes
    gc.collect()
    assert scene() is None


def test_proposals_asked_at_once_are_one_set(first_step):
    task, step, _, _ = first_step
    part = task.part(step.part)
    step_reach._PROPOSALS.clear()
    found = []
    threads = [
        threading.Thread(target=lambda: found.append(step_reach._proposed(part, step.start)))
        for _ in range(2)
    ]
    [t.start() for t in threads]
    [t.join() for t in threads]
    assert found[0] is found[1] and step_reach._proposed(part, step.start) is found[0]


def test_one_source_of_shoulders_and_no_stations_no_pass(first_step):
    """The reach bounds' shoulders are the wrist grid's (y -+0.188 m in the torso); an empty
    station list passes nothing (np.stack of none raised)."""
    task, step, poses, _ = first_step
    shoulders = wrist_bound.shoulders_in_footprint(0.2)
    assert np.allclose(shoulders[1], [-0.188, 0.188]) and np.allclose(shoulders[3], 1.0)
    reach = placement.StepReach(task, step, False, poses)
    assert reach.may_pass([]).shape == (0,)


def test_a_cleared_plan_builds_its_base_worlds_anew(first_step):
    """``ArmScenes.clear`` dropped the scenes but kept the base worlds: a caller clearing for
    fresh answers got the world built before (its bodies, its poses). Now both go."""
    task, step, poses, _ = first_step
    with step_reach.plan_scenes() as scenes:
        kept = placement.base_world(task, poses, step.part)
        assert placement.base_world(task, poses, step.part) is kept  # one world a plan asks again
        scenes.clear()
        anew = placement.base_world(task, poses, step.part)
        assert anew is not kept and len(scenes) == 0
        assert anew.names == kept.names and step.part not in anew.names
        for name in anew.names:  # the same bodies where they were: built from the same poses
            assert np.allclose(anew.body(name).pose, kept.body(name).pose)
        assert placement.base_world(task, poses, step.part) is anew  # and kept again from then on
