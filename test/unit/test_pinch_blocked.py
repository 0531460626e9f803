"""A moving part no pinch reaches at any placement: every pinch proposal's open gripper hits the
parts placed before it at its goal and at every release short of it. On the real FurnitureBench
desk at scale 4 (life size) the jaws fit round a leg's thread alone, which lies inside the desk
top at the goal and 1 to 8 cm short of it along the way the leg screws in (up). make_task then
skips the pinch-only placement pass (which spent over 100 s a placement on pushes that cannot
work) and places the desk with two-handed squeezes. At the kit's size the legs pinch."""

from __future__ import annotations

import numpy as np
import pytest

from pr2_assembly.authoring import assembly_placement
from pr2_assembly.authoring.assembled_model import _as_part, work_surface
from pr2_assembly.authoring.assembly_placement import PlacementError, _blocked, place_assembly
from pr2_assembly.authoring.furniture_bench import files_root, furniture_bench_source
from pr2_assembly.authoring.grasp_reach import ReachModel
from pr2_assembly.authoring.pinch_blocked import AT_GOAL, AT_RELEASES
from pr2_assembly.model import load_task, resolve_task_folder
from pr2_assembly.robot.gripper import torso_pose

pytestmark = pytest.mark.skipif(
    not (files_root() / "furniture_bench" / "config.py").is_file(),
    reason="FurnitureBench files not fetched (make setup)",
)
TOP, LEG = "desk_top", "desk_leg1"  # one leg: its proposals are ray-traced, seconds a leg
UP = np.array([0.0, 0.0, 1.0])  # task planning's removal of a screwed leg: along its thread (up)


def _desk(scale: float):
    """The desk's top and leg 1 (sources and parts), the scene's surface and a fixed-base reach
    (the rule does not ask where the robot stands)."""
    sources = [s for s in furniture_bench_source("desk", scale) if s.name in (TOP, LEG)]
    scene = load_task(resolve_task_folder("worlds/island_table"))
    surface, _kept = work_surface(scene)
    reach = ReachModel(torso_pose(scene), float(scene.robot.torso_height))
    return sources, {s.name: _as_part(s) for s in sources}, surface, reach


def _legs_up(parts: dict) -> dict:
    """Removal directions as task planning gives them (the top last), the desk upright."""
    return {**{n: UP for n in parts if n != TOP}, TOP: UP}


@pytest.fixture(scope="module")
def life_size():
    return _desk(4.0)


def test_the_life_size_legs_are_blocked_at_the_goal_and_every_release(life_size):
    sources, parts, surface, reach = life_size
    asked = []

    def removals():
        asked.append(True)
        return _legs_up(parts)

    assert _blocked(sources, parts, TOP, np.eye(4), surface, reach, removals) == {LEG: AT_RELEASES}
    assert asked == [True]  # asked once a leg is blocked at its goal
    assert _blocked(sources, parts, TOP, np.eye(4), surface, reach, None) == {LEG: AT_GOAL}  # no push


def test_the_kit_sized_legs_pinch():
    sources, parts, surface, reach = _desk(1.0)
    assert _blocked(sources, parts, TOP, np.eye(4), surface, reach, lambda: _legs_up(parts)) == {}


def test_make_task_skips_the_pinch_pass_for_the_life_size_desk(monkeypatch, life_size):
    sources, parts, surface, reach = life_size
    calls = []

    def no_placement(*args, squeeze=False, **kwargs):
        calls.append(squeeze)
        assert kwargs["pinchless"] == frozenset({LEG})  # the blocked leg tries no pinch
        raise PlacementError(f"pass {len(calls)} finds nothing")
        yield  # a generator, as the real one

    monkeypatch.setattr(assembly_placement, "_placements", no_placement)
    with pytest.raises(PlacementError) as error:
        list(place_assembly(sources, parts, TOP, np.eye(4), surface, [], reach, lambda: _legs_up(parts)))
    assert calls == [True]  # the squeeze pass alone
    assert str(error.value).startswith(f"part {LEG}: every pinch grasp proposal's open gripper hits")
    assert f"placed before it {AT_RELEASES}; " in str(error.value)  # the legs have removals
    assert str(error.value).endswith("with two-handed squeezes too: pass 1 finds nothing")


def test_the_removal_directions_are_computed_once_for_both_passes(monkeypatch, life_size):
    sources, parts, surface, reach = life_size
    asked, seen = [], []

    def removals():
        asked.append(True)
        return _legs_up(parts)

    def no_placement(*args, squeeze=False, **kwargs):
        seen.append(args[7]())  # each pass asks for the directions
        raise PlacementError("nothing")
        yield

    monkeypatch.setattr(assembly_placement, "_placements", no_placement)
    with pytest.raises(PlacementError):
        list(place_assembly(sources, parts, TOP, np.eye(4), surface, [], reach, removals))
    assert len(asked) == 1 and len(seen) == 1 and set(seen[0]) == set(_legs_up(parts))
