"""arm_planner node: ``~plan_arm_motion`` (PlanArmMotion) and part->grasp frames as tf2 static transforms.

A request may plan from a base station (``station``), start from given arm joints with the first
part in hand (``start_state``, ``start_held``) and end holding the last (``hold_last``): the
pick, drive, place split of :mod:`pr2_assembly.pipeline.stations`."""

from __future__ import annotations

from dataclasses import dataclass

import rospy
import tf2_ros

from pr2_assembly import arm_planning
from pr2_assembly.arm_planning import CALL_BUDGET_S
from pr2_assembly.model import frames
from pr2_assembly.model.errors import RequestError
from pr2_assembly.ros.conversions import (
    joints_to_msg,
    motion_to_msg,
    msg_to_grasp,
    msg_to_joints,
    msg_to_path,
    msg_to_station,
    msg_to_step,
    transform_stamped,
)
from pr2_assembly.ros.node_utils import TaskCache, spin_node
from pr2_assembly.ros.responses import service_handler


@dataclass(frozen=True)
class Settings:
    """~params: joint-space OMPL time budget per query and of a whole call (s), default scaling."""

    time_budget_s: float = 2.0
    call_budget_s: float = CALL_BUDGET_S
    velocity_scaling: float = 1.0
    acceleration_scaling: float = 1.0


def grasp_transforms(task, extra=()) -> list:
    """part -> grasp static transforms of every listed grasp plus ``extra`` (part, Grasp) pairs."""
    stamp = rospy.Time.now()
    pairs = [(part.name, grasp) for part in task.parts for grasp in part.grasps] + list(extra)
    return [
        transform_stamped(g.tool_in_part, frames.part_frame(p), frames.grasp_frame(p, g.name), stamp)
        for p, g in pairs
    ]


def _station_options(request, steps) -> dict:
    """``start_q``, ``held`` and ``hold_last`` of :func:`arm_planning.plan` from the request."""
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


class ArmPlannerNode:
    def __init__(self, settings: Settings):
        from pr2_assembly.srv import PlanArmMotion, PlanArmMotionResponse

        self.settings = settings
        self.tasks = TaskCache()
        self.response_cls = PlanArmMotionResponse
        self.static_tf = tf2_ros.StaticTransformBroadcaster()
        handler = service_handler(PlanArmMotionResponse)(self._plan)
        self.service = rospy.Service("~plan_arm_motion", PlanArmMotion, handler)

    def _plan(self, request):
        task = msg_to_station(self.tasks.load(request.task_dir), request.station)
        if task.robot is None:
            raise RequestError(f"task {task.name} has no robot (robot: none): no arm motion to plan")
        if not request.paths:
            raise RequestError("paths: empty (one PartPath per step is needed)")
        steps = [msg_to_step(s, i) for i, s in enumerate(request.steps)]
        paths = [msg_to_path(p, i) for i, p in enumerate(request.paths)]
        scaling = {
            "velocity_scaling": request.velocity_scaling or self.settings.velocity_scaling,
            "acceleration_scaling": request.acceleration_scaling or self.settings.acceleration_scaling,
        }
        budgets = {"time_budget_s": self.settings.time_budget_s, "call_budget_s": self.settings.call_budget_s}
        options = _station_options(request, steps)
        result = arm_planning.plan(task, steps, paths, seed=request.seed, **budgets, **scaling, **options)
        rospy.loginfo("plan_arm_motion %s: %s", task.name, result.message)
        used = [(m.part, g) for m in result.motions for g in m.grasps]
        self.static_tf.sendTransform(grasp_transforms(task, used))
        return self.response_cls(
            motions=[motion_to_msg(m) for m in result.motions],
            final_state=joints_to_msg(result.final_positions),
            failed_part=result.failed_part,
            failed_waypoint=int(result.failed_waypoint),
            success=result.success,
            message=result.message,
            error_code=int(result.error_code),
        )


def main() -> int:
    return spin_node("arm_planner", ArmPlannerNode, Settings, "~plan_arm_motion")
