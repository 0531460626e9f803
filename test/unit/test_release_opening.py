"""One rule for "the gripper can let go here" (issue 27, the FurnitureBench cabinet at scale 1).

The right door is let go 4 cm short of its goal, lying flat 4.5 cm over the table at its near
edge, held across its 12.5 mm by a grasp whose fingers close vertically (make_task's g0 of the
cabinet's task).
The reach model's padded primitives of the open gripper miss the table there, but the
planners' model (primitives and PR2 meshes) puts the lower fingertip in the table at every
release width, and the arm planner's retreat stops at its first waypoint: make_task's
:func:`push_release.lets_go` now refuses that hold, as the planners do.
"""

from __future__ import annotations

from dataclasses import replace
from functools import partial
from types import SimpleNamespace

import numpy as np
import pytest

from pr2_assembly.arm_planning import arm_paths
from pr2_assembly.authoring.assembled_model import assembled_model
from pr2_assembly.authoring.assembly_placement import assembled_goals, goal_obstruction
from pr2_assembly.authoring.furniture_bench import files_root, furniture_bench_source
from pr2_assembly.authoring.push_release import lets_go, letting_go_holds
from pr2_assembly.authoring.task_layout import pick_options, rotation
from pr2_assembly.authoring.task_making import _reach_model
from pr2_assembly.model import load_task
from pr2_assembly.model.geometry import pose_from_xyzrpy
from pr2_assembly.model.task import Grasp, Push
from pr2_assembly.robot import ArmKinematics
from pr2_assembly.robot.arm_collision import ArmCollisionChecker
from pr2_assembly.robot.gripper import offset_along_approach, release_widths

FETCHED = (files_root() / "furniture_bench" / "config.py").is_file()
pytestmark = pytest.mark.skipif(not FETCHED, reason="FurnitureBench files not fetched (make setup)")
DOOR, LEFT, BODY = "cabinet_door_right", "cabinet_door_left", "cabinet_body"
ROD_OUT = np.array([1.0, 0.0, 0.0])  # at yaw -90 deg the rods' open end faces the robot
GRASP = Grasp(  # the written task's g0 of the right door: fingers closing along world z
    "g0", "right", pose_from_xyzrpy([0.001598838, -0.022789786, 0.005, np.pi / 2, 0, np.pi / 4]), 0.0125
)


@pytest.fixture(scope="module")
def release():
    scene = load_task("worlds/table")
    sources = furniture_bench_source("cabinet")
    model = assembled_model(sources, scene, None, "auto", 1e-3)
    turned = rotation("z", -np.pi / 2) @ model.turn
    goals = assembled_goals(sources, turned, model.surface, (0.4525, 0.0))
    obstruction = goal_obstruction(model.kept, model.parts, goals, DOOR, 1e-3, before=(BODY, LEFT))
    pose = Push(ROD_OUT, 0.04).release(goals[DOOR])
    return scene, model, goals, obstruction, pose


def test_the_reach_models_open_gripper_misses_what_the_planners_model_hits(release):
    scene, model, _, obstruction, pose = release
    reach = _reach_model(scene, model.surface)
    assert reach.gripper_clear(pose, GRASP, obstruction, 0.0)  # primitives only: clear
    assert not lets_go(obstruction, pose @ GRASP.tool_in_part, GRASP)  # with the meshes: not
    backed = offset_along_approach(pose @ GRASP.tool_in_part, 0.01)
    assert lets_go(obstruction, backed, GRASP)  # 1 cm back along the approach it is clear


def test_the_arm_planners_retreat_agrees(release):
    scene, model, goals, _, pose = release
    obstacles = [(o.name, o.mesh, o.pose) for o in scene.obstacles]
    parts = [(n, model.parts[n].mesh, goals[n]) for n in (BODY, LEFT)]
    parts.append((DOOR, model.parts[DOOR].mesh, pose))
    torso = _reach_model(scene, model.surface).torso
    checker = ArmCollisionChecker(obstacles, parts, torso, scene.robot.base_pose)
    kin = ArmKinematics("right")
    tool = np.linalg.inv(torso) @ pose @ GRASP.tool_in_part
    starts = arm_paths.first_solutions(kin, tool, [kin.mid])
    assert starts
    for q in starts:
        for width in release_widths(GRASP):
            assert "work_table" in checker.check({"right": (q, width)})


def test_the_layout_keeps_only_the_holds_that_let_go(release):
    _, _, _, obstruction, pose = release
    backed = replace(GRASP, tool_in_part=offset_along_approach(GRASP.tool_in_part, 0.01))
    bad, good = SimpleNamespace(grasps=[("right", GRASP)]), SimpleNamespace(grasps=[("right", backed)])
    assert letting_go_holds([bad, good, bad], pose, obstruction) == [good]
    assert letting_go_holds([bad], pose, obstruction) == []


def test_a_release_asks_the_next_tier_of_holds_when_no_single_grasp_lets_go(release):
    """Let go 5 cm short (make_task's release of this door): no single grasp of the door lets go
    there, so filtering the single-grasp tier afterwards left nothing; asked inside every tier,
    the flush grasps (fingertips short of the door's far face) are found, and every one lets go."""
    scene, model, goals, obstruction, _ = release
    reach = _reach_model(scene, model.surface)
    door = model.parts[DOOR]
    pose = Push(ROD_OUT, 0.05).release(goals[DOOR])
    singles = pick_options(door, pose, model.surface, obstruction, reach, False, None)
    assert singles and not any(letting_go_holds(holds, pose, obstruction) for *_, holds, _ in singles)
    keep = partial(letting_go_holds, release=pose, obstruction=obstruction)
    kept = pick_options(door, pose, model.surface, obstruction, reach, False, None, keep)
    assert kept
    for _, _, _, holds, _ in kept:
        for hold in holds:
            ((_, grasp),) = hold.grasps
            assert grasp.name.startswith("flush_") and not hold.is_pair
            assert lets_go(obstruction, pose @ grasp.tool_in_part, grasp)
