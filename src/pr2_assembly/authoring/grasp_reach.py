"""Can an arm take a part at one pose and put it down at another? The layout's reach model.

A grasp (tool frame in the part frame, :func:`pr2_assembly.arm_planning.proposed_grasps`) works
for an arm at a part pose when the arm's closed-form IK reaches the tool pose and the pre-grasp
pose backed off :data:`PRE_GRASP_M` along the approach (the arm planner's approach), and the open
gripper (the planner's padded palm, finger and wrist primitives) hits nothing there: not the
work surface, not the parts already laid out, not the assembly's other parts at the goal. The
same grasp and arm must work at the pick and at the place, as the arm planner keeps its grasp
through a carry. A two-arm hold (:mod:`.grasp_holds`) works when both arms do and their open
grippers miss each other. :class:`ReachModel` works from the robot's one torso;
:class:`.station_reach.StationReach`, for a robot that drives, from stations round the work surface (the pick
and the goal each from its own: the base planner drives in between). Poses are 4x4 world
arrays; units m, rad.
"""

from __future__ import annotations

import functools

import fcl
import numpy as np

from pr2_assembly.arm_planning import PRE_GRASP_DISTANCE_M
from pr2_assembly.authoring.progress import current
from pr2_assembly.authoring.reach_checks import (
    CHECK_CLEARANCE,
    CHECK_IK,
    CHECK_PAIR,
    CHECK_PRE_GRASP,
    Obstruction,
    Verdict,
)
from pr2_assembly.base_planning import TORSO_HEIGHTS_M
from pr2_assembly.model import Grasp
from pr2_assembly.model.frames import ARMS
from pr2_assembly.model.geometry import invert
from pr2_assembly.robot import ArmKinematics
from pr2_assembly.robot.arm_collision import gripper_shapes_in_tool
from pr2_assembly.robot.gripper import offset_along_approach, open_width

PRE_GRASP_M = PRE_GRASP_DISTANCE_M  # the arm planner's: where the approach starts
SQUEEZE_PRE_GRASP_M = 0.03  # a closed gripper opens nothing: a squeeze's approach starts nearer
SQUEEZE_ACROSS_COS = 0.7  # a squeeze's axis within 45 deg of the working torso's left-right
STATION_TORSO_M = TORSO_HEIGHTS_M  # the base planner's: a station it can stand at
IK_CACHE_SIZE = 200_000  # answers a reach model remembers (about 40 MB), then forgets at once
STACK_CACHE_SIZE = 4096  # torso lists kept stacked (see ReachModel._stacked)
REACH_MEMO_SIZE = 400_000  # (pose, stations, hold) IK verdicts a reach model remembers
ORDER_SCORE = 8
"""Holds whose second check failed after their first passed before the order of the two turns
(IK and gripper clearance: a board lying flat passes the IK and hits the table everywhere)."""
REACH_SLACK_M = 1e-6
"""A torso is skipped without an IK solve only when the wrist centre lies this much (m) beyond
the arm's reach: the compiled IK's own first test (``OUT_OF_REACH``), so no answer changes."""


class ReachModel:
    """IK of both arms from the robot's torso, and the padded open gripper.

    Parameters
    ----------
    torso : (4, 4) ndarray
        torso_lift_link in the world.
    """

    fixed_base = True  # the layout models the carrying arm's sweep from this one torso

    def __init__(self, torso: np.ndarray, torso_height: float | None = None):
        self.torso = np.asarray(torso, dtype=float)
        self.torso_inv = invert(torso)
        self._torsos = [self.torso_inv]  # one list, so that its stack is made once
        self.torso_height = torso_height
        self.kin = {side: ArmKinematics(side) for side in ARMS}
        self._geometry = {side: self.kin[side].geometry.packed() for side in ARMS}
        self._stacks: dict[int, tuple[list, np.ndarray]] = {}  # see _stacked
        self._reach_memo: dict[tuple, tuple[list, bool]] = {}  # see _reached
        self._clear_first = -1  # > 0: holds check the gripper before the IK (see _holds)
        self._gripper: dict[float, list] = {}
        self._offsets: dict[float, np.ndarray] = {}  # width -> (shapes, 4, 4) shapes in the tool
        self._solved: dict[tuple, bool] = {}  # see solves
        self._reposed: dict[tuple, list] = {}  # (width, grasp 0 / pre-grasp 1) -> FCL objects

    def gripper_shapes(self, width: float) -> list:
        """``[(FCL geometry, (4, 4) pose in the tool)]`` of the open gripper ``width`` (m) wide
        (the first width of each millimetre): the shapes of :meth:`gripper_at`."""
        key = round(width, 3)
        if key not in self._gripper:
            self._gripper[key] = gripper_shapes_in_tool(width)
            self._offsets[key] = np.array([offset for _, offset in self._gripper[key]])
        return self._gripper[key]

    def _gripper_objects(self, tool: np.ndarray, width: float) -> list:
        return [fcl.CollisionObject(g, _transform(tool @ offset)) for g, offset in self.gripper_shapes(width)]

    def gripper_clear(
        self, part_pose: np.ndarray, grasp: Grasp, obstruction: Obstruction, pre=PRE_GRASP_M
    ) -> bool:
        """The open gripper (its approach ``pre`` m back) misses ``obstruction``; a layered one's
        fixed layer answers from memory for a pose and grasp it was asked about (identical parts
        laid one after another)."""
        if not obstruction.layers:
            return not obstruction.hits(self._reposed_gripper(part_pose, grasp, pre))
        fixed, moving = obstruction.layers
        key = (part_pose.tobytes(), grasp.tool_in_part.tobytes(), round(open_width(grasp), 3), round(pre, 4))
        hit = fixed.verdicts.get(key)
        if hit is None:
            if len(fixed.verdicts) >= REACH_MEMO_SIZE:
                fixed.verdicts.clear()
            hit = fixed.verdicts[key] = fixed.hits(self._reposed_gripper(part_pose, grasp, pre))
        return not hit and not moving.hits(self._reposed_gripper(part_pose, grasp, pre))

    def _reposed_gripper(self, part_pose: np.ndarray, grasp: Grasp, pre: float = PRE_GRASP_M) -> list:
        """:meth:`gripper_at`'s objects, the same ones moved for every query (building an FCL
        object and transform a shape and pose was a third of a layout): only for a check."""
        tool = part_pose @ grasp.tool_in_part
        width = round(open_width(grasp), 3)
        found = []
        for slot, pose in enumerate((tool, offset_along_approach(tool, pre))):
            if (width, slot) not in self._reposed:
                self._reposed[width, slot] = self._gripper_objects(pose, width)
            frames = pose @ self._offsets[width]  # (shapes, 4, 4) in one product
            for obj, frame in zip(self._reposed[width, slot], frames):
                obj.setRotation(frame[:3, :3])
                obj.setTranslation(frame[:3, 3])
                found.append(obj)
        return found

    def _ik(self, torso_inv: np.ndarray, side: str, part_pose: np.ndarray, grasp: Grasp) -> bool:
        return self._ik_check(torso_inv, side, part_pose, grasp) == ""

    def _ik_check(self, torso_inv, side: str, part_pose: np.ndarray, grasp: Grasp, pre=PRE_GRASP_M) -> str:
        """The first IK check (:data:`CHECK_IK`, :data:`CHECK_PRE_GRASP`) that fails, or ``""``."""
        tool = part_pose @ grasp.tool_in_part
        if not self.solves(side, torso_inv @ tool):
            return CHECK_IK
        if not self.solves(side, torso_inv @ offset_along_approach(tool, pre)):
            return CHECK_PRE_GRASP
        return ""

    def solves(self, side: str, target: np.ndarray) -> bool:
        """Whether ``side``'s IK reaches ``target`` (4, 4, in torso_lift_link), remembered by the
        target's exact bits (the same answer as a fresh solve): stations level with the part see
        it at the same pose from every grid point along an edge, so that about nine in ten of a
        layout's queries were asked before (the 6-part shelf on worlds/island_table: 56,698 of
        608,382 solved)."""
        key = (side, target[:3].tobytes())
        found = self._solved.get(key)
        if found is None:
            if len(self._solved) >= IK_CACHE_SIZE:
                self._solved.clear()
            found = self._solved[key] = self.kin[side].ik(target).success
        return found

    def torsos(self, part_pose: np.ndarray) -> list[np.ndarray]:
        """Inverse torso frames (4, 4) the arms may work from at ``part_pose``: the one."""
        return self._torsos

    def gripper_at(self, part_pose: np.ndarray, grasp: Grasp, pre: float = PRE_GRASP_M) -> list:
        """FCL objects of the open, padded gripper at the grasp and at the pre-grasp ``pre`` (m)
        back."""
        tool = part_pose @ grasp.tool_in_part
        width = open_width(grasp)
        return [
            o for pose in (tool, offset_along_approach(tool, pre)) for o in self._gripper_objects(pose, width)
        ]

    def holds(self, hold, part_pose: np.ndarray, obstruction: Obstruction, torsos=None) -> bool:
        """Every arm of a :class:`.grasp_holds.Hold` reaches (IK at the grasp and the pre-grasp)
        from one of ``torsos`` (default :meth:`torsos`), its open gripper clear there, and a
        pair's two grippers miss each other."""
        torsos = self.torsos(part_pose) if torsos is None else torsos
        return self._holds(hold, part_pose, obstruction, torsos, {})

    def _holds(self, hold, part_pose, obstruction: Obstruction, torsos, cleared: dict, near=None) -> bool:
        """:meth:`holds`; ``cleared``: gripper verdicts at this pose by grasp (id), shared by the
        right and the left arm's hold of one grasp (the same open gripper in the same place);
        ``near``: ``(pose bytes, () -> _within_reach of the pose's holds)``, see :meth:`working`.
        The IK and the gripper are checked in the order that stopped more holds at the first check
        of late (the answer is both, whatever the order)."""
        checks = [
            lambda: self._reached(hold, part_pose, torsos, near),
            lambda: self._grippers_clear(hold, part_pose, obstruction, cleared),
        ]
        first = int(self._clear_first > 0)  # the check that failed more of late first: an and
        if not checks[first]():
            return False
        if not checks[1 - first]():
            self._clear_first = max(-ORDER_SCORE, min(ORDER_SCORE, self._clear_first + 1 - 2 * first))
            return False
        if not hold.is_pair:
            return True
        (_, right), (_, left), back = *hold.grasps, approach_of(hold)
        right_gripper = Obstruction.of_objects(self.gripper_at(part_pose, right, back))
        return not right_gripper.hits(self.gripper_at(part_pose, left, back))

    def _grippers_clear(self, hold, part_pose: np.ndarray, obstruction: Obstruction, cleared: dict) -> bool:
        back = approach_of(hold)
        for _, grasp in hold.grasps:
            key = (id(grasp), back)
            if key not in cleared:
                cleared[key] = self.gripper_clear(part_pose, grasp, obstruction, back)
            if not cleared[key]:
                return False
        return True

    def _reached(self, hold, part_pose: np.ndarray, torsos: list, near=None) -> bool:
        """Some torso of ``torsos`` from which every arm of the hold passes both IK checks.
        Remembered by the pose's bits, the torso list and the grasps: identical parts (a row's
        boards) are laid out one after another at the same grid points with the same grasps."""
        pose_key, within_of = near or (
            part_pose.tobytes(),
            lambda: self._within_reach(part_pose, torsos, [hold]),
        )
        back = approach_of(hold)
        key = (pose_key, id(torsos), back, tuple((side, id(g)) for side, g in hold.grasps))
        found = self._reach_memo.get(key)
        if found is not None and found[0] is torsos:  # the list is kept: its id is not reused
            return found[1]
        within = within_of()
        near = np.logical_and.reduce([within[side, id(g)] for side, g in hold.grasps])
        tools = []  # (side, tool, pre-grasp) once a hold, not once a torso
        for side, grasp in hold.grasps:
            tool = part_pose @ grasp.tool_in_part
            tools.append((side, tool, offset_along_approach(tool, back)))
        reached = any(  # the compiled IK first: cheaper than the gripper's collision check
            all(self.solves(side, inv @ tool) and self.solves(side, inv @ pre) for side, tool, pre in tools)
            and uncrossed(hold, inv, part_pose)
            for inv in (torsos[i] for i in np.flatnonzero(near))
        )
        if len(self._reach_memo) >= REACH_MEMO_SIZE:
            self._reach_memo.clear()
        self._reach_memo[key] = (torsos, reached)
        return reached

    def _within_reach(self, part_pose: np.ndarray, torsos: list, holds) -> dict:
        """``(side, id(grasp)) -> (T,) bool`` for the grasps of ``holds`` at ``part_pose``: the
        torsos from which the wrist centre at the grasp and at the pre-grasp lies within the arm's
        reach (+ :data:`REACH_SLACK_M`), every torso and grasp at once; the rest fail the IK's
        first test, and a Python loop over them cost more than the IK."""
        stack = self._stacked(torsos)
        by_side: dict[str, dict] = {}
        for hold in holds:
            for side, grasp in hold.grasps:
                by_side.setdefault(side, {})[id(grasp)] = (grasp, approach_of(hold))
        found = {}
        for side, grasps in by_side.items():
            geo = self._geometry[side]
            tools = part_pose @ np.array([g.tool_in_part for g, _ in grasps.values()])  # (G, 4, 4)
            backs = np.array([back for _, back in grasps.values()])[:, None]
            x, p = tools[:, :3, 0], tools[:, :3, 3]
            wrists = np.concatenate([p - geo[6] * x, p - (geo[6] + backs) * x])  # the IK's
            local = np.einsum("tij,gj->tgi", stack[:, :3, :3], wrists) + stack[:, None, :3, 3]
            far = ((local - geo[:3]) ** 2).sum(axis=2) > (geo[3] + geo[4] + geo[5] + REACH_SLACK_M) ** 2
            near = ~(far[:, : len(grasps)] | far[:, len(grasps) :])
            found.update({(side, key): near[:, j] for j, key in enumerate(grasps)})
        return found

    def _stacked(self, torsos: list) -> np.ndarray:
        """``torsos`` as one (T, 4, 4) array, kept while the list lives (the station tiers are
        remembered a position, so a list is asked for again for each of its holds)."""
        found = self._stacks.get(id(torsos))
        if found is None or found[0] is not torsos:
            if len(self._stacks) >= STACK_CACHE_SIZE:
                self._stacks.clear()
            found = self._stacks[id(torsos)] = (torsos, np.array(torsos, dtype=float).reshape(-1, 4, 4))
        return found[1]

    def tiers(self, part_pose: np.ndarray) -> list[list[np.ndarray]]:
        """:meth:`torsos` in the tiers :meth:`working` tries them in: the one."""
        return [self._torsos]

    def working(self, part_pose: np.ndarray, holds, obstruction: Obstruction) -> list:
        """The holds of ``holds`` that work at ``part_pose`` (:meth:`holds`), in their order,
        from the first of :meth:`tiers` from which any works."""
        progress = current()  # a long pose is interrupted by make_task's time limit inside
        pose_key = part_pose.tobytes()
        for torsos in self.tiers(part_pose):  # once a pose: a station reach builds dozens
            found, cleared = [], {}
            within_of = functools.cache(lambda t=torsos: self._within_reach(part_pose, t, holds))
            for k, hold in enumerate(holds):  # the bound once a pose for all holds, if asked
                progress.beat(f"hold {k + 1}/{len(holds)}")
                if self._holds(hold, part_pose, obstruction, torsos, cleared, (pose_key, within_of)):
                    found.append(hold)
            if found:
                return found
        return []

    def verdict(self, hold, part_pose: np.ndarray, obstruction: Obstruction, torsos=None) -> Verdict:
        """The first check of :data:`CHECKS` the hold fails at ``part_pose`` (the same checks,
        the same IK and gripper as :meth:`holds`, which is true exactly when this works)."""
        torsos = self.torsos(part_pose) if torsos is None else torsos
        if not torsos:
            return Verdict(CHECK_IK, "no station to work from")
        failed, back = None, approach_of(hold)
        for torso_inv in torsos:  # the torso whose IK gets furthest
            checks = [(self._ik_check(torso_inv, side, part_pose, g, back), side) for side, g in hold.grasps]
            if not uncrossed(hold, torso_inv, part_pose):
                checks = [(CHECK_IK, "right")]  # a squeeze's hands would cross from this torso
            worst = min(checks, key=lambda c: Verdict(c[0]).depth)  # the arm that fails first
            if not worst[0]:
                failed = None
                break
            if failed is None or Verdict(worst[0]).depth > Verdict(failed[0]).depth:
                failed = worst
        if failed is not None:
            return Verdict(failed[0], f"{failed[1]} arm")
        for side, grasp in hold.grasps:
            gripper = self.gripper_at(part_pose, grasp, back)
            if obstruction.hits(gripper):  # the tree first; names only for an error's account
                hit = obstruction.first_hit(gripper) if obstruction.owner else ""
                return Verdict(CHECK_CLEARANCE, f"{side} gripper hits {hit or 'something'}")
        if hold.is_pair:
            (_, right), (_, left) = hold.grasps
            if Obstruction.of_objects(self.gripper_at(part_pose, right, back)).hits(
                self.gripper_at(part_pose, left, back)
            ):
                return Verdict(CHECK_PAIR)
        return Verdict()

    def torso_heights_reaching(self, hold, part_pose: np.ndarray, heights=STATION_TORSO_M) -> list[float]:
        """Torso heights (m) of ``heights`` at which every arm of the hold passes both IK checks
        (the fixed base's torso moved along its lift axis; empty without a known height)."""
        if self.torso_height is None:
            return []
        found = []
        for height in heights:
            moved = self.torso.copy()
            moved[:3, 3] += (height - self.torso_height) * self.torso[:3, 2]
            if all(self._ik(invert(moved), side, part_pose, g) for side, g in hold.grasps):
                found.append(float(height))
        return found


def approach_of(hold) -> float:
    """How far back (m) a hold's approach starts: :data:`SQUEEZE_PRE_GRASP_M` for a squeeze's
    closed grippers (:mod:`.squeeze_holds`), else the arm planner's :data:`PRE_GRASP_M`."""
    return SQUEEZE_PRE_GRASP_M if getattr(hold, "squeeze", False) else PRE_GRASP_M


def uncrossed(hold, torso_inv: np.ndarray, part_pose: np.ndarray) -> bool:
    """True unless ``hold`` is a squeeze whose right hand, seen from this torso, does not press
    leftwards (within :data:`SQUEEZE_ACROSS_COS` of the torso's +y): the hands press from the
    robot's right and left, as a person holds a box, and never cross."""
    if not getattr(hold, "squeeze", False):
        return True
    right = hold.grasps[0][1]
    return float((torso_inv @ part_pose @ right.tool_in_part)[1, 0]) >= SQUEEZE_ACROSS_COS


def _transform(pose: np.ndarray) -> fcl.Transform:
    return fcl.Transform(pose[:3, :3], pose[:3, 3])
