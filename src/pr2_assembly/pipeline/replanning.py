"""Replanning in a recovery: the task, object and arm plans of the rest from the simulated state.

:func:`replan` plans the rest through the same stages as a first plan: the task planner on the
task whose parts start where they lie (a part within the run's tolerances of its goal counts as
done there; a task without a parking lot may park where its parts lay, and a full lot falls
back to :mod:`.parking`'s wider ones), then object and arm planning with the arms where they
are; when those find no motion for a fallen part, again with the re-grasp rules of
:mod:`.regrasp`; when a part lies pressed into a neighbour, once more from the parts lifted out
of contact, and when a goal overlaps a part done a few mm off its own, with that goal moved
along (:mod:`.unstick`). Every fallback runs only after the plan before it failed, so a
recovery that succeeded first time plans as it always did.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from pr2_assembly import task_planning
from pr2_assembly.model.geometry import pose_error
from pr2_assembly.pipeline import (
    also_fallen,
    regrasp,
    reseat,
    rim_slide,
    slide,
    slots,
    stations,
    take_off,
    through_placement,
    two_arm_regrasp,
    unfasten,
    unstick,
)
from pr2_assembly.pipeline.parking import fallback_lots, with_parking
from pr2_assembly.pipeline.replan_motions import (
    BUDGET_GROWTH,  # noqa: F401 (tests read it here)
    capped,
    limited,
    spent,
)
from pr2_assembly.pipeline.replan_motions import plan_motions as _plan_motions

NO_SLOT = "no free parking slot"  # the task planner's message when its lot is full
# A part pressed into a neighbour (ODE's contacts sink ~1 mm): the object planner's start check
# or the task planner's boxes refuse where it lies
STUCK_SIGNS = (unstick.START_SIGN, "buried or walled in")
# A goal overlapping a part done a few mm off its own (within the run's tolerances)
TARGET_SIGN = "target pose is in collision"


def replan(run, seed: int):
    """Task, object and arm plans of the rest from the simulated state; (steps, motions) or why not.

    When a part lies pressed into a neighbour (its start in collision for the object planner,
    or buried for the task planner's boxes), the rest is planned once more from the parts
    lifted out of contact (:func:`.unstick.free_poses`)."""
    poses = run.backend.part_poses()
    result = _replan_from(run, seed, poses)
    if isinstance(result, str) and TARGET_SIGN in result:
        again = _replan_from(run, seed, poses, follow=True)
        result = again if not isinstance(again, str) else f"{result}; seated against its neighbours: {again}"
    tolerances = (run.settings.position_tolerance_m, run.settings.orientation_tolerance_rad)
    if isinstance(result, str) and slots.DEPART_SIGN in result:
        result = _straightened(run, seed, poses, result)
    if not isinstance(result, str) or not any(sign in result for sign in STUCK_SIGNS):
        return result
    freed, lifted = unstick.free_poses(run.backend.task, poses, tolerances)
    if not lifted:
        return result
    moved = ", ".join(f"{name} {mm:g} mm" for name, mm in lifted.items())
    run.progress(f"{result}; planning again from {moved} out of contact")
    again = _replan_from(run, seed, freed, follow=TARGET_SIGN in result)
    return again if not isinstance(again, str) else f"{result}; from {moved} out of contact: {again}"


def _straightened(run, seed: int, poses: dict, result: str):
    """After ``result`` (why not) found no straight way out of a part's start, the replan from
    the parts near their slot squared to their goal's orientation (:func:`.slots.straightened`)."""
    squared, names = slots.straightened(run.backend.task, poses)
    if not names:
        return result
    run.progress(f"{result}; planning again from {', '.join(names)} squared in its slot")
    again = _replan_from(run, seed, squared)
    return again if not isinstance(again, str) else f"{result}; squared in its slot: {again}"


def _replan_from(run, seed: int, poses: dict, follow: bool = False):
    """:func:`replan` from the part poses ``poses`` (4, 4 each); ``follow``: targets blocked by
    a done part a few mm off its goal follow it (:func:`.unstick.follow_neighbours`)."""
    backend, settings, report = run.backend, run.settings, run.report
    tolerances = (settings.position_tolerance_m, settings.orientation_tolerance_rad)
    current = stations.station_task(backend.task, backend.task.robot, poses)
    ordering = stations.station_task(
        with_parking(backend.task), current.robot, _done_at_goal(current, tolerances)
    )
    order = _timed_order(run, ordering)
    for lot in fallback_lots(backend.task) if NO_SLOT in order.message else ():
        if order.success or NO_SLOT not in order.message:
            break
        wider = dataclasses.replace(ordering, parking_lot=lot)
        run.progress(f"task planning from the current state: {order.message}; parking on {lot}")
        order = _timed_order(run, wider)
    if not order.success:
        return f"task planning from the current state: {order.message}"
    steps = slots.from_where_they_lie(remaining_steps(order.steps, poses, tolerances), ordering, current)
    first_steps = report.task_plan.steps if report.task_plan else ()
    steps, parked = slots.park_where_they_started(backend.task, steps, poses, first_steps)
    if parked:
        run.progress(f"taking {', '.join(parked)} off again to where they started")
    if not steps:
        return [], []
    if not follow:  # the retry with blocked targets following their neighbours follows them itself
        steps, seated = reseat.follow_moved_neighbours(backend.task, steps, poses, tolerances)
        for name, near in seated.items():
            run.progress(f"seating {name} where {', '.join(near)} lie now (moved together, within tolerance)")
    else:
        steps, followed = unstick.follow_neighbours(backend.task, steps, poses, tolerances)
        if not followed:
            return "no target blocked by a done part to seat against it"
        run.progress("seating " + ", ".join(f"{p} against {n} where it lies" for p, n in followed.items()))
    paths, arms, why = _plan_motions(run, current, steps, seed, poses)
    if why:  # the fallbacks' own searches are not timed: none past the limit (spent raises)
        spent(run)
    if why and slots.DEPART_SIGN in why:
        paths, arms, steps, why = _depart_the_way_in(run, current, steps, seed, (paths, arms, why), poses)
    if why:
        paths, arms, steps, why = _regrasp_retry(run, current, steps, seed, (paths, why), poses)
    if why:
        return why
    moves = unfasten.fastened_moves(steps, backend.fastened_to, backend.task, poses)  # each undone first
    fastened = unfasten.undone_parts(steps, moves)
    if fastened:
        run.progress(f"unfastening {unfasten.describe(fastened)} to take it off again")
        arms = unfasten.with_unfasten(arms, moves)
        if report.recoveries:
            report.recoveries[-1]["unfastened"] = {p: list(n) for p, n in fastened.items()}
    report.recovery_plans.append({"steps": steps, "object_plan": paths, "arm_plan": arms})
    return steps, list(arms.motions)


def _depart_the_way_in(run, current, steps, seed: int, failed: tuple, poses: dict):
    """After ``failed`` (paths, arms, why) refused the failed part's way out of its start, the
    plan again with it leaving along its way in (:func:`.slots.depart_the_way_in`), and so on
    for each next part refused so (once each); (paths, arms, steps, why): that plan when it
    gets past the ways out (a later failure is then what the re-grasps retry), else ``failed``
    with ``steps``."""
    turned, plan, why, done = steps, failed[0], failed[2], set()
    while plan.failed_part not in done:
        done.add(plan.failed_part)
        turned = slots.depart_the_way_in(turned, plan.failed_part)
        if turned is None:
            break
        run.progress(f"{why}; {plan.failed_part} leaves its start the way it goes in")
        paths, arms, why = _plan_motions(run, current, turned, seed, poses)
        if not why or slots.DEPART_SIGN not in why:
            return paths, arms, turned, why
        plan = paths
    if why == failed[2]:  # no way in to leave by
        return (*failed[:2], steps, why)
    return (*failed[:2], steps, f"{failed[2]}; leaving the way it goes in: {why}")


def _regrasp_retry(run, current, steps, seed: int, failed: tuple, poses: dict):
    """After ``failed`` (the failed plan, why) from where the parts lie, for the part it failed
    on (:mod:`.regrasp`): grasps for the face it lies on, then also a set-down first (where it
    started, or nearer its goal); (paths, arms, steps, '') or (..., why)."""
    plan, why = failed
    part, settings, others = plan.failed_part, run.settings, ""
    tolerances = (settings.position_tolerance_m, settings.orientation_tolerance_rad)
    initial = next((p.initial for p in run.backend.task.parts if p.name == part), None)
    if initial is None or not regrasp.regrasp_needed(part, poses, initial, tolerances):
        return None, None, steps, why
    if unstick.lift_first(run.backend.task, poses, tolerances, why):  # :func:`replan` lifts, then retries
        return None, None, steps, why
    below = regrasp.below_surface(run.backend.task, part, poses[part])
    if below:
        return None, None, steps, f"{why}; {below}"
    goal = next((s.target for s in reversed(steps) if s.part == part), None)
    if getattr(run, "sliding", "") == part and goal is not None:  # right after its slide: that pick screen
        return _pick_where_slid(run, current, (steps, part, goal), seed, (poses, why))
    regrasping = regrasp.with_fallen_grasps(current, part, poses[part], initial, seed, goal)
    if regrasping is not current:
        run.progress(f"{why}; trying grasps for the face {part} lies on")
        paths, arms, again = _plan_motions(run, regrasping, steps, seed, poses)
        if not again:
            return paths, arms, steps, ""
        planners = (_plan_motions, _through_placement)
        regrasping, paths, arms, also, again = also_fallen.replan(
            run, regrasping, (steps, part, seed), (paths, again), poses, planners
        )
        if not again:
            return paths, arms, also, ""
        others = f"with the grasps for the face it lies on: {again}" if again != why else ""
    first_steps = run.report.task_plan.steps if run.report.task_plan else ()
    if goal is None:  # the part has no step left: nothing to set down on the way to
        return None, None, steps, f"{why}; {part} has no step left to re-seat it"
    tried, moved = [], run.backend.task.part(part)
    spots = regrasp.set_down_spots(first_steps, moved, poses[part], initial, goal)
    free = regrasp.free_spot(current, part, poses[part], goal)
    spots += [("over the work surface's rim", free, regrasp.UP.copy())] if free is not None else []
    for where, spot, depart in spots:
        retried = regrasp.with_regrasp(list(steps), part, poses[part], spot, depart)
        run.progress(f"{why}; trying to set {part} down {where} first")
        paths, arms, again = _plan_motions(run, regrasping, retried, seed, poses)
        if not again:
            return paths, arms, retried, ""
        tried.append(f"set down {where} first: {again}")
    found = _through_placement(run, current, (steps, part, goal), seed, poses)
    if isinstance(found, tuple):
        return found
    both = _two_arm(run, current, (steps, part, initial, goal), seed, poses)
    if isinstance(both, tuple):
        return both
    slid = (
        ""
        if getattr(run, "sliding", "")
        else _slide_then_pick(run, current, (steps, part, goal), seed, poses)
    )
    if isinstance(slid, tuple):
        return slid
    cleared = "" if getattr(run, "sliding", "") else _take_off(run, current, (steps, part, goal), seed, poses)
    if isinstance(cleared, tuple):
        return cleared
    return None, None, steps, "; ".join(t for t in [why, others, *tried, found, both, slid, cleared] if t)


def _take_off(run, current, rest: tuple, seed: int, poses: dict):
    """After every re-grasp and slide failed: a placed part near ``part`` taken off, the part
    slid, the placed one put back (:mod:`.take_off`); (paths, arms, steps, '') or why not."""
    return take_off.plan(run, current, rest, seed, (poses, _plan_motions, _all_slides))


def _through_placement(run, current, rest: tuple, seed: int, poses: dict):
    """The last re-grasp: set ``part`` down once on another resting face, from which a grasp
    carries it to ``goal`` (:mod:`.through_placement`; one set-down a plan, up to
    ``MAX_PLACEMENTS`` faces tried); (paths, arms, steps, '') or why not."""
    steps, part, goal = rest
    tried, build = [], max(i for i, s in enumerate(steps) if s.part == part)
    placed = {s.part for s in steps[:build]} - {part}
    for through in through_placement.placements(current, part, poses[part], goal, seed, placed):
        where = np.round(through.pose[:3, 3], 3).tolist()
        retried = regrasp.with_regrasp(list(steps), part, poses[part], through.pose, regrasp.UP.copy())
        run.progress(
            f"trying to set {part} down at {where} m, turned to a resting face to carry it from, first"
        )
        grasping = through_placement.with_placement(current, part, through)
        paths, arms, again = _plan_motions(run, grasping, retried, seed, poses)
        if not again:
            return paths, arms, retried, ""
        tried.append(f"set down at {where} m, turned to a resting face, first: {again}")
    return "; ".join(tried) or "no resting face with a grasp from where it lies and one to its goal"


def _two_arm(run, current, rest: tuple, seed: int, poses: dict):
    """The re-grasp with both arms (:mod:`.two_arm_regrasp`), after every one-arm one failed:
    straight to ``goal``, then through a set-down; (paths, arms, steps, '') or why not."""
    steps, part, initial, goal = rest
    first_steps = run.report.task_plan.steps if run.report.task_plan else ()
    tried = []
    for where, spot, depart, holding in two_arm_regrasp.tries(
        current, first_steps, part, (poses[part], initial, goal), seed
    ):
        retried = list(steps)
        if spot is not None:  # picked with both arms where it lies, set down, carried on
            retried = regrasp.with_regrasp(retried, part, poses[part], spot, depart)
        run.progress(f"trying to hold {part} with both arms, {where}")
        paths, arms, again = _plan_motions(run, holding, retried, seed, poses)
        if not again:
            return paths, arms, retried, ""
        tried.append(f"with both arms, {where}: {again}")
    return "; ".join(tried) or f"no two-arm hold of {part} where it lies"


def _slide_then_pick(run, current, rest: tuple, seed: int, poses: dict):
    """The very last re-grasp: slide ``part`` along the surface with one closed gripper to where
    a pick works (:mod:`.slide`), then plan the rest from there; (paths, arms, steps, '') or
    why not. The slide is a ``prepare`` step of its own, with its push motion first."""
    steps, part, goal = rest
    settings, tried = run.settings, []
    first = next(i for i, s in enumerate(steps) if s.part == part)
    placed = {s.part for s in steps[: max(i for i, s in enumerate(steps) if s.part == part)]} - {part}
    spent(run)  # the slide searches are not timed themselves (raises past the run's limit)
    for found in _all_slides(current, part, (poses[part], goal), seed, placed):
        spent(run)  # the push motion takes no budget: none starts past the run's time limit
        where = np.round(found.pose[:3, 3], 3).tolist()
        run.progress(
            f"trying to slide {part} {found.distance_m * 100:.0f} cm to {where} m, then pick it there"
        )
        options = (seed, settings.velocity_scaling, settings.acceleration_scaling, run.arm_q)
        motion = run.timed(
            "arm",
            lambda found=found, options=options: slide.slide_motion(
                current, part, poses[part], found, options
            ),
        )
        if isinstance(motion, str):
            tried.append(motion)
            continue
        planned = _plan_after_slide(run, current, (steps, first, part), found, (seed, poses, motion))
        if isinstance(planned, tuple):
            return planned
        tried.append(f"slid {found.distance_m * 100:.0f} cm to {where} m: {planned}")
    return "; ".join(tried) or "no slide along the surface to where a pick works"


def _all_slides(current, part: str, poses: tuple, seed: int, placed):
    """The slides of ``part`` from ``poses`` = (where it lies, its goal), lazily: those of
    :mod:`.slide` (5-15 cm, none toward the robot), then those to the surface's rim
    (:mod:`.rim_slide`, also drawn toward the robot), searched only when the first failed."""
    yield from slide.slides(current, part, *poses, seed, placed)
    yield from rim_slide.rim_slides(current, part, *poses, seed, placed)


def _pick_where_slid(run, current, rest: tuple, seed: int, failed: tuple):
    """Right after a slide, ``part`` picked where it came to rest with the picks the slide's
    screen finds there (:func:`.slide.picks_where_it_lies`); (paths, arms, steps, '') or
    (None, None, steps, why not)."""
    (steps, part, goal), (poses, why) = rest, failed
    placed = {s.part for s in steps[: max(i for i, s in enumerate(steps) if s.part == part)]} - {part}
    picks = slide.picks_where_it_lies(current, part, poses[part], goal, seed, placed)
    if not picks:
        return None, None, steps, f"{why}; no pick where it came to rest after the slide"
    run.progress(f"{why}; trying {len(picks)} pick(s) where {part} came to rest after the slide")
    paths, arms, again = _plan_motions(run, slide.with_picks(current, part, picks), steps, seed, poses)
    return paths, arms, steps, again


def _plan_after_slide(run, current, rest: tuple, found, context: tuple):
    """The rest planned from ``part`` slid to ``found.pose``, the arms where ``motion`` ends;
    (paths, arms, steps with the slide first, '') or why not."""
    steps, first, part = rest
    seed, poses, motion = context
    slid_poses = {**poses, part: found.pose}
    slid_task = slide.with_picks(
        stations.station_task(run.backend.task, current.robot, slid_poses), part, found.picks
    )
    moved = [*steps[:first], dataclasses.replace(steps[first], start=found.pose), *steps[first + 1 :]]
    before, run.arm_q = run.arm_q, slide.end_joints(motion, run.arm_q)
    try:
        paths, arms, why = _plan_motions(run, slid_task, moved, seed, slid_poses)
    finally:
        run.arm_q = before
    if why:
        return why
    step, path = slide.slide_step(part, poses[part], found)
    paths = dataclasses.replace(paths, paths=(*paths.paths[:first], path, *paths.paths[first:]))
    arms = dataclasses.replace(arms, motions=(*arms.motions[:first], motion, *arms.motions[first:]))
    return paths, arms, [*moved[:first], step, *moved[first:]], ""


def _done_at_goal(task, tolerances: tuple[float, float]) -> dict:
    """The part poses the order is planned from: a part within the run's tolerances of its goal
    is done, so it starts at its goal (the task planner moves a part more than 1 mm off, and one
    seated in a slot cannot leave it); the others where they lie."""
    return {
        p.name: p.goal if within(pose_error(p.initial, p.goal), tolerances) else p.initial for p in task.parts
    }


def _timed_order(run, ordering):
    """The task plan of ``ordering`` in the task budget, under a wall cap of the run's time left
    (:func:`.replan_motions.limited`; WallCapError when nothing is left)."""
    budget = capped(run, run.settings.task_time_budget_s)
    with limited(run):
        return run.timed("task", lambda: _plan_task_from(ordering, run.settings.method, budget))


def _plan_task_from(current, method: str, budget_s: float):
    """The task planner on ``current``, in this process with either backend: it is
    deterministic and cheap, and the PlanTask service plans the task folder as loaded (the
    object and arm services take the current state: a station view and ``start_q``)."""
    return task_planning.plan(current, method=method, time_budget_s=budget_s)


def remaining_steps(steps, poses: dict, tolerances: tuple[float, float]) -> list:
    """The steps still to do: all but the build moves of parts already at their goal (a part
    the planner also parks, to take it off again, keeps both of its moves)."""
    counts = {}
    for step in steps:
        counts[step.part] = counts.get(step.part, 0) + 1
    kept = []
    for step in steps:
        position, rotation = pose_error(poses[step.part], step.target)
        at_goal = position <= tolerances[0] and rotation <= tolerances[1]
        if not (at_goal and counts[step.part] == 1):
            kept.append(step)
    return kept


def within(error: tuple[float, float], tolerances: tuple[float, float]) -> bool:
    return error[0] <= tolerances[0] and error[1] <= tolerances[1]
