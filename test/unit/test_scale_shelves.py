"""``bench scale``'s shelves: a row of bookcases within reach on an island table that holds it."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
import yaml

from pr2_assembly.authoring.assembled_source import read_source
from pr2_assembly.bench.bench_task import write_shelf
from pr2_assembly.model import load_task
from pr2_assembly.model.geometry import pose_from_xyzrpy, transform_points
from pr2_assembly.scenes import bookcase_row as scale_shelves
from pr2_assembly.scenes import mobile


@pytest.mark.parametrize(("n", "shares"), [(2, [2]), (4, [4]), (8, [4, 4]), (10, [4, 3, 3]), (32, [4] * 8)])
def test_boards_are_shared_out_evenly_among_bookcases_within_reach(n, shares):
    assert scale_shelves.cases(n) == shares
    assert scale_shelves.parts(n) == n + 1 + 3 * len(shares)


@pytest.mark.parametrize("n", [2, 4])
def test_one_bookcase_is_the_bench_task_shelf(tmp_path, n):
    row = {p.name: p for p in read_source(scale_shelves.write_assembled(n, tmp_path / "row"))}
    folder = write_shelf(n, tmp_path / "one")
    task = yaml.safe_load((folder / "task.yaml").read_text())["parts"]
    assert set(row) == {entry["name"] for entry in task}
    for entry in task:  # each part's mesh at its goal, as the shelf of bench task has it
        theirs = transform_points(
            pose_from_xyzrpy(entry["goal"]), trimesh.load(folder / entry["mesh"]).vertices
        )
        mine = row[entry["name"]].world_mesh(np.eye(4)).vertices
        assert np.allclose(np.sort(mine, axis=0), np.sort(theirs, axis=0), atol=1e-6), entry["name"]


def test_a_row_stands_side_by_side_no_taller_than_one_bookcase(tmp_path):
    parts = read_source(scale_shelves.write_assembled(8, tmp_path))
    names = [p.name for p in parts]
    assert len(names) == len(set(names)) == 15
    assert {f"shelf_{k}" for k in range(1, 9)} | {"bottom", "top_1", "top_2", "side_left_2"} <= set(names)
    bounds = {p.name: p.world_mesh(np.eye(4)).bounds for p in parts}
    one = read_source(scale_shelves.write_assembled(4, tmp_path / "one"))
    top = max(p.world_mesh(np.eye(4)).bounds[1][2] for p in one)
    assert max(b[1][2] for b in bounds.values()) == pytest.approx(top)  # as tall as one bookcase
    first = [n for n in names if n.endswith("_1") or n in {f"shelf_{k}" for k in range(1, 5)}]
    second = [n for n in names if n not in first and n != "bottom"]
    spans = [b[:, 1] for b in bounds.values()]
    assert bounds["bottom"][0][1] == pytest.approx(min(lo for lo, _ in spans))  # one plinth
    assert bounds["bottom"][1][1] == pytest.approx(max(hi for _, hi in spans))  # under the row
    gap = min(bounds[b][0][1] for b in second) - max(bounds[a][1][1] for a in first)
    assert gap == pytest.approx(scale_shelves.CASE_GAP_M, abs=1e-3)  # apart, not touching


def test_the_scene_grows_with_the_row_and_its_room(tmp_path):
    row = scale_shelves.case_pitch() + 2.0 * scale_shelves.ROW_ROOM_M  # one bookcase, room each end
    assert scale_shelves.table_length(4) >= row
    assert scale_shelves.table_length(2) >= mobile.ISLAND_SIZE_M[1]
    scene = load_task(scale_shelves.write_scene(32, tmp_path))
    island, parts_table = scene.surfaces
    for surface in (island, parts_table):  # both as long as the row and its room
        length = surface.upper[1] - surface.lower[1]
        assert (
            length == pytest.approx(scale_shelves.table_length(32))
            and length > 8 * scale_shelves.case_pitch()
        )
        assert (
            scene.workspace[0][1] < surface.lower[1] - 1.0 and scene.workspace[1][1] > surface.upper[1] + 1.0
        )
    assert island.lower[0] - parts_table.upper[0] == pytest.approx(scale_shelves.AISLE_M)
    assert scene.workspace[0][0] < parts_table.lower[0] - 1.0  # floor behind the parts table too
    depths = [s.upper[0] - s.lower[0] for s in (island, parts_table)]
    assert depths[0] > depths[1]  # the island is the widest top: the row stands there


def test_the_robot_starts_in_the_aisle_clear_of_both_tables(tmp_path):
    from pr2_assembly.base_planning import RobotBody, base_world

    scene = load_task(scale_shelves.write_scene(8, tmp_path))
    body = RobotBody(scene.robot.torso_height, 0.05).set_pose(scene.robot.base_pose)
    assert not body.collides(base_world(scene, {}))  # 5 cm clear of the floor's tables
