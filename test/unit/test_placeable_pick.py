"""A pick station of a pick, drive, place step counts only if its held part reaches a place.

The life-size FurnitureBench stool (scale 4) on the island table: its third leg, squeezed by
both hands (make_task's squeeze ``s0``, as written for it), rides in the base where the pick
station held it. From a pick station shifted 0.4 m sideways no place station reaches the leg's
goal; from the one square behind it one does (:func:`carry.place_stations`), and the pick
search (:func:`placement._reachers` with ``keep``) skips the first kind.

The place stations of a kept pick are searched once (:meth:`carry._CarrySearch.placed`): the
pick check asks for the first, the handoff drives to them in turn (issue 28 item 4: each asked
them from the start, 28.7 CPU s of one failing carry of the 32-board shelf).
"""

from __future__ import annotations

import itertools
import math
import shutil
from types import SimpleNamespace

import numpy as np
import pytest
import yaml
from cabinet_models import FETCHED_ONLY

from pr2_assembly.authoring.furniture_bench import furniture_bench_source
from pr2_assembly.base_planning import carry, place_stations, placement
from pr2_assembly.base_planning.step_reach import station_key
from pr2_assembly.model import RobotSetup, load_task
from pr2_assembly.model.geometry import pose_from_xyzrpy
from pr2_assembly.model.plan_types import Step
from pr2_assembly.robot import robot_model
from pr2_assembly.robot.base import planar_pose

ISLAND = robot_model.package_root() / "worlds" / "island_table"
HALF_PI = math.pi / 2
LEG3_S0 = {  # make_task's squeeze s0 of stool_leg3 at scale 4 (its task.yaml)
    "name": "s0",
    "right": {"point": [0.005711757, 0.067654991, 0.068932], "normal": [0, 0, 1], "along": [0, -1, 0]},
    "left": {"point": [0.005711757, 0.067654991, -0.071072], "normal": [0, 0, -1], "along": [0, 1, 0]},
    "depth_m": 0.002642,
}
SEAT = [0.792102002, 0.031398, 0.659950016, HALF_PI, 0.0, 0.0]
LEG2_GOAL = [0.93254361, 0.112482, 0.839950016, HALF_PI, 0.0, -2.617993878]
LEG3_START = [0.62397999, 0.57657602, 0.829950016, HALF_PI, 0.0, -HALF_PI]
LEG3_GOAL = [0.651660395, 0.112482, 0.839950016, HALF_PI, 0.0, -0.523598776]
SHIFTED_PICK = RobotSetup(planar_pose(1.024, 1.077, -HALF_PI), 0.2)  # the leg 0.4 m to its right
SQUARE_PICK = RobotSetup(planar_pose(0.624, 1.077, -HALF_PI), 0.2)  # the leg straight ahead
PLACE_STATIONS = carry.place_stations  # as it is: a test below counts the module's calls


@pytest.fixture(scope="module")
def stool(tmp_path_factory):
    """The task (the seat and leg 2 at their goals, leg 3 on the table), leg 3's step, poses."""
    root = tmp_path_factory.mktemp("stool")
    (root / "meshes").mkdir()
    for source in furniture_bench_source("stool", 4.0):
        source.mesh.export(root / "meshes" / f"{source.name}.stl")
    for name in ("floor", "work_table"):
        shutil.copy(ISLAND / "meshes" / f"{name}.stl", root / "meshes" / f"{name}.stl")
    parts = [
        {"name": "stool_seat", "mesh": "meshes/stool_seat.stl", "initial": SEAT, "goal": SEAT},
        {"name": "stool_leg2", "mesh": "meshes/stool_leg2.stl", "initial": LEG2_GOAL, "goal": LEG2_GOAL},
        {"name": "stool_leg3", "mesh": "meshes/stool_leg3.stl", "initial": LEG3_START, "goal": LEG3_GOAL},
    ]
    parts[2]["squeezes"] = [LEG3_S0]
    spec = {
        "name": "stool4",
        "robot": {"base_pose": [0.0] * 6, "torso_height": 0.2},
        "workspace": {"lower": [-1.0, -2.0, 0.0], "upper": [2.6, 2.0, 1.6]},
        "surfaces": [{"name": "work_table", "lower": [0.35, -0.7], "upper": [1.25, 0.7], "z": 0.6}],
        "obstacles": [
            {"name": n, "mesh": f"meshes/{n}.stl", "pose": [0.8, 0.0, 0.0, 0.0, 0.0, 0.0]}
            for n in ("floor", "work_table")
        ],
        "parts": parts,
    }
    (root / "task.yaml").write_text(yaml.safe_dump(spec))
    task = load_task(root)
    step = Step(
        "stool_leg3",
        "build",
        pose_from_xyzrpy(LEG3_START),
        pose_from_xyzrpy(LEG3_GOAL),
        (0, 0, 1),
        (0, 0, -1),
    )
    poses = {p.name: p.initial for p in task.parts}
    return task, step, poses


def _held(task, step, poses, pick: RobotSetup):
    """The leg held at the carry pose as ``pick`` holds it (the pick search's first pass)."""
    carry_at = carry.carry_pose(task, poses, step)
    pick_step = carry.halves(step, carry_at, carry_at)[0]
    reach = placement.StepReach(task, pick_step, True, poses, kept=True)
    found = reach.match(task, pick, None, True)
    assert found is not None, "the pick station reaches the leg's lift-off and rise"
    carrier, _, insert = found
    return carry.held_part(task, step.part, carrier, pick, carry_at, insert)


@FETCHED_ONLY
def test_a_pick_shifted_sideways_leaves_the_squeezed_leg_no_place_station(stool):
    task, step, poses = stool
    held = _held(task, step, poses, SHIFTED_PICK)
    assert held.label == "right/s0_right+left/s0_left"
    assert held.part_in_base[1, 3] == pytest.approx(-0.4, abs=0.01)  # 0.4 m right of the centre line
    assert next(carry.place_stations(task, step, held, SHIFTED_PICK, poses), None) is None


@FETCHED_ONLY
def test_the_pick_square_behind_the_leg_has_a_place_station(stool):
    task, step, poses = stool
    held = _held(task, step, poses, SQUARE_PICK)
    assert abs(held.part_in_base[1, 3]) < 0.01
    place, at_place, _ = next(carry.place_stations(task, step, held, SQUARE_PICK, poses))
    target = np.asarray(step.target)
    assert np.linalg.norm(at_place[:2, 3] - target[:2, 3]) < 0.25  # hovering near the goal
    assert place.torso_height == SQUARE_PICK.torso_height


def test_reachers_count_only_candidates_kept_and_stop_after_the_bound(monkeypatch):
    stations = [RobotSetup(planar_pose(0.1 * k, 0.0, 0.0), 0.2) for k in range(40)]
    monkeypatch.setattr(placement, "candidates", lambda *a, **kw: stations)
    monkeypatch.setattr(placement, "_Stands", lambda *a: lambda robot: True)
    reach = SimpleNamespace(
        step=SimpleNamespace(start=np.eye(4), target=np.eye(4)), memo={}, near=lambda robot: True,
        label=lambda *a, **kw: "right/g0", may_pass=lambda found: [True] * len(found),
    )  # fmt: skip
    current = stations[0]
    kept = placement._reachers(
        None, reach, current, None, None, keep=lambda robot, label: robot in stations[5:]
    )
    assert [r for r, _ in kept] == stations[5 : 5 + placement.REACHERS]
    asked = []

    def refuse(robot, _label):
        asked.append(robot)
        return False

    none = placement._reachers(None, reach, current, None, None, keep=refuse)
    assert none == [] and len(asked) == placement.KEEP_EXAMINED
    plain = placement._reachers(None, reach, current, None, None)
    assert [r for r, _ in plain] == stations[: placement.REACHERS]


def _search(task, step, poses, monkeypatch, picks):
    """The real carry search at the carry pose over the leg, its pick candidates ``picks``
    alone, and a count of :func:`carry.place_stations` calls (pick station, label)."""
    monkeypatch.setattr(placement, "candidates", lambda *a, **kw: list(picks))
    asked, place = [], carry.place_stations

    def counted(task, step, held, pick, poses, world=None):
        asked.append((pick, held.label))
        return place(task, step, held, pick, poses, world)

    monkeypatch.setattr(carry, "place_stations", counted)
    return carry._CarrySearch(task, step, task.robot, poses, carry.carry_pose(task, poses, step)), asked


@FETCHED_ONLY
def test_a_pick_that_cannot_be_placed_is_skipped_and_named(stool, monkeypatch):
    task, step, poses = stool
    search, asked = _search(task, step, poses, monkeypatch, [SHIFTED_PICK])
    drives = []
    found = search.run(lambda *a: drives.append(a), carry.STEP_DRIVE_FAILURES)
    label = "right/s0_right+left/s0_left"
    assert found == f"no place station reaches stool_leg3's target holding it as picked ({label})"
    assert drives == []  # no drive from a pick whose part has nowhere to go
    assert search.no_pick and search.complete  # none kept: the rule goes last for a like part
    assert asked == [(SHIFTED_PICK, label)]  # once for the three pick passes


@FETCHED_ONLY
def test_a_kept_pick_searches_its_place_stations_once(stool, monkeypatch):
    task, step, poses = stool
    search, asked = _search(task, step, poses, monkeypatch, [SHIFTED_PICK, SQUARE_PICK])
    drives = []

    def second_drive(held, start, goal):  # the first place station's drive fails
        drives.append((start, goal))
        return ("trajectory", 0.0) if len(drives) == 2 else None

    handoff, trajectory = search.run(second_drive, carry.STEP_DRIVE_FAILURES)
    assert trajectory == "trajectory" and handoff.pick_station is SQUARE_PICK
    assert [pick for pick, _ in asked] == [SHIFTED_PICK, SQUARE_PICK]  # not again for the drive
    fresh = list(itertools.islice(PLACE_STATIONS(task, step, handoff.held, SQUARE_PICK, poses), 2))
    assert [station_key(goal) for _, goal in drives] == [
        station_key(s) for s, _, _ in fresh
    ]  # as unremembered
    assert all(start is SQUARE_PICK for start, _ in drives)
    assert np.allclose(handoff.place.start, fresh[1][1]) and handoff.place.approach == step.approach
    assert np.allclose(handoff.held.part_in_base, _held(task, step, poses, SQUARE_PICK).part_in_base)


def test_remembered_items_are_found_once_and_resumed():
    pulled = []

    def items():
        for k in range(4):
            pulled.append(k)
            yield k

    remembered = place_stations.Remembered(items())
    assert remembered.first() == 0 and pulled == [0]
    assert list(itertools.islice(remembered, 3)) == [0, 1, 2] and pulled == [0, 1, 2]
    assert list(remembered) == [0, 1, 2, 3] and pulled == [0, 1, 2, 3]
    assert list(remembered) == [0, 1, 2, 3] and place_stations.Remembered(iter(())).first() is None
