"""Re-grasping another knocked part a recovery's replan fails on (issue 26).

The re-grasp rules of :mod:`.replanning` work on the part the replan failed on. When its grasps
for the face it lies on get it past its own move and the plan then fails on another part lying
off its start (kit_chair seed 2 ``drop@1``: frame_right dropped flat and knocked frame_left, the
base, which the first plan never moves and has no listed grasp, flat too), that part gets its
own grasps for the face it lies on, then a set-down on another face. Reached only after the
failed part's own grasps for its face failed: a recovery that worked before plans as before.
"""

from __future__ import annotations

from pr2_assembly.pipeline import regrasp


def replan(run, task, rest: tuple, failed: tuple, poses: dict, planners: tuple):
    """After the grasps for the face ``part`` (of ``rest`` = (steps, part, seed)) lies on in
    ``task``, ``failed`` (plan, why) on another part that lies off its initial pose: that part's
    grasps for the face it lies on too, then its set-down on another face, and so on for each
    next part failed on (once each). ``planners``: replanning's (plan_motions,
    through_placement). (the task with them, paths, arms, steps, '') or (task, failed plan,
    None, steps, why); the set-downs of ``part`` after it keep the grown task."""
    (steps, part, seed), (plan, why) = rest, failed
    plan_motions, through_placement = planners
    tolerances = (run.settings.position_tolerance_m, run.settings.orientation_tolerance_rad)
    tried = {part}
    while plan is not None and plan.failed_part and plan.failed_part not in tried:
        other = plan.failed_part
        tried.add(other)
        initial = run.backend.task.part(other).initial
        goal = next((s.target for s in reversed(steps) if s.part == other), None)
        grown = regrasp.with_fallen_grasps(task, other, poses[other], initial, seed, goal)
        if grown is task or not regrasp.regrasp_needed(other, poses, initial, tolerances):
            break
        run.progress(f"{why}; trying grasps for the face {other} lies on too")
        task, (paths, arms, again) = grown, plan_motions(run, grown, steps, seed, poses)
        if not again:
            return task, paths, arms, steps, ""
        found = through_placement(run, task, (steps, other, goal), seed, poses)
        if isinstance(found, tuple):
            return (task, *found)
        plan, why = paths, f"{again}; {found}"
    return task, plan, None, steps, why
