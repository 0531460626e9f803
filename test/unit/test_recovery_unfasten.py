"""Taking a fastened part off again (issue 26): the simulator undoes its fixed joints when the
plan's ``unfasten`` segment runs (in process and through the simulator node's handler), the
part then falls free, and released seated it is fastened anew; the replan's motions get the
segment after the grasp of every move whose part is fastened when it starts, also when a
move before it fastened it again."""

from __future__ import annotations

import io
from types import SimpleNamespace

import numpy as np
import pytest
from test_fasteners import _built, shelf_world  # noqa: F401 (fixture)

from pr2_assembly.arm_planning.arm_types import ArmPlan, MotionSegment, StepMotion
from pr2_assembly.model import load_task
from pr2_assembly.model.errors import ErrorCode
from pr2_assembly.model.plan_types import Step
from pr2_assembly.pipeline import InProcessBackend, unfasten
from pr2_assembly.ros import ros_backend, sim_services
from pr2_assembly.simulation.sim_fasten import fasten_if_seated

KINDS = ("move", "approach", "grasp", "carry", "release", "retreat")


@pytest.fixture
def screwed_shelf(shelf_world):  # noqa: F811
    """The shelf world built, the shelf screwed to both side panels (the simulator's joints)."""
    data, save = shelf_world
    data["connections"] = [{"parts": [p, "block_c"], "type": "screw"} for p in ("block_a", "block_b")]
    _built(data)
    backend = InProcessBackend(load_task(save()))
    backend.reset()
    assert fasten_if_seated(backend.sim, "block_c") == ("block_a", "block_b")
    return backend


def _drop_after_1s(sim) -> float:
    """How far the shelf (held by nothing but its fasteners) sank in 1 s (m)."""
    start = sim.part_poses()["block_c"][2, 3]
    sim.step(1000)
    return start - sim.part_poses()["block_c"][2, 3]


def _motion(part: str, kinds=KINDS, arms=("right",)) -> StepMotion:
    segments = tuple(MotionSegment(kind=k, arms=arms, trajectory=None) for k in kinds)
    return StepMotion(part=part, arms=arms, grasp_names=("g0",), segments=segments, waypoint_count=0)


def test_unfasten_frees_the_shelf_and_it_is_fastened_again_when_seated(screwed_shelf):
    sim = screwed_shelf.sim
    assert sim.unfasten("block_c") == ("block_a", "block_b")
    assert not sim.fixed_joints and not sim.fixed_pairs
    assert sim.fastened["block_c"] == sim.fastened["block_a"] == sim.fastened["block_b"] == ()
    assert screwed_shelf.fastened_to("block_a") == ()
    assert sim.unfasten("block_c") == ()  # nothing left to undo
    assert fasten_if_seated(sim, "block_c") == ("block_a", "block_b")  # still seated: fixed anew
    assert len(sim.fixed_joints) == 2 and _drop_after_1s(sim) < 0.003


def test_the_unfasten_segment_runs_in_the_in_process_simulator(screwed_shelf):
    ok, message, slipped = screwed_shelf.execute_motion(_motion("block_c", ("unfasten",)))
    assert ok and message == "executed" and slipped == ()
    assert screwed_shelf.fastened_to("block_c") == ()
    assert _drop_after_1s(screwed_shelf.sim) > 0.05  # on nothing once the screws are out


def test_unfastening_a_panel_keeps_the_shelf_on_the_other_panel(screwed_shelf):
    sim = screwed_shelf.sim
    assert sim.unfasten("block_a") == ("block_c",)
    assert sim.fastened["block_c"] == ("block_b",) and sim.fixed_pairs == {frozenset(("block_b", "block_c"))}


def _step(part: str, stage: str = "build", target=None) -> Step:
    target = np.eye(4) if target is None else target
    return Step(part, stage, np.eye(4), target, np.array([0.0, 0, 1]), np.array([0.0, 0, -1]))


def _kinds(arms) -> list:
    return [[s.kind for s in m.segments] for m in arms.motions]


UNFASTENING = ["move", "approach", "grasp", "unfasten", "carry", "release", "retreat"]


def test_the_segment_follows_the_grasp_of_each_move_of_a_fastened_part():
    """The seat and the frame are fastened together now; the seat's move undoes both sides of
    the joint, so the frame's move has nothing left to undo."""
    steps = [_step("backrest", "prepare"), _step("seat", "prepare"), _step("frame", "prepare")]
    motions = tuple(_motion(s.part) for s in steps)
    arms = ArmPlan(True, "ok", ErrorCode.SUCCESS, motions=motions)
    joints = {"seat": ("frame",), "frame": ("seat",)}
    task = SimpleNamespace(parts=(), contacts=SimpleNamespace(connections=(), fasten="none"))  # none listed
    moves = unfasten.fastened_moves(steps, lambda part: joints.get(part, ()), task, {})
    assert moves == [(), ("frame",), ()]
    assert _kinds(unfasten.with_unfasten(arms, moves)) == [list(KINDS), UNFASTENING, list(KINDS)]
    assert unfasten.undone_parts(steps, moves) == {"seat": ("frame",)}
    assert unfasten.describe(unfasten.undone_parts(steps, moves)) == "seat from frame"


def _away(pose, dx: float = 0.3) -> np.ndarray:
    moved = np.array(pose, dtype=float)
    moved[0, 3] += dx
    return moved


def test_a_part_fastened_again_is_unfastened_again_on_its_next_move(screwed_shelf):
    """The shelf screwed to both panels is parked (undone), put back (screwed again, as the
    simulator does), parked again: undone again; then a panel, screwed again by the put-back
    and left alone since, is undone from the shelf's second set-down only."""
    backend = screwed_shelf
    task, poses = backend.task, backend.part_poses()
    shelf, panel = task.part("block_c"), task.part("block_a")
    steps = [
        _step("block_c", "prepare", _away(shelf.goal)),
        _step("block_c", "build", shelf.goal),
        _step("block_c", "prepare", _away(shelf.goal, 0.4)),
        _step("block_c", "build", shelf.goal),
        _step("block_a", "prepare", _away(panel.goal, -0.3)),
    ]
    moves = unfasten.fastened_moves(steps, backend.fastened_to, task, poses)
    pair = ("block_a", "block_b")
    assert moves == [pair, (), pair, (), ("block_c",)]
    arms = ArmPlan(True, "ok", ErrorCode.SUCCESS, motions=tuple(_motion(s.part) for s in steps))
    kinds = _kinds(unfasten.with_unfasten(arms, moves))
    assert [k == UNFASTENING for k in kinds] == [True, False, True, False, True]
    # the simulator agrees: undone, then released seated at its goal, it is fastened to both again
    assert backend.sim.unfasten("block_c") == pair and fasten_if_seated(backend.sim, "block_c") == pair


def test_a_part_set_down_off_its_goal_is_not_fastened_again(screwed_shelf):
    backend = screwed_shelf
    task, shelf = backend.task, backend.task.part("block_c")
    off = _away(shelf.goal, 0.02)
    steps = [_step("block_c", "prepare", _away(shelf.goal)), _step("block_c", "build", off)]
    steps.append(_step("block_c", "prepare", _away(shelf.goal)))
    moves = unfasten.fastened_moves(steps, backend.fastened_to, task, backend.part_poses())
    assert moves == [("block_a", "block_b"), (), ()]  # 2 cm off: over the seat tolerance


def test_a_part_left_seated_by_a_prepare_step_is_fastened_as_the_simulator_does(screwed_shelf):
    """The simulator fastens wherever a hand opens on a seated part, whatever the step's stage:
    a shelf put back at its goal by a prepare step is undone again on its next move."""
    backend = screwed_shelf
    task, shelf = backend.task, backend.task.part("block_c")
    steps = [_step("block_c", "prepare", _away(shelf.goal)), _step("block_c", "prepare", shelf.goal)]
    steps.append(_step("block_c", "prepare", _away(shelf.goal)))
    moves = unfasten.fastened_moves(steps, backend.fastened_to, task, backend.part_poses())
    assert moves == [("block_a", "block_b"), (), ("block_a", "block_b")]


class SimNode:  # the simulator node's state its handlers use, run synchronously
    def __init__(self, sim):
        self.sim = sim

    def run(self, fn, timeout_s: float = 600.0):
        return fn(self.sim)


def _wire(msg):
    buffer = io.BytesIO()
    msg.serialize(buffer)
    return type(msg)().deserialize(buffer.getvalue())


def test_the_ros_backend_sends_the_segment_to_the_simulator_nodes_handler(screwed_shelf, monkeypatch):
    from pr2_assembly.srv import UnfastenPartRequest, UnfastenPartResponse

    node, asked = SimNode(screwed_shelf.sim), []

    def proxy(**fields):
        asked.append(fields["part"])
        return _wire(
            sim_services._unfasten_part(node, _wire(UnfastenPartRequest(**fields)), UnfastenPartResponse)
        )

    backend = ros_backend.RosBackend.__new__(ros_backend.RosBackend)
    backend.proxies = {f"{ros_backend.SIMULATOR}/unfasten_part": proxy}
    monkeypatch.setattr(ros_backend, "call_service", lambda p, _timeout, **request: p(**request))
    ok, _message, _slipped = backend.execute_motion(_motion("block_c", ("unfasten",)))
    assert ok and asked == ["block_c"] and node.sim.fastened["block_c"] == ()
    assert not node.sim.fixed_pairs


def test_the_ros_backend_stops_the_motion_when_the_node_cannot_unfasten(screwed_shelf, monkeypatch):
    """An unknown part: the node answers success false and the carry is not sent (carried on,
    a part still fixed would drag what it is fastened to)."""
    from pr2_assembly.srv import UnfastenPartRequest, UnfastenPartResponse

    from pr2_assembly.ros.responses import service_handler

    node = SimNode(screwed_shelf.sim)
    handler = service_handler(UnfastenPartResponse)(  # as the node registers it
        lambda request: sim_services._unfasten_part(node, request, UnfastenPartResponse)
    )

    def proxy(**fields):
        fields["part"] = "no_such_part"
        return _wire(handler(_wire(UnfastenPartRequest(**fields))))

    backend = ros_backend.RosBackend.__new__(ros_backend.RosBackend)
    backend.proxies = {f"{ros_backend.SIMULATOR}/unfasten_part": proxy}
    monkeypatch.setattr(ros_backend, "call_service", lambda p, _timeout, **request: p(**request))
    ok, message, slipped = backend.execute_motion(_motion("block_c", ("unfasten", "carry")))
    assert not ok and message.startswith("unfasten: ") and "no_such_part" in message and slipped == ()
    assert node.sim.fastened["block_c"]  # still fastened: nothing was undone
