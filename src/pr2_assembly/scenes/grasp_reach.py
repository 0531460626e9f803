"""Can an arm take a part at one pose and put it down at another? The layout's reach model.

A grasp (tool frame in the part frame, :func:`pr2_assembly.arm_planning.proposed_grasps`) works
for an arm at a part pose when the arm's closed-form IK reaches the tool pose and the pre-grasp
pose backed off :data:`PRE_GRASP_M` along the approach (the arm planner's approach), and the open
gripper (the planner's padded palm, finger and wrist primitives) hits nothing there: not the
work surface, not the parts already laid out, not the assembly's other parts at the goal. The
same grasp and arm must work at the pick and at the place, as the arm planner keeps its grasp
through a carry. A two-arm hold (:mod:`.grasp_holds`) works when both arms do and their open
grippers miss each other. Poses are 4x4 world arrays; units m, rad.
"""

from __future__ import annotations

import fcl
import numpy as np

from pr2_assembly.model import Grasp
from pr2_assembly.model.collision import CollisionBody
from pr2_assembly.model.frames import ARMS
from pr2_assembly.model.geometry import invert
from pr2_assembly.robot import ArmKinematics
from pr2_assembly.robot.arm_collision import gripper_shapes_in_tool
from pr2_assembly.robot.gripper import offset_along_approach, open_width

PRE_GRASP_M = 0.09  # arm_planning's PRE_GRASP_DISTANCE_M: where the approach starts


class Obstruction:
    """FCL objects the open gripper must miss (surface, laid-out parts, goal neighbours)."""

    def __init__(self, bodies=()):
        self.objects = [o for body in bodies for o in body.objects]
        self.manager = fcl.DynamicAABBTreeCollisionManager()
        self.manager.registerObjects(self.objects)
        self.manager.setup()

    @classmethod
    def of(cls, meshes_and_poses) -> Obstruction:
        """From ``[(trimesh, (4, 4) pose), ...]``."""
        return cls([CollisionBody(mesh, pose) for mesh, pose in meshes_and_poses])

    @classmethod
    def of_objects(cls, objects) -> Obstruction:
        """From posed FCL collision objects (an arm's sweep)."""
        obstruction = cls()
        obstruction.objects = list(objects)
        obstruction.manager.registerObjects(obstruction.objects)
        obstruction.manager.setup()
        return obstruction

    def hits(self, objects) -> bool:
        """True if any FCL object of ``objects`` touches the obstruction."""
        if not self.objects:
            return False
        other = fcl.DynamicAABBTreeCollisionManager()
        other.registerObjects(objects)
        other.setup()
        data = fcl.CollisionData()
        self.manager.collide(other, data, fcl.defaultCollisionCallback)
        return bool(data.result.is_collision)


class ReachModel:
    """IK of both arms from the robot's torso, and the padded open gripper.

    Parameters
    ----------
    torso : (4, 4) ndarray
        torso_lift_link in the world.
    """

    def __init__(self, torso: np.ndarray):
        self.torso_inv = invert(torso)
        self.kin = {side: ArmKinematics(side) for side in ARMS}
        self._gripper: dict[float, list] = {}

    def _gripper_objects(self, tool: np.ndarray, width: float) -> list:
        key = round(width, 3)
        if key not in self._gripper:
            self._gripper[key] = gripper_shapes_in_tool(width)
        return [fcl.CollisionObject(g, _transform(tool @ offset)) for g, offset in self._gripper[key]]

    def works(self, side: str, part_pose: np.ndarray, grasp: Grasp, obstruction: Obstruction) -> bool:
        """IK at the grasp and the pre-grasp, and the open gripper clear at both."""
        tool = part_pose @ grasp.tool_in_part
        width = open_width(grasp)
        for pose in (tool, offset_along_approach(tool, PRE_GRASP_M)):
            if not self.kin[side].ik(self.torso_inv @ pose).success:
                return False
            if obstruction.hits(self._gripper_objects(pose, width)):
                return False
        return True

    def gripper_at(self, part_pose: np.ndarray, grasp: Grasp) -> list:
        """FCL objects of the open, padded gripper at the grasp and at the pre-grasp."""
        tool = part_pose @ grasp.tool_in_part
        width = open_width(grasp)
        return [
            o
            for pose in (tool, offset_along_approach(tool, PRE_GRASP_M))
            for o in self._gripper_objects(pose, width)
        ]

    def holds(self, hold, part_pose: np.ndarray, obstruction: Obstruction) -> bool:
        """Every arm of a :class:`.grasp_holds.Hold` :meth:`works`, and a pair's two open grippers
        miss each other."""
        if not all(self.works(side, part_pose, g, obstruction) for side, g in hold.grasps):
            return False
        if not hold.is_pair:
            return True
        (_, right), (_, left) = hold.grasps
        right_gripper = Obstruction.of_objects(self.gripper_at(part_pose, right))
        return not right_gripper.hits(self.gripper_at(part_pose, left))

    def working(self, part_pose: np.ndarray, holds, obstruction: Obstruction) -> list:
        """The holds of ``holds`` that work at ``part_pose`` (:meth:`holds`), in their order."""
        return [h for h in holds if self.holds(h, part_pose, obstruction)]


def _transform(pose: np.ndarray) -> fcl.Transform:
    return fcl.Transform(pose[:3, :3], pose[:3, 3])
