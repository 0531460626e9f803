"""The fast checks of base planning answer as the plain ones: remembered free poses, the batched
body pose, the shared arm meshes and the remembered grasp proposals."""

from __future__ import annotations

from dataclasses import replace

import fcl
import numpy as np
import pytest
import trimesh
from conftest import WORLDS

from pr2_assembly import base_planning, task_planning
from pr2_assembly.arm_planning import proposed_grasps
from pr2_assembly.base_planning import base_motion, base_planner, placement, step_reach
from pr2_assembly.base_planning.robot_body import PlanarValidity, RobotBody
from pr2_assembly.model import RobotSetup, load_task
from pr2_assembly.model.collision import CollisionWorld
from pr2_assembly.robot import arm_collision, link_shapes
from pr2_assembly.robot.base import planar_pose


@pytest.fixture(scope="module")
def two_tables():
    task = load_task(WORLDS / "two_tables")
    return task, placement.base_world(task, {p.name: p.initial for p in task.parts})


def _plain(body, world):
    """The collision query every check made before."""
    return lambda x, y, yaw: not body.set_pose(planar_pose(x, y, yaw)).collides(world)


def _walk(seed: int, count: int, lower, upper) -> np.ndarray:
    """A random walk (count, 3) of planar poses in 3 mm / 0.01 rad steps, restarted at random."""
    rng = np.random.default_rng(seed)
    poses, here = [], rng.uniform(lower, upper)
    for k in range(count):
        here = rng.uniform(lower, upper) if k % 200 == 0 else here + rng.normal(0, [0.003, 0.003, 0.01])
        poses.append(here.copy())
    return np.array(poses)


@pytest.mark.parametrize("padding", [0.0, 0.03])
def test_remembered_free_poses_answer_as_the_collision_query(two_tables, padding):
    _, world = two_tables
    memo, plain = PlanarValidity(RobotBody(0.2, padding), world), _plain(RobotBody(0.2, padding), world)
    walk = _walk(7, 3000, (-0.9, -2.6, -np.pi), (0.9, 0.9, np.pi))  # among both tables
    answers = [memo(*p) for p in walk]
    assert answers == [plain(*p) for p in walk]
    assert 0 < sum(answers) < len(answers)  # free and colliding poses both met
    assert memo.measured < 0.5 * memo.queries  # most answered from memory


def test_the_reach_bound_holds_the_body_and_held_part(two_tables):
    task, _ = two_tables
    leg = task.part("leg_far_right")
    held = (leg.mesh, planar_pose(0.7, -0.2, 0.3))  # a leg held out in front, turned
    for body in (RobotBody(0.1, 0.03), RobotBody(0.3, 0.0, held=held)):
        ring = CollisionWorld()  # a tall ring just outside the bound: the body cannot touch it
        ring.add("ring", trimesh.creation.annulus(body.reach_m + 1e-3, body.reach_m + 0.3, 4.0), np.eye(4))
        assert not body.set_pose(np.eye(4)).collides(ring)
        tight = CollisionWorld()
        tight.add("ring", trimesh.creation.annulus(0.9 * body.reach_m, body.reach_m + 0.3, 4.0), np.eye(4))
        assert body.collides(tight)  # and the bound is not loose by a tenth


def test_the_batched_pose_places_every_piece_as_fcl_transforms_did(two_tables):
    _, world = two_tables
    body, reference = RobotBody(0.2, 0.03), RobotBody(0.2, 0.03)
    for x, y, yaw in _walk(3, 60, (-0.9, -2.6, -np.pi), (0.9, 0.9, np.pi)):
        pose = planar_pose(x, y, yaw)
        body.set_pose(pose)
        for obj, offset in zip(reference.objects, reference._offsets):
            frame = pose @ offset
            obj.setTransform(fcl.Transform(frame[:3, :3], frame[:3, 3]))
        reference.manager.update()
        assert body.collides(world) == reference.collides(world)
        assert body.clearance(world) == pytest.approx(reference.clearance(world), abs=1e-9)


def test_a_drive_with_remembered_poses_is_the_same_path(two_tables):
    task, world = two_tables
    body = RobotBody(0.2, base_planner.DRIVE_CLEARANCE_M)
    start, goal = np.array([0.0, 0.0, 0.0]), np.array([0.02, -1.98, 0.0])
    bounds = base_planner._bounds(task, start, goal)
    paths = [
        base_motion.plan_path(valid, start, goal, bounds, radius_m=1.0, time_budget_s=5.0, seed=11)
        for valid in (
            PlanarValidity(body, world),
            _plain(RobotBody(0.2, base_planner.DRIVE_CLEARANCE_M), world),
        )
    ]
    assert paths[0] is not None and np.array_equal(paths[0], paths[1])


def test_a_base_plan_with_remembered_poses_matches_the_plain_one(monkeypatch):
    task = load_task(WORLDS / "three_blocks")
    steps = task_planning.plan(task).steps
    far = replace(task, robot=RobotSetup(planar_pose(-0.6, 0.3, 0.4), 0.2))
    fast = base_planning.plan(far, steps, seed=3)
    monkeypatch.setattr(base_planner, "PlanarValidity", _plain)
    plain = base_planning.plan(far, steps, seed=3)
    assert fast.success and plain.success
    assert [m.as_dict() for m in fast.moves] == [m.as_dict() for m in plain.moves]
    assert fast.min_clearance_m == plain.min_clearance_m


def test_remembered_grasp_proposals_are_the_proposals(two_tables):
    task, _ = two_tables
    part = task.part("top_board")
    first = step_reach._proposed(part, part.initial)
    fresh = proposed_grasps(part, part.initial)
    assert [g.name for g in first] == [g.name for g in fresh]
    assert all(np.array_equal(a.tool_in_part, b.tool_in_part) for a, b in zip(first, fresh))
    assert step_reach._proposed(part, part.initial) is first
    legs = [task.part(n) for n in ("leg_far_right", "leg_near_left")]  # equal meshes, other objects
    assert legs[0].mesh is not legs[1].mesh
    assert step_reach._proposed(legs[0], legs[0].initial) is step_reach._proposed(legs[1], legs[1].initial)
    turned = part.initial @ np.diag([1.0, -1.0, -1.0, 1.0])  # upside down: another up direction
    assert step_reach._proposed(part, turned) is not first


def test_shared_arm_meshes_check_as_fresh_ones(monkeypatch):
    task = load_task(WORLDS / "table")
    shared = arm_collision.ArmCollisionChecker.for_task(task)
    again = arm_collision.ArmCollisionChecker.for_task(task)
    meshes = [s for s in shared.arms["right"].padded.shapes if isinstance(s.geometry, fcl.BVHModel)]
    assert meshes and all(
        a.geometry is b.geometry
        for a, b in zip(
            meshes, (s for s in again.arms["right"].padded.shapes if isinstance(s.geometry, fcl.BVHModel))
        )
    )
    monkeypatch.setattr(link_shapes, "_mesh_shape", link_shapes._mesh_shape.__wrapped__)
    fresh = arm_collision.ArmCollisionChecker.for_task(task)
    rng = np.random.default_rng(5)
    kin = shared.arms["right"].kin
    lower, upper = np.maximum(kin.lower, -np.pi), np.minimum(kin.upper, np.pi)  # the wrist rolls on
    answers = []
    for _ in range(300):
        q = rng.uniform(lower, upper)
        moving = {"right": (q, 0.04)}
        answers.append(shared.check(moving))
        assert answers[-1] == fresh.check(moving)
    assert any(answers) and not all(answers)
