"""Where an arm sweeps while it carries a part from its resting place to its goal.

The layout checks grasps at the pick, the goal and the pre-grasp only; an arm reaching across
the table to the assembly passes over the parts still lying there, so a panel standing in front
of the assembly blocks every carry that crosses it (the desk's modesty panel and side, the
chair's backrest and seat). The sweep models a carry as the arm planner's lift-out, transfer and
insertion are shaped: straight up :data:`LIFT_M` from the pick, across to the same height above
the goal while the part turns (slerp), straight down; the arm follows it with the closed-form IK
(nearest the previous waypoint). Its upper arm, elbow and forearm primitives (the links that
pass over the table; the wrist and gripper are checked at the ends by the reach model) are kept
at :data:`SAMPLES` waypoints as FCL objects. The layout keeps each part's sweep clear of the
parts laid out so far, and each new resting place clear of the sweeps before it. Poses are 4x4
world arrays; units m.
"""

from __future__ import annotations

import fcl
import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from pr2_assembly.robot.arm_collision import arm_shapes

LIFT_M = 0.12  # above the higher of the pick and the goal: the object planner's depart and insert
SAMPLES = 16  # waypoints of the transfer (each end adds the lift and the set-down)
SWEPT_LINKS = (
    "upper_arm_roll_link",
    "upper_arm_link",
    "elbow_flex_link",
    "forearm_roll_link",
    "forearm_link",
)


def carry_poses(pick: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """Part poses (N, 4, 4): lift from ``pick``, transfer above ``goal`` (turning), set down."""
    height = max(pick[2, 3], goal[2, 3]) + LIFT_M
    above_pick, above_goal = pick.copy(), goal.copy()
    above_pick[2, 3] = above_goal[2, 3] = height
    turn = Slerp([0.0, 1.0], Rotation.from_matrix([pick[:3, :3], goal[:3, :3]]))
    poses = [pick, above_pick]
    for s in np.linspace(0.0, 1.0, SAMPLES)[1:-1]:
        pose = np.eye(4)
        pose[:3, :3] = turn(s).as_matrix()
        pose[:3, 3] = (1.0 - s) * above_pick[:3, 3] + s * above_goal[:3, 3]
        poses.append(pose)
    return np.stack([*poses, above_goal, goal])


def arm_sweep(reach, side: str, grasp, pick: np.ndarray, goal: np.ndarray) -> list | None:
    """FCL objects of the arm's swept links along :func:`carry_poses` (IK nearest the previous
    waypoint), or None when a waypoint has no IK (the arm cannot carry the part that way)."""
    kin = reach.kin[side]
    shapes = [s for s in arm_shapes(side, padded=False, meshes=False) if s.link.endswith(SWEPT_LINKS)]
    torso = np.linalg.inv(reach.torso_inv)
    objects, seed = [], None
    for pose in carry_poses(pick, goal):
        found = kin.ik(reach.torso_inv @ pose @ grasp.tool_in_part, seed)
        if not found.success:
            return None
        seed = found.q
        links = kin.link_poses(found.q)
        for shape in shapes:
            placed = torso @ links[shape.link] @ shape.offset
            objects.append(fcl.CollisionObject(shape.geometry, fcl.Transform(placed[:3, :3], placed[:3, 3])))
    return objects


def hold_sweep(reach, hold, pick: np.ndarray, goal: np.ndarray) -> list | None:
    """:func:`arm_sweep` of every arm of a hold (both for a two-arm pair), or None if one fails."""
    objects = []
    for side, grasp in hold.grasps:
        sweep = arm_sweep(reach, side, grasp, pick, goal)
        if sweep is None:
            return None
        objects += sweep
    return objects
