"""arm_planner node: ``~plan_arm_motion`` (PlanArmMotion) and part->grasp frames as tf2 static transforms.

A request may plan from a base station (``station``), start from given arm joints with the first
part in hand (``start_state``, ``start_held``) and end holding the last (``hold_last``): the
pick, drive, place split of :mod:`pr2_assembly.pipeline.stations` (:mod:`.planner_calls`
answers it)."""

from __future__ import annotations

from dataclasses import dataclass

import rospy
import tf2_ros

from pr2_assembly.arm_planning import CALL_BUDGET_S
from pr2_assembly.model import frames
from pr2_assembly.ros.conversions import transform_stamped
from pr2_assembly.ros.node_utils import TaskCache, spin_node
from pr2_assembly.ros.planner_calls import answer_arm_motion
from pr2_assembly.ros.responses import CallGate, service_handler


@dataclass(frozen=True)
class Settings:
    """~params: joint-space OMPL time budget per query and of a whole call (s), default scaling."""

    time_budget_s: float = 2.0
    call_budget_s: float = CALL_BUDGET_S
    velocity_scaling: float = 1.0
    acceleration_scaling: float = 1.0
    max_active_calls: int = 2  # calls planned at once (the machine has 2 cores)
    max_queued_calls: int = 8  # calls waiting; any more are answered BUSY at once


def grasp_transforms(task, extra=()) -> list:
    """part -> grasp static transforms of every listed grasp plus ``extra`` (part, Grasp) pairs."""
    stamp = rospy.Time.now()
    pairs = [(part.name, grasp) for part in task.parts for grasp in part.grasps] + list(extra)
    return [
        transform_stamped(g.tool_in_part, frames.part_frame(p), frames.grasp_frame(p, g.name), stamp)
        for p, g in pairs
    ]


class ArmPlannerNode:
    def __init__(self, settings: Settings):
        from pr2_assembly.srv import PlanArmMotion, PlanArmMotionResponse

        self.settings = settings
        self.gate = CallGate(settings.max_active_calls, settings.max_queued_calls)
        self.tasks = TaskCache()
        self.response_cls = PlanArmMotionResponse
        self.static_tf = tf2_ros.StaticTransformBroadcaster()
        handler = service_handler(PlanArmMotionResponse, self.gate)(self._plan)
        self.service = rospy.Service("~plan_arm_motion", PlanArmMotion, handler)

    def _plan(self, request):
        loaded = self.tasks.load(request.task_dir)
        response, result, task = answer_arm_motion(loaded, request, self.settings, self.response_cls)
        rospy.loginfo("plan_arm_motion %s: %s", task.name, result.message)
        used = [(m.part, g) for m in result.motions for g in m.grasps]
        self.static_tf.sendTransform(grasp_transforms(task, used))
        return response


def main() -> int:
    return spin_node("arm_planner", ArmPlannerNode, Settings, "~plan_arm_motion")
