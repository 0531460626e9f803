"""object_planner node: ``~plan_object_paths`` (PlanObjectPaths) and rviz markers of the paths.

A request's ``station`` gives the task as seen from a base station (robot setup, parts where the
earlier steps left them); empty, the task is planned as loaded from its folder
(:mod:`.planner_calls` answers it)."""

from __future__ import annotations

from dataclasses import dataclass

import rospy
from visualization_msgs.msg import MarkerArray

from pr2_assembly.ros.markers import path_markers
from pr2_assembly.ros.node_utils import TaskCache, spin_node
from pr2_assembly.ros.planner_calls import answer_object_paths
from pr2_assembly.ros.responses import CallGate, service_handler


@dataclass(frozen=True)
class Settings:
    """~params: default planner, time budget for one whole call (s), call queue bounds."""

    planner: str = "RRTConnect"
    time_budget_s: float = 8.0
    max_active_calls: int = 2  # calls planned at once (the machine has 2 cores)
    max_queued_calls: int = 8  # calls waiting; any more are answered BUSY at once


class ObjectPlannerNode:
    def __init__(self, settings: Settings):
        from pr2_assembly.srv import PlanObjectPaths, PlanObjectPathsResponse

        self.settings = settings
        self.gate = CallGate(settings.max_active_calls, settings.max_queued_calls)
        self.tasks = TaskCache()
        self.response_cls = PlanObjectPathsResponse
        self.markers = rospy.Publisher("~paths", MarkerArray, queue_size=1, latch=True)
        handler = service_handler(PlanObjectPathsResponse, self.gate)(self._plan)
        self.service = rospy.Service("~plan_object_paths", PlanObjectPaths, handler)

    def _plan(self, request):
        task = self.tasks.load(request.task_dir)
        response, result = answer_object_paths(task, request, self.settings, self.response_cls)
        rospy.loginfo("plan_object_paths %s: %s", task.name, result.message)
        if result.paths:
            self.markers.publish(path_markers(result.paths, rospy.Time.now()))
        return response


def main() -> int:
    return spin_node("object_planner", ObjectPlannerNode, Settings, "~plan_object_paths")
