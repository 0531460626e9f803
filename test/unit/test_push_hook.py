"""The downward fingertips of a pull meet the part's rear face where they reach it, not the
plane of its farthest point (``arm_planning.push_hook.rear_support``), on boards that are no
box: one cut at a slant behind, and a round one pushed off its centre line."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
import trimesh

from pr2_assembly.arm_planning import hook_grasp
from pr2_assembly.arm_planning.push_hook import CLEAR_M, fingertip_corners, rear_support
from pr2_assembly.model.collision import CollisionBody, min_distance

THICK_M = 0.016
AT = np.eye(4)  # the board's pose: on a table at z 0.6
AT[:3, 3] = [0.5, 0.0, 0.6]
ALONG_X = np.array([1.0, 0.0, 0.0])


def touching(tips: np.ndarray, mesh, pose: np.ndarray, direction: np.ndarray) -> bool:
    """True when the fingertip corners' hull (world, (N, 3)) touches the mesh at ``pose`` (within
    0.1 mm) and lies clear of it 0.5 mm back against ``direction`` (sunk at most 0.25 mm)."""
    hull = trimesh.convex.convex_hull(tips)
    board = CollisionBody(mesh, pose)
    back = np.eye(4)
    back[:3, 3] = -0.0005 * np.asarray(direction, dtype=float)
    return (
        min_distance(CollisionBody(hull, np.eye(4)), board)
        < 1e-4
        < 2.5e-4
        < min_distance(CollisionBody(hull, back), board)
    )


def _slanted() -> trimesh.Trimesh:
    """A 20 cm wide board whose rear edge runs from x -0.10 (y -0.10) back to x -0.16 (y 0.10)."""
    outline = [(-0.10, -0.10), (0.10, -0.10), (0.10, 0.10), (-0.16, 0.10)]
    points = [(x, y, z) for x, y in outline for z in (-THICK_M / 2, THICK_M / 2)]
    return trimesh.convex.convex_hull(np.array(points))


def _tips(mesh, lean: float, aside: float) -> np.ndarray:
    grasp = hook_grasp(SimpleNamespace(mesh=mesh), AT, ALONG_X, 0.0, lean, aside)
    tool = AT @ grasp.tool_in_part
    return fingertip_corners() @ tool[:3, :3].T + tool[:3, 3]


@pytest.mark.parametrize("lean_deg", [-20.0, 0.0, 50.0])
@pytest.mark.parametrize("aside", [0.0, 0.03, -0.03])
def test_the_fingertips_meet_a_slanted_rear_edge_where_they_reach_it(lean_deg, aside):
    mesh = _slanted()
    tips = _tips(mesh, np.radians(lean_deg), aside)
    board = trimesh.transform_points(mesh.vertices, AT)
    assert touching(tips, mesh, AT, ALONG_X)
    # the plane of the farthest corner lies 1.5-3.5 cm behind where they touch: fingertips put
    # there would start short of the board
    assert (tips @ ALONG_X).max() - (board @ ALONG_X).min() > 0.01
    assert tips[:, 2].min() == pytest.approx(board[:, 2].min() + CLEAR_M, abs=1e-6)


def test_a_round_board_pushed_off_its_centre_line_is_met_on_its_rim():
    mesh = trimesh.creation.cylinder(radius=0.12, height=THICK_M, sections=64)
    tips = _tips(mesh, 0.0, 0.08)  # 8 cm to the left of its centre: y 6.4-9.6 cm
    assert touching(tips, mesh, AT, ALONG_X)
    board = trimesh.transform_points(mesh.vertices, AT)
    assert (tips @ ALONG_X).max() - (board @ ALONG_X).min() > 0.015  # the rim is 1.8 cm ahead there


def test_the_rear_support_is_the_least_point_within_the_band_and_the_farthest_when_it_misses():
    mesh = _slanted()
    vertices, faces = mesh.vertices, mesh.faces
    # across y 0..0.05 the rear edge runs from x -0.13 to -0.145: the least is at y 0.05
    assert rear_support(vertices, faces, ALONG_X, ((0.0, 0.05), (-1.0, 1.0))) == pytest.approx(-0.145)
    assert rear_support(vertices, faces, -ALONG_X, ((-0.05, 0.0), (-1.0, 1.0))) == pytest.approx(-0.10)
    assert rear_support(vertices, faces, ALONG_X, ((0.5, 0.6), (-1.0, 1.0))) == pytest.approx(-0.16)
