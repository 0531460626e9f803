"""make_task's ``assembly_room_m``: free surface kept round the assembly's footprint (issue 28
item 4: boards laid before a bookcase were in the way of the arm sliding the next one in)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import WORLDS

from pr2_assembly.authoring import make_task
from pr2_assembly.authoring.task_layout import footprint
from pr2_assembly.bench.bench_scale import write_table
from pr2_assembly.model import load_task


def _gaps(task) -> list[float]:
    """Distance (m, on the floor plan) of each moving part's resting footprint from the
    footprint of the whole assembly at its goal."""
    goals = [footprint(p.mesh, p.goal) for p in task.parts]
    lo, hi = np.min([g[0] for g in goals], axis=0), np.max([g[1] for g in goals], axis=0)
    gaps = []
    for part in task.parts:
        if np.allclose(part.initial, part.goal):
            continue  # the base stays at its goal
        a, b, _ = footprint(part.mesh, part.initial)
        gaps.append(float(np.linalg.norm(np.maximum(np.maximum(lo - b, a - hi), 0.0))))
    return gaps


@pytest.fixture(scope="module")
def table(tmp_path_factory):
    """A three-part table (a top, two legs) made on worlds/island_table with 0.3 m of room."""
    root = tmp_path_factory.mktemp("room")
    task, _ = make_task(
        write_table(3, root), root / "task", scene=WORLDS / "island_table", seed=0, assembly_room_m=0.3
    )
    return task


def test_parts_are_laid_no_nearer_the_assembly_than_its_room(table):
    assert min(_gaps(load_task(WORLDS / "kit_side_table_full"))) < 0.3  # made without: 0.1 m
    assert min(_gaps(table)) >= 0.3 - 1e-6


def test_the_room_leaves_the_goals_on_the_surface(table):
    (surface,) = table.surfaces
    for part in table.parts:
        a, b, _ = footprint(part.mesh, part.initial)
        assert np.all(a >= surface.lower) and np.all(b <= surface.upper), part.name
