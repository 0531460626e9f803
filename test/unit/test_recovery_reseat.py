"""Re-seating a part among neighbours a push moved together (issue 26, :mod:`pr2_assembly.pipeline.reseat`,
:func:`pr2_assembly.simulation.sim_fasten.seated_against`): the real state ``bench recover``'s
kit_chair seed 0 push@3 left, the frames and the seat 5.1-5.7 mm off their goals (done), the
backrest slid 54.6 mm down out of its fit between the frames."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from conftest import WORLDS

from pr2_assembly.model import load_task
from pr2_assembly.model.geometry import pose_error
from pr2_assembly.model.plan_types import Step
from pr2_assembly.pipeline import reseat, stations
from pr2_assembly.simulation.sim_fasten import fasten_if_seated
from pr2_assembly.simulation.simulation import Simulation

STATE = json.loads((Path(__file__).parent / "data" / "recover_states.json").read_text())[
    "kit_chair push@3 seed 0"
]
TOLERANCES = (0.01, np.radians(3.0))  # the run's defaults


def _pushed():
    task = load_task(WORLDS / STATE["world"])
    return task, {k: np.array(v) for k, v in STATE["poses"].items()}


def _reseat_step(task, poses) -> Step:
    backrest = task.part("backrest")
    up = np.array([0.0, 0.0, 1.0])
    return Step("backrest", "build", poses["backrest"], backrest.goal, up, -up, "re-seat")


def test_the_backrest_is_seated_against_the_two_frames():
    task, _poses = _pushed()
    assert reseat.neighbours_at_goal(task, "backrest") == ["frame_left", "frame_right"]


def test_the_re_seat_follows_the_frames_the_push_moved_together():
    task, poses = _pushed()
    (step,), followed = reseat.follow_moved_neighbours(task, [_reseat_step(task, poses)], poses, TOLERANCES)
    assert followed == {"backrest": ["frame_left", "frame_right"]}
    frame = task.part("frame_left")
    between = np.linalg.inv(poses["frame_left"]) @ step.target  # as planned against the frame
    position, rotation = pose_error(between, np.linalg.inv(frame.goal) @ task.part("backrest").goal)
    assert position < 1e-6 and rotation < 1e-6
    assert 0.004 < pose_error(step.target, task.part("backrest").goal)[0] < TOLERANCES[0]


def test_a_neighbour_off_alone_or_out_of_tolerance_keeps_the_goal():
    task, poses = _pushed()
    apart = dict(poses)
    apart["frame_right"] = task.part("frame_right").goal  # only frame_left moved: no rigid move
    (step,), followed = reseat.follow_moved_neighbours(task, [_reseat_step(task, apart)], apart, TOLERANCES)
    assert not followed and step.target is task.part("backrest").goal
    (step,), followed = reseat.follow_moved_neighbours(task, [_reseat_step(task, poses)], poses, (0.005, 0.1))
    assert not followed  # 5.1-5.7 mm off is not done at a 5 mm tolerance


def _fastened_at(task, poses, backrest_pose) -> tuple:
    lying = {**poses, "backrest": backrest_pose}
    sim = Simulation(stations.station_task(task, task.robot, lying))
    return fasten_if_seated(sim, "backrest")


def test_the_simulator_fastens_the_backrest_seated_against_the_moved_frames():
    task, poses = _pushed()
    (step,), _followed = reseat.follow_moved_neighbours(task, [_reseat_step(task, poses)], poses, TOLERANCES)
    assert {"frame_left", "frame_right"} <= set(_fastened_at(task, poses, step.target))
    # at its own goal the moved frames are 5.1-5.7 mm away: not seated, nothing holds it
    assert _fastened_at(task, poses, task.part("backrest").goal) == ()
