"""The points 2 mm apart round the best placement (:func:`.assembly_positions.around`), searched
by :func:`.assembly_placement._placements` when no grid point works: only in the last pass that
runs, by the grid's rule on pushes, and counted in the error. The reach checks are stubbed (a
box assembly whose goals work where the test says), so these run on no mesh and no reach model.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
import trimesh

from pr2_assembly.authoring import assembly_placement as placement
from pr2_assembly.authoring.assembly_positions import ASSEMBLY_STEP_M, FINE_REACH_M, FINE_STEP_M, around
from pr2_assembly.authoring.reach_checks import Verdict
from pr2_assembly.authoring.task_layout import YAWS, Surface

NAMES = ("base", "a", "b")
REFINING = "placing the assembly within 8 mm of the best placement"
SURFACE = Surface("t", 0.7, np.array([0.35, -0.5]), np.array([1.0, 0.5]))
FIRST = (0.6, 0.0)  # the grid's first point: the fixed arm's middle reach


class _Stages:
    """A stand-in for :func:`.progress.current` that records the stages."""

    def __init__(self):
        self.stages = []

    def stage(self, name: str) -> None:
        self.stages.append(name)

    def tick(self, detail: str) -> None:
        pass

    def beat(self, inner: str = "") -> None:
        pass


class _World:
    """Which placements work: ``works`` (rounded xy -> "yes" or "push", any yaw, the pinch
    pass), ``squeezed`` (the same for the squeeze pass; None: every point works there);
    elsewhere part ``b`` is missed after ``a`` was reached."""

    def __init__(self, works=None, squeezed=None):
        self.works, self.squeezed, self.tried = works or {}, squeezed, []

    def __call__(self, reach, kept, parts, goals, order, proposals, pushes=None, insertions=None,
                 squeeze=False, pinchless=frozenset(), build=None, memo=None):  # fmt: skip
        xy = tuple(np.round(goals["a"][:2, 3], 4) + 0.0)
        self.tried.append((xy, squeeze))
        table = self.works if not squeeze else self.squeezed
        verdict = "yes" if table is None else table.get(xy)
        if verdict == "yes" or (verdict == "push" and insertions is not None):
            if verdict == "push":
                pushes["b"] = "pushed"
            return None
        proposals.setdefault("b", [])
        return "b", 1, [Verdict("IK at the grasp", "")]


def _model():
    box = trimesh.creation.box((0.1, 0.1, 0.1))
    sources = [SimpleNamespace(name=n, mesh=box, assembled=np.eye(4)) for n in NAMES]
    parts = {s.name: SimpleNamespace(mesh=box, name=s.name) for s in sources}
    return sources, parts


@pytest.fixture
def stub(monkeypatch):
    """Stubs the reach checks; ``squeezable``: whether the squeeze pass runs. Returns the
    recorded stages; set ``stub.world`` before searching."""
    stages = _Stages()
    monkeypatch.setattr(placement, "current", lambda: stages)
    monkeypatch.setattr(placement, "unpinched", lambda parts, base: None)
    monkeypatch.setattr(placement, "summary_of", lambda *args: "the account")
    monkeypatch.setattr(placement, "all_proposals", lambda part: [])
    monkeypatch.setattr(placement, "_blocked", lambda *args: {})

    def using(world, squeezable=False):
        monkeypatch.setattr(placement, "_reaches_goals", world)
        monkeypatch.setattr(placement, "squeeze_proposals", lambda mesh: [1] if squeezable else [])
        return stages

    return using


def _off(dx=0.0, dy=0.0):
    return (round(FIRST[0] + dx, 4), round(FIRST[1] + dy, 4))


def _place(removals=None):
    sources, parts = _model()
    reach = SimpleNamespace(fixed_base=True)
    return placement.place_assembly(sources, parts, "base", np.eye(4), SURFACE, [], reach, removals)


def _xy(goals) -> tuple:
    return tuple(np.round(goals["a"][:2, 3], 4) + 0.0)


def test_the_fine_points_stay_short_of_the_grid_step():
    assert FINE_REACH_M < ASSEMBLY_STEP_M
    points = around(FIRST, np.array([0.05, 0.05]), SURFACE)
    assert len(points) == 4 * round(FINE_REACH_M / FINE_STEP_M) == 16


def test_a_squeezable_model_the_squeeze_grid_places_keeps_that_placement(stub):
    """The pinch pass's grid fails and a pinch point 2 mm off would work: the squeeze pass's grid
    (every point works there) places the model first, as before the points round the best."""
    world = _World(works={_off(-FINE_STEP_M): "yes"})
    stages = stub(world, squeezable=True)
    first = next(_place())
    assert first.squeeze and _xy(first) == FIRST
    assert REFINING not in stages.stages
    assert all(squeeze for xy, squeeze in world.tried if xy == _off(-FINE_STEP_M))


def test_the_squeeze_pass_refines_when_its_grid_fails(stub):
    world = _World(works={}, squeezed={_off(FINE_STEP_M): "yes"})
    stages = stub(world, squeezable=True)
    first = next(_place())
    assert first.squeeze and _xy(first) == _off(FINE_STEP_M)
    assert stages.stages.count(REFINING) == 1  # the squeeze pass's; the pinch pass did not refine


def test_the_pinch_pass_refines_a_model_with_no_squeeze(stub):
    """The refined point is yielded when no grid point works, nearest first: 2 mm back (lower
    x) before 2 mm forward."""
    world = _World(works={_off(-FINE_STEP_M): "yes", _off(FINE_STEP_M): "yes"})
    stages = stub(world)
    placed = list(_place())
    assert [_xy(p) for p in placed] == [_off(-FINE_STEP_M), _off(FINE_STEP_M)]
    assert not placed[0].squeeze and stages.stages[-1] == REFINING


def test_a_model_the_grid_places_never_refines(stub):
    stages = stub(_World(works={FIRST: "yes"}))
    assert [_xy(p) for p in _place()] == [FIRST] * len(YAWS)  # the grid's point at each yaw
    assert REFINING not in stages.stages


def test_a_best_miss_that_reached_no_part_refines_too(stub):
    """A one-moving-part model's best miss reached nothing before it: its points are tried."""

    def one_part(reach, kept, parts, goals, order, proposals, *args, **kwargs):
        if _xy(goals) == _off(dy=FINE_STEP_M):
            return None
        proposals.setdefault("a", [])
        return "a", 0, [Verdict("IK at the grasp", "")]

    stub(one_part)
    assert [_xy(p) for p in _place()] == [_off(dy=FINE_STEP_M)]


def test_a_refined_point_that_needs_a_push_waits_for_one_that_does_not(stub):
    """The grid's rule: 2 mm back needs a push, 4 mm back none, so 4 mm back comes first, then
    the pushed one."""
    world = _World(works={_off(-FINE_STEP_M): "push", _off(-2 * FINE_STEP_M): "yes"})
    stub(world)
    placed = list(_place(removals=lambda: {"b": np.array([1.0, 0.0, 0.0])}))
    assert [_xy(p) for p in placed] == [_off(-2 * FINE_STEP_M)]
    world = _World(works={_off(-FINE_STEP_M): "push"})
    stub(world)
    placed = list(_place(removals=lambda: {"b": np.array([1.0, 0.0, 0.0])}))
    assert [_xy(p) for p in placed] == [_off(-FINE_STEP_M)] and placed[0].pushes == {"b": "pushed"}


def test_the_error_counts_the_refined_points_and_names_the_best_part(stub):
    world = _World()
    stub(world)
    with pytest.raises(placement.PlacementError) as error:
        list(_place())
    grid = sum(1 for xy, _ in world.tried) - 16
    assert grid == len(placement._assembly_positions(*_model()[:1], np.eye(4), SURFACE, FIRST)) * len(YAWS)
    assert str(error.value) == (
        f"part b: goal out of reach of both arms at every placement of the assembly on t ({grid} "
        "placements tried, and 16 within 8 mm of the best); the account"
    )


def test_the_error_says_nothing_of_points_round_the_best_when_none_fit(stub, monkeypatch):
    stub(_World())
    monkeypatch.setattr(placement, "around", lambda xy, half, surface: [])
    with pytest.raises(placement.PlacementError, match=r"\(\d+ placements tried\); the account$"):
        list(_place())


def test_the_error_names_the_best_placements_part_not_the_most_missed(stub):
    """Part ``a`` is missed first nearly everywhere (nothing reached); only at the grid's first
    point is ``a`` reached and ``b`` missed: the error names ``b``, the best placement's part,
    and counts the misses at the points round it too."""

    def mostly_a(reach, kept, parts, goals, order, proposals, *args, **kwargs):
        name, reached = ("b", 1) if _xy(goals) == FIRST else ("a", 0)
        proposals.setdefault(name, [])
        return name, reached, [Verdict("IK at the grasp", "")]

    stub(mostly_a)
    with pytest.raises(placement.PlacementError) as error:
        list(_place())
    grid = len(placement._assembly_positions(*_model()[:1], np.eye(4), SURFACE, FIRST)) * len(YAWS)
    assert str(error.value).startswith(
        f"part b: goal out of reach of both arms at every placement of the assembly on t ({grid} "
        f"placements tried, and 16 within 8 mm of the best; missed first: a at {grid - 4 + 16}, b at 4)"
    )


class _Memos(_World):
    """A :class:`_World` that records, at each call, the pass, the memo given and whether it
    was frozen then (the memo is frozen between the passes)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.memos = []

    def __call__(self, *args, **kwargs):
        memo = args[11] if len(args) > 11 else kwargs.get("memo")
        self.memos.append((args[8] if len(args) > 8 else False, memo, getattr(memo, "frozen", None)))
        return super().__call__(*args, **kwargs)


def test_both_passes_share_one_memo_the_squeeze_pass_frozen_and_each_call_a_fresh_one(stub):
    """The pinch pass's grid fails, the squeeze pass's first point works: every placement of
    both passes is given one memo, frozen in the squeeze pass; the next call gets another."""
    runs = []
    for _ in range(2):
        world = _Memos(works={}, squeezed={FIRST: "yes"})
        stub(world, squeezable=True)
        assert next(_place()).squeeze
        memos = {id(memo) for _, memo, _ in world.memos}
        assert len(memos) == 1 and world.memos[0][1] is not None
        assert {(squeeze, frozen) for squeeze, _, frozen in world.memos} == {(False, False), (True, True)}
        runs.append(world.memos[0][1])
    assert runs[0] is not runs[1]


def test_a_model_with_no_squeeze_is_given_no_memo(stub):
    world = _Memos(works={_off(-FINE_STEP_M): "yes"})
    stub(world)
    assert not next(_place()).squeeze
    assert world.memos and all(memo is None for _, memo, _ in world.memos)
