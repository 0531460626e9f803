"""The life-size FurnitureBench square-table leg 1 with the squeezes make_task writes for it:
the scene the squeeze tests share (test_squeeze_plan, test_squeeze_carry)."""

from __future__ import annotations

import numpy as np
import yaml

from pr2_assembly.authoring.furniture_bench import furniture_bench_source
from pr2_assembly.authoring.grasp_reach import uncrossed
from pr2_assembly.authoring.squeeze_holds import squeeze_entries, squeeze_holds
from pr2_assembly.model import Obstacle, Part, RobotSetup, Task
from pr2_assembly.model.geometry import invert, translation
from pr2_assembly.model.shapes import boxes_mesh
from pr2_assembly.model.solids import solid_volume
from pr2_assembly.model.squeeze_hold import read_squeezes
from pr2_assembly.model.task import DEFAULT_DENSITY
from pr2_assembly.robot import robot_model
from pr2_assembly.robot.gripper import torso_pose

WORLDS = robot_model.package_root() / "worlds"
TABLE_TOP_M = 0.62
UPRIGHT = np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])  # leg's y up
MOVE = (-0.10, 0.15)  # the carry: 10 cm back, 15 cm left on the table


def squeezed_leg_task() -> tuple[Task, list, list]:
    """(the task: leg 1 upright on a table in front of the robot, to be moved :data:`MOVE`,
    with make_task's squeezes read back as the loader reads them; the squeeze holds they came
    from; the written entries)."""
    mesh = next(s for s in furniture_bench_source("square_table", 4.0) if s.name == "square_table_leg1").mesh
    start = translation(0.62, 0.0, TABLE_TOP_M - mesh.bounds[0][1]) @ UPRIGHT
    goal = translation(*MOVE, 0.0) @ start
    leg = Part("leg", mesh, "", start, goal, mass=DEFAULT_DENSITY * solid_volume(mesh))
    table = Obstacle("table", boxes_mesh([((0.6, 0.8, 0.04), (0.7, 0.0, TABLE_TOP_M - 0.02))]), "", np.eye(4))
    scene = Task("squeeze", WORLDS, (leg,), (table,), None, RobotSetup(np.eye(4), 0.2))
    torso_inv = invert(torso_pose(scene))
    holds = [h for h in squeeze_holds(leg, start, goal, torso_inv) if uncrossed(h, torso_inv, start)]
    entries = yaml.safe_load(yaml.safe_dump(squeeze_entries(leg, holds, goal)))
    leg = Part("leg", mesh, "", start, goal, leg.mass, squeezes=read_squeezes(entries, set(), "t", "leg"))
    return Task("squeeze", WORLDS, (leg,), (table,), None, RobotSetup(np.eye(4), 0.2)), holds, entries
