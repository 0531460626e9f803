"""One allowance for a listed overlap (issue 27, item 2: one contact model): the loader, the task
planner's exact sweeps, the object planner's contact probe and the simulator's held surfaces
accept the same depth for the same pair. On the real FurnitureBench cabinet, the left door's
clip is drawn into the body's hinge rod (listed at the loader's 6.1 mm); lowered 1 mm on the
rod it measures 6.81 mm, past the listed depth and within it plus the 1 mm tolerance, which all
four accept (the loader alone refused it before); slid 3 cm into the side wall it measures
7.5 mm, which all four refuse."""

from __future__ import annotations

import numpy as np
import pytest
from fb_models import fb_on_table

from pr2_assembly.authoring.furniture_bench import files_root
from pr2_assembly.model.collision import CollisionBody
from pr2_assembly.model.task_checks import penetrations, state_world
from pr2_assembly.object_planning.object_planner import _paddings
from pr2_assembly.object_planning.part_probe import Scene, StepProbes, _allowance
from pr2_assembly.simulation.held_surfaces import HeldSurfaces
from pr2_assembly.task_planning.disassembly import AssemblyModel

FETCHED = (files_root() / "furniture_bench" / "config.py").is_file()
DOOR, BODY, TOP = "cabinet_door_left", "cabinet_body", "cabinet_top"
LISTED_M = 0.0061
DOWN, SIDEWAYS = np.array([0.0, 0.0, -1.0]), np.array([1.0, 0.0, 0.0])
LOWERED_M, SLID_M = 0.001, 0.03

pytestmark = pytest.mark.skipif(not FETCHED, reason="FurnitureBench files not fetched (make setup)")


@pytest.fixture(scope="module")
def cabinet(tmp_path_factory):
    """The cabinet's goal task and the left door's object-planning probes with the body at its
    goal, the top and the right door lifted 1 m away (the door's first step)."""
    assembled = fb_on_table("cabinet")
    task = assembled.goal_task(tmp_path_factory.mktemp("cabinet") / "task")
    poses = {part.name: part.goal.copy() for part in task.parts}
    for name in (TOP, "cabinet_door_right"):
        poses[name][2, 3] += 1.0
    planning = Scene(task)
    paddings = _paddings(task, planning.lengths.clearance, planning.lengths)
    return task, StepProbes.build(planning, poses, DOOR, paddings)


def _moved(task, direction: np.ndarray, distance_m: float) -> np.ndarray:
    pose = task.part(DOOR).goal.copy()
    pose[:3, 3] += distance_m * direction
    return pose


def _judges(task, probes, direction: np.ndarray, distance_m: float) -> dict:
    """``{judge: accepts}`` for the left door moved ``distance_m`` along ``direction`` from its goal."""
    pose = _moved(task, direction, distance_m)
    surfaces = HeldSurfaces(task, [frozenset((DOOR, BODY))])
    sweep = AssemblyModel(task)._surface_check(task.part(DOOR), direction)
    return {
        "loader": BODY not in penetrations(task, state_world(task, "goal"), DOOR, pose),
        "task planner": not sweep(BODY, distance_m),
        "object planner": probes.contact.free(pose, along=direction),
        "simulator": not surfaces.presses(DOOR, pose, BODY, task.part(BODY).goal),
    }


def test_every_judge_allows_a_listed_pair_its_depth_plus_the_tolerance(cabinet):
    task, _probes = cabinet
    assert task.contacts.overlaps == ((BODY, DOOR, pytest.approx(LISTED_M)),)
    assert task.contact_tolerance_m == pytest.approx(0.001)
    allowance = pytest.approx(0.0071, abs=1e-6)  # the listed 6.1 mm plus the 1 mm tolerance
    assert task.contacts.allowance(DOOR, BODY) == allowance  # the loader's and task planner's
    assert task.contacts.allowance(BODY, DOOR) == allowance
    assert _allowance(task, DOOR)(BODY) == allowance  # the object planner's contact probe
    assert HeldSurfaces(task, []).allowed(DOOR, BODY) == allowance  # the simulator's held surfaces
    assert HeldSurfaces(task, []).allowed(BODY, DOOR) == allowance
    assert task.contacts.allowance(DOOR, TOP) == pytest.approx(0.001)  # not listed: the tolerance
    assert _allowance(task, DOOR)(TOP) == pytest.approx(0.001)


def test_past_the_listed_depth_within_the_tolerance_on_top_all_four_accept(cabinet):
    task, probes = cabinet
    door = CollisionBody(probes.pieces, _moved(task, DOWN, LOWERED_M))
    depth = probes.world.contact_depths(door)[BODY]
    assert LISTED_M < depth <= task.contacts.allowance(DOOR, BODY)  # 6.81 mm
    assert _judges(task, probes, DOWN, LOWERED_M) == dict.fromkeys(
        ("loader", "task planner", "object planner", "simulator"), True
    )


def test_past_the_listed_depth_plus_the_tolerance_all_four_refuse(cabinet):
    task, probes = cabinet
    door = CollisionBody(probes.pieces, _moved(task, SIDEWAYS, SLID_M))
    assert probes.world.contact_depths(door)[BODY] > task.contacts.allowance(DOOR, BODY)  # 7.5 mm
    assert _judges(task, probes, SIDEWAYS, SLID_M) == dict.fromkeys(
        ("loader", "task planner", "object planner", "simulator"), False
    )
