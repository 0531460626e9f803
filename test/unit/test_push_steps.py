"""The push home in the plan's steps: only a part's build step ends at its release."""

from __future__ import annotations

import dataclasses

import numpy as np
from conftest import WORLDS

from pr2_assembly.model import load_task
from pr2_assembly.model.plan_types import STAGE_BUILD, STAGE_PREPARE, Step
from pr2_assembly.model.task import Push
from pr2_assembly.pipeline.stations import released_steps
from pr2_assembly.task_planning.removal import removal_directions


def _pushed_task():
    task = load_task(WORLDS / "three_blocks")
    part = next(p for p in task.parts if p.needs_move)
    push = Push(np.array([0.0, 0.0, -1.0]), 0.03)
    parts = tuple(dataclasses.replace(p, push=push) if p is part else p for p in task.parts)
    return dataclasses.replace(task, parts=parts), part


def _step(part, stage: str, target: np.ndarray) -> Step:
    down = np.array([0.0, 0.0, -1.0])
    return Step(part.name, stage, part.initial, target, -down, down)


def test_only_the_build_step_of_a_pushed_part_ends_at_its_release():
    task, part = _pushed_task()
    parked = part.initial.copy()
    parked[0, 3] += 0.2
    steps = [_step(part, STAGE_PREPARE, parked), _step(part, STAGE_BUILD, part.goal)]
    prepare, build = released_steps(task, steps)
    assert np.allclose(prepare.target, parked)  # a parking or set-down step ends where it is sent
    release = task.part(part.name).release
    assert np.allclose(build.target, release)
    assert np.isclose(release[2, 3] - part.goal[2, 3], 0.03)  # 3 cm short, against the push


def test_removal_directions_out_of_time_are_none_not_an_exception():
    task = load_task(WORLDS / "table")
    assert removal_directions(task, time_budget_s=0.0) == {}
    found = removal_directions(task)
    assert found and all(np.isclose(np.linalg.norm(d), 1.0) for d in found.values())
