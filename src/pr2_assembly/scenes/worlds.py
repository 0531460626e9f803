"""Every scene folder of ``worlds/``: the box worlds (:mod:`.builders`), the furniture built
from CAD-like meshes (:mod:`.furniture`) and the worlds the base must move in (:mod:`.mobile`,
:mod:`.tall_shelf`)."""

from __future__ import annotations

from pathlib import Path

from pr2_assembly.scenes import builders, furniture
from pr2_assembly.scenes.mobile import MOBILE_WORLDS
from pr2_assembly.scenes.tall_shelf import tall_shelf

WORLDS = {
    **builders.WORLDS,
    "screwed_table": furniture.screwed_table,
    "round_table": furniture.round_table,
    "pinned_shelf": furniture.pinned_shelf,
    "chair": furniture.chair,
    **MOBILE_WORLDS,
    "tall_shelf": tall_shelf,
}


def write_worlds(root: Path) -> list[Path]:
    """(Re)write every scene folder under ``root`` (normally ``worlds/``)."""
    return [builder().write(root / name) for name, builder in WORLDS.items()]
