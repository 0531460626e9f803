"""``assemble --turn-threads`` reaches the object planner, in process and through the
PlanObjectPaths messages; off by default."""

from __future__ import annotations

import pytest
from conftest import WORLDS

from pr2_assembly.cli import assemble as cli
from pr2_assembly.pipeline import backend


@pytest.fixture
def asked(monkeypatch):
    """The ``turn_threads`` of every object planning call (the real planner still runs)."""
    calls, plan = [], backend.object_planning.plan

    def recording(*args, **kwargs):
        calls.append(kwargs.get("turn_threads"))
        return plan(*args, **kwargs)

    monkeypatch.setattr(backend.object_planning, "plan", recording)
    return calls


@pytest.mark.parametrize("flag, expected", [((), False), (("--turn-threads",), True)])
def test_the_flag_reaches_object_planning(tmp_path, asked, flag, expected):
    argv = ["--task", str(WORLDS / "three_blocks"), "--out", str(tmp_path / "out"), "--stop-after", "object"]
    assert cli.main([*argv, *flag]) == 0
    assert asked and set(asked) == {expected}


@pytest.mark.parametrize("turn", [False, True])
def test_the_request_carries_it_to_the_node(turn, monkeypatch):
    from types import SimpleNamespace

    from pr2_assembly.srv import PlanObjectPathsRequest, PlanObjectPathsResponse

    from pr2_assembly.model import load_task
    from pr2_assembly.model.errors import ErrorCode
    from pr2_assembly.model.plan_types import ObjectPlan
    from pr2_assembly.ros import planner_calls

    task = load_task(WORLDS / "three_blocks")
    got = {}

    def plan(_task, _steps, **kwargs):
        got.update(kwargs)
        return ObjectPlan(True, "ok", ErrorCode.SUCCESS, ())

    monkeypatch.setattr(planner_calls.object_planning, "plan", plan)
    fields = planner_calls.object_request(task, "", [], "RRTConnect", 3, 2.0, None, turn)
    settings = SimpleNamespace(planner="RRTConnect", time_budget_s=8.0)
    response, _ = planner_calls.answer_object_paths(
        task, PlanObjectPathsRequest(**fields), settings, PlanObjectPathsResponse
    )
    assert response.success and got["turn_threads"] is turn and got["seed"] == 3
