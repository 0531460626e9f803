"""The pipeline by station: a robot out of reach drives, then assembles; base/torso requests."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import WORLDS

from pr2_assembly.base_planning import BaseMove, RobotBody, base_world, time_parameterize
from pr2_assembly.model import load_task
from pr2_assembly.pipeline import InProcessBackend, Settings, assemble
from pr2_assembly.pipeline.stations import base_request, track_checks
from pr2_assembly.robot.base import TORSO_VELOCITY_M_S, planar_pose


def test_a_robot_out_of_reach_drives_then_assembles(world_copy):
    _, data, save = world_copy("three_blocks")
    data["robot"]["base_pose"] = [-0.6, 0.3, 0.0, 0.0, 0.0, 0.4]  # 1.1 m from the blocks
    task = load_task(save())
    report = assemble(task, Settings(seed=1, attempts=1), InProcessBackend(task))
    assert report.success, report.message
    moves = report.base["moves"]
    assert len(moves) == 1 and moves[0]["step"] == 0 and moves[0]["drive_length_m"] > 0.3
    # the exact collision query over every driven pose found no contact (the clearance, FCL's
    # distance estimate, can read too far for a box pair, fcl#508: it is only reported)
    assert report.steps[0].base_move["sim_first_collision"] == -1
    assert all(s.base_move is None for s in report.steps[1:])
    # the reported number, measured along the simulated drive, matches the plan's to the base's
    # tracking error
    assert report.base["sim_min_clearance_m"] == pytest.approx(
        report.base["planned_min_clearance_m"], abs=5e-3
    )
    assert all(r["success"] for r in report.final)


def test_a_base_request_drives_then_lifts_the_torso_within_its_speed():
    drive = time_parameterize(np.array([[0.0, 0.0, 0.0], [0.5, 0.0, 0.0]]))
    move = BaseMove(0, "p", (0.0, 0.0, 0.0), (0.5, 0.0, 0.0), 0.1, 0.2, drive, 0.1 / 0.013 + 0.013, 0.1)
    request = base_request(move)
    assert request.times[0] > 0 and np.all(np.diff(request.times) > 0)
    torso = request.positions[:, 3]
    assert torso[0] == pytest.approx(0.1) and torso[-1] == pytest.approx(0.2)
    speeds = np.abs(np.diff(torso)) / np.diff(request.times)
    assert speeds.max() <= TORSO_VELOCITY_M_S * 1.001
    lifting = torso > 0.1 + 1e-9
    assert np.allclose(request.positions[lifting, :3], (0.5, 0.0, 0.0))  # the torso moves after arrival


def test_a_drive_into_the_table_is_caught_at_its_first_touching_pose():
    """The exact query's verdict over a track: the robot of three_blocks driven straight at the
    work table touches it first at the pose it names, and not a pose before."""
    task = load_task(WORLDS / "three_blocks")
    poses = {p.name: p.initial for p in task.parts}
    track = np.array([[x, 0.0, 0.0] for x in np.arange(-0.6, 0.6, 0.01)])
    _, hit = track_checks(task, poses, track, 0.2)
    world, body = base_world(task, poses), RobotBody(0.2)
    touching = [body.set_pose(planar_pose(*p)).collides(world) for p in track]
    assert 0 < hit < len(track) - 1 and touching.index(True) == hit
    _, hit = track_checks(task, poses, track[:hit], 0.2)  # stopped short of it: no contact
    assert hit == -1
