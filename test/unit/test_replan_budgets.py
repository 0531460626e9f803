"""A replan's planning calls are held to the run's time limit inside each call, not only between
them: every object, arm and task planning call of a replan runs under a wall cap of the run's
time left (``replan_motions.limited``), and once the limit is spent the run ends with the cap's
TIMEOUT (WallCapError: no call, no other choice, no other seed). The limit is wall time, so it
cuts no work budget and decides no retry: the same seed plans the same on a slower machine."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from pr2_assembly.arm_planning import CALL_BUDGET_S, ArmPlan
from pr2_assembly.model import work_clock
from pr2_assembly.model.errors import ErrorCode
from pr2_assembly.model.plan_types import ObjectPlan
from pr2_assembly.pipeline import replan_motions, replanning

LIMIT_S = 900.0


def _run(spent_s: float, object_s: float = 0.0, arm_s: float = 0.0, timeouts: int = 0):
    """A run double whose planning so far took ``spent_s`` of its 900 s, each object call
    ``object_s`` and each arm call ``arm_s`` more (the pipeline's ``timed`` adds them up);
    the first ``timeouts`` arm calls run out of their budget. ``asked``: (stage, budget)."""
    report = SimpleNamespace(timings_s={"sim": spent_s})
    asked = []

    def timed(stage, call):
        report.timings_s[stage] = report.timings_s.get(stage, 0.0) + {"object": object_s, "arm": arm_s}[stage]
        return call()

    def plan_object_paths(_task, _steps, _planner, _seed, budget_s, **_options):
        asked.append(("object", round(budget_s, 6)))
        return ObjectPlan(True, "ok", ErrorCode.SUCCESS, ())

    def plan_arm_motion(*_args, call_budget_s=0.0, **_options):
        asked.append(("arm", round(call_budget_s, 6)))
        if sum(stage == "arm" for stage, _ in asked) <= timeouts:
            return ArmPlan(False, "part seat: out of time", ErrorCode.TIMEOUT, (), "seat")
        return ArmPlan(True, "ok", ErrorCode.SUCCESS, ())

    backend = SimpleNamespace(plan_object_paths=plan_object_paths, plan_arm_motion=plan_arm_motion)
    settings = SimpleNamespace(
        object_time_budget_s=8.0, planner="RRTConnect", velocity_scaling=1.0, acceleration_scaling=1.0,
        turn_threads=False, run_time_limit_s=LIMIT_S, time_limit_s=None, task_time_budget_s=10.0,
        method="verified",
    )  # fmt: skip
    run = SimpleNamespace(backend=backend, settings=settings, arm_q={}, progress=lambda _m: None,
                          timed=timed, report=report)  # fmt: skip
    return run, asked


def _plan(run):
    return replan_motions.plan_motions(run, None, [], 0, {"seat": np.eye(4)})


@pytest.mark.parametrize(
    ("spent_s", "object_s", "expected"),
    [
        (0.0, 0.0, [("object", 8.0), ("arm", 0.0)]),  # time enough: the usual budgets (0: the planner's own)
        (895.0, 0.0, [("object", 8.0), ("arm", 0.0)]),  # 5 s left: the same budgets, capped by wall
        (850.0, 30.0, [("object", 8.0), ("arm", 0.0)]),  # the object call took 30 s of the 50 left
    ],
)
def test_each_call_of_a_replan_keeps_its_budget_under_the_runs_time_left(
    spent_s, object_s, expected, monkeypatch
):
    caps = []
    monkeypatch.setattr(replan_motions.work_clock, "wall_cap", _recording(caps))
    run, asked = _run(spent_s, object_s)
    _paths, arms, why = _plan(run)
    assert asked == expected and why == "" and arms.success
    assert caps == [LIMIT_S - spent_s, LIMIT_S - spent_s - object_s]  # each call's wall cap: the time left


def _recording(caps: list):
    """A ``work_clock.wall_cap`` stand-in that records each cap's seconds."""
    import contextlib

    def wall_cap(seconds: float, _what: str):
        caps.append(seconds)
        return contextlib.nullcontext()

    return wall_cap


@pytest.mark.parametrize(
    ("spent_s", "object_s", "calls"), [(900.0, 0.0, []), (899.0, 1.5, [("object", 8.0)])]
)
def test_no_call_is_made_once_the_runs_time_limit_is_spent(spent_s, object_s, calls):
    run, asked = _run(spent_s, object_s)
    with pytest.raises(work_clock.WallCapError) as caught:
        _plan(run)
    assert asked == calls and caught.value.code == ErrorCode.TIMEOUT
    assert str(caught.value) == f"{work_clock.WALL_CAP_NOTE}: the run's time limit of 900.0 s is spent"
    assert work_clock.is_wall_cap(str(caught.value))  # the run ends: no retry with another seed


def test_the_grown_arm_call_is_made_while_the_runs_time_is_not_spent():
    # 60 s of the first arm call ran out; 50 s were left: no second call, the run ends (cap)
    run, asked = _run(LIMIT_S - 50.0, arm_s=CALL_BUDGET_S, timeouts=1)
    with pytest.raises(work_clock.WallCapError, match=r"the run.s time limit of 900\.0 s is spent"):
        _plan(run)
    assert asked == [("object", 8.0), ("arm", 0.0)]
    # 190 s left, 130 after it: grown to 180 s all the same (its wall cap is the 130 s)
    run, asked = _run(LIMIT_S - 190.0, arm_s=CALL_BUDGET_S, timeouts=1)
    _paths, arms, why = _plan(run)
    assert asked == [("object", 8.0), ("arm", 0.0), ("arm", replan_motions.ARM_BUDGET_GROWTH * CALL_BUDGET_S)]
    assert arms.success and why == ""


def test_a_backend_with_its_own_call_budget_keeps_it():
    run, asked = _run(LIMIT_S - 100.0)
    run.backend.arm_call_budget_s = 120.0  # a node launched with ~call_budget_s 120
    _plan(run)
    assert asked == [("object", 8.0), ("arm", 0.0)]  # 100 s left: the node's own 120 s, capped by wall


def test_the_grown_arm_call_grows_the_backends_own_budget():
    run, asked = _run(0.0, arm_s=200.0, timeouts=1)
    run.backend.arm_call_budget_s = 200.0  # a node launched with ~call_budget_s 200
    _paths, arms, _why = _plan(run)
    assert asked == [("object", 8.0), ("arm", 0.0), ("arm", replan_motions.ARM_BUDGET_GROWTH * 200.0)]
    assert arms.success


@pytest.mark.parametrize(("spent_s", "budget"), [(0.0, 10.0), (896.0, 10.0), (900.0, None)])
def test_the_replans_task_planning_keeps_its_budget_while_time_is_left(spent_s, budget, monkeypatch):
    run, _asked = _run(spent_s)
    run.timed = lambda _stage, call: call()
    seen = []
    monkeypatch.setattr(replanning, "_plan_task_from", lambda _task, _method, budget_s: seen.append(budget_s))
    if budget is None:
        with pytest.raises(work_clock.WallCapError):
            replanning._timed_order(run, None)
    else:
        replanning._timed_order(run, None)
    assert seen == ([budget] if budget else [])


def test_no_slide_motion_is_planned_once_the_runs_time_limit_is_spent(monkeypatch):
    """The slide's push motion has no budget of its own: past the limit it is not started."""
    run, _asked = _run(LIMIT_S)
    steps = [SimpleNamespace(part="seat")]
    monkeypatch.setattr(replanning, "_all_slides", lambda *_a: iter([SimpleNamespace(pose=np.eye(4))]))
    planned = []
    monkeypatch.setattr(replanning.slide, "slide_motion", lambda *a: planned.append(a))
    with pytest.raises(work_clock.WallCapError, match=r"the run.s time limit of 900\.0 s is spent"):
        replanning._slide_then_pick(run, None, (steps, "seat", np.eye(4)), 0, {"seat": np.eye(4)})
    assert planned == []
