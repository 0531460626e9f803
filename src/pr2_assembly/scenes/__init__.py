"""Builders of the task folders in ``worlds/`` and of generated variants for the benchmarks.

Entry: :func:`write_worlds` ``(root) -> [folder, ...]`` (``make worlds``); :func:`bookshelf` and
the other builders return a :class:`SceneBuilder` that writes one task folder (:mod:`.builders`;
furniture from CAD-like meshes in :mod:`.furniture`; all of them in :data:`WORLDS`;
:mod:`.mobile`: worlds the base must move in;
:mod:`.bookcase_row`: ``bench scale``'s shelves). :func:`write_kit` writes the furniture kit
(:mod:`.furniture_kit`) with :func:`pr2_assembly.authoring.make_task`: task authoring is a
subpackage of its own, below the world builders.
"""

from pr2_assembly.scenes.bookcase_row import ROW_ROOM_M as BOOKCASE_ROW_ROOM_M
from pr2_assembly.scenes.bookcase_row import parts as bookcase_row_parts
from pr2_assembly.scenes.bookcase_row import write_assembled as write_bookcase_row
from pr2_assembly.scenes.bookcase_row import write_scene as write_bookcase_row_scene
from pr2_assembly.scenes.builders import (
    SceneBuilder,
    bookshelf,
    long_board,
    stacked_blocks,
    table,
    three_blocks,
)
from pr2_assembly.scenes.furniture_kit import KIT, KIT_BASE, KIT_DENSITY, KIT_SCENE, KIT_SEED, write_kit
from pr2_assembly.scenes.mobile import MOBILE_WORLDS, two_tables, wide_table
from pr2_assembly.scenes.msl_problems import PROBLEMS as MSL_PROBLEMS
from pr2_assembly.scenes.msl_problems import write as write_msl_problem
from pr2_assembly.scenes.worlds import WORLDS, write_worlds

__all__ = [
    "BOOKCASE_ROW_ROOM_M",
    "KIT",
    "KIT_BASE",
    "KIT_DENSITY",
    "KIT_SCENE",
    "KIT_SEED",
    "MOBILE_WORLDS",
    "MSL_PROBLEMS",
    "WORLDS",
    "SceneBuilder",
    "bookcase_row_parts",
    "bookshelf",
    "long_board",
    "stacked_blocks",
    "table",
    "three_blocks",
    "two_tables",
    "wide_table",
    "write_bookcase_row",
    "write_bookcase_row_scene",
    "write_kit",
    "write_msl_problem",
    "write_worlds",
]
