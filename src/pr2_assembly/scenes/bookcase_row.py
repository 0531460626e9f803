"""A row of bookcases that stays within the robot's reach, and an island table long enough to
hold the row and its parts: ``bench scale``'s shelves.

An upright bookcase grows by :data:`ShelfDims.shelf_gap` (11 cm) a board: with 8 inner boards
its top board goes on 1.6 m above the floor on the 0.6 m table, above what the PR2 reaches from
above (1.26 m pointing down, 1.63 m horizontal: :mod:`pr2_assembly.scenes.tall_shelf`), so
make_task rightly finds every goal out of reach (``bench scale`` before: N = 8, 16, 32). A user
with 32 boards to shelve builds a row of bookcases, as a furniture maker would: N boards make
``ceil(N / BOARDS_PER_CASE)`` bookcases of :func:`pr2_assembly.scenes.builders.bookshelf`
(two sides, a top and their boards, the boards shared out evenly), standing side by side
:data:`CASE_GAP_M` apart in the slots of one long bottom board, the plinth (make_task's base: a
second bottom lying flat is a 3 cm board no gripper takes off the table). One bookcase (N up to
4) is the bookshelf itself, its part names kept.
The scene is ``worlds/island_table``'s free-standing table (floor on every side, a robot that
walks round it) grown along y to hold the row and its room, and a parts table as long beside it
across an aisle (a workshop's bench beside its assembly table, :func:`write_scene`): make_task
lays each part at the free place nearest its slot (:mod:`pr2_assembly.authoring.layout_surfaces`),
across the aisle from it, so that no part is carried along the row.
"""

from __future__ import annotations

import math
from pathlib import Path

import yaml

from pr2_assembly.scenes import mobile
from pr2_assembly.scenes.builders import TABLE_TOP_Z, SceneBuilder, ShelfDims, _slotted_board, bookshelf, pose

BOARDS_PER_CASE = 4
"""Inner boards of one bookcase: its top board 1.2 m above the floor, within a top-down reach."""
CASE_GAP_M = 0.1
"""Free floor between neighbouring bookcases of a row (m): room for the fingers at their sides."""
BOTTOM_H_M = 0.03  # the bookshelf's bottom board
AISLE_M = 1.8
"""Free floor (m) between the island table and the parts table: the PR2 turns there holding a
part it picked (a bookcase's side, 0.58 m tall, held about 0.6 m in front of the base: 0.9 m
from the base's centre, below the tables' tops). At 1.2 m the 8-board shelf's fourth held drive
(side_left_1) found no collision-free turn in 12 tries; at 1.6 and 1.8 m every drive did."""
PARTS_TABLE_DEPTH_M = 0.8
"""Depth (m, along x) of the parts table: within the arms' reach from the aisle (0.55 m from
the edge, 0.85 m with the base under the top, :mod:`pr2_assembly.authoring.station_reach`),
and narrower than the island, so that the island is the widest top, where the row stands."""
ROW_ROOM_M = 0.4
"""Free table (m) make_task keeps round the row (its ``assembly_room_m``): a board slides into
its bookcase from the side, and the arm that holds it reaches in over whatever lies in front
(boards laid 0.22 and 0.34 m before the row: the forearm hit them at every place station;
the table is 0.38 m deep before the row, so none is laid before it)."""


def cases(n: int) -> list[int]:
    """Inner boards of each bookcase of the row for ``n`` boards (even shares, larger first)."""
    count = math.ceil(n / BOARDS_PER_CASE)
    return [n // count + (k < n % count) for k in range(count)]


def parts(n: int) -> int:
    """Parts of the row for ``n`` boards: the boards, the plinth, each bookcase's sides and top."""
    return n + 1 + 3 * len(cases(n))


def case_pitch() -> float:
    """Distance (m) between the centres of neighbouring bookcases."""
    d = ShelfDims()
    return _case_width(d) + CASE_GAP_M


def _case_width(d: ShelfDims) -> float:
    return d.inner + 2 * d.thick + 0.008  # the bookshelf's bottom board: its sides in its slots


def write_assembled(n: int, folder: Path) -> Path:
    """The assembled row of bookcases for ``n`` boards as ``folder/shelf_n<n>/assembled.yaml``
    (a mesh a distinct part shape in ``meshes/``; every part at its assembled pose)."""
    root = Path(folder) / f"shelf_n{n}"
    (root / "meshes").mkdir(parents=True, exist_ok=True)
    shares, meshes = cases(n), SceneBuilder("row")
    shifts = [(k - (len(shares) - 1) / 2) * case_pitch() for k in range(len(shares))]
    entries = []
    for k, (boards, shift) in enumerate(zip(shares, shifts)):
        case = bookshelf(n_shelves=boards, name=f"case_{k + 1}")
        for part in case.parts:
            name = _row_name(part["name"], k, sum(shares[:k]), len(shares))
            if name == "bottom" and k > 0:
                continue  # one plinth for the row
            key, mesh, offset = f"{Path(part['mesh']).stem}_b{boards}", None, shift  # a shape a size
            if name == "bottom" and len(shares) > 1:  # the plinth, centred under the row
                meshes.mesh("plinth", _plinth(shifts))
                key, mesh, offset = "plinth", meshes.meshes["plinth"], 0.0
            (mesh or case.meshes[Path(part["mesh"]).stem]).export(root / "meshes" / f"{key}.stl")
            goal = list(part["goal"])
            goal[1] = round(goal[1] + offset, 6)
            entries.append({"name": name, "mesh": f"meshes/{key}.stl", "pose": goal})
    path = root / "assembled.yaml"
    path.write_text(yaml.safe_dump({"parts": entries}, sort_keys=False))
    return path


def _row_name(name: str, case: int, boards_before: int, count: int) -> str:
    """A bookcase part's name in the row: boards numbered along it, sides and tops by bookcase."""
    if count == 1 or name == "bottom":
        return name
    if name.startswith("shelf_"):
        return f"shelf_{boards_before + int(name.split('_')[1])}"
    return f"{name}_{case + 1}"


def _plinth(shifts) -> list:
    """Boxes of the row's bottom board: the bookshelf's slotted bottom, long enough for every
    bookcase, with a slot under each of their sides (the bookshelf's slot sizes)."""
    d = ShelfDims()
    side_y = d.inner / 2 + d.thick / 2
    length = shifts[-1] - shifts[0] + _case_width(d)
    slots = [shift + sy * side_y for shift in shifts for sy in (-1, 1)]
    return _slotted_board(d, length, BOTTOM_H_M, slots, d.thick + 2 * d.clearance, d.slot_depth, True)


def table_length(n: int) -> float:
    """Length (m) of the island table and of the parts table for the row of ``n`` boards: the
    island's 1.4 m, or the row's width and its room (:data:`ROW_ROOM_M` at each end), whichever
    is longer (to 0.1 m)."""
    row = len(cases(n)) * case_pitch() + 2.0 * ROW_ROOM_M
    return max(mobile.ISLAND_SIZE_M[1], math.ceil(row * 10) / 10)


def write_scene(n: int, folder: Path) -> Path:
    """:func:`island_and_parts_table` :func:`table_length` long, as ``folder/scene_n<n>``."""
    scene = island_and_parts_table(table_length(n), f"island_table_n{n}")
    return scene.write(Path(folder) / f"scene_n{n}")


def island_and_parts_table(length: float, name: str) -> SceneBuilder:
    """``worlds/island_table`` with its table ``length`` m long and a parts table as long
    :data:`AISLE_M` in front of it (the robot's start between them, facing the island; the
    floor and the workspace grown to reach as far behind it as in front of the island)."""
    scene = mobile.island_table(length=length, name=name)
    edge = mobile.ISLAND_CENTRE_X_M - mobile.ISLAND_SIZE_M[0] / 2 - AISLE_M  # its edge on the aisle
    centre = round(edge - PARTS_TABLE_DEPTH_M / 2, 6)
    scene.obstacle("parts_table", mobile.free_table(PARTS_TABLE_DEPTH_M, length), (centre, 0.0, 0.0))
    lower, upper = [round(edge - PARTS_TABLE_DEPTH_M, 6), -length / 2], [round(edge, 6), length / 2]
    scene.surfaces.append({"name": "parts_table", "lower": lower, "upper": upper, "z": TABLE_TOP_Z})
    behind = scene.workspace["lower"][0] - (mobile.ISLAND_CENTRE_X_M - mobile.ISLAND_SIZE_M[0] / 2)
    scene.workspace["lower"][0] = round(lower[0] + behind, 6)  # as far behind it as the island's
    _grow_floor(scene)
    return scene


def _grow_floor(scene: SceneBuilder) -> None:
    """The scene's floor re-made to span its workspace in x (its length in y kept)."""
    floor = next(o for o in scene.obstacles if o["name"] == "floor")
    (lo_x, _, _), (hi_x, _, _) = scene.workspace["lower"], scene.workspace["upper"]
    length = float(scene.meshes["floor"].extents[1])
    scene.mesh("floor", [((hi_x - lo_x, length, 0.02), (0.0, 0.0, -0.01))])
    floor["pose"] = pose(((lo_x + hi_x) / 2, 0.0, 0.0))
