"""The planner services' requests and responses as the pipeline's calls and results (no ROS handles).

:class:`~pr2_assembly.ros.ros_backend.RosBackend` sends these requests to the planner nodes, and
the nodes answer them with :func:`answer_plan_base`, :func:`answer_object_paths` and
:func:`answer_arm_motion`; kept apart
from the handles (services, publishers) so that a test can pass the messages through the wire
format and the nodes' answers without a ROS master. A station's view of the task (base pose,
torso, parts where earlier steps left them, the grasp a carried part is held by) travels as a
``StationView``; an empty one plans the task as loaded from its folder.
"""

from __future__ import annotations

import math

from pr2_assembly import arm_planning, base_planning, object_planning
from pr2_assembly.arm_planning import ArmPlan
from pr2_assembly.model import work_clock
from pr2_assembly.model.errors import ErrorCode, RequestError
from pr2_assembly.model.plan_types import ObjectPlan
from pr2_assembly.ros.conversions import (
    base_plan_fields,
    grasp_to_msg,
    joints_to_msg,
    motion_to_msg,
    msg_to_grasp,
    msg_to_joints,
    msg_to_motion,
    msg_to_path,
    msg_to_station,
    msg_to_step,
    path_to_msg,
    station_to_msg,
    step_to_msg,
)


def _station(seen, task):
    """The StationView of ``seen`` (a station's view of ``task``), or an empty one."""
    from pr2_assembly.msg import StationView

    return station_to_msg(seen, task) if seen is not None else StationView()


def object_request(
    task, task_dir: str, steps, planner: str, seed: int, budget_s: float, seen=None, turn_threads=False
) -> dict:
    """PlanObjectPaths request fields for ``steps`` of ``task`` (folder ``task_dir``) seen as ``seen``."""
    return {
        "task_dir": task_dir,
        "steps": [step_to_msg(s) for s in steps],
        "planner": planner,
        "time_budget_s": budget_s,
        "seed": seed,
        "station": _station(seen, task),
        "turn_threads": turn_threads,
    }


def raise_wall_cap(response) -> None:
    """Raise :class:`~pr2_assembly.model.work_clock.WallCapError` if the node's call hit its
    wall-clock safety cap: the run fails as in process, it does not retry another choice."""
    if not response.success and work_clock.is_wall_cap(response.message):
        raise work_clock.WallCapError(response.message)


def object_plan(response) -> ObjectPlan:
    """The ObjectPlan of a PlanObjectPaths response."""
    raise_wall_cap(response)
    paths = tuple(msg_to_path(p, i) for i, p in enumerate(response.paths))
    code = ErrorCode(response.error_code)
    return ObjectPlan(
        response.success, response.message, code, paths, response.failed_part, response.planning_time_s
    )


def arm_request(task, task_dir: str, steps, paths, seed: int, scaling, seen=None, **options) -> dict:
    """PlanArmMotion request fields; ``scaling`` (velocity, acceleration); ``options``: ``held``
    (side -> Grasp) with ``start_q`` (joint -> rad), ``hold_last``, as :func:`arm_planning.plan`."""
    held = options.get("held") or {}
    return {
        "task_dir": task_dir,
        "steps": [step_to_msg(s) for s in steps],
        "paths": [path_to_msg(p) for p in paths],
        "seed": seed,
        "velocity_scaling": scaling[0],
        "acceleration_scaling": scaling[1],
        "station": _station(seen, task),
        "start_state": joints_to_msg(options.get("start_q") or {}),
        "start_held": [grasp_to_msg(steps[0].part, s, g) for s, g in held.items()],
        "hold_last": bool(options.get("hold_last", False)),
        "call_budget_s": float(options.get("call_budget_s", 0.0)),
    }


def arm_plan(response) -> ArmPlan:
    """The ArmPlan of a PlanArmMotion response (its motions, where the arms end)."""
    raise_wall_cap(response)
    motions = tuple(msg_to_motion(m) for m in response.motions)
    final = msg_to_joints(response.final_state, "final_state")
    code = ErrorCode(response.error_code)
    return ArmPlan(
        response.success, response.message, code, motions, response.failed_part,
        response.failed_waypoint, final_positions=final,
    )  # fmt: skip


def base_request(task_dir: str, steps, seed: int, budget_s: float) -> dict:
    """PlanBase request fields (``budget_s``: OMPL time per drive)."""
    return {
        "task_dir": task_dir,
        "steps": [step_to_msg(s) for s in steps],
        "seed": seed,
        "time_budget_s": budget_s,
    }


# ----------------------------------------------------------------------------- the nodes' side


def answer_plan_base(task, request, settings, response_cls):
    """(response, BasePlan) of a PlanBase request on ``task`` (its robot's start station)."""
    if task.robot is None:
        raise RequestError(f"task {task.name} has no robot (robot: none): no base to plan")
    steps = [msg_to_step(s, i) for i, s in enumerate(request.steps)]
    budget = request.time_budget_s or settings.base_time_budget_s
    result = base_planning.plan(task, steps, seed=request.seed, time_budget_s=budget)
    return response_cls(**base_plan_fields(result)), result


def answer_object_paths(task, request, settings, response_cls):
    """(response, ObjectPlan) of a PlanObjectPaths request on ``task`` (loaded from its task_dir)."""
    task = msg_to_station(task, request.station)
    steps = [msg_to_step(s, i) for i, s in enumerate(request.steps)]
    result = object_planning.plan(
        task,
        steps,
        planner=request.planner or settings.planner,
        time_budget_s=request.time_budget_s or settings.time_budget_s,
        seed=request.seed,
        turn_threads=request.turn_threads,
    )
    response = response_cls(
        paths=[path_to_msg(p) for p in result.paths],
        failed_part=result.failed_part,
        planning_time_s=result.planning_time_s,
        success=result.success,
        message=result.message,
        error_code=int(result.error_code),
    )
    return response, result


def answer_arm_motion(task, request, settings, response_cls):
    """(response, ArmPlan, the task seen from the request's station) of a PlanArmMotion request."""
    task = msg_to_station(task, request.station)
    if task.robot is None:
        raise RequestError(f"task {task.name} has no robot (robot: none): no arm motion to plan")
    if not request.paths:
        raise RequestError("paths: empty (one PartPath per step is needed)")
    steps = [msg_to_step(s, i) for i, s in enumerate(request.steps)]
    paths = [msg_to_path(p, i) for i, p in enumerate(request.paths)]
    scaling = {
        "velocity_scaling": request.velocity_scaling or settings.velocity_scaling,
        "acceleration_scaling": request.acceleration_scaling or settings.acceleration_scaling,
    }
    if not (math.isfinite(request.call_budget_s) and request.call_budget_s >= 0):  # NaN: no bound
        raise RequestError(f"call_budget_s: expected a finite value >= 0, got {request.call_budget_s!r}")
    call_budget = request.call_budget_s or settings.call_budget_s  # 0: the node's
    budgets = {"time_budget_s": settings.time_budget_s, "call_budget_s": call_budget}
    options = arm_options(request, steps)
    result = arm_planning.plan(task, steps, paths, seed=request.seed, **budgets, **scaling, **options)
    response = response_cls(
        motions=[motion_to_msg(m) for m in result.motions],
        final_state=joints_to_msg(result.final_positions),
        failed_part=result.failed_part,
        failed_waypoint=int(result.failed_waypoint),
        success=result.success,
        message=result.message,
        error_code=int(result.error_code),
    )
    return response, result, task


def arm_options(request, steps) -> dict:
    """``start_q``, ``held`` and ``hold_last`` of :func:`arm_planning.plan` from a PlanArmMotion request."""
    options = {"hold_last": bool(request.hold_last)}
    if request.start_state.name or request.start_state.position:
        options["start_q"] = msg_to_joints(request.start_state, "start_state")
    held = {}
    for k, item in enumerate(request.start_held):
        part, side, grasp = msg_to_grasp(item, f"start_held[{k}]")
        if not steps or part != steps[0].part:
            first = steps[0].part if steps else "(no steps)"
            raise RequestError(f"start_held[{k}].part: {part!r} is not the first step's part {first!r}")
        if side in held:
            raise RequestError(f"start_held[{k}].side: two grasps on the {side} arm")
        held[side] = grasp
    if held:
        options["held"] = held
    return options
