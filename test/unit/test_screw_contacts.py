"""Where a triangle contact lies, for the screw rule: at the two triangles' crossing, not at
FCL's contact position. The real case: FurnitureBench's square table at life size (scale 4),
leg 1 backed straight out of its thread, where FCL named a vertex of a 17.5 mm tall hole
triangle just outside the thread's cylinder and the object planner's probe was blocked 35 mm up.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
import trimesh

from pr2_assembly.authoring.assembled_model import assembled_model
from pr2_assembly.authoring.furniture_bench import files_root, furniture_bench_source
from pr2_assembly.model import load_task
from pr2_assembly.model.collision import CollisionBody, CollisionWorld
from pr2_assembly.model.connections import ThreadAxis, in_thread
from pr2_assembly.model.contact_depth import crossing_points
from pr2_assembly.model.shapes import Piece
from pr2_assembly.object_planning.object_lines import StepError, straight_out
from pr2_assembly.object_planning.object_planner import _paddings
from pr2_assembly.object_planning.part_probe import Scene, StepProbes

LEG, TOP = "square_table_leg1", "square_table_top"
UP = np.array([0.0, 0.0, 1.0])
TOP_AT = (0.79504999, 2.0e-06, 0.662690016)  # the written task's (bench/RESULTS.md, "sq4")
fetched = pytest.mark.skipif(
    not (files_root() / "furniture_bench" / "config.py").is_file(),
    reason="FurnitureBench files not fetched (make setup)",
)


TALL = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0175], [0.0, 0.00227, 0.0175]])  # a hole's, x = 0
FLANK = np.array([[-0.01, 0.001, 0.015], [0.01, 0.001, 0.016], [0.0, 0.0015, 0.017]])  # crosses it


def _triangle(corners) -> list[Piece]:
    return [Piece("mesh", np.eye(4), mesh=trimesh.Trimesh(corners, [[0, 1, 2]], process=False))]


def test_the_crossing_lies_on_both_triangles():
    point = crossing_points(TALL[None], FLANK[None], np.zeros((1, 3)))[0]
    assert abs(point[0]) < 1e-12  # in the tall triangle's plane
    assert 0.015 < point[2] < 0.017 and 0.001 <= point[1] <= 0.0015  # on the flank, 15 mm up
    assert np.allclose(crossing_points(FLANK[None], TALL[None], np.zeros((1, 3)))[0], point)


def test_the_screw_rule_judges_a_triangle_contact_where_the_triangles_cross():
    """The real case in small: the axis 51.4 mm from the tall triangle's plane edge, so its far
    corners lie outside the cylinder (radius 48.9 mm and the 2 mm margin) and the crossing
    (49.9 to 50.4 mm from the axis) inside. FCL names the corner at the origin."""
    world = CollisionWorld()
    world.add("hole", _triangle(TALL), np.eye(4))
    flank = CollisionBody(_triangle(FLANK), np.eye(4))
    thread = ThreadAxis((0.0, 0.0, 1.0), (0.0, 0.0514, 0.0), 0.0375, 0.0489, 0.1)
    drop = functools.partial(in_thread, point=np.array(thread.point), axis=UP, thread=thread)
    assert not drop([(0.0, 0.0, 0.0)])[0] and drop(np.array([(0.0, 0.0012, 0.016)]))[0]
    assert world.contact_depths(flank)["hole"] > 1e-3
    assert world.contact_depths(flank, leave_out={"hole": drop}) == {}


def test_triangles_that_do_not_cross_keep_the_fallback():
    a = np.array([[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]])
    coplanar = a + np.array([0.2, 0.2, 0.0])
    apart = a + np.array([0.0, 0.0, 0.5])
    fallback = np.array([[7.0, 8.0, 9.0]])
    for other in (coplanar, apart):
        assert np.allclose(crossing_points(a, other, fallback), fallback)


@pytest.fixture(scope="module")
def leg_probes(tmp_path_factory):
    """The object planner's probes of leg 1 against the top at scale 4 on worlds/island_table."""
    sources = [s for s in furniture_bench_source("square_table", 4.0) if s.name in (LEG, TOP)]
    assembled = assembled_model(sources, load_task("worlds/island_table"), TOP, "no", 1e-3)
    task = assembled.goal_task(tmp_path_factory.mktemp("table") / "task")
    scene = Scene(task)
    shift = np.eye(4)  # the pair where make_task placed the table: the top at x 0.795 m, y 0
    shift[:3, 3] = np.array(TOP_AT) - task.part(TOP).goal[:3, 3]
    goals = {p.name: shift @ p.goal for p in task.parts}
    paddings = _paddings(task, scene.lengths.clearance, scene.lengths)
    return goals, StepProbes.build(scene, goals, LEG, paddings)


@fetched
def test_the_life_size_leg_backs_straight_out_of_its_thread(leg_probes):
    goals, probes = leg_probes
    goal = goals[LEG]
    up = goal.copy()
    up[2, 3] += 0.035  # where FCL's position put a flank's crossing outside the cylinder
    assert probes.contact.free(up)
    length = straight_out(probes, goal, UP, probes.lengths.min_insert, "backing out")
    assert 0.1 < length < 0.2  # out of the 10 cm thread, and the room beyond


@fetched
def test_the_life_size_leg_is_still_blocked_off_its_axis(leg_probes):
    goals, probes = leg_probes
    goal = goals[LEG]
    for side in ((1.0, 0.0, 0.0), (0.0, -1.0, 0.0)):
        with pytest.raises(StepError, match="blocked by square_table_top"):
            straight_out(probes, goal, np.array(side), probes.lengths.min_insert, "sideways")
