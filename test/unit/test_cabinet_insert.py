"""The held gripper at a goal built over (issue 27, the FurnitureBench cabinet at scale 1).

The cabinet's top slides in along +x last, over the two doors. make_task's reach model checked
its grasps' open gripper at the goal against the parts lower than the top (the body alone) and
accepted them; the arm planner carries the top in with the gripper closed on it and meets the
doors (``cabinet_door_right hits l_gripper_r_finger_tip_link``) and the body. The rule
(:mod:`pr2_assembly.authoring.insert_clearance`): the parts built before it in the disassembly's
order are in the goal's obstruction, and the held gripper (the planners' model at the grasp's
width) must miss them there.
"""

from __future__ import annotations

import numpy as np
import pytest
from cabinet_models import FETCHED_ONLY, ROD_OUT, cabinet_goals, cabinet_on_table

from pr2_assembly.authoring.assembly_placement import (
    DEFAULT_TOLERANCE_M,
    _first_working,
    _Insertions,
    built_before,
    goal_obstruction,
    placed_before,
)
from pr2_assembly.authoring.grasp_holds import Hold
from pr2_assembly.authoring.insert_clearance import insert_hit
from pr2_assembly.authoring.reach_checks import CHECK_CLEARANCE, CHECK_INSERT
from pr2_assembly.model import load_task
from pr2_assembly.model.geometry import invert, pose_from_xyzrpy
from pr2_assembly.model.task import Grasp
from pr2_assembly.robot import ArmCollisionChecker, ArmKinematics, CarriedPart
from pr2_assembly.robot.gripper import torso_pose

pytestmark = FETCHED_ONLY
TOP = "cabinet_top"
# the task make_task wrote before this rule (/tmp/cb_cab3 of the cabrun branch): the top's goal
# and its three grasps, g0 straight down near its near edge, g1 and g2 slanted
WRITTEN_GOAL = pose_from_xyzrpy([0.385050014, 6.25e-05, 0.628700016, 0.0, 0.0, -np.pi / 2])
WRITTEN_GRASPS = (
    Grasp("g0", "any", pose_from_xyzrpy([-0.027982344, 0.0, 0.01475, np.pi, np.pi / 2, 0.0]), 0.03),
    Grasp(
        "g1",
        "any",
        pose_from_xyzrpy([0.003239698, 0.0, 0.014640452, -np.pi / 2, 1.563329238, 1.513844066]),
        0.030049557,
    ),
    Grasp("g2", "any", pose_from_xyzrpy([0.001140146, 0.0, 0.017893398, 0.0, np.pi / 4, np.pi]), 0.03),
)


# the disassembly of the goal assembly at this yaw, removed first to last (the top, the doors,
# the body): every part out along -x, towards the robot, but the body, which stays
REMOVALS = {TOP: -ROD_OUT, "cabinet_door_left": -ROD_OUT, "cabinet_door_right": -ROD_OUT}
REMOVALS["cabinet_body"] = np.array([0.0, 0.0, 1.0])


def _build() -> _Insertions:
    """make_task's build order and insertions at this yaw (the world's: no turn)."""
    return _Insertions(lambda: REMOVALS, {}, np.eye(3))


@pytest.fixture(scope="module")
def cabinet():
    _, model, _, reach = cabinet_on_table()
    offset = WRITTEN_GOAL[:2, 3] - cabinet_goals()[TOP][:2, 3]  # the written placement, within 0.1 mm
    assert np.all(np.abs(offset) < 1e-4)
    return model, cabinet_goals(offset), reach


def _at_goal(model, goals, before=None):
    """The top's goal obstruction, named: the parts lower than it, or ``before``."""
    parts = model.parts
    return goal_obstruction(model.kept, parts, goals, TOP, DEFAULT_TOLERANCE_M, before=before, named=True)


def _built(model, goals):
    return _at_goal(model, goals, built_before(model.parts, goals, TOP, None, _build()))


def test_the_tops_goal_is_the_written_one(cabinet):
    _, goals, _ = cabinet
    assert np.allclose(goals[TOP], WRITTEN_GOAL, atol=1e-6)


def test_the_doors_are_built_before_the_top_though_higher(cabinet):
    model, goals, _ = cabinet
    assert placed_before(model.parts, goals, TOP, DEFAULT_TOLERANCE_M) == ["cabinet_body"]
    build = _build()
    assert np.allclose(build[TOP], ROD_OUT)  # in along +x
    built = built_before(model.parts, goals, TOP, None, build)
    assert set(built) == {"cabinet_body", "cabinet_door_left", "cabinet_door_right"}
    assert build.before("cabinet_door_left") == ("cabinet_door_right", "cabinet_body")
    assert built_before(model.parts, goals, TOP, None, None) is None  # no order: lower ones alone


def test_the_written_grasps_held_hit_what_the_planners_hit(cabinet):
    model, goals, _ = cabinet
    built = _built(model, goals)
    hits = {g.name: insert_hit(_hold(g), goals[TOP], built) for g in WRITTEN_GRASPS}
    assert "cabinet_door_right" in hits["g0"]  # the arm planner's: door_right hits the fingertip
    assert all(hits.values()), hits
    # against the parts lower than the top (the body), what the held gripper meets is no door
    lower = _at_goal(model, goals)
    assert "cabinet_door" not in insert_hit(_hold(WRITTEN_GRASPS[0]), goals[TOP], lower)


def test_the_reach_model_passed_g0_against_the_lower_parts_alone(cabinet):
    """The open gripper of g0 passed every reach check against the body (the task was written);
    with the parts built before the top in the obstruction, its clearance fails at the door."""
    model, goals, reach = cabinet
    g0 = _hold(WRITTEN_GRASPS[0])
    assert reach.verdict(g0, goals[TOP], _at_goal(model, goals)).works
    verdict = reach.verdict(g0, goals[TOP], _built(model, goals))
    assert verdict.check == CHECK_CLEARANCE and "cabinet_door_right" in verdict.detail


def test_a_hold_the_reach_model_passes_fails_on_its_held_gripper(cabinet):
    """:func:`_first_working` with the held-gripper obstruction: each written grasp that works
    for the reach model (against the lower parts) is refused at the goal, naming the door."""
    model, goals, reach = cabinet
    holds = [_hold(g) for g in WRITTEN_GRASPS]
    lower, built = _at_goal(model, goals), _built(model, goals)
    assert [v.works for v in _first_working(reach, TOP, holds, goals[TOP], lower, None)] == [True]
    verdicts = _first_working(reach, TOP, holds, goals[TOP], lower, None, held=built)
    assert [v.check for v in verdicts] == [CHECK_INSERT] * len(holds)
    assert "cabinet_door_right" in verdicts[0].detail


def test_the_arm_checker_agrees_at_the_goal(cabinet):
    """Every IK solution of the left arm at g0 with the top at its goal collides in the arm
    planner's own checker (gripper closed to the grasp's width, the top carried, the other
    parts at their goals): the held-gripper check's no is the planners' no."""
    model, goals, _ = cabinet
    scene = load_task("worlds/table")
    torso = torso_pose(scene)
    parts = [(n, model.parts[n].mesh, goals[n]) for n in model.parts]
    checker = ArmCollisionChecker(
        [(o.name, o.mesh, o.pose) for o in model.kept], parts, torso, scene.robot.base_pose
    )
    grasp = WRITTEN_GRASPS[0]
    tool = invert(torso) @ goals[TOP] @ grasp.tool_in_part
    solutions = ArmKinematics("left").ik_all(tool)
    assert solutions
    reasons = [
        checker.check({"left": (q, grasp.width)}, CarriedPart(TOP, goals[TOP], ("left",))) for q in solutions
    ]
    assert all(reasons), reasons
    assert any("cabinet_door_right" in r and "finger" in r for r in reasons), reasons


def _hold(grasp: Grasp) -> Hold:
    return Hold((("left", grasp),))
