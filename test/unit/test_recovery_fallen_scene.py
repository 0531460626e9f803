"""A recovery's grasps for a fallen part are screened against the scene where it lies (issue 26):
real states recorded where ``bench recover``'s slips left kit_chair's seat lying flat on the
table, overhanging its front edge, and a kit_side_table leg on its side."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import trimesh
from conftest import WORLDS

from pr2_assembly.arm_planning import scene_clearance
from pr2_assembly.model import load_task
from pr2_assembly.model.collision import CollisionBody
from pr2_assembly.pipeline import parking, regrasp, stations

STATES = json.loads((Path(__file__).parent / "data" / "recover_states.json").read_text())


def _state(key: str, part: str):
    """(part, where it lies, the recovery's task with every part where it lies)."""
    state = STATES[key]
    task = load_task(WORLDS / state["world"])
    poses = {k: np.array(v) for k, v in state["poses"].items()}
    return task.part(part), poses[part], stations.station_task(task, task.robot, poses)


def _hits(world, part, grasps, lying) -> list:
    return [g.name for g in grasps if scene_clearance(world, part.name, g, [("where it lies", lying)])]


def test_a_board_lying_flat_keeps_only_the_pinches_over_the_tables_edge():
    seat, lying, current = _state("kit_chair slip@2 seed 1", "seat")
    world = regrasp.scene_world(current, "seat")
    unscreened = regrasp.fallen_grasps(seat, lying, seat.initial, seed=0)
    assert len(_hits(world, seat, unscreened, lying)) > len(unscreened) // 2  # jaws in the table
    kept = regrasp.fallen_grasps(seat, lying, seat.initial, seed=0, world=world)
    assert 0 < len(kept) <= regrasp.FALLEN_GRASPS and not _hits(world, seat, kept, lying)
    table = next(o for o in current.obstacles if o.name == "work_table")
    edge = float(trimesh.transform_points(table.mesh.vertices, table.pose)[:, 0].min())
    for grasp in kept:  # the lower jaw can only go under the part where it overhangs the edge
        assert (lying @ grasp.tool_in_part)[0, 3] < edge
    assert [g.name for g in kept] == [f"{regrasp.FALLEN_PREFIX}_{k}" for k in range(len(kept))]


def test_an_open_leg_on_its_side_is_grasped_on_its_hull_over_the_table_and_reached_at_its_goal():
    leg, lying, current = _state("kit_side_table slip@4 seed 0", "leg_4")
    assert not leg.mesh.is_watertight  # leg_4.stl has no triangle on one long side
    world = regrasp.scene_world(current, "leg_4")
    kept = regrasp.fallen_grasps(leg, lying, leg.initial, seed=0, world=world, reach=(current, leg.goal))
    assert kept and not _hits(world, leg, kept, lying)  # the open mesh alone gave none
    assert regrasp.one_arm_reaches(current, kept[0], [lying, leg.goal])
    grown = regrasp.with_fallen_grasps(current, "leg_4", lying, leg.initial, seed=0, goal=leg.goal)
    assert [g.name for g in grown.part("leg_4").grasps[-len(kept) :]] == [g.name for g in kept]
    table = next(o for o in current.obstacles if o.name == "work_table")
    top = float(trimesh.transform_points(table.mesh.vertices, table.pose)[:, 2].max())
    for grasp in kept:  # the fingertips end over the table
        tool = lying @ grasp.tool_in_part
        assert tool[2, 0] < 0.05 and grasp.width < 0.03  # never from below; across its width
        assert tool[2, 3] + regrasp.FINGERTIP_REACH_M * tool[2, 0] > top


def test_the_scene_has_the_obstacles_and_the_other_parts_where_they_lie():
    *_, current = _state("kit_chair slip@2 seed 1", "seat")
    world = regrasp.scene_world(current, "seat")
    expected = {o.name for o in current.obstacles} | {p.name for p in current.parts} - {"seat"}
    assert set(world.names) == expected
    frame = next(p for p in current.parts if p.name == "frame_right")
    np.testing.assert_allclose(world.body("frame_right").pose, frame.initial)


def test_a_board_lying_flat_is_set_down_over_the_rim_nearest_the_robot():
    seat, lying, current = _state("kit_chair slip@2 seed 1", "seat")
    spot = regrasp.free_spot(current, "seat", lying, seat.goal)
    assert spot is not None
    np.testing.assert_allclose(spot[:3, :3], seat.goal[:3, :3])  # turned as at its goal
    points = trimesh.transform_points(seat.mesh.vertices, spot)
    surface = parking.surface_lot(current)
    assert points[:, 0].min() == pytest.approx(surface.lower[0] - regrasp.OVERHANG_M, abs=1e-6)
    assert points[:, 2].min() == pytest.approx(surface.z + regrasp.NEARER_LIFT_M, abs=1e-6)
    world = regrasp.scene_world(current, "seat")
    for other in current.parts:  # clear of where the others lie and of every goal
        world.add(f"goal of {other.name}", other.mesh, other.goal)
    assert not world.colliding_with(CollisionBody(seat.mesh, spot))
    assert abs(spot[1, 3] - lying[1, 3]) < 0.1  # along the rim, near where it lay
    kept = regrasp.fallen_grasps(seat, spot, seat.initial, seed=0, world=world)
    assert kept  # and there an edge pinch clears the table


def test_a_part_too_small_to_overhang_safely_gets_no_rim_spot():
    leg, lying, current = _state("kit_side_table slip@4 seed 0", "leg_4")
    depth = np.ptp((np.asarray(leg.mesh.vertices) @ leg.goal[:3, :3].T)[:, 0])
    assert depth < regrasp.RIM_DEPTH_SHARES * regrasp.OVERHANG_M  # a 24 mm leg standing
    assert regrasp.free_spot(current, "leg_4", lying, leg.goal) is None
