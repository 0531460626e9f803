"""A flat board drawn to the table's rim by downward fingertips, and a placed part taken off to
make way (issue 26; :mod:`pr2_assembly.pipeline.rim_slide`,
:mod:`pr2_assembly.arm_planning.push_hook`, :mod:`pr2_assembly.pipeline.take_off`), on the real
states ``bench recover`` left kit_chair's seat in: seed 1 drop@2 (flat, 9 mm over the near rim,
beside frame_right) and seed 0 offset@2:20 (flat on the table between the two frames, under its
goal)."""

from __future__ import annotations

import dataclasses
import json
from functools import lru_cache
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import trimesh
from conftest import WORLDS
from test_push_hook import touching

from pr2_assembly.arm_planning import StepMotion, hook_grasp, hook_pushers, scene_clearance
from pr2_assembly.arm_planning.push_hook import CLEAR_M, fingertip_corners
from pr2_assembly.model import load_task
from pr2_assembly.model.plan_types import Step
from pr2_assembly.pipeline import parking, regrasp, rim_slide, slide, stations, take_off, unfasten
from pr2_assembly.robot.robot_model import HOME_POSITIONS

STATES = json.loads((Path(__file__).parent / "data" / "rim_slide_states.json").read_text())
PLACED = {"frame_left", "frame_right"}


@lru_cache(maxsize=2)
def _state(key: str):
    """(the recovery's task, its parts where they lie; where the seat lies; its goal)."""
    task = load_task(WORLDS / STATES[key]["world"])
    poses = {k: np.array(v) for k, v in STATES[key]["poses"].items()}
    return stations.station_task(task, task.robot, poses), poses["seat"], task.part("seat").goal


@lru_cache(maxsize=2)
def _slides(key: str) -> tuple:
    current, lying, goal = _state(key)
    return tuple(rim_slide.rim_slides(current, "seat", lying, goal, seed=0, placed=PLACED))


def _top(current):
    return parking.surface_top(current, 0.6)


@pytest.mark.parametrize("index", [0, 4, 13, 29])
def test_the_downward_fingertips_touch_the_rear_face_just_over_the_table(index):
    current, lying, _goal = _state("kit_chair drop@2 seed 1")
    seat, toward = current.part("seat"), rim_slide.directions(current, lying)[0]
    grasp = hook_pushers()[index](seat, lying, toward)
    tool = lying @ grasp.tool_in_part
    tips = fingertip_corners() @ tool[:3, :3].T + tool[:3, 3]
    board = trimesh.transform_points(seat.mesh.vertices, lying)
    # touching its rear face where they meet it: the pull is 15 deg off the seat's edges, so its
    # farthest corner lies 8-18 mm behind that (the plane there left the fingertips short)
    assert touching(tips, seat.mesh, lying, toward)
    assert tips[:, 2].min() == pytest.approx(board[:, 2].min() + CLEAR_M, abs=1e-6)  # over the table
    assert tips[:, 2].min() < board[:, 2].max() - 0.01  # >= 1 cm of the 16 mm edge to push on
    assert tool[2, 0] < -0.4  # the tool points down (at most 65 deg off)
    assert grasp.width == 0.0


def test_leaning_forward_tips_the_fingertips_under_the_rear_edge():
    current, lying, _goal = _state("kit_chair drop@2 seed 1")
    toward = rim_slide.directions(current, lying)[0]
    forward = lying @ hook_grasp(current.part("seat"), lying, toward, 0.0, np.radians(-20.0)).tool_in_part
    back = lying @ hook_grasp(current.part("seat"), lying, toward, 0.0, np.radians(20.0)).tool_in_part
    assert forward[:3, 0] @ toward > 0.3 > -0.3 > back[:3, 0] @ toward


def test_the_board_by_the_rim_is_drawn_toward_the_robot_until_it_overhangs_enough():
    current, lying, goal = _state("kit_chair drop@2 seed 1")
    seat, top = current.part("seat"), _top(current)
    now = rim_slide.overhang(trimesh.transform_points(seat.mesh.vertices, lying), top)
    assert 0.0 < now < regrasp.OVERHANG_M  # 9 mm over: too little for an edge pinch
    found = _slides("kit_chair drop@2 seed 1")
    assert 0 < len(found) <= rim_slide.MAX_RIM_SLIDES
    first = found[0]
    base = np.asarray(current.robot.base_pose)[:2, 3]
    toward = (base - lying[:2, 3]) / np.linalg.norm(base - lying[:2, 3])
    assert first.direction[:2] @ toward > 0.99  # straight toward the robot first
    assert first.distance_m == pytest.approx(0.04)  # the shortest on the 1 cm grid
    points = trimesh.transform_points(seat.mesh.vertices, first.pose)
    assert rim_slide.overhang(points, top) >= regrasp.OVERHANG_M + rim_slide.MARGIN_M
    centre = trimesh.transform_points([seat.mesh.center_mass], first.pose)
    assert rim_slide.overhang(centre, top) <= -rim_slide.COM_INSIDE_M  # it does not tip off
    world = regrasp.scene_world(current, "seat")
    for grasp in first.picks:  # picks there: clear of the table, one arm reaches there and at the goal
        assert not scene_clearance(world, "seat", grasp, [("slid", first.pose)], padded=True)
        assert regrasp.one_arm_reaches(current, grasp, (first.pose, goal))
    assert first.pushers == hook_pushers()  # a pull: the downward pushes only


def test_the_pull_is_planned_with_a_closed_gripper_reaching_down_behind_it():
    current, lying, _goal = _state("kit_chair drop@2 seed 1")
    first = _slides("kit_chair drop@2 seed 1")[0]
    motion = slide.slide_motion(current, "seat", lying, first, (0, 1.0, 1.0, dict(HOME_POSITIONS)))
    assert isinstance(motion, StepMotion), motion
    assert [s.kind for s in motion.segments] == ["move", "approach", "push", "retreat"]
    assert motion.segments[0].gripper[0].position_m < 0.005  # closed before it moves in


def test_no_rim_slide_for_a_part_too_shallow_or_already_over_the_rim():
    current, lying, _goal = _state("kit_chair drop@2 seed 1")
    seat, top = current.part("seat"), _top(current)
    toward = rim_slide.directions(current, lying)[0]
    over = slide.slid_pose(lying, toward, 0.05)  # 5 cm on: it overhangs 5.7 cm already
    assert rim_slide.rim_distance(seat, over, toward, top) is None
    frame = current.part("frame_right")  # 2 cm thick across: it would tip off the rim
    across = np.array([0.0, -1.0, 0.0])
    assert rim_slide.rim_distance(frame, frame.initial, across, top) is None


def test_between_the_frames_only_the_way_along_them_is_free_and_no_arm_reaches_in():
    current, lying, _goal = _state("kit_chair offset@2:20 seed 0")
    found = _slides("kit_chair offset@2:20 seed 0")
    assert [np.round(f.direction, 3).tolist() for f in found] == [[-1.0, 0.0, 0.0]]  # along the frames
    assert found[0].distance_m == pytest.approx(0.22)  # to 4 cm over the near rim
    world = regrasp.scene_world(current, "seat")
    assert not slide._sweep_hits(world, current.part("seat"), lying, found[0].direction, 0.22)
    motion = slide.slide_motion(current, "seat", lying, found[0], (0, 1.0, 1.0, dict(HOME_POSITIONS)))
    assert isinstance(motion, str) and "frame_" in motion  # each forearm crosses the frame on its side


def test_the_frame_beside_the_seat_is_the_part_to_take_off_and_parks_where_it_started():
    current, _lying, _goal = _state("kit_chair offset@2:20 seed 0")
    loaded = load_task(WORLDS / "kit_chair")
    poses = {p.name: p.initial for p in current.parts}
    names, refused = take_off.blockers(current, "seat", poses, (0.01, 0.1), lambda _name: (), ())
    assert names == ["frame_right"] and refused == []  # frame_left has no grasps; the backrest is not done
    spots = take_off.park_spots(current, loaded, "frame_right")
    assert np.allclose(spots[0], loaded.part("frame_right").initial)
    frame = current.part("frame_right")
    for spot in spots[1:]:  # free spots on the table, apart from the first
        assert np.linalg.norm(spot[:2, 3] - frame.goal[:2, 3]) > 0.1
    park, back = take_off.take_off_steps((), frame, poses["frame_right"], spots[1])
    assert park.stage == "prepare" and back.stage == "build"
    assert np.allclose(park.target, spots[1]) and np.allclose(back.start, spots[1])
    assert np.allclose(back.target, frame.goal) and np.allclose(park.depart, -back.approach)


ORDER = ("frame_right", "seat", "backrest")  # kit_chair's first plan builds (frame_left never moves)


@pytest.mark.parametrize(
    ("partners", "taken"),
    [
        (("frame_left",), True),  # screwed to the base frame, which stood there before it
        (("frame_left", "backrest"), False),  # the backrest, put in after it, hangs on it
    ],
)
def test_a_fastened_frame_is_taken_off_unless_it_holds_up_a_part_put_in_after_it(partners, taken):
    current, _lying, _goal = _state("kit_chair offset@2:20 seed 0")
    poses = {p.name: p.initial for p in current.parts}
    fastened = {"frame_right": partners}
    names, refused = take_off.blockers(
        current, "seat", poses, (0.01, 0.1), lambda n: fastened.get(n, ()), ORDER
    )
    if taken:
        assert names == ["frame_right"] and refused == []
    else:
        assert names == [] and refused == [
            "frame_right is fastened to backrest, put in after it: not taken off"
        ]


def test_the_build_order_ranks_a_part_where_a_recovery_put_it_back():
    """A backrest put back by an earlier recovery after frame_right was put back too hangs on
    it only if it came later: the order is the first plan's, then each recovery plan's."""
    build = [SimpleNamespace(part=name, stage="build") for name in ORDER]
    report = SimpleNamespace(
        task_plan=SimpleNamespace(steps=build),
        recovery_plans=[{"steps": [SimpleNamespace(part="frame_right", stage="build"),
                                   SimpleNamespace(part="seat", stage="prepare")]}],
    )  # fmt: skip
    order = take_off.build_order(report)
    assert take_off.held_up("frame_right", ("backrest",), order) == []  # put back after the backrest
    first = take_off.build_order(SimpleNamespace(task_plan=report.task_plan, recovery_plans=[]))
    assert take_off.held_up("frame_right", ("backrest",), first) == ["backrest"]


def test_a_fastened_frame_taken_off_is_unfastened_when_parked_and_refastened_as_the_simulator_does():
    """The take-off's moves as the replan gets them (park, slide, put back, the seat): the park
    undoes frame_right's joint (the put-back and the slide have none to undo), and what is
    fastened when they are set down follows the simulator's rule."""
    current, lying, _goal = _state("kit_chair offset@2:20 seed 0")
    loaded = load_task(WORLDS / "kit_chair")
    poses = {p.name: p.initial for p in current.parts}
    frame, seat = current.part("frame_right"), current.part("seat")
    park, back = take_off.take_off_steps(
        (), frame, poses["frame_right"], take_off.park_spots(current, loaded, "frame_right")[0]
    )
    slid, _path = slide.slide_step("seat", lying, _slides("kit_chair offset@2:20 seed 0")[0])
    into = Step("seat", "build", slid.target, seat.goal, np.array([0.0, 0, 1]), np.array([0.0, 0, -1]))
    steps = [park, slid, back, into]
    joints = {"frame_right": ("frame_left",), "frame_left": ("frame_right",)}  # say, screwed to the base
    moves = unfasten.fastened_moves(steps, lambda n: joints.get(n, ()), loaded, poses)
    assert moves == [("frame_left",), (), (), ()]
    # kit_chair fastens frame_right to the seat and the backrest (they touch at their goals):
    # put back, it is fastened to neither (the seat lies off its goal, the backrest is not in),
    # then the seat set down at its goal is; a later move of the frame is undone from the seat
    again = dataclasses.replace(park, start=frame.goal)
    moves = unfasten.fastened_moves([*steps, again], lambda n: joints.get(n, ()), loaded, poses)
    assert moves[-1] == ("seat",)


def test_the_take_off_names_the_fastened_frame_it_leaves_in_place():
    current, lying, goal = _state("kit_chair offset@2:20 seed 0")
    poses = {p.name: p.initial for p in current.parts}
    loaded = load_task(WORLDS / "kit_chair")
    built = tuple(SimpleNamespace(part=name, stage="build") for name in ORDER)
    fastened = {"frame_right": ("backrest", "frame_left")}
    run = SimpleNamespace(
        settings=SimpleNamespace(
            position_tolerance_m=0.01,
            orientation_tolerance_rad=0.1,
            run_time_limit_s=900.0,
            time_limit_s=None,
        ),
        report=SimpleNamespace(task_plan=SimpleNamespace(steps=built), recovery_plans=[], timings_s={}),
        backend=SimpleNamespace(task=loaded, fastened_to=lambda n: fastened.get(n, ())),
    )
    steps = [Step("seat", "build", lying, goal, np.array([0.0, 0, 1]), np.array([0.0, 0, -1]))]
    why = take_off.plan(run, current, (steps, "seat", goal), 0, (poses, None, None))
    assert why == "frame_right is fastened to backrest, put in after it: not taken off"
