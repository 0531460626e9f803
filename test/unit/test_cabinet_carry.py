"""The carry of a part held low near the robot (issue 27, the FurnitureBench cabinet at scale 1).

The left door stands on its end on the table and is carried to its release 5 cm out on its
rod, lying flat, by its one grasp (slanted 45 deg down, the left arm). Lifted 12 cm before it
turns, the turn has no IK solution inside the soft joint limits (the shoulder lift at its
limit); 3 cm up the arm follows it (:data:`carry_sweep.LIFTS_M`).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pr2_assembly.authoring import carry_sweep
from pr2_assembly.authoring.assembled_model import assembled_model
from pr2_assembly.authoring.assembly_placement import assembled_goals
from pr2_assembly.authoring.carry_sweep import LIFT_M, LOW_LIFT_M, arm_sweep, carry_poses
from pr2_assembly.authoring.furniture_bench import files_root, furniture_bench_source
from pr2_assembly.authoring.task_layout import rotation
from pr2_assembly.authoring.task_making import _reach_model
from pr2_assembly.model import load_task
from pr2_assembly.model.geometry import pose_from_xyzrpy
from pr2_assembly.model.task import Grasp, Push

FETCHED = (files_root() / "furniture_bench" / "config.py").is_file()
pytestmark = pytest.mark.skipif(not FETCHED, reason="FurnitureBench files not fetched (make setup)")
DOOR = "cabinet_door_left"
ROD_OUT = np.array([1.0, 0.0, 0.0])  # at yaw -90 deg the rods' open end faces the robot
# make_task's one grasp of the left door at this placement (the written task's g0): the tool
# 45 deg down across the door's 12.5 mm thickness near its upper end
GRASP = Grasp(
    "g0", "left", pose_from_xyzrpy([-0.012839729, -0.014393398, 0.005, -np.pi / 2, 0, 0.75 * np.pi]), 0.0125
)


@pytest.fixture(scope="module")
def door():
    scene = load_task("worlds/table")
    sources = furniture_bench_source("cabinet")
    model = assembled_model(sources, scene, None, "auto", 1e-3)
    turned = rotation("z", -np.pi / 2) @ model.turn
    goal = assembled_goals(sources, turned, model.surface, (0.4525, 0.0))[DOOR]
    release = Push(ROD_OUT, 0.05).release(goal)
    mesh = model.parts[DOOR].mesh
    pick = np.eye(4)  # standing on its end: the goal turned 90 deg about y, 0.6 m out, 0.3 m right
    pick[:3, :3] = Rotation.from_euler("y", np.pi / 2).as_matrix() @ goal[:3, :3]
    pick[:3, 3] = [0.60, -0.30, 0.0]
    pick[2, 3] = model.surface.z - (mesh.vertices @ pick[:3, :3].T)[:, 2].min()
    return _reach_model(scene, model.surface), pick, release


def test_lifted_12_cm_the_turn_has_no_ik_inside_the_soft_limits(door):
    reach, pick, release = door
    kin = reach.kin["left"]
    tools = [reach.torso_inv @ pose @ GRASP.tool_in_part for pose in carry_poses(pick, release, LIFT_M)]
    counts = [len(kin.ik_all(tool, pan_step=0.05)) for tool in tools]
    assert counts[0] > 0 and counts[-1] > 0  # pick and release are reached
    assert min(counts) == 0  # mid-turn, 12 cm up: no solution on any shoulder-pan branch


def test_the_low_carry_is_followed_within_the_soft_limits(door, monkeypatch):
    reach, pick, release = door
    kin = reach.kin["left"]
    low = [reach.torso_inv @ pose @ GRASP.tool_in_part for pose in carry_poses(pick, release, LOW_LIFT_M)]
    starts = carry_sweep.first_solutions(kin, low[0])
    tracks = [t for t in (carry_sweep._track(kin, low, s) for s in starts) if t is not None]
    assert tracks and all(kin.within_limits(q) for q in tracks[0])
    assert arm_sweep(reach, "left", GRASP, pick, release) is not None
    monkeypatch.setattr(carry_sweep, "LIFTS_M", (LIFT_M,))  # the 12 cm carry alone: refused
    assert arm_sweep(reach, "left", GRASP, pick, release) is None
