"""An assembly wider than half the work surface is also placed against each end of it (issue
27, scale 4): the life-size round table's 80 cm top, round the middle of the island table
(1.4 m long), leaves 30 cm strips on either side, and its 52 cm base found no free place at any
placement tried; against an end, the rest of the surface holds the base."""

from __future__ import annotations

import numpy as np
import pytest

from pr2_assembly.authoring.assembled_model import work_surface
from pr2_assembly.authoring.assembly_placement import ASSEMBLY_OFFSETS_Y, _assembly_positions
from pr2_assembly.authoring.furniture_bench import files_root, furniture_bench_source
from pr2_assembly.authoring.task_layout import EDGE_MARGIN_M, footprint
from pr2_assembly.model import load_task, resolve_task_folder

pytestmark = pytest.mark.skipif(
    not (files_root() / "furniture_bench" / "config.py").is_file(),
    reason="FurnitureBench files not fetched (make setup)",
)
MIDDLE = (0.8, 0.0)  # the island's centre, where a robot that drives works from


@pytest.fixture(scope="module")
def island():
    return work_surface(load_task(resolve_task_folder("worlds/island_table")))[0]


def test_the_life_size_round_table_is_tried_against_each_end(island):
    sources = furniture_bench_source("round_table", 4.0)
    positions = _assembly_positions(sources, np.eye(4), island, MIDDLE)
    first_x = [p for p in positions if p[0] == positions[0][0]]
    middles = len(ASSEMBLY_OFFSETS_Y)
    assert [y for _x, y in first_x[:middles]] == [MIDDLE[1] + dy for dy in ASSEMBLY_OFFSETS_Y]
    low, high = (y for _x, y in first_x[middles:])
    top = next(s for s in sources if s.name == "round_table_top").mesh
    half = top.extents[:2] / 2  # the 80 cm disk, z up
    assert low - half[1] == pytest.approx(island.lower[1] + EDGE_MARGIN_M, abs=0.002)
    assert high + half[1] == pytest.approx(island.upper[1] - EDGE_MARGIN_M, abs=0.002)
    base = next(s for s in sources if s.name == "round_table_base").mesh
    free = island.upper[1] - EDGE_MARGIN_M - (low + half[1])  # beside the top at the low end
    assert free > max(base.extents) > island.upper[1] - (MIDDLE[1] + 0.08 + half[1])


@pytest.mark.parametrize("model", ["square_table", "stool"])
def test_an_assembly_narrower_than_half_the_surface_keeps_its_middle_positions(island, model):
    sources = furniture_bench_source(model, 4.0)
    positions = _assembly_positions(sources, np.eye(4), island, MIDDLE)
    assert {round(y, 9) for _x, y in positions} <= {round(MIDDLE[1] + dy, 9) for dy in ASSEMBLY_OFFSETS_Y}
    corners = [footprint(s.mesh, np.eye(4)) for s in sources]
    assert max(c[1][1] for c in corners) - min(c[0][1] for c in corners) < 0.7
