"""Grasps on thin panels lying flat on the table, as a CAD export gives them: edge grasps whose
fingers do not reach into the table, two-arm pairs for a panel one gripper cannot hold, and a
failure that says why the best proposal was dropped."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from conftest import scene_world

from pr2_assembly.arm_planning import grasps as gr
from pr2_assembly.arm_planning.grasp_choice import candidates
from pr2_assembly.arm_planning.grasp_clearance import grasp_sets, scene_clearance
from pr2_assembly.arm_planning.grasp_load import HOLD_MARGIN, grasp_utilisation, pair_utilisation
from pr2_assembly.model import Grasp, load_task
from pr2_assembly.model.collision import CollisionWorld
from pr2_assembly.model.geometry import pose_from_xyzrpy
from pr2_assembly.pipeline import InProcessBackend, Settings, assemble

TABLE_FRONT_X = 0.35  # the work table of the shipped worlds spans x 0.35 .. 1.05, top at 0.6 m
TABLE_TOP_Z = 0.6


def open_panel(size) -> trimesh.Trimesh:
    """A board without its left edge face, every triangle with its own corners (as CAD exports)."""
    box = trimesh.creation.box(size)
    triangles = box.triangles[box.face_normals[:, 1] < 0.5]
    faces = np.arange(3 * len(triangles)).reshape(-1, 3)
    return trimesh.Trimesh(triangles.reshape(-1, 3), faces, process=False)


def panel_task(world_copy, size, overhang: float = 0.06, robot_x: float = 0.0):
    """three_blocks with one panel lying flat on the table, ``overhang`` m over its front edge,
    to be laid on a stand (a 10 cm block) that its front edge overhangs; the robot at ``robot_x``."""
    folder, data, save = world_copy("three_blocks")
    data["robot"]["base_pose"][0] = robot_x
    open_panel(size).export(folder / "meshes" / "panel.stl")
    trimesh.creation.box((0.10, 0.30, 0.10)).export(folder / "meshes" / "stand.stl")
    stand_x = max(0.60, TABLE_FRONT_X + size[0] - overhang + 0.13)
    stand = {"name": "stand", "mesh": "meshes/stand.stl", "pose": [stand_x, 0, 0.65, 0, 0, 0]}
    data["obstacles"].append(stand)
    panel = data["parts"][0]
    panel.pop("grasps")
    x = TABLE_FRONT_X + size[0] / 2 - overhang
    panel.update(
        name="panel",
        mesh="meshes/panel.stl",
        initial=[x, -0.15, TABLE_TOP_Z + size[2] / 2, 0, 0, 0],
        goal=[stand_x, 0.0, 0.70 + size[2] / 2, 0, 0, 0],
    )
    data["parts"] = [panel]
    return load_task(save())


def _screened(task):
    part = task.part("panel")
    rejected: list[str] = []
    kept = list(grasp_sets(part, np.array([part.initial, part.goal]), 0, scene_world(task), rejected))[-1]
    return part, kept, rejected


def test_an_open_panel_has_the_centre_of_mass_of_its_solid(world_copy):
    part = panel_task(world_copy, (0.24, 0.40, 0.012)).part("panel")
    assert not part.mesh.is_watertight
    np.testing.assert_allclose(part.mesh.center_mass, 0.0, atol=1e-9)  # trimesh alone: 2.7 cm off
    assert part.mass == pytest.approx(600.0 * 0.24 * 0.40 * 0.012, rel=1e-6)


def test_a_flat_panel_gets_edge_grasps_over_the_overhang_and_none_into_the_table(world_copy):
    task = panel_task(world_copy, (0.24, 0.40, 0.012))
    part, kept, rejected = _screened(task)
    assert kept and rejected, "edge grasps over the back edge go into the table and are dropped"
    assert all("the gripper hits work_table" in r for r in rejected)
    for grasp in kept:
        tool = part.initial @ grasp.tool_in_part
        assert tool[0, 3] < TABLE_FRONT_X, "the fingers close over the edge that overhangs"
        assert abs(tool[:3, 1] @ [0, 0, 1]) > 0.99, "the fingers close across the panel's thickness"
        places = [("pick", part.initial), ("place", part.goal)]
        assert not scene_clearance(scene_world(task), "panel", grasp, places)


@pytest.mark.parametrize(
    ("size", "robot_x", "arms"),
    [((0.24, 0.40, 0.012), 0.0, 1), ((0.28, 0.50, 0.018), -0.15, 2)],  # 0.69 kg; 1.51 kg: two arms
)
def test_a_flat_panel_is_planned_and_placed_end_to_end(world_copy, size, robot_x, arms):
    task = panel_task(world_copy, size, robot_x=robot_x)
    report = assemble(task, Settings(seed=0, attempts=1), InProcessBackend(task), progress=lambda _m: None)
    assert report.success, report.message
    (step,) = report.arm_plan.motions
    assert len(step.grasps) == arms
    for grasp in step.grasps:
        assert not scene_clearance(scene_world(task), "panel", grasp, [("pick", task.part("panel").initial)])
    assert report.steps[0].executed and report.steps[0].position_error_m < 0.01


def test_a_panel_too_heavy_for_one_gripper_gets_two_arm_pairs_that_hold(world_copy):
    task = panel_task(world_copy, (0.28, 0.50, 0.018))
    part, kept, _rejected = _screened(task)
    dense = np.array([part.initial, part.goal])
    assert all(grasp_utilisation(part, g, dense[:, :3, :3]) > HOLD_MARGIN for g in kept)
    trials, notes = candidates(task, part, kept, dense)
    assert trials and all(len(c.sides) == 2 for c in trials)
    assert set(notes) >= {g.name for g in kept if g.name.startswith("auto_")}
    for cand in trials:
        right, left = (part.initial @ cand.grasps[s].tool_in_part for s in ("right", "left"))
        assert right[1, 3] < left[1, 3] and np.linalg.norm(right[:3, 3] - left[:3, 3]) >= 0.15
        assert pair_utilisation(part, cand.grasps, dense[:, :3, :3]) <= HOLD_MARGIN


def test_two_grippers_share_the_weight_by_the_lever_rule(world_copy):
    part = panel_task(world_copy, (0.28, 0.50, 0.018)).part("panel")
    over_edge = gr.propose_grasps(part.mesh, seed=0)[0]

    def slid(dy: float) -> Grasp:
        pose = over_edge.tool_in_part.copy()
        pose[:3, 3] += [0.0, dy, 0.0]
        return Grasp(f"slid_{dy}", "any", pose, over_edge.width)

    single = grasp_utilisation(part, over_edge)  # the tilt about the edge decides
    centred = pair_utilisation(part, {"right": slid(-0.12), "left": slid(0.12)})
    lopsided = pair_utilisation(part, {"right": slid(0.05), "left": slid(0.2)})  # both on one side
    assert centred == pytest.approx(single / 2.0, rel=1e-6)  # each carries half the moment
    assert lopsided >= centred


def test_a_panel_flat_on_the_table_names_the_best_rejected_proposal(world_copy):
    task = panel_task(world_copy, (0.24, 0.40, 0.012), overhang=-0.05)  # 5 cm in from the edge
    report = assemble(task, Settings(seed=0, attempts=1, stop_after="arm"), InProcessBackend(task))
    assert not report.success
    assert "panel" in report.message and "rejected against the scene (best: auto_0 at pick" in report.message
    assert "the gripper hits work_table" in report.message


def test_a_panel_tilted_onto_a_block_gets_grasps_over_its_raised_edge(world_copy):
    task = panel_task(world_copy, (0.24, 0.40, 0.012))
    tilt = np.radians(15.0)  # the near edge (towards the robot) raised onto a block
    pose = pose_from_xyzrpy([0.55, -0.15, 0.0, 0.0, tilt, 0.0])
    corners = pose @ np.array([[x, y, -0.006, 1.0] for x in (-0.12, 0.12) for y in (-0.2, 0.2)]).T
    pose[2, 3] = TABLE_TOP_Z - corners[2].min()  # the far bottom edge on the table
    block_x, normal = 0.52, pose[:3, 2]  # under the panel, 7 cm in from its raised edge
    x_far = block_x + 0.02  # the block's top edge under the panel's bottom face, 0.5 mm clear
    under = pose[2, 3] + (-0.006 - normal[0] * (x_far - pose[0, 3])) / normal[2] - 0.0005 - TABLE_TOP_Z
    world = CollisionWorld()
    for obstacle in task.obstacles:
        world.add(obstacle.name, obstacle.mesh, obstacle.pose)
    block = trimesh.creation.box((0.04, 0.3, under))
    world.add("block", block, pose_from_xyzrpy([block_x, -0.15, TABLE_TOP_Z + under / 2, 0, 0, 0]))
    part = task.part("panel")
    rejected: list[str] = []
    kept = list(grasp_sets(part, np.array([pose, part.goal]), 0, world, rejected))[-1]
    assert kept
    for grasp in kept:
        tool = pose @ grasp.tool_in_part
        assert tool[0, 3] < block_x, "over the raised near edge, not the one on the table"
        assert abs(tool[:3, 1] @ normal) > 0.99, "across the panel's thickness"
        assert not scene_clearance(world, "panel", grasp, [("pick", pose)]), "clear of table and block"
