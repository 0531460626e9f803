"""Contact rules in ODE: a zero-clearance peg slides into its hole within the contact tolerance,
a connector listed under ``overlaps`` stays seated through its partner."""

from __future__ import annotations

import sys

import numpy as np
import pytest
import trimesh
from conftest import WORLDS

from pr2_assembly.model import load_task
from pr2_assembly.simulation import Simulation, sim_contacts


def square_frame(outer: float, hole: float, height: float) -> trimesh.Trimesh:
    """One closed shell (as a CAD export): a square block with a square through-hole (m)."""
    o, i, h = outer / 2, hole / 2, height / 2
    corners = [(-1, -1), (1, -1), (1, 1), (-1, 1)]
    vertices = [(r * x, r * y, z) for z in (-h, h) for r in (o, i) for x, y in corners]

    def at(layer: int, inner: int, k: int) -> int:
        return 8 * layer + 4 * inner + k % 4

    faces = []
    for a in range(4):
        b = a + 1
        faces += [[at(1, 0, a), at(1, 0, b), at(1, 1, b)], [at(1, 0, a), at(1, 1, b), at(1, 1, a)]]  # top
        faces += [[at(0, 0, a), at(0, 1, b), at(0, 0, b)], [at(0, 0, a), at(0, 1, a), at(0, 1, b)]]  # bottom
        faces += [[at(0, 0, a), at(0, 0, b), at(1, 0, b)], [at(0, 0, a), at(1, 0, b), at(1, 0, a)]]  # outside
        faces += [[at(0, 1, a), at(1, 1, b), at(0, 1, b)], [at(0, 1, a), at(1, 1, a), at(1, 1, b)]]  # hole
    return trimesh.Trimesh(np.array(vertices), np.array(faces), process=False)


def _two_parts(world_copy, meshes: dict, poses: dict, **top):
    """three_blocks with two grasp-less parts: name -> mesh, name -> (initial, goal) xyz."""
    folder, data, save = world_copy("three_blocks")
    parts = []
    for item, (name, mesh) in zip(data["parts"], meshes.items()):
        mesh.export(folder / "meshes" / f"{name}.stl")
        item.pop("grasps")
        start, goal = poses[name]
        item.update(name=name, mesh=f"meshes/{name}.stl", initial=[*start, 0, 0, 0], goal=[*goal, 0, 0, 0])
        parts.append(item)
    data["parts"] = parts
    data.update(top)
    return load_task(save())


def _settle(task, steps: int, **rules) -> dict:
    sim = Simulation(task)
    for name, value in rules.items():
        setattr(sim.contact_rules, name, value)
    sim.step(steps)
    return sim.part_poses()


def test_a_zero_clearance_peg_slides_into_its_hole(world_copy):
    # The frame's ODE boxes, fitted to its CoACD pieces, reach 0.4 mm into the 20 mm hole.
    meshes = {"frame": square_frame(0.08, 0.02, 0.04), "peg": trimesh.creation.box((0.02, 0.02, 0.06))}
    poses = {"frame": ((0.6, 0.3, 0.62),) * 2, "peg": ((0.6003, 0.3, 0.672), (0.6, 0.3, 0.63))}
    task = _two_parts(world_copy, meshes, poses)
    assert task.contact_tolerance_m == 0.001
    seated = _settle(task, 1500)
    assert abs(seated["peg"][2, 3] - 0.63) < 0.0015, "the peg went down its hole onto the table"
    assert np.linalg.norm(seated["frame"][:3, 3] - task.part("frame").goal[:3, 3]) < 0.0015
    jammed = _settle(task, 1500, margins={})  # exact contacts: the peg rests on the fitted walls
    assert jammed["peg"][2, 3] > 0.665


def test_a_listed_overlap_is_not_pushed_apart_once_seated(world_copy):
    # A dowel drawn solid through an undrilled board, standing on the table: 20 mm overlap.
    meshes = {
        "board": trimesh.creation.box((0.1, 0.1, 0.02)),
        "dowel": trimesh.creation.cylinder(radius=0.005, height=0.04, sections=16),
    }
    poses = {"board": ((0.6, 0.3, 0.61),) * 2, "dowel": ((0.6, 0.3, 0.62),) * 2}
    task = _two_parts(world_copy, meshes, poses, overlaps=[["dowel", "board", 0.021]])
    kept = _settle(task, 1000)
    assert np.linalg.norm(kept["dowel"][:3, 3] - [0.6, 0.3, 0.62]) < 0.001
    pushed = _settle(task, 1000, overlaps={})
    assert pushed["dowel"][2, 3] > 0.63, "without the rule ODE pushes the dowel out of the board"


def test_a_ctrl_c_in_the_contact_callback_is_not_dropped(monkeypatch):
    # PyODE prints and drops what a collide callback raises; a Ctrl-C landing there was lost.
    sim = Simulation(load_task(WORLDS / "three_blocks"))
    calls = []

    def interrupted(*_args):
        calls.append(1)
        raise KeyboardInterrupt

    monkeypatch.setattr(sim_contacts, "near", interrupted)
    with pytest.raises(KeyboardInterrupt):
        sim.step(100)
    assert calls and sim.steps < 100  # raised after the first collide pass that met it


def test_a_ctrl_c_at_the_callbacks_first_instruction_is_raised_unprinted(monkeypatch, capsys):
    # Python raises a pending Ctrl-C at a function's first instruction: in the callback itself,
    # before any try in it. PyODE then printed a traceback and dropped it; the run went on.
    sim = Simulation(load_task(WORLDS / "three_blocks"))
    hooks = sys.excepthook, sys.unraisablehook

    def interrupted(*_args):
        raise KeyboardInterrupt

    monkeypatch.setattr(sim, "_near", interrupted)
    with pytest.raises(KeyboardInterrupt):
        sim.step(100)
    assert sim.steps < 100 and "Traceback" not in capsys.readouterr().err
    assert (sys.excepthook, sys.unraisablehook) == hooks  # restored
    assert getattr(sys, "last_value", None) is None  # nothing keeps the world alive
