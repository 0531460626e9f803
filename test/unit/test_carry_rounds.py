"""The carry poses of a pick, drive, place step are searched in two rounds
(:func:`pr2_assembly.base_planning.carry.choose_handoff`): each carry pose until
:data:`~pr2_assembly.base_planning.carry.FIRST_ROUND` held drives fail, then each in full in the
same order, the drives that failed answered from memory (issue 28 item 4: the 32-part table's
second leg spent 24 failing 5 s drives on two carry poses before the third found one at once).

The searches here are scripted (pick station -> the place stations its drives go to), so the
tests take no time; the rounds, budgets and memory are the real ones."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from pr2_assembly.base_planning import carry, held_drives
from pr2_assembly.model import RobotSetup
from pr2_assembly.robot.base import planar_pose


def _station(x: float) -> RobotSetup:
    return RobotSetup(planar_pose(x, 0.0, 0.0), 0.1)


def _scripted(scripts: dict, built: list, index: dict):
    """A stand-in for ``carry._CarrySearch`` whose carry pose ``name`` has the picks
    ``scripts[name]`` (each a list of place stations driven to, in turn); its held part sits at
    ``eye(4) * (1 + index[name])`` in the base, so that a drive tells the carry poses apart."""

    class Search:
        def __init__(self, task, step, current, poses, pose):
            self.name, self.complete, self.no_pick = pose, False, False
            built.append(pose)

        def run(self, drive, limit):
            budget = held_drives.DriveBudget(drive, limit)
            self.no_pick = not scripts[self.name]  # no pick station at all
            for pick, places in enumerate(scripts[self.name]):
                if budget.failed >= limit:
                    return f"{self.name}: {budget.failed} held drives failed"
                drives = budget.from_pick()
                for place in places:
                    if drives.exhausted:
                        break
                    held = _held(np.eye(4) * (1 + index[self.name]))
                    if drives(held, _station(pick), _station(place)) is not None:
                        return (self.name, pick, place)
            self.complete = budget.failed < limit
            return f"{self.name}: no handoff"

    return Search


def _held(part_in_base: np.ndarray, q=(0.0,) * 7) -> SimpleNamespace:
    grasp = SimpleNamespace(name="g0", tool_in_part=np.eye(4), width=0.04)
    return SimpleNamespace(label="right/g0", arms={"right": np.array(q)}, grasps={"right": grasp},
                           part_in_base=part_in_base)  # fmt: skip


@pytest.fixture
def handoff(monkeypatch):
    """``handoff(scripts, works)`` -> (choose_handoff's answer, the drives planned, searches built);
    ``works``: the (carry pose, place station) drives that are found."""

    def run(scripts: dict, works: set):
        built, planned = [], []
        index = {name: k for k, name in enumerate(scripts)}
        names = {1 + k: name for name, k in index.items()}

        def drive(held, start, goal):
            name = names[int(held.part_in_base[0, 0])]
            planned.append((name, round(planar_x(start)), round(planar_x(goal))))
            return ("trajectory", 0.1) if (name, round(planar_x(goal))) in works else None

        monkeypatch.setattr(carry, "_carries", lambda task, poses, step: ((n, n) for n in scripts))
        monkeypatch.setattr(carry, "_CarrySearch", _scripted(scripts, built, index))
        monkeypatch.setattr(carry, "part_kind", lambda task, step: "board")
        return carry.choose_handoff(None, None, None, {}, drive, unreached), planned, built

    unreached: set = set()
    run.unreached = unreached

    return run


def planar_x(station: RobotSetup) -> float:
    return float(station.base_pose[0, 3])


def test_a_carry_pose_whose_first_pick_drives_fail_waits_for_the_next(handoff):
    scripts = {"high": [[10, 11, 12], [13]], "swept": [[20]]}
    found, planned, built = handoff(scripts, {("high", 13), ("swept", 20)})
    assert found == ("swept", 0, 20)  # the swept carry's first drive, not the high one's fourth
    assert [p[0] for p in planned] == ["high"] * carry.FIRST_ROUND + ["swept"]
    assert built == ["high", "swept"]


def test_a_carry_pose_that_works_at_once_is_kept_and_the_others_are_not_built(handoff):
    scripts = {"high": [[10, 11], [13]], "lower": [[20]]}
    found, planned, built = handoff(scripts, {("high", 11), ("lower", 20)})
    assert found == ("high", 0, 11)
    assert built == ["high"] and len(planned) == 2


def test_the_second_round_is_each_full_search_and_plans_no_failed_drive_again(handoff):
    scripts = {"high": [[10, 11, 12], [13, 14, 15], [16]], "lower": [[20, 21, 22], [23]]}
    found, planned, _ = handoff(scripts, {("high", 16)})
    assert found == ("high", 2, 16)  # what the high carry's search alone would have found
    assert len(planned) == len(set(planned))  # a failed drive is planned once
    first = [p for p in planned if p[0] == "high"][: carry.FIRST_ROUND]
    assert [p[2] for p in first] == [10, 11, 12]


def test_when_every_carry_pose_fails_the_reason_is_each_full_search(handoff):
    scripts = {"high": [[10, 11, 12]] * 5, "lower": [[20]]}  # the high one: 4 picks x 3 = 12
    found, planned, _ = handoff(scripts, set())
    assert (
        found
        == f"high: {held_drives.STEP_DRIVE_FAILURES} held drives failed; carried lower: lower: no handoff"
    )
    assert len([p for p in planned if p[0] == "lower"]) == 1  # the lower one's first round was complete


def test_a_carry_rule_that_found_no_pick_for_a_like_part_is_tried_last(handoff):
    first, _, built = handoff({"over": [], "lower0": [[20]]}, {("lower0", 20)})
    assert first == ("lower0", 0, 20) and built == ["over", "lower0"]
    assert handoff.unreached == {("board", "over")}  # no station at all: remembered for the plan
    again, planned, built = handoff({"over": [[10]], "lower0": [[20]]}, {("over", 10), ("lower0", 20)})
    assert again == ("lower0", 0, 20) and built == ["lower0"]  # tried first now, and alone
    assert planned[-1] == ("lower0", 0, 20)


def test_a_deferred_rule_is_still_tried_when_the_others_fail(handoff):
    handoff.unreached.add(("board", "over"))
    found, _, built = handoff({"over": [[10]], "lower0": [[20]]}, {("over", 10)})
    assert found == ("over", 0, 10) and built == ["lower0", "over"]


def test_the_order_is_kept_for_other_kinds_and_lazily():
    asked = []

    def carries():
        for rule in ("over", "lower0", "swept"):
            asked.append(rule)
            yield rule, None

    ordered = carry._ordered(carries(), "side", {("board", "over")})
    assert next(ordered)[0] == "over" and asked == ["over"]  # nothing computed ahead
    deferred = [rule for rule, _ in carry._ordered(carries(), "board", {("board", "over")})]
    assert deferred == ["lower0", "swept", "over"]
    asked.clear()
    held_back = carry._ordered(carries(), "board", {("board", "over")})
    assert next(held_back)[0] == "lower0" and asked == ["over", "lower0"]  # the swept one not yet


def test_each_reason_is_labelled_with_its_own_carry_rule(handoff):
    handoff.unreached.add(("board", "over"))  # the over carry goes last now
    found, _, built = handoff({"over": [[10]], "lower0": [[20]]}, set())
    assert built == ["lower0", "over"]
    assert found == "lower0: no handoff; carried over: over: no handoff"


def test_a_remembered_drive_is_asked_again_for_other_arms_or_grasps():
    asked = []
    drive = held_drives.RememberedDrive(lambda held, a, b: asked.append(held) and None)
    pose = np.eye(4)
    held = _held(pose)
    drive(held, _station(0.0), _station(1.0))
    drive(_held(pose + 1e-12), _station(0.0), _station(1.0))  # the same held part: from memory
    assert len(asked) == 1
    drive(_held(pose, q=(0.1,) + (0.0,) * 6), _station(0.0), _station(1.0))  # other arm joints
    other = _held(pose)
    other.grasps["right"].width = 0.05  # another grasp
    drive(other, _station(0.0), _station(1.0))
    assert len(asked) == 3


def test_a_real_search_with_no_pick_station_records_each_rule_as_unreached(monkeypatch):
    from conftest import WORLDS

    from pr2_assembly import task_planning
    from pr2_assembly.base_planning import placement
    from pr2_assembly.model import load_task

    task = load_task(WORLDS / "three_blocks")
    step = task_planning.plan(task).steps[0]
    poses = {p.name: p.initial for p in task.parts}
    monkeypatch.setattr(placement, "reachers", lambda *args, **kwargs: iter(()))
    planned = []
    searches = []
    search_class = carry._CarrySearch

    def recorded(*args):
        searches.append(search_class(*args))
        return searches[-1]

    monkeypatch.setattr(carry, "_CarrySearch", recorded)
    unreached: set = set()
    found = carry.choose_handoff(task, step, task.robot, poses, lambda *a: planned.append(a), unreached)
    rules = [rule for rule, _ in carry._carries(task, poses, step)]
    assert isinstance(found, str) and found.startswith("no station reaches the pick")
    assert found.count("; carried ") == len(rules) - 1 and not planned  # no drive without a pick
    assert all(s.no_pick and s.complete for s in searches) and len(searches) == len(rules)
    assert unreached == {(carry.part_kind(task, step), rule) for rule in rules}
