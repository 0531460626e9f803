"""A squeezed part end to end: the arm planner's motion of a task's squeeze (both grippers
closed, the approach along the faces' normals, the press, the carry in step, the release by
backing off) on the life-size FurnitureBench square-table leg, and the same motion played by
the in-process backend's simulator, which carries the leg on the pads' friction alone."""

from __future__ import annotations

import numpy as np
import pytest
from life_size_leg import squeezed_leg_task

from pr2_assembly import arm_planning, base_planning
from pr2_assembly.arm_planning import squeeze_grasps
from pr2_assembly.authoring.furniture_bench import files_root
from pr2_assembly.model.frames import ARMS
from pr2_assembly.model.geometry import densify, invert, pose_error, translation
from pr2_assembly.model.plan_types import PartPath, Step
from pr2_assembly.object_planning import ArmScene
from pr2_assembly.pipeline.backend import InProcessBackend
from pr2_assembly.robot import robot_model
from pr2_assembly.robot.gripper import torso_pose
from pr2_assembly.robot.kinematics import ArmKinematics

pytestmark = pytest.mark.skipif(
    not (files_root() / "furniture_bench" / "config.py").is_file(),
    reason="FurnitureBench files not fetched (make setup)",
)


@pytest.fixture(scope="module")
def squeezed_leg():
    """The leg upright on a table in front of the robot with the squeezes make_task writes
    for it (read back as the loader reads them); its step and path."""
    task, _holds, _entries = squeezed_leg_task()
    start, goal = task.part("leg").initial, task.part("leg").goal
    up = translation(0, 0, 0.06)
    poses = np.array(densify([start, up @ start, up @ goal, goal], 0.01, np.radians(2.0)))
    step = Step("leg", "build", start, goal, np.array([0, 0, 1.0]), np.array([0, 0, -1.0]))
    path = PartPath("leg", poses, ("transfer",) * len(poses), 0.0, 0.0, 0.0, 0.0)
    plan = arm_planning.plan(task, [step], [path], seed=0, time_budget_s=5.0)
    return task, path, plan


def test_the_arm_planner_squeezes_carries_in_step_and_backs_off(squeezed_leg):
    task, path, plan = squeezed_leg
    assert plan.success, plan.message
    (motion,) = plan.motions
    kinds = [s.kind for s in motion.segments]
    assert kinds[:6] == ["move", "approach", "grasp", "carry", "release", "retreat"]
    assert motion.arms == ARMS and all(s.arms == ARMS for s in motion.segments[:6])
    for segment in motion.segments[:6]:
        assert all(c.position_m == 0.0 for c in segment.gripper)  # closed throughout
    press, stop = motion.segments[2].gripper, motion.segments[4].gripper
    assert all(c.max_effort_n > 30.0 for c in press) and all(c.max_effort_n == 0.0 for c in stop)
    hold = next(h for h in task.part("leg").squeezes if motion.grasp_names[0] == f"{h.name}_right")
    grasps = squeeze_grasps(hold)
    torso = torso_pose(task)
    kin = {side: ArmKinematics(side) for side in ARMS}
    carry = motion.segments[3].per_arm()
    for side in ARMS:  # both pads stay where the part's pose puts them, pressed in by the depth
        first, last = (torso @ kin[side].fk(carry[side].positions[k]) for k in (0, -1))
        for tool, part_pose in ((first, path.poses[0]), (last, path.poses[-1])):
            dpos, drot = pose_error(tool, part_pose @ grasps[side].tool_in_part)
            assert dpos < 1e-3 and drot < 1e-2
    approach = motion.segments[1].per_arm()
    for side in ARMS:  # the approach runs along the pad's normal from 3 cm + depth out
        a, b = (torso @ kin[side].fk(approach[side].positions[k]) for k in (0, -1))
        travel = b[:3, 3] - a[:3, 3]
        normal = (path.poses[0] @ np.append(hold.pad(side).normal, 0.0))[:3]
        assert np.linalg.norm(travel) == pytest.approx(0.03 + hold.depth_m, abs=1e-3)
        assert travel @ -normal == pytest.approx(np.linalg.norm(travel), abs=1e-4)
    for segment in motion.segments:
        for side, trajectory in segment.per_arm().items():
            names = robot_model.arm_joint_names(side)
            for k, name in enumerate(names):
                limits = robot_model.joint_limits(name)
                if limits.lower is not None and np.isfinite(limits.lower):
                    assert trajectory.positions[:, k].min() >= limits.lower - 1e-6, name
                    assert trajectory.positions[:, k].max() <= limits.upper + 1e-6, name


def test_the_simulator_carries_the_squeezed_leg_on_its_pads(squeezed_leg):
    task, _path, plan = squeezed_leg
    assert plan.success, plan.message
    backend = InProcessBackend(task)
    backend.reset()
    sim = backend.sim
    hold = {}
    drift = []

    def watch(s):
        if s.pads and not hold:  # pressed: the leg's pose in the right hand from now on
            hold["pose"] = invert(s.robot.arms["right"].tool_pose()) @ s.part_poses()["leg"]
        if len(s.pads) == 2:
            now = invert(s.robot.arms["right"].tool_pose()) @ s.part_poses()["leg"]
            drift.append(pose_error(now, hold["pose"]))

    sim.observer, sim.observer_period_s = watch, 0.05
    ok, message, slipped = backend.execute_motion(plan.motions[0])
    assert ok, message
    assert not slipped and not sim.pads  # the press ended with the release
    backend.settle()
    (result,) = [r for r in backend.evaluate(0.01, 0.05) if r["part"] == "leg"]
    drift = np.array(drift)
    assert len(drift) > 20 and drift[:, 0].max() < 0.003 and drift[:, 1].max() < 0.02  # m, rad
    assert result["success"], result


def test_the_object_and_base_planners_carry_a_squeeze_as_a_two_arm_choice(squeezed_leg):
    task, path, plan = squeezed_leg
    leg = task.part("leg")
    found, _notes = arm_planning.candidates(task, leg, leg.grasps, path.poses)
    assert [c.label for c in found] == [f"right/{h.name}_right+left/{h.name}_left" for h in leg.squeezes]
    held = dict(zip(plan.motions[0].arms, plan.motions[0].grasps))
    assert arm_planning.held_squeeze(leg, held) is leg.squeezes[0]
    only = base_planning.restrict_grasps(task, "leg", held).part("leg")  # pick, drive, place
    assert only.grasps == () and only.squeezes == (leg.squeezes[0],)
    scene = ArmScene(task)  # the approach and retreat of the squeeze, as the planners check them
    carry = plan.motions[0].segments[3].per_arm()
    track = {s: carry[s].positions[[0, -1]] for s in ARMS}
    assert scene.escapes("leg", path.poses[[0, -1]], held, track).success


def test_pick_drive_place_ends_the_pick_pressing_and_the_place_backs_off(squeezed_leg):
    """The two halves of pick, drive, place (here without the drive): the pick half stops after
    the carry with both hands pressing; the place half starts there, carries, stops pressing
    and backs off along the normals."""
    task, path, _plan = squeezed_leg
    step = Step("leg", "build", path.poses[0], path.poses[-1], np.array([0, 0, 1.0]), np.array([0, 0, -1.0]))
    middle = len(path.poses) // 2
    halves = [
        PartPath("leg", p, ("transfer",) * len(p), 0.0, 0.0, 0.0, 0.0)
        for p in (path.poses[: middle + 1], path.poses[middle:])
    ]
    pick = arm_planning.plan(task, [step], [halves[0]], seed=0, hold_last=True)
    assert pick.success, pick.message
    kinds = [s.kind for s in pick.motions[0].segments]
    assert kinds == ["move", "approach", "grasp", "carry"]  # still pressing, arms where they stopped
    held = dict(zip(pick.motions[0].arms, pick.motions[0].grasps))
    place = arm_planning.plan(task, [step], [halves[1]], seed=0, held=held, start_q=pick.final_positions)
    assert place.success, place.message
    kinds = [s.kind for s in place.motions[0].segments]
    assert kinds[:3] == ["carry", "release", "retreat"]
    stop = place.motions[0].segments[1].gripper
    assert {(c.side, c.position_m, c.max_effort_n) for c in stop} == {("right", 0.0, 0.0), ("left", 0.0, 0.0)}
