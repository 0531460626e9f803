"""make_task's planning calls keep their work budgets; their work counts in its ``--time-limit``
(work seconds, checked after each call) and its wall cap bounds them: past either make_task ends
naming the stage (a wall-time budget gave a wrong answer: no removal directions, so every
placement read "out of reach", or a different answer on a slower machine)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import WORLDS

from pr2_assembly.authoring.order_check import check_order, goal_removals
from pr2_assembly.authoring.progress import Progress, TimeLimitError, finished, running
from pr2_assembly.model import load_task


def test_a_planning_call_is_capped_by_the_wall_time_the_cap_leaves():
    assert Progress(None).wall_left_s() == math.inf  # a make_task without a limit
    left = Progress(120.0).wall_left_s()
    assert 3599.0 < left <= 3600.0  # the cap: 30 times the limit (a work s can take 11 wall s loaded)
    assert 59.0 < Progress(0.0).wall_left_s() <= 60.0  # at least 60 s


@pytest.mark.parametrize("call", ["order", "removals"])
def test_a_call_past_the_limit_ends_make_task_at_its_limit_naming_the_stage(call):
    task = load_task(WORLDS / "three_blocks")
    progress = Progress(0.0)
    progress.stage_name = "task planning the goal assembly"
    token = running(progress)
    try:
        with pytest.raises(TimeLimitError, match="time limit of 0 s reached while task planning the goal"):
            check_order(task) if call == "order" else goal_removals(task, "block_a", progress)
    finally:
        finished(token)


def test_with_time_left_the_same_answers_as_before():
    task = load_task(WORLDS / "three_blocks")
    progress = Progress(120.0)
    token = running(progress)
    try:
        check_order(task)  # orders: no error
        found = goal_removals(task, "block_a", progress)
    finally:
        finished(token)
    assert set(found) == {p.name for p in task.parts}
    assert all(np.isclose(np.linalg.norm(d), 1.0) for d in found.values())
