"""The standing rule's tip margin and the one centre of mass (task_planning/standing.py,
model/solids.py, simulation/sim_parts.py) on the real FurnitureBench chair on its front.

On its front the chair's search found seat, leg2, back: a group whose centre of mass lies 0.13 mm
inside the seat's 30 mm strip, 69 mm up (0.11 deg from tipping over). The rule asks a standing
group to tilt ``MIN_TIP_ANGLE_RAD`` (2 deg) before its centre passes over its support's edge.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import trimesh
from fb_models import fb_on_table

from pr2_assembly.authoring.assembled_model import on_side
from pr2_assembly.authoring.furniture_bench import files_root
from pr2_assembly.model.solids import solid_centre_of_mass
from pr2_assembly.simulation.sim_parts import part_mass
from pr2_assembly.task_planning.disassembly import AssemblyModel
from pr2_assembly.task_planning.standing import (
    MIN_TIP_ANGLE_RAD,
    group_com,
    group_ground,
    tip_angle_rad,
    topple_reason,
)

needs_files = pytest.mark.skipif(
    not (files_root() / "furniture_bench" / "config.py").is_file(),
    reason="FurnitureBench files not fetched (make setup)",
)


def _box_at(z_bottom: float, extents) -> np.ndarray:
    box = trimesh.creation.box(extents)
    box.apply_translation((0.0, 0.0, z_bottom + extents[2] / 2.0))
    return np.asarray(box.vertices)


def test_tip_angle_is_the_tilt_that_takes_the_centre_over_the_nearest_edge():
    ground = _box_at(0.0, (0.03, 0.10, 0.02))
    ground = ground[ground[:, 2] < 1e-9]  # the bottom face's corners: a 30 x 100 mm footprint
    centre = np.array([0.0, 0.0, 0.064])
    assert math.degrees(tip_angle_rad(centre, ground)) == pytest.approx(
        math.degrees(math.atan2(0.015, 0.064))
    )
    edge = np.array([0.01487, 0.0, 0.069])  # 0.13 mm inside the +x edge, 69 mm up: the chair's
    assert math.degrees(tip_angle_rad(edge, ground)) == pytest.approx(0.108, abs=0.002)
    assert tip_angle_rad(edge, ground) < MIN_TIP_ANGLE_RAD < tip_angle_rad(centre, ground)
    assert tip_angle_rad(np.array([0.02, 0.0, 0.05]), ground) < 0.0  # outside
    # a line or point contact (a group on a rod's line, say; single parts never reach this
    # rule) is a knife edge: no tilt at all, refused however high or low its centre
    line = ground[np.isclose(ground[:, 0], 0.015)]  # the +x edge alone: a 100 mm line
    assert len(line) == 2
    assert tip_angle_rad(np.array([0.015, 0.0, 0.064]), line) == pytest.approx(0.0, abs=1e-12)
    assert tip_angle_rad(np.array([0.0, 0.0, 0.064]), line) == pytest.approx(-math.atan2(0.015, 0.064))
    assert tip_angle_rad(np.array([0.015, 0.0, 0.064]), line[:1]) < 0.0  # a point, 50 mm off
    assert tip_angle_rad(np.array([0.015, 0.0, 0.064]), line) < MIN_TIP_ANGLE_RAD


def test_a_centre_just_beyond_or_on_a_line_says_how_far_beyond_it_lies():
    """The 1 mm allowance lets nothing through the tip margin: a centre 0.5 mm beyond the
    footprint, or over a line contact, is a knife edge worded in mm, not a negative angle."""
    from pr2_assembly.task_planning.standing import _knife_edge_reason

    ground = _box_at(0.0, (0.03, 0.10, 0.02))
    ground = ground[ground[:, 2] < 1e-9]
    just_out = _knife_edge_reason(["a", "b"], np.array([0.0155, 0.0, 0.05]), ground, "table")
    assert just_out.startswith("a, b stand on a knife edge on table: their centre of mass, 50 mm up,")
    assert "lies 0.5 mm beyond the edge of where they touch, 2 deg needed" in just_out
    line = ground[np.isclose(ground[:, 0], 0.015)]
    on_line = _knife_edge_reason(["a", "b"], np.array([0.015, 0.0, 0.05]), line, "table")
    assert "lies 0.0 mm beyond the edge" in on_line and "deg of tilt" not in on_line
    inside = _knife_edge_reason(["a", "b"], np.array([0.0149, 0.0, 0.05]), ground, "table")
    assert "tips over at 0.11 deg of tilt, 2 deg needed" in inside


@pytest.fixture(scope="module")
def chair_front(tmp_path_factory):
    """The real chair on its +y side (its front) at its goals, as an AssemblyModel."""
    model = fb_on_table("chair")
    side = on_side(model, "side_+y", None)
    return AssemblyModel(side.goal_task(Path(tmp_path_factory.mktemp("chair")) / "chair")).build()


def _box_inertia(mass: float, extents, centre, about) -> np.ndarray:
    """(3, 3) inertia of a uniform box about point ``about`` (parallel-axis rule)."""
    x, y, z = np.square(extents)
    d = np.asarray(centre, float) - np.asarray(about, float)
    own = mass / 12.0 * np.diag([y + z, x + z, x + y])
    return own + mass * (d @ d * np.eye(3) - np.outer(d, d))


def test_the_simulator_weighs_an_l_about_its_solid_centre():
    """An L of two boxes, 100 x 20 x 20 mm lying and 20 x 20 x 80 mm standing on its end: the
    simulator's body (part_mass) has the solid's centre and the boxes' inertia summed about it
    (mass by volume), which trimesh's integral over the closed surface agrees with."""
    from types import SimpleNamespace

    pieces = [((0.10, 0.02, 0.02), (0.05, 0.01, 0.01)), ((0.02, 0.02, 0.08), (0.01, 0.01, 0.06))]
    boxes = []
    for extents, centre in pieces:
        box = trimesh.creation.box(extents)
        box.apply_translation(centre)
        boxes.append(box)
    mesh, mass = trimesh.util.concatenate(boxes), 0.3
    _shapes, com, inertia = part_mass(SimpleNamespace(name="L", mesh=mesh, mass=mass))
    volumes = np.array([np.prod(extents) for extents, _ in pieces])
    masses = mass * volumes / volumes.sum()
    expected_com = masses @ np.array([centre for _, centre in pieces]) / mass
    assert np.allclose(com, expected_com, atol=1e-12) and com[0] == pytest.approx(0.29 / 9.0)
    summed = sum(_box_inertia(m, e, c, expected_com) for m, (e, c) in zip(masses, pieces))
    assert np.allclose(inertia, summed, rtol=1e-9, atol=1e-15)
    solid = mesh.copy()
    solid.density = mass / solid.volume
    assert np.allclose(inertia, solid.moment_inertia, rtol=1e-9, atol=1e-15)
    assert inertia[0, 2] > 1e-5  # the L's product of inertia: its arms lie off each other's axes


@needs_files
def test_the_chair_back_is_weighed_as_its_closed_solid(chair_front):
    """The back's mesh is closed, so its centre is trimesh's exact one, not the CoACD pieces'
    (their overlapping hulls put it 6.3 mm off)."""
    back = chair_front.task.part("chair_back")
    assert back.mesh.is_volume
    assert np.allclose(solid_centre_of_mass(back.mesh), back.mesh.center_mass, atol=1e-9)


@needs_files
def test_the_chair_on_one_leg_with_its_back_is_refused_as_a_knife_edge(chair_front):
    model = chair_front
    knife = ["chair_back", "chair_leg2", "chair_seat"]
    angle = tip_angle_rad(group_com(model, knife), group_ground(model, knife))
    assert math.degrees(angle) == pytest.approx(0.11, abs=0.02)
    why = topple_reason(model, knife)
    assert "stand on a knife edge" in why and "0.11 deg" in why and "\n" not in why
    whole = [p.name for p in model.task.parts]
    assert math.degrees(tip_angle_rad(group_com(model, whole), group_ground(model, whole))) > 4.0
    assert topple_reason(model, whole) == ""
    assert topple_reason(model, ["chair_leg2", "chair_seat"]) == ""  # seat and one leg: 3.7 mm in


@needs_files
def test_the_no_order_line_names_the_standing_rules_that_refuse_the_free_parts(chair_front):
    """The search is left with seat, legs and back: the back and each leg are free to leave but
    refused (the back rocks the leaning pair over; a leg leaves a knife edge); the one line
    says so rather than naming a blocked pair."""
    from pr2_assembly.task_planning import explain_no_order

    stuck = ["chair_back", "chair_leg1", "chair_leg2", "chair_seat"]
    line = explain_no_order(chair_front.task, stuck)
    assert "\n" not in line
    assert line.startswith("chair_back leaves along ") and "rock over" in line
    assert "chair_leg1 leaves along " in line and "chair_leg2 leaves along " in line
    assert line.count("stand on a knife edge") == 2 and "chair_seat leaves" not in line
