"""A station's arm scene keeps its parts while the poses stay (issue 28 item 4, branch slope3).

:meth:`StepReach.stood_parts` keeps the parts of a station's arm scene while the task and the
poses stay as they were; it must give the parts (and so the arm checks) of the uncached path,
and be built again when a pose (by value) or the task changes. Real scene: worlds/bookshelf.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from conftest import WORLDS

from pr2_assembly import task_planning
from pr2_assembly.base_planning import placement, step_reach
from pr2_assembly.model import load_task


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
