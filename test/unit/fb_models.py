"""FurnitureBench models assembled on worlds/table as make_task reads them (``assembled_model(
sources, table, None, "auto", 1e-3)``), built once a test process for every test file that reads
one: the contact measurement takes seconds a model, and a dozen files read the same five models.
Shared: do not modify what they return (copy a pose before editing it)."""

from __future__ import annotations

from functools import cache

from conftest import WORLDS

from pr2_assembly.authoring.assembled_model import AssembledModel, assembled_model
from pr2_assembly.authoring.furniture_bench import furniture_bench_source
from pr2_assembly.model import load_task


@cache
def fb_on_table(model: str) -> AssembledModel:
    """The FurnitureBench ``model``'s assembled model on worlds/table, make_task's defaults."""
    return assembled_model(furniture_bench_source(model), load_task(WORLDS / "table"), None, "auto", 1e-3)
