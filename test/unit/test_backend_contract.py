"""The pipeline's backend contract (pipeline/backend.py): InProcessBackend and RosBackend have the
Protocol's methods with its signatures, and each method does the same on both.

The RosBackend runs without a ROS master: its service proxies and action clients are stubbed by
the nodes' own answers (planner_calls, the task planner node's handler, the simulator node's
service and action handlers on an in-process Simulation), its messages sent through the wire
format."""

from __future__ import annotations

import inspect
import io
import queue

import numpy as np
import pytest
import rospy
from conftest import WORLDS
from pr2_assembly.srv import (
    CommandGripperRequest,
    CommandGripperResponse,
    EvaluatePartsRequest,
    EvaluatePartsResponse,
    GetPartPosesRequest,
    GetPartPosesResponse,
    PlanArmMotionRequest,
    PlanArmMotionResponse,
    PlanBaseRequest,
    PlanBaseResponse,
    PlanObjectPathsRequest,
    PlanObjectPathsResponse,
    PlanTaskRequest,
    PlanTaskResponse,
    RunUntilSettledRequest,
    RunUntilSettledResponse,
)
from std_srvs.srv import TriggerResponse

from pr2_assembly.model import load_task
from pr2_assembly.model.errors import ErrorCode
from pr2_assembly.pipeline import Backend, InProcessBackend
from pr2_assembly.pipeline.stations import BaseRequest
from pr2_assembly.robot.base import BASE_JOINTS, TORSO_JOINT, planar
from pr2_assembly.ros import (
    arm_planner_node,
    object_planner_node,
    planner_calls,
    ros_backend,
    sim_services,
    task_planner_node,
)
from pr2_assembly.ros.node_utils import TaskCache
from pr2_assembly.ros.responses import service_handler
from pr2_assembly.simulation import Simulation

METHODS = [name for name in Backend.__dict__ if not name.startswith("_") and callable(Backend.__dict__[name])]


def _wire(msg):
    buffer = io.BytesIO()
    msg.serialize(buffer)
    return type(msg)().deserialize(buffer.getvalue())


def _parameters(fn) -> list:
    """(name, kind, default) of every parameter: annotations are the implementations' own."""
    return [(p.name, p.kind, p.default) for p in inspect.signature(fn).parameters.values()]


def test_the_protocol_has_the_eleven_methods():
    assert len(METHODS) == 11
    assert {"plan_task", "plan_base", "plan_object_paths", "plan_arm_motion", "execute_motion"} <= set(
        METHODS
    )


@pytest.mark.parametrize("cls", [InProcessBackend, ros_backend.RosBackend], ids=lambda c: c.__name__)
@pytest.mark.parametrize("name", METHODS)
def test_each_backend_has_the_protocols_signature(cls, name):
    assert _parameters(getattr(cls, name)) == _parameters(getattr(Backend, name))


# ----------------------------------------------------------------------------- a stubbed graph


class Proxy:
    """A service proxy answered in process: the request and the response cross the wire format."""

    def __init__(self, name: str, request_cls, answer):
        self.resolved_name, self.request_cls, self.answer = name, request_cls, answer

    def __call__(self, **fields):
        return _wire(self.answer(_wire(self.request_cls(**fields))))


class SimNode:
    """The simulator node's state its handlers use, over one Simulation, run synchronously."""

    def __init__(self, task):
        self.sim = Simulation(task)
        self.servers: dict = {}
        self.jobs = self

    def run(self, fn, timeout_s: float = 600.0):
        return fn(self.sim)

    def now_s(self) -> float:
        return self.sim.time_s

    def put(self, job) -> None:  # a trajectory goal: executed at once (one arm at a time)
        job.finish(self.sim.execute_many([job.fn]))


class Client:
    """A SimpleActionClient whose goal the simulator node's action handler executes at once."""

    def __init__(self, node: SimNode, side: str):
        self.node, self.side, self.result, self.simple_state = node, side, None, None
        node.servers[side] = self

    def send_goal(self, goal) -> None:
        follow = sim_services.follow_base if self.side == "base" else sim_services.follow
        follow(self.node, self.side, _wire(goal))
        self.simple_state = ros_backend.SimpleGoalState.DONE

    def set_succeeded(self, result, _text: str = "") -> None:
        self.result = _wire(result)

    set_aborted = set_succeeded

    def get_result(self):
        return self.result

    def cancel_all_goals(self) -> None:
        pass


def _planner_proxies(task) -> dict:
    planner = task_planner_node.TaskPlannerNode.__new__(task_planner_node.TaskPlannerNode)
    planner.settings, planner.tasks = task_planner_node.Settings(), TaskCache()
    planner.response_cls = PlanTaskResponse
    nodes = {  # name: (request, response, the node's answer, its settings)
        "/task_planner/plan_base": (PlanBaseRequest, PlanBaseResponse, planner_calls.answer_plan_base,
                                    task_planner_node.Settings()),
        "/object_planner/plan_object_paths": (
            PlanObjectPathsRequest, PlanObjectPathsResponse, planner_calls.answer_object_paths,
            object_planner_node.Settings()),
        "/arm_planner/plan_arm_motion": (PlanArmMotionRequest, PlanArmMotionResponse,
                                         planner_calls.answer_arm_motion, arm_planner_node.Settings()),
    }  # fmt: skip
    proxies = {
        name: Proxy(name, req, service_handler(resp)(lambda r, f=fn, s=settings, c=resp: f(task, r, s, c)[0]))
        for name, (req, resp, fn, settings) in nodes.items()
    }
    handler = service_handler(PlanTaskResponse)(planner._plan_task)
    proxies["/task_planner/plan_task"] = Proxy("/task_planner/plan_task", PlanTaskRequest, handler)
    return proxies


def _sim_proxies(node: SimNode) -> dict:
    answers = {
        "command_gripper": (CommandGripperRequest, CommandGripperResponse, sim_services._command_gripper),
        "get_part_poses": (GetPartPosesRequest, GetPartPosesResponse, sim_services._get_part_poses),
        "run_until_settled": (
            RunUntilSettledRequest,
            RunUntilSettledResponse,
            sim_services._run_until_settled,
        ),
        "evaluate": (EvaluatePartsRequest, EvaluatePartsResponse, sim_services._evaluate),
    }
    proxies = {
        f"/simulator/{n}": Proxy(
            f"/simulator/{n}", req, service_handler(resp)(lambda r, f=fn, c=resp: f(node, r, c))
        )
        for n, (req, resp, fn) in answers.items()
    }
    proxies["/simulator/reset"] = lambda: (node.sim.reset(), TriggerResponse(success=True, message="reset"))[
        1
    ]
    return proxies


class Topic:
    def __init__(self):
        self.sent = queue.SimpleQueue()

    def publish(self, msg) -> None:
        self.sent.put(msg)


def _done_at_once(done, _node: str, _what: str, _timeout_s: float) -> None:
    assert done(), "the stubbed simulator has answered before the backend waits"


@pytest.fixture
def stubbed_graph(monkeypatch):
    """No master: calls go straight to the proxies, rospy's time and parameters are stubbed."""
    monkeypatch.setattr(ros_backend, "call_service", lambda proxy, _timeout, **request: proxy(**request))
    monkeypatch.setattr(ros_backend, "wait_until", _done_at_once)
    monkeypatch.setattr(rospy, "get_param", lambda _name, default=None: default)
    monkeypatch.setattr(rospy.Time, "now", lambda: rospy.Time(1, 0))


def _ros_backend(task) -> ros_backend.RosBackend:
    backend = ros_backend.RosBackend.__new__(ros_backend.RosBackend)  # no master to wait for
    backend.task, backend.task_dir = task, str(task.root.resolve())
    node = SimNode(task)
    backend.proxies = {**_planner_proxies(task), **_sim_proxies(node)}
    backend.controllers = {side: Client(node, side) for side in ("right", "left", "base")}
    backend.paths_pub = Topic()
    return backend


# ----------------------------------------------------------------------------- every method on both


def _stand_still(task) -> BaseRequest:
    """A base/torso trajectory that keeps the robot where it starts (1 s)."""
    x, y, yaw = planar(task.robot.base_pose)
    positions = np.tile([x, y, yaw, task.robot.torso_height], (2, 1))
    return BaseRequest((*BASE_JOINTS, TORSO_JOINT), np.array([0.5, 1.0]), positions)


def _use_every_method(backend) -> dict:
    """Call the 11 methods in the pipeline's order on the first step of three_blocks."""
    task = backend.task
    order = backend.plan_task("verified")
    steps = list(order.steps[:1])
    base = backend.plan_base(steps, 0, 5.0)
    objects = backend.plan_object_paths(task, steps, "RRTConnect", 0, 8.0)
    arms = backend.plan_arm_motion(task, steps, objects.paths, 0, 1.0, 1.0)
    backend.reset()
    drive = backend.execute_base(_stand_still(task))
    executed = backend.execute_motion(arms.motions[0])
    backend.settle()
    return {
        "order": order, "base": base, "objects": objects, "arms": arms, "drive": drive, "executed": executed,
        "poses": backend.part_poses(), "fastened": backend.fastened_to(steps[0].part),
        "final": backend.evaluate(0.01, np.radians(3.0)), "part": steps[0].part,
    }  # fmt: skip


@pytest.fixture(scope="module")
def three_blocks():
    return load_task(WORLDS / "three_blocks")


def test_every_method_does_the_same_on_both_backends(three_blocks, stubbed_graph):
    direct, ros = InProcessBackend(three_blocks), _ros_backend(three_blocks)
    assert isinstance(direct, Backend) and isinstance(ros, Backend)
    a, b = _use_every_method(direct), _use_every_method(ros)
    assert (
        [s.part for s in a["order"].steps]
        == [s.part for s in b["order"].steps]
        == ["block_a", "block_b", "block_c"]
    )
    for run in (a, b):
        assert run["base"].success and run["base"].moves == () and len(run["base"].stations) == 1
        assert run["objects"].success and run["arms"].success, (run["objects"].message, run["arms"].message)
        ok, _message, track = run["drive"]
        assert ok and track.ndim == 2 and track.shape[1] == 3
        np.testing.assert_allclose(
            track[-1], planar(three_blocks.robot.base_pose), atol=1e-3
        )  # it stood still
        assert run["executed"] == (True, "executed", ())
        assert run["fastened"] == ()
        assert {r["part"]: r["success"] for r in run["final"]}[run["part"]]  # block_a is at its goal
    assert a["arms"].motions[0].arms == b["arms"].motions[0].arms
    assert a["arms"].motions[0].grasp_names == b["arms"].motions[0].grasp_names
    assert set(a["poses"]) == set(b["poses"]) == {p.name for p in three_blocks.parts}
    for name, pose in a["poses"].items():  # the same simulation, through messages or not
        np.testing.assert_allclose(b["poses"][name][:3, 3], pose[:3, 3], atol=1e-3)
    assert not ros.paths_pub.sent.empty()  # the ROS backend shows the paths in rviz


def test_both_backends_give_the_task_planner_the_callers_budget(three_blocks, stubbed_graph):
    """``assemble --task-budget`` reaches the planner through either backend (0: its default)."""
    for backend in (InProcessBackend(three_blocks), _ros_backend(three_blocks)):
        spent = backend.plan_task("verified", 1e-9)
        assert not spent.success and spent.error_code == ErrorCode.TIMEOUT, spent.message
        assert "time budget" in spent.message
        assert backend.plan_task("verified", 0.0).success
