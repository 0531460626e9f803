"""The checks of the layout's reach model (:mod:`.grasp_reach`): their names, a hold's
:class:`Verdict`, and the :class:`Obstruction` an open gripper must miss (the work surface, the
parts laid out, the assembly's other parts at the goal). Poses are 4x4 world arrays; units m.
"""

from __future__ import annotations

from dataclasses import dataclass

import fcl

from pr2_assembly.arm_planning import PRE_GRASP_DISTANCE_M
from pr2_assembly.model.collision import posed_objects
from pr2_assembly.model.interrupts import c_callback_call

CHECK_IK = "IK at the grasp"
CHECK_PRE_GRASP = f"IK at the {PRE_GRASP_DISTANCE_M * 100:.0f} cm pre-grasp"
CHECK_CLEARANCE = "gripper clearance"
CHECK_PAIR = "the two open grippers clear of each other"
CHECK_INSERT = "held gripper at the goal"  # see .insert_clearance
CHECKS = (CHECK_IK, CHECK_PRE_GRASP, CHECK_CLEARANCE, CHECK_PAIR, CHECK_INSERT)
"""The reach checks of a hold, in the order they are made (a verdict names the first that fails)."""


@dataclass(frozen=True)
class Verdict:
    """Why a hold does not work at a part pose: the first failed check of :data:`CHECKS`
    (``""``: it works), and what failed (the arm, what the gripper hits)."""

    check: str = ""
    detail: str = ""

    @property
    def works(self) -> bool:
        return not self.check

    @property
    def depth(self) -> int:
        """How many checks passed (a working hold passes them all)."""
        return CHECKS.index(self.check) if self.check else len(CHECKS)

    def __str__(self) -> str:
        return f"{self.check} ({self.detail})" if self.detail else self.check


class Obstruction:
    """FCL objects the open gripper must miss (surface, laid-out parts, goal neighbours).

    ``names`` (one a body, optional) name what a gripper hits in :meth:`first_hit`. The broad
    phase is set up at the first query: most candidate poses of a layout search fail their IK
    first and never ask."""

    def __init__(self, bodies=(), names=()):
        self.objects = [o for body in bodies for o in body.objects]
        self.owner = {id(o): name for body, name in zip(bodies, names) for o in body.objects}
        self._manager = None
        self.layers: tuple[Obstruction, Obstruction] | tuple = ()  # see layered
        self.verdicts: dict[tuple, bool] = {}  # a fixed layer's gripper verdicts (ReachModel.gripper_clear)

    @classmethod
    def of(cls, meshes_and_poses, names=()) -> Obstruction:
        """From ``[(trimesh, (4, 4) pose), ...]`` (and their names), on the meshes' shared FCL
        geometries."""
        obstruction = cls()
        for k, (mesh, pose) in enumerate(meshes_and_poses):
            objects = posed_objects(mesh, pose)
            obstruction.objects.extend(objects)
            if k < len(names):
                obstruction.owner.update({id(o): names[k] for o in objects})
        return obstruction

    @classmethod
    def layered(cls, fixed: Obstruction, moving: Obstruction) -> Obstruction:
        """Both as one; ``fixed`` must not move while it is used (the scene and the base part
        of a layout), so that it remembers what grippers hit it."""
        both = cls.of_objects([*fixed.objects, *moving.objects])
        both.owner = {**fixed.owner, **moving.owner}
        both.layers = (fixed, moving)
        return both

    @classmethod
    def of_objects(cls, objects) -> Obstruction:
        """From posed FCL collision objects (an arm's sweep)."""
        obstruction = cls()
        obstruction.objects = list(objects)
        return obstruction

    @property
    def manager(self) -> fcl.DynamicAABBTreeCollisionManager:
        if self._manager is None:
            self._manager = fcl.DynamicAABBTreeCollisionManager()
            self._manager.registerObjects(self.objects)
            self._manager.setup()
        return self._manager

    def hits(self, objects) -> bool:
        """True if any FCL object of ``objects`` touches the obstruction."""
        if not self.objects:
            return False
        other = fcl.DynamicAABBTreeCollisionManager()
        other.registerObjects(objects)
        other.setup()
        data = fcl.CollisionData()
        c_callback_call(self.manager.collide, other, data, fcl.defaultCollisionCallback)
        return bool(data.result.is_collision)

    def first_hit(self, objects) -> str:
        """The names of the named bodies that ``objects`` touch, in the obstruction's order and
        ", "-joined (``"something"`` for a body without a name; ``""`` when nothing is hit): a
        gripper inside a part's socket is also below the table's top, and both are the truth."""
        hit = []
        for obj in self.objects:
            name = self.owner.get(id(obj), "something")
            if name in hit:
                continue
            if any(fcl.collide(mine, obj, fcl.CollisionRequest(), fcl.CollisionResult()) for mine in objects):
                hit.append(name)
        return ", ".join(hit)
