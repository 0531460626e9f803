"""Can an arm take a part at one pose and put it down at another? The layout's reach model.

A grasp (tool frame in the part frame, :func:`pr2_assembly.arm_planning.proposed_grasps`) works
for an arm at a part pose when the arm's closed-form IK reaches the tool pose and the pre-grasp
pose backed off :data:`PRE_GRASP_M` along the approach (the arm planner's approach), and the open
gripper (the planner's padded palm, finger and wrist primitives) hits nothing there: not the
work surface, not the parts already laid out, not the assembly's other parts at the goal. The
same grasp and arm must work at the pick and at the place, as the arm planner keeps its grasp
through a carry. Poses are 4x4 world arrays; units m, rad.
"""

from __future__ import annotations

import fcl
import numpy as np

from pr2_assembly.arm_planning import one_arm_can_hold, propose_grasps
from pr2_assembly.model import Grasp, Part
from pr2_assembly.model.collision import CollisionBody
from pr2_assembly.model.frames import ARMS
from pr2_assembly.model.geometry import invert
from pr2_assembly.robot import ArmKinematics
from pr2_assembly.robot.arm_collision import gripper_shapes_in_tool
from pr2_assembly.robot.gripper import offset_along_approach, open_width

PRE_GRASP_M = 0.09  # arm_planning's PRE_GRASP_DISTANCE_M: where the approach starts
MAX_GRASPS = 10  # tried at each pose, best ranked first
MAX_PROPOSALS = 400  # all distinct proposals: they are re-ranked per pose
_PROPOSALS: dict = {}  # mesh content -> proposals (identical legs share them; the grasps stay alive)
_HOLDABLE: dict = {}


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

    def working(self, part_pose: np.ndarray, grasps, obstruction: Obstruction) -> list[tuple[str, Grasp]]:
        """Every (arm, grasp) of ``grasps`` that :meth:`works` at ``part_pose``."""
        return [(s, g) for g in grasps for s in self.kin if self.works(s, part_pose, g, obstruction)]


def all_proposals(part: Part) -> tuple[Grasp, ...]:
    """Every distinct proposal on the part's mesh (part frame), computed once a part.

    Which grasps exist does not depend on how the part lies, only their ranking does, so the
    (slow, ray-traced) proposals are made once and re-ranked per pose by :func:`grasp_proposals`.
    """
    key = _mesh_key(part.mesh)
    if key not in _PROPOSALS:
        _PROPOSALS[key] = propose_grasps(part.mesh, max_grasps=MAX_PROPOSALS, seed=0)
    return _PROPOSALS[key]


def _mesh_key(mesh) -> tuple:
    return (hash(mesh), len(mesh.vertices), len(mesh.faces))


def holdable(part: Part, grasp: Grasp, rotation: np.ndarray) -> bool:
    """One gripper holds the part in ``grasp`` at the 3x3 ``rotation`` (memoized: parts repeat)."""
    key = (_mesh_key(part.mesh), round(part.mass, 6), id(grasp), np.round(rotation, 6).tobytes())
    if key not in _HOLDABLE:
        _HOLDABLE[key] = one_arm_can_hold(part, grasp, rotation[None])
    return _HOLDABLE[key]


def grasp_proposals(part: Part, pose: np.ndarray) -> tuple[Grasp, ...]:
    """The best :data:`MAX_GRASPS` holdable proposals for the part at ``pose``.

    Ranked as the arm planner ranks them: approach from above first, then nearest the centre of
    mass; kept when one gripper holds the part at that orientation (the grasp-load model).
    """
    down = pose[:3, :3].T @ np.array([0.0, 0.0, -1.0])
    com = np.asarray(part.mesh.convex_hull.center_mass)

    def score(grasp: Grasp) -> float:
        tool = grasp.tool_in_part
        return -(tool[:3, 0] @ down) + 2.0 * float(np.linalg.norm(tool[:3, 3] - com))

    ranked = sorted(all_proposals(part), key=score)[:MAX_GRASPS]
    return tuple(g for g in ranked if holdable(part, g, pose[:3, :3]))


def _transform(pose: np.ndarray) -> fcl.Transform:
    return fcl.Transform(pose[:3, :3], pose[:3, 3])
