"""Let go short of the goal and pushed home (issue 27, item 5: cabinet, drawer, chair).

The push geometry on a synthetic box; the task.yaml ``push`` entry and its errors; on the real
FurnitureBench drawer (skipped without its files): no hold works at a container's goal, but
one does at a release 2 to 8 cm back along its insertion, and the closed gripper pushes it home
with IK along the whole push inside the joint limits, as make_task checks it and as the arm
planner plans it.
"""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
import yaml
from fb_models import fb_on_table
from test_furniture_bench import pytestmark as _fetched  # noqa: F401  (the same skip rule)

from pr2_assembly.arm_planning import push_grasp, push_poses
from pr2_assembly.arm_planning.push_motion import FINGERTIP_M, PUSH_GAP_M, rear_point
from pr2_assembly.authoring.furniture_bench import files_root
from pr2_assembly.model import Part, load_task
from pr2_assembly.model.errors import TaskFileError
from pr2_assembly.model.task import Push

PUSH_STEP_KINDS = ("move", "approach", "grasp", "carry", "release", "retreat")
PUSH_STEP_KINDS += ("move", "approach", "push", "retreat")
"""A pushed step's segments: the carry to the release, then the push home."""


def _box_part(goal: np.ndarray) -> Part:
    mesh = trimesh.creation.box(extents=(0.10, 0.08, 0.04))
    return Part("box", mesh, "box.stl", goal, goal, 0.1)


def test_push_geometry_on_a_box():
    goal = np.eye(4)
    goal[:3, 3] = (0.6, 0.0, 0.72)
    part = _box_part(goal)
    direction = np.array([0.0, -1.0, 0.0])  # goes in along -y: pushed from its +y face
    point = rear_point(np.asarray(part.mesh.vertices), np.zeros(3), direction)
    assert point[1] == pytest.approx(0.04)  # on the rear (+y) face
    grasp = push_grasp(part, goal, direction, 0.0)
    np.testing.assert_allclose(grasp.tool_in_part[:3, 0], direction, atol=1e-12)  # fingertips lead
    assert grasp.tool_in_part[1, 3] == pytest.approx(0.04 + FINGERTIP_M)  # touching at the goal
    assert grasp.width == 0.0
    push = Push(direction, 0.03)
    np.testing.assert_allclose(push.release(goal)[:3, 3], (0.6, 0.03, 0.72))
    poses = push_poses(push, goal)
    np.testing.assert_allclose(poses[-1], goal, atol=1e-12)
    np.testing.assert_allclose(poses[0][:3, 3], (0.6, 0.03 + PUSH_GAP_M, 0.72), atol=1e-12)
    steps = np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1)
    assert steps.max() <= 0.01 + 1e-12
    high = push_grasp(part, goal, direction, 0.0, np.inf)
    assert 0.008 <= high.tool_in_part[2, 3] <= 0.02  # raised to the rear face's top edge


def test_task_yaml_push_entry_and_its_errors(tmp_path):
    trimesh.creation.box(extents=(0.1, 0.1, 0.1)).export(tmp_path / "b.stl")
    part = {"name": "b", "mesh": "b.stl", "initial": [0.6, 0, 0.8, 0, 0, 0], "goal": [0.6, 0.2, 0.8, 0, 0, 0]}
    data = {"name": "t", "robot": {"base_pose": [0, 0, 0, 0, 0, 0], "torso_height": 0.2}, "parts": [part]}

    def load(push):
        part["push"] = push
        (tmp_path / "task.yaml").write_text(yaml.safe_dump(data))
        return load_task(tmp_path)

    task = load({"direction": [0, 1, 0], "distance_m": 0.03})
    np.testing.assert_allclose(task.part("b").release[:3, 3], (0.6, 0.17, 0.8))
    assert task.part("b").push.as_data() == {"direction": [0.0, 1.0, 0.0], "distance_m": 0.03}
    for bad, field in (
        ({"direction": [0, 2, 0], "distance_m": 0.03}, "push.direction"),
        ({"direction": [0, 1, 0], "distance_m": 0.5}, "push.distance_m"),
        ({"direction": [0, 1, 0]}, "push"),
    ):
        with pytest.raises(TaskFileError, match=field.replace(".", r"\.")):
            load(bad)


@pytest.fixture(scope="module")
def drawer():
    """The real drawer on worlds/table as make_task places it (yaw 90 deg: it opens to the
    robot; at the table's front edge, the nearest place the assembly fits: the pushing gripper
    hangs past the edge), its insertion directions, and the reach model."""
    from pathlib import Path

    from pr2_assembly.authoring.assembly_placement import _assembly_positions, assembled_goals
    from pr2_assembly.authoring.task_layout import rotation
    from pr2_assembly.authoring.task_making import _reach_model
    from pr2_assembly.model import resolve_task_folder
    from pr2_assembly.task_planning import removal_directions

    if not (files_root() / "furniture_bench" / "config.py").is_file():
        pytest.skip("FurnitureBench files not fetched (make setup)")
    scene = load_task(resolve_task_folder("worlds/table"))
    model = fb_on_table("drawer")
    removals = removal_directions(model.goal_task(Path("/tmp/drawer")))
    turned = rotation("z", np.pi / 2) @ model.turn
    spin = rotation("z", np.pi / 2)[:3, :3]
    insertions = {n: -spin @ d for n, d in removals.items()}
    reach = _reach_model(scene, model.surface)
    for xy in _assembly_positions(model.sources, turned, model.surface, (0.6, 0.0)):  # make_task's order
        goals = assembled_goals(model.sources, turned, model.surface, xy)
        if xy[1] == 0.0 and _push_of(model, goals, insertions, reach, "drawer_container_bottom"):
            return model, goals, insertions, reach
    pytest.fail("no placement at y 0 pushes the drawer's bottom container home")


def _push_of(model, goals, insertions, reach, name):
    """make_task's push of part ``name`` at ``goals`` (a PushChoice), or None."""
    from pr2_assembly.authoring.assembly_placement import DEFAULT_TOLERANCE_M, goal_obstruction
    from pr2_assembly.authoring.grasp_holds import holds_at
    from pr2_assembly.authoring.push_release import find_push

    part, goal = model.parts[name], goals[name]
    obstruction = goal_obstruction(model.kept, model.parts, goals, name, DEFAULT_TOLERANCE_M)
    return find_push(reach, part, goal, insertions[name], holds_at(part, goal, reach.torso_inv), obstruction)


def test_drawer_container_is_pushed_home_where_no_hold_reaches_its_goal(drawer):
    from pr2_assembly.authoring.assembly_placement import DEFAULT_TOLERANCE_M, goal_obstruction
    from pr2_assembly.authoring.grasp_holds import holds_at
    from pr2_assembly.authoring.push_release import find_push

    model, goals, insertions, reach = drawer
    name = "drawer_container_bottom"
    part, goal = model.parts[name], goals[name]
    np.testing.assert_allclose(insertions[name], (1.0, 0.0, 0.0), atol=1e-9)  # into the box, away
    holds = holds_at(part, goal, reach.torso_inv)
    obstruction = goal_obstruction(model.kept, model.parts, goals, name, DEFAULT_TOLERANCE_M)
    assert not any(reach.verdict(h, goal, obstruction).works for h in holds)  # the diagnosis
    choice = find_push(reach, part, goal, insertions[name], holds, obstruction)
    assert choice is not None and 0.01 <= choice.push.distance_m <= 0.08
    assert reach.verdict(choice.hold, choice.push.release(goal), obstruction).works
    from pr2_assembly.arm_planning import follow_tools

    tools = reach.torso_inv @ (push_poses(choice.push, goal) @ choice.grasp.tool_in_part)
    track = follow_tools(reach.kin[choice.side], tools)
    assert track.success
    q, kin = track.q[choice.side], reach.kin[choice.side]
    assert len(q) == len(tools) and all(kin.within_limits(x) for x in q)
    assert np.abs(np.diff(q, axis=0)).max() < 0.25  # no branch jump along the push


def _drawer_task(drawer, pushed: str):
    """The drawer as a task: the box at its goal, ``pushed`` at its release (its push as
    make_task finds it), the other container off to the side on the table."""
    from dataclasses import replace
    from pathlib import Path

    from pr2_assembly.authoring.order_check import order_task

    model, goals, insertions, reach = drawer
    choice = _push_of(model, goals, insertions, reach, pushed)
    aside = {n: goals[n] @ np.eye(4) for n in goals}
    for name in goals:
        if name not in (pushed, model.base):
            aside[name] = goals[name].copy()
            aside[name][1, 3] += 0.3
    aside[pushed] = choice.push.release(goals[pushed])
    task = order_task(model.scene, model.parts, goals, aside, model.kept, Path("/tmp/drawer_push"),
                      model.tolerance, model.overlaps)  # fmt: skip
    parts = tuple(replace(p, push=choice.push) if p.name == pushed else p for p in task.parts)
    return replace(task, parts=parts)


@pytest.fixture(scope="module")
def bottom_push(drawer):
    """(task, segments): the drawer task with its bottom container at its release, and the arm
    planner's push segments for it; the two tests that play the push only read them."""
    from pr2_assembly.arm_planning.arm_planner import _joint_segment, make_planner
    from pr2_assembly.arm_planning.held_carry import set_static
    from pr2_assembly.arm_planning.push_step import push_segments

    task = _drawer_task(drawer, "drawer_container_bottom")
    part = task.part("drawer_container_bottom")
    return task, push_segments(make_planner(task), part, _joint_segment, set_static)


def test_the_pushed_drawer_seats_in_the_simulator(bottom_push):
    """The arm planner's push (IK per centimetre, joint limits) played in ODE: the closed
    fingertips push the real bottom container from its release into the box, within the
    assembly's tolerance of its goal, the box left in place (the gripper, tilted 30 deg, presses
    the container down into it: near its goal the contacts that hold it must not drag the box,
    which moved 1.2 mm under a rule that kept them at their depth, branch doorpush)."""
    from pr2_assembly.arm_planning import StepMotion
    from pr2_assembly.arm_planning.arm_types import GripperCommand, gripper_segment
    from pr2_assembly.model.geometry import pose_error
    from pr2_assembly.pipeline import InProcessBackend

    name = "drawer_container_bottom"
    task, segments = bottom_push
    part = task.part(name)
    assert isinstance(segments, list), segments
    assert [s.kind for s in segments] == ["move", "approach", "push", "retreat"]
    from pr2_assembly.arm_planning.push_motion import PUSH_GAP_M
    from pr2_assembly.robot.kinematics import ArmKinematics

    push = segments[2]
    kin = ArmKinematics(push.arms[0])
    assert all(kin.within_limits(q) for q in push.trajectory.positions)
    release = gripper_segment("release", [GripperCommand(push.arms[0], 0.0, 10.0)])
    backend = InProcessBackend(task)
    backend.reset()
    start = pose_error(backend.part_poses()[name], part.goal)[0]
    assert start == pytest.approx(part.push.distance_m, abs=1e-6)
    ok, message, _ = backend.execute_motion(StepMotion(name, push.arms, ("push",), (release, *segments), 0))
    assert ok, message
    backend.settle()
    position, rotation = pose_error(backend.part_poses()[name], part.goal)
    assert position < 0.01 and rotation < np.radians(3.0)  # the assembly's tolerance (assemble)
    box = pose_error(backend.part_poses()["drawer_box"], task.part("drawer_box").goal)
    assert box[0] < 5e-4 and box[1] < 2e-3  # left in place: 0.1 mm (1.2 mm / 0.22 deg, doorpush)
    assert PUSH_GAP_M + part.push.distance_m > position


def test_a_pushed_part_is_judged_after_its_push_and_given_way_from_its_release():
    """The monitor does not call a part misplaced between its release and the end of its push,
    and the simulator gives it its pushed contact rule over the same segments."""
    from pr2_assembly.arm_planning import MotionSegment, StepMotion
    from pr2_assembly.pipeline.backend import pushed_in
    from pr2_assembly.pipeline.monitor import Monitor

    kinds = PUSH_STEP_KINDS
    motion = StepMotion("p", ("left",), ("g",), tuple(MotionSegment(k, ("left",), None) for k in kinds), 0)
    released = [Monitor._released(motion, k) for k in range(len(kinds))]
    assert released == [False] * 8 + [True, True]
    assert [bool(pushed_in(motion, k)) for k in range(len(kinds))] == [False] * 4 + [True] * 6
    plain = StepMotion("p", ("left",), ("g",), motion.segments[:6], 0)
    assert [Monitor._released(plain, k) for k in range(6)] == [False] * 4 + [True, True]
    assert not any(pushed_in(plain, k) for k in range(6))


def test_a_push_run_one_segment_a_call_keeps_its_window_from_the_release():
    """The recovery runner sends a step's segments one a call: the backend keeps the pushed
    window open from the release of a part the task pushes home to the next grasp, carry or
    part (in assemble the push met its mates without their give, and ODE's solver failed)."""
    from types import SimpleNamespace

    from pr2_assembly.arm_planning import MotionSegment, StepMotion
    from pr2_assembly.pipeline import InProcessBackend

    task = SimpleNamespace(
        parts=(SimpleNamespace(name="p", push=object()), SimpleNamespace(name="q", push=None))
    )
    backend = InProcessBackend(task)

    def alone(part, kind):
        motion = StepMotion(part, ("left",), ("g",), (MotionSegment(kind, ("left",), None),), 0)
        return backend._push_window(motion, 0)

    kinds = PUSH_STEP_KINDS
    assert [bool(alone("p", k)) for k in kinds] == [False] * 4 + [True] * 6
    assert alone("q", "move") == ()  # another part's motion closes it
    assert [bool(alone("q", k)) for k in ("carry", "release", "retreat")] == [False] * 3  # not pushed
    alone("p", "release")
    assert alone("p", "grasp") == ()  # a re-grasp closes it


def test_the_pushed_drawer_seats_when_its_segments_run_one_a_call(bottom_push):
    """The same push played as the recovery runner plays a step (one segment a call, as in
    ``assemble``): the bottom container still seats and the box stays (before the backend kept
    the pushed window across calls, the push met the box without its give)."""
    from pr2_assembly.arm_planning import StepMotion
    from pr2_assembly.arm_planning.arm_types import GripperCommand, gripper_segment
    from pr2_assembly.model.geometry import pose_error
    from pr2_assembly.pipeline import InProcessBackend

    name = "drawer_container_bottom"
    task, segments = bottom_push
    part = task.part(name)
    release = gripper_segment("release", [GripperCommand(segments[2].arms[0], 0.0, 10.0)])
    backend = InProcessBackend(task)
    backend.reset()
    for segment in (release, *segments):
        one = StepMotion(name, segment.arms or ("left",), ("push",), (segment,), 0)
        ok, message, _ = backend.execute_motion(one)
        assert ok, message
        assert backend.sim.pushed == (name,)  # the window lasts from the release on
    backend.settle()
    position, rotation = pose_error(backend.part_poses()[name], part.goal)
    assert position < 0.01 and rotation < np.radians(3.0)
    box = pose_error(backend.part_poses()["drawer_box"], task.part("drawer_box").goal)
    assert box[0] < 0.005 and box[1] < 0.05


@pytest.mark.parametrize("code, slipped", [("SLIPPED", ("p",)), ("EXECUTION_FAILED", ())])
def test_a_failed_segment_names_slipped_parts_only_when_the_arms_ran_to_the_end(code, slipped):
    """A slip lets the arms finish the segment (the recovery goes on from its end); a path
    tolerance abort stops them mid-path, so no part is named and the run knows the arms are
    off the plan. Either failure, and the step's settle, close the push window."""
    from types import SimpleNamespace

    from pr2_assembly.arm_planning import StepMotion
    from pr2_assembly.model.errors import ErrorCode
    from pr2_assembly.pipeline import InProcessBackend

    task = SimpleNamespace(parts=(SimpleNamespace(name="p", push=object()),))
    backend = InProcessBackend(task)
    failed = SimpleNamespace(success=False, message="m", error_code=ErrorCode[code], slipped_parts=("p",))
    backend.sim = SimpleNamespace(
        pushed=(), push_start_depth={}, execute_many=lambda _t: failed, run_until_settled=lambda: None
    )
    backend._window = ("p",)
    segment = SimpleNamespace(kind="push", gripper=(), trajectory=object(), per_arm=lambda: {"left": None})
    motion = StepMotion("p", ("left",), ("g",), (segment,), 0)
    assert backend.execute_motion(motion) == (False, "push: m", slipped)
    assert backend._window == () and backend.sim.pushed == ()
    backend._window, backend.sim.pushed = ("p",), ("p",)
    backend.settle()
    assert backend._window == () and backend.sim.pushed == ()
