"""The free-joint resolution's pieces (:mod:`pr2_assembly.arm_planning.redundancy`) on
synthetic joint arrays: wrapping across +-pi, the deadline, a resolved carry without approach."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from pr2_assembly.arm_planning import candidate_carry, redundancy
from pr2_assembly.arm_planning.arm_paths import Follow
from pr2_assembly.arm_planning.arm_types import Failure
from pr2_assembly.model import work_clock
from pr2_assembly.model.errors import ErrorCode

CONTINUOUS = np.array([False, False, False, False, True, False, True])  # forearm roll, wrist roll


def test_a_continuous_joint_steps_across_pi_by_the_short_way():
    previous = np.zeros((2, 7))
    previous[0, 4], previous[1, 4] = -np.pi + 0.01, 1.0
    candidate = np.zeros((1, 7))
    candidate[0, 4] = np.pi - 0.01
    steps = redundancy._steps(candidate, previous, CONTINUOUS)
    assert steps.shape == (1, 2)
    assert np.isclose(steps[0, 0], 0.02) and np.isclose(steps[0, 1], np.pi - 1.01)
    candidate[0, 0] = np.pi - 0.01  # a joint with limits is compared as it is
    assert np.isclose(redundancy._steps(candidate, previous[:1], CONTINUOUS)[0, 0], np.pi - 0.01)


def test_a_solution_is_unwrapped_next_to_its_parent():
    parent, q = np.zeros(7), np.zeros(7)
    parent[[4, 6]] = np.pi - 0.01, -np.pi + 0.02
    q[[4, 6]] = -np.pi + 0.01, np.pi - 0.02
    q[0] = 2.0  # not continuous: untouched
    out = redundancy._unwrapped(q, parent, CONTINUOUS)
    assert np.allclose(out[[4, 6]], [np.pi + 0.01, -np.pi - 0.02]) and out[0] == 2.0
    assert np.max(np.abs(out - parent)) == 2.0  # no 2 pi jump left on the continuous joints
    assert not np.shares_memory(out, q) and q[4] == -np.pi + 0.01


def test_a_past_deadline_is_a_timeout_before_any_ik():
    def no_ik(*_args, **_kwargs):
        raise AssertionError("resolve ran IK after its deadline")

    kin = SimpleNamespace(side="left", continuous=CONTINUOUS, ik_all=no_ik)
    targets = np.repeat(np.eye(4)[None], 3, axis=0)
    found = redundancy.resolve(
        kin, targets, [np.zeros(7)], 0.1, lambda *a: True, deadline=work_clock.units() - 1
    )
    assert not found.success and found.code == ErrorCode.TIMEOUT and found.fail_index == 1
    assert "dense pose 1" in found.reason


def test_a_resolved_carry_whose_start_has_no_approach_is_an_approach_failure(monkeypatch):
    track = np.zeros((2, 7))
    monkeypatch.setattr(redundancy, "resolved_carry", lambda *a, **k: Follow(True, {"left": track}))
    blocked = Follow(False, {}, 0, "left arm: blocked at 3 cm", ErrorCode.ARM_COLLISION)
    monkeypatch.setattr(candidate_carry, "_approach", lambda *a: blocked)
    cand = SimpleNamespace(sides=("left",), grasps={"left": None}, label="g0/left")
    planner = SimpleNamespace(deadline=None)
    part = SimpleNamespace(name="door")
    found = candidate_carry.resolved_and_approach(planner, part, np.zeros((2, 4, 4)), np.arange(2), cand)
    assert isinstance(found, Failure) and found.phase == "approach" and found.code == ErrorCode.ARM_COLLISION
    assert found.label == "g0/left" and "blocked" in found.reason


def test_the_second_pass_resolves_without_following_the_nearest_ik_again(monkeypatch):
    def followed(*_args):
        raise AssertionError("the nearest IK was followed again")

    monkeypatch.setattr(candidate_carry, "_nearest_carry", followed)
    track = np.zeros((2, 7))
    monkeypatch.setattr(redundancy, "resolved_carry", lambda *a, **k: Follow(True, {"left": track}))
    monkeypatch.setattr(candidate_carry, "_approach", lambda *a: Follow(True, {"left": track}))
    cand = SimpleNamespace(sides=("left",), grasps={"left": None}, label="g0/left")
    planner, part = SimpleNamespace(deadline=None), SimpleNamespace(name="door")
    first = Failure(ErrorCode.UNREACHABLE, "jump", "carry", 1, cand.label)
    dense, source = np.zeros((2, 4, 4)), np.arange(2)
    found = candidate_carry.carry_and_approach(planner, part, dense, source, cand, nearest=first)
    assert isinstance(found, candidate_carry.CarryFound) and found.resolved
    assert (
        candidate_carry.carry_and_approach(planner, part, dense, source, cand, resolve=False, nearest=first)
        is first
    )
