"""One piece's triangles (model.solid_fit.piece_surface), shared by the free-flying probe's BVH
and the round-part squeeze's view of the simulator's solid; and the two directions across an
axis (model.geometry.across_axes) both squeeze makers press along."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from pr2_assembly.model.geometry import across_axes, rotation_about
from pr2_assembly.model.shapes import Piece
from pr2_assembly.model.solid_fit import piece_surface


def test_a_box_piece_is_its_box_grown_by_the_padding():
    pose = rotation_about([0.0, 0.0, 1.0], 0.3)
    pose[:3, 3] = (0.1, -0.2, 0.3)
    surface = piece_surface(Piece("box", pose, np.array([0.1, 0.2, 0.3])), padding=0.01)
    np.testing.assert_allclose(surface.volume, 0.12 * 0.22 * 0.32)
    np.testing.assert_allclose(surface.center_mass, (0.1, -0.2, 0.3), atol=1e-12)


def test_a_cylinder_piece_is_a_cylinder_along_its_pose_z():
    pose = rotation_about([1.0, 0.0, 0.0], np.pi / 2)  # the axis along -y
    surface = piece_surface(Piece("cylinder", pose, np.array([0.2, 0.2, 0.5])))
    np.testing.assert_allclose(surface.extents, (0.2, 0.5, 0.2), atol=1e-9)
    assert surface.volume == pytest.approx(np.pi * 0.1**2 * 0.5, rel=0.01)  # 64 sides


def test_a_convex_piece_is_its_own_triangles():
    hull = trimesh.creation.icosphere(1, 0.05)
    surface = piece_surface(Piece("convex", np.eye(4), mesh=hull), padding=0.01)
    np.testing.assert_allclose(surface.vertices, hull.vertices)
    assert surface is not hull  # a copy: the caller may move it


@pytest.mark.parametrize("axis", [(1.0, 0.0, 0.0), (0.0, 0.6, 0.8), (0.0, 0.0, -1.0)])
def test_the_directions_across_an_axis_are_right_handed_with_it(axis):
    axis = np.array(axis)
    u, v = across_axes(axis)
    frame = np.column_stack([u, v, axis])
    np.testing.assert_allclose(frame.T @ frame, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(np.cross(u, v), axis, atol=1e-12)
