"""Automatic grasp proposals are screened against the scene: a flat panel on the table gets no
proposal whose fingers go into the table, and the reason for the dropped ones is kept."""

from __future__ import annotations

import numpy as np
import trimesh
from conftest import scene_world

from pr2_assembly.arm_planning.grasp_clearance import grasp_sets, rejection_note, scene_clearance
from pr2_assembly.arm_planning.grasps import proposed_grasps
from pr2_assembly.model import load_task


def _flat_panel_task(world_copy):
    folder, data, save = world_copy("three_blocks")
    trimesh.creation.box((0.2, 0.08, 0.012)).export(folder / "meshes" / "panel.stl")
    panel = data["parts"][0]
    panel.update(
        mesh="meshes/panel.stl", initial=[0.5, 0.12, 0.606, 0, 0, 0], goal=[0.5, 0.12, 0.606, 0, 0, 0]
    )
    panel.pop("grasps")
    return load_task(save())


def test_flat_panel_proposals_into_the_table_are_dropped_with_a_reason(world_copy):
    task = _flat_panel_task(world_copy)
    part = task.part("block_a")
    world = scene_world(task)
    dense = np.array([part.initial, part.goal])
    proposals = proposed_grasps(part, part.initial)
    into_table = [g for g in proposals if scene_clearance(world, part.name, g, [("pick", part.initial)])]
    assert into_table, "a 12 mm panel lying flat must have proposals whose fingers reach the table"
    rejected: list[str] = []
    sets = list(grasp_sets(part, dense, 0, world, rejected))
    kept = sets[-1]
    assert len(kept) + len(rejected) == len(proposals)
    assert all(not scene_clearance(world, part.name, g, [("pick", part.initial)]) for g in kept)
    assert "the gripper hits work_table" in rejection_note(rejected)


def test_listed_grasps_are_not_screened(world_copy):
    task = load_task(world_copy("three_blocks")[2]())
    part = task.part("block_a")
    sets = list(grasp_sets(part, np.array([part.initial]), 0, scene_world(task), []))
    assert sets[0] == part.grasps
