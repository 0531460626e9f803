"""The furniture kit: eleven IKEA-like models, assembled, then laid out as tasks by make_task.

Each model is built in its assembled frame (z up, the furniture's floor at z = 0, its front
towards -x), one mesh a part, and written as a folder of STL files
(``worlds/kit_<model>/assembled/``, with a ``model.yaml`` where a part's material is not the
default: the nightstand's oak top); :func:`write_kit` then runs :func:`make_task` on it into
``worlds/kit_<model>/`` (seed 0, scene ``worlds/table`` or :data:`KIT_SCENE`). In the
fixed-base scenes the furniture is at about 1:3 scale (a 55 cm side table is 22 cm wide there)
to lie within arm's reach on the work table; ``side_table_full`` and ``coffee_table_full`` are
full size, on ``island_table``, which the robot walks round. Joints touch (screws, pins, grooves, dowels
in holes stand for the hardware: ``fasten: contact``); some parts are written with a face left
out (non-watertight exports), tops are chamfered or round, chair frames are hollow.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh
import yaml

import pr2_assembly.scenes.kit_shapes as ks
from pr2_assembly.authoring import make_task
from pr2_assembly.scenes.builders import SEAM

KIT_SEED = 0
KIT_SCENE = {"bookcase": "bookshelf", "side_table_full": "island_table", "coffee_table_full": "island_table"}
"""Scenes other than ``table`` (torso 0.2 m): the bookcase's top board, 0.9 m up, is taken by its
front edge, which at torso 0.2 m puts the wrist too close to the shoulder (as for worlds/bookshelf,
whose torso is at 0.3 m); the full-size tables on a table the robot walks round."""
KIT_BASE = {"bookcase": "bottom", "nightstand": "shelf"}
"""Bases chosen by hand: the bookcase is built on its bottom board (a flat board between the sides
has no grasp the PR2 can use: the fingers would go into the table), not on a side (the default:
the sides touch the most parts); the nightstand on its bottom shelf, as it is built (the default
would be the top, as heavy in contacts and larger)."""
X, Y, Z = np.eye(3)


def side_table() -> dict:
    """A chamfered top with four legs screwed under it (built upside down)."""
    top = ks.open_export(ks.chamfered_board((0.22, 0.22, 0.016), 0.012), X)  # side face left out
    parts = {"top": ks.placed(top, (0, 0, 0.148))}
    for k, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
        leg = ks.chamfered_board((0.024, 0.024, 0.14), 0.003)
        parts[f"leg_{k + 1}"] = ks.placed(leg, (sx * 0.08, sy * 0.08, 0.07))
    parts["leg_4"] = ks.open_export(parts["leg_4"], Y)  # a side face left out
    return parts


def _full_size_table(depth: float, width: float) -> dict:
    """A ``depth`` x ``width`` x 5 cm top on four 5 x 5 x 40 cm legs at its corners (45 cm tall)."""
    top = ks.open_export(ks.chamfered_board((depth, width, 0.05), 0.004), X)  # side face left out
    parts = {"top": ks.placed(top, (0, 0, 0.425))}
    for k, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
        leg = ks.chamfered_board((0.05, 0.05, 0.40), 0.004)
        parts[f"leg_{k + 1}"] = ks.placed(leg, (sx * (depth / 2 - 0.025), sy * (width / 2 - 0.025), 0.20))
    return parts


def side_table_full() -> dict:
    """The side table at full size (55 x 55 cm top, 40 cm legs): its far legs are out of a fixed
    arm's reach, so it is laid out on ``island_table`` and built by driving round it."""
    return _full_size_table(0.55, 0.55)


def coffee_table_full() -> dict:
    """A full-size coffee table of the same family: a 90 x 55 cm top, its long side along the
    island table, on four 40 cm legs (one exported with its top face left out)."""
    parts = _full_size_table(0.55, 0.90)
    parts["leg_2"] = ks.open_export(parts["leg_2"], Z)
    return parts


def round_table() -> dict:
    """A round top on a pedestal column with a weighted foot."""
    return {
        "top": ks.round_part([(0.11, 0.15), (0.105, 0.166)], 48),  # chamfered rim
        "column": ks.round_part([(0.02, 0.05), (0.02, 0.15)], 24),
        "foot": ks.round_part([(0.04, 0.0), (0.04, 0.042), (0.032, 0.05)], 32),
    }


def stool() -> dict:
    """A round seat on three splayed legs (7 degrees out), flat ends under the seat."""
    parts = {"seat": ks.round_part([(0.10, 0.12), (0.095, 0.138)], 48)}
    for k in range(3):
        angle = 2 * np.pi * k / 3
        direction = np.array([np.cos(angle), np.sin(angle), 0.0])
        foot, top = 0.085 * direction, 0.07 * direction + (0, 0, 0.12)
        parts[f"leg_{k + 1}"] = ks.sheared_leg(foot, top, 0.03)
    return parts


def chair() -> dict:
    """Two hollow side frames, a seat sandwiched between them and a backrest."""
    width, height, thick, inner = 0.15, 0.28, 0.02, 0.14
    side = ks.frame(width, height, thick, 0.025)
    back_x = (width - 0.025) / 2  # the back uprights, at +x
    return {
        "frame_left": ks.placed(side, (0, inner / 2 + thick / 2, 0)),
        "frame_right": ks.placed(side, (0, -inner / 2 - thick / 2, 0)),
        "seat": ks.placed(ks.chamfered_board((width, inner, 0.016), 0.004), (0, 0, 0.128)),
        "backrest": ks.placed(trimesh.creation.box((0.02, inner, 0.08)), (back_x, 0, 0.23)),
    }


def bookcase() -> dict:
    """Two grooved sides, a top, a bottom, two shelves on pins and a back panel in the grooves."""
    depth, thick, height, inner = 0.12, 0.014, 0.30, 0.18
    groove = (0.008, 0.007, 0.005)  # from the back (+x), width, depth into the side
    board_x = depth - groove[0] - groove[1]  # boards stop at the groove
    parts = {}
    for name, sy in (("side_left", 1), ("side_right", -1)):
        side = ks.grooved_side(depth, thick, height, groove, -sy)
        pins = [
            ((0.008, 0.006, 0.006), (x, -sy * (thick / 2 + 0.003 + SEAM), z - 0.003))
            for x in (-0.035, 0.02)
            for z in (0.10, 0.19)
        ]
        parts[name] = ks.placed(ks.with_pins(side, pins), (0, sy * (inner / 2 + thick / 2), 0))
    board = ks.chamfered_board((board_x, inner, 0.016), 0.002)
    board_cx = -depth / 2 + board_x / 2
    parts["bottom"] = ks.placed(board, (board_cx, 0, 0.008))
    parts["top"] = ks.placed(ks.open_export(board, X), (board_cx, 0, height - 0.008))  # back edge open
    shelf = trimesh.creation.box((board_x, inner - 0.001, 0.014))
    for k, z in enumerate((0.10, 0.19)):
        parts[f"shelf_{k + 1}"] = ks.placed(shelf, (board_cx, 0, z + 0.007))
    back_x = depth / 2 - groove[0] - groove[1] / 2
    back = trimesh.creation.box((0.006, inner + 2 * groove[2] - 0.001, height - 0.034))
    parts["back"] = ks.placed(back, (back_x, 0, height / 2))
    return parts


def _panel_pair(prefix: str, panel, inner: float, thick: float, height: float) -> dict:
    """``<prefix>_left`` and ``<prefix>_right``: ``panel`` standing on the floor on either side
    of an ``inner`` gap (m) along y, ``thick`` thick, ``height`` tall."""
    return {
        f"{prefix}_{s}": ks.placed(panel, (0, sy * (inner / 2 + thick / 2), height / 2))
        for s, sy in (("left", 1), ("right", -1))
    }


def tv_bench() -> dict:
    """A low, wide bench: two end panels, a top over them, a shelf between them, a divider."""
    depth, inner, thick, height = 0.13, 0.34, 0.016, 0.15
    parts = _panel_pair("end", ks.chamfered_board((depth, thick, height), 0.003), inner, thick, height)
    parts["top"] = ks.placed(
        ks.chamfered_board((depth, inner + 2 * thick, 0.016), 0.006), (0, 0, height + 0.008)
    )
    parts["shelf"] = ks.placed(ks.open_export(trimesh.creation.box((depth, inner, 0.014)), -X), (0, 0, 0.037))
    divider_h = height - 0.044
    parts["divider"] = ks.placed(
        trimesh.creation.box((depth, 0.014, divider_h)), (0, 0, 0.044 + divider_h / 2)
    )
    return parts


def desk() -> dict:
    """A top on two side panels, a modesty panel between them at the back."""
    depth, inner, thick, height = 0.20, 0.36, 0.018, 0.24
    parts = _panel_pair("side", ks.chamfered_board((depth, thick, height), 0.004), inner, thick, height)
    parts["top"] = ks.placed(
        ks.chamfered_board((0.22, inner + 2 * thick, 0.018), 0.01), (-0.01, 0, height + 0.009)
    )
    modesty = ks.open_export(trimesh.creation.box((0.012, inner, 0.10)), Z)
    parts["modesty_panel"] = ks.placed(modesty, (depth / 2 - 0.02, 0, height - 0.06))
    return parts


def drawer_box() -> dict:
    """Five panels on dowels: a bottom, two sides with dowels, a front and a back drilled for them."""
    length, width, height, thick = 0.13, 0.138, 0.07, 0.012
    dowel, dowel_len = 0.006, 0.008
    side_y = width / 2 + thick / 2
    holes = [(sy * side_y, z) for sy in (-1, 1) for z in (-0.018, 0.018)]  # (y, z) in the front's plane
    panel = ks.holed_board(width + 2 * thick, height, thick, holes, dowel)  # x = y, y = z, z = x
    turn = np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0]], dtype=float)  # board (y, z, x) -> world axes
    parts = {"bottom": ks.placed(trimesh.creation.box((length, width, 0.008)), (0, 0, 0.004))}
    for name, sx in (("front", -1), ("back", 1)):
        parts[name] = ks.placed(panel, (sx * (length / 2 + thick / 2), 0, height / 2), turn)
    for name, sy in (("side_left", 1), ("side_right", -1)):
        pegs = [
            (
                (dowel_len, dowel - 2 * SEAM, dowel - 2 * SEAM),
                (sx * (length / 2 + dowel_len / 2 + SEAM), 0, z),
            )
            for sx in (-1, 1)
            for z in (-0.018, 0.018)
        ]
        side = ks.with_pins(trimesh.creation.box((length, thick, height)), pegs)
        parts[name] = ks.placed(side, (0, sy * side_y, height / 2))
    return parts


def nightstand() -> dict:
    """A bottom shelf, four legs doweled into it and a solid-oak top (:data:`KIT_DENSITY`): at
    1.5 kg held by one edge the top slips out of one gripper, so two arms carry it by its sides."""
    height, leg = 0.14, 0.03
    parts = {"shelf": ks.chamfered_board((0.26, 0.26, 0.016), 0.004).apply_translation((0, 0, 0.008))}
    for k, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
        leg_mesh = trimesh.creation.box((leg, leg, height))
        parts[f"leg_{k + 1}"] = ks.placed(leg_mesh, (sx * 0.1, sy * 0.1, 0.016 + height / 2))
    parts["leg_3"] = ks.open_export(parts["leg_3"], Z)  # its top face left out
    top = ks.chamfered_board((0.32, 0.32, 0.02), 0.006)
    parts["top"] = ks.placed(top, (0, 0, 0.016 + height + 0.01))
    return parts


KIT = {
    "side_table": side_table,
    "round_table": round_table,
    "stool": stool,
    "chair": chair,
    "bookcase": bookcase,
    "tv_bench": tv_bench,
    "desk": desk,
    "drawer_box": drawer_box,
    "nightstand": nightstand,
    "side_table_full": side_table_full,
    "coffee_table_full": coffee_table_full,
}
KIT_DENSITY = {"nightstand": {"top": 750.0}}
"""Materials other than the loader's 600 kg/m^3 board, given in the model's YAML source (oak)."""


def write_assembled(parts: dict, folder: Path, densities=None) -> Path:
    """One STL a part, in the assembled frame; the folder is the source. With ``densities``
    (name -> kg/m^3) each STL is centred and ``model.yaml`` lists the parts, their poses and
    those densities; it is the source."""
    folder.mkdir(parents=True, exist_ok=True)
    for stale in [*folder.glob("*.stl"), *folder.glob("model.yaml")]:
        stale.unlink()
    if densities is None:
        for name, mesh in parts.items():
            mesh.export(folder / f"{name}.stl")
        return folder
    entries = []
    for name, mesh in parts.items():
        centre = mesh.bounds.mean(axis=0)
        mesh.copy().apply_translation(-centre).export(folder / f"{name}.stl")
        entry = {"name": name, "mesh": f"{name}.stl", "pose": [*np.round(centre, 9).tolist(), 0.0, 0.0, 0.0]}
        if name in densities:
            entry["density"] = densities[name]
        entries.append(entry)
    (folder / "model.yaml").write_text(yaml.safe_dump({"parts": entries}, sort_keys=False))
    return folder / "model.yaml"


def write_kit(root: Path, models=None) -> list[Path]:
    """Write ``root/kit_<model>/assembled/`` and lay each out with make_task into ``root/kit_<model>``.

    Scenes are the worlds written alongside: ``root/table``, or the model's :data:`KIT_SCENE`.
    """
    folders = []
    for name in models or KIT:
        folder = Path(root) / f"kit_{name}"
        source = write_assembled(KIT[name](), folder / "assembled", KIT_DENSITY.get(name))
        scene = Path(root) / KIT_SCENE.get(name, "table")
        make_task(source, folder, scene=scene, base=KIT_BASE.get(name), seed=KIT_SEED)
        folders.append(folder)
    return folders
