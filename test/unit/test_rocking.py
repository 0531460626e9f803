"""The rock-over rule (task_planning/rocking.py) on the real FurnitureBench chair on its front.

In the simulator (bench/RESULTS.md, "chairtip") seat and legs lean 1.4 deg onto the legs'
fronts; when the hand lets go of the back the group falls back level and rocks on over the
seat's other edge. These numbers are the chair's own, from its meshes at the written goals.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from conftest import WORLDS

from pr2_assembly.authoring.assembled_model import assembled_model, on_side
from pr2_assembly.authoring.furniture_bench import files_root, furniture_bench_source
from pr2_assembly.model import load_task
from pr2_assembly.model.solids import solid_centre_of_mass
from pr2_assembly.task_planning.rocking import (
    lean_angle_rad,
    lean_drop_m,
    needed_inside_m,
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


@needs_files
def test_the_chair_on_its_front_rocks_over_when_the_back_lands(tmp_path):
    model = assembled_model(furniture_bench_source("chair"), load_task(WORLDS / "table"), None, "auto", 1e-3)
    side = on_side(model, "side_+y", None)
    task = side.goal_task(Path(tmp_path) / "chair")
    top = side.surface.z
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
