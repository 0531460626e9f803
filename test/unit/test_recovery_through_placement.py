"""A recovery's set-down on another face (issue 26, :mod:`pr2_assembly.pipeline.through_placement`):
the real state where ``bench recover``'s push left three_blocks' block_b on its side (seed 1
push@3), with block_a at its goal."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from conftest import WORLDS
from scipy.spatial import Delaunay

from pr2_assembly.arm_planning import scene_clearance
from pr2_assembly.model import load_task
from pr2_assembly.model.collision import CollisionBody
from pr2_assembly.pipeline import parking, regrasp, stations
from pr2_assembly.pipeline import through_placement as tp

STATE = json.loads((Path(__file__).parent / "data" / "recover_states.json").read_text())[
    "three_blocks push@3 seed 1"
]
SUPPORT_M = 1e-3  # vertices this close to the lowest one carry the part


def _fallen_block():
    """(task, the recovery's task with every part where it lies, where block_b lies)."""
    task = load_task(WORLDS / STATE["world"])
    poses = {k: np.array(v) for k, v in STATE["poses"].items()}
    return task, stations.station_task(task, task.robot, poses), poses["block_b"]


@pytest.fixture(scope="module")
def fallen():
    """(task, current, lying, the set-downs found for block_b, seed 0), searched once: three
    tests read the same search (seconds each)."""
    task, current, lying = _fallen_block()
    return task, current, lying, tp.placements(current, "block_b", lying, task.part("block_b").goal, seed=0)


def test_a_block_on_its_side_is_set_down_where_one_grasp_picks_it_and_another_carries_it_home(fallen):
    task, current, lying, found = fallen
    block = task.part("block_b")
    up_now, up_then = lying[:3, :3].T @ regrasp.UP, block.initial[:3, :3].T @ regrasp.UP
    assert regrasp.rotation_angle_between(up_now, up_then) > regrasp.FALLEN_TILT_RAD  # on its side
    assert 0 < len(found) <= tp.MAX_PLACEMENTS
    through = found[0]
    assert through.picks and through.carries
    world = regrasp.scene_world(current, "block_b")
    for grasp in through.picks:  # picked where it lies, set down at the spot, one arm, gripper clear
        assert regrasp.one_arm_reaches(current, grasp, (lying, through.pose))
        assert not scene_clearance(world, "block_b", grasp, [("lying", lying), ("set-down", through.pose)])
    for grasp in through.carries:  # picked at the spot, carried to the goal
        assert regrasp.one_arm_reaches(current, grasp, (through.pose, block.goal))
        assert not scene_clearance(world, "block_b", grasp, [("set-down", through.pose)])


def test_the_set_down_rests_on_a_face_on_the_table_clear_of_the_parts_and_their_goals(fallen):
    task, current, _lying, found = fallen
    block = task.part("block_b")
    spot = found[0].pose
    surface = parking.surface_lot(current)
    points = np.asarray(block.mesh.vertices) @ spot[:3, :3].T + spot[:3, 3]
    lowest = points[:, 2].min()
    assert surface.z < lowest <= surface.z + tp.LIFT_M + 1e-6  # dropped 3 mm at most
    assert np.all(points[:, :2] >= np.asarray(surface.lower)) and np.all(
        points[:, :2] <= np.asarray(surface.upper)
    )
    support = points[points[:, 2] <= lowest + SUPPORT_M][:, :2]
    centre = block.mesh.center_mass @ spot[:3, :3].T + spot[:3, 3]
    assert len(support) >= 3 and Delaunay(support).find_simplex(centre[:2]) >= 0  # stable on that face
    world = regrasp.scene_world(current, "block_b")
    for other in current.parts:
        world.add(f"goal of {other.name}", other.mesh, other.goal)
    body = CollisionBody(block.mesh)
    body.set_pose(spot)
    assert not world.collides(body)


def test_resting_orientations_start_with_the_goals_and_hold_each_face_of_a_block():
    task, _current, _lying = _fallen_block()
    block = task.part("block_b")
    turns = tp.resting_orientations(block.mesh, block.goal)
    assert np.allclose(turns[0], block.goal[:3, :3])
    downs = {tuple(np.round(turn.T @ -regrasp.UP, 3)) for turn in turns}  # the face down, part frame
    assert len(downs) == 6


def test_the_placement_grasps_replace_the_parts_picks_first(fallen):
    _task, current, _lying, found = fallen
    through = found[0]
    grasps = tp.with_placement(current, "block_b", through).part("block_b").grasps
    names = [g.name for g in grasps]
    assert names[: len(through.picks)] == [f"{tp.PICK_PREFIX}_{k}" for k in range(len(through.picks))]
    assert names[len(through.picks) :] == [f"{tp.CARRY_PREFIX}_{k}" for k in range(len(through.carries))]


def test_a_set_down_spot_passes_the_object_planners_own_target_check(monkeypatch):
    """kit_side_table seed 0 drop@3: leg_3 dropped beside the top (lifted 1 mm out of contact,
    as the recovery does). The spots next to it clear the top's mesh but not the planner's
    convex pieces of it; the spot found is one the planner accepts as a target."""
    from pr2_assembly.object_planning import Scene, start_blockers
    from pr2_assembly.pipeline import unstick

    state = json.loads((Path(__file__).parent / "data" / "recover_states.json").read_text())[
        "kit_side_table drop@3 seed 0"
    ]
    task = load_task(WORLDS / state["world"])
    poses = {k: np.array(v) for k, v in state["poses"].items()}
    freed, lifted = unstick.free_poses(task, poses, (0.01, float(np.radians(3.0))))
    assert set(lifted) == {"leg_3"}
    current = stations.station_task(task, task.robot, freed)
    leg = current.part("leg_3")
    turn = tp.resting_orientations(leg.mesh, leg.goal)[0]
    spot = tp.free_spot(current, "leg_3", turn, freed["leg_3"])
    assert spot is not None
    assert start_blockers(Scene(current), freed, "leg_3")(spot) == set()
    assert np.linalg.norm(spot[:2, 3] - freed["leg_3"][:2, 3]) <= tp.MAX_SPOT_M
    monkeypatch.setattr(tp, "start_check", lambda *_: lambda _pose: True)  # the meshes alone
    mesh_only = tp.free_spot(current, "leg_3", turn, freed["leg_3"])
    assert start_blockers(Scene(current), freed, "leg_3")(mesh_only) == {"top"}  # what was refused
