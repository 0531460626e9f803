"""A goal no hold reaches: let the part go short of it and push it home (make_task's reach).

Where the assembled model leaves no room for a finger beside a part at its goal (a door in the
grooves of its body, a drawer inside its box), the part is let go ``d`` back along the way it
goes in (the reverse of the removal direction task planning finds,
:func:`pr2_assembly.task_planning.removal_directions`), and the closed gripper pushes it home
from behind (:mod:`pr2_assembly.arm_planning.push_motion`). :func:`find_push` tries ``d`` in
:data:`RELEASE_STEP_M` steps up to :data:`MAX_RELEASE_M`, nearest first; a distance works when a
hold works at the release pose (:meth:`.grasp_reach.ReachModel.verdict`: IK at the grasp and the
pre-grasp, the open gripper's clearance; and the closed gripper as the planners model it,
with the PR2 meshes, :func:`_releases`) and one arm's closed gripper pushes: IK with the arm
planner's continuity along the whole push (the pre-push, the release, every centimetre to the
goal) and the padded closed gripper clear of the surface and the parts placed before it at both
ends. Poses are 4x4 world arrays; units m.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache

import fcl
import numpy as np

from pr2_assembly.arm_planning import (
    HOME_PUSHERS,
    PRE_PUSH_M,
    follow_tools,
    push_grasp,
    push_poses,
    tool_line,
)
from pr2_assembly.authoring.grasp_holds import single_holds
from pr2_assembly.authoring.release_support import supported
from pr2_assembly.model.frames import ARMS
from pr2_assembly.model.task import Push
from pr2_assembly.robot.arm_collision import gripper_shapes_in_tool
from pr2_assembly.robot.gripper import offset_along_approach, release_widths

RELEASE_STEP_M = 0.01
MAX_RELEASE_M = 0.08
RELEASES_KEPT = 3  # working distances offered to the layout, nearest first


@dataclass(frozen=True)
class PushChoice:
    """A push that works: the :class:`Push`, the first hold that works at its release, and the
    arm and fingertip grasp that push (``side``, ``grasp``); ``farther``: the next distances
    that work too (PushChoice each), for a layout that finds no resting place whose grasp
    works at the nearest release."""

    push: Push
    hold: object
    side: str
    grasp: object
    farther: tuple = ()
    before: tuple | None = None  # the parts in before it, by the disassembly (None: by height)

    def choices(self) -> list:
        """This choice, then the farther ones."""
        return [self, *self.farther]


def insertion(removal: np.ndarray) -> np.ndarray:
    """The unit insertion direction (3,) of a removal direction."""
    removal = np.asarray(removal, dtype=float)
    return -removal / np.linalg.norm(removal)


def find_push(
    reach,
    part,
    goal: np.ndarray,
    direction: np.ndarray,
    holds,
    obstruction,
    torsos=None,
    bodies=None,
    before=None,
):
    """The nearest release (:class:`PushChoice`) from which ``part`` is pushed home along
    ``direction`` (insertion, world (3,)) to ``goal``, or None.

    ``holds``: the part's holds (:mod:`.grasp_holds`); ``obstruction``: what the open and the
    closed gripper must miss (:func:`.assembly_placement.goal_obstruction`); ``bodies``: its
    meshes and poses ([(trimesh, (4, 4)), ...]), on which the part let go must rest
    (:func:`.release_support.supported`; None: not checked); ``before``: the parts placed before
    it that the obstruction holds, kept with the choice for the layout (None: by height)."""
    pushers = [
        (side, g)
        for side, g in _pushers(part, goal, direction)
        if _push_clear(reach, part, goal, g, obstruction)
    ]
    if not pushers:
        return None
    found, proposed = [], holds
    holds = None  # every proposal's hold, once a release has a pusher (grasp loads: seconds)
    for step in range(1, round(MAX_RELEASE_M / RELEASE_STEP_M) + 1):
        if len(found) == RELEASES_KEPT:
            break
        push = Push(np.asarray(direction, dtype=float), step * RELEASE_STEP_M)
        release = push.release(goal)
        pusher = next(  # first: a part has a few pushers clear at its goal, and many holds
            (
                (side, grasp)
                for side, grasp in pushers
                if _push_clear(reach, part, release, grasp, obstruction)
                and _push_reached(reach, side, grasp, push, goal)
            ),
            None,
        )
        if pusher is None:
            continue
        holds = release_holds(part, goal, proposed) if holds is None else holds
        hold = _first_releasing(reach, holds, release, obstruction, torsos)
        if hold is None or (bodies is not None and not supported(part.mesh, release, bodies)):
            continue  # the support last: its rays are the slowest check
        found.append(PushChoice(push, hold, *pusher, before=before))
    return replace(found[0], farther=tuple(found[1:])) if found else None


_PUSHERS: dict = {}  # (id(mesh), goal rotation, direction) -> (mesh, pushers); the mesh kept alive


def _pushers(part, goal: np.ndarray, direction: np.ndarray) -> list:
    """[(side, grasp), ...] of every :data:`HOME_PUSHERS` push for either arm: part-frame
    grasps, which depend on the goal's rotation and the direction alone, so the placements of
    one yaw (the same rotation, moved) share them: once a yaw, not once a placement."""
    rotation, along = np.asarray(goal, dtype=float)[:3, :3], np.asarray(direction, dtype=float)
    key = (id(part.mesh), rotation.tobytes(), along.tobytes())
    if key not in _PUSHERS or _PUSHERS[key][0] is not part.mesh:
        if len(_PUSHERS) >= 64:
            _PUSHERS.clear()
        grasps = [(side, push_grasp(part, goal, direction, *p)) for p in HOME_PUSHERS for side in ARMS]
        _PUSHERS[key] = (part.mesh, grasps)
    return _PUSHERS[key][1]


def release_holds(part, goal: np.ndarray, holds) -> list:
    """``holds``, then every other proposal one gripper holds the part by at ``goal``'s
    orientation (the release's), for either arm. The holds ranked best at the goal lie nearest
    the part's centre of mass, which a near release leaves inside (or in the mouth of) the
    neighbour it goes into; a grasp on the end that stays out (a drawer's front panel) lets the
    part go where it still rests on that neighbour."""
    seen = {(side, id(grasp)) for hold in holds for side, grasp in hold.grasps}
    rest = single_holds(part, goal, None, None)
    return [*holds, *(h for h in rest if (h.grasps[0][0], id(h.grasps[0][1])) not in seen)]


def _first_releasing(reach, holds, release: np.ndarray, obstruction, torsos):
    """The first of ``holds`` that works at the release (:func:`_releases`), or None; a hold
    whose wrist, at the grasp or the pre-grasp, lies beyond every torso's reach for one of its
    arms fails the IK's first test and is passed over, all holds measured at once (the holds of
    a release are hundreds, nearly all out of reach where the push is sideways)."""
    torsos = reach.torsos(release) if torsos is None else torsos
    within = reach._within_reach(release, torsos, holds)
    near = (h for h in holds if np.logical_and.reduce([within[s, id(g)] for s, g in h.grasps]).any())
    return next((h for h in near if _releases(reach, h, release, obstruction, torsos)), None)


def _releases(reach, hold, release: np.ndarray, obstruction, torsos) -> bool:
    """The hold works at the release (:meth:`ReachModel.verdict`) and its closed grippers, as the
    planners model them (padded primitives and the PR2 meshes, fingers at the grasp's width),
    miss the obstruction there: the part is let go right against the neighbour it is pushed
    into, where the reach model's primitives passed fingers whose meshes the planners find in it."""
    if not reach.verdict(hold, release, obstruction, torsos).works:
        return False
    for _, grasp in hold.grasps:
        shapes = _closed_gripper(round(float(grasp.width), 4))
        tool = release @ grasp.tool_in_part
        placed = [
            fcl.CollisionObject(g, fcl.Transform((tool @ m)[:3, :3], (tool @ m)[:3, 3])) for g, m in shapes
        ]
        if obstruction.hits(placed) or not lets_go(obstruction, tool, grasp):
            return False
    return True


def lets_go(obstruction, tool: np.ndarray, grasp) -> bool:
    """The gripper can let go at ``tool`` (4, 4, world): opened to one of the arm planner's
    :func:`~pr2_assembly.robot.gripper.release_widths`, its padded primitives and PR2 meshes
    (the planners' model, which the retreat after the release starts from) miss the
    obstruction. The reach model's primitives alone passed a door held flat 4.5 cm over the
    table at its near edge, whose lower fingertip mesh reaches over that edge at every
    release width."""
    for width in release_widths(grasp):
        shapes = _closed_gripper(round(float(width), 4))
        if not obstruction.hits([_posed(g, tool @ m) for g, m in shapes]):
            return True
    return False


def letting_go_holds(holds: list, release: np.ndarray, obstruction) -> list:
    """``holds`` whose every grasp :func:`lets_go` with the part at ``release`` (the layout's
    ``keep`` test at a release, :func:`.task_layout.pick_options`)."""
    return [h for h in holds if _lets_go_all(obstruction, release, h)]


def _lets_go_all(obstruction, release: np.ndarray, hold) -> bool:
    return all(lets_go(obstruction, release @ grasp.tool_in_part, grasp) for _, grasp in hold.grasps)


def _posed(geometry, pose: np.ndarray) -> fcl.CollisionObject:
    return fcl.CollisionObject(geometry, fcl.Transform(pose[:3, :3], pose[:3, 3]))


@lru_cache(maxsize=16)
def _closed_gripper(width: float) -> list:
    """The planners' whole gripper model (padded primitives and meshes) ``width`` (m) open."""
    return gripper_shapes_in_tool(width, meshes=True)


def _push_clear(reach, part, part_pose: np.ndarray, grasp, obstruction) -> bool:
    """The padded closed gripper behind the part at ``part_pose`` misses the obstruction."""
    return not obstruction.hits(reach._gripper_objects(part_pose @ grasp.tool_in_part, 0.0))


def _push_reached(reach, side: str, grasp, push: Push, goal: np.ndarray) -> bool:
    """IK, with continuity, from the pre-push through the release to the goal (any torso)."""
    tools = push_poses(push, goal) @ grasp.tool_in_part
    pre = offset_along_approach(tools[0], PRE_PUSH_M)
    path = np.concatenate([tool_line(pre, tools[0]), tools[1:]])
    return any(follow_tools(reach.kin[side], torso_inv @ path).success for torso_inv in reach.torsos(goal))
