"""A base plan's searches share its base worlds (issue 28 item 4, branch slope3).

Inside a plan (:func:`step_reach.plan_scenes`), :func:`placement.base_world` of one task, poses
and part left out is built once and shared read only; it must hold the bodies of a world built
anew, in the same order, answer the robot body's queries alike, follow the poses by value, and
refuse changes. Outside a plan every call builds its own. Real scene: worlds/two_tables.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import WORLDS

from pr2_assembly import task_planning
from pr2_assembly.base_planning import placement, step_reach
from pr2_assembly.base_planning.robot_body import RobotBody
from pr2_assembly.model import load_task


@pytest.fixture(scope="module")
def two_tables():
    task = load_task(WORLDS / "two_tables")
    step = task_planning.plan(task, method="verified").steps[0]
    return task, step, {p.name: p.initial for p in task.parts}


def test_a_plan_builds_one_world_per_poses_and_part_left_out(two_tables):
    task, step, poses = two_tables
    poses = dict(poses)
    with step_reach.plan_scenes():
        world = placement.base_world(task, poses)
        assert placement.base_world(task, dict(poses)) is world  # equal poses, another dict
        without = placement.base_world(task, poses, without=step.part)
        assert without is not world and placement.base_world(task, poses, without=step.part) is without
        assert without.names == [n for n in world.names if n != step.part]
        lifted = poses[step.part].copy()
        lifted[2, 3] += 0.1
        poses[step.part] = lifted  # the caller's dict changes: another world
        moved = placement.base_world(task, poses)
        assert moved is not world
        assert moved.body(step.part).pose[2, 3] == pytest.approx(world.body(step.part).pose[2, 3] + 0.1)
    assert placement.base_world(task, poses) is not placement.base_world(task, poses)  # no plan: own


def test_a_shared_world_answers_as_one_built_anew(two_tables):
    """The robot body's collision and distance queries at 60 candidate stations of the first
    step, against the shared world and a fresh one (with and without the step's part)."""
    task, step, poses = two_tables
    stations = placement.candidates(task, step, task.robot)[::40][:60]
    for without in (None, step.part):
        fresh = placement.base_world(task, poses, without=without)
        with step_reach.plan_scenes():
            shared = placement.base_world(task, poses, without=without)
            assert isinstance(shared, placement.SharedWorld) and fresh.names == shared.names
            body = RobotBody(0.1, placement.STAND_CLEARANCE_M)
            answers = []
            for robot in stations:
                body.set_pose(robot.base_pose)
                answers.append((body.collides(fresh), body.collides(shared)))
                assert body.clearance(fresh) == body.clearance(shared)
        assert all(a == b for a, b in answers)
        assert {a for a, _ in answers} == {True, False}  # some stations stand clear, some do not


def test_a_shared_world_refuses_changes(two_tables):
    task, step, poses = two_tables
    with step_reach.plan_scenes():
        world = placement.base_world(task, poses)
        part = task.part(step.part)
        with pytest.raises(RuntimeError, match="read only"):
            world.remove(step.part)
        with pytest.raises(RuntimeError, match="read only"):
            world.set_pose(step.part, np.eye(4))
        with pytest.raises(RuntimeError, match="read only"):
            world.add("another", part.mesh, np.eye(4))
        assert step.part in world.names
