"""The rock-over rule (task_planning/rocking.py) on the real FurnitureBench chair on its front.

In the simulator (bench/RESULTS.md, "chairtip") seat and legs lean 1.4 deg onto the legs'
fronts; when the hand lets go of the back the group falls back level and rocks on over the
seat's other edge. These numbers are the chair's own, from its meshes at the written goals.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from fb_models import fb_on_table

from pr2_assembly.authoring.assembled_model import on_side
from pr2_assembly.authoring.furniture_bench import files_root
from pr2_assembly.model.solids import solid_centre_of_mass
from pr2_assembly.simulation import Simulation
from pr2_assembly.simulation.sim_fasten import fasten_if_seated
from pr2_assembly.task_planning.rocking import (
    lean_angle_rad,
    lean_drop_m,
    needed_inside_m,
    rock_reason,
    rocks_over,
    tip_barrier_m,
)

needs_files = pytest.mark.skipif(
    not (files_root() / "furniture_bench" / "config.py").is_file(),
    reason="FurnitureBench files not fetched (make setup)",
)


def test_a_low_group_well_inside_does_not_rock_over_and_a_tall_one_does():
    lean = lean_angle_rad(0.0015, 0.06)
    assert math.degrees(lean) == pytest.approx(1.43, abs=0.01)
    assert not rocks_over(0.02, 0.025, 0.03, lean)  # 20 mm inside at 30 mm: a 6 mm barrier
    assert rocks_over(0.005, 0.025, 0.064, lean)
    needed = needed_inside_m(0.025, 0.064, lean)
    assert tip_barrier_m(needed, 0.064) == pytest.approx(lean_drop_m(0.025, 0.064, lean), abs=1e-9)
    assert lean_drop_m(0.025, 0.064, 0.0) == 0.0 and needed_inside_m(0.025, 0.064, 0.0) == 0.0


@pytest.fixture(scope="module")
def chair_front(tmp_path_factory):
    """The real chair on its +y side (its front) at its goals, and the table top's height."""
    model = fb_on_table("chair")
    side = on_side(model, "side_+y", None)
    return side.goal_task(Path(tmp_path_factory.mktemp("chair")) / "chair"), side.surface.z


@needs_files
def test_the_chair_on_its_front_rocks_over_when_the_back_lands(chair_front):
    task, top = chair_front
    parts = {p.name: p for p in task.parts}
    world = {n: p.mesh.copy().apply_transform(p.goal) for n, p in parts.items()}
    seat = world["chair_seat"].vertices
    strip = seat[seat[:, 2] <= top + 1e-3]  # the seat's front edge on the table
    low_y, high_y = strip[:, 1].min(), strip[:, 1].max()
    assert (high_y - low_y) * 1000 == pytest.approx(30.0, abs=0.5)

    def com(names):
        masses = np.array([parts[n].mass for n in names])
        centres = [(parts[n].goal @ np.append(solid_centre_of_mass(parts[n].mesh), 1.0))[:3] for n in names]
        return masses @ np.array(centres) / masses.sum()

    legs = ["chair_leg1", "chair_leg2"]
    fronts = np.concatenate([world[n].vertices for n in legs])
    gap = fronts[:, 2].min() - top
    reach = fronts[:, 1].max() - high_y  # the legs' far ends, beyond the strip's +y edge
    lean = lean_angle_rad(gap, reach)
    assert gap * 1000 == pytest.approx(1.5, abs=0.1)
    assert math.degrees(lean) == pytest.approx(1.4, abs=0.1)  # the simulator: 1.385 deg
    before = com(["chair_seat", *legs])
    assert (before[1] - high_y) * 1000 == pytest.approx(3.4, abs=0.2)  # beyond: it leans on the legs
    after = com(["chair_seat", *legs, "chair_back"])
    inside, height = after[1] - low_y, after[2] - top
    assert inside * 1000 == pytest.approx(5.6, abs=0.1) and height * 1000 == pytest.approx(63.8, abs=0.2)
    barrier = tip_barrier_m(inside, height)
    drop = lean_drop_m(high_y - after[1], height, lean)
    assert barrier * 1000 == pytest.approx(0.25, abs=0.01)
    assert drop * 1000 == pytest.approx(0.58, abs=0.02)
    assert rocks_over(inside, high_y - after[1], height, lean)  # as the simulator shows
    assert needed_inside_m(high_y - after[1], height, lean) * 1000 == pytest.approx(8.6, abs=0.1)


def _tilt_deg(sim, name: str) -> float:
    return math.degrees(math.acos(min(1.0, sim.part_poses()[name][2, 2])))


def _put(sim, name: str, pose: np.ndarray) -> None:
    part = sim.parts[name]
    part.body.setPosition(tuple(pose[:3, 3] + pose[:3, :3] @ part.com))
    part.body.setRotation(tuple(pose[:3, :3].ravel()))
    part.body.setLinearVel((0.0, 0.0, 0.0))
    part.body.setAngularVel((0.0, 0.0, 0.0))
    part.wake()


@needs_files
def test_the_simulator_keeps_the_level_chair_and_tips_the_leaning_one(chair_front):
    """No hand: the back fastened at its goal on the level seat and legs stands; fastened on
    them leaning on the legs' fronts (as they stand after step 2) the group rocks over."""
    task, _top = chair_front
    sim = Simulation(task)
    sim.reset()
    assert all(np.allclose(p.initial, p.goal) for p in task.parts)  # every part at its goal
    for nut in ("chair_nut1", "chair_nut2"):  # they go on after the back
        _put(sim, nut, _away(task, nut))
    for name in ("chair_leg1", "chair_leg2", "chair_back"):
        assert fasten_if_seated(sim, name) == ("chair_seat",)
    sim.step(300)
    assert _tilt_deg(sim, "chair_seat") < 0.05  # level it stands (5.0 deg from tipping)
    sim.unfasten("chair_back")
    _put(sim, "chair_back", _away(task, "chair_back"))
    sim.run_until_settled(max_s=1.0)
    lean = _tilt_deg(sim, "chair_seat")
    assert lean == pytest.approx(1.4, abs=0.1)  # onto the legs' fronts
    _put(sim, "chair_back", task.part("chair_back").goal)
    assert fasten_if_seated(sim, "chair_back") == ("chair_seat",)
    sim.step(600)
    assert _tilt_deg(sim, "chair_seat") > 20.0  # over the strip's other edge (the run: 31 deg)


def _away(task, name: str) -> np.ndarray:
    """2 m off along x, just above the floor: out of the chair's way."""
    pose = np.eye(4)
    pose[:3, 3] = task.part(name).goal[:3, 3] + (2.0, 0.0, 0.0)
    pose[2, 3] = 0.15
    return pose


@needs_files
def test_the_removal_search_refuses_the_back_on_the_leaning_pair_and_takes_it_on_one_leg(chair_front):
    """rock_reason as the search calls it: the back put on seat and both legs (leaning 1.4 deg on
    the legs' fronts) rocks the group over; on seat and one leg (no lean) it does not."""
    from pr2_assembly.task_planning.disassembly import AssemblyModel

    task, _ = chair_front
    model = AssemblyModel(task).build()
    leaning = rock_reason(model, {"chair_seat", "chair_leg1", "chair_leg2"}, "chair_back")
    assert "fall back level and rock over" in leaning and "\n" not in leaning
    measured = re.search(r"([\d.]+) mm inside the edge, ([\d.]+) mm needed", leaning)
    inside, needed = float(measured[1]), float(measured[2])
    assert inside == pytest.approx(5.6, abs=0.3) and needed > inside
    assert rock_reason(model, {"chair_seat", "chair_leg2"}, "chair_back") == ""


def test_the_edge_rocked_over_is_the_one_the_fall_carries_the_centre_to():
    """A 30 x 100 mm strip leaned on about its +y edge: falling back carries the centre along -y,
    so the -y edge is the one rocked over; the x ends, along the fall, never are."""
    from pr2_assembly.task_planning.rocking import _edges, _rolled_over_inside

    strip = np.array([[-0.05, 0.0], [0.05, 0.0], [0.05, 0.03], [-0.05, 0.03]])
    centre = np.array([0.049, 0.0056])  # 1 mm from the +x end, 5.6 mm from the -y edge
    inside = _rolled_over_inside(centre, _edges(strip), np.array([0.0, 1.0]))
    assert inside == pytest.approx(0.0056)
    assert _rolled_over_inside(centre, _edges(strip[:2]), np.array([1.0, 0.0])) is None  # along it


def test_a_slanted_fall_rocks_over_the_edge_its_ray_meets_not_the_nearest_facing_one():
    """Near the -x end, leaning 5 deg off +y: the fall's ray meets the -y edge 5.6 mm on (after
    5.62 mm), the -x end only after 11.5 mm though it is 1 mm away. Taking the nearest edge
    the fall faces (the old rule) would have judged 1.0 mm."""
    from pr2_assembly.task_planning.rocking import _edges, _rolled_over_inside

    strip = np.array([[-0.05, 0.0], [0.05, 0.0], [0.05, 0.03], [-0.05, 0.03]])
    centre = np.array([-0.049, 0.0056])
    slant = np.radians(5.0)
    lean_normal = np.array([np.sin(slant), np.cos(slant)])
    assert _rolled_over_inside(centre, _edges(strip), lean_normal) == pytest.approx(0.0056)
    facing = [float((b - centre) @ n) for b, n in _edges(strip) if float(n @ lean_normal) < -1e-9]
    assert min(facing) == pytest.approx(0.0010)  # the old rule's answer
