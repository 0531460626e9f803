"""Plans bounded by counted work, not wall time (model/work_clock.py): a slower machine gives the
same plan, and a wall-clock safety cap fails the call instead of choosing differently.

Slowness is simulated with a sleep in every validity check (or every counted unit); nothing here
asserts on how long anything took.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import fcl
import numpy as np
import pytest

from pr2_assembly.model import load_task, work_clock
from pr2_assembly.model.errors import ErrorCode
from pr2_assembly.model.frames import ARMS
from pr2_assembly.model.geometry import translation
from pr2_assembly.object_planning import se3_planning
from pr2_assembly.pipeline import InProcessBackend, Settings, assemble, report_io

WORLDS = Path(__file__).resolve().parents[2] / "worlds"
SLOW_S = 200e-6  # a validity check 200 us slower: a machine several times slower than this one


def _block_between():
    """``valid(rotation, position)`` of a 4 cm cube with a 30 x 60 x 60 cm block between the ends."""
    cube = fcl.CollisionObject(fcl.Box(0.04, 0.04, 0.04), fcl.Transform())
    block = fcl.CollisionObject(fcl.Box(0.3, 0.6, 0.6), fcl.Transform(np.eye(3), np.array([0.5, 0.0, 0.8])))
    request = fcl.CollisionRequest()

    def valid(rotation, position) -> bool:
        cube.setTransform(fcl.Transform(rotation, position))
        return not fcl.collide(cube, block, request, fcl.CollisionResult())

    return valid


def _slowed(valid):
    def slow(*args):
        time.sleep(SLOW_S)
        return valid(*args)

    return slow


def _transfer(valid, budget_s: float):
    bounds = (np.array([-0.2, -0.6, 0.2]), np.array([1.2, 0.6, 1.5]))
    fraction = se3_planning.resolution_fraction(*bounds, 0.01, 0.035)
    start, goal = translation(0.1, 0.0, 0.8), translation(0.9, 0.0, 0.8)
    options = {"time_budget_s": budget_s, "seed": 4, "fraction": fraction, "radius_m": 0.035}
    return se3_planning.plan_transfer(valid, start, goal, bounds, **options)


def test_a_slowed_se3_search_and_smoothing_give_the_same_path():
    valid = _block_between()
    fast, slow = _transfer(valid, 0.5), _transfer(_slowed(valid), 0.5)
    assert fast.solved and slow.solved
    assert fast.checks == slow.checks > 100  # the same work, whatever it cost
    assert len(fast.raw) == len(slow.raw) and len(fast.smoothed) == len(slow.smoothed)
    np.testing.assert_array_equal(np.array(fast.raw), np.array(slow.raw))
    np.testing.assert_array_equal(np.array(fast.smoothed), np.array(slow.smoothed))
    assert len(fast.smoothed) < len(fast.raw) or len(fast.raw) == 2  # the smoothing ran


def test_a_search_out_of_work_stops_on_the_same_check_however_slow():
    """A budget of 0.01 work seconds (200 checks) cannot go round the block: both stop at it
    (after the iteration that passed it: one extension checks a whole motion)."""
    valid = _block_between()
    fast, slow = _transfer(valid, 0.01), _transfer(_slowed(valid), 0.01)
    assert not fast.solved and not slow.solved
    budget_units = 0.01 * work_clock.UNITS_PER_S
    assert fast.checks == slow.checks and budget_units <= fast.checks < 3 * budget_units


def _arm_around_a_box():
    """(ctx, q_a, q_b, checker): the right arm from HOME to a low reach, a box on the straight
    joint line (as test_arm_planner's joint move)."""
    from pr2_assembly.arm_planning.arm_paths import ArmContext
    from pr2_assembly.model.shapes import box_mesh
    from pr2_assembly.robot.arm_collision import ArmCollisionChecker
    from pr2_assembly.robot.kinematics import ArmKinematics
    from pr2_assembly.robot.robot_model import home

    kin = {side: ArmKinematics(side) for side in ARMS}
    torso = translation(-0.05, 0.0, 0.990675)
    q_a, target = home("right"), np.eye(4)
    target[:3, :3] = np.array([[0, 0, -1], [0, 1, 0], [1, 0, 0]], dtype=float).T
    target[:3, 3] = (0.6, -0.3, -0.2)
    q_b = kin["right"].ik(target, q_a).q
    wrist = (torso @ kin["right"].link_poses(0.5 * (q_a + q_b))["r_wrist_roll_link"])[:3, 3]
    box = ("box", box_mesh((0.1, 0.1, 0.1)), translation(*wrist))
    checker = ArmCollisionChecker([box], [], torso, np.eye(4))
    checker.set_static_arm("left", home("left"))
    return (lambda check: ArmContext(kin, check, 0.25, seed=3, time_budget_s=4.0)), q_a, q_b, checker


class _SlowChecker:
    """An ArmCollisionChecker whose every check sleeps first."""

    def __init__(self, inner):
        self._inner = inner

    def check(self, *args, **kwargs) -> str:
        time.sleep(SLOW_S)
        return self._inner.check(*args, **kwargs)

    def __getattr__(self, name):
        return getattr(self._inner, name)


def test_a_slowed_joint_space_search_gives_the_same_path():
    from pr2_assembly.arm_planning import joint_moves

    context, q_a, q_b, checker = _arm_around_a_box()
    assert checker.check({"right": (0.5 * (q_a + q_b), 0.0)})  # the straight line is blocked
    paths = []
    for check in (checker, _SlowChecker(checker)):
        before = work_clock.units()
        path, reason = joint_moves.joint_move(context(check), {"right": q_a}, {"right": q_b}, {"right": 0.0})
        assert path is not None, reason
        paths.append((path, work_clock.units() - before))
    (fast, fast_units), (slow, slow_units) = paths
    assert fast_units == slow_units and fast.shape == slow.shape
    np.testing.assert_array_equal(fast, slow)


def _close(a, b, path: str = "plan") -> None:
    """Assert two plan.json documents equal, floats within 1e-6."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and sorted(a) == sorted(b), path
        for key in a:
            _close(a[key], b[key], f"{path}.{key}")
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), path
        for k, (x, y) in enumerate(zip(a, b)):
            _close(x, y, f"{path}[{k}]")
    elif isinstance(a, float) and not math.isnan(a):
        assert b == pytest.approx(a, abs=1e-6), path
    else:
        assert a == b or (a != a and b != b), path


def _plan(task):
    settings = Settings(seed=0, stop_after="arm", simulate=False)
    report = assemble(task, settings, InProcessBackend(task))
    assert report.success, report.message
    return report_io.plan_dict(report)


def test_three_blocks_plans_the_same_with_every_counted_unit_slowed(monkeypatch):
    """The whole library pipeline (task, base, object and arm planning): every collision query,
    validity check and IK call (each ticks the work clock) 50 us slower gives the same plan."""
    task = load_task(WORLDS / "three_blocks")
    fast = _plan(task)
    tick = work_clock.tick

    def slow_tick(units: int = 1) -> None:
        time.sleep(50e-6)
        tick(units)

    monkeypatch.setattr(work_clock, "tick", slow_tick)
    slow = _plan(task)
    assert len(fast["order"]) == 3 and fast["order"] == slow["order"]
    assert len(fast["paths"]) == 3 and len(fast["motions"]) == 3
    _close(fast, slow)


def test_a_passed_wall_cap_fails_the_run_with_its_message_and_no_other_seed(monkeypatch):
    """Object planning whose wall cap passes at once (the task planner's does not): the run fails
    (TIMEOUT, the cap's one-line message) after its first attempt; no other seed is tried."""
    task, cap_for = load_task(WORLDS / "three_blocks"), work_clock.cap_for

    def capped_call(budget_s: float, what: str):  # only object planning's cap passes at once
        return work_clock.wall_cap(0.0 if what == "object planning" else cap_for(budget_s), what)

    monkeypatch.setattr(work_clock, "capped_call", capped_call)
    settings = Settings(seed=0, stop_after="arm", simulate=False, attempts=3)
    report = assemble(task, settings, InProcessBackend(task))
    assert not report.success and report.error_code == ErrorCode.TIMEOUT
    assert report.message.startswith(
        f"{work_clock.WALL_CAP_NOTE}: object planning ran past 0.0 s of wall time"
    )
    assert "\n" not in report.message and report.object_plan is None and report.retries == 0
    assert len(report.attempts) == 1


def test_a_wall_cap_inside_an_ompl_search_raises_after_it(monkeypatch):
    valid = _block_between()
    with work_clock.wall_cap(0.0, "object planning"), pytest.raises(work_clock.WallCapError) as caught:
        _transfer(_slowed(valid), 10.0)
    assert caught.value.code == ErrorCode.TIMEOUT
    assert str(caught.value).startswith("wall-clock safety cap: object planning ran past 0.0 s of wall time")


def test_work_seconds_follow_the_units_counted():
    before = work_clock.units()
    work_clock.tick(int(work_clock.UNITS_PER_S // 2))
    assert work_clock.spent_s(before) == pytest.approx(0.5)
    assert work_clock.units_for(8.0) == 216_000 and work_clock.units_for(113 / work_clock.UNITS_PER_S) == 113
    end = work_clock.deadline(1.0)
    assert end - work_clock.units() == 27_000 and not work_clock.passed(end)
    work_clock.tick(27_000)
    assert work_clock.passed(end) and work_clock.left_s(end) == 0.0
    assert work_clock.cap_for(1.0) == work_clock.WALL_CAP_MIN_S
    assert work_clock.cap_for(100.0) == work_clock.WALL_CAP_FACTOR * 100.0


def test_a_nodes_wall_cap_failure_ends_the_run_as_in_process():
    """Over ROS the cap arrives as a failure response; the backend raises it again (no retry)."""
    from types import SimpleNamespace

    from pr2_assembly.ros import planner_calls

    capped = SimpleNamespace(
        success=False, message=f"{work_clock.WALL_CAP_NOTE}: object planning ran past 80 s"
    )
    with pytest.raises(work_clock.WallCapError, match="object planning ran past 80 s"):
        planner_calls.raise_wall_cap(capped)
    planner_calls.raise_wall_cap(
        SimpleNamespace(success=False, message="leg: no path")
    )  # other failures pass


def _checks_from(start_units: int, budget_s: float):
    """(checks, solved) of the boxed search with a budget of ``budget_s``, begun at a count of
    ``start_units`` (as a later request to a long-lived node would)."""
    work_clock._clock.units = start_units
    result = _transfer(_block_between(), budget_s)
    return result.checks, result.solved


@pytest.mark.parametrize("budget_units", [113, 270])
def test_a_search_stops_on_the_same_check_whatever_count_it_began_at(budget_units):
    """The budget is counted from the call's start: the count reached before never moves the stop
    (an absolute float deadline did: 113 units gave 113 checks from 0, 351 from 1197)."""
    budget_s = budget_units / work_clock.UNITS_PER_S
    before = work_clock.units()
    try:
        runs = {start: _checks_from(start, budget_s) for start in (0, 337, 1197, 10**7 + 3)}
    finally:
        work_clock._clock.units = before
    assert len(set(runs.values())) == 1, runs
    assert budget_units <= runs[0][0] < 3 * budget_units


def test_two_searches_at_once_count_only_their_own_checks():
    """Two threads (as a node serving two calls) each stop on the check they stop on alone, and
    a cap set on one thread never fires on another."""
    import threading

    alone = _transfer(_block_between(), 0.01).checks
    found = {}

    def search(name: str) -> None:
        found[name] = _transfer(_slowed(_block_between()), 0.01).checks

    threads = [threading.Thread(target=search, args=(name,)) for name in "AB"]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert found == {"A": alone, "B": alone}

    stop = threading.Event()

    def tick_meanwhile() -> None:  # another call's work that is no OMPL search (a task planner)
        while not stop.is_set():
            work_clock.tick(40)
            time.sleep(1e-4)

    ticker = threading.Thread(target=tick_meanwhile)
    ticker.start()
    try:
        meanwhile = _transfer(_slowed(_block_between()), 0.01).checks
    finally:
        stop.set()
        ticker.join()
    assert meanwhile == alone

    capped = threading.Event()

    def capped_call() -> None:
        with work_clock.wall_cap(0.0, "the other call"):
            capped.set()
            time.sleep(0.01)

    other = threading.Thread(target=capped_call)
    other.start()
    capped.wait()
    assert not work_clock.expired()
    work_clock.check_wall()  # the other thread's cap is not this one's
    other.join()


def test_task_planning_counts_in_the_runs_time_limit():
    """--time-limit caps task planning too (its work budget stays uncut): a limit that passes at
    once ends the run in task planning with the run's cap, not after it."""
    task = load_task(WORLDS / "three_blocks")
    settings = Settings(seed=0, stop_after="arm", simulate=False, attempts=3, time_limit_s=1e-9)
    report = assemble(task, settings, InProcessBackend(task))
    assert not report.success and report.error_code == ErrorCode.TIMEOUT
    assert report.message.startswith(f"{work_clock.WALL_CAP_NOTE}: the run (--time-limit) ran past")
    assert report.task_plan is None and report.attempts == []


def test_a_node_is_waited_for_no_longer_than_the_clients_wall_cap(monkeypatch):
    """Over ROS the run's caps are set in the client: the wait for a node's answer ends with
    them, and a cap that passed raises after the answer (as in-process, at the next check)."""
    from pr2_assembly.ros import ros_backend

    waits = []

    def call_service(_proxy, timeout_s, **_request):
        waits.append(timeout_s)
        return "response"

    monkeypatch.setattr(ros_backend, "call_service", call_service)
    assert ros_backend.planner_call(None, 140.0) == "response" and waits == [140.0]
    with work_clock.wall_cap(30.0, "the run (--time-limit)"):
        assert ros_backend.planner_call(None, 140.0) == "response"
    assert 0.0 < waits[-1] <= 30.0
    with work_clock.wall_cap(0.0, "the run (--time-limit)"), pytest.raises(work_clock.WallCapError):
        ros_backend.planner_call(None, 140.0)
    assert waits[-1] == 0.0


def test_prm_is_refused_with_the_reason():
    """PRM grows its roadmap on a second thread: the same seed would plan differently."""
    from pr2_assembly.model.errors import RequestError

    with pytest.raises(
        RequestError, match=r"^planner 'PRM' is not supported: it grows its roadmap on a thread"
    ):
        se3_planning.check_planner("PRM")
    assert se3_planning.check_planner("RRTConnect") == "RRTConnect"
