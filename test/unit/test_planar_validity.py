"""PlanarValidity answers as the collision query even where FCL's box-box distance reads too far
(flexible-collision-library/fcl#508): a free neighbourhood is remembered only once a grown body
is proven free there, and the grown body (triangle pieces by their bounding boxes) holds every
point near the body."""

from __future__ import annotations

import fcl
import numpy as np
import pytest
import trimesh

from pr2_assembly.base_planning import base_planner
from pr2_assembly.base_planning.robot_body import PlanarValidity, RobotBody
from pr2_assembly.model.collision import CollisionWorld
from pr2_assembly.robot.base import planar_pose

BOARD_M = np.array([0.0149, 0.1399, 0.2979])  # a tall-shelf board (x thin, y wide, z tall)
HELD_IN_BASE = np.array([[1.0, 0, 0, 0.75], [0, 1, 0, 0], [0, 0, 1, 0.9], [0, 0, 0, 1]])  # out in front


def _beside(held_m, standing_m, gap_m: float) -> CollisionWorld:
    """A box of ``standing_m`` extents gap_m beside (+y) the held box of ``held_m`` extents."""
    pose = HELD_IN_BASE.copy()
    pose[1, 3] = (held_m[1] + standing_m[1]) / 2 + gap_m
    world = CollisionWorld()
    world.add("box", trimesh.creation.box(extents=standing_m), pose)
    return world


def _sideways_answers(body: RobotBody, world: CollisionWorld, up_to_m: float):
    """(PlanarValidity's, the collision query's) answers driving +y in 1 mm steps."""
    steps = np.arange(0.0, up_to_m, 0.001)
    truth = [not body.set_pose(planar_pose(0.0, dy, 0.0)).collides(world) for dy in steps]
    valid = PlanarValidity(body, world)
    return [valid(0.0, dy, 0.0) for dy in steps], truth


def test_a_board_read_three_times_too_far_is_not_driven_into():
    # FCL reads this 5 mm gap as 15.7 mm: the old check accepted poses up to 9 mm inside the board
    board = trimesh.creation.box(extents=BOARD_M)
    body, world = RobotBody(0.2, 0.0, None, (board, HELD_IN_BASE)), _beside(BOARD_M, BOARD_M, 0.005)
    # (python-fcl 0.7.0.11 measures 15.7 mm here; not asserted, so a fixed FCL still passes)
    answers, truth = _sideways_answers(body, world, 0.015)
    assert answers == truth
    assert truth[:5] == [True] * 5 and not any(truth[6:])  # free until the 5 mm gap closes


@pytest.mark.parametrize("padding", [base_planner.HELD_CLEARANCE_M, base_planner.DRIVE_CLEARANCE_M])
def test_drives_at_random_boxes_answer_as_the_collision_query(padding):
    rng = np.random.default_rng(3)
    for k in range(12):
        held_m = rng.uniform(0.02, 0.3, 3)
        held_m[0] = min(held_m[0], 0.15)
        standing_m = rng.uniform(0.02, 0.6, 3)
        if k % 2:
            standing_m[2] = held_m[2] + 2 * padding  # equal (padded) heights read wrong most often
        gap = padding + rng.uniform(0.005, 0.12)  # the padded body starts free
        mesh = trimesh.creation.box(extents=held_m)
        body = RobotBody(0.2, padding, None, (mesh, HELD_IN_BASE))
        answers, truth = _sideways_answers(body, _beside(held_m, standing_m, gap), gap + 0.05)
        assert answers == truth, f"box {k}"
        assert truth[0] and not truth[-1]  # each drive meets free and colliding poses


_DIRECTIONS = np.array([[np.cos(a), np.sin(a), 0.0] for a in np.linspace(0, 2 * np.pi, 8, endpoint=False)])


def _corner_points(geometry, pose: np.ndarray) -> np.ndarray:
    """Extreme points (N, 3) in the world of an FCL primitive at ``pose`` (4, 4)."""
    if isinstance(geometry, fcl.Box):
        half = np.asarray(geometry.side) / 2
        local = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)]) * half
    elif isinstance(geometry, fcl.Cylinder):
        angles = np.linspace(0, 2 * np.pi, 12, endpoint=False)
        rim = np.c_[np.cos(angles), np.sin(angles)] * geometry.radius
        local = np.vstack([np.c_[rim, np.full(12, z)] for z in (-geometry.lz / 2, geometry.lz / 2)])
    else:
        local = np.vstack([np.eye(3), -np.eye(3)]) * geometry.radius
    return local @ pose[:3, :3].T + pose[:3, 3]


def _inside(body: RobotBody, point: np.ndarray) -> bool:
    """Does ``body`` (placed) hold ``point`` (3,)? A 0.1 mm sphere there touches it."""
    probe = fcl.CollisionObject(fcl.Sphere(1e-4), fcl.Transform(point))
    data = fcl.CollisionData(fcl.CollisionRequest(), fcl.CollisionResult())
    body.manager.collide(probe, data, fcl.defaultCollisionCallback)
    return bool(data.result.is_collision)


@pytest.mark.parametrize("radius", [0.005, 0.04])
def test_a_grown_body_holds_every_point_near_the_body(radius):
    board = trimesh.creation.box(extents=BOARD_M)
    arms = {"left": (np.array([0.3, 0.2, 0.5, -1.2, 0.4, -0.6, 0.2]), 0.04)}
    body = RobotBody(0.25, 0.03, arms, (board, HELD_IN_BASE @ planar_pose(0.0, 0.0, 0.5)))
    pose = planar_pose(0.4, -0.3, 1.1)
    body.set_pose(pose)
    grown = body.grown(radius).set_pose(pose)
    moved = 0.98 * radius * _DIRECTIONS  # horizontal moves short of the radius
    for geometry, offset in zip(body.geometries, body._offsets):
        for corner in _corner_points(geometry, pose @ offset):
            assert all(_inside(grown, corner + step) for step in moved)
    # and no looser than asked: just past the grown base box's front face is outside it
    front = pose @ np.array([body.geometries[0].side[0] / 2 + radius + 2e-3, 0.0, 0.1, 1.0])
    assert not _inside(grown, front[:3]) and _inside(grown, front[:3] - 4e-3 * pose[:3, 0])


def _sheet() -> trimesh.Trimesh:
    """A flat, turned 0.1 m square of two triangles (a raw triangle piece)."""
    corners = np.array([[0, 0, 0], [0.1, 0, 0], [0.1, 0.1, 0], [0, 0.1, 0.0]])
    sheet = trimesh.Trimesh(corners, [[0, 1, 2], [0, 2, 3]], process=False)
    return sheet.apply_transform(trimesh.transformations.rotation_matrix(0.7, [1, 1, 0]))


@pytest.mark.parametrize("shape", ["ball", "sheet"])
def test_a_grown_body_holds_its_triangle_pieces_moved(shape):
    held = trimesh.creation.icosphere(subdivisions=2, radius=0.08) if shape == "ball" else _sheet()
    body = RobotBody(0.2, 0.0, None, (held, HELD_IN_BASE))
    assert isinstance(body.geometries[-1], fcl.BVHModel)  # one convex or raw triangle piece
    pose = planar_pose(0.4, -0.3, 1.1)
    grown = body.grown(0.02).set_pose(pose)
    in_world = pose @ HELD_IN_BASE
    for vertex in held.vertices @ in_world[:3, :3].T + in_world[:3, 3]:
        assert all(_inside(grown, vertex + step) for step in 0.98 * 0.02 * _DIRECTIONS)


def test_a_body_with_triangle_pieces_answers_as_the_collision_query():
    ball = trimesh.creation.icosphere(subdivisions=2, radius=0.08)
    body = RobotBody(0.2, 0.0, None, (ball, HELD_IN_BASE))
    world = _beside(np.full(3, 0.16), BOARD_M, 0.03)
    answers, truth = _sideways_answers(body, world, 0.06)
    assert answers == truth
    assert truth[0] and not truth[-1]  # free, then into the board


def test_remembered_poses_spare_queries_with_and_without_triangle_pieces():
    ball = trimesh.creation.icosphere(subdivisions=2, radius=0.08)
    board = trimesh.creation.box(extents=BOARD_M)
    for held in (ball, board):
        body = RobotBody(0.2, 0.0, None, (held, HELD_IN_BASE))
        valid = PlanarValidity(body, _beside(np.full(3, 0.16), BOARD_M, 0.12))
        assert all(valid(0.0, dy, 0.0) for dy in np.arange(0.0, 0.1, 0.001))
        assert valid.measured < 0.5 * valid.queries, valid.measured  # most answered from memory


def _answers(body: RobotBody, world: CollisionWorld, poses: list):
    """(PlanarValidity's answers, the collision query's, the validity) at planar ``poses``
    ((x, y, yaw), ...), in order."""
    truth = [not body.set_pose(planar_pose(*p)).collides(world) for p in poses]
    valid = PlanarValidity(body, world)
    return [valid(*p) for p in poses], truth, valid


@pytest.mark.parametrize("padding", [base_planner.HELD_CLEARANCE_M, base_planner.DRIVE_CLEARANCE_M])
def test_turning_drives_at_random_boxes_answer_as_the_collision_query(padding):
    """The drives above keep yaw 0: here the base turns as it goes (up to 0.5 rad a metre, from
    a turned start), so the neighbourhoods are proven with a yaw's share (reach x |dyaw|)."""
    rng = np.random.default_rng(5)
    for k in range(8):
        held_m = rng.uniform(0.02, 0.3, 3)
        held_m[0] = min(held_m[0], 0.15)
        standing_m = rng.uniform(0.05, 0.6, 3)
        standing_m[2] = held_m[2] + 2 * padding if k % 2 else standing_m[2]
        mesh = trimesh.creation.box(extents=held_m)
        body = RobotBody(0.2, padding, None, (mesh, HELD_IN_BASE))
        yaw0, rate = rng.uniform(-np.pi, np.pi), rng.uniform(-0.5, 0.5)
        world = CollisionWorld()  # a box ahead of the held one at the start, square to the drive
        ahead = planar_pose(0.0, 0.0, yaw0) @ HELD_IN_BASE
        ahead[:3, 3] += ahead[:3, 0] * ((held_m[0] + standing_m[0]) / 2 + padding + rng.uniform(0.01, 0.08))
        world.add("box", trimesh.creation.box(extents=standing_m), ahead)
        heading = planar_pose(0.0, 0.0, yaw0)[:2, 0]  # drive along the start's forward axis
        xs = np.arange(0.0, 0.2, 0.001)
        answers, truth, valid = _answers(
            body, world, [(x * heading[0], x * heading[1], yaw0 + rate * x) for x in xs]
        )
        assert answers == truth, f"box {k}"
        assert truth[0] and not truth[-1]  # each drive meets free and colliding poses
        assert valid.measured < valid.queries  # some answered from a proven neighbourhood


TABLE_M = np.array([0.6, 1.0, 0.04])
FLAT_M = np.array([0.2, 0.3, 0.02])  # a flat board carried level


def _table_ahead(ahead_m: float, below_m: float) -> CollisionWorld:
    """A table whose near edge is ``ahead_m`` in front of the held flat board and whose top is
    ``below_m`` under its bottom face."""
    pose = np.eye(4)
    pose[:3, 3] = HELD_IN_BASE[:3, 3] + [(FLAT_M[0] + TABLE_M[0]) / 2 + ahead_m, 0.0, 0.0]
    pose[2, 3] -= (FLAT_M[2] + TABLE_M[2]) / 2 + below_m
    world = CollisionWorld()
    world.add("table", trimesh.creation.box(extents=TABLE_M), pose)
    return world


def test_a_board_carried_just_above_a_table_edge_proves_its_neighbourhood():
    """Grown in z too, a body 4.5 mm above a table's top and 4.5 mm short of its edge (6.4 mm
    clear) reached the table at the 5 mm radius and fell back to the exact query; a planar
    move cannot lower the board, so the grown body keeps the board's bottom and is free."""
    body = RobotBody(0.2, 0.0, None, (trimesh.creation.box(extents=FLAT_M), HELD_IN_BASE))
    world = _table_ahead(0.0045, 0.0045)
    pose = planar_pose(0.0, 0.0, 0.0)
    assert not body.set_pose(pose).collides(world)
    assert PlanarValidity(body, world)._proven_radius(pose) == 0.005
    grown = body.grown(0.005).set_pose(pose)
    up, ahead = np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0])
    bottom = HELD_IN_BASE[:3, 3] - FLAT_M[2] / 2 * up
    assert _inside(grown, bottom + 1e-3 * up) and not _inside(grown, bottom - 1e-3 * up)
    edge = HELD_IN_BASE[:3, 3] + FLAT_M[0] / 2 * ahead
    assert _inside(grown, edge + 0.0049 * ahead)  # sideways it grows the whole radius
    # every upright box (the base, the torso, the board) keeps its height, grows its sides
    upright = [
        (g.side, grown.geometries[k].side)
        for k, g in enumerate(body.geometries)
        if isinstance(g, fcl.Box) and np.allclose(np.abs(body._offsets[k][2, :3]), [0, 0, 1])
    ]
    assert len(upright) >= 3
    sideways = np.array([0.01, 0.01, 0.0])  # twice the radius in x and y, nothing in z
    assert all(np.allclose(new, np.asarray(old) + sideways) for old, new in upright)


def test_a_board_driven_turning_over_a_table_answers_as_the_collision_query():
    """The board carried 4.5 mm above the top, driven over the table's edge while turning."""
    body = RobotBody(0.2, 0.0, None, (trimesh.creation.box(extents=FLAT_M), HELD_IN_BASE))
    poses = [(x, 0.2 * x, 0.5 * x) for x in np.arange(0.0, 0.15, 0.001)]  # turning 0.5 rad a metre
    answers, truth, valid = _answers(body, _table_ahead(0.05, 0.0045), poses)
    assert answers == truth and all(truth)  # above the top all the way: free
    assert valid.measured < valid.queries
    low = _table_ahead(0.05, -0.005)  # the top 5 mm above the board's bottom: the edge stops it
    answers, truth, _ = _answers(body, low, poses)
    assert answers == truth and truth[0] and not truth[-1]
