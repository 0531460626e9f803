"""Grasps on a part's outer faces across a hollow (arm_planning/outer_grasps.py): the real lamp
hood, a 4 mm cone round its bulb, is taken from outside near its top, clear of the bulb screwed
in before it; a solid part gets no such proposal."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from conftest import WORLDS
from fb_models import fb_on_table

from pr2_assembly.arm_planning.grasps import ANTIPODAL_COS, propose_grasps
from pr2_assembly.arm_planning.outer_grasps import across_hollow
from pr2_assembly.authoring.assembly_placement import assembled_goals
from pr2_assembly.authoring.furniture_bench import files_root
from pr2_assembly.authoring.grasp_holds import holds_at
from pr2_assembly.authoring.grasp_reach import ReachModel
from pr2_assembly.authoring.task_making import goal_obstruction
from pr2_assembly.model import load_task
from pr2_assembly.robot.gripper import torso_pose

OUTER_MIN_M = 0.03  # wider than any wall of the parts below: a grasp across the hollow


def _tube():
    """A 6 cm tube with 4 mm walls, 8 cm tall (z), open at both ends."""
    return trimesh.creation.annulus(r_min=0.026, r_max=0.03, height=0.08, sections=48)


def test_a_tube_is_taken_across_its_outside_from_above():
    tube = _tube()
    grasps = propose_grasps(tube, max_grasps=40)
    outer = [g for g in grasps if g.width > OUTER_MIN_M]
    assert outer
    best = outer[0].tool_in_part
    assert best[:3, 0] @ [0, 0, -1] > 0.99  # from above, down the tube's axis
    assert outer[0].width == pytest.approx(0.06, abs=0.002)
    assert np.linalg.norm(best[:2, 3]) < 0.003  # closing across the middle
    assert 0.04 - 0.02 < best[2, 3] < 0.04  # 1.5 cm below the top rim


def test_a_solid_part_gets_no_grasp_across_a_hollow():
    box = trimesh.creation.box((0.05, 0.05, 0.05))
    assert across_hollow(box, np.array([0.025, 0, 0]), np.array([1.0, 0, 0]), 0.088, ANTIPODAL_COS) is None
    assert all(g.width < 0.051 for g in propose_grasps(box))


@pytest.mark.skipif(
    not (files_root() / "furniture_bench" / "config.py").is_file(),
    reason="FurnitureBench files not fetched (make setup)",
)
def test_the_real_lamp_hood_is_held_from_outside_clear_of_its_bulb():
    """Before: all 43 proposals took the 4 mm rim and every hold's inner finger hit the bulb."""
    scene = load_task(WORLDS / "table")
    model = fb_on_table("lamp")
    goals = assembled_goals(model.sources, model.turn, model.surface, (0.6, 0.0))
    reach = ReachModel(torso_pose(scene), float(scene.robot.torso_height))
    hood = model.parts["lamp_hood"]
    at_goal = goal_obstruction(model.kept, model.parts, goals, "lamp_hood", 1e-3)
    assert "lamp_bulb" in [n for n in model.parts if n != "lamp_hood"]  # placed before: it is built lower
    working = [h for h in holds_at(hood, goals["lamp_hood"], reach.torso_inv)]
    working = [h for h in working if reach.verdict(h, goals["lamp_hood"], at_goal).works]
    assert working
    for hold in working:
        (_side, grasp), *_ = hold.grasps
        tool = goals["lamp_hood"] @ grasp.tool_in_part
        assert grasp.width > OUTER_MIN_M  # across the shade, both fingers outside it
        assert np.linalg.norm(tool[:2, 3] - goals["lamp_hood"][:2, 3]) < 0.01
