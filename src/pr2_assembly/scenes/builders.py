"""Builders for the task folders in ``worlds/`` (and generated variants for benchmarks).

Frame: world = PR2 base_footprint at the origin, x forward, y left, z up. A work table
(top at z = 0.60 m, front edge at x = 0.35 m) stands in front of the robot; parts wait on it
upright in board racks or on rails, thin enough for the 0.09 m gripper, as in the paper.
All parts are unions of disjoint boxes, so FCL and ODE see exact box pieces.
"""

from __future__ import annotations

import itertools
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from scipy.spatial.transform import Rotation

from pr2_assembly.model.shapes import boxes_mesh

TABLE_TOP_Z = 0.60
SEAM = 1e-4  # gap between touching boxes of one mesh, so they stay separate pieces
# Rotations (columns = world images of the part axes).
STAND_EDGE_UP = np.array([[0, 0, -1], [1, 0, 0], [0, -1, 0]], dtype=float).T  # part -x edge up
TOOL_TOP_DOWN_Y = np.array([[0, 0, -1], [0, 1, 0], [1, 0, 0]], dtype=float).T  # approach -z
TOOL_FRONT_EDGE = np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], dtype=float).T  # approach +x
TOOL_RIGHT_EDGE = np.array([[0, 1, 0], [0, 0, 1], [1, 0, 0]], dtype=float).T  # approach +y
STAND_RIGHT_EDGE_UP = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], dtype=float).T  # Rx(-90): part -y edge up


def rpy(rotation: np.ndarray) -> list[float]:
    """Fixed-axis roll, pitch, yaw of a 3x3 rotation (gimbal lock is exact here, not an error)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        angles = Rotation.from_matrix(rotation).as_euler("xyz")
    return [round(float(v), 9) for v in angles]


def pose(xyz, rotation=None) -> list[float]:
    """``[x, y, z, alpha, beta, gamma]`` list for task.yaml (``rotation`` 3x3, default identity)."""
    rotation = np.eye(3) if rotation is None else rotation
    return [round(float(v), 6) for v in xyz] + rpy(rotation)


def shrink(boxes, gap=SEAM):
    """Shrink boxes by ``gap`` so that touching boxes do not share faces."""
    return [(np.asarray(e, dtype=float) - gap, c) for e, c in boxes]


@dataclass
class SceneBuilder:
    """Collects meshes and entries, then writes ``<folder>/task.yaml`` and ``meshes/*.stl``."""

    name: str
    torso_height: float = 0.2
    parts: list = field(default_factory=list)
    obstacles: list = field(default_factory=list)
    meshes: dict = field(default_factory=dict)
    parking_lot: dict | None = None
    extra: dict = field(default_factory=dict)  # contact_tolerance_m, overlaps, connections, fasten
    workspace: dict | None = None  # default: the fixed-base workspace below
    surfaces: list = field(default_factory=list)

    def mesh(self, key: str, boxes) -> str:
        self.meshes[key] = boxes_mesh(shrink(boxes))
        return f"meshes/{key}.stl"

    def obstacle(self, name: str, boxes, xyz, rotation=None) -> None:
        self.obstacles.append({"name": name, "mesh": self.mesh(name, boxes), "pose": pose(xyz, rotation)})

    def part(self, name, mesh_key, boxes, initial, goal, grasps, density=600.0, pairs=None):
        entry = {"name": name, "mesh": self.mesh(mesh_key, boxes), "initial": initial, "goal": goal}
        entry.update({"density": density, "grasps": grasps})
        if pairs:
            entry["grasp_pairs"] = pairs
        self.parts.append(entry)

    def write(self, folder: Path) -> Path:
        (folder / "meshes").mkdir(parents=True, exist_ok=True)
        for key, mesh in self.meshes.items():
            mesh.export(folder / "meshes" / f"{key}.stl")
        data = {
            "name": self.name,
            "robot": {"base_pose": [0.0] * 6, "torso_height": self.torso_height},
            "workspace": self.workspace or {"lower": [-0.2, -1.0, 0.0], "upper": [1.2, 1.0, 1.6]},
            **({"surfaces": self.surfaces} if self.surfaces else {}),
            "obstacles": self.obstacles,
            "parts": self.parts,
        }
        if self.parking_lot:
            data["parking_lot"] = self.parking_lot
        data.update(self.extra)
        (folder / "task.yaml").write_text(yaml.safe_dump(data, sort_keys=False, width=120))
        return folder


def grasp(name, arm, xyz, rotation, width) -> dict:
    """A task.yaml grasp entry."""
    return {"name": name, "arm": arm, "pose": pose(xyz, rotation), "width": float(width)}


def add_room(scene: SceneBuilder) -> None:
    """Floor and the work table in front of the robot."""
    scene.obstacle("floor", [((3.0, 3.0, 0.02), (0.0, 0.0, -0.01))], (0.5, 0.0, 0.0))
    top, leg_h = 0.04, TABLE_TOP_Z - 0.04
    boxes = [((0.70, 1.30, top), (0.0, 0.0, TABLE_TOP_Z - top / 2))]
    boxes += [((0.04, 0.04, leg_h), (sx * 0.31, sy * 0.60, leg_h / 2)) for sx in (-1, 1) for sy in (-1, 1)]
    scene.obstacle("work_table", boxes, (0.70, 0.0, 0.0))


def add_guides(scene: SceneBuilder, name: str, boards, height: float = 0.04, along: str = "x") -> None:
    """A board rack: guide blocks ``height`` m tall on both faces of upright boards
    ``[(x, y, length, thick)]`` standing lengthwise along world ``along`` ("x" or "y"), near
    their ends, 1 mm from their faces."""
    boxes = []
    for x, y, length, thick in boards:
        for s_length in (-1, 1):
            for s_thick in (-1, 1):
                d_length, d_thick = s_length * (length / 2 - 0.01), s_thick * (thick / 2 + 0.001 + 0.0075)
                z = TABLE_TOP_Z + height / 2
                if along == "x":
                    boxes.append(((0.02, 0.015, height), (x + d_length, y + d_thick, z)))
                else:
                    boxes.append(((0.015, 0.02, height), (x + d_thick, y + d_length, z)))
    scene.obstacle(name, boxes, (0.0, 0.0, 0.0))


def cube_grasps(size: float) -> list[dict]:
    """Top-down grasps on a cube, fingers along y or along x."""
    yaw = Rotation.from_euler("x", np.pi / 2).as_matrix()  # about the approach axis
    depth = size / 2 - 0.015
    return [
        grasp("top_y", "any", (0, 0, depth), TOOL_TOP_DOWN_Y, size),
        grasp("top_x", "any", (0, 0, depth), TOOL_TOP_DOWN_Y @ yaw, size),
    ]


def three_blocks() -> SceneBuilder:
    """Three 5 cm blocks on the table become a tower (the paper's easiest case)."""
    scene = SceneBuilder("three_blocks")
    add_room(scene)
    size, z0 = 0.05, TABLE_TOP_Z + 0.025
    starts = [(0.48, -0.30), (0.62, -0.28), (0.50, 0.30)]
    for k, (name, (x, y)) in enumerate(zip(("block_a", "block_b", "block_c"), starts)):
        scene.part(
            name,
            "block",
            [((size,) * 3, (0, 0, 0))],
            pose((x, y, z0)),
            pose((0.58, 0.0, z0 + k * size)),
            cube_grasps(size),
        )
    return scene


def stacked_blocks() -> SceneBuilder:
    """The tower stands where it must be built, in the wrong order: park, then rebuild."""
    scene = SceneBuilder("stacked_blocks")
    add_room(scene)
    size, z0 = 0.05, TABLE_TOP_Z + 0.025
    names = ("block_a", "block_b", "block_c")
    for k, name in enumerate(names):
        initial = pose((0.58, 0.0, z0 + (2 - k) * size))
        scene.part(
            name,
            "block",
            [((size,) * 3, (0, 0, 0))],
            initial,
            pose((0.58, 0.0, z0 + k * size)),
            cube_grasps(size),
        )
    scene.parking_lot = {"lower": [0.45, -0.45], "upper": [0.68, -0.22], "z": TABLE_TOP_Z}
    return scene


def _pedestal_boxes(length, width, height, holes, hole, floor):
    """A slab with square blind holes at ``holes`` [(x, y)], as disjoint boxes."""
    boxes = [((length, width, floor), (0, 0, -height / 2 + floor / 2))]
    layer_h, layer_z = height - floor, floor / 2
    xs = sorted({x for x, _ in holes})
    edges = [-length / 2] + [v for x in xs for v in (x - hole / 2, x + hole / 2)] + [length / 2]
    for k, (x0, x1) in enumerate(itertools.pairwise(edges)):
        if k % 2 == 0:  # a full strip between hole columns
            boxes.append(((x1 - x0, width, layer_h), ((x0 + x1) / 2, 0, layer_z)))
            continue
        ys = sorted(y for x, y in holes if abs(x - (x0 + x1) / 2) < 1e-9)
        y_edges = [-width / 2] + [v for y in ys for v in (y - hole / 2, y + hole / 2)] + [width / 2]
        for y0, y1 in zip(y_edges[0::2], y_edges[1::2]):
            boxes.append(((x1 - x0, y1 - y0, layer_h), ((x0 + x1) / 2, (y0 + y1) / 2, layer_z)))
    return boxes


def table() -> SceneBuilder:
    """The paper's table: a pedestal with four deep holes, four legs, a top board in a rack."""
    scene = SceneBuilder("table")
    add_room(scene)
    base_xyz, base_h, hole, floor = np.array([0.58, 0.0, TABLE_TOP_Z + 0.025]), 0.05, 0.026, 0.01
    holes = [(sx * 0.11, sy * 0.075) for sx in (1, -1) for sy in (-1, 1)]
    boxes = _pedestal_boxes(0.30, 0.22, base_h, holes, hole, floor)
    scene.part("pedestal", "pedestal", boxes, pose(base_xyz), pose(base_xyz), [], density=700.0)
    leg_len, leg_w = 0.16, 0.025
    leg_z_goal = TABLE_TOP_Z + floor + leg_len / 2
    # Top grasps first, as a peg is inserted: the side grasp (approach +x) at a near hole puts the
    # wrist too close to the shoulder of the arm on the leg's side (elbow flex past its limit).
    yaw = Rotation.from_euler("x", np.pi / 2).as_matrix()  # about the approach axis
    top_z = leg_len / 2 - 0.015
    leg_grasp = [
        grasp("top_x", "any", (0, 0, top_z), TOOL_TOP_DOWN_Y @ yaw, leg_w),
        grasp("top_y", "any", (0, 0, top_z), TOOL_TOP_DOWN_Y, leg_w),
        grasp("side", "any", (0, 0, leg_len / 2 - 0.025), np.eye(3), leg_w),
    ]
    names = {
        (1, -1): "leg_far_right",
        (1, 1): "leg_far_left",
        (-1, -1): "leg_near_right",
        (-1, 1): "leg_near_left",
    }
    for (sx, sy), name in names.items():
        # staggered so that the side grasp (approach +x) of a far leg passes beside the near leg;
        # the far legs stand 6 cm from the board in the rack, room for a wrist (r 3.5 cm) over them
        start = (
            (0.62, sy * 0.38, TABLE_TOP_Z + leg_len / 2)
            if sx > 0
            else (0.48, sy * 0.27, TABLE_TOP_Z + leg_len / 2)
        )
        goal = (base_xyz[0] + sx * 0.11, sy * 0.075, leg_z_goal)
        scene.part(name, "leg", [((leg_w, leg_w, leg_len), (0, 0, 0))], pose(start), pose(goal), leg_grasp)
    # The right arm holds the top board by its right-hand edge: top-down while it stands in the
    # rack, horizontal (approach +y) when it lies on the legs; the wrist rolls about the board.
    depth, length, thick = 0.26, 0.32, 0.015
    top_goal = (base_xyz[0], 0.0, TABLE_TOP_Z + floor + leg_len + thick / 2)
    top_start = (0.55, -0.45, TABLE_TOP_Z + length / 2)
    edge_grasp = grasp("right_edge", "right", (0, -length / 2 + 0.02, 0), TOOL_RIGHT_EDGE, thick)
    scene.part(
        "top_board",
        "top_board",
        [((depth, length, thick), (0, 0, 0))],
        pose(top_start, STAND_RIGHT_EDGE_UP),
        pose(top_goal),
        [edge_grasp],
    )
    add_guides(scene, "board_rack", [(top_start[0], top_start[1], depth, thick)])
    return scene


@dataclass(frozen=True)
class ShelfDims:
    """Bookshelf sizes (m): frame depth along x, inner width along y, board thickness."""

    depth: float = 0.16
    inner: float = 0.30
    thick: float = 0.015
    slot_depth: float = 0.025
    clearance: float = 0.0005
    shelf_gap: float = 0.11
    x: float = 0.64


def _side_boxes(d: ShelfDims, height: float, ledge_zs, inward: int):
    """A side board with ledges (cleats) on its inner face for the inner shelves."""
    boxes = [((d.depth, d.thick, height), (0, 0, 0))]
    for z in ledge_zs:
        boxes.append(((0.12, 0.008, 0.01), (0.01, inward * (d.thick / 2 + 0.004 + SEAM), z - 0.005)))
    return boxes


def _slotted_board(d: ShelfDims, length: float, board_h: float, slot_ys, slot_w, slot_h, slots_up: bool):
    """A board along y with through-slots (along x) of ``slot_w`` x ``slot_h`` at ``slot_ys``."""
    sign = 1 if slots_up else -1
    solid_h = board_h - slot_h
    boxes = [((d.depth, length, solid_h), (0, 0, -sign * slot_h / 2))]
    edges = (
        [-length / 2] + [v for y in sorted(slot_ys) for v in (y - slot_w / 2, y + slot_w / 2)] + [length / 2]
    )
    for y0, y1 in zip(edges[0::2], edges[1::2]):
        boxes.append(((d.depth, y1 - y0, slot_h), (0, (y0 + y1) / 2, sign * solid_h / 2)))
    return boxes


RACK_PITCH_Y = 0.07
"""Spacing of the upright boards in the racks beside the robot (room for the fingers)."""


SHELF_RACK_Y = (-0.47, 0.47, -0.61, 0.54, 0.61)
"""Rack y of the inner shelves that fit on the table (the top board stands at y = -0.54)."""


def rack_slots(n_shelves: int) -> list[float]:
    """Rack y of each inner shelf; beyond five, alternately right and left past the table edge."""
    extra = [s * (0.68 + RACK_PITCH_Y * (j // 2)) for j, s in zip(range(n_shelves), itertools.cycle((-1, 1)))]
    return (list(SHELF_RACK_Y) + extra)[:n_shelves]


def bookshelf(n_shelves: int = 2, name: str = "bookshelf") -> SceneBuilder:
    """Two sides in a slotted bottom, a slotted top, and inner shelves slid in on ledges.

    The torso is raised to 0.3 m: at 0.2 m the gripper holding the upper shelf by its front edge,
    16 cm in front of its goal (where the slide-in starts), is closer to both shoulders than a
    folded elbow reaches.
    """
    d = ShelfDims()
    scene = SceneBuilder(name, torso_height=0.3)
    add_room(scene)
    bottom_h, side_y = 0.03, d.inner / 2 + d.thick / 2
    bottom_z = TABLE_TOP_Z + bottom_h / 2
    bottom_top = TABLE_TOP_Z + bottom_h
    shelf_zs = [bottom_top + 0.09 + k * d.shelf_gap for k in range(n_shelves)]  # bottom faces
    height = shelf_zs[-1] - bottom_top + 0.13 + d.slot_depth
    slot_w, length = d.thick + 2 * d.clearance, d.inner + 2 * d.thick + 0.008
    bottom = _slotted_board(d, length, bottom_h, (-side_y, side_y), slot_w, d.slot_depth, True)
    scene.part(
        "bottom", "bottom", bottom, pose((d.x, 0, bottom_z)), pose((d.x, 0, bottom_z)), [], density=700.0
    )
    side_z = bottom_top - d.slot_depth + height / 2
    side_grasp = [grasp("top_edge", "any", (0, 0, height / 2 - 0.02), TOOL_TOP_DOWN_Y, d.thick)]
    racks = []
    for sy, side in ((-1, "right"), (1, "left")):
        ledges = [z - side_z for z in shelf_zs]
        start = (0.47, sy * 0.40, TABLE_TOP_Z + height / 2)
        scene.part(
            f"side_{side}",
            f"side_{side}",
            _side_boxes(d, height, ledges, -sy),
            pose(start),
            pose((d.x, sy * side_y, side_z)),
            side_grasp,
        )
        racks.append((start[0], start[1], d.depth, d.thick))
    top_h, top_slot = 0.03, 0.015
    top_board = _slotted_board(d, length, top_h, (-side_y, side_y), slot_w, top_slot, False)
    top_z = side_z + height / 2 - top_slot + top_h / 2
    top_start = (0.56, -0.54, TABLE_TOP_Z + d.depth / 2)
    top_grasp = [grasp("front_edge", "any", (-d.depth / 2 + 0.02, 0, 0), TOOL_FRONT_EDGE, top_h)]
    scene.part("top", "top", top_board, pose(top_start, STAND_EDGE_UP), pose((d.x, 0, top_z)), top_grasp)
    racks.append((top_start[0], top_start[1], length, top_h))
    shelf_depth, shelf_len = 0.14, d.inner - 0.002
    shelf_grasp = [grasp("front_edge", "any", (-shelf_depth / 2 + 0.02, 0, 0), TOOL_FRONT_EDGE, d.thick)]
    for k, (z, y) in enumerate(zip(shelf_zs, rack_slots(n_shelves))):
        start = (0.56, y, TABLE_TOP_Z + shelf_depth / 2)
        goal = (d.x - (d.depth - shelf_depth) / 2, 0.0, z + d.thick / 2)
        scene.part(
            f"shelf_{k + 1}",
            "shelf",
            [((shelf_depth, shelf_len, d.thick), (0, 0, 0))],
            pose(start, STAND_EDGE_UP),
            pose(goal),
            shelf_grasp,
        )
        racks.append((start[0], start[1], shelf_len, d.thick))
    add_guides(scene, "board_rack", racks)
    return scene


def long_board() -> SceneBuilder:
    """An 80 cm board: held at one end by one arm it slips; two arms carry it."""
    scene = SceneBuilder("long_board")
    add_room(scene)
    depth, length, thick = 0.12, 0.80, 0.02
    # The palm reaches 5 cm below the board's mid-plane: on 6 cm rails it passes 2 cm above the
    # table. The board starts 3 cm farther out than before so that its front edge, lifted, stays
    # out of the folded-elbow limit of both arms.
    rail_h, goal_h, start_x = 0.06, 0.10, 0.50
    for tag, x, h in (("rails_start", start_x, rail_h), ("rails_goal", 0.62, goal_h)):
        boxes = [((0.10, 0.06, h), (0, sy * 0.28, h / 2)) for sy in (-1, 1)]  # clear of every grasp
        scene.obstacle(tag, boxes, (x, 0.0, TABLE_TOP_Z))
    start = (start_x, 0.0, TABLE_TOP_Z + rail_h + thick / 2)
    goal = (0.62, 0.0, TABLE_TOP_Z + goal_h + thick / 2)
    edge_x = -depth / 2 + 0.02
    grasps = [
        grasp("edge_right", "right", (edge_x, -0.2, 0), TOOL_FRONT_EDGE, thick),
        grasp("edge_left", "left", (edge_x, 0.2, 0), TOOL_FRONT_EDGE, thick),
        grasp("end_right", "right", (edge_x, -0.36, 0), TOOL_FRONT_EDGE, thick),
    ]
    scene.part(
        "long_board",
        "long_board",
        [((depth, length, thick), (0, 0, 0))],
        pose(start),
        pose(goal),
        grasps,
        density=700.0,
        pairs=[["edge_right", "edge_left"]],
    )
    return scene


WORLDS = {
    "three_blocks": three_blocks,
    "stacked_blocks": stacked_blocks,
    "table": table,
    "bookshelf": bookshelf,
    "long_board": long_board,
}
"""The worlds made of closed boxes; :data:`pr2_assembly.scenes.worlds.WORLDS` adds the furniture."""
