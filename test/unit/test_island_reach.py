"""Life-size FurnitureBench on worlds/island_table: stations with the base under the table's top.

At ``--scale 4`` the lamp stands 85 cm tall and its bulb's goal is 0.45 m in from every edge of
the island; from the 0.42 m standoff every station's IK missed it. A station whose base stands
under the table's top (the robot's body clear of the table, as the base planner checks it)
reaches it, with the arm planner's own closed-form IK agreeing, and what is left is the truth:
the bulb's one graspable neck is its thread, inside the lamp's base at the goal.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from conftest import WORLDS

from pr2_assembly.arm_planning.ik_follow import first_solutions, kinematics
from pr2_assembly.authoring.assembled_model import assembled_model, work_surface
from pr2_assembly.authoring.assembly_placement import assembled_goals, goal_obstruction
from pr2_assembly.authoring.furniture_bench import files_root, furniture_bench_source
from pr2_assembly.authoring.grasp_holds import holds_at
from pr2_assembly.authoring.grasp_reach import PRE_GRASP_M
from pr2_assembly.authoring.reach_checks import CHECK_CLEARANCE, CHECK_IK, Obstruction
from pr2_assembly.authoring.station_reach import STATION_STANDOFF_M, StationReach
from pr2_assembly.authoring.task_making import _reach_model, place_assembly
from pr2_assembly.base_planning import STAND_CLEARANCE_M, RobotBody, base_world
from pr2_assembly.model import load_task
from pr2_assembly.robot.base import planar_pose, torso_in_footprint
from pr2_assembly.robot.gripper import offset_along_approach, torso_pose

pytestmark = pytest.mark.skipif(
    not (files_root() / "furniture_bench" / "config.py").is_file(),
    reason="FurnitureBench files not fetched (make setup)",
)


@pytest.fixture(scope="module")
def island():
    return load_task(WORLDS / "island_table")


@pytest.fixture(scope="module")
def lamp4(island):
    model = assembled_model(furniture_bench_source("lamp", 4.0), island, None, "auto", 1e-3)
    middle = (model.surface.lower + model.surface.upper) / 2
    goals = assembled_goals(model.sources, model.turn, model.surface, middle)
    return model, goals


def _base_of(torso_inv: np.ndarray) -> tuple[float, float, float]:
    """(x, y, yaw) of the base under a station's torso frame (torso_lift_link is 5 cm back)."""
    torso = np.linalg.inv(torso_inv)
    yaw = float(np.arctan2(torso[1, 0], torso[0, 0]))
    base = torso[:2, 3] + 0.05 * np.array([np.cos(yaw), np.sin(yaw)])
    return round(float(base[0]), 3), round(float(base[1]), 3), round(yaw, 3)


def _height_of(torso_inv: np.ndarray) -> float:
    return round(float(np.linalg.inv(torso_inv)[2, 3] - torso_in_footprint(0.0)[2, 3]), 4)


def test_nearer_stations_stand_clear_of_the_table(island):
    reach = _reach_model(island, work_surface(island)[0])
    world = _obstacles(island)
    pose = np.eye(4)
    pose[:3, 3] = (0.8, 0.0, 0.7)  # the middle of the island: 0.45 m from front and back
    stations = reach.torsos(pose)
    fronts = {x for x, _y, yaw in map(_base_of, stations) if yaw == 0.0}
    assert round(0.35 - STATION_STANDOFF_M, 3) in fronts
    assert min(fronts) == round(0.35 - STATION_STANDOFF_M, 3)
    assert max(fronts) > 0.35 - 0.3  # the base 30 cm nearer: under the table's 4 cm top
    for torso_inv in stations:
        x, y, yaw = _base_of(torso_inv)
        body = RobotBody(_height_of(torso_inv), STAND_CLEARANCE_M).set_pose(planar_pose(x, y, yaw))
        assert not body.collides(world)


def test_a_life_size_bulb_is_reached_from_a_nearer_station_as_the_arm_planner_solves_it(island, lamp4):
    model, goals = lamp4
    bulb, goal = model.parts["lamp_bulb"], goals["lamp_bulb"]
    surface = model.surface
    start, room = torso_pose(island), island.workspace
    near = _reach_model(island, surface)  # make_task's: the scene's obstacles given
    far = StationReach(start, surface.lower, surface.upper, room)  # the 0.42 m standoff alone
    holds = holds_at(bulb, goal, near.torso_inv)
    assert holds and goal[0, 3] - surface.lower[0] > 0.44  # the bulb is in the island's middle
    front = [t for t in near.torsos(goal) if _base_of(t)[2] == 0.0]  # the planner's IK is slow
    reached = 0
    for hold in holds:
        ((side, grasp),) = hold.grasps
        tool = goal @ grasp.tool_in_part
        assert far.verdict(hold, goal, Obstruction()).check == CHECK_IK  # the 0.42 m standoff misses
        for torso_inv in front:
            ours = near._ik_check(torso_inv, side, goal, grasp) == ""
            planner = bool(first_solutions(kinematics()[side], torso_inv @ tool)) and bool(
                first_solutions(kinematics()[side], torso_inv @ offset_along_approach(tool, PRE_GRASP_M))
            )
            assert ours == planner
            reached += ours
    assert reached
    at_goal = goal_obstruction(model.kept, model.parts, goals, "lamp_bulb", 1e-3, named=True)
    verdicts = [near.verdict(h, goal, at_goal) for h in holds]
    assert {v.check for v in verdicts} == {CHECK_CLEARANCE}  # its neck is in the base's socket


def test_the_life_size_desk_is_placed_by_squeezes_alone(island):
    """The desk's 12 cm legs at scale 4: the 8.8 cm jaws fit only round the thread's tip, which
    is in the top's socket at the goal, so no pinch reaches a leg at any placement
    (test_pinch_blocked.py); the pinch pass is skipped and the first placement found is the
    squeeze pass's, every leg's goal on the work surface."""
    model = assembled_model(furniture_bench_source("desk", 4.0), island, None, "auto", 1e-3)
    reach = _reach_model(island, model.surface)
    m = model
    first = next(place_assembly(m.sources, m.parts, m.base, m.turn, m.surface, m.kept, reach))
    assert first.squeeze and not first.pushes
    legs = sorted(name for name in m.parts if name != m.base)
    assert sorted(first) == sorted(m.parts) and len(legs) == 4
    lower, upper = m.surface.lower, m.surface.upper
    for name in legs:
        x, y = first[name][:2, 3]
        assert lower[0] <= x <= upper[0] and lower[1] <= y <= upper[1]


def _obstacles(scene):
    """The scene's obstacles as the base planner's body stands among them (no parts)."""
    return base_world(replace(scene, parts=()), {})
