"""The placement search's cheaper answers are its answers (issue 28), on the real cabinet: the
squeeze pass takes the pinch pass's verdicts and pushes at a placement both search
(:mod:`pr2_assembly.authoring.placement_memo`) and finds what a squeeze pass alone finds,
without asking for a push home again; the push search's clearance-first reach model
(:mod:`pr2_assembly.authoring.push_reach`) passes exactly the holds the full verdict passes."""

from __future__ import annotations

import copy
from types import SimpleNamespace

import numpy as np
import pytest
from cabinet_models import FETCHED_ONLY, ROD_OUT, cabinet_goals, cabinet_on_table

from pr2_assembly.authoring import assembly_placement as placement
from pr2_assembly.authoring import placement_memo, push_release
from pr2_assembly.authoring.assembly_positions import FINE_STEP_M
from pr2_assembly.authoring.grasp_holds import holds_at
from pr2_assembly.authoring.placement_memo import PassMemo, placement_key
from pr2_assembly.authoring.push_reach import ClearanceFirst
from pr2_assembly.authoring.reach_checks import CHECK_CLEARANCE
from pr2_assembly.model.task import Push

pytestmark = FETCHED_ONLY
TOP, BODY = "cabinet_top", "cabinet_body"
DOORS = ("cabinet_door_left", "cabinet_door_right")
REMOVALS = {TOP: -ROD_OUT, DOORS[0]: -ROD_OUT, DOORS[1]: -ROD_OUT, BODY: np.array([0.0, 0.0, 1.0])}
BACK = (FINE_STEP_M, 0.0)  # 2 mm behind the front row: every part let go short and pushed home


def _search(memo, squeeze: bool):
    """``_reaches_goals`` of the cabinet at yaw -90 deg, 2 mm back: ``(missing, pushes, proposals)``."""
    _, model, _, reach = cabinet_on_table()
    build = placement._Insertions(lambda: REMOVALS, {}, np.eye(3))
    pushes, proposals = {}, {}
    missing = placement._reaches_goals(
        reach, model.kept, model.parts, cabinet_goals(BACK), [DOORS[1], DOORS[0], TOP], proposals, pushes,
        build, squeeze, frozenset(), build, memo,
    )  # fmt: skip
    return missing, pushes, proposals


def _pushed(pushes: dict) -> dict:
    return {
        name: (round(c.push.distance_m, 6), c.side, c.grasp.name, [(s, g.name) for s, g in c.hold.grasps])
        for name, c in pushes.items()
    }


@pytest.fixture(scope="module")
def passes():
    """The pinch pass, the squeeze pass with its memo and a squeeze pass alone, the parts
    :func:`.push_release.find_push` was asked to push in each, and the placement keys built."""
    asked, find_push, keyed, key_of = {}, placement.find_push, {}, placement_memo.placement_key

    def counted(reach, part, *args):
        asked[key].append(part.name)
        return find_push(reach, part, *args)

    def counted_key(goals):
        keyed[key] += 1
        return key_of(goals)

    memo, found = PassMemo(), {}
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(placement, "find_push", counted)
        patch.setattr(placement_memo, "placement_key", counted_key)
        runs = (("pinch", memo, False), ("again", memo, True), ("alone", PassMemo(), True))
        for key, memo_of, squeeze in runs:
            asked[key], keyed[key] = [], 0
            found[key] = _search(memo_of, squeeze)
    return found, asked, memo, keyed


def test_the_squeeze_pass_takes_the_pinch_pass_pushes_and_finds_the_same(passes):
    found, asked, _, _ = passes
    assert sorted(asked["pinch"]) == sorted(asked["alone"]) == sorted([TOP, *DOORS])  # each pushed once
    assert asked["again"] == []  # every push of the squeeze pass was the pinch pass's
    assert [found[k][0] for k in found] == [None, None, None]
    assert _pushed(found["again"][1]) == _pushed(found["alone"][1]) == _pushed(found["pinch"][1])
    assert set(found["pinch"][1]) == {TOP, *DOORS}
    for name in DOORS:  # the same holds, the squeezes after the pinches
        assert [h.grasps for h in found["again"][2][name]] == [h.grasps for h in found["alone"][2][name]]


def test_a_verdict_is_remembered_by_placement_and_hold(passes):
    """The pinch holds' verdicts at the door's goal are kept (all fail: the door is pushed);
    another placement, 1 mm over, starts with none."""
    found, _, memo, _ = passes
    holds = found["pinch"][2][DOORS[1]]
    known = memo.at(cabinet_goals(BACK)).verdicts(DOORS[1])
    verdicts = [known.get(h) for h in holds]
    assert verdicts and all(v is not None and not v.works for v in verdicts)
    other = cabinet_goals((BACK[0] + 0.001, 0.0))
    assert placement_key(other) != placement_key(cabinet_goals(BACK))
    assert all(memo.at(other).verdicts(DOORS[1]).get(h) is None for h in holds)


def test_a_placement_is_keyed_once_for_all_its_parts_and_pushes(passes):
    """One placement searched, three parts (doors and top) each asked for its verdicts and
    pushed home: its key (the bytes of every goal pose) was built once a pass, not per part
    and push (three verdict lists and three pushes: six a pass)."""
    _, asked, _, keyed = passes
    assert all(len(asked[k]) == 3 for k in ("pinch", "alone")) and asked["again"] == []
    assert keyed == {"pinch": 1, "again": 1, "alone": 1}


def test_the_clearance_first_verdict_passes_the_holds_the_full_one_passes():
    """Every hold of the right door at each release 1 to 8 cm short: the same works or not;
    nearly all fail, on their grippers, which the clearance-first verdict names."""
    _, model, _, reach = cabinet_on_table()
    goals = cabinet_goals(BACK)
    door, goal = model.parts[DOORS[1]], goals[DOORS[1]]
    before = (BODY,)  # the disassembly takes the door out before the body (REMOVALS' order)
    obstruction = placement.goal_obstruction(model.kept, model.parts, goals, DOORS[1], 1e-3, before=before)
    holds = push_release.release_holds(door, goal, holds_at(door, goal, reach.torso_inv))
    first, works, hit = ClearanceFirst(reach), [], 0
    for step in range(1, 9):
        release = Push(ROD_OUT, step * 0.01).release(goal)
        torsos = reach.torsos(release)
        for hold in holds:
            cheap = first.verdict(hold, release, obstruction, torsos)
            assert cheap.works == reach.verdict(hold, release, obstruction, torsos).works
            works.append(cheap.works)
            hit += cheap.check == CHECK_CLEARANCE
    assert len(works) == 8 * len(holds) and any(works)
    assert hit > len(works) / 2


def test_a_copied_clearance_first_model_is_the_reach_models_view():
    """A copy is made before ``_reach`` is set: the lookup of the copy's hooks must not recurse."""
    reach = SimpleNamespace(fixed_base=True)
    copied = copy.copy(ClearanceFirst(reach))
    assert copied.fixed_base is True and copied._reach is reach
