"""The layout's two rules for ``bench scale``'s shelves (issue 28 item 4): a hold whose gripper
clearly hits the work surface's top is skipped only where the full check also finds the hit
(:mod:`pr2_assembly.authoring.grid_prune`), and on a robot that drives a part is not laid in the
approach of another (:mod:`pr2_assembly.authoring.approach_room`): the 4-board shelf's boards
stood 6 cm apart, where the layout's gripper at the grasp and the pre-grasp missed the
neighbour and the arm planner's whole gripper hit it."""

from __future__ import annotations

import dataclasses

import numpy as np
import trimesh
from conftest import WORLDS

from pr2_assembly.authoring.approach_room import approach_objects, driven_holds, in_the_way
from pr2_assembly.authoring.assembled_model import work_surface
from pr2_assembly.authoring.grasp_holds import Hold, single_holds
from pr2_assembly.authoring.grid_prune import SurfaceTop, doomed
from pr2_assembly.authoring.reach_checks import Obstruction
from pr2_assembly.authoring.station_reach import (
    STATION_CLOSER_M,
    STATION_EDGE_REACH_M,
    STATION_LATERALS_M,
    STATION_STANDOFF_M,
    StationReach,
)
from pr2_assembly.authoring.task_layout import Layout, on_surface, rotation
from pr2_assembly.base_planning import base_world
from pr2_assembly.model import Grasp, load_task
from pr2_assembly.model.collision import CollisionBody
from pr2_assembly.model.geometry import invert, pose_from_xyzrpy
from pr2_assembly.model.ordering import quantised
from pr2_assembly.model.shapes import decompose
from pr2_assembly.robot.base import planar_pose
from pr2_assembly.robot.gripper import torso_pose
from pr2_assembly.scenes import write_bookcase_row

STOOD_BOARD = [0.44505, 0.01505, 0.7489, np.pi / 2, 0.0, 0.0]  # where make_task stood shelf_2
SLANTED_GRASP = [-0.059343398, 0.001867794, 0.0, np.pi / 2, 0.0, -np.pi / 4]  # its first grasp


def _scene():
    scene = load_task(WORLDS / "island_table")
    surface, kept = work_surface(scene)
    reach = StationReach(torso_pose(scene), surface.lower, surface.upper, scene.workspace)
    return surface, [(o.mesh, o.pose) for o in kept], reach


def _grid(surface, step=0.05) -> np.ndarray:
    xs = np.arange(surface.lower[0], surface.upper[0] + 1e-9, step)
    ys = np.arange(surface.lower[1], surface.upper[1] + 1e-9, step)
    return np.array([(x, y) for x in xs for y in ys])


def test_a_skipped_hold_fails_the_full_gripper_check_there():
    surface, resting, reach = _scene()
    part = load_task(WORLDS / "bookshelf").part("shelf_1")
    flat = on_surface(part.mesh, np.eye(4), surface, (0.0, 0.0))  # lying flat, as at its goal
    holds = single_holds(part, flat, part.goal)[:6]
    positions = _grid(surface)
    (failing,) = doomed(reach, [(flat, None, None, holds, 1.0)], SurfaceTop.of(resting, surface.z), positions)
    assert failing.shape == (len(holds), len(positions))
    assert failing.any(axis=1).all()  # every grasp of a flat board from above closes under it
    assert not failing.all()  # not where the gripper's footprint leaves the table's top
    whole = Obstruction.of(resting)
    for h, p in zip(*np.nonzero(failing)):
        pick = flat.copy()
        pick[:2, 3] += positions[p]
        assert not reach._grippers_clear(holds[h], pick, whole, {})  # the check finds the hit too


def test_a_gripper_clear_of_the_top_is_never_skipped():
    surface, resting, reach = _scene()
    part = load_task(WORLDS / "bookshelf").part("shelf_1")
    stood = on_surface(part.mesh, rotation("x", np.pi / 2), surface, (0.0, 0.0))  # on its edge
    holds = [h for h in single_holds(part, stood, part.goal) if _from_above(h, stood)][:4]
    assert holds
    (failing,) = doomed(
        reach, [(stood, None, None, holds, 1.0)], SurfaceTop.of(resting, surface.z), _grid(surface)
    )
    assert not failing.any()


def _from_above(hold, pose) -> bool:
    return all((pose[:3, :3] @ g.tool_in_part[:3, 0])[2] < -0.6 for _, g in hold.grasps)


def test_the_surface_top_is_a_level_box_turned_about_z_only():
    surface, resting, _ = _scene()
    table = next(m for m, _ in resting if m.bounds[1][2] > 0.3)
    turned = rotation("z", np.radians(30.0))
    centre = np.array([0.8, 0.0, 0.0])
    turned[:3, 3] = centre
    top = SurfaceTop.of([(table, turned)], surface.z)
    assert top is not None
    inside = top.inside(
        np.array([[[0.8, 0.0], [0.9, 0.1], [0.7, -0.1], [0.8, 0.05]], [[0.8, 0.0]] * 3 + [[2.0, 0.0]]])
    )
    assert inside.tolist() == [True, False]
    tilted = rotation("x", np.radians(5.0))
    tilted[:3, 3] = centre
    assert SurfaceTop.of([(table, tilted)], surface.z) is None  # no longer a vertical prism
    assert SurfaceTop.of([(trimesh.creation.icosphere(), np.eye(4))], surface.z) is None


def _stood_boards(tmp_path, gap: float):
    """The row's board stood on its edge as make_task stood shelf_2, a second one ``gap`` m
    beside it (towards -y, where the slanted approach leans), and that grasp's hold."""
    mesh = trimesh.load(write_bookcase_row(4, tmp_path).parent / "meshes" / "shelf_b4.stl")
    pick = pose_from_xyzrpy(STOOD_BOARD)
    beside = pick.copy()
    beside[1, 3] -= gap
    grasp = Grasp("g0", "any", pose_from_xyzrpy(SLANTED_GRASP), 0.0149)
    return mesh, pick, beside, Hold((("left", grasp),))


def test_a_board_in_a_neighbours_approach_is_found_where_the_ends_miss_it(tmp_path):
    _, _, reach = _scene()
    mesh, pick, beside, hold = _stood_boards(tmp_path, 0.06)
    neighbour = Obstruction.of([(mesh, beside)])
    assert reach._grippers_clear(hold, pick, neighbour, {})  # the gripper at grasp and pre-grasp
    assert neighbour.hits(approach_objects(reach, pick, hold))  # the whole approach does not
    working, sweep = driven_holds(
        reach, CollisionBody(decompose(mesh)), pick, [hold], neighbour, Obstruction()
    )
    assert working == [] and sweep == []
    body = CollisionBody(decompose(mesh))
    assert in_the_way(body, beside, Obstruction.of_objects(approach_objects(reach, pick, hold)))


def test_a_board_farther_away_keeps_its_hold_and_the_approach_is_kept_clear(tmp_path):
    _, _, reach = _scene()
    mesh, pick, beside, hold = _stood_boards(tmp_path, 0.12)
    neighbour = Obstruction.of([(mesh, beside)])
    working, sweep = driven_holds(
        reach, CollisionBody(decompose(mesh)), pick, [hold], neighbour, Obstruction()
    )
    assert working == [hold] and len(sweep) > 10  # the approach in 1 cm steps
    body = CollisionBody(decompose(mesh))
    assert not in_the_way(body, beside, Obstruction.of_objects(sweep))
    nearer = beside.copy()
    nearer[1, 3] += 0.06  # where make_task stood the next board before
    assert in_the_way(body, nearer, Obstruction.of_objects(sweep))


def test_the_free_room_of_a_walk_is_free_at_every_position():
    surface, _, _ = _scene()
    layout = Layout(surface)
    rng = np.random.default_rng(5)
    for _ in range(12):  # rectangles taken here and there, some overlapping the edges' margin
        lo = rng.uniform(surface.lower, surface.upper - 0.2)
        layout.taken.append((lo, lo + rng.uniform(0.02, 0.2, 2)))
    positions = _grid(surface, 0.01)
    lo, hi = np.array([-0.07, -0.15]), np.array([0.07, 0.15])
    found = layout.free_at(lo, hi, positions)
    assert found.tolist() == [layout.free(lo + xy, hi + xy) for xy in positions]
    assert 0 < found.sum() < len(found)
    assert Layout(surface).free_at(lo, hi, positions).tolist() == [
        surface.holds(lo + p, hi + p) for p in positions
    ]


def _tiers_built(reach: StationReach, x: float, y: float) -> list[list[np.ndarray]]:
    """The station tiers at (x, y) built as before the edge stations were remembered."""
    edges = [
        (x - reach.lower[0], (reach.lower[0], y), 0.0),
        (reach.upper[0] - x, (reach.upper[0], y), np.pi),
        (y - reach.lower[1], (x, reach.lower[1]), np.pi / 2),
        (reach.upper[1] - y, (x, reach.upper[1]), -np.pi / 2),
    ]
    usual, nearer = [], []
    for distance, edge, yaw in sorted(edges, key=lambda e: quantised(e[0])):
        if distance > STATION_EDGE_REACH_M + STATION_STANDOFF_M - STATION_CLOSER_M[-1]:
            continue
        facing = np.array([np.cos(yaw), np.sin(yaw)])
        for lateral in STATION_LATERALS_M:
            at_edge = np.asarray(edge) + lateral * np.array([-facing[1], facing[0]])
            for k, lift in enumerate(reach._lifts):
                for standoff in reach._standoffs(at_edge, facing, yaw, k):
                    if distance <= STATION_EDGE_REACH_M + STATION_STANDOFF_M - standoff:
                        xy = at_edge - standoff * facing
                        tier = usual if standoff == STATION_STANDOFF_M else nearer
                        tier.append(invert(planar_pose(xy[0], xy[1], yaw) @ lift))
    return [usual, nearer]


def test_remembered_edge_stations_give_the_tiers_built_afresh():
    scene = load_task(WORLDS / "island_table")
    surface, _ = work_surface(scene)
    obstacles = base_world(dataclasses.replace(scene, parts=()), {})  # the nearer standoffs too
    reach = StationReach(torso_pose(scene), surface.lower, surface.upper, scene.workspace, obstacles)
    nearer = 0
    for x, y in _grid(surface, 0.04):
        remembered = reach._tiers_at(x, y)
        built = _tiers_built(reach, x, y)
        assert [len(t) for t in remembered] == [len(t) for t in built]
        assert all(np.array_equal(a, b) for r, b_ in zip(remembered, built) for a, b in zip(r, b_))
        nearer += len(built[1])
    assert nearer > 0  # stations under the table's top were among them
    assert len(reach._edge_cache) < 0.5 * len(_grid(surface, 0.04))  # a row's points share them
