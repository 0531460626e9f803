"""The cabinet's doors on their hinge rods (issue 27): a door slides along its rod, out of the
open end, and is blocked into the body's walls, judged by the contact model on the real
FurnitureBench meshes. And the triangle depth that judges a slide: exact by the separating axis
theorem for a face parallel to the motion against one square to it, where FCL's EPA read the
slide itself as a contact deepening."""

from __future__ import annotations

import fcl
import numpy as np
import pytest
from fb_models import fb_on_table

from pr2_assembly.arm_planning import PUSHERS, push_grasp
from pr2_assembly.arm_planning.push_motion import EDGE_PUSHERS
from pr2_assembly.authoring.furniture_bench import files_root
from pr2_assembly.authoring.reach_checks import Obstruction
from pr2_assembly.model.contact_depth import deepest_pair, pair_depths, triangle_depth
from pr2_assembly.robot.arm_collision import gripper_shapes_in_tool
from pr2_assembly.task_planning.disassembly import AssemblyModel
from pr2_assembly.task_planning.overlap_clear import cleared_before
from pr2_assembly.task_planning.removal_order import disassemble
from pr2_assembly.task_planning.task_planner import heuristic_order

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
    assembled = fb_on_table("cabinet")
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
@pytest.mark.parametrize("door", DOORS)
def test_neither_door_lifts_off_its_rod(cabinet, door):
    """Lifted, a door's clip drives its wall into the rod: blocked by the body. The left door's
    listed crossing of the end wall (6.1 mm) does not let it through: lifted 6 mm it is clear of
    the wall, and the clip's 1.25 mm in its rod after 10 mm is judged by the 1 mm tolerance."""
    assert BODY in _blocked(cabinet, door, (0, 0, 1))


@pytest.mark.skipif(not FETCHED, reason="FurnitureBench files not fetched (make setup)")
def test_the_left_doors_listed_depth_holds_only_in_its_crossing(cabinet):
    part = cabinet.task.part(DOORS[0])
    up = cabinet._surface_check(part, np.array([0.0, 0.0, 1.0]))
    assert not up(BODY, 0.002)  # still in the crossing it starts in: the listed depth
    assert up(BODY, 0.010)  # out of it (clear at 6 mm), the clip in its rod: the tolerance


@pytest.mark.skipif(not FETCHED, reason="FurnitureBench files not fetched (make setup)")
def test_the_doors_go_in_along_their_rods_before_the_top_with_the_body_there(cabinet):
    """With the body (the base, at its goal from the start) taken out last, both doors leave
    along their rods after the top, so they go in along the rods, before the top caps them."""
    order, _ = heuristic_order(cabinet)
    result = disassemble(cabinet, order, last={BODY})
    removals = {name: tuple(np.round(cabinet.directions[name][k], 6)) for name, k in result.removals}
    names = [name for name, _ in result.removals]
    assert (names[0], names[-1]) == (TOP, BODY)
    for door in DOORS:
        assert removals[door] == ALONG_ROD


def test_a_sweep_leaves_its_listed_crossing_at_the_first_clear_step():
    depths = {0.002: 2.75e-3, 0.004: 0.75e-3, 0.006: 0.0, 0.008: 0.95e-3, 0.010: 1.25e-3}
    asked = []

    def clear(t):
        asked.append(t)
        return depths[t] <= 1e-3

    assert cleared_before(clear, 0.010)
    assert asked == [0.002, 0.004]  # the first clear step ends the search
    assert not cleared_before(clear, 0.004)  # before 4 mm it was still in the crossing
    assert not cleared_before(lambda t: False, 0.1)


@pytest.mark.skipif(not FETCHED, reason="FurnitureBench files not fetched (make setup)")
def test_the_left_door_overlap_is_its_pose_and_stays_while_it_slides(cabinet):
    """FurnitureBench's pose file seats the left door 4.75 mm lower on its rod than the right one
    (x -0.02275 against -0.0275 m): its underside crosses the body's end wall at the goal (listed
    at the loader's 6.1 mm); slid out along the rod the crossing measures 4.75 mm exactly, within
    the listed depth plus the tolerance, and pushed into the side wall it is deeper."""
    contacts = cabinet.task.contacts
    assert contacts.overlaps == ((BODY, DOORS[0], pytest.approx(6.1e-3)),)
    part = cabinet.task.part(DOORS[0])
    along = cabinet._surface_check(part, np.array(ALONG_ROD, float))
    assert not any(along(BODY, t) for t in (0.004, 0.02, 0.05, 0.09))
    sideways = cabinet._surface_check(part, np.array([1.0, 0.0, 0.0]))
    assert sideways(BODY, 0.03)


def _pusher_hits(model: AssemblyModel, door: str, pusher) -> bool:
    """Does the padded closed gripper of ``pusher`` (roll, lift, pitch[, inset]) behind ``door``
    at its goal, pushing it along its rod, hit the body (all that is there before it)?"""
    part, body = model.task.part(door), model.task.part(BODY)
    grasp = push_grasp(part, part.goal, -np.array(ALONG_ROD, float), *pusher)
    tool = part.goal @ grasp.tool_in_part
    posed = [(g, tool @ m) for g, m in _GRIPPER]
    gripper = [fcl.CollisionObject(g, fcl.Transform(m[:3, :3], m[:3, 3])) for g, m in posed]
    return Obstruction.of([(body.mesh, body.goal)]).hits(gripper)


_GRIPPER = gripper_shapes_in_tool(0.0)


@pytest.mark.skipif(not FETCHED, reason="FurnitureBench files not fetched (make setup)")
@pytest.mark.parametrize("door", DOORS)
def test_a_door_flush_with_the_end_wall_is_pushed_from_above_the_wall(cabinet, door):
    """At its goal a door's rear face (12.5 mm tall) is flush with the body's end wall, whose top
    is a few mm above the door's underside: every pusher on the face (its 5 mm padding) meets the
    wall; fingertips held 8 mm above the face's top (still on its upper 2 mm) pass over it."""
    assert all(_pusher_hits(cabinet, door, p) for p in PUSHERS)
    edge = [p for p in EDGE_PUSHERS if p[0] == 0.0 and p[3] == -0.008]
    assert edge and not _pusher_hits(cabinet, door, edge[0])
    part = cabinet.task.part(door)
    grasp = push_grasp(part, part.goal, -np.array(ALONG_ROD, float), *edge[0])
    tool_z = (part.goal @ grasp.tool_in_part)[2, 3]
    rear = part.mesh.vertices @ part.goal[:3, :3].T + part.goal[:3, 3]
    rear = rear[rear[:, 1] < rear[:, 1].min() + 0.003]
    assert tool_z == pytest.approx(rear[:, 2].max() + 0.008, abs=1e-6)
    assert tool_z - 0.01 < rear[:, 2].max()  # the 20 mm fingertips still cover the face's top
