"""make_task on several work surfaces (issue 28 item 4): a robot that drives lays each part at the
free place of any surface nearest its goal (:mod:`pr2_assembly.authoring.layout_surfaces`); the
assembly stays on the widest top, and a fixed base's layout (one surface) is the one it was."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from conftest import WORLDS

from pr2_assembly.authoring import make_task
from pr2_assembly.authoring.assembled_model import parts_surfaces, work_surface
from pr2_assembly.authoring.furniture_bench import files_root, furniture_bench_source
from pr2_assembly.authoring.layout_surfaces import (
    DISTANCE_BAND_M,
    facing_yaw,
    nearest_positions,
    station_turn,
)
from pr2_assembly.authoring.reach_report import free_picks, pick_account
from pr2_assembly.authoring.task_layout import (
    EDGE_MARGIN_M,
    GRID_M,
    Layout,
    candidate_positions,
    footprint,
    layout_positions,
    rotation,
)
from pr2_assembly.bench.bench_scale import write_table
from pr2_assembly.model import load_task
from pr2_assembly.model.geometry import rotation_angle
from pr2_assembly.model.ordering import banded
from pr2_assembly.scenes import write_bookcase_row_scene
from pr2_assembly.scenes.bookcase_row import island_and_parts_table


def test_a_fixed_base_has_one_surface_walked_front_row_first():
    scene = load_task(WORLDS / "table")
    surface, kept = work_surface(scene)
    assert parts_surfaces(scene, surface, kept) == ()
    goal = np.eye(4)
    goal[:2, 3] = (0.6, 0.25)
    positions, owners = layout_positions(Layout(surface), np.random.default_rng(5), goal)
    expected = candidate_positions(surface, np.random.default_rng(5), 0.25)
    assert np.array_equal(positions, expected) and not owners.any()  # the same points, same order


def test_the_further_surfaces_are_the_declared_tops_that_stay():
    two = load_task(WORLDS / "two_tables")
    surface, kept = work_surface(two)
    (side,) = parts_surfaces(two, surface, kept)  # the board rack stands on it, higher: not kept
    assert (surface.name, side.name) == ("work_table", "side_table")
    assert side.z == pytest.approx(surface.z) and side.scene is surface.scene
    assert np.allclose(side.lower, (0.35, -2.6), atol=1e-3) and np.allclose(
        side.upper, (1.05, -1.4), atol=1e-3
    )
    island = load_task(WORLDS / "island_table")
    assert parts_surfaces(island, *work_surface(island)) == ()  # one table: the layout as it was


def test_points_of_every_surface_come_nearest_the_goal_first():
    two = load_task(WORLDS / "two_tables")
    surface, kept = work_surface(two)
    surfaces = (surface, *parts_surfaces(two, surface, kept))
    toward = np.array([0.7, -1.2])  # between the tables, nearer the side table
    positions, owners = nearest_positions(surfaces, np.random.default_rng(0), toward, EDGE_MARGIN_M, GRID_M)
    bands = [banded(d, DISTANCE_BAND_M) for d in np.linalg.norm(positions - toward, axis=1)]
    assert bands == sorted(bands) and owners[0] == 1  # the side table's nearest points first
    for k, s in enumerate(surfaces):  # every grid point once, each on its own surface
        mine = positions[owners == k]
        assert len(mine) == len(candidate_positions(s, np.random.default_rng(0)))
        assert np.all(mine >= s.lower) and np.all(mine <= s.upper)
    again, _ = nearest_positions(surfaces, np.random.default_rng(0), toward, EDGE_MARGIN_M, GRID_M)
    other, _ = nearest_positions(surfaces, np.random.default_rng(1), toward, EDGE_MARGIN_M, GRID_M)
    assert np.array_equal(again, positions) and not np.array_equal(other, positions)  # seeded ties


def _made(tmp_path, length: float, room: float):
    """The bench's three-part table (a top, the base, and two legs) made with ``room`` m round
    it on bench scale's shelf scene: an island table ``length`` m long and a parts table as
    long across the aisle in front of it."""
    folder = island_and_parts_table(length, "two_surfaces").write(tmp_path / "scene")
    task, _ = make_task(
        write_table(3, tmp_path), tmp_path / "task", scene=folder, seed=0, assembly_room_m=room
    )
    return task, load_task(folder)


def _legs(task):
    return [p for p in task.parts if p.name.startswith("leg_")]


def _aisle_edge(scene) -> float:
    return next(s for s in scene.surfaces if s.name == "parts_table").upper[0]


def test_a_part_is_laid_on_the_island_when_its_free_end_is_nearer(tmp_path):
    task, scene = _made(tmp_path, 1.4, 0.3)  # 0.2 m strips free at the island's ends
    assert task.surfaces == scene.surfaces  # the base planner's stations face both tops
    for leg in _legs(task):
        assert task.surface_at(leg.initial[:3, 3]) == "work_table"
        _, _, z_min = footprint(leg.mesh, leg.initial)
        assert z_min == pytest.approx(0.6, abs=1e-4)  # on the top (the builder shrinks boxes 0.05 mm)
        across = leg.goal[0, 3] - _aisle_edge(scene)  # the nearest the parts table comes
        assert np.linalg.norm(leg.initial[:2, 3] - leg.goal[:2, 3]) < across


def test_a_part_is_laid_across_the_aisle_nearest_its_goal_when_the_island_is_full(tmp_path):
    task, scene = _made(tmp_path, 1.4, 0.45)  # the room covers the island: no leg fits on it
    assert task.surface_at(task.part("top").initial[:3, 3]) == "work_table"  # the base stays
    for leg in _legs(task):
        assert task.surface_at(leg.initial[:3, 3]) == "parts_table"
        _, _, z_min = footprint(leg.mesh, leg.initial)
        assert z_min == pytest.approx(0.6, abs=1e-4)
        assert leg.initial[0, 3] > _aisle_edge(scene) - 0.15  # at its edge on the aisle
        assert abs(leg.initial[1, 3] - leg.goal[1, 3]) < 0.2  # across the aisle from its goal
        # laid turned half round from its goal's orientation: picked facing the parts table and
        # placed facing the island, the robot turns that much, and the part is held alike
        turned = rotation("z", np.pi)[:3, :3] @ leg.goal[:3, :3]
        assert rotation_angle(leg.initial[:3, :3], turned) < np.pi / 8


def test_the_robot_turns_half_round_between_the_parts_table_and_the_island(tmp_path):
    scene = load_task(write_bookcase_row_scene(8, tmp_path))
    surface, kept = work_surface(scene)
    (parts_table,) = parts_surfaces(scene, surface, kept)
    goal = (surface.lower + surface.upper) / 2
    assert facing_yaw(parts_table, goal) == pytest.approx(np.pi)  # it picks facing -x
    assert facing_yaw(surface, (parts_table.lower + parts_table.upper) / 2) == 0.0  # places facing +x
    assert station_turn(surface, parts_table, goal) == pytest.approx(np.pi)


def test_a_part_is_laid_only_where_a_surface_is_declared(tmp_path):
    scene = island_and_parts_table(1.4, "half")
    far = scene.surfaces[-1]  # declare the parts table's far half only
    far["upper"] = [round(far["lower"][0] + 0.4, 6), far["upper"][1]]
    folder = scene.write(tmp_path / "scene")
    task, _ = make_task(
        write_table(3, tmp_path), tmp_path / "task", scene=folder, seed=0, assembly_room_m=0.45
    )
    loaded = load_task(folder)
    (cut,) = parts_surfaces(loaded, *work_surface(loaded))
    assert cut.upper[0] == pytest.approx(far["upper"][0])  # the obstacle's top cut to the declared
    declared = {s.name for s in loaded.surfaces}
    for part in task.parts:
        assert task.surface_at(part.initial[:3, 3]) in declared
    for leg in _legs(task):  # the island is full: on the declared half, inside its edge
        lo, hi, _ = footprint(leg.mesh, leg.initial)
        assert lo[0] >= far["lower"][0] and hi[0] <= far["upper"][0]


def test_a_layout_error_accounts_for_the_places_on_every_surface():
    two = load_task(WORLDS / "two_tables")
    surface, kept = work_surface(two)
    layout = Layout(surface, others=parts_surfaces(two, surface, kept))
    layout.taken.append((surface.lower - 0.1, surface.upper + 0.1))  # the work surface full
    rest = np.eye(4)
    rest[2, 3] = surface.z + 0.02
    option = (rest, np.array([-0.05, -0.05]), np.array([0.05, 0.05]), ["a hold"], 1.0)
    picks = free_picks([option], layout, 5)
    assert len(picks) == 5  # not "no free place": the side table has room
    for pick, holds in picks:
        assert two.surface_at(pick[:3, 3]) == "side_table" and holds == ["a hold"]
        assert pick[2, 3] == pytest.approx(layout.others[0].z + 0.02)
    layout.taken.append((layout.others[0].lower - 0.1, layout.others[0].upper + 0.1))
    assert free_picks([option], layout, 5) == []
    account = pick_account([option], layout, None, [])
    assert account == "no free place on work_table or side_table fits any of its resting poses"


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_the_robot_turns_a_quarter_between_tables_at_right_angles(side):
    work = SimpleNamespace(lower=np.array([-0.5, -0.5]), upper=np.array([0.5, 0.5]))
    # a parts table east of the island and beyond its north (side 1) or south (-1) end
    ys = sorted((side * 1.5, side * 2.5))
    parts_table = SimpleNamespace(lower=np.array([1.0, ys[0]]), upper=np.array([2.0, ys[1]]))
    goal = np.array([-0.4, side * 0.4])  # west of the parts table more than off its end
    pick_yaw = facing_yaw(parts_table, goal)
    place_yaw = facing_yaw(work, (parts_table.lower + parts_table.upper) / 2)
    assert (pick_yaw, place_yaw) == pytest.approx((0.0, -side * np.pi / 2))  # +x, then the end
    turn = station_turn(work, parts_table, goal)
    assert turn == pytest.approx(side * np.pi / 2)
    # laid turned by it, the part is held in the base at the pick as at its goal
    goal_pose = rotation("z", 0.3)
    held_at_pick = rotation("z", -pick_yaw) @ rotation("z", turn) @ goal_pose
    held_at_goal = rotation("z", -place_yaw) @ goal_pose
    assert np.allclose(held_at_pick, held_at_goal, atol=1e-9)


RECORDED_ON_TABLE = {  # make_task's laid poses on worlds/table at main 3caecfb (before shelffix)
    "top": [[0, 1, 0, 0.59005], [1, 0, 0, 0.0], [0, 0, -1, 0.61245]],
    "leg_1": [[0, 1, 0, 0.38505], [1, 0, 0, -0.39495], [0, 0, -1, 0.72495]],
    "leg_2": [[0, 1, 0, 0.38505], [1, 0, 0, 0.38505], [0, 0, -1, 0.72495]],
}


def test_a_fixed_base_lays_the_table_out_as_before_several_surfaces(tmp_path):
    task, _ = make_task(write_table(3, tmp_path), tmp_path / "task", scene=WORLDS / "table", seed=0)
    laid = {p.name: p.initial[:3] for p in task.parts}
    assert sorted(laid) == sorted(RECORDED_ON_TABLE)
    for name, rows in RECORDED_ON_TABLE.items():
        assert np.allclose(laid[name], rows, atol=1e-6), name


@pytest.mark.skipif(
    not (files_root() / "furniture_bench" / "config.py").is_file(),
    reason="FurnitureBench files not fetched (make setup)",
)
def test_real_furniture_bench_legs_go_to_the_side_table_when_the_work_table_is_full(tmp_path):
    """FurnitureBench's square table (its meshes, written by others) on worlds/two_tables, the
    assembly's room covering the work table: the top stays on it, every threaded leg is laid on
    the side table, at its top, on the edge nearest its goal, and turned by the robot's turn
    between the two tables, and the task written is one task planning orders (make_task
    checks it before writing)."""
    scene = load_task(WORLDS / "two_tables")
    surface, kept = work_surface(scene)
    (side,) = parts_surfaces(scene, surface, kept)
    task, _ = make_task(
        furniture_bench_source("square_table"),
        tmp_path / "sq",
        scene=WORLDS / "two_tables",
        assembly_room_m=0.6,
    )
    assert task.surface_at(task.part("square_table_top").initial[:3, 3]) == "work_table"
    legs = [p for p in task.parts if p.name != "square_table_top"]
    assert len(legs) == 4
    for leg in legs:
        assert task.surface_at(leg.initial[:3, 3]) == side.name == "side_table"
        _, _, z_min = footprint(leg.mesh, leg.initial)
        assert z_min == pytest.approx(side.z, abs=1e-4)
        assert leg.initial[1, 3] > side.upper[1] - 0.15  # on the edge toward the work table
        turn = station_turn(surface, side, leg.goal[:2, 3])
        turned = rotation("z", turn)[:3, :3] @ leg.goal[:3, :3]
        assert rotation_angle(leg.initial[:3, :3], turned) < np.pi / 8
