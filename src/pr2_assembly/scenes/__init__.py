"""Builders of the task folders in ``worlds/`` and of generated variants for the benchmarks.

Entry: :func:`write_worlds` ``(root) -> [folder, ...]`` (``make worlds``); :func:`bookshelf` and
the other builders return a :class:`SceneBuilder` that writes one task folder (:mod:`.builders`;
furniture from CAD-like meshes in :mod:`.furniture`; all of them in :data:`WORLDS`;
:mod:`.mobile`: worlds the base must move in).
:func:`make_task` ``(source, out, *, scene, base, upside_down, seed) -> (Task, Design)`` lays an
assembled model out as a task (:mod:`.task_making`); :func:`make_task_summary` prints its design;
:func:`write_kit` writes the furniture kit (:mod:`.furniture_kit`) with it.
Task making sits with the world builders, above the planners: it uses the arm planner's grasp
proposals and grasp-load model and the PR2's IK as its reach model.
"""

from pr2_assembly.scenes.builders import (
    SceneBuilder,
    bookshelf,
    long_board,
    stacked_blocks,
    table,
    three_blocks,
)
from pr2_assembly.scenes.furniture_bench import MODELS as FURNITURE_BENCH_MODELS
from pr2_assembly.scenes.furniture_bench import furniture_bench_source
from pr2_assembly.scenes.furniture_kit import KIT, KIT_BASE, KIT_DENSITY, KIT_SCENE, KIT_SEED, write_kit
from pr2_assembly.scenes.mobile import MOBILE_WORLDS, two_tables, wide_table
from pr2_assembly.scenes.msl_problems import PROBLEMS as MSL_PROBLEMS
from pr2_assembly.scenes.msl_problems import write as write_msl_problem
from pr2_assembly.scenes.progress import DEFAULT_TIME_LIMIT_S
from pr2_assembly.scenes.task_making import (
    DEFAULT_SCENE,
    UPSIDE_DOWN_CHOICES,
    Design,
    PlacementError,
    make_task,
)
from pr2_assembly.scenes.task_writer import summary as make_task_summary
from pr2_assembly.scenes.worlds import WORLDS, write_worlds

__all__ = [
    "DEFAULT_SCENE",
    "DEFAULT_TIME_LIMIT_S",
    "FURNITURE_BENCH_MODELS",
    "KIT",
    "KIT_BASE",
    "KIT_DENSITY",
    "KIT_SCENE",
    "KIT_SEED",
    "MOBILE_WORLDS",
    "MSL_PROBLEMS",
    "UPSIDE_DOWN_CHOICES",
    "WORLDS",
    "Design",
    "PlacementError",
    "SceneBuilder",
    "bookshelf",
    "furniture_bench_source",
    "long_board",
    "make_task",
    "make_task_summary",
    "stacked_blocks",
    "table",
    "three_blocks",
    "two_tables",
    "wide_table",
    "write_kit",
    "write_msl_problem",
    "write_worlds",
]
