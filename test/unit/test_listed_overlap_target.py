"""The object planner's end-pose check allows a listed overlap as the task planner's sweeps do
(issue 27, item 2: one contact model): on the real FurnitureBench cabinet, the left door's clip
is drawn 6.1 mm into the body's hinge rod (a listed overlap). Let go 5 cm short of its goal on
the rod (its push release), the door is a valid target measured along its approach (4.75 mm);
FCL's EPA read the slide itself (11.9 mm) and refused it. One 3 mm deeper into the rod is not."""

from __future__ import annotations

import numpy as np
import pytest
from fb_models import fb_on_table

from pr2_assembly.authoring.furniture_bench import files_root
from pr2_assembly.model.collision import CollisionBody
from pr2_assembly.model.errors import ErrorCode
from pr2_assembly.model.plan_types import Step
from pr2_assembly.object_planning.object_lines import StepError
from pr2_assembly.object_planning.object_planner import _paddings
from pr2_assembly.object_planning.part_probe import Scene, StepProbes
from pr2_assembly.object_planning.request_checks import check_endpoints

FETCHED = (files_root() / "furniture_bench" / "config.py").is_file()
DOOR, BODY = "cabinet_door_left", "cabinet_body"
ALONG_ROD = np.array([0.0, -1.0, 0.0])  # the goal task's body lies on its back; rods along y
RELEASE_M = 0.05  # let go this far short of the goal on the rod (make_task's push)

pytestmark = pytest.mark.skipif(not FETCHED, reason="FurnitureBench files not fetched (make setup)")


@pytest.fixture(scope="module")
def door_probes(tmp_path_factory):
    """The left door's probes with the body at its goal; the top (which caps the rods' open end)
    and the right door not yet placed (lifted 1 m), as at the cabinet's first step."""
    assembled = fb_on_table("cabinet")
    task = assembled.goal_task(tmp_path_factory.mktemp("cabinet") / "task")
    poses = {part.name: part.goal.copy() for part in task.parts}
    for name in ("cabinet_top", "cabinet_door_right"):
        poses[name][2, 3] += 1.0
    planning = Scene(task)
    probes = StepProbes.build(
        planning, poses, DOOR, _paddings(task, planning.lengths.clearance, planning.lengths)
    )
    return task, probes


def _released(task, lowered_m: float = 0.0) -> np.ndarray:
    pose = task.part(DOOR).goal.copy()
    pose[:3, 3] += RELEASE_M * ALONG_ROD - np.array([0.0, 0.0, lowered_m])
    return pose


def _step(task, target: np.ndarray) -> Step:
    door = task.part(DOOR)
    return Step(DOOR, "build", start=door.goal + 0.0, target=target, depart=-ALONG_ROD, approach=-ALONG_ROD)


def test_the_overlap_is_listed_and_measured_along_the_slide(door_probes):
    task, probes = door_probes
    assert task.contacts.overlaps == ((BODY, DOOR, pytest.approx(0.0061)),)
    released = CollisionBody(probes.pieces, _released(task))
    assert probes.world.contact_depths(released)[BODY] > 0.0061 + task.contact_tolerance_m  # EPA: the slide
    along = probes.world.contact_depths(released, along=ALONG_ROD)[BODY]
    assert along == pytest.approx(0.00475, abs=1e-4)  # the door's underside under the end wall's top


def test_a_release_within_the_listed_overlap_is_a_valid_target(door_probes):
    task, probes = door_probes
    target = _released(task)
    assert probes.contact.free(target, along=-ALONG_ROD)
    assert not probes.contact.free(target)  # without the motion: EPA's reading, as before
    check_endpoints(probes, _step(task, target))  # raises nothing


def test_a_target_deeper_than_the_listed_overlap_is_in_collision(door_probes):
    task, probes = door_probes
    deeper = _released(task, lowered_m=0.003)
    depth = probes.world.contact_depths(CollisionBody(probes.pieces, deeper), along=ALONG_ROD)[BODY]
    assert depth > 0.0061 + task.contact_tolerance_m
    assert not probes.contact.free(deeper, along=-ALONG_ROD)
    with pytest.raises(StepError, match="target pose is in collision with cabinet_body") as failure:
        check_endpoints(probes, _step(task, deeper))
    assert failure.value.code == ErrorCode.GOAL_IN_COLLISION


def test_backing_out_of_the_release_follows_the_rod(door_probes):
    """The insert's last poses (the line backed out of the target) are measured along it too:
    the door slides off the rod's open end (its top not placed yet)."""
    task, probes = door_probes
    length, reason = probes.line_out(_released(task), ALONG_ROD, 0.01, 0.005, 0.01, 0.3)
    assert reason == "" and 0.01 <= length <= 0.3
