"""The arm's side of a carry, checked as the arm planner will run it: collisions, approach, retreat.

Given the joint track of a carry (:func:`~pr2_assembly.arm_planning.follow_path`), every waypoint
is checked with the arm planner's :class:`ArmCollisionChecker` (the part attached, the idle arm
at HOME, where the arm planner parks it), and the Cartesian approach to the grasp and the
retreat after the release are computed with the arm planner's own :func:`~pr2_assembly.arm_planning.escape`
from the track's first and last configurations. Poses are world 4x4 arrays; units m, rad.
"""

from __future__ import annotations

import numpy as np

from pr2_assembly.arm_planning import (
    DEFAULT_MAX_JOINT_STEP_RAD,
    ArmContext,
    PathCheck,
    densify_path,
    escape,
    first_solutions,
    kinematics,
    release_escape,
    resolved_carry,
    squeeze_escape,
    squeezed,
)
from pr2_assembly.model.frames import ARMS
from pr2_assembly.robot.arm_collision import ArmCollisionChecker, CarriedPart
from pr2_assembly.robot.gripper import gripper_poses_in_torso, open_width, torso_pose
from pr2_assembly.robot.robot_model import home

ESCAPE_BUDGET_S = 0.5  # unused by escape (Cartesian only); the context requires a value


class ArmScene:
    """The arm planner's collision scene of a task, kept at the parts' current poses."""

    def __init__(self, task):
        self.task = task
        self.torso = torso_pose(task)
        self.checker = ArmCollisionChecker.for_task(task)
        self.q = {side: home(side) for side in ARMS}  # where the arm planner leaves the arms
        self.ends: dict = {}  # configurations after the retreat of the last successful check
        self.ctx = ArmContext(kinematics(), self.checker, DEFAULT_MAX_JOINT_STEP_RAD, 0, ESCAPE_BUDGET_S)

    def stand(self, task) -> None:
        """The robot of ``task`` (a task of the same obstacles and parts) standing where it
        stands, every part where ``task`` puts it, the arms parked HOME: as ``ArmScene(task)``,
        without building the scene's collision geometry again."""
        self.task = task
        self.torso = torso_pose(task)
        self.checker.move_robot(self.torso, task.robot.base_pose)
        self.checker.static.clear()
        self.q = {side: home(side) for side in ARMS}
        self.ends = {}
        for part in task.parts:  # only the parts that moved: a move rebuilds the broad phase
            if not np.array_equal(self.checker.part_pose(part.name), part.initial):
                self.checker.set_part_pose(part.name, part.initial)

    def sync(self, world_poses: dict) -> None:
        """Put every part at its current pose (4, 4)."""
        for name, pose in world_poses.items():
            self.checker.set_part_pose(name, pose)

    def commit(self, ends: dict) -> None:
        """The step is done: its arms stay where they retreated to, the others are parked HOME."""
        self.q = {side: np.asarray(ends[side]) if side in ends else home(side) for side in ARMS}

    def _escape(self, part: str, pose: np.ndarray, grasps: dict, start: dict, release: bool = True):
        """The gripper(s) backing out of the grasp with the part resting at ``pose`` (a Follow):
        after a release with the arm planner's openings (:func:`release_escape`), else (the
        approach, played backwards) opened as it approaches."""
        self.checker.set_part_pose(part, pose)
        tools = {s: gripper_poses_in_torso(self.task, pose, g) for s, g in grasps.items()}
        held = self.task.part(part)
        if squeezed(held, grasps):  # closed grippers backing off the faces they press
            return squeeze_escape(self.ctx, held, tools, start, grasps)
        if release:
            return release_escape(self.ctx, tools, start, grasps, self.torso)[0]
        gaps = {s: open_width(g) for s, g in grasps.items()}
        return escape(self.ctx, tools, start, gaps, self.torso)

    def retreat_starts(self, part: str, target: np.ndarray, side: str, grasp) -> list[np.ndarray]:
        """IK solutions at the part's target (4, 4) from which the gripper can retreat."""
        kin = kinematics()[side]
        tool = gripper_poses_in_torso(self.task, target, grasp)
        found = []
        for q in first_solutions(kin, tool, self.q[side]):
            if self._escape(part, target, {side: grasp}, {side: q}).success:
                found.append(q)
        self.checker.set_part_pose(part, target)
        return found

    def _park_idle(self, sides) -> None:
        self.checker.static.clear()
        for side in ARMS:
            if side not in sides:
                self.checker.set_static_arm(side, home(side))

    def collisions(self, part: str, poses: np.ndarray, grasps: dict, track: dict) -> PathCheck:
        """Arm collisions at every waypoint of the carry ``track`` (side -> (N, 7)), part attached."""
        sides = tuple(s for s in ARMS if s in grasps)
        self._park_idle(sides)
        for k, pose in enumerate(poses):
            moving = {s: (track[s][k], grasps[s].width) for s in sides}
            hit = self.checker.check(moving, CarriedPart(part, pose, sides))
            if hit:
                return PathCheck(False, k, hit)
        return PathCheck(True, q=track)

    def escapes(self, part: str, poses: np.ndarray, grasps: dict, track: dict) -> PathCheck:
        """The approach to the grasp and the retreat after the release, from the track's ends.

        On success :attr:`ends` holds the configurations after the retreat (for :meth:`commit`).
        """
        sides = tuple(s for s in ARMS if s in grasps)
        self._park_idle(sides)
        for index, what in ((0, "approach"), (len(poses) - 1, "retreat")):
            start = {s: track[s][index] for s in sides}
            found = self._escape(part, poses[index], grasps, start, release=what == "retreat")
            self.checker.set_part_pose(part, poses[0])
            if not found.success:
                return PathCheck(False, index, f"{what}: {found.reason}")
        self.ends = {s: found.q[s][-1] for s in sides}
        return PathCheck(True, q=track)

    def resolved(self, part: str, poses: np.ndarray, side: str, grasp, deadline=None) -> PathCheck:
        """A one-arm carry along ``poses`` as the arm planner resolves it where its nearest-IK
        follow fails (:func:`~pr2_assembly.arm_planning.resolved_carry`, on the arm planner's
        densified path): from a start with an approach to an end with a retreat, by
        ``deadline`` (work clock, s). On success :attr:`ends` holds the configurations
        after the retreat."""
        self._park_idle((side,))
        dense = densify_path(poses)[0]
        self.checker.set_part_pose(part, dense[0])
        found = resolved_carry(self, part, dense, side, grasp, deadline=deadline)
        if not found.success:
            return PathCheck(False, found.fail_index, found.reason)
        return self.escapes(part, dense, {side: grasp}, found.q)

    def check(self, part: str, poses: np.ndarray, grasps: dict, track: dict) -> PathCheck:
        """:meth:`collisions` along the carry ``track``, then :meth:`escapes`."""
        found = self.collisions(part, poses, grasps, track)
        return self.escapes(part, poses, grasps, track) if found.success else found
