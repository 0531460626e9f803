"""Take a placed part off again to make way: the part that blocks every slide of a fallen one.

A board fallen flat between two parts already placed (kit_chair's seat let go 2 cm off its goal
between the chair's side frames, onto the table under it) has no pick where it lies, and the
only way it can slide (along the frames) is drawn toward the robot, with the hand reaching down
between them behind its far edge: each arm's forearm then crosses the frame on its own side. A
person takes one frame away first, draws the board out, and puts the frame back. The rule: when
every re-grasp and slide of a fallen part failed, each *done* part near it (within the run's
tolerances of its goal, :data:`NEAR_M` of the fallen part where it lies, with listed grasps;
a fastened one only if it holds up no part put in after it, and it is then unfastened first and
fastened again when put back, :mod:`.unfasten`) is parked, in turn, where the first plan
picked it (its initial pose) or at a free spot of the surface away from the robot or to the
side (:func:`park_spots`); the fallen part's slides (:mod:`.slide`, then :mod:`.rim_slide`)
are then searched in the scene without it.
The plan is three moves and the rest: the blocker parked (``prepare``), the slide, the blocker
put back (``build``, as the first plan put it in), and the fallen part and the parts after it
as before. Only :mod:`.replanning` uses this, after every other re-grasp failed. Poses are 4x4
(world), units m.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from pr2_assembly.model.geometry import pose_error
from pr2_assembly.model.plan_types import STAGE_BUILD, STAGE_PREPARE, Step
from pr2_assembly.pipeline import regrasp, replan_motions, slide, stations, through_placement

NEAR_M = 0.20  # a done part whose goal lies this near the fallen part (centres) may block it
AWAY_M = 0.25  # the free spots tried for it lie about this far from its goal
TAKE_OFF_REASON = "take off: make way for a part that lies where it cannot be reached"
PUT_BACK_REASON = "put back: where it was taken off from"


def blockers(task, part: str, poses: dict, tolerances: tuple, fastened, order) -> tuple[list, list]:
    """(the names of the done parts of ``task`` (within ``tolerances`` of their goals at
    ``poses``) with listed grasps whose goal lies within :data:`NEAR_M` of ``part`` where it
    lies, nearest first; why each other such part is not taken off). A part ``fastened``
    (name -> partners) is one only when it holds up none of them (:func:`held_up`, ``order``:
    the build order so far, :func:`build_order`): it is unfastened, parked and fastened again when put back
    (:mod:`.unfasten`)."""
    lying = poses[part][:3, 3]
    found, refused = [], []
    for other in task.parts:
        if other.name == part or not other.grasps:
            continue
        position, rotation = pose_error(poses[other.name], other.goal)
        distance = float(np.linalg.norm(other.goal[:3, 3] - lying))
        if position > tolerances[0] or rotation > tolerances[1] or distance > NEAR_M:
            continue
        held = held_up(other.name, [p for p in fastened(other.name) if p != part], order)  # part: re-placed
        if held:
            refused.append(f"{other.name} is fastened to {', '.join(held)}, put in after it: not taken off")
            continue
        found.append((round(distance, 6), other.name))
    return [name for _distance, name in sorted(found)], refused


def held_up(name: str, partners, order) -> list:
    """The ``partners`` that part ``name``, fastened to them, may hold up: those put in after it
    in ``order`` (the build order so far, :func:`build_order`; a part not in it, such as a base frame the plan
    never moves, stood there from the start). Taking ``name`` off would drop them."""
    rank = {n: i for i, n in enumerate(order)}
    mine = rank.get(name, -1)
    return sorted(p for p in partners if rank.get(p, -1) > mine)


def park_spots(current, loaded, blocker: str) -> list:
    """Where ``blocker`` (of ``current``, its parts where they lie) may be parked, in the order
    tried: its initial pose in ``loaded`` (the task as loaded: where the first plan picked it),
    then free spots on the surface (:func:`.through_placement.free_spot`, turned as it lies)
    nearest to :data:`AWAY_M` from its goal away from the robot's base, then to either side."""
    moved = current.part(blocker)
    lying, goal = moved.initial, np.asarray(moved.goal, dtype=float)
    spots = [np.asarray(loaded.part(blocker).initial, dtype=float)]
    away = lying[:2, 3] - np.asarray(current.robot.base_pose)[:2, 3]
    away = away / max(float(np.linalg.norm(away)), 1e-9)
    for offset in (away, np.array([-away[1], away[0]]), np.array([away[1], -away[0]])):
        near = goal.copy()
        near[:2, 3] += AWAY_M * offset
        spot = through_placement.free_spot(current, blocker, lying[:3, :3], near)
        if spot is not None and all(np.linalg.norm(spot[:3, 3] - s[:3, 3]) > 0.05 for s in spots):
            spots.append(spot)
    return spots


def parked_task(current, blocker: str, spot: np.ndarray):
    """``current`` with ``blocker`` lying at ``spot``."""
    poses = {p.name: p.initial for p in current.parts}
    poses[blocker] = np.asarray(spot, dtype=float)
    return stations.station_task(current, current.robot, poses)


def take_off_steps(first_steps, blocker, lying: np.ndarray, spot: np.ndarray) -> tuple[Step, Step]:
    """(the move parking ``blocker`` (a Part) from ``lying`` at ``spot``, the move putting it back
    to its goal): leaving and entering its goal along the first plan's way in (reversed), and
    the spot along its first plan's depart from there (straight up if none)."""
    into = next((s for s in first_steps if s.part == blocker.name and s.stage == STAGE_BUILD), None)
    way_in = np.asarray(into.approach, dtype=float) if into is not None else -regrasp.UP
    depart = regrasp.first_depart(first_steps, blocker.name, spot)
    park = Step(blocker.name, STAGE_PREPARE, np.array(lying, dtype=float), np.array(spot, dtype=float),
                -way_in, -depart, TAKE_OFF_REASON)  # fmt: skip
    back = Step(blocker.name, STAGE_BUILD, np.array(spot, dtype=float), np.array(blocker.goal, dtype=float),
                depart, way_in, PUT_BACK_REASON)  # fmt: skip
    return park, back


def build_order(report) -> list[str]:
    """The parts in the order they were last put in: the first plan's build steps, then each
    recovery plan's (a part put back by a recovery ranks where it was put back)."""
    plans = [report.task_plan.steps if report.task_plan else ()]
    plans += [planned["steps"] for planned in report.recovery_plans]
    return [s.part for steps in plans for s in steps if s.stage == STAGE_BUILD]


def plan(run, current, rest: tuple, seed: int, context: tuple):
    """The plan that takes a blocker off, slides ``part`` and puts the blocker back (see the
    module docstring): (paths, arms, steps, '') or why not. ``rest`` = (steps, part, goal);
    ``context`` = (the part poses, ``plan_motions(run, task, steps, seed, poses) -> (paths,
    arms, why)``, ``slides(task, part, (lying, goal), seed, placed)``: the slides tried)."""
    (steps, part, goal), (poses, plan_motions, slides) = rest, context
    settings = run.settings
    tolerances = (settings.position_tolerance_m, settings.orientation_tolerance_rad)
    first = next(i for i, s in enumerate(steps) if s.part == part)
    placed = {s.part for s in steps[: max(i for i, s in enumerate(steps) if s.part == part)]} - {part}
    first_steps = run.report.task_plan.steps if run.report.task_plan else ()
    # the slide and the rest start after the moves planned before the part's: those parts at
    # their targets (the parking itself is planned from ``current``)
    after = {**poses, **{s.part: s.target for s in steps[:first]}}
    ahead = stations.station_task(current, current.robot, after)
    order = build_order(run.report)
    found_blockers, tried = blockers(current, part, poses, tolerances, run.backend.fastened_to, order)
    for blocker in found_blockers:
        if replan_motions.spent(run):  # the searches below are not timed themselves
            break
        for spot in park_spots(current, run.backend.task, blocker):
            parked = parked_task(ahead, blocker, spot)
            found = next(iter(slides(parked, part, (poses[part], goal), seed, placed | {blocker})), None)
            if found is None:
                tried.append(f"{blocker} parked at {np.round(spot[:3, 3], 3).tolist()} m: no slide of {part}")
                continue
            park, back = take_off_steps(first_steps, current.part(blocker), poses[blocker], spot)
            run.progress(
                f"trying to take {blocker} off to {np.round(spot[:3, 3], 3).tolist()} m, slide {part} "
                f"{found.distance_m * 100:.0f} cm, put {blocker} back"
            )
            planned = _plan_three(
                run, (current, parked), (steps, first, park, back), found, (seed, poses, after, plan_motions)
            )
            if not isinstance(planned, str):
                return planned
            tried.append(f"{blocker} taken off to {np.round(spot[:3, 3], 3).tolist()} m: {planned}")
    return "; ".join(tried) or f"no placed part near {part} to take off"


def _plan_three(run, tasks: tuple, moves: tuple, found, context: tuple):
    """The moves before and the parking, the slide, then the put-back and the rest, each from
    where the one before left the arms; (paths, arms, steps, '') or why not."""
    (current, parked), (steps, first, park, back), (seed, poses, after, plan_motions) = tasks, moves, context
    part, settings, before = steps[first].part, run.settings, run.arm_q
    try:
        paths1, arms1, why = plan_motions(run, current, [*steps[:first], park], seed, poses)
        if why:
            return f"parking it: {why}"
        run.arm_q = slide.end_joints_all(arms1.motions, run.arm_q)
        if replan_motions.spent(run):  # the push motion takes no budget
            return f"sliding it: {replan_motions.spent(run)}"
        options = (seed, settings.velocity_scaling, settings.acceleration_scaling, run.arm_q)
        motion = run.timed("arm", lambda: slide.slide_motion(parked, part, poses[part], found, options))
        if isinstance(motion, str):
            return motion
        run.arm_q = slide.end_joints(motion, run.arm_q)
        rest_poses = {**after, back.part: back.start, part: found.pose}
        rest_task = slide.with_picks(
            stations.station_task(run.backend.task, current.robot, rest_poses), part, found.picks
        )
        moved = [back, dataclasses.replace(steps[first], start=found.pose), *steps[first + 1 :]]
        paths3, arms3, why = plan_motions(run, rest_task, moved, seed, rest_poses)
        if why:
            return f"after the slide: {why}"
    finally:
        run.arm_q = before
    step, path = slide.slide_step(part, poses[part], found)
    paths = dataclasses.replace(paths3, paths=(*paths1.paths, path, *paths3.paths))
    arms = dataclasses.replace(arms3, motions=(*arms1.motions, motion, *arms3.motions))
    return paths, arms, [*steps[:first], park, step, *moved], ""
