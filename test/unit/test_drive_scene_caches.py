"""Two shortcuts of base planning that must change no answer (issue 28 item 4, branch slope3).

:meth:`RobotBody.least_clearance` measures a timed drive's samples only where one can be the
smallest; it must return the every-sample minimum. :meth:`StepReach.stood_parts` keeps the
parts of a station's arm scene while the task and the poses stay as they were; it must give the
parts (and so the arm checks) of the uncached path, and be built again when a pose or the task
changes. Real scenes: worlds/two_tables and worlds/bookshelf.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import trimesh
from conftest import WORLDS

from pr2_assembly import task_planning
from pr2_assembly.base_planning import base_motion, base_planner, placement, step_reach
from pr2_assembly.base_planning.robot_body import RobotBody
from pr2_assembly.model import load_task
from pr2_assembly.robot.base import BASE_LIMITS, planar, planar_pose


@pytest.fixture(scope="module")
def two_tables():
    task = load_task(WORLDS / "two_tables")
    return task, placement.base_world(task, {p.name: p.initial for p in task.parts})


def _drive_past_the_parts(task, world) -> np.ndarray:
    """The planner's timed drive (seeded; 10 ms samples) from the start station to the standing
    candidate of the first step farthest from it: it passes 3 cm from a part or table."""
    step = task_planning.plan(task, method="verified").steps[0]
    stands = placement._Stands(task.robot, world, {})
    standing = [r for r in placement.candidates(task, step, task.robot) if stands(r)]
    far = max(standing, key=lambda r: float(np.linalg.norm(r.base_pose[:2, 3] - task.robot.base_pose[:2, 3])))
    return base_planner._drive(task, world, task.robot, far, 0, 5.0, BASE_LIMITS).positions


def _counted(monkeypatch) -> list:
    calls = [0]
    measure = RobotBody.clearance

    def clearance(self, world):
        calls[0] += 1
        return measure(self, world)

    monkeypatch.setattr(RobotBody, "clearance", clearance)
    return calls


@pytest.mark.parametrize("held", [False, True])
def test_least_clearance_is_the_minimum_over_every_sample(two_tables, monkeypatch, held):
    """Bare and holding a board 0.6 m out (a larger reach, so a turn moves more): the same
    float as measuring every sample, with fewer samples measured (this drive turns 2.4 rad)."""
    task, world = two_tables
    board = (trimesh.creation.box((0.4, 0.2, 0.02)), planar_pose(0.6, 0.0, 0.0) @ _raised(1.0))
    body = RobotBody(task.robot.torso_height, held=board if held else None)
    positions = _drive_past_the_parts(task, world)
    every = min(body.set_pose(planar_pose(*p)).clearance(world) for p in positions)
    calls = _counted(monkeypatch)
    assert body.least_clearance(world, positions) == every
    assert calls[0] < len(positions) * (0.6 if held else 0.5), (calls[0], len(positions))
    if not held:  # the planned drive keeps its 3 cm: the minimum is a near pass, not a touch
        assert 0.0 < every < 0.1


def test_least_clearance_finds_a_touching_sample(two_tables):
    """A drive onto the first part's place: the minimum is 0 or below (touching), found
    though most samples are skipped."""
    task, world = two_tables
    body = RobotBody(0.1)
    start = np.array(planar(task.robot.base_pose))
    onto = np.array([start, [*task.parts[0].initial[:2, 3], start[2]]])
    positions = base_motion.time_parameterize(onto).positions
    every = min(body.set_pose(planar_pose(*p)).clearance(world) for p in positions)
    assert body.least_clearance(world, positions) == every
    assert every <= 0.0


def test_least_clearance_of_one_sample_and_of_none(two_tables):
    task, world = two_tables
    body = RobotBody(0.2)
    pose = np.array(planar(task.robot.base_pose))
    assert body.least_clearance(world, [pose]) == body.set_pose(task.robot.base_pose).clearance(world)
    assert body.least_clearance(world, np.zeros((0, 3))) == np.inf


def _raised(z: float) -> np.ndarray:
    pose = np.eye(4)
    pose[2, 3] = z
    return pose


@pytest.fixture(scope="module")
def bookshelf_step():
    """worlds/bookshelf, its first step, the parts where they start, 30 stations near it."""
    task = load_task(WORLDS / "bookshelf")
    step = task_planning.plan(task).steps[0]
    poses = {p.name: p.initial for p in task.parts}
    reach = placement.StepReach(task, step, False, dict(poses))
    stations = placement.candidates(task, step, task.robot)
    stations = [r for r, m in zip(stations, reach.may_pass(stations)) if m and reach.near(r)][:30]
    return task, step, poses, stations


def _fresh_parts(task, poses) -> tuple:
    return tuple(replace(p, initial=poses.get(p.name, p.initial)) for p in task.parts)


def test_stood_parts_are_the_uncached_parts_and_follow_the_poses(bookshelf_step):
    task, step, poses, _ = bookshelf_step
    poses = dict(poses)
    reach = placement.StepReach(task, step, False, poses)
    first = reach.stood_parts(task)
    assert reach.stood_parts(task) is first  # asked again: remembered
    assert [p.name for p in first] == [p.name for p in _fresh_parts(task, poses)]
    moved = task.parts[-1].name
    poses[moved] = _raised(0.05) @ poses[moved]  # the caller's dict changes: built again
    second = reach.stood_parts(task)
    assert second is not first
    for part, fresh in zip(second, _fresh_parts(task, poses)):
        assert part.name == fresh.name and np.array_equal(part.initial, fresh.initial)
    assert second[-1].initial[2, 3] == pytest.approx(first[-1].initial[2, 3] + 0.05)
    poses[moved][2, 3] += 0.01  # changed in place, the same array: its bytes differ, built again
    assert reach.stood_parts(task) is not second
    other = replace(task, parts=tuple(task.parts))  # another task: built for it
    assert reach.stood_parts(other) is not reach.stood_parts(task)


@pytest.mark.parametrize("lift_m", [0.0, 0.3])
def test_arm_labels_with_stood_parts_are_those_of_scenes_built_anew(bookshelf_step, monkeypatch, lift_m):
    """At 30 stations, in one plan's shared scenes: a reach with the parts where they start,
    then one with the last part lifted (the scene re-stood with it moved); the labels with the
    arms checked equal those of reaches whose parts are built anew at every station."""
    task, step, poses, stations = bookshelf_step
    moved = task.parts[-1].name
    lifted = dict(poses, **{moved: _raised(lift_m) @ poses[moved]})

    def labels():
        with step_reach.plan_scenes():
            return [
                [placement.StepReach(task, step, False, at).label(task, r, None, arms=True) for r in stations]
                for at in (poses, lifted)
            ]

    cached = labels()
    monkeypatch.setattr(placement.StepReach, "stood_parts", lambda self, t: _fresh_parts(t, self.poses))
    assert cached == labels()
    assert "" in cached[0] and len(set(cached[0])) > 1  # reaching and not: the arm check decides some
