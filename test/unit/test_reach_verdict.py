"""make_task's reach tells the truth: its verdict on a hold agrees with the arm planner's
closed-form IK on real FurnitureBench parts, "out of reach" names the check that failed, and a
round part is offered the rest it has at its goal."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from conftest import WORLDS
from fb_models import fb_on_table

from pr2_assembly.arm_planning.ik_follow import first_solutions, kinematics
from pr2_assembly.authoring.assembly_placement import assembled_goals
from pr2_assembly.authoring.furniture_bench import files_root, furniture_bench_source
from pr2_assembly.authoring.grasp_holds import holds_at
from pr2_assembly.authoring.grasp_reach import PRE_GRASP_M, ReachModel
from pr2_assembly.authoring.reach_checks import CHECK_CLEARANCE, CHECK_IK, CHECK_PRE_GRASP, Obstruction
from pr2_assembly.authoring.rest_poses import GOAL_REST_COS, stable_rotations
from pr2_assembly.authoring.task_layout import Surface
from pr2_assembly.authoring.task_making import PlacementError, lay_out, make_task, place_assembly
from pr2_assembly.model import load_task
from pr2_assembly.model.task import Obstacle
from pr2_assembly.robot.gripper import offset_along_approach, torso_pose

pytestmark = pytest.mark.skipif(
    not (files_root() / "furniture_bench" / "config.py").is_file(),
    reason="FurnitureBench files not fetched (make setup)",
)


@pytest.fixture(scope="module")
def lamp():
    scene = load_task(WORLDS / "table")
    model = fb_on_table("lamp")
    return scene, model, ReachModel(torso_pose(scene), float(scene.robot.torso_height))


def _planner_ik(reach, side, pose) -> bool:
    """The arm planner's IK at a carry's first pose (its seeds and pan branches)."""
    return bool(first_solutions(kinematics()[side], reach.torso_inv @ pose))


def _expected(reach, hold, part_pose) -> str:
    """The first IK check an arm of ``hold`` fails by the arm planner's IK, or ``""``."""
    failed = []
    for side, grasp in hold.grasps:
        tool = part_pose @ grasp.tool_in_part
        if not _planner_ik(reach, side, tool):
            failed.append(CHECK_IK)
        elif not _planner_ik(reach, side, offset_along_approach(tool, PRE_GRASP_M)):
            failed.append(CHECK_PRE_GRASP)
    return CHECK_IK if CHECK_IK in failed else (failed[0] if failed else "")


def test_the_verdict_agrees_with_the_arm_planners_ik_on_a_real_part(lamp):
    """The lamp's bulb (a real, round, threaded part) at six poses near, in and beyond reach: for every hold,
    the verdict's IK checks are the arm planner's, and it works exactly when ``holds`` says so."""
    _scene, model, reach = lamp
    bulb = model.parts["lamp_bulb"]
    clear = Obstruction()
    seen = set()
    for x in (0.45, 0.7, 1.0):
        for y in (-0.35, 0.0):
            pose = np.eye(4)
            pose[:3, :3] = model.turn[:3, :3] @ bulb.initial[:3, :3]
            pose[:3, 3] = (x, y, 0.75)
            for hold in holds_at(bulb, pose, reach.torso_inv):
                verdict = reach.verdict(hold, pose, clear)
                expected = _expected(reach, hold, pose)
                assert (verdict.check if verdict.check != CHECK_CLEARANCE else "") == expected
                assert verdict.works == reach.holds(hold, pose, clear)
                seen.add(verdict.check)
    assert {"", CHECK_IK} <= seen  # both sides of the reach were probed


def test_a_gripper_that_hits_a_neighbour_is_named(lamp):
    _scene, model, reach = lamp
    bulb = model.parts["lamp_bulb"]
    pose = np.eye(4)
    pose[:3, 3] = (0.6, 0.0, 0.75)
    box = Obstacle("canopy", trimesh.creation.box((0.5, 0.5, 0.5)), "", np.eye(4))
    box.pose[:3, 3] = pose[:3, 3]
    around = Obstruction.of([(box.mesh, box.pose)], ["canopy"])
    reached = [
        h for h in holds_at(bulb, pose, reach.torso_inv) if reach.verdict(h, pose, Obstruction()).works
    ]
    assert reached
    for hold in reached:
        verdict = reach.verdict(hold, pose, around)
        assert verdict.check == CHECK_CLEARANCE and "hits canopy" in verdict.detail


def test_out_of_reach_names_the_failed_check_at_the_best_placement(lamp):
    """A work surface 1.4 m ahead: every placement fails, and the one line says which check
    failed for the holds at the best placement, and that no torso height reaches."""
    _scene, model, reach = lamp
    far = Surface("far_table", 0.6, np.array([1.38, -0.1]), np.array([1.56, 0.1]))
    with pytest.raises(PlacementError) as error:
        list(place_assembly(model.sources, model.parts, model.base, model.turn, far, [], reach))
    message = str(error.value)
    assert "\n" not in message and "goal out of reach of both arms at every placement" in message
    assert "at the best placement (yaw " in message and f"{CHECK_IK} " in message
    assert "torso height: no torso height reaches" in message


def test_a_round_leg_is_offered_the_rest_it_has_at_its_goal():
    """The round table's leg: its hull is a prism of many faces, whose rolls each look a little
    different and used to fill the six rests tried, leaving out the leg on its narrow threaded
    end, the one way it stands at its goal (and the one rest a grasp from above works at both)."""
    model = fb_on_table("round_table")
    leg = model.parts["round_table_leg"]
    goal = model.turn @ next(s.assembled for s in model.sources if s.name == leg.name)
    up = goal[2, :3]  # world up in the leg's frame at its goal

    def standing(rests):
        return [r for r, _ in rests if float(r[2, :3] @ up) > GOAL_REST_COS]

    assert not standing(stable_rotations(leg))
    assert len(standing(stable_rotations(leg, up))) == 1


def test_the_round_table_gets_a_task_with_its_leg_standing_as_at_its_goal(tmp_path):
    """Before: the round table lay on its side, then its leg had "no free resting place"."""
    task, design = make_task(furniture_bench_source("round_table"), tmp_path / "round_table")
    assert design.base == "round_table_top" and not design.upside_down
    leg = task.part("round_table_leg")
    up_at_pick, up_at_goal = leg.initial[2, :3], leg.goal[2, :3]  # world up in the leg's frame
    assert float(up_at_pick @ up_at_goal) > GOAL_REST_COS
    top = task.part("round_table_top").goal
    assert abs(top[:3, 2] @ [0.0, 0.0, 1.0]) > 0.99  # the disc lies flat


def test_no_free_resting_place_says_which_check_failed_at_the_picks(lamp):
    """The lamp's bulb has holds at its goal, but the only surface to lay it on is 1.4 m ahead:
    the error counts the failed checks at the first free places there."""
    _scene, model, reach = lamp
    far = Surface("far_table", 0.6, np.array([1.3, -0.2]), np.array([1.7, 0.2]))
    near = Surface("work_table", 0.6, np.array([0.35, -0.65]), np.array([1.05, 0.65]))
    goals = assembled_goals(model.sources, model.turn, near, (0.6, 0.0))
    parts = {n: model.parts[n] for n in ("lamp_base", "lamp_bulb")}
    with pytest.raises(PlacementError) as error:
        lay_out(parts, "lamp_base", goals, far, [], reach, np.random.default_rng(0))
    message = str(error.value)
    assert message.startswith("part lamp_bulb: no free resting place on far_table")
    assert "free places of its resting poses" in message and f"{CHECK_IK} " in message
