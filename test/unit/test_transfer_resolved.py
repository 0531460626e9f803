"""The object planner's resolved carries after its search (:mod:`object_transfer`), on fakes:
which unverified paths they get and the deadline they keep."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from pr2_assembly.model import work_clock
from pr2_assembly.object_planning import object_transfer


class _Arms:
    """An ArmScene stand-in recording the deadlines of its resolved carries."""

    def __init__(self, succeed: bool):
        self.succeed, self.deadlines, self.ends = succeed, [], {"left": np.zeros(7)}

    def sync(self, _poses) -> None:
        pass

    def resolved(self, _part, _poses, _side, _grasp, deadline=None):
        self.deadlines.append(deadline)
        return SimpleNamespace(success=self.succeed)


def _probes(arms):
    return SimpleNamespace(scene=SimpleNamespace(arms=lambda: arms), poses={})


def _carrier(label: str):
    return SimpleNamespace(label=label, grasps={"left": object()}, squeeze=None)


def test_no_resolved_carry_starts_after_the_reserve_begins():
    arms = _Arms(succeed=True)
    unverified = [(_carrier("a"), [np.eye(4)], ["transfer"], "se3")]
    step = SimpleNamespace(part="door")
    assert object_transfer._resolved(step, _probes(arms), unverified, work_clock.units()) is None
    assert arms.deadlines == []
    kept = object_transfer._resolved(step, _probes(arms), unverified, work_clock.deadline(5.0))
    assert kept.carrier == "a" and kept.kind == "se3, resolved"
    (deadline,) = arms.deadlines  # handed on as work clock units, within the reserve's start
    assert work_clock.units() < deadline <= work_clock.units() + work_clock.units_for(5.0)


def test_the_first_unverified_attempts_are_resolved_not_the_last(monkeypatch):
    a, b = _carrier("a"), _carrier("b")
    attempts = [(a, 0), (a, 1), (b, 0), (a, 2), (b, 1)]
    monkeypatch.setattr(object_transfer, "_attempts", lambda *args: ((c, None, n) for c, n in attempts))
    failed = SimpleNamespace(success=False, fail_index=3, reason="ik")

    def attempt(_task, _step, _probes, _lines, carrier, _carry, n, _stats):
        return f"{carrier.label}{n}", [], "se3" if n == 0 else "repaired", failed

    seen = []
    monkeypatch.setattr(object_transfer, "_attempt", attempt)
    monkeypatch.setattr(object_transfer, "_resolved", lambda _s, _p, unverified, _d: seen.extend(unverified))
    stats = SimpleNamespace(unverified=0)
    object_transfer._search(None, SimpleNamespace(part="door"), None, None, {}, stats, 1.0, 0.0)
    assert [poses for _, poses, _, _ in seen] == ["a0", "a1", "b0"]  # the first three in seed order
    assert stats.unverified == 5
