"""Where a round part's squeeze line leaves its surface (arm_planning.curved_squeeze): found on
rounded distances, and through an edge it faces the line if one of the edge's triangles does
(not whichever triangle the ray test lists first)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh

from pr2_assembly.arm_planning.curved_squeeze import _contacts

LIMITS = {"parallel_cos": math.cos(math.radians(3.0)), "on_surface_m": 1e-3}
# a face across +x at x = 1 and a slanted one behind it, sharing the edge x = 1, y = 0
CORNERS = np.array([(1.0, 0.0, -1.0), (1.0, 0.0, 1.0), (1.0, 1.0, 0.0), (0.5, -1.0, 0.0)])
FACING, SLANTED = [0, 2, 1], [0, 1, 3]


@pytest.mark.parametrize("faces", [[FACING, SLANTED], [SLANTED, FACING]])
def test_a_line_through_an_edge_presses_where_one_of_its_triangles_faces_it(faces):
    mesh = trimesh.Trimesh(CORNERS, faces, process=False)
    assert np.allclose(mesh.face_normals[faces.index(FACING)], (1.0, 0.0, 0.0))
    (point,) = _contacts(mesh, None, np.zeros((1, 3)), np.array([1.0, 0.0, 0.0]), LIMITS)
    np.testing.assert_allclose(point, (1.0, 0.0, 0.0), atol=1e-12)


def test_a_line_through_the_slanted_triangle_alone_does_not_press():
    mesh = trimesh.Trimesh(CORNERS, [FACING, SLANTED], process=False)
    origins = np.array([(0.0, -0.2, 0.0), (0.0, 0.2, 0.0)])  # behind the slant, and in front
    missed, pressed = _contacts(mesh, None, origins, np.array([1.0, 0.0, 0.0]), LIMITS)
    assert missed is None
    np.testing.assert_allclose(pressed, (1.0, 0.2, 0.0), atol=1e-12)


def test_lines_that_meet_nothing_press_nowhere():
    """No line meets the mesh (the kit desk's boards from some offsets): every origin gets None
    (trimesh's ray test then returns points of shape (0,), which once raised)."""
    mesh = trimesh.Trimesh(CORNERS, [FACING, SLANTED], process=False)
    origins = np.array([(0.0, 5.0, 0.0), (0.0, -5.0, 3.0)])
    assert _contacts(mesh, None, origins, np.array([0.0, 0.0, 1.0]), LIMITS) == [None, None]
