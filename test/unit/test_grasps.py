"""Grasp transforms, grasp proposals, one-arm holdability and the arm collision primitives."""

from pathlib import Path

import fcl
import numpy as np
import pytest
import trimesh

from pr2_assembly.arm_planning import grasps as gr
from pr2_assembly.arm_planning import one_arm_can_hold
from pr2_assembly.arm_planning.grasp_choice import candidates
from pr2_assembly.model import load_task
from pr2_assembly.model.geometry import invert, pose_from_xyzrpy
from pr2_assembly.robot import gripper
from pr2_assembly.robot.arm_collision import ArmCollisionChecker, gripper_shapes_in_tool
from pr2_assembly.robot.kinematics import ArmKinematics
from pr2_assembly.robot.robot_model import home

WORLDS = Path(__file__).resolve().parents[2] / "worlds"


@pytest.fixture(scope="module")
def tasks():
    return {name: load_task(WORLDS / name) for name in ("three_blocks", "long_board", "table")}


def checker_for(task):
    return ArmCollisionChecker.for_task(task)


def test_torso_pose_follows_urdf_and_torso_height(tasks):
    task = tasks["three_blocks"]
    torso = gripper.torso_pose(task)
    np.testing.assert_allclose(torso[:3, 3], [-0.05, 0.0, 0.790675 + task.robot.torso_height], atol=1e-9)
    np.testing.assert_allclose(torso[:3, :3], np.eye(3), atol=1e-12)


def test_gripper_pose_is_part_pose_times_grasp(tasks):
    task = tasks["three_blocks"]
    part = task.part("block_a")
    rng = np.random.default_rng(0)
    poses = np.stack([pose_from_xyzrpy(rng.uniform(-1, 1, 6)) for _ in range(5)])
    for grasp in part.grasps:
        world = gripper.gripper_poses(poses, grasp)
        in_torso = gripper.gripper_poses_in_torso(task, poses, grasp)
        for k in range(len(poses)):
            np.testing.assert_allclose(world[k], poses[k] @ grasp.tool_in_part, atol=1e-12)
            np.testing.assert_allclose(gripper.torso_pose(task) @ in_torso[k], world[k], atol=1e-12)


def test_offset_along_approach_backs_off_along_minus_tool_x(tasks):
    grasp = tasks["three_blocks"].part("block_a").grasps[0]
    tool = gripper.gripper_poses(tasks["three_blocks"].part("block_a").initial, grasp)
    backed = gripper.offset_along_approach(tool, 0.09)
    np.testing.assert_allclose(backed[:3, 3], tool[:3, 3] - 0.09 * tool[:3, 0], atol=1e-12)
    assert backed[2, 3] == pytest.approx(tool[2, 3] + 0.09)  # top-down grasp: pre-grasp above


def _hit_normal(mesh, origin, direction):
    hit = gr._first_hit(mesh, origin, direction)
    return None if hit is None else hit[1]


def test_cube_proposals_are_antipodal_and_narrow():
    cube = trimesh.creation.box(extents=(0.05, 0.05, 0.05))
    proposals = gr.propose_grasps(cube, seed=1)
    assert proposals
    palm = [s for s in gripper_shapes_in_tool(0.07)]
    cube_object = fcl.CollisionObject(fcl.Box(0.05, 0.05, 0.05), fcl.Transform())
    for grasp in proposals:
        tool = grasp.tool_in_part
        assert grasp.width <= 0.088 and grasp.arm == "any"
        assert abs(tool[:3, 0] @ tool[:3, 1]) < 1e-9
        for sign in (1.0, -1.0):  # jaws close on faces facing away from the tool point
            normal = _hit_normal(cube, tool[:3, 3], sign * tool[:3, 1])
            assert normal is not None and normal @ (sign * tool[:3, 1]) > 0.98
        for geometry, in_tool in palm:  # the open gripper misses the cube
            frame = tool @ in_tool
            obj = fcl.CollisionObject(geometry, fcl.Transform(frame[:3, :3], frame[:3, 3]))
            assert not fcl.collide(obj, cube_object, fcl.CollisionRequest(), fcl.CollisionResult())


def test_no_proposals_on_a_cube_wider_than_the_gripper():
    assert gr.propose_grasps(trimesh.creation.box(extents=(0.2, 0.2, 0.2)), seed=1) == ()


def test_thin_board_proposals_close_across_the_thickness():
    board = trimesh.creation.box(extents=(0.3, 0.2, 0.02))
    proposals = gr.propose_grasps(board, seed=2)
    assert proposals
    for grasp in proposals:
        assert grasp.width == pytest.approx(0.02, abs=1e-6)
        assert abs(grasp.tool_in_part[2, 1]) > 0.98  # closing along the board's z


def test_one_arm_holdability(tasks):
    board = tasks["long_board"].part("long_board")
    assert not one_arm_can_hold(board, board.grasp("end_right"))
    assert not one_arm_can_hold(board, board.grasp("edge_right"))
    block = tasks["three_blocks"].part("block_a")
    assert all(one_arm_can_hold(block, g) for g in block.grasps)
    top = tasks["table"].part("top_board")
    assert all(one_arm_can_hold(top, g) for g in top.grasps)  # the paper carries it with one arm
    assert gr.grasp_utilisation(board, board.grasp("end_right")) > 1.0  # it would slip


def test_long_board_goes_straight_to_the_two_arm_pair(tasks):
    task = tasks["long_board"]
    board = task.part("long_board")
    dense = np.stack([board.initial, board.goal])
    trials, unholdable = candidates(task, board, board.grasps, dense)
    assert [c.label for c in trials] == ["right/edge_right+left/edge_left"]
    assert set(unholdable) == {"edge_right", "edge_left", "end_right"}


def test_candidates_try_the_arm_on_the_part_side_first(tasks):
    task = tasks["three_blocks"]
    for name, first in (("block_a", "right"), ("block_c", "left")):
        part = task.part(name)
        trials, _ = candidates(task, part, part.grasps, part.initial[None])
        assert trials[0].sides == (first,)
        assert {c.sides for c in trials} == {("right",), ("left",)}


def test_home_is_collision_free_in_every_world():
    for folder in sorted(p for p in WORLDS.iterdir() if (p / "task.yaml").is_file()):
        task = load_task(folder)
        checker = checker_for(task)
        assert checker.check({"right": (home("right"), 0.0), "left": (home("left"), 0.0)}) == "", folder.name


def test_checker_sees_the_table_and_the_other_arm(tasks):
    task = tasks["three_blocks"]
    checker = checker_for(task)
    kin = ArmKinematics("right")
    torso = gripper.torso_pose(task)
    down = np.array([[0, 0, -1], [0, 1, 0], [1, 0, 0]], dtype=float).T  # approach -z
    for z, expect in ((0.75, False), (0.58, True)):  # table top at 0.60
        target = np.eye(4)
        target[:3, :3] = down
        target[:3, 3] = (0.55, -0.45, z)
        result = kin.ik(invert(torso) @ target, home("right"))
        assert result.success
        hit = checker.check({"right": (result.q, 0.02)})
        assert bool(hit) == expect, hit
        if expect:
            assert "work_table" in hit
    target[:3, 3] = (0.55, 0.0, 0.8)  # both grippers at the same point: the arms collide
    q = kin.ik(invert(torso) @ target, home("right")).q
    assert checker.check({"right": (q, 0.0)}) == ""
    mirrored = q * np.array([-1, 1, -1, 1, -1, 1, -1])
    checker.set_static_arm("left", mirrored)
    assert "l_" in checker.check({"right": (q, 0.0)})
    assert "r_" in checker.check({"right": (q, 0.0), "left": (mirrored, 0.0)})


def test_fingers_may_touch_the_grasped_part_only(tasks):
    task = tasks["three_blocks"]
    checker = checker_for(task)
    part = task.part("block_a")
    grasp = part.grasp("top_y")
    kin = ArmKinematics("right")
    tool = gripper.gripper_poses_in_torso(task, part.initial, grasp)
    q = kin.ik(tool, home("right")).q
    closed = checker.check({"right": (q, 0.0)})  # fingers shut inside the block
    assert "block_a" in closed and "finger" in closed
    assert checker.check({"right": (q, 0.0)}, touching="block_a") == ""
