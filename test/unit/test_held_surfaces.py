"""Why a FurnitureBench leg slipped from the gripper in its carry, and the rule that stops it.

On the real square table (FurnitureBench 0.1), the simulator's solid pieces of a threaded leg and
of the top's threaded hole overlap by millimetres at the goal, where the exact triangles meet
within the contact tolerance: the pieces stopped the insertion that the planners (exact
triangles) allow, and the arm pushed the leg out of its grasp. A held part's contacts with its
mating part now count only where the exact triangles press in (:mod:`held_surfaces`)."""

from __future__ import annotations

import types

import numpy as np
import ode
import pytest

from pr2_assembly.arm_planning import grasp_load
from pr2_assembly.authoring.assembled_model import assembled_model
from pr2_assembly.authoring.furniture_bench import files_root, furniture_bench_source
from pr2_assembly.model import load_task
from pr2_assembly.model.geometry import pose_from_xyzrpy
from pr2_assembly.model.solids import solid_shapes
from pr2_assembly.model.task import Grasp
from pr2_assembly.simulation import sim_grasp, sim_shapes
from pr2_assembly.simulation.held_surfaces import HeldSurfaces
from pr2_assembly.simulation.sim_contacts import held_play
from pr2_assembly.simulation.simulation import Simulation

pytestmark = pytest.mark.skipif(
    not (files_root() / "furniture_bench" / "config.py").is_file(),
    reason="FurnitureBench files not fetched (make setup)",
)
TOP, LEG = "square_table_top", "square_table_leg1"
TOLERANCE_M = 1e-3


@pytest.fixture(scope="module")
def task(tmp_path_factory):
    sources = furniture_bench_source("square_table")
    assembled = assembled_model(sources, load_task("worlds/table"), TOP, "no", TOLERANCE_M)
    return assembled.goal_task(tmp_path_factory.mktemp("square_table") / "task")


@pytest.fixture(scope="module")
def sim(task):
    return Simulation(task)


def _parts(task):
    return {p.name: p for p in task.parts}


def _lifted(pose: np.ndarray, dz: float) -> np.ndarray:
    moved = pose.copy()
    moved[2, 3] += dz
    return moved


def _piece_depth(part_a, pose_a, part_b, pose_b) -> float:
    """Deepest ODE contact (m) between the simulator's geoms of two parts at these poses."""

    def geoms(part, pose):
        out = []
        for piece in solid_shapes(part.mesh):
            geom, at = sim_shapes.geom(piece, None), pose @ piece.pose
            geom.setPosition(tuple(at[:3, 3]))
            geom.setRotation(tuple(at[:3, :3].ravel()))
            out.append(geom)
        return out

    depths = [
        c.getContactGeomParams()[2]
        for ga in geoms(part_a, pose_a)
        for gb in geoms(part_b, pose_b)
        for c in ode.collide(ga, gb)
    ]
    return max(depths, default=0.0)


def test_the_pieces_of_a_screwed_leg_overlap_the_top_by_millimetres(task):
    parts = _parts(task)
    leg, top = parts[LEG], parts[TOP]
    assert _piece_depth(leg, leg.goal, top, top.goal) > 3e-3  # the cause: pieces, not surfaces
    assert _piece_depth(leg, _lifted(leg.goal, 0.01), top, top.goal) > 3e-3  # 1 cm short of home
    assert _piece_depth(leg, _lifted(leg.goal, 0.04), top, top.goal) == 0.0


def test_the_exact_surfaces_let_the_held_leg_in_along_its_axis(task):
    parts = _parts(task)
    surfaces = HeldSurfaces(task, [frozenset((LEG, TOP))])
    top = parts[TOP].goal
    for dz in (0.0, 0.003, 0.01, 0.02, 0.03):
        assert not surfaces.presses(LEG, _lifted(parts[LEG].goal, dz), TOP, top), dz


def test_the_exact_surfaces_stop_the_leg_pushed_through_the_top(task):
    parts = _parts(task)
    surfaces = HeldSurfaces(task, [frozenset((LEG, TOP))])
    assert surfaces.presses(LEG, _lifted(parts[LEG].goal, -0.004), TOP, parts[TOP].goal)


def test_a_pair_that_does_not_mate_keeps_its_piece_contacts(task):
    parts = _parts(task)
    surfaces = HeldSurfaces(task, [])
    assert surfaces.presses(LEG, parts[LEG].goal, TOP, parts[TOP].goal)


def test_the_answer_depends_on_the_relative_pose_alone(task):
    parts = _parts(task)
    surfaces = HeldSurfaces(task, [frozenset((LEG, TOP))])
    shift = np.eye(4)
    shift[:3, 3] = (0.3, -0.2, 0.1)
    deep = _lifted(parts[LEG].goal, -0.004)
    assert surfaces.presses(LEG, shift @ deep, TOP, shift @ parts[TOP].goal)
    assert not surfaces.presses(LEG, shift @ parts[LEG].goal, TOP, shift @ parts[TOP].goal)


def _leg_grasp() -> Grasp:
    """The grasp make_task wrote first for the leg (scale 1, worlds/table): from above its free
    end, approaching along its axis, the pads 3 cm apart across it."""
    return Grasp("g0", "any", pose_from_xyzrpy([0.0, 0.01625, 0.000934, 2.972018, 0.0, -np.pi / 2]), 0.0304)


def test_gravity_uses_little_of_the_grasp_and_the_jam_all_of_it(task):
    """The leg weighs tens of grams: its weight uses a few percent of what the pads hold, so a
    slip in its carry is a contact force the planner did not plan. The push the simulator
    measured when the pieces stopped the leg (96 N along the approach) is what breaks it, in the
    planner's model and in the simulator's alike."""
    leg, grasp = _parts(task)[LEG], _leg_grasp()
    patch = grasp_load.contact_patch(leg.mesh, grasp)
    assert patch is not None and patch.lx > 0.02 and patch.lz > 0.015
    assert grasp_load.grasp_utilisation(leg, grasp) < 0.1
    jam = np.array([96.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    planned = float(grasp_load.utilisation(patch, jam)[0])
    sim_patch = sim_grasp.Patch(patch.centre, patch.lx, patch.lz, grasp.width)
    simulated = sim_grasp.Capacity.of(grasp_load.GRIPPER_SQUEEZE_N, 1.0, sim_patch).utilisation(jam)
    assert planned == pytest.approx(simulated) and planned > 0.9


@pytest.mark.parametrize(
    "held, lift_m, kept", [(True, 0.01, False), (False, 0.01, True), (True, -0.004, True)]
)
def test_the_simulator_drops_the_held_legs_piece_contacts_only(sim, task, held, lift_m, kept):
    """In the simulator, the leg 1 cm short of home: held, its pieces' contacts with the top are
    dropped (the exact surfaces meet within the tolerance); let go, they push; held and pushed
    4 mm through the top, they push, but only as deep as the exact surfaces cross."""
    parts = _parts(task)
    pose = _lifted(parts[LEG].goal, lift_m)
    sim.parts[LEG].body.setPosition(tuple(pose[:3, 3] + pose[:3, :3] @ sim.parts[LEG].com))
    assert np.allclose(sim.parts[LEG].pose(), pose)
    if held:
        sim.grasps["left"] = types.SimpleNamespace(part=LEG)
    depths = [
        c.getContactGeomParams()[2]
        for ga in sim.parts[LEG].geoms
        for gb in sim.parts[TOP].geoms
        for c in held_play(sim, ga, gb, ode.collide(ga, gb))
    ]
    sim.grasps.clear()
    assert bool(depths) == kept
    if held and kept:
        excess = sim.contact_rules.surfaces.excess(LEG, pose, TOP, parts[TOP].goal)
        assert 0.0 < max(depths) <= excess + 1e-9 < 0.004
        assert _piece_depth(parts[LEG], pose, parts[TOP], parts[TOP].goal) > excess + 2e-3
