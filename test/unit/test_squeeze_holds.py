"""make_task's squeeze holds on the life-size square-table leg: a right/left pair of closed
grippers on opposite faces that carries it (the placement search tries them only in a second
pass, once no pinch hold works anywhere, so every model with a placement keeps its plan), written
to task.yaml as ``squeezes`` with the depth the arms press to."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from pr2_assembly.arm_planning import pressed, squeeze_grasps
from pr2_assembly.authoring import assembly_placement
from pr2_assembly.authoring.assembly_placement import PlacementError, place_assembly, unpinched
from pr2_assembly.authoring.furniture_bench import files_root, furniture_bench_source
from pr2_assembly.authoring.grasp_holds import Hold, holds_at
from pr2_assembly.authoring.grasp_reach import uncrossed
from pr2_assembly.authoring.squeeze_holds import squeeze_entries, squeeze_holds
from pr2_assembly.model import Part
from pr2_assembly.model.geometry import translation
from pr2_assembly.model.solids import solid_volume
from pr2_assembly.model.squeeze_hold import read_squeezes
from pr2_assembly.model.task import DEFAULT_DENSITY

pytestmark = pytest.mark.skipif(
    not (files_root() / "furniture_bench" / "config.py").is_file(),
    reason="FurnitureBench files not fetched (make setup)",
)
UPRIGHT = np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])  # the leg's y up
TOP, LEG4 = "square_table_top", "square_table_leg4"
TORSO_INV = np.linalg.inv(translation(-0.05, 0.0, 1.0))  # a torso 0.67 m behind the leg


def _leg(scale: float) -> Part:
    mesh = next(
        s for s in furniture_bench_source("square_table", scale) if s.name == "square_table_leg1"
    ).mesh
    pose = translation(0.62, 0.0, 0.8) @ UPRIGHT
    return Part("leg", mesh, "", pose, pose, mass=DEFAULT_DENSITY * solid_volume(mesh))


@pytest.fixture(scope="module")
def leg4() -> Part:
    return _leg(4.0)


def test_the_life_size_leg_has_no_pinch_hold_but_at_its_thread_and_gets_squeezes(leg4):
    leg = leg4
    pinches = holds_at(leg, leg.goal, TORSO_INV)  # 12 cm square: the jaws fit its thread alone
    threads = leg.mesh.bounds[0][1] + 0.105  # the thread: the leg's lowest 10.5 cm (its y)
    assert all(g.tool_in_part[1, 3] < threads for h in pinches for _s, g in h.grasps)
    holds = squeeze_holds(leg, leg.initial, leg.goal, TORSO_INV)
    assert holds and all(h.squeeze and h.sides == ("right", "left") for h in holds)
    for hold in holds:
        (_, right), (_, left) = hold.grasps
        tools = [TORSO_INV @ leg.goal @ g.tool_in_part for g in (right, left)]
        assert tools[0][:3, 0] @ tools[1][:3, 0] < -0.999  # pressing towards each other
        # the reach model keeps a hold whose right hand presses leftwards from its torso
        assert uncrossed(hold, TORSO_INV, leg.goal) == (tools[0][1, 0] > 0.7)
    assert any(uncrossed(h, TORSO_INV, leg.goal) for h in holds)  # one works from this torso
    assert any(not uncrossed(h, TORSO_INV, leg.goal) for h in holds)  # others from elsewhere


def test_every_squeeze_offered_hangs_the_leg_below_it(leg4):
    leg = leg4
    for hold in squeeze_holds(leg, leg.initial, leg.goal, TORSO_INV):
        (_, right), _ = hold.grasps
        line = leg.goal @ right.tool_in_part
        if abs(line[2, 0]) > 0.7:
            continue  # end to end, through the centre of mass: the lower hand carries the weight
        assert line[2, 3] > leg.goal[2, 3] - 0.1  # pressed at the upper end: the leg hangs below
    upside_down = translation(0.62, 0.0, 0.8) @ np.diag([1.0, -1.0, -1.0, 1.0]) @ UPRIGHT
    flipped = squeeze_holds(leg, upside_down, upside_down, TORSO_INV)
    upright = squeeze_holds(leg, leg.goal, leg.goal, TORSO_INV)
    assert {h.grasps[0][1].name for h in flipped} != {h.grasps[0][1].name for h in upright}


def test_a_leg_the_jaws_fit_gets_no_squeeze():
    leg = _leg(1.0)  # the kit's 3 cm leg: one arm's grasps, as before (the pinch proposals)
    assert squeeze_holds(leg, leg.goal, None, TORSO_INV) == []


def test_the_writer_writes_the_squeezes_and_the_loader_reads_them_back(leg4):
    """Round trip by meaning: each hand's pressed tool frame as the planner builds it from the
    loaded pads is the proposal's tool pushed into its face by the written depth."""
    holds = squeeze_holds(leg4, leg4.initial, leg4.goal, TORSO_INV)
    entries = squeeze_entries(leg4, holds, leg4.goal)
    assert 1 <= len(entries) <= 3
    loaded = read_squeezes(yaml.safe_load(yaml.safe_dump(entries)), set(), "task.yaml", "parts[leg]")
    for hold, squeeze in zip(holds, loaded):
        assert 0.001 < squeeze.depth_m < 0.003  # 1.9 mm measured on this leg: F = K d
        for side, grasp in hold.grasps:
            want = pressed(grasp, squeeze.depth_m).tool_in_part
            got = squeeze_grasps(squeeze)[side].tool_in_part
            np.testing.assert_allclose(got, want, atol=1e-8)
    assert squeeze_entries(leg4, [Hold(holds[0].grasps)], leg4.goal) == []  # a pinch pair is not one


def _part(scale: float, name: str) -> Part:
    mesh = next(s for s in furniture_bench_source("square_table", scale) if s.name == name).mesh
    pose = translation(0.62, 0.0, 0.8) @ UPRIGHT
    return Part(name, mesh, "", pose, pose, mass=DEFAULT_DENSITY * solid_volume(mesh))


def _passes(monkeypatch, parts: dict) -> tuple[list, PlacementError | None]:
    """The squeeze flags :func:`place_assembly` runs its passes with (each pass finds nothing)."""
    calls = []

    def no_placement(*args, squeeze=False, **kwargs):
        calls.append(squeeze)
        raise PlacementError(f"pass {len(calls)} finds nothing")
        yield  # a generator, as the real one

    monkeypatch.setattr(assembly_placement, "_placements", no_placement)
    try:
        list(place_assembly(None, parts, TOP, None, None, [], None))
    except PlacementError as error:
        return calls, error
    return calls, None


def test_a_part_no_pinch_fits_goes_straight_to_the_squeeze_pass(monkeypatch):
    """The life-size leg 4 has no pinch proposal at all (its thread, the one place narrower than
    the jaws, is 8.8 cm): no placement can reach it by a pinch, so that pass is skipped."""
    parts = {TOP: _part(4.0, TOP), LEG4: _part(4.0, LEG4)}
    assert unpinched(parts, TOP) == LEG4
    calls, error = _passes(monkeypatch, parts)
    assert calls == [True]  # the squeeze pass alone
    assert str(error).startswith(f"part {LEG4}: no pinch grasp proposal (jaws at most 8.8 cm apart)")
    assert str(error).endswith("with two-handed squeezes too: pass 1 finds nothing")


def test_parts_that_pinch_search_the_pinch_pass_first(monkeypatch):
    parts = {TOP: _part(1.0, TOP), LEG4: _part(1.0, LEG4)}  # the kit's size: 3 cm legs
    assert unpinched(parts, TOP) is None
    calls, error = _passes(monkeypatch, parts)
    assert calls == [False] and str(error) == "pass 1 finds nothing"  # no squeeze at this size
