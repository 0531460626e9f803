"""The cabinet's doors on their hinge rods (issue 27): a door slides along its rod, out of the
open end, and is blocked into the body's walls, judged by the contact model on the real
FurnitureBench meshes. And the triangle depth that judges a slide: exact by the separating axis
theorem for a face parallel to the motion against one square to it, where FCL's EPA read the
slide itself as a contact deepening."""

from __future__ import annotations

import numpy as np
import pytest

from pr2_assembly.authoring.furniture_bench import files_root, furniture_bench_source
from pr2_assembly.authoring.task_making import assembled_model
from pr2_assembly.model import load_task
from pr2_assembly.model.contact_depth import deepest_pair, pair_depths, triangle_depth
from pr2_assembly.task_planning.disassembly import AssemblyModel

FETCHED = (files_root() / "furniture_bench" / "config.py").is_file()
DOORS = ("cabinet_door_left", "cabinet_door_right")
BODY, TOP = "cabinet_body", "cabinet_top"
ALONG_ROD = (0, -1, 0)  # the body lies on its back; its rods run along y, open at the top's end

# Measured on the real cabinet: the left door's underside (z = 640.2 mm) and the body's end wall
# (y = -48.75 mm, 644.95 mm high) after the door slid 8 mm along its rod. FCL's EPA reported 8.0
# mm (growing 1 mm a mm of slide); the two separate by lowering the door 2.55 mm (mm below).
DOOR_FACE = np.array([[700.5625, 1.375, 646.45], [700.5625, -60.5, 640.2], [700.5625, -60.5, 646.45]])
END_WALL = np.array([[680.2495, -52.5, 643.888], [736.5005, -52.5, 643.888], [699.9375, -52.5, 644.95]])


def test_a_slide_is_measured_by_the_least_separating_translation():
    door, wall = DOOR_FACE[None] * 1e-3, END_WALL[None] * 1e-3
    assert triangle_depth(door[0], wall[0]) == pytest.approx(8e-3, abs=1e-4)  # EPA: the reach past it
    depth = float(pair_depths(door, wall)[0])
    assert depth == pytest.approx(2.562e-3, abs=1e-5)
    assert float(pair_depths(door - [0, 0, depth + 1e-7], wall)[0]) == 0.0  # moved by it: apart
    for slide in (0.0, 4e-3, 8e-3):  # along the rod: the same depth
        slid = door - [0, slide, 0]
        assert deepest_pair(slid, wall, along=(0, -1, 0)) == pytest.approx(depth, abs=1e-9)
    for other in ((0, 0, 1), (1, 1, 0)):  # the wall not square to the motion: EPA's depth, as before
        assert deepest_pair(door, wall, along=other) == pytest.approx(8e-3, abs=1e-4)


def test_no_translation_shorter_than_the_depth_separates_random_pairs():
    """The depth is a lower bound of every separating translation (sampled directions), and
    moving by it along its own axis separates: the least one."""
    rng = np.random.default_rng(7)
    tris_a = rng.uniform(-0.01, 0.01, (300, 3, 3))
    tris_b = tris_a.mean(axis=1, keepdims=True) + rng.uniform(-0.01, 0.01, (300, 3, 3))
    depths = pair_depths(tris_a, tris_b)
    crossing = np.flatnonzero(depths > 1e-6)
    assert len(crossing) > 50
    units = rng.normal(size=(400, 3))
    units /= np.linalg.norm(units, axis=1, keepdims=True)
    for k in crossing[:40]:
        on_a, on_b = tris_a[k] @ units.T, tris_b[k] @ units.T
        needed = np.minimum(on_a.max(0) - on_b.min(0), on_b.max(0) - on_a.min(0))
        assert needed.min() >= depths[k] - 1e-12


@pytest.fixture(scope="module")
def cabinet(tmp_path_factory):
    scene = load_task("worlds/table")
    assembled = assembled_model(furniture_bench_source("cabinet"), scene, None, "auto", 1e-3)
    return AssemblyModel(assembled.goal_task(tmp_path_factory.mktemp("cabinet") / "task")).build()


def _blocked(model: AssemblyModel, name: str, direction) -> set:
    k = next(i for i, d in enumerate(model.directions[name]) if np.allclose(d, direction))
    return set(model.block_parts[name][k]) | set(model.block_obstacles[name][k])


@pytest.mark.skipif(not FETCHED, reason="FurnitureBench files not fetched (make setup)")
@pytest.mark.parametrize("door", DOORS)
def test_a_door_slides_out_along_its_rod_and_not_into_the_walls(cabinet, door):
    assert _blocked(cabinet, door, ALONG_ROD) == {TOP}  # the body lets it go; the top caps the rod
    for wall in ((1, 0, 0), (-1, 0, 0), (0, 0, -1)):  # the side walls, the back
        assert BODY in _blocked(cabinet, door, wall)


@pytest.mark.skipif(not FETCHED, reason="FurnitureBench files not fetched (make setup)")
def test_the_right_door_does_not_lift_off_its_rod(cabinet):
    """Lifted, the right door's clip (centred on its rod) drives its wall into the rod: blocked
    by the body. (The left door is allowed the depth listed for its crossing of the end wall.)"""
    assert BODY in _blocked(cabinet, DOORS[1], (0, 0, 1))


@pytest.mark.skipif(not FETCHED, reason="FurnitureBench files not fetched (make setup)")
def test_the_left_door_overlap_is_its_pose_and_stays_while_it_slides(cabinet):
    """FurnitureBench's pose file seats the left door 4.75 mm lower on its rod than the right one
    (x -0.02275 against -0.0275 m): its underside crosses the body's end wall at the goal (listed
    at the loader's 6.1 mm); slid out along the rod the crossing measures 4.75 mm exactly, within
    the listed depth plus the tolerance, and pushed into the side wall it is deeper."""
    contacts = cabinet.task.contacts
    assert contacts.overlaps == ((BODY, DOORS[0], pytest.approx(6.1e-3)),)
    part = cabinet.task.part(DOORS[0])
    along = cabinet._surface_check(part, np.array(ALONG_ROD, float), {BODY: 6.1e-3})
    assert not any(along(BODY, t) for t in (0.004, 0.02, 0.05, 0.09))
    sideways = cabinet._surface_check(part, np.array([1.0, 0.0, 0.0]), {BODY: 6.1e-3})
    assert sideways(BODY, 0.03)
