"""One edge test for the support rule's hull and the standing rule's distance past it: a point is
inside the hull grown by a margin exactly when it lies at most that margin beyond its edges."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from pr2_assembly.task_planning.standing import outside_by
from pr2_assembly.task_planning.support import HULL_MARGIN_M, beyond_edges, convex_hull, inside_hull

SQUARE = np.array([[0.0, 0.0], [0.1, 0.0], [0.1, 0.1], [0.0, 0.1]])


@pytest.mark.parametrize(
    ("point", "beyond"),
    [
        ((0.05, 0.05), 0.0),
        ((0.1, 0.05), 0.0),
        ((0.103, 0.05), 0.003),
        ((0.05, -0.02), 0.02),
        ((0.12, 0.13), 0.03),
    ],
)
def test_the_distance_past_a_square_is_that_to_its_farthest_edge_line(point, beyond):
    hull = convex_hull(SQUARE)
    assert beyond_edges(point, hull) == pytest.approx(beyond)
    assert outside_by(point, SQUARE) == pytest.approx(beyond)
    assert inside_hull(point, hull, margin=0.0) == (beyond == 0.0)
    assert inside_hull(point, hull, margin=0.005) == (beyond <= 0.005)


def _inside_by_cross_products(point, corners, margin: float) -> bool:
    """The reference, written here apart from beyond_edges: ``point`` is inside the hull of
    ``corners`` (scipy's, counter-clockwise) grown by ``margin`` when for every edge a -> b
    the cross product (b - a) x (point - a) is at least -margin |b - a|."""
    ring = corners[ConvexHull(corners).vertices]
    for a, b in zip(ring, np.roll(ring, -1, axis=0)):
        edge, to_point = b - a, np.asarray(point) - a
        if edge[0] * to_point[1] - edge[1] * to_point[0] < -margin * np.linalg.norm(edge):
            return False
    return True


def test_inside_hull_and_outside_by_match_the_cross_product_rule_on_random_hulls():
    rng = np.random.default_rng(0)
    counts = {True: 0, False: 0}
    for _ in range(20):
        corners = rng.uniform(-0.2, 0.2, size=(8, 2))
        hull = convex_hull(corners)
        for point in rng.uniform(-0.3, 0.3, size=(50, 2)):
            for margin in (0.0, HULL_MARGIN_M, 0.02):
                expected = _inside_by_cross_products(point, corners, margin)
                assert inside_hull(point, hull, margin) == expected
                assert (outside_by(point, corners) <= margin) == expected
                counts[expected] += 1
    assert min(counts.values()) > 500  # both answers are tested, many times


def test_a_hull_of_fewer_than_three_points_holds_nothing():
    segment = convex_hull(np.array([[-0.05, 0.0], [0.05, 0.0]]))
    assert not inside_hull((0.0, 0.0), segment)
    assert outside_by((0.0, 0.0005), np.array([[-0.05, 0.0], [0.05, 0.0]])) == pytest.approx(0.0005)
