"""``tall_shelf``: the 10-board shelf of ``bench task``, built lying on its back (issue 16).

Why it lies down. ``bench task``'s shelf with N = 10 inner boards (:func:`.builders.bookshelf`
with ``n_shelves=10``) stands 1.26 m tall on the 0.60 m work table: its top board goes on at
1.84 m. Over 200,000 random right-arm configurations within the soft limits with the torso fully
up (0.325 m), the PR2's tool point reaches at most 1.75 m in any orientation, 1.63 m with the
gripper horizontal and 1.26 m pointing down (README, Status); driving closer does not raise the
arm. So it is built as a furniture maker builds a bookcase taller than they reach (IKEA's
instructions for tall bookcases): lying on its back on a long work table in front of the
robot, and the robot drives along it (base moves).

The shelf is the same: the same boards, the same sides with their ledges, the same 0.5 mm slot
clearances and 1 mm side gaps, the same ten inner boards (the meshes of ``bookshelf(10)``). Each
part's goal is its upright goal turned by :data:`LYING` (the shelf's front up, its back on the
table, its bottom board at +y) about the back edge of the bottom board. Lying down:

- the bottom board (fixed: initial == goal) stands on its back edge, its slots facing -y;
- the sides stand on their back edges (1.24 m long, 0.16 m tall), their ends in the bottom's
  slots, which run vertically lying down, so each side is lowered in from above;
- the inner boards hang 2 cm above the table between the sides (flush with the front, as upright)
  and the top board stands on its back edge over the sides' far ends.

Nothing holds a lying part up but its fit and its fasteners (``connections``): the sides are
cam-locked to the bottom, every inner board and the top board to both sides, as a bookcase's
fixed shelves are. Every panel starts standing in a board rack on the table in the orientation
it goes in (front edge up, grasped there from above): inner boards 1 to 5 in a rack past the
bottom board, 6 to 10 and then the top board past the top end, the two sides (longer than the
carcass's inside, so they cannot wait within its footprint) between low guides past boards
1 to 5, in line with their goals, on a 3.75 m table. No single base pose reaches both ends of
those 3.7 m of parts (the arms reach about 0.8 m from a shoulder), so the robot drives along the
shelf, and carries the sides in hand.
Frame and conventions as :mod:`.builders`.
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from pr2_assembly.scenes.builders import (
    STAND_EDGE_UP,
    TABLE_TOP_Z,
    SceneBuilder,
    ShelfDims,
    add_guides,
    bookshelf,
    grasp,
    pose,
)
from pr2_assembly.scenes.mobile import add_wide_room

N_SHELVES = 10
TABLE_Y_M = (-1.35, 2.40)
"""World y of the work table's ends (m)."""
TABLE_FRONT_X_M = 0.35
LYING = STAND_EDGE_UP
"""Upright shelf frame -> lying (columns: world images of the shelf axes): the depth axis x
(front at -x) points down, so the front faces up; the width axis y runs along world x (away from
the robot); the height axis z runs along world -y (the bottom board at +y)."""
CARCASS_X_M = 0.53
"""World x of the lying carcass's centre line (its near face 1 cm behind the table's front edge,
its far side's front edge 0.69 m out: within a top-down reach)."""
BOTTOM_Y_M = 0.6275
"""World y of the bottom board's outer face (the carcass spans y -0.6275 to 0.6275)."""
RACK_GAP_M, RACK_PITCH_M = 0.10, 0.07
SIDE_RACK_X_M = {"side_right": 0.375, "side_left": 0.6875}
"""World x of the sides in their rack: in line with their goals (the near one 2.5 mm farther out,
its outer guide on the table), so a side is carried along the table in the same hold and placed
from the same distance to the table as it was picked (held 0.7 m ahead, the far side cannot be
placed from a base pose nearer the table than where it was picked)."""
SIDE_RACK_NEAR_END_M = 1.10
"""World y of the sides' nearer ends in their rack (past the guides of inner board 1)."""
TOP_RACK_GAP_M = 0.55
SIDE_GRASP_DEPTH_M = 0.045


def lay_down(upright: list, d: ShelfDims) -> list:
    """The lying pose ``[x, y, z, a, b, g]`` of a part whose upright goal is ``upright``: turned by
    :data:`LYING` about the back edge of the bottom board's underside (upright (d.x + depth/2, 0,
    table top)), which goes to (:data:`CARCASS_X_M`, :data:`BOTTOM_Y_M`, table top)."""
    pivot = np.array([d.x + d.depth / 2, 0.0, TABLE_TOP_Z])
    rotation = Rotation.from_euler("xyz", upright[3:]).as_matrix()
    xyz = LYING @ (np.asarray(upright[:3]) - pivot) + np.array([CARCASS_X_M, BOTTOM_Y_M, TABLE_TOP_Z])
    return pose(xyz, LYING @ rotation)


SIDE_GUIDE_H_M = 0.02
"""Height of the guides the sides stand between (m), lower than a board rack's: under the 3 cm
that the insertion into the carry pose (5 cm, 5 mm margin) leaves of its 8 cm."""


def _standing(goal: list, mesh, x: float, y: float, floor: float = TABLE_TOP_Z) -> list:
    """``goal`` moved to stand at (x, y) on a top at z ``floor``: its lying orientation, its lowest
    point (the back edge; the inner boards are narrower than the frame) on that top."""
    rotation = Rotation.from_euler("xyz", goal[3:]).as_matrix()
    z = floor - float((mesh.vertices @ rotation.T)[:, 2].min())
    return [round(x, 6), round(y, 6), round(z, 6), *goal[3:]]


def _shelf_rack_y(k: int) -> float:
    """Rack y of inner board ``k`` (1-based): boards 1-5 past the bottom, 6-10 past the top; in
    each rack the board that goes farthest in waits nearest the carcass."""
    half = N_SHELVES // 2
    if k <= half:
        return BOTTOM_Y_M + RACK_GAP_M + RACK_PITCH_M * (half - k)
    return -BOTTOM_Y_M - RACK_GAP_M - RACK_PITCH_M * (k - half - 1)


def _side_grasp(d: ShelfDims, ledge_zs) -> dict:
    """Top-down on the side's front edge at its middle, between two ledges (fingers across its
    thickness, part y): the one-arm hold of a 1.8 kg panel at its centre of mass. The fingers
    reach 4.5 cm down the edge (``SIDE_GRASP_DEPTH_M``), so that the far side, held 0.7 m out,
    is let go and retreated from (9 cm up) within the arm's reach."""
    between = min(((a + b) / 2 for a, b in itertools.pairwise(ledge_zs)), key=abs)
    return grasp("front_edge", "any", (-d.depth / 2 + SIDE_GRASP_DEPTH_M, 0.0, between), np.eye(3), d.thick)


def tall_shelf() -> SceneBuilder:
    """``bookshelf(10)`` assembled lying on its back along a long table (see the module docstring)."""
    d = ShelfDims()
    upright = bookshelf(n_shelves=N_SHELVES, name="tall_shelf")
    scene = SceneBuilder("tall_shelf", torso_height=0.2)
    add_wide_room(scene, TABLE_Y_M[1] - TABLE_Y_M[0], sum(TABLE_Y_M) / 2)
    room = {"floor", "work_table", "board_rack"}  # ours: a longer table, racks where the parts wait
    scene.meshes.update({k: m for k, m in upright.meshes.items() if k not in room})
    side_racks, shelf_racks = [], []
    for part in upright.parts:
        entry = dict(part, goal=lay_down(part["goal"], d))
        name, goal = part["name"], entry["goal"]
        mesh = upright.meshes[Path(part["mesh"]).stem]
        if name == "bottom":
            entry["initial"] = goal
        elif name.startswith("side_"):
            x, y = SIDE_RACK_X_M[name], SIDE_RACK_NEAR_END_M + _side_length(d) / 2
            entry["initial"] = _standing(goal, mesh, x, y)
            entry["grasps"] = [_side_grasp(d, _ledge_zs(d))]
            side_racks.append((x, y, _side_length(d), d.thick))
        elif name == "top":
            y = -BOTTOM_Y_M - TOP_RACK_GAP_M
            entry["initial"] = _standing(goal, mesh, CARCASS_X_M, y)
            shelf_racks.append((CARCASS_X_M, y, d.inner + 2 * d.thick + 0.008, 0.03))
        else:
            y = _shelf_rack_y(int(name.split("_")[1]))
            entry["initial"] = _standing(goal, mesh, CARCASS_X_M, y)
            shelf_racks.append((CARCASS_X_M, y, d.inner - 0.002, d.thick))
        scene.parts.append(entry)
    add_guides(scene, "board_rack", shelf_racks)
    add_guides(scene, "side_guides", side_racks, SIDE_GUIDE_H_M, along="y")
    _finish(scene)
    return scene


def _side_length(d: ShelfDims) -> float:
    """Height (m) of a side of ``bookshelf(N_SHELVES)`` (as the builder computes it)."""
    return 0.09 + (N_SHELVES - 1) * d.shelf_gap + 0.13 + d.slot_depth


def _ledge_zs(d: ShelfDims) -> list[float]:
    """Ledge heights (m) in a side's frame (origin at its centre), bottom first."""
    half = _side_length(d) / 2
    return [-half + d.slot_depth + 0.09 + k * d.shelf_gap - 0.005 for k in range(N_SHELVES)]


def _finish(scene: SceneBuilder) -> None:
    """Fasteners, the workspace and the table's top as the surface."""
    shelves = [p["name"] for p in scene.parts if p["name"].startswith("shelf_") or p["name"] == "top"]
    sides = ("side_right", "side_left")
    scene.extra["connections"] = [{"parts": [s, "bottom"], "type": "cam"} for s in sides] + [
        {"parts": [b, s], "type": "cam"} for b in shelves for s in sides
    ]
    (y0, y1), table = TABLE_Y_M, {"name": "work_table", "z": TABLE_TOP_Z}
    scene.workspace = {"lower": [-0.6, y0 - 0.2, 0.0], "upper": [1.2, y1 + 0.2, 1.6]}
    scene.surfaces = [table | {"lower": [TABLE_FRONT_X_M, y0], "upper": [1.05, y1]}]
