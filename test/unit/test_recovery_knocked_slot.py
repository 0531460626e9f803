"""A recovery takes a knocked-out part off its slot the way it goes in, and a done part it
takes off again from where it lies (issue 26): real states recorded where ``bench recover``'s
push faults left the bookshelf (seed 1 push@4: side_right knocked 19 mm under the top; seed 3
push@5: shelf_1 knocked 13 mm out of its slot between the side panels)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
from conftest import WORLDS

from pr2_assembly import task_planning
from pr2_assembly.model import load_task
from pr2_assembly.object_planning import Scene, start_check
from pr2_assembly.pipeline import replanning, slots, stations
from pr2_assembly.pipeline.parking import fallback_lots, with_parking

STATES = json.loads((Path(__file__).parent / "data" / "recover_states.json").read_text())
TOLERANCES = (0.01, float(np.radians(3.0)))  # the run's defaults (Settings)


def _state(key):
    state = STATES[key]
    return load_task(WORLDS / state["world"]), {k: np.array(v) for k, v in state["poses"].items()}


def test_a_done_part_taken_off_again_starts_where_it_lies():
    task, poses = _state("bookshelf push@4 seed 1")
    tolerances = TOLERANCES
    current = stations.station_task(task, task.robot, poses)
    ordering = stations.station_task(
        with_parking(task), current.robot, replanning._done_at_goal(current, tolerances)
    )
    wider = dataclasses.replace(ordering, parking_lot=next(iter(fallback_lots(task))))  # as the run
    order = task_planning.plan(wider)
    assert order.success, order.message
    steps = replanning.remaining_steps(order.steps, poses, tolerances)
    top = [s for s in steps if s.part == "top"]
    assert len(top) == 2 and np.array_equal(top[0].start, task.part("top").goal)  # taken off again
    scene = Scene(task)
    assert not start_check(scene, poses, "top")(top[0].start)  # its goal overlaps side_left now
    fixed = slots.from_where_they_lie(steps, wider, current)
    mine = [s for s in fixed if s.part == "top"]
    np.testing.assert_allclose(mine[0].start, poses["top"])  # picked where it lies: free there
    assert start_check(scene, poses, "top")(mine[0].start)
    assert mine[1] is top[1]  # its move back from the parking lot is as planned
    changed = {a.part for a, b in zip(steps, fixed, strict=True) if a is not b}
    assert changed == {"top", "shelf_1"}  # the two done parts parked first; side_right lay off
    parked = next(s for s in fixed if s.part == "shelf_1")
    turned = slots.depart_the_way_in(fixed, "shelf_1")  # out of its slot, as it goes back in
    back = next(s for s in fixed if s.part == "shelf_1" and s is not parked)
    np.testing.assert_allclose(turned[fixed.index(parked)].depart, -np.asarray(back.approach))


def test_a_knocked_shelf_leaves_its_slot_the_way_it_goes_in():
    task, poses = _state("bookshelf push@5 seed 3")
    first = {s.part: s for s in task_planning.plan(task).steps}["shelf_1"]
    step = first.__class__(
        **{**first.__dict__, "start": poses["shelf_1"], "depart": np.array([0.0, 0.0, 1.0])}
    )
    turned = slots.depart_the_way_in([step], "shelf_1")
    np.testing.assert_allclose(turned[0].depart, -np.asarray(first.approach))
    assert abs(turned[0].depart[2]) < 1e-9  # sideways, out of the slot, not up into the panel
    assert slots.depart_the_way_in(turned, "shelf_1") is None  # already so: nothing to retry
    far = dataclasses.replace(step, start=task.part("shelf_1").initial)
    assert slots.depart_the_way_in([far], "shelf_1") is None  # lying away from its slot


def _slide_out(task, poses, pose, direction) -> str:
    """'1' (free) or '0' per cm of a straight move of shelf_1 from ``pose`` along ``direction``."""
    free = start_check(Scene(task), poses, "shelf_1")
    return "".join(str(int(free(_moved(pose, d * np.asarray(direction))))) for d in np.arange(0.0, 0.3, 0.01))


def _moved(pose, offset):
    out = pose.copy()
    out[:3, 3] += offset
    return out


def test_a_shelf_knocked_askew_is_squared_in_its_slot_and_slides_out():
    task, poses = _state("bookshelf push@5 seed 3")
    first = {s.part: s for s in task_planning.plan(task).steps}["shelf_1"]
    out = -np.asarray(first.approach)
    assert "0" in _slide_out(task, poses, poses["shelf_1"], out)  # 1.5 deg askew: it jams
    squared, names = slots.straightened(task, poses)
    assert "shelf_1" in names and "shelf_2" not in names  # shelf_2 lies far from its goal
    position, rotation = replanning.pose_error(squared["shelf_1"], task.part("shelf_1").goal)
    assert rotation < 1e-6 and abs(position - 0.0133) < 1e-3  # turned in place, not moved
    assert set(_slide_out(task, poses, squared["shelf_1"], out)) == {"1"}
    assert all(np.array_equal(squared[n], poses[n]) for n in poses if n not in names)
    for name in names:  # each squared in place, without moving its centre
        assert replanning.pose_error(squared[name], task.part(name).goal)[1] < 1e-6


def test_done_parts_taken_off_again_are_parked_where_they_started():
    task, poses = _state("bookshelf push@4 seed 1")
    current = stations.station_task(task, task.robot, poses)
    ordering = stations.station_task(
        with_parking(task), current.robot, replanning._done_at_goal(current, TOLERANCES)
    )
    wider = dataclasses.replace(ordering, parking_lot=next(iter(fallback_lots(task))))
    steps = replanning.remaining_steps(task_planning.plan(wider).steps, poses, TOLERANCES)
    steps = slots.from_where_they_lie(steps, wider, current)
    first = task_planning.plan(task).steps
    parked, names = slots.park_where_they_started(task, steps, poses, first)
    assert names == ["shelf_1", "top"]  # side_right, off its goal, is the part put back
    for name in names:
        off, back = [s for s in parked if s.part == name]
        initial = task.part(name).initial
        np.testing.assert_allclose(off.target, initial)  # on the rack, where it was picked
        np.testing.assert_allclose(back.start, initial)
        np.testing.assert_allclose(back.target, task.part(name).goal)
        np.testing.assert_allclose(off.start, poses[name])
    order = [s.part for s in steps]
    assert order[:2] == ["top", "shelf_1"]  # the task planner's order takes the top off first
    assert [s.part for s in parked] == ["shelf_1", "top", *order[2:]]  # reverse of the first plan
