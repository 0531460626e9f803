"""make_task for a robot that drives: stations round the work surface, full-size furniture."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import WORLDS

from pr2_assembly.authoring.assembled_model import work_surface
from pr2_assembly.authoring.grasp_holds import Hold
from pr2_assembly.authoring.grasp_reach import ReachModel
from pr2_assembly.authoring.reach_checks import Obstruction
from pr2_assembly.authoring.station_reach import STATION_STANDOFF_M, StationReach
from pr2_assembly.authoring.task_making import _reach_model
from pr2_assembly.model import load_task
from pr2_assembly.robot.gripper import torso_pose


def _reach(world: str) -> StationReach:
    scene = load_task(WORLDS / world)
    surface, _ = work_surface(scene)
    return StationReach(torso_pose(scene), surface.lower, surface.upper, scene.workspace)


def _bases(reach: StationReach, x: float, y: float) -> set[tuple]:
    """(x, y, yaw) of the stations' bases (from their torso frames) for a part at (x, y)."""
    pose = np.eye(4)
    pose[:2, 3] = x, y
    bases = set()
    for torso_inv in reach.torsos(pose):
        torso = np.linalg.inv(torso_inv)
        yaw = np.arctan2(torso[1, 0], torso[0, 0])
        back = torso[:2, 3] + 0.05 * np.array([np.cos(yaw), np.sin(yaw)])  # torso is 5 cm back
        bases.add((round(back[0], 3), round(back[1], 3), round(yaw, 3)))
    return bases


def test_stations_stand_square_to_the_edges_a_part_is_near():
    reach = _reach("island_table")  # table x 0.35..1.25, y -0.7..0.7, floor all round
    front = _bases(reach, 0.45, 0.0)
    assert (round(0.35 - STATION_STANDOFF_M, 3), 0.0, 0.0) in front
    assert {yaw for *_xy, yaw in front} == {0.0}  # the back and the ends are too far
    corner = {yaw for *_xy, yaw in _bases(reach, 1.15, 0.6)}
    assert corner == {round(np.pi, 3), round(-np.pi / 2, 3)}  # the back edge and the left end
    middle = {yaw for *_xy, yaw in _bases(reach, 0.8, 0.0)}
    assert middle == {0.0, round(np.pi, 3)}  # 0.45 m from the front and the back, 0.7 from the ends


def test_stations_keep_the_base_inside_the_workspace():
    reach = _reach("wide_table")  # the table's back edge is 0.15 m from the workspace's
    assert {yaw for *_xy, yaw in _bases(reach, 0.8, 0.0)} == {0.0}  # no station behind it


@pytest.mark.parametrize("model", ["side_table_full", "coffee_table_full"])
def test_the_far_legs_of_a_full_size_table_are_reached_only_by_walking_round(model):
    task = load_task(WORLDS / f"kit_{model}")
    scene = load_task(WORLDS / "island_table")
    fixed = ReachModel(torso_pose(scene))
    walking = _reach("island_table")
    far = max((p for p in task.parts if p.needs_move), key=lambda p: p.goal[0, 3])
    holds = [Hold(((side, g),)) for g in far.grasps for side in ("right", "left") if g.arm in (side, "any")]
    assert not fixed.working(far.goal, holds, Obstruction())
    assert walking.working(far.goal, holds, Obstruction())
    assert task.surfaces and far.goal[0, 3] > 1.0  # 1 m from the robot's start


@pytest.mark.parametrize(("model", "top_m"), [("side_table_full", 0.55), ("coffee_table_full", 0.90)])
def test_the_full_size_models_are_full_size(model, top_m):
    task = load_task(WORLDS / f"kit_{model}")
    top = task.part("top")
    assert sorted(np.ptp(top.mesh.vertices, axis=0)) == pytest.approx([0.05, 0.55, top_m], abs=1e-6)
    legs = [p for p in task.parts if p.name.startswith("leg_")]
    assert len(legs) == 4 and all(max(np.ptp(p.mesh.vertices, axis=0)) == pytest.approx(0.40) for p in legs)


def test_a_nearer_station_is_taken_only_where_no_usual_one_works():
    """The base under the table's top: tried for a pose only when the 0.42 m standoff's
    stations reach none of its holds, so what they reached is laid out as before."""
    scene = load_task(WORLDS / "island_table")
    reach = _reach_model(scene, work_surface(scene)[0])  # make_task's, with the scene's obstacles
    leg = max(
        (p for p in load_task(WORLDS / "kit_side_table_full").parts if p.needs_move),
        key=lambda p: p.goal[0, 3],
    )
    holds = [Hold(((side, g),)) for g in leg.grasps for side in ("right", "left") if g.arm in (side, "any")]
    tiers_used = []
    for raised in (0.0, 0.4):  # in the island's middle, at its goal's height and 40 cm above it
        pose = leg.goal.copy()
        pose[:3, 3] = 0.8, 0.0, leg.goal[2, 3] + raised
        usual, nearer = reach.tiers(pose)
        from_usual = [h for h in holds if reach.holds(h, pose, Obstruction(), usual)]
        from_nearer = [h for h in holds if reach.holds(h, pose, Obstruction(), nearer)]
        assert reach.working(pose, holds, Obstruction()) == (from_usual or from_nearer)
        tiers_used.append((bool(from_usual), bool(from_nearer)))
    assert tiers_used == [(True, True), (False, True)]


def test_a_station_offers_one_nearer_standoff_even_where_the_usual_is_outside_the_room():
    scene = load_task(WORLDS / "island_table")
    surface = work_surface(scene)[0]
    reach = _reach_model(scene, surface)
    at_edge, facing = np.array([surface.lower[0], 0.0]), np.array([1.0, 0.0])
    both = reach._standoffs(at_edge, facing, 0.0, 0)
    assert both[0] == STATION_STANDOFF_M and len(both) == 2 and both[1] < STATION_STANDOFF_M
    reach.room = (at_edge - 0.36, at_edge + 0.36)  # the usual 0.42 m back is outside it
    assert reach._standoffs(at_edge, facing, 0.0, 0) == both[1:]
