"""Re-grasp in a recovery: set a part down where it started, then carry it on as first planned.

A part that slipped, dropped or was let go off target lies where the physics left it: on its
side, at the table's edge, against a neighbour. The grasps written in the task (and the
planner's proposals that clear the scene both there and at the goal) were made for the part's
planned rest, and often none of them works from where it lies now. A person would put it down
in a better way first. :func:`with_regrasp` does the same with a general rule: one extra
``prepare`` move of the part from where it lies to its initial pose (free: the part left it,
the first plan picked it there, so its depart is known), and its next move then starts there
again, with the depart of the first plan; failing that, to where it lies moved part of the way to
its goal (:func:`set_down_spots`). The part's grasps then only have to work at two
poses at a time (where it lies and its initial pose, in the open), not at where it lies and
its goal. Only a recovery uses this, after the plan from where the part lies failed.
"""

from __future__ import annotations

import dataclasses
from functools import lru_cache

import numpy as np

from pr2_assembly.arm_planning import propose_grasps, scene_clearance
from pr2_assembly.model.collision import CollisionBody, CollisionWorld
from pr2_assembly.model.geometry import invert, pose_error
from pr2_assembly.model.ordering import quantised
from pr2_assembly.model.plan_types import Step
from pr2_assembly.pipeline.parking import surface_lot
from pr2_assembly.robot.gripper import gripper_poses_in_torso
from pr2_assembly.robot.kinematics import ArmKinematics

UP = np.array([0.0, 0.0, 1.0])
REGRASP_REASON = "re-grasp: set down where it started, to be picked up as first planned"
FALLEN_DEPTH_M = -0.008  # tool point above the top face at most this deep (m), and so high
# that the fingertips end FINGERTIP_CLEAR_M over the part's bottom (a 24 mm leg: -12 mm)
FINGERTIP_REACH_M = 0.031  # the arm checker's padded fingertips reach past the tool point
FINGERTIP_CLEAR_M = 0.005  # the fingertips of a fallen part's grasp end this far over its bottom
FALLEN_GRASPS = 24  # of them, ranked from above at the pose it lies in
FALLEN_PROPOSALS = 96  # proposals screened against the scene where it lies, for those 24
FALLEN_TILT_RAD = 0.35  # up in the part's frame turned more than this: it lies on another face
FALLEN_PREFIX = "fallen"
OFF_SURFACE_M = 0.05  # a part whose top lies this far under the work surface fell off it
FALLEN_PAIRS = 4  # two-arm pairs of fallen grasps tried
PAIR_SPAN_M = 0.15  # their tool points at least this far apart (as the arm planner's own pairs)
PAIR_PARALLEL_COS = 0.9  # both hands from about the same side
NEARER_SHARES = (0.5, 0.25)  # a set-down nearer the goal goes these shares of the way there
NEARER_LIFT_M = 0.01  # set down from this high over the surface (the planners pad contacts)
FREE_GRID_M = 0.04  # the set-down over the rim is searched on this grid along it
FREE_CLEARANCE_M = 0.02  # and kept this far from obstacles, parts where they lie and goals
OVERHANG_M = 0.03  # a board set down over the rim sticks out this far (kit_chair's seat: 26 mm)
RIM_DEPTH_SHARES = 4  # only a part this many overhangs deep (3/4 on the table; a leg or block
# set down so fell off the table: kit_side_table seed 0 drop@3, three_blocks seed 1 push@3)


def fallen_grasps(part, lying: np.ndarray, initial: np.ndarray, seed: int, world=None, reach=None) -> tuple:
    """Grasps for ``part`` lying at ``lying`` on another face than at ``initial``: proposals on
    its mesh ranked from above there, the tool point at most :data:`FALLEN_DEPTH_M` deep and
    high enough that the padded fingertips end over the part's bottom (the task's grasps and
    the planner's usual proposals, 15 mm in, put a fingertip into the table under a leg on its
    side); () when it lies the way it started.

    With ``world`` (a :class:`~pr2_assembly.model.collision.CollisionWorld` of the obstacles and
    the other parts where they lie), only proposals whose open gripper and approach line miss it
    at ``lying`` are kept, the best :data:`FALLEN_GRASPS` of :data:`FALLEN_PROPOSALS`: a board
    lying flat gets edge pinches whose lower jaw is under the board, in the table, and those
    filled the 24 while the ones at an edge over the table's rim or over the rack came later.

    With ``reach`` = (task, goal pose (4, 4)), the kept proposals are first those one arm has
    IK for both where the part lies and at its goal, each group by :func:`approach_score`
    (:func:`reach_rank`)."""
    up_now = lying[:3, :3].T @ UP
    up_then = initial[:3, :3].T @ UP
    if rotation_angle_between(up_now, up_then) <= FALLEN_TILT_RAD:
        return ()
    found = proposals_at(part, lying, seed, world)
    if reach is not None:
        found = reach_rank(found, reach[0], (lying, reach[1]))
    kept = found[:FALLEN_GRASPS]
    return tuple(dataclasses.replace(g, name=f"{FALLEN_PREFIX}_{k}") for k, g in enumerate(kept))


def proposals_at(part, pose: np.ndarray, seed: int, world=None, wanted: int = 0) -> list:
    """Grasps proposed on ``part`` resting at ``pose`` (4, 4), ranked from above there, the tool
    point at most :data:`FALLEN_DEPTH_M` deep and high enough that the padded fingertips end
    over the part's bottom; with ``world``, only the best of :data:`FALLEN_PROPOSALS` whose open
    gripper and approach line miss it there; ``wanted``: that many proposed instead."""
    up = pose[:3, :3].T @ UP
    height = float(np.ptp(np.asarray(part.mesh.vertices) @ up))  # of the part as it rests, along world up
    depth = min(FALLEN_DEPTH_M, height - FINGERTIP_REACH_M - FINGERTIP_CLEAR_M)
    wanted = wanted or (FALLEN_GRASPS if world is None else FALLEN_PROPOSALS)
    found = propose_grasps(grasp_surface(part.mesh), up_in_part=up, max_grasps=wanted, seed=seed, depth=depth)
    if world is not None:
        found = [g for g in found if not scene_clearance(world, part.name, g, [("where it lies", pose)])]
    return list(found)


def grasp_surface(mesh):
    """The surface the fallen grasps are proposed on: ``mesh``, or its convex hull when it is
    not watertight. The proposer traces each surface sample through the part to the opposite
    wall; an open mesh may have no wall there (kit_side_table's ``leg_4.stl`` has no triangle
    on one long side, so a leg lying on its side got no pinch across its 24 mm), and its hull
    closes it. The hull holds the part, so a gripper clear of it is clear of the part."""
    return mesh if mesh.is_watertight else mesh.convex_hull


def reach_rank(grasps, task, poses) -> list:
    """``grasps`` best first for the part poses ``poses`` (4, 4 each, world) of ``task``: those
    one arm has IK for at every pose (:func:`one_arm_reaches`) before the others, each group by
    the worst :func:`approach_score` over the poses. A grasp picked from above on a block lying
    on its side approaches sideways once the block stands at its goal: toward the robot or up,
    no arm reaches it (three_blocks seed 4 push@2: 54 choices, every carry without IK at its
    end), but one whose approach turns away from the robot is a plain front grasp there."""
    base = np.asarray(task.robot.base_pose)[:3, 3]

    def key(grasp) -> tuple:
        worst = min(approach_score(pose @ grasp.tool_in_part, base) for pose in poses)
        return (not one_arm_reaches(task, grasp, poses), -quantised(worst))

    return sorted(grasps, key=key)


def one_arm_reaches(task, grasp, poses) -> bool:
    """True when the right or the left arm has an IK solution for ``grasp`` at every part pose
    of ``poses`` (4, 4 each, world; collisions and the path between them not checked)."""
    arms = _arms()
    for side in ("right", "left"):
        targets = gripper_poses_in_torso(task, np.asarray(poses, dtype=float), grasp)
        if all(arms[side].ik(target, arms[side].mid).success for target in targets):
            return True
    return False


@lru_cache(maxsize=1)
def _arms() -> dict:
    return {side: ArmKinematics(side) for side in ("right", "left")}


def approach_score(tool: np.ndarray, base: np.ndarray) -> float:
    """Cosine between the approach (x) of ``tool`` (4, 4) and down-and-away: the unit
    vector halfway between world down and the horizontal from ``base`` (3,) to the tool point;
    1 for an approach from above-front at 45 deg, -1 for one up and toward the robot."""
    away = np.asarray(tool[:3, 3], dtype=float) - np.asarray(base, dtype=float)
    away[2] = 0.0
    norm = float(np.linalg.norm(away))
    away = away / norm if norm > 1e-9 else np.array([1.0, 0.0, 0.0])
    wanted = (away - UP) / np.linalg.norm(away - UP)
    return float(tool[:3, 0] @ wanted)


def scene_world(task, part: str) -> CollisionWorld:
    """The obstacles and every part of ``task`` but ``part`` at their initial poses (a
    recovery's task starts each part where it lies), for :func:`fallen_grasps`."""
    world = CollisionWorld()
    for obstacle in task.obstacles:
        world.add(obstacle.name, obstacle.mesh, obstacle.pose)
    for other in task.parts:
        if other.name != part:
            world.add(other.name, other.mesh, other.initial)
    return world


def rotation_angle_between(a, b) -> float:
    """Angle (rad) between two unit vectors."""
    return float(np.arccos(np.clip(np.dot(a, b), -1.0, 1.0)))


def with_fallen_grasps(task, part: str, lying: np.ndarray, initial: np.ndarray, seed: int, goal=None):
    """``task`` with ``part``'s listed grasps followed by :func:`fallen_grasps` that clear the
    scene of ``task`` (its parts where they lie; with ``goal`` (4, 4), ranked by their reach
    there and where it lies), and its listed pairs (if any) by :func:`fallen_pairs` (the same
    task if there are no fallen grasps)."""
    moved = next(p for p in task.parts if p.name == part)
    reach = None if goal is None else (task, np.asarray(goal, dtype=float))
    extra = fallen_grasps(moved, lying, initial, seed, scene_world(task, part), reach)
    if not extra:
        return task
    in_base = invert(np.asarray(task.robot.base_pose, dtype=float)) @ lying  # the robot's right is its own
    pairs = (*moved.grasp_pairs, *fallen_pairs(extra, in_base)) if moved.grasp_pairs else ()
    grown = dataclasses.replace(moved, grasps=(*moved.grasps, *extra), grasp_pairs=pairs)
    return dataclasses.replace(task, parts=tuple(grown if p is moved else p for p in task.parts))


def fallen_pairs(grasps, lying: np.ndarray) -> tuple:
    """(right, left) name pairs of fallen grasps for a part the task carries with two arms (its
    listed pairs are for its planned rest; without listed pairs the arm planner pairs them
    itself): approaches within :data:`PAIR_PARALLEL_COS`, tool points at least
    :data:`PAIR_SPAN_M` apart, the right hand at the lower y; the :data:`FALLEN_PAIRS` widest.
    ``lying`` (4, 4): the part's pose in the robot's base frame (the right is the robot's)."""
    tools = [lying @ g.tool_in_part for g in grasps]
    found, least_span = [], quantised(PAIR_SPAN_M, 1e-6)
    for a, ta in zip(grasps, tools):
        for b, tb in zip(grasps, tools):
            # quantised: the base-frame transform can split an exact tie by an ulp, machine by machine
            span = quantised(np.linalg.norm(ta[:3, 3] - tb[:3, 3]), 1e-6)
            right_of = quantised(ta[1, 3]) < quantised(tb[1, 3])
            if right_of and ta[:3, 0] @ tb[:3, 0] > PAIR_PARALLEL_COS and span >= least_span:
                found.append((-span, a.name, b.name))
    return tuple((right, left) for _span, right, left in sorted(found)[:FALLEN_PAIRS])


def regrasp_needed(part: str, poses: dict, initial: np.ndarray, tolerances: tuple[float, float]) -> bool:
    """True when ``part`` lies off its initial pose by more than the run's tolerances."""
    position, rotation = pose_error(poses[part], initial)
    return position > tolerances[0] or rotation > tolerances[1]


def first_depart(first_steps, part: str, initial: np.ndarray) -> np.ndarray:
    """The depart of the first plan's move of ``part`` out of ``initial`` (e.g. up out of a
    rack's slot), else straight up."""
    for step in first_steps:
        if step.part == part and pose_error(step.start, initial)[0] < 1e-6:
            return np.asarray(step.depart, dtype=float)
    return UP.copy()


def below_surface(task, part: str, lying: np.ndarray) -> str:
    """Why no re-grasp is tried for a part that fell off the work surface (its highest point
    :data:`OFF_SURFACE_M` under the top the parts started on: on the floor, out of a fixed
    base's reach), else ''."""
    surface = surface_lot(task)
    vertices = np.asarray(task.part(part).mesh.vertices)
    highest = float((vertices @ lying[:3, :3].T)[:, 2].max() + lying[2, 3])
    if surface is None or highest > surface.z - OFF_SURFACE_M:
        return ""
    return f"it fell off the work surface (top {highest:.3f} m, under the surface at {surface.z:.3f} m)"


def set_down_spots(first_steps, part, lying: np.ndarray, initial: np.ndarray, goal: np.ndarray):
    """Where a re-grasp may set ``part`` (a :class:`~pr2_assembly.model.Part`) down, in the
    order tried, as (where, pose, depart of the move after it): its initial pose (departing as
    first planned), then part of the way from where it lies to its goal (:data:`NEARER_SHARES`; a
    part that fell at the table's edge, out of the arms' reach for the carry), turned as at its
    goal and resting on the height its lowest point lies at now, departing up."""
    spots = [("where it started", initial, first_depart(first_steps, part.name, initial))]
    vertices = np.asarray(part.mesh.vertices)
    lowest_now = float((vertices @ lying[:3, :3].T)[:, 2].min() + lying[2, 3])
    for share in NEARER_SHARES:
        nearer = np.asarray(goal, dtype=float).copy()
        nearer[:2, 3] = lying[:2, 3] + share * (goal[:2, 3] - lying[:2, 3])
        lowest_turned = float((vertices @ nearer[:3, :3].T)[:, 2].min())
        nearer[2, 3] = lowest_now - lowest_turned + NEARER_LIFT_M
        spots.append((f"{share:.0%} of the way to its goal", nearer, UP.copy()))
    return spots


def free_spot(task, part: str, lying: np.ndarray, goal: np.ndarray) -> np.ndarray | None:
    """A set-down pose (4, 4) for ``part`` turned as at its goal, on the work surface
    (:func:`surface_lot`) with its edge :data:`OVERHANG_M` over the surface's rim nearest the
    robot, :data:`FREE_CLEARANCE_M` clear of the obstacles, of the other parts of ``task`` where
    they lie (their initial poses) and of every part's goal; along the rim, the nearest to where
    it lies on a :data:`FREE_GRID_M` grid; None if none is free, or if the part is less than
    :data:`RIM_DEPTH_SHARES` overhangs deep (it would tip off). A board lying flat is picked
    only by an edge pinch whose lower jaw goes under it: where it overhangs the rim, as a person
    slides a board to the table's edge. Tried after the spots of :func:`set_down_spots`."""
    surface = surface_lot(task)
    base_x = float(np.asarray(task.robot.base_pose)[0, 3])
    if surface is None or not base_x < surface.lower[0]:
        return None
    world = scene_world(task, part)
    for other in task.parts:
        world.add(f"goal of {other.name}", other.mesh, other.goal)
    body = CollisionBody(task.part(part).mesh, padding=FREE_CLEARANCE_M)
    spot = np.asarray(goal, dtype=float).copy()
    turned = np.asarray(task.part(part).mesh.vertices) @ spot[:3, :3].T
    if np.ptp(turned[:, 0]) < RIM_DEPTH_SHARES * OVERHANG_M:  # it would tip over the rim
        return None
    spot[:3, 3] = (surface.lower[0] - OVERHANG_M - turned[:, 0].min(), 0.0, surface.z - turned[:, 2].min())
    spot[2, 3] += NEARER_LIFT_M
    probe = spot.copy()
    probe[:3, 3] += (FREE_CLEARANCE_M, 0.0, FREE_CLEARANCE_M)  # the grown body clear of the surface
    ys = np.arange(
        surface.lower[1] - turned[:, 1].min(), surface.upper[1] - turned[:, 1].max() + 1e-9, FREE_GRID_M
    )
    for y in ys[np.lexsort((ys, np.round(np.abs(ys - lying[1, 3]), 6)))]:
        probe[1, 3] = y
        body.set_pose(probe)
        if not world.collides(body):
            spot[1, 3] = y
            return spot
    return None


def with_regrasp(steps: list, part: str, lying: np.ndarray, initial: np.ndarray, depart) -> list:
    """``steps`` with a move of ``part`` from ``lying`` to ``initial`` before its first move,
    which then starts at ``initial`` and departs along ``depart`` (the way it goes back in,
    reversed, is the approach of the set-down)."""
    depart = np.asarray(depart, dtype=float)
    first = next(i for i, s in enumerate(steps) if s.part == part)
    set_down = Step(
        part=part,
        stage="prepare",
        start=lying,
        target=initial,
        depart=UP.copy(),
        approach=-depart,
        reason=REGRASP_REASON,
    )
    moved = dataclasses.replace(steps[first], start=initial, depart=depart)
    return [*steps[:first], set_down, moved, *steps[first + 1 :]]
