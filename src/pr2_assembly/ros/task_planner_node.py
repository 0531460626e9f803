"""task_planner node: ``~plan_task`` (pr2_assembly/PlanTask) backed by :mod:`pr2_assembly.task_planning`,
and ``~plan_base`` (pr2_assembly/PlanBase): a station per step and the drives between them
(:mod:`pr2_assembly.base_planning`, answered by :mod:`.planner_calls`)."""

from __future__ import annotations

from dataclasses import dataclass

import rospy

from pr2_assembly import task_planning
from pr2_assembly.ros.conversions import step_to_msg
from pr2_assembly.ros.node_utils import TaskCache, spin_node
from pr2_assembly.ros.planner_calls import answer_plan_base
from pr2_assembly.ros.responses import CallGate, service_handler


@dataclass(frozen=True)
class Settings:
    """~params: default ordering method and time budget (s); OMPL time per base drive (s)."""

    method: str = "verified"
    time_budget_s: float = 10.0
    base_time_budget_s: float = 5.0
    max_active_calls: int = 2  # calls planned at once (the machine has 2 cores)
    max_queued_calls: int = 8  # calls waiting; any more are answered BUSY at once


class TaskPlannerNode:
    def __init__(self, settings: Settings):
        from pr2_assembly.srv import PlanBase, PlanBaseResponse, PlanTask, PlanTaskResponse

        self.settings = settings
        self.gate = CallGate(settings.max_active_calls, settings.max_queued_calls)
        self.tasks = TaskCache()
        self.response_cls = PlanTaskResponse
        self.handle = service_handler(PlanTaskResponse, self.gate)(self._plan_task)
        self.service = rospy.Service("~plan_task", PlanTask, self.handle)
        self.base_response_cls = PlanBaseResponse
        base_handle = service_handler(PlanBaseResponse, self.gate)(self._plan_base)
        self.base_service = rospy.Service("~plan_base", PlanBase, base_handle)

    def _plan_base(self, request):
        task = self.tasks.load(request.task_dir)
        response, result = answer_plan_base(task, request, self.settings, self.base_response_cls)
        rospy.loginfo("plan_base %s: %s", task.name, result.message)
        return response

    def _plan_task(self, request):
        task = self.tasks.load(request.task_dir)
        method = request.method or self.settings.method
        budget = request.time_budget_s or self.settings.time_budget_s
        result = task_planning.plan(task, method=method, time_budget_s=budget)
        rospy.loginfo("plan_task %s (%s): %s", task.name, method, result.message)
        return self.response_cls(
            steps=[step_to_msg(s) for s in result.steps],
            heuristic_feasible=bool(result.heuristic_feasible),
            notes=list(result.notes),
            planning_time_s=result.planning_time_s,
            success=result.success,
            message=result.message,
            error_code=int(result.error_code),
        )


def main() -> int:
    return spin_node("task_planner", TaskPlannerNode, Settings, "~plan_task")
