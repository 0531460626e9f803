"""A pick search finds its pick stations one at a time (:func:`placement.reachers`).

The eager list (:func:`placement._reachers`) checked :data:`placement.REACHERS` pick stations,
each with its place search (:class:`carry._Placeable`), before the first drive; the first
pick's drive usually ends the search, so three of them were checked for nothing (issue 28 item
4: the 16-board shelf, 76 place checks for 19 handoffs). Found lazily, the handoff must be the
same: the same pick and place stations, carrier, held pose and drive; and the failures the same.
worlds/two_tables' first step, from the start station, is picked, driven and placed.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import WORLDS

from pr2_assembly import task_planning
from pr2_assembly.base_planning import base_planner, carry, carry_height, placement
from pr2_assembly.base_planning.step_reach import plan_scenes, station_key
from pr2_assembly.model import load_task

LAZY = placement.reachers
PLACEABLE = carry._Placeable.__call__  # as it is: each search below counts its own checks


def _eager(*args, **kwargs):
    """The old pick search: every pick station of the pass found before the first drive."""
    return iter(list(LAZY(*args, **kwargs)))


@pytest.fixture(scope="module")
def first_step():
    task = load_task(WORLDS / "two_tables")
    step = task_planning.plan(task, method="verified").steps[0]
    return task, step, {p.name: p.initial for p in task.parts}


def _handoff(task, step, poses, monkeypatch, reachers, refuse_drives=False):
    """choose_handoff with real held drives (or all refused), the place checks counted.
    Refused, each search ends after its drive budgets (the failures' message names them), and
    the eager search has checked every pick station of the pass that spent the budget."""
    monkeypatch.setattr(placement, "reachers", reachers)
    checks = []

    def counted(self, pick, label):
        checks.append((station_key(pick), label))
        return PLACEABLE(self, pick, label)

    monkeypatch.setattr(carry._Placeable, "__call__", counted)
    world = placement.base_world(task, poses)
    world.remove(step.part)

    def drive(held, a, b):
        if refuse_drives:
            return None
        return base_planner.held_drive(task, world, held, a, b, 1, 5.0, base_planner.BASE_LIMITS)

    with plan_scenes():
        found = carry.choose_handoff(task, step, task.robot, poses, drive, set())
    return found, checks


def test_the_lazy_pick_search_gives_the_eager_handoff_with_fewer_place_checks(first_step, monkeypatch):
    task, step, poses = first_step
    lazy, lazy_checks = _handoff(task, step, poses, monkeypatch, LAZY)
    eager, eager_checks = _handoff(task, step, poses, monkeypatch, _eager)
    assert not isinstance(eager, str) and not isinstance(lazy, str)
    (a, trajectory_a), (b, trajectory_b) = lazy, eager
    assert station_key(a.pick_station) == station_key(b.pick_station)
    assert station_key(a.place_station) == station_key(b.place_station)
    assert a.held.label == b.held.label and np.array_equal(a.held.part_in_base, b.held.part_in_base)
    assert np.array_equal(a.place.start, b.place.start) and np.array_equal(a.place.depart, b.place.depart)
    assert np.array_equal(trajectory_a.positions, trajectory_b.positions)
    assert lazy_checks == eager_checks[: len(lazy_checks)]  # the same picks, in the same order
    assert len(lazy_checks) < len(eager_checks)  # the eager search checked picks it never used


def test_with_every_drive_failing_both_searches_fail_alike(first_step, monkeypatch):
    task, step, poses = first_step
    lazy, lazy_checks = _handoff(task, step, poses, monkeypatch, LAZY, refuse_drives=True)
    eager, eager_checks = _handoff(task, step, poses, monkeypatch, _eager, refuse_drives=True)
    assert isinstance(lazy, str) and lazy == eager
    assert "held drives failed" in lazy or "no collision-free drive" in lazy
    left = iter(eager_checks)  # the lazy search's checks are the eager one's, some left out
    assert all(any(check == other for other in left) for check in lazy_checks)
    assert len(lazy_checks) <= len(eager_checks)


def test_reachers_listed_in_full_are_the_eager_list_and_asked_one_at_a_time(first_step):
    task, step, poses = first_step
    carry_pose = next(carry._carries(task, poses, step))[1]
    pick_step = carry.halves(step, carry_pose, carry_pose)[0]
    reach = placement.StepReach(task, pick_step, True, poses, kept=True)
    world = placement.base_world(task, poses)
    asked = []

    def keep(robot, label):
        asked.append(label)
        return True

    args = (task, reach, task.robot, world, None, False)
    listed = placement._reachers(*args, keep, laterals=carry.PICK_LATERALS_M)
    assert len(listed) == placement.REACHERS and len(asked) == placement.REACHERS
    asked.clear()
    first = next(placement.reachers(*args, keep, laterals=carry.PICK_LATERALS_M))
    assert len(asked) == 1
    assert station_key(first[0]) == station_key(listed[0][0]) and first[1] == listed[0][1]


def test_the_carry_poses_measured_against_the_first_are_those_measured_alone(first_step):
    task, step, poses = first_step
    rules = list(carry._carries(task, poses, step))
    over = carry_height.carry_pose(task, poses, step)
    alone = [("over", over)]
    alone += [(f"lower{k}", p) for k, p in enumerate(carry_height.lower_carry_poses(task, poses, step))]
    swept = carry_height.swept_carry_pose(task, poses, step)
    alone += [("swept", swept)] if swept is not None else []
    assert [r for r, _ in rules] == [r for r, _ in alone] and len(rules) >= 2
    assert all(np.array_equal(a, b) for (_, a), (_, b) in zip(rules, alone))
