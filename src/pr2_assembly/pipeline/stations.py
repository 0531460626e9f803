"""Planning and executing by station: the steps one base pose and torso height serve, in turn.

The base plan (:func:`pr2_assembly.base_planning.plan`) gives every step a station. Consecutive
steps at one station form a group; the object and arm planners run on each group with the task
seen from that station (its robot setup, every part where the earlier groups left it), so each
stage works exactly as with a fixed base. The arm plan of a group ends with both arms HOME,
which is how the robot drives. A task whose steps all share the start station is planned as one
group, i.e. as before. Execution drives the base (and torso) before the first step of a group
and measures the clearance of the simulated drive against the scene (FCL, robot body with the
arms at HOME).

Pick, drive, place: the base plan splits such a step in two halves at different stations. The
group that ends with the pick half is arm-planned to end with the part in hand; the group that
starts with the place half starts from those arm positions with the part in the same grasp (the
part offers only that grasp in both groups' task). If the arm planner holds the part in another
arm configuration than base planning assumed, the drive is planned again for the actual one.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from pr2_assembly import base_planning
from pr2_assembly.model import Task
from pr2_assembly.model.errors import ErrorCode
from pr2_assembly.model.plan_types import STAGE_BUILD, ObjectPlan
from pr2_assembly.robot import robot_model
from pr2_assembly.robot.base import BASE_JOINTS, TORSO_JOINT, planar_pose


@dataclass(frozen=True)
class BaseRequest:
    """A base/torso trajectory for the simulator: ``joint_names``, ``times`` (N,), ``positions`` (N, J)."""

    joint_names: tuple[str, ...]
    times: np.ndarray
    positions: np.ndarray


def station_task(task: Task, robot, poses: dict) -> Task:
    """``task`` seen from a station: its robot setup, each part starting at ``poses[name]``."""
    parts = tuple(dataclasses.replace(p, initial=poses[p.name]) for p in task.parts)
    return dataclasses.replace(task, robot=robot, parts=parts)


def groups(base_plan) -> list[tuple[int, int]]:
    """``[(first, end), ...]`` step ranges that share a station (a new one starts at each move)."""
    starts = sorted({0, *(m.step for m in base_plan.moves)})
    ends = [*starts[1:], len(base_plan.stations)]
    return list(zip(starts, ends))


def base_request(move) -> BaseRequest:
    """The drive of a move followed by its torso change, as one base/torso trajectory."""
    drive = move.trajectory
    times, base = drive.times, drive.positions
    torso = np.full(times.size, move.torso_start_m)
    if abs(move.torso_end_m - move.torso_start_m) > 1e-6:
        extra = np.linspace(0.0, move.torso_duration_s, max(2, int(np.ceil(move.torso_duration_s / 0.1))))
        ramp = _torso_ramp(move.torso_start_m, move.torso_end_m, extra)
        times = np.concatenate([times, times[-1] + extra[1:]])
        base = np.vstack([base, np.repeat(base[-1:], extra.size - 1, axis=0)])
        torso = np.concatenate([torso, ramp[1:]])
    return BaseRequest((*BASE_JOINTS, TORSO_JOINT), times[1:], np.column_stack([base, torso])[1:])


def _torso_ramp(start: float, end: float, times: np.ndarray) -> np.ndarray:
    """Torso positions at ``times`` of a rest-to-rest trapezoid (the torso's own timing)."""
    from pr2_assembly.robot.base import TORSO_ACCELERATION_M_S2, TORSO_VELOCITY_M_S

    total, distance = times[-1], abs(end - start)
    ramp = min(TORSO_VELOCITY_M_S / TORSO_ACCELERATION_M_S2, total / 2.0)
    accel = distance / (ramp * (total - ramp))
    t = np.asarray(times)
    s = np.where(
        t < ramp,
        0.5 * accel * t**2,
        np.where(
            t > total - ramp, distance - 0.5 * accel * (total - t) ** 2, accel * ramp * (t - 0.5 * ramp)
        ),
    )
    return start + np.sign(end - start) * s


def track_checks(task: Task, part_poses: dict, track: np.ndarray, torso_height: float, held=None) -> tuple:
    """``(clearance, first hit)`` of the robot body (holding ``held``) over driven base poses
    (M, 3): the smallest distance (m) to the scene as FCL estimates it (:meth:`RobotBody.
    clearance`: a box pair may read too far, fcl#508, so it is a reported number only), and the
    index of the first pose where the exact collision query (:meth:`RobotBody.collides`, the
    planners' drive validity) finds the body touching the scene, -1 when none does."""
    world = base_planning.base_world(task, part_poses)
    body = base_planning.RobotBody(torso_height)
    if held is not None:
        world.remove(held.part)
        body = held.body(torso_height)
    clearance, hit = float("inf"), -1
    for k, pose in enumerate(track):
        body.set_pose(planar_pose(*pose))
        clearance = min(clearance, body.clearance(world))
        if hit < 0 and body.collides(world):
            hit = k
    return clearance, hit


def merge_object_plans(plans: list[ObjectPlan]) -> ObjectPlan:
    """One ObjectPlan of the groups' plans (the last one's status and message)."""
    last = plans[-1]
    paths = tuple(p for plan in plans for p in plan.paths)
    elapsed = sum(p.planning_time_s for p in plans)
    message = last.message if not last.success else f"{len(paths)} part paths in {len(plans)} stations"
    return dataclasses.replace(last, paths=paths, planning_time_s=elapsed, message=message)


def merge_arm_plans(plans: list):
    """One ArmPlan of the groups' plans (motions in order; the last one's status)."""
    last = plans[-1]
    motions = tuple(m for plan in plans for m in plan.motions)
    elapsed = sum(p.planning_time_s for p in plans)
    message = last.message if not last.success else f"{len(motions)} step motion(s) in {len(plans)} stations"
    return dataclasses.replace(last, motions=motions, planning_time_s=elapsed, message=message)


# ----------------------------------------------------------------------------- the pipeline's part


def plan_motion(backend, report, settings, steps, seed: int, progress, timed) -> bool:
    """Base planning, then object and arm planning station by station; fills ``report``.

    ``timed(stage, call)`` runs ``call`` and adds its time to the report's stage. A free-flying
    task (no robot) has no base: its steps form one group.
    """
    base = None
    if backend.task.robot is not None:
        base = timed("base", lambda: backend.plan_base(steps, seed, settings.base_time_budget_s))
        report.base_plan = base
        report.base = {
            "moves": [m.as_dict() for m in base.moves],
            "planned_min_clearance_m": base.min_clearance_m,
        }
        progress(f"base planning (seed {seed}): {base.message}")
        if not base.success:
            return False
    objects, arms = [], []
    steps = list(base.steps) if base is not None and base.steps else steps
    for first, end in groups(base) if base is not None else [(0, len(steps))]:
        base = report.base_plan  # a drive holding a part (and its place) may have been planned again
        steps = list(base.steps) if base is not None and base.steps else steps
        moves = base is not None and base.moves  # without a move every step sees the task as loaded
        task = _task_at(backend.task, base, steps, first, end) if moves else backend.task
        options = _arm_options(base, first, end, arms)
        if not _plan_group(
            backend, report, settings, steps[first:end], seed, task, objects, arms, progress, timed, options
        ):
            return False
        if "hold_last" in options and not _held_drive_for(backend, report, end, arms[-1], seed, settings):
            return False
    report.object_plan = merge_object_plans(objects)
    report.arm_plan = merge_arm_plans(arms) if arms else None
    return True


def _task_at(task: Task, base, steps, first: int, end: int) -> Task:
    """The task seen from the station of step ``first``: parts where the earlier steps put them
    (a part in hand where the drive took it); a part carried into or out of the group offers
    only the grasp it is held by."""
    poses = {p.name: p.initial for p in task.parts}
    for step in steps[:first]:
        poses[step.part] = step.target
    seen = station_task(task, base.stations[first], poses)
    for move in (base.move_before(first), base.move_before(end)):
        if move is not None and move.held is not None:
            if move.step == first:
                seen = station_task(seen, seen.robot, {**poses, move.held.part: steps[first].start})
            seen = base_planning.restrict_grasps(seen, move.held.part, move.held.grasps)
    return seen


def _arm_options(base, first: int, end: int, arms: list) -> dict:
    """Arm planner options of a group: it starts holding a part, or ends holding one."""
    if base is None:
        return {}
    options = {}
    before, after = base.move_before(first), base.move_before(end)
    if before is not None and before.held is not None:
        options.update(held=before.held.grasps, start_q=dict(arms[-1].final_positions))
    if after is not None and after.held is not None:
        options["hold_last"] = True
    return options


def _held_drive_for(backend, report, k: int, arm_plan, seed: int, settings) -> bool:
    """Re-plan the drive before step ``k`` holding the part as the arm plan holds it, if it differs."""
    move, motion = report.base_plan.move_before(k), arm_plan.motions[-1]
    names = robot_model.arm_joint_names
    grasps = dict(zip(motion.arms, motion.grasps))  # the arm planner may have held it otherwise
    actual = {s: np.array([arm_plan.final_positions[n] for n in names(s)]) for s in grasps}
    same = set(actual) == set(move.held.arms) and all(
        grasps[s].name == move.held.grasps[s].name for s in grasps
    )
    if same and all(np.abs(actual[s] - q).max() < 1e-3 for s, q in move.held.arms.items()):
        return True
    poses = {p.name: p.initial for p in backend.task.parts}
    for step in report.base_plan.steps[:k]:
        poses[step.part] = step.target
    poses.pop(move.held.part)
    label = "+".join(f"{s}/{g.name}" for s, g in grasps.items())
    held = dataclasses.replace(move.held, grasps=grasps, label=label, arms=actual)
    budget = settings.base_time_budget_s
    replanned = base_planning.replan_held(backend.task, report.base_plan, k, held, poses, seed, budget)
    if replanned is None:
        report.base_plan = dataclasses.replace(
            report.base_plan, success=False, error_code=ErrorCode.NO_PATH,
            message=f"step {k + 1} {move.part}: no drive and place holding it as the arm plan does",
        )  # fmt: skip
        return False
    report.base_plan = replanned
    report.base["moves"] = [m.as_dict() for m in replanned.moves]
    report.base["planned_min_clearance_m"] = replanned.min_clearance_m
    return True


def _plan_group(
    backend, report, settings, group, seed, task, objects, arms, progress, timed, options
) -> bool:
    """Object and arm planning of one station's steps on ``task`` (the task seen from the
    station); appends the plans, returns their success."""
    budget = settings.object_time_budget_s
    group = released_steps(task, group)
    args = (task, group, settings.planner, seed, budget)
    plan = timed("object", lambda: backend.plan_object_paths(*args, turn_threads=settings.turn_threads))
    objects.append(plan)
    progress(f"object planning (seed {seed}): {plan.message}")
    if not plan.success or settings.stop_after == "object":
        report.object_plan = merge_object_plans(objects)
        return plan.success
    vel, acc = settings.velocity_scaling, settings.acceleration_scaling
    motion = timed("arm", lambda: backend.plan_arm_motion(task, group, plan.paths, seed, vel, acc, **options))
    arms.append(motion)
    progress(f"arm planning (seed {seed}): {motion.message}")
    if not motion.success:
        report.object_plan, report.arm_plan = merge_object_plans(objects), merge_arm_plans(arms)
    return motion.success


def released_steps(task: Task, steps) -> list:
    """``steps`` with the target of a part pushed home (``push`` in the task) at its release
    pose: it is carried there, let go, and pushed the rest of the way by the arm planner's
    push segments."""
    return [_released(task, s) if s.stage == STAGE_BUILD and task.part(s.part).push else s for s in steps]


def _released(task: Task, step):
    """``step`` (the build step of a part pushed home) ending at the part's release pose; a
    parking or set-down step of the part ends where it is sent."""
    return dataclasses.replace(step, target=task.part(step.part).release)


def drive_before(backend, report, k: int, step_report, progress, timed) -> tuple[bool, str]:
    """Drive the base (and torso) to step ``k``'s station if it has a new one; (ok, message)."""
    move = report.base_plan.move_before(k) if report.base_plan is not None else None
    if move is None:
        return True, ""
    poses = backend.part_poses()
    ok, message, track = timed("sim", lambda: backend.execute_base(base_request(move)))
    step_report.base_move = move.as_dict()
    if not ok:
        return False, message
    clearance, hit = track_checks(backend.task, poses, track, move.torso_start_m, move.held)
    step_report.base_move["sim_min_clearance_m"] = round(clearance, 4)
    step_report.base_move["sim_first_collision"] = hit  # -1: the exact query found no contact
    report.base["sim_min_clearance_m"] = min(report.base["sim_min_clearance_m"], clearance)
    start, end = (np.round(p, 3).tolist() for p in (move.start, move.end))
    touched = f", touches the scene at driven pose {hit} of {len(track)}" if hit >= 0 else ""
    progress(f"base: {start} -> {end}, torso {move.torso_end_m:.3f} m, clearance {clearance:.3f} m{touched}")
    return True, ""
