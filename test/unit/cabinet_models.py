"""The real FurnitureBench cabinet on worlds/table, loaded once a test process for every cabinet
test file (its assembled model, contact measurement included, takes most of their time)."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pytest
from fb_models import fb_on_table

from pr2_assembly.authoring.assembly_placement import assembled_goals
from pr2_assembly.authoring.furniture_bench import files_root
from pr2_assembly.authoring.task_layout import rotation
from pr2_assembly.authoring.task_making import _reach_model

FETCHED = (files_root() / "furniture_bench" / "config.py").is_file()
FETCHED_ONLY = pytest.mark.skipif(not FETCHED, reason="FurnitureBench files not fetched (make setup)")
ROD_OUT = np.array([1.0, 0.0, 0.0])  # at yaw -90 deg the rods' open end faces the robot: in along +x
PLACEMENT_XY = (0.4525, 0.0)  # m: where make_task centres the turned cabinet on the table


@lru_cache(maxsize=1)
def cabinet_on_table():
    """``(sources, model, turned, reach)``: the cabinet's FurnitureBench sources, its assembled
    model on worlds/table, the model's turn to yaw -90 deg (the rods' open end towards the
    robot, as make_task places it) and the table's reach model. Shared: do not modify."""
    model = fb_on_table("cabinet")  # the cabinet files share it with the other readers
    turned = rotation("z", -np.pi / 2) @ model.turn
    return model.sources, model, turned, _reach_model(model.scene, model.surface)


def cabinet_goals(shift=(0.0, 0.0)) -> dict:
    """Goal poses (name -> (4, 4) world) of the turned cabinet centred at :data:`PLACEMENT_XY`
    moved by ``shift`` ((2,) m), as make_task places it."""
    sources, model, turned, _ = cabinet_on_table()
    xy = (PLACEMENT_XY[0] + shift[0], PLACEMENT_XY[1] + shift[1])
    return assembled_goals(sources, turned, model.surface, xy)
