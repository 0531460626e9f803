"""Arm planning: joint steps and limits along trajectories, timing, collisions, failures, two arms."""

import functools
import itertools
from pathlib import Path

import numpy as np
import pytest
from conftest import NEAR_SINGULAR_Q, NEAR_SINGULAR_STEP

from pr2_assembly import object_planning, task_planning
from pr2_assembly.arm_planning import arm_planner
from pr2_assembly.arm_planning.arm_paths import densify_path
from pr2_assembly.arm_planning.arm_types import DEFAULT_MAX_JOINT_STEP_RAD
from pr2_assembly.arm_planning.timing import finite_differences
from pr2_assembly.model import load_task
from pr2_assembly.model.errors import ErrorCode, RequestError
from pr2_assembly.model.frames import ARMS
from pr2_assembly.model.geometry import densify, invert, translation
from pr2_assembly.model.plan_types import PartPath, Step
from pr2_assembly.robot.arm_collision import ArmCollisionChecker, CarriedPart
from pr2_assembly.robot.gripper import torso_pose
from pr2_assembly.robot.kinematics import ArmKinematics
from pr2_assembly.robot.robot_model import HOME_POSITIONS, arm_joint_names, home, moveit_joint_limits

WORLDS = Path(__file__).resolve().parents[2] / "worlds"
KIN = {side: ArmKinematics(side) for side in ARMS}
TOL = 1e-6


def lift_path(part, start, target, height=0.1) -> PartPath:
    """Lift, move over, lower: the part path a test can build without the object planner."""
    poses = np.array(
        densify(
            [start, translation(0, 0, height) @ start, translation(0, 0, height) @ target, target],
            0.01,
            np.radians(2.0),
        )
    )
    return PartPath(part, poses, ("transfer",) * len(poses), 0.0, 0.0, 0.0, 0.0)


def hand_made(task):
    steps, paths = [], []
    for part in task.parts:
        if part.needs_move:
            steps.append(
                Step(
                    part.name, "build", part.initial, part.goal, np.array([0, 0, 1.0]), np.array([0, 0, -1.0])
                )
            )
            paths.append(lift_path(part.name, part.initial, part.goal))
    return steps, paths


def check_segments(plan, max_step=DEFAULT_MAX_JOINT_STEP_RAD):
    """Limits, joint steps, timing and continuity of every trajectory; arms start and end HOME."""
    q = {side: home(side) for side in ARMS}
    for motion in plan.motions:
        for segment in motion.segments:
            for side, traj in segment.per_arm().items():
                kin, names = KIN[side], arm_joint_names(side)
                np.testing.assert_allclose(traj.positions[0], q[side], atol=1e-9)
                assert np.all(traj.positions >= kin.lower - TOL) and np.all(traj.positions <= kin.upper + TOL)
                steps = np.abs(np.diff(traj.positions, axis=0))
                assert steps.size == 0 or steps.max() <= max_step + 1e-9, (motion.part, segment.kind)
                assert steps.size == 0 or steps[:, kin.continuous].max() < np.pi / 2  # no 2 pi jumps
                limits = np.array([moveit_joint_limits(n) for n in names])
                if len(traj.times) > 1:
                    v, a = finite_differences(traj.times, traj.positions)
                    assert np.all(np.abs(v) <= limits[:, 0] * (1 + TOL))
                    assert np.all(np.abs(a) <= limits[:, 1] * (1 + TOL))
                q[side] = traj.positions[-1]
    for side in ARMS:
        np.testing.assert_allclose(q[side], home(side), atol=1e-9)


def replay(task, steps, paths, plan):
    """Re-check every trajectory waypoint for collisions, with the carried part posed by FK."""
    torso = torso_pose(task)
    checker = ArmCollisionChecker.for_task(task)
    q, gap = {s: home(s) for s in ARMS}, {s: 0.0 for s in ARMS}
    for step, path, motion in zip(steps, paths, plan.motions):
        checker.set_part_pose(step.part, path.poses[0])
        grasps = dict(zip(motion.arms, motion.grasps))
        dense = densify_path(path.poses)[0]
        for segment in motion.segments:
            for command in segment.gripper:
                gap[command.side] = (
                    grasps[command.side].width if segment.kind == "grasp" else command.position_m
                )
            if segment.kind == "release":
                checker.set_part_pose(step.part, path.poses[-1])
            checker.static.clear()
            for side in ARMS:
                if side not in segment.arms:
                    checker.set_static_arm(side, q[side], gap[side])
            for side, traj in segment.per_arm().items():
                q[side] = traj.positions[-1]
            per_arm = segment.per_arm()
            for k in range(len(segment.trajectory.times) if segment.trajectory else 0):
                moving = {s: (per_arm[s].positions[k], gap[s]) for s in per_arm}
                carried = None
                if segment.kind == "carry":
                    poses = [
                        torso @ KIN[s].fk(moving[s][0]) @ invert(grasps[s].tool_in_part) for s in per_arm
                    ]
                    for pose in poses:  # every arm's IK holds the part where the path has it
                        assert np.min(np.linalg.norm(dense[:, :3, 3] - pose[:3, 3], axis=1)) < 1e-4
                    carried = CarriedPart(step.part, poses[0], segment.arms)
                assert checker.check(moving, carried) == "", (motion.part, segment.kind, k)


@pytest.fixture(scope="module")
def three_blocks():
    task = load_task(WORLDS / "three_blocks")
    steps, paths = hand_made(task)
    return task, steps, paths, arm_planner.plan(task, steps, paths, seed=0)


def test_three_blocks_hand_made_paths(three_blocks):
    task, steps, paths, plan = three_blocks
    assert plan.success, plan.message
    assert [m.part for m in plan.motions] == [s.part for s in steps]
    kinds = [s.kind for s in plan.motions[0].segments]
    assert kinds[-6:] == ["move", "approach", "grasp", "carry", "release", "retreat"]
    assert plan.motions[-1].segments[-1].kind == "move"  # back home
    check_segments(plan)
    replay(task, steps, paths, plan)
    assert plan.final_positions == pytest.approx(HOME_POSITIONS)


def test_gripper_commands(three_blocks):
    _, _, _, plan = three_blocks
    segments = {s.kind: s for s in plan.motions[0].segments}
    grasp = plan.motions[0].grasps[0]
    (close,) = segments["grasp"].gripper
    (release,) = segments["release"].gripper
    assert close.position_m < grasp.width < release.position_m <= 0.09
    assert close.max_effort_n > 0 and segments["grasp"].trajectory is None


def test_carry_follows_the_part_path(three_blocks):
    task, _, paths, plan = three_blocks
    motion = plan.motions[0]
    carry = next(s for s in motion.segments if s.kind == "carry")
    side, grasp = motion.arms[0], motion.grasps[0]
    traj = carry.per_arm()[side]
    torso = torso_pose(task)
    for k in (0, len(traj.times) - 1):
        part_pose = torso @ KIN[side].fk(traj.positions[k]) @ invert(grasp.tool_in_part)
        np.testing.assert_allclose(part_pose, paths[0].poses[0 if k == 0 else -1], atol=1e-4)


def test_scaling_slows_the_motion_and_is_validated(three_blocks):
    task, steps, paths, plan = three_blocks
    slow = arm_planner.plan(task, steps[:1], paths[:1], velocity_scaling=0.5, acceleration_scaling=0.5)
    assert slow.success
    assert slow.motions[0].duration_s > plan.motions[0].duration_s
    for bad in (0.0, 1.5):
        with pytest.raises(RequestError):
            arm_planner.plan(task, steps, paths, velocity_scaling=bad)
    with pytest.raises(RequestError):
        arm_planner.plan(task, steps, paths, start_q={"r_not_a_joint": 0.0})
    with pytest.raises(RequestError):
        arm_planner.plan(task, steps, paths[:1])


def test_unreachable_part_names_the_waypoint(three_blocks):
    task, _, _, _ = three_blocks
    part = task.part("block_a")
    far = translation(2.0, 0.0, 0.0) @ part.goal
    path = lift_path(part.name, part.initial, far)
    step = Step(part.name, "build", part.initial, far, np.array([0, 0, 1.0]), np.array([0, 0, -1.0]))
    plan = arm_planner.plan(task, [step], [path])
    assert not plan.success
    assert plan.error_code == ErrorCode.UNREACHABLE
    assert plan.failed_part == "block_a"
    assert 0 < plan.failed_waypoint < len(path.poses) - 1
    assert f"waypoint {plan.failed_waypoint}" in plan.message and "block_a" in plan.message
    reach = [np.linalg.norm(p[:3, 3] - part.initial[:3, 3]) for p in path.poses[: plan.failed_waypoint]]
    assert max(reach) > 0.1  # it got past the lift before losing reach


def test_long_board_uses_both_arms():
    task = load_task(WORLDS / "long_board")
    steps, paths = hand_made(task)
    plan = arm_planner.plan(task, steps, paths)
    assert plan.success, plan.message
    motion = plan.motions[0]
    assert motion.arms == ("right", "left") and motion.grasp_names == ("edge_right", "edge_left")
    carry = next(s for s in motion.segments if s.kind == "carry")
    assert carry.trajectory.positions.shape[1] == 14 and set(carry.per_arm()) == {"right", "left"}
    check_segments(plan)
    replay(task, steps, paths, plan)


@functools.cache  # the table's task and object plans serve four tests; arm planning reads them only
def _pipeline(world):
    task = load_task(WORLDS / world)
    task_plan = task_planning.plan(task)
    assert task_plan.success, f"task planner: {task_plan.message}"
    object_plan = object_planning.plan(task, task_plan.steps, time_budget_s=20.0, seed=0)
    assert object_plan.success, f"object planner: {object_plan.message}"
    return task, task_plan.steps, object_plan.paths


@pytest.mark.parametrize("world", ["three_blocks", "stacked_blocks", "long_board", "table", "bookshelf"])
def test_every_world_through_the_pipeline(world):
    task, steps, paths = _pipeline(world)
    plan = arm_planner.plan(task, steps, paths, seed=0)
    done = len(plan.motions)
    if world in ("three_blocks", "stacked_blocks", "long_board"):
        assert plan.success, plan.message
    if plan.success:
        check_segments(plan)
    else:  # a failure names the part and its waypoint; the steps before it are still valid
        assert plan.failed_part == steps[done].part and "waypoint" in plan.message
    replay(task, steps[:done], paths[:done], plan)


@pytest.mark.parametrize("seed", [2, 4, 7])
def test_the_tables_first_leg_beside_the_standing_board_has_a_grasp(seed):
    """Seeds whose 8 best proposals all came from above, where the real-size forearm meets the
    board rack (PLANNER_PROPOSALS): the first leg plans, and its grasp clears the board."""
    task, steps, paths = _pipeline("table")
    plan = arm_planner.plan(task, steps[:1], paths[:1], seed=seed)
    assert plan.success, plan.message
    check_segments(plan)


def _box_on_the_straight_line(seed: int):
    """(ctx, q_a, q_b): HOME to a low reach of the right arm, a box where the straight joint
    line between them puts the wrist."""
    from pr2_assembly.arm_planning.arm_paths import ArmContext
    from pr2_assembly.model.shapes import box_mesh

    torso = translation(-0.05, 0.0, 0.990675)
    q_a = home("right")
    target = np.eye(4)
    target[:3, :3] = np.array([[0, 0, -1], [0, 1, 0], [1, 0, 0]], dtype=float).T
    target[:3, 3] = (0.6, -0.3, -0.2)
    q_b = KIN["right"].ik(target, q_a).q
    wrist = (torso @ KIN["right"].link_poses(0.5 * (q_a + q_b))["r_wrist_roll_link"])[:3, 3]
    obstacles = [("box", box_mesh((0.1, 0.1, 0.1)), translation(*wrist))]
    checker = ArmCollisionChecker(obstacles, [], torso, np.eye(4))
    checker.set_static_arm("left", home("left"))
    return ArmContext(KIN, checker, 0.25, seed=seed, time_budget_s=4.0), q_a, q_b


def test_joint_move_goes_around_an_obstacle_with_rrtconnect():
    from pr2_assembly.arm_planning import joint_moves

    ctx, q_a, q_b = _box_on_the_straight_line(seed=3)
    checker = ctx.checker
    assert checker.check({"right": (0.5 * (q_a + q_b), 0.0)})
    path, reason = joint_moves.joint_move(ctx, {"right": q_a}, {"right": q_b}, {"right": 0.0})
    assert path is not None, reason
    np.testing.assert_allclose(path[0], q_a)
    np.testing.assert_allclose(path[-1], q_b)
    assert np.abs(np.diff(path, axis=0)).max() <= 0.05 + 1e-9
    assert all(checker.check({"right": (q, 0.0)}) == "" for q in path)


def test_joint_move_chords_are_clear_at_the_fine_step_and_only_bulges_are_rechecked():
    """The RRT path is searched at the coarse step, but every chord of the returned path is clear
    at JOINT_CHECK_STEP_RAD (what the played spline's check skips); a straight timed move has no
    sample off its chords, a corner has some, and those are the ones checked."""
    from pr2_assembly.arm_planning import arm_verify, joint_moves
    from pr2_assembly.arm_planning.arm_types import JOINT_CHECK_STEP_RAD, timed_segment
    from pr2_assembly.arm_planning.timing import hermite_between

    ctx, q_a, q_b = _box_on_the_straight_line(seed=5)
    checker = ctx.checker
    path, reason = joint_moves.joint_move(ctx, {"right": q_a}, {"right": q_b}, {"right": 0.0})
    assert path is not None, reason
    for a, b in itertools.pairwise(path):
        steps = max(1, int(np.ceil(np.max(np.abs(b - a)) / JOINT_CHECK_STEP_RAD)))
        assert all(checker.check({"right": (a + (b - a) * k / steps, 0.0)}) == "" for k in range(steps + 1))

    straight = np.linspace(q_a, q_a + 0.4, 9)
    samples, segment = hermite_between(
        timed_segment("move", ("right",), straight).trajectory, JOINT_CHECK_STEP_RAD
    )
    assert len(samples) > 0
    assert not arm_verify._off_chord(samples, straight[segment], straight[segment + 1]).any()
    pan, lift = np.eye(7)[0] * 0.4, np.eye(7)[1] * 0.4
    corner = np.vstack([np.linspace(q_a, q_a + pan, 9), q_a + pan + lift])
    traj = timed_segment("move", ("right",), corner).trajectory
    samples, segment = hermite_between(traj, JOINT_CHECK_STEP_RAD)
    off = arm_verify._off_chord(samples, corner[segment], corner[segment + 1])
    assert off.any() and set(segment[off]) >= {len(corner) - 2}
    assert arm_verify.interpolation_hit(ctx, traj, ("right",), {"right": 0.0}, chords_checked=True) == ""


def test_part_pose_reachable():
    task = load_task(WORLDS / "three_blocks")
    part = task.part("block_a")
    assert arm_planner.part_pose_reachable(task, "block_a", part.initial)
    assert not arm_planner.part_pose_reachable(task, "block_a", translation(2.0, 0.0, 0.0) @ part.initial)


def test_follow_refines_a_near_singular_tool_step():
    """A 1 cm step that needs a 0.36 rad joint step is followed in 1 mm parts, every one small."""
    from pr2_assembly.arm_planning.arm_paths import ArmContext, follow

    q0 = NEAR_SINGULAR_Q
    start = KIN["right"].fk(q0)
    goal = start.copy()
    goal[:3, 3] += NEAR_SINGULAR_STEP
    checker = ArmCollisionChecker([], [], translation(-0.05, 0.0, 0.990675), np.eye(4))
    ctx = ArmContext(KIN, checker, 0.25)
    result = follow(ctx, {"right": np.stack([start, goal])}, {"right": q0}, {"right": 0.0})
    assert result.success, result.reason
    path = result.q["right"]
    assert len(path) == 11 and np.abs(np.diff(path, axis=0)).max() <= 0.25
    np.testing.assert_allclose(path[0], q0)
    assert KIN["right"].pose_error(path[-1], goal)[0] < 1e-5


def test_a_held_part_may_touch_only_its_holders_fingers(three_blocks):
    """The holder's fingers are left out of the held part's query (they always touch it); an
    arm that does not hold it is still checked with its fingers."""
    task, steps, _paths, plan = three_blocks
    motion = plan.motions[0]
    carry = next(s for s in motion.segments if s.kind == "carry")
    (side,) = motion.arms
    grasp = motion.grasps[0]
    q = carry.per_arm()[side].positions[0]
    pose = torso_pose(task) @ KIN[side].fk(q) @ invert(grasp.tool_in_part)
    checker = ArmCollisionChecker.for_task(task)
    moving = {side: (q, grasp.width)}
    assert checker.check(moving, CarriedPart(steps[0].part, pose, (side,))) == ""
    other = "left" if side == "right" else "right"
    unheld = checker.check(moving, CarriedPart(steps[0].part, pose, (other,)))
    assert unheld.endswith(f"hits {steps[0].part}") and "finger" in unheld, unheld
