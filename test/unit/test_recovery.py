"""Monitoring, fault injection and recovery (issue 26): typed events, replanning from the
simulated state, the bounds, and what report.json / plan.json keep."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import WORLDS
from monitor_fakes import FakeMotion, FakeSegment, FakeStep

from pr2_assembly.cli import assemble as cli
from pr2_assembly.model.errors import RequestError
from pr2_assembly.pipeline.monitor import Monitor
from pr2_assembly.pipeline.replanning import remaining_steps
from pr2_assembly.simulation import Fault, parse_faults


@pytest.mark.parametrize(
    ("text", "faults"),
    [
        ("slip@2", (Fault("slip", 2),)),
        ("drop@1, push@3:1", (Fault("drop", 1), Fault("push", 3, 1.0))),
        ("offset@2:12.5", (Fault("offset", 2, 12.5),)),
        ("", ()),
    ],
)
def test_fault_specs_parse(text, faults):
    assert parse_faults(text) == faults


@pytest.mark.parametrize("text", ["slip", "slip@0", "offset@2", "push@2:2", "melt@1", "slip@2:3"])
def test_a_bad_fault_spec_is_one_line_naming_it(text):
    with pytest.raises(RequestError, match="--inject: ") as caught:
        parse_faults(text)
    assert "\n" not in str(caught.value)


# ----------------------------------------------------------------------------- the monitor
def _at(x: float, tilt: float = 0.0) -> np.ndarray:
    pose = np.eye(4)
    pose[0, 3] = x
    c, s = np.cos(tilt), np.sin(tilt)
    pose[1:3, 1:3] = [[c, -s], [s, c]]
    return pose


MOTION = FakeMotion(
    tuple(FakeSegment(k) for k in ("move", "approach", "grasp", "carry", "release", "retreat"))
)
TOLERANCES = (0.01, np.radians(3.0))


def _check(index, carried_x, other_x=0.5, slipped=(), tilt=0.0, other_tilt=0.0):
    monitor = Monitor({"a": _at(0.0), "b": _at(0.5)}, TOLERANCES)
    poses = {"a": _at(carried_x, tilt), "b": _at(other_x, other_tilt)}
    return [
        (e.kind, e.part, e.error_mm)
        for e in monitor.check(2, FakeStep("a", _at(1.0)), MOTION, index, poses, slipped)
    ]


@pytest.mark.parametrize(
    ("case", "expected"),
    [
        (dict(index=3, carried_x=1.0), []),  # carried to its target, nothing else moved
        (dict(index=3, carried_x=0.7, slipped=("a",)), [("slipped", "a", 300.0)]),
        (dict(index=3, carried_x=1.0004, slipped=("a",)), []),  # broke as it met its target
        (dict(index=2, carried_x=1.0004, slipped=("a",)), [("slipped", "a", 0.4)]),  # not yet
        (dict(index=3, carried_x=0.7), [("dropped", "a", 300.0)]),
        (dict(index=1, carried_x=0.3), []),  # mid-step: the carried part is not judged yet
        (dict(index=4, carried_x=1.02), [("misplaced", "a", 20.0)]),
        (dict(index=5, carried_x=1.0, tilt=1.2), [("toppled", "a", 0.0)]),
        (dict(index=0, carried_x=0.0, other_x=0.53), [("knocked", "b", 30.0)]),
        (dict(index=0, carried_x=0.0, other_tilt=1.5), [("toppled", "b", 0.0)]),
    ],
)
def test_the_monitor_types_each_deviation_with_its_error(case, expected):
    assert _check(**case) == expected


def test_a_placed_part_is_then_expected_at_its_target():
    monitor = Monitor({"a": _at(0.0), "b": _at(0.5)}, TOLERANCES)
    monitor.placed(FakeStep("b", _at(0.8)))
    events = monitor.check(3, FakeStep("a", _at(1.0)), MOTION, 0, {"a": _at(0.0), "b": _at(0.5)})
    assert [(e.kind, e.part, e.error_mm) for e in events] == [("knocked", "b", 300.0)]


def test_remaining_steps_drop_parts_at_their_goal_unless_taken_off_again():
    steps = [
        FakeStep("a", _at(1.0), "prepare"),
        FakeStep("b", _at(0.5)),
        FakeStep("a", _at(0.0)),
        FakeStep("c", _at(2.0)),
    ]
    poses = {"a": _at(0.0), "b": _at(0.5), "c": _at(1.0)}
    kept = remaining_steps(steps, poses, TOLERANCES)
    assert [(s.part, s.stage) for s in kept] == [("a", "prepare"), ("a", "build"), ("c", "build")]


# ----------------------------------------------------------------------------- whole runs
def _run(tmp_path, *extra) -> tuple[int, dict, dict]:
    out = tmp_path / "out"
    code = cli.main(["--task", str(WORLDS / "three_blocks"), "--out", str(out), "--no-images", *extra])
    return code, json.loads((out / "report.json").read_text()), json.loads((out / "plan.json").read_text())


def test_a_slip_is_detected_replanned_from_where_the_block_fell_and_recovered(tmp_path):
    code, report, plan = _run(tmp_path, "--inject", "slip@2", "--attempts", "1")
    assert code == 0 and report["success"], report["message"]
    assert [f["fault"] for f in report["faults"] if f["applied"]] == ["slip@2"]
    (event,) = report["events"]
    assert (event["event"], event["part"], event["step"], event["segment"]) == (
        "slipped",
        "block_b",
        2,
        "carry",
    )
    assert event["error_mm"] > 50.0  # it fell out of the hand, far from its target
    (recovery,) = report["recoveries"]
    assert recovery["outcome"] == "recovered" and recovery["replanned_s"] > 0.0
    assert recovery["steps"][0] == "block_b"  # re-grasped where it lies, then the rest
    executed = [(s["part"], s["executed"]) for s in report["steps"]]
    assert executed == [("block_a", True), ("block_b", False), ("block_b", True), ("block_c", True)]
    assert all(p["position_error_m"] < 0.01 for p in report["final"])
    (replan,) = plan["recoveries"]  # plan.json keeps the replan; it starts where block_b lay
    start = np.array(replan["order"][0]["start"])
    assert np.linalg.norm(start[:3] - np.array(plan["order"][1]["target"])[:3]) > 0.05


def test_with_no_recoveries_left_a_misplaced_part_ends_the_run_saying_so(tmp_path):
    code, report, _plan = _run(
        tmp_path, "--inject", "offset@2:25", "--max-recoveries", "0", "--attempts", "1"
    )
    assert code == 1 and not report["success"]
    (event,) = report["events"]
    assert event["event"] == "misplaced" and event["part"] == "block_b" and 15.0 < event["error_mm"] < 40.0
    (recovery,) = report["recoveries"]
    assert recovery["outcome"].startswith("not recovered: the run's 0 recoveries are spent")
    assert "recoveries are spent" in report["message"]
    assert [s["part"] for s in report["steps"]] == ["block_a", "block_b"]  # what ran stays reported


def test_a_task_without_a_parking_lot_parks_where_its_parts_lay_during_a_recovery():
    from pr2_assembly.model import load_task
    from pr2_assembly.pipeline.parking import with_parking

    task = load_task(WORLDS / "three_blocks")
    assert task.parking_lot is None
    lot = with_parking(task).parking_lot
    starts = np.array([p.initial[:3, 3] for p in task.parts])
    assert np.all(starts[:, :2] > np.array(lot.lower)) and np.all(starts[:, :2] < np.array(lot.upper))
    assert lot.z == pytest.approx(min(p.mesh.bounds[0][2] + p.initial[2, 3] for p in task.parts), abs=1e-6)


@pytest.mark.parametrize("kind", ["slip", "drop", "push", "offset"])
def test_bench_faults_fall_on_a_step_of_the_world_the_same_for_a_seed(kind):
    from pr2_assembly.bench.bench_recover import fault_spec

    specs = [fault_spec(kind, 4, seed) for seed in range(20)]
    assert specs == [fault_spec(kind, 4, seed) for seed in range(20)]
    steps = [parse_faults(s)[0].step for s in specs]
    assert min(steps) >= (2 if kind == "push" else 1) and max(steps) <= 4


def test_the_orchestrator_recovers_through_the_planner_services_messages():
    """Object and arm planning of the replan go through the services' messages (the current
    part poses as a station view, the arms' joints as ``start_q``), as RosBackend sends them."""
    from test_ros_loopback import LoopbackBackend

    from pr2_assembly.model import load_task
    from pr2_assembly.pipeline import InProcessBackend, Settings, assemble

    task = load_task(WORLDS / "three_blocks")
    settings = Settings(attempts=1, faults=parse_faults("slip@2"))
    sent = assemble(task, settings, LoopbackBackend(task), progress=lambda _m: None)
    direct = assemble(task, settings, InProcessBackend(task), progress=lambda _m: None)
    assert sent.success and [r["outcome"] for r in sent.recoveries] == ["recovered"], sent.message
    (a,), (b,) = sent.recovery_plans, direct.recovery_plans
    assert [s.part for s in a["steps"]] == [s.part for s in b["steps"]] == ["block_b", "block_c"]
    for m, n in zip(a["arm_plan"].motions, b["arm_plan"].motions):
        assert (m.arms, m.grasp_names) == (n.arms, n.grasp_names)
        first = next(s for s in m.segments if s.trajectory is not None)
        other = next(s for s in n.segments if s.trajectory is not None)
        np.testing.assert_allclose(first.trajectory.positions, other.trajectory.positions, atol=1e-6)


def test_the_order_is_replanned_with_parts_within_tolerance_done_at_their_goal():
    from pr2_assembly.model import load_task
    from pr2_assembly.pipeline import stations
    from pr2_assembly.pipeline.replanning import _done_at_goal

    task = load_task(WORLDS / "three_blocks")
    a, b, c = (p.name for p in task.parts)
    poses = {p.name: p.initial for p in task.parts}
    poses[a] = task.part(a).goal.copy()
    poses[a][0, 3] += 0.005  # seated 5 mm off: done
    poses[b] = task.part(b).goal.copy()
    poses[b][0, 3] += 0.02  # 20 mm off: to redo from where it lies
    planned = _done_at_goal(stations.station_task(task, task.robot, poses), TOLERANCES)
    np.testing.assert_array_equal(planned[a], task.part(a).goal)
    np.testing.assert_array_equal(planned[b], poses[b])
    np.testing.assert_array_equal(planned[c], task.part(c).initial)


def test_two_faults_of_one_step_get_their_own_simulator_seeds():
    from pr2_assembly.simulation.faults import FaultInjector

    injector = FaultInjector(parse_faults("push@3:1,push@3:2,slip@4"), seed=7)
    seeds = [injector.fault_seed(i) for i in range(3)]
    assert seeds[0] == 7 + 3  # a step's first fault keeps the seed it always had
    assert seeds[2] == 7 + 4
    assert len(set(seeds)) == 3
    # ... and so the two pushes of step 3 go in different directions
    rngs = [np.random.default_rng([s, 2]) for s in seeds[:2]]
    angles = [float(r.uniform(0.0, 2.0 * np.pi)) for r in rngs]
    assert abs(angles[0] - angles[1]) > 1e-3
