"""Room for the approach of a pick on the layout of a robot that drives (make_task with
:class:`.station_reach.StationReach`).

The layout's reach check looks at the open gripper at the grasp and at the pre-grasp
(:mod:`.grasp_reach`), and a fixed base's carry sweep (:mod:`.carry_sweep`) keeps the parts laid
later out of those grippers. A robot that drives has no carry sweep, so nothing kept a part laid
later out of the path of an earlier part's gripper: a board stood on its edge 6 cm from the board
before it, in the way of that board's slanted approach, and the base planner found no station
from which the arm planner's approach (1 cm steps from the pre-grasp to the grasp, as
:func:`pr2_assembly.arm_planning.arm_paths.escape` backs off) missed it. Here the approach is
the open gripper at every such step: a part is laid only where its body misses the approaches of
the parts laid before it (:data:`.task_layout.Layout.sweeps`) and where one of its holds has an
approach that misses what rests (:func:`clear_holds`); that hold's approach is kept clear of the
parts laid after it. Poses are 4x4 world arrays; units m.
"""

from __future__ import annotations

import functools

import fcl
import numpy as np

from pr2_assembly.authoring.grasp_reach import approach_of
from pr2_assembly.authoring.reach_checks import Obstruction
from pr2_assembly.robot.arm_collision import gripper_shapes_in_tool
from pr2_assembly.robot.gripper import open_width

APPROACH_STEP_M = 0.01  # the arm planner's Cartesian step along an approach (arm_types)


def approach_objects(reach, pick: np.ndarray, hold) -> list:
    """FCL objects of the open gripper of every grasp of ``hold`` (:class:`.grasp_holds.Hold`)
    at the part pose ``pick``, at the grasp, every :data:`APPROACH_STEP_M` back along the
    approach, and at the pre-grasp: the planners' whole gripper model (padded primitives and
    the collision meshes that reach outside them: a finger tip's mesh hit a board 4 cm from the
    one it held where the layout's primitives missed it)."""
    back = approach_of(hold)
    steps = np.linspace(0.0, back, int(np.ceil(back / APPROACH_STEP_M - 1e-9)) + 1)
    backs = np.repeat(np.eye(4)[None], len(steps), axis=0)
    backs[:, 0, 3] = -steps  # the tool moved back along its own -x (offset_along_approach)
    found = []
    for _, grasp in hold.grasps:
        shapes = whole_gripper(open_width(grasp))
        for tool in pick @ grasp.tool_in_part @ backs:
            frames = [tool @ offset for _, offset in shapes]
            found += [
                fcl.CollisionObject(g, fcl.Transform(f[:3, :3], f[:3, 3]))
                for (g, _), f in zip(shapes, frames)
            ]
    return found


@functools.lru_cache(maxsize=64)
def whole_gripper(width: float) -> list:
    """The open gripper ``width`` (m) wide as the arm planner checks it (shapes in the tool)."""
    return gripper_shapes_in_tool(width, padded=True, meshes=True)


def clear_holds(reach, pick: np.ndarray, holds: list, obstruction: Obstruction) -> list:
    """The holds of ``holds`` (in their order) whose whole approach misses ``obstruction``."""
    return [hold for hold in holds if not obstruction.hits(approach_objects(reach, pick, hold))]


def in_the_way(body, pick: np.ndarray, approaches: Obstruction) -> bool:
    """Whether the part's ``body`` (:class:`pr2_assembly.model.collision.CollisionBody`) at
    ``pick`` lies in the approach of a part laid before it."""
    if not approaches.objects:
        return False
    body.set_pose(pick)
    return approaches.hits(body.objects)


def driven_holds(
    reach, body, pick: np.ndarray, working: list, obstruction: Obstruction, approaches: Obstruction
):
    """``(holds, sweep)`` of a part at ``pick`` whose ``working`` holds passed the reach check:
    none where its ``body`` lies in an earlier part's approach (``approaches``), else the holds
    whose approach misses the parts laid out (the moving layer of ``obstruction``: the scene
    and the base were checked with the layout's own gripper), and the first one's approach
    objects, which the parts laid later keep out of."""
    if not working or in_the_way(body, pick, approaches):
        return [], []
    laid = obstruction.layers[1] if obstruction.layers else obstruction  # the parts laid out
    holds = clear_holds(reach, pick, working, laid)
    return holds, (approach_objects(reach, pick, holds[0]) if holds else [])
