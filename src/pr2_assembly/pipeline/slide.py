"""Slide, then pick: push a fallen part along the work surface to where a pick works.

A board lying flat on the table has no pick where it lies: every edge pinch puts the lower jaw
into the table and every grasp from above the palm (pinned_shelf's shelves); a board against
the board rack or the table's legs, or next to another part, has its every grasp blocked by
that neighbour. A person slides such a board first: over the table's rim, until it overhangs
enough for an edge pinch, or away from what is in the way. :func:`slides` searches a few such
slides of the part (:data:`DIRECTIONS` horizontal directions x :data:`DISTANCES_M`, shortest
first, straight away from the robot first, none toward it) and keeps those whose slid pose

- keeps the part's centre of mass :data:`COM_INSET_M` inside the surface's rim (it does not
  tip off) and its sweep clear of the obstacles and the other parts (the surface it slides on
  aside: it is checked :data:`LIFT_M` over it),
- has a **pick** there: a grasp proposed from above at the slid pose (as
  :func:`.regrasp.proposals_at`) whose padded open gripper misses the scene there, that one
  arm reaches both there and at the goal, and whose gripper also misses the parts placed
  before it at the goal (the screen :mod:`.through_placement` uses).

:func:`slide_motion` plans the push itself with the push-home machinery
(:func:`pr2_assembly.arm_planning.push_step.push_segments`: one closed gripper behind the
part's rear face, segments ``move``, ``approach``, ``push``, ``retreat``): the part is given a
:class:`~pr2_assembly.model.task.Push` whose release is where it lies and whose "goal" is the
slid pose. The simulator slides it by the fingertips' contact and the table's friction. Only
:mod:`.replanning` uses this, after every other re-grasp of a recovery failed. Poses are 4x4
(world), units m and rad.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import trimesh

from pr2_assembly.arm_planning import (
    PITCHES_RAD,
    PUSHERS,
    ROLLS_RAD,
    StepMotion,
    one_arm_can_hold,
    plan_push,
    scene_clearance,
)
from pr2_assembly.model.collision import CollisionBody
from pr2_assembly.model.plan_types import STAGE_PREPARE, PartPath, Step
from pr2_assembly.model.task import Push
from pr2_assembly.pipeline import regrasp, through_placement
from pr2_assembly.pipeline.parking import surface_lot

DIRECTIONS = 8  # horizontal slide directions, 45 deg apart, the one away from the robot first
PULL_ANGLE_RAD = np.radians(40.0)  # directions this close to straight toward the robot are not tried
DISTANCES_M = (0.05, 0.10, 0.15)  # slide lengths tried, shortest first
COM_INSET_M = 0.06  # the slid part's centre of mass stays this far inside the surface's rim
LIFT_M = 0.002  # the sweep and the push are planned this far over the surface (ODE's contacts
# let a resting part sink ~1 mm into it; the planners' contact padding is 0.3 mm)
SWEEP_STEP_M = 0.01  # the slide's sweep is checked every this far
MAX_SLIDES = 3  # slides handed to the planners, one after the other (each costs a replan)
KEPT_PICKS = 6  # picks at the slid pose handed to the arm planner, best first
PICK_PREFIX = "slid_pick"
EDGE_INSET_M = 0.002  # a thin board is also pushed tilted at its rear top edge, this far below it:
# the closed fingertips (20-30 mm tall) and the palm behind them then clear the table under a
# 15 mm shelf, where a level pusher, or a tilted one 8 mm below the top, hits it
SLIDE_PUSHERS = PUSHERS + tuple(
    (roll, np.inf, pitch, EDGE_INSET_M) for pitch in PITCHES_RAD for roll in ROLLS_RAD
)
SLIDE_REASON = "slide: pushed along the surface to where it can be picked"


@dataclasses.dataclass(frozen=True)
class Slide:
    """A slide of a part from where it lies: its unit ``direction`` (3,), ``distance_m``, the
    slid ``pose`` (4, 4, world) and the grasps that pick it there (``picks``, best first);
    ``pushers``: the pushes tried for it (default :data:`SLIDE_PUSHERS`; a pull toward the
    robot has the downward ones of :mod:`.rim_slide`)."""

    direction: np.ndarray
    distance_m: float
    pose: np.ndarray
    picks: tuple
    pushers: tuple = ()


def search_scenes(task, part: str, lying: np.ndarray, seed: int, placed) -> tuple:
    """What a slide search of ``part`` checks against: (the scene without it, the parts
    ``placed`` at their goals, the grasps tried at every slid pose: the task's, then proposals
    from above, the same at every pose since a slid part keeps its turn)."""
    moved = task.part(part)
    world = regrasp.scene_world(task, part)
    at_goal = through_placement.goal_world(task, part, placed)
    proposals = [*moved.grasps, *regrasp.proposals_at(moved, lying, seed, wanted=regrasp.FALLEN_PROPOSALS)]
    return world, at_goal, proposals


def slides(task, part: str, lying: np.ndarray, goal: np.ndarray, seed: int, placed=()) -> list:
    """Up to :data:`MAX_SLIDES` slides of ``part`` of ``task`` (its parts where they lie) from
    ``lying`` after which it has a pick that also reaches ``goal`` (see the module docstring),
    in the order tried; ``placed``: the parts placed at their goals before ``part`` is."""
    moved = task.part(part)
    lowest = float((np.asarray(moved.mesh.vertices) @ lying[:3, :3].T)[:, 2].min() + lying[2, 3])
    surface = surface_lot(task, lowest)
    if surface is None:
        return []
    world, at_goal, proposals = search_scenes(task, part, lying, seed, placed)
    found = []
    for distance in DISTANCES_M:
        for direction in _directions(task, lying):
            pose = slid_pose(lying, direction, distance)
            if not _on_surface(moved, pose, surface) or _sweep_hits(world, moved, lying, direction, distance):
                continue
            picks = _picks(task, moved, proposals, pose, (world, at_goal, goal))
            if picks:
                found.append(Slide(direction, distance, pose, picks))
            if len(found) == MAX_SLIDES:
                return found
    return found


def picks_where_it_lies(task, part: str, lying: np.ndarray, goal: np.ndarray, seed: int, placed=()) -> tuple:
    """The picks of ``part`` at ``lying`` by the same screen as a slid pose's (the part came to
    rest a few mm and degrees off its slid pose), best first; () if none."""
    moved = task.part(part)
    world = regrasp.scene_world(task, part)
    at_goal = through_placement.goal_world(task, part, placed)
    proposals = [*moved.grasps, *regrasp.proposals_at(moved, lying, seed, wanted=regrasp.FALLEN_PROPOSALS)]
    return _picks(task, moved, proposals, lying, (world, at_goal, goal))


def _directions(task, lying: np.ndarray) -> list:
    """Unit horizontal directions (3,), :data:`DIRECTIONS` around, from the one from the robot's
    base through the part, alternating either side of it; those that pull the part toward the
    robot (within :data:`PULL_ANGLE_RAD` of that way) dropped: the fingertips lead a push, so
    the hand would have to reach behind the part and point back at the shoulder (rounded: the
    same on any machine)."""
    base = np.asarray(task.robot.base_pose)[:2, 3]
    away = lying[:2, 3] - base
    start = float(np.arctan2(away[1], away[0]))
    order = [0] + [s * k for k in range(1, DIRECTIONS // 2 + 1) for s in (1, -1)]
    turns = [2 * np.pi * (((o + DIRECTIONS // 2) % DIRECTIONS) - DIRECTIONS // 2) / DIRECTIONS for o in order]
    kept = [t for t in dict.fromkeys(round(t, 9) for t in turns) if np.pi - abs(t) > PULL_ANGLE_RAD]
    return [np.round([np.cos(start + t), np.sin(start + t), 0.0], 9) for t in kept]


def slid_pose(lying: np.ndarray, direction: np.ndarray, distance: float) -> np.ndarray:
    """``lying`` (4, 4) moved ``distance`` (m) along ``direction`` (3,), turned as it lies."""
    pose = np.array(lying, dtype=float)
    pose[:3, 3] += distance * np.asarray(direction, dtype=float)
    return pose


def _on_surface(part, pose: np.ndarray, surface) -> bool:
    """The centre of mass of ``part`` at ``pose`` at least :data:`COM_INSET_M` inside the rim of
    ``surface`` (it may overhang it: that is where an edge pinch works)."""
    centre = trimesh.transform_points([part.mesh.center_mass], pose)[0, :2]
    lower, upper = np.asarray(surface.lower) + COM_INSET_M, np.asarray(surface.upper) - COM_INSET_M
    return bool(np.all(centre >= lower) and np.all(centre <= upper))


def _sweep_hits(world, part, lying: np.ndarray, direction: np.ndarray, distance: float) -> bool:
    """True when ``part`` slid from ``lying`` (:data:`LIFT_M` up) hits ``world`` on the way."""
    body = CollisionBody(part.mesh)
    count = max(2, int(np.ceil(distance / SWEEP_STEP_M)) + 1)
    for travel in np.linspace(0.0, distance, count)[1:]:
        probe = slid_pose(lying, direction, float(travel))
        probe[2, 3] += LIFT_M
        body.set_pose(probe)
        if world.collides(body):
            return True
    return False


def _picks(task, moved, proposals, pose: np.ndarray, scene) -> tuple:
    """The proposals that pick ``moved`` at ``pose`` and carry it to ``scene``'s goal (padded
    gripper clear there, clear at the goal among the parts placed before, one gripper holds it
    at both, one arm's IK at both), ranked by :func:`.regrasp.reach_rank`, renamed; () if none."""
    world, at_goal, goal = scene
    kept = [g for g in proposals if not scene_clearance(world, moved.name, g, [("slid", pose)], padded=True)]
    kept = [g for g in kept if not scene_clearance(at_goal, moved.name, g, [("its goal", goal)])]
    turns = np.stack([pose[:3, :3], np.asarray(goal)[:3, :3]])  # one gripper holds it (the table's top
    kept = [g for g in kept if one_arm_can_hold(moved, g, turns)]  # board needs two: one-arm picks only)
    kept = [
        g
        for g in regrasp.reach_rank(kept, task, (pose, goal))
        if regrasp.one_arm_reaches(task, g, (pose, goal))
    ]
    return tuple(dataclasses.replace(g, name=f"{PICK_PREFIX}_{k}") for k, g in enumerate(kept[:KEPT_PICKS]))


def pusher_task(task, part: str, lying: np.ndarray, slide: Slide):
    """``task`` with ``part`` lying at ``lying`` and given the push that slides it to
    ``slide.pose`` (both :data:`LIFT_M` up, the sweep's clearance over the surface)."""
    moved = task.part(part)
    start, end = np.array(lying, dtype=float), np.array(slide.pose, dtype=float)
    start[2, 3] += LIFT_M
    end[2, 3] += LIFT_M
    pushing = dataclasses.replace(
        moved, initial=start, goal=end, push=Push(np.asarray(slide.direction, dtype=float), slide.distance_m)
    )
    return dataclasses.replace(task, parts=tuple(pushing if p is moved else p for p in task.parts))


def slide_motion(task, part: str, lying: np.ndarray, slide: Slide, settings: tuple) -> StepMotion | str:
    """The arm motion that slides ``part`` from ``lying`` by ``slide`` (the closed gripper behind
    it: ``move``, ``approach``, ``push``, ``retreat``), or why not; ``settings`` = (seed,
    velocity scaling, acceleration scaling, start joints (dict name -> rad))."""
    seed, vel, acc, start_q = settings
    pushing = pusher_task(task, part, lying, slide)
    options = {"seed": seed, "velocity_scaling": vel, "acceleration_scaling": acc, "start_q": dict(start_q)}
    motion = plan_push(pushing, part, slide.pushers or SLIDE_PUSHERS, **options)
    if not isinstance(motion, StepMotion):
        return f"slide {slide.distance_m * 100:.0f} cm: {motion.reason}"
    return motion


def end_joints(motion: StepMotion, start_q: dict) -> dict:
    """The joints (name -> rad) after ``motion``, from ``start_q``."""
    q = dict(start_q)
    for segment in motion.segments:
        if segment.trajectory is not None:
            positions = np.asarray(segment.trajectory.positions[-1]).tolist()
            q.update(zip(segment.trajectory.joint_names, positions))
    return q


def end_joints_all(motions, start_q: dict) -> dict:
    """The joints (name -> rad) after ``motions`` one after the other, from ``start_q``."""
    q = dict(start_q)
    for motion in motions:
        q = end_joints(motion, q)
    return q


def slide_step(part: str, lying: np.ndarray, slide: Slide) -> tuple:
    """The ``prepare`` step of the slide from ``lying`` and its part path (straight, every
    :data:`SWEEP_STEP_M`): (Step, PartPath)."""
    count = max(2, int(np.ceil(slide.distance_m / SWEEP_STEP_M)) + 1)
    poses = np.stack(
        [slid_pose(lying, slide.direction, float(t)) for t in np.linspace(0.0, slide.distance_m, count)]
    )
    step = Step(part, STAGE_PREPARE, np.array(lying, dtype=float), slide.pose.copy(), slide.direction.copy(),
                slide.direction.copy(), SLIDE_REASON)  # fmt: skip
    length = float(slide.distance_m)
    path = PartPath(part, poses, ("transfer",) * count, length, 0.0, length, 0.0, planner="slide")
    return step, path


def with_picks(task, part: str, picks: tuple):
    """``task`` with ``part``'s grasps ``picks`` (a slide's) first, then its own."""
    moved = task.part(part)
    grown = dataclasses.replace(moved, grasps=(*picks, *moved.grasps))
    return dataclasses.replace(task, parts=tuple(grown if p is moved else p for p in task.parts))
