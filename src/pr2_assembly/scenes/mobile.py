"""Worlds beyond a fixed base's reach (issue 16): the robot must drive between stations.

``wide_table``: the paper's table built twice on one 2.6 m work table, the two assemblies 1.3 m
apart (their goals up to 1.5 m apart, their parts up to 1.1 m to the side of the start): no single
base pose reaches both, so the robot drives along the table. Each copy is the ``table`` scene
shifted along y, parts and rack alike; the work table's top is declared as a surface.
``two_tables``: the paper's table again, its pedestal on the assembly table in front of the
robot and its legs and top board (in their rack) on a side table 2 m to the robot's right (table
centres 2 m apart, 0.8 m of floor between them): every part is picked at the side table, carried
2 m in hand and placed at the assembly table (pick, drive, place).
``island_table``: a bare table with floor on every side, one block on it: the scene in which
make_task lays out full-size furniture for a robot that walks round the work (the kit's
``side_table_full`` and ``coffee_table_full``).
Frame and conventions as :mod:`.builders`.
"""

from __future__ import annotations

from pr2_assembly.scenes.builders import TABLE_TOP_Z, SceneBuilder, cube_grasps, pose, table

WIDE_TABLE_SPACING_M = 1.3
WIDE_TOP_Y_M = 2.6


def add_wide_room(scene: SceneBuilder, width: float, centre_y: float = 0.0) -> None:
    """Floor and a work table ``width`` m long (along y, centred at world y ``centre_y``) in front
    of the robot; the floor reaches 0.7 m past the table's ends (at least 4 m)."""
    floor = max(4.0, width + 1.4)
    scene.obstacle("floor", [((4.0, floor, 0.02), (0.0, 0.0, -0.01))], (0.3, centre_y, 0.0))
    top, leg_h = 0.04, TABLE_TOP_Z - 0.04
    boxes = [((0.70, width, top), (0.0, 0.0, TABLE_TOP_Z - top / 2))]
    half = width / 2 - 0.05
    boxes += [((0.04, 0.04, leg_h), (sx * 0.31, sy * half, leg_h / 2)) for sx in (-1, 1) for sy in (-1, 1)]
    scene.obstacle("work_table", boxes, (0.70, centre_y, 0.0))


def _shifted(entry_pose: list, dy: float) -> list:
    return [entry_pose[0], round(entry_pose[1] + dy, 6), *entry_pose[2:]]


def wide_table() -> SceneBuilder:
    """Two of the paper's tables 1.3 m apart on one long work table (see the module docstring)."""
    scene = SceneBuilder("wide_table")
    add_wide_room(scene, WIDE_TOP_Y_M)
    for tag, dy in (("a", -WIDE_TABLE_SPACING_M / 2), ("b", WIDE_TABLE_SPACING_M / 2)):
        paper = table()
        room = {o["name"] for o in paper.obstacles if o["name"] != "board_rack"}  # ours is wider
        scene.meshes.update({k: m for k, m in paper.meshes.items() if k not in room})
        for part in paper.parts:
            entry = dict(part, name=f"{part['name']}_{tag}")
            entry["initial"], entry["goal"] = _shifted(part["initial"], dy), _shifted(part["goal"], dy)
            scene.parts.append(entry)
        rack = next(o for o in paper.obstacles if o["name"] == "board_rack")
        scene.obstacles.append(dict(rack, name=f"board_rack_{tag}", pose=_shifted(rack["pose"], dy)))
    scene.workspace = {"lower": [-0.6, -1.6, 0.0], "upper": [1.2, 1.6, 1.6]}
    scene.surfaces = [
        {"name": "work_table", "lower": [0.35, -WIDE_TOP_Y_M / 2], "upper": [1.05, WIDE_TOP_Y_M / 2],
         "z": TABLE_TOP_Z},
    ]  # fmt: skip
    return scene


SIDE_TABLE_Y_M = -2.0
"""Centre of the side table (m, world y): 2 m from the assembly table's centre."""


def two_tables() -> SceneBuilder:
    """The paper's table with its loose parts on a side table 2 m away (see the module docstring)."""
    scene = SceneBuilder("two_tables")
    paper = table()
    room = {o["name"] for o in paper.obstacles if o["name"] != "board_rack"}
    scene.meshes.update({k: m for k, m in paper.meshes.items() if k not in room})
    scene.obstacle("floor", [((4.0, 5.0, 0.02), (0.0, 0.0, -0.01))], (0.3, -1.0, 0.0))
    top, leg_h = 0.04, TABLE_TOP_Z - 0.04
    boxes = [((0.70, 1.20, top), (0.0, 0.0, TABLE_TOP_Z - top / 2))]
    boxes += [((0.04, 0.04, leg_h), (sx * 0.31, sy * 0.55, leg_h / 2)) for sx in (-1, 1) for sy in (-1, 1)]
    for name, y in (("work_table", 0.0), ("side_table", SIDE_TABLE_Y_M)):
        scene.obstacle(name, boxes, (0.70, y, 0.0))
    for part in paper.parts:
        moved = part["name"] != "pedestal"  # the pedestal waits on the assembly table
        entry = dict(part, initial=_shifted(part["initial"], SIDE_TABLE_Y_M) if moved else part["initial"])
        scene.parts.append(entry)
    rack = next(o for o in paper.obstacles if o["name"] == "board_rack")
    scene.obstacles.append(dict(rack, pose=_shifted(rack["pose"], SIDE_TABLE_Y_M)))
    scene.workspace = {"lower": [-0.6, -2.8, 0.0], "upper": [1.2, 0.8, 1.6]}
    scene.surfaces = [
        {"name": name, "lower": [0.35, y - 0.6], "upper": [1.05, y + 0.6], "z": TABLE_TOP_Z}
        for name, y in (("work_table", 0.0), ("side_table", SIDE_TABLE_Y_M))
    ]
    return scene


ISLAND_CENTRE_X_M = 0.8
ISLAND_SIZE_M = (0.9, 1.4)  # x (depth, from the robot) by y (length)


def free_table(depth: float, length: float) -> list:
    """Boxes of a table ``depth`` (x) by ``length`` (y) m, its top at :data:`TABLE_TOP_Z`, a leg
    5 cm inside each corner (centred at the origin)."""
    top, leg_h = 0.04, TABLE_TOP_Z - 0.04
    boxes = [((depth, length, top), (0.0, 0.0, TABLE_TOP_Z - top / 2))]
    boxes += [
        ((0.04, 0.04, leg_h), (sx * (depth / 2 - 0.05), sy * (length / 2 - 0.05), leg_h / 2))
        for sx in (-1, 1)
        for sy in (-1, 1)
    ]
    return boxes


def island_table(length: float = ISLAND_SIZE_M[1], name: str = "island_table") -> SceneBuilder:
    """A bare 0.9 x 1.4 m table (``length`` m along y) free-standing in a room, floor on every
    side: a scene for make_task where the robot walks around the work (no parts of its own but a
    block to pick)."""
    scene = SceneBuilder(name)
    floor = max(5.0, length + 3.6)  # 1.8 m of floor past the table's ends, as at 1.4 m
    scene.obstacle("floor", [((5.0, floor, 0.02), (0.0, 0.0, -0.01))], (ISLAND_CENTRE_X_M, 0.0, 0.0))
    depth = ISLAND_SIZE_M[0]
    scene.obstacle("work_table", free_table(depth, length), (ISLAND_CENTRE_X_M, 0.0, 0.0))
    size = 0.05
    start = (ISLAND_CENTRE_X_M - depth / 2 + 0.13, -0.1, TABLE_TOP_Z + size / 2)
    goal = (ISLAND_CENTRE_X_M - depth / 2 + 0.13, 0.1, TABLE_TOP_Z + size / 2)
    scene.part("block", "block", [((size,) * 3, (0, 0, 0))], pose(start), pose(goal), cube_grasps(size))
    reach_y = max(2.0, length / 2 + 1.3)  # the workspace reaches 1.3 m past the ends, as at 1.4 m
    scene.workspace = {"lower": [-1.0, -reach_y, 0.0], "upper": [2.6, reach_y, 1.6]}
    lower = [round(ISLAND_CENTRE_X_M - depth / 2, 6), -length / 2]
    upper = [round(ISLAND_CENTRE_X_M + depth / 2, 6), length / 2]
    scene.surfaces = [{"name": "work_table", "lower": lower, "upper": upper, "z": TABLE_TOP_Z}]
    return scene


MOBILE_WORLDS = {"wide_table": wide_table, "two_tables": two_tables, "island_table": island_table}
