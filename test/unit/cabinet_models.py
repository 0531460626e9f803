"""The real FurnitureBench cabinet on worlds/table, loaded once a test process for every cabinet
test file (its assembled model, contact measurement included, takes most of their time)."""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from pr2_assembly.authoring.assembled_model import assembled_model
from pr2_assembly.authoring.furniture_bench import files_root, furniture_bench_source
from pr2_assembly.authoring.task_layout import rotation
from pr2_assembly.authoring.task_making import _reach_model
from pr2_assembly.model import load_task

FETCHED = (files_root() / "furniture_bench" / "config.py").is_file()
ROD_OUT = np.array([1.0, 0.0, 0.0])  # at yaw -90 deg the rods' open end faces the robot: in along +x


@lru_cache(maxsize=1)
def cabinet_on_table():
    """``(sources, model, turned, reach)``: the cabinet's FurnitureBench sources, its assembled
    model on worlds/table, the model's turn to yaw -90 deg (the rods' open end towards the
    robot, as make_task places it) and the table's reach model. Shared: do not modify."""
    scene = load_task("worlds/table")
    sources = furniture_bench_source("cabinet")
    model = assembled_model(sources, scene, None, "auto", 1e-3)
    turned = rotation("z", -np.pi / 2) @ model.turn
    return sources, model, turned, _reach_model(scene, model.surface)
