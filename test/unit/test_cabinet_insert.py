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
from cabinet_models import FETCHED, ROD_OUT, cabinet_on_table

from pr2_assembly.authoring.assembly_placement import (
    DEFAULT_TOLERANCE_M,
    assembled_goals,
    built_before,
    goal_obstruction,
    placed_before,
)
from pr2_assembly.authoring.grasp_holds import Hold
from pr2_assembly.authoring.insert_clearance import insert_hit
from pr2_assembly.authoring.reach_checks import Obstruction
from pr2_assembly.model import load_task
from pr2_assembly.model.geometry import invert, pose_from_xyzrpy
from pr2_assembly.model.task import Grasp
from pr2_assembly.robot import ArmCollisionChecker, ArmKinematics, CarriedPart
from pr2_assembly.robot.gripper import torso_pose

pytestmark = pytest.mark.skipif(not FETCHED, reason="FurnitureBench files not fetched (make setup)")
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


class _Build:
    """The disassembly of the goal assembly as the task planner gives it at this yaw (removed
    first to last: the top, the doors, the body; every part out along -x but the body),
    as :class:`.assembly_placement._Insertions` answers it."""

    order = (TOP, "cabinet_door_left", "cabinet_door_right", "cabinet_body")

    def __contains__(self, name: str) -> bool:
        return name in self.order

    def __getitem__(self, name: str) -> np.ndarray:
        return ROD_OUT  # in along +x

    def before(self, name: str) -> tuple:
        return self.order[self.order.index(name) + 1 :]


@pytest.fixture(scope="module")
def cabinet():
    sources, model, turned, reach = cabinet_on_table()
    goals = assembled_goals(sources, turned, model.surface, (0.4525, 0.0))
    offset = WRITTEN_GOAL[:2, 3] - goals[TOP][:2, 3]  # the written placement, within 0.1 mm
    assert np.all(np.abs(offset) < 1e-4)
    goals = assembled_goals(sources, turned, model.surface, (0.4525 + offset[0], offset[1]))
    return model, goals, reach


def _built(model, goals) -> Obstruction:
    before = built_before(model.parts, goals, TOP, None, _Build())
    return goal_obstruction(
        model.kept, model.parts, goals, TOP, DEFAULT_TOLERANCE_M, before=before, named=True
    )


def test_the_tops_goal_is_the_written_one(cabinet):
    _, goals, _ = cabinet
    assert np.allclose(goals[TOP], WRITTEN_GOAL, atol=1e-6)


def test_the_doors_are_built_before_the_top_though_higher(cabinet):
    model, goals, _ = cabinet
    assert placed_before(model.parts, goals, TOP, DEFAULT_TOLERANCE_M) == ["cabinet_body"]
    built = built_before(model.parts, goals, TOP, None, _Build())
    assert set(built) == {"cabinet_body", "cabinet_door_left", "cabinet_door_right"}
    assert built_before(model.parts, goals, TOP, None, None) is None  # no order: lower ones alone


def test_the_written_grasps_held_hit_what_the_planners_hit(cabinet):
    model, goals, _ = cabinet
    built = _built(model, goals)
    hits = {g.name: insert_hit(_hold(g), goals[TOP], ROD_OUT, built) for g in WRITTEN_GRASPS}
    assert "cabinet_door_right" in hits["g0"]  # the arm planner's: door_right hits the fingertip
    assert all(hits.values()), hits
    # the obstruction the reach model had (the body below it) let the open gripper pass for g0
    # at the goal; what the held gripper meets there is the doors (and the body)
    lower = goal_obstruction(model.kept, model.parts, goals, TOP, DEFAULT_TOLERANCE_M, named=True)
    assert not insert_hit(_hold(WRITTEN_GRASPS[0]), goals[TOP], ROD_OUT, Obstruction.of([]))
    assert "cabinet_door" not in insert_hit(_hold(WRITTEN_GRASPS[0]), goals[TOP], ROD_OUT, lower)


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
