"""MSL-format 3D rigid-body problems for ``bench msl``, in MSL's units (tens of units, no metres).

Each builder returns a free-flying :class:`pr2_assembly.model.task.Task` that
:func:`write` exports as an MSL problem folder (``Robot``, ``Obst``, ``InitialState``,
``GoalState``, ``LowerState``/``UpperState``, ``PlannerDeltaT``, ``Model3DRigid``,
``GeomPQP3DRigid``, ``Holonomic`` and the parameter files MSL's folders also hold: ``GeomDim``,
``GapError``, the camera and world box, a saved ``RRTConCon.gz`` graph...), which the bench then
loads back as a user's folder would be:

* ``slot``: a plate through a narrow slot in a wall (it must turn flat to fit);
* ``cage``: a twisted cross out of a cage of bars (it must turn through a window);
* ``corner``: an L-shaped piece around the corner of a closed corridor;
* ``bar_gap``: a long bar, parallel to a wall, through a small square hole in it (a rotation);
* ``grid``: a cube through one of a grid of windows barely wider than it (a narrow passage).

Obstacles are boxes that overlap instead of touching, as CAD exports of walls often are; the L
is one closed non-convex prism. Poses are ``[x, y, z, alpha, beta, gamma]`` (units, rad).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

from pr2_assembly.model import msl_format
from pr2_assembly.model.geometry import pose_from_xyzrpy
from pr2_assembly.model.shapes import box_mesh, boxes_mesh
from pr2_assembly.model.task import Obstacle, Part, Task

STEP = 0.5  # PlannerDeltaT of every problem (units): ~1/200 of the workspace diagonal
OVERLAP = 0.1  # neighbouring wall boxes overlap by this (no shared vertices, separate pieces)


def _wall_with_hole(x: float, thickness: float, half: float, hole_y, hole_z) -> trimesh.Trimesh:
    """A wall ``x +- thickness/2`` of half-size ``half`` in y and z, with a rectangular hole."""
    (y0, y1), (z0, z1) = hole_y, hole_z
    o = OVERLAP
    boxes = [
        ((thickness, 2 * half, half - z1), (x, 0.0, (z1 + half) / 2)),  # above the hole
        ((thickness, 2 * half, half + z0), (x, 0.0, (z0 - half) / 2)),  # below
        ((thickness, half + y0, z1 - z0 + 2 * o), (x, (y0 - half) / 2, (z0 + z1) / 2)),  # left
        ((thickness, half - y1, z1 - z0 + 2 * o), (x, (y1 + half) / 2, (z0 + z1) / 2)),  # right
    ]
    return boxes_mesh(boxes)


def _l_prism(long: float, short: float, width: float, height: float) -> trimesh.Trimesh:
    """A closed L-shaped prism: arms ``long`` (x) and ``short`` (y) of ``width``, ``height`` thick."""
    outline = np.array([[0, 0], [long, 0], [long, width], [width, width], [width, short], [0, short]])
    fan = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5]])
    mesh = trimesh.creation.extrude_triangulation(outline, fan, height)
    mesh.apply_translation([-width / 2, -width / 2, -height / 2])  # part frame at the corner
    return mesh


def _task(name: str, mesh, obstacle, initial, goal, bounds) -> Task:
    part = Part("part0", mesh, "Robot", pose_from_xyzrpy(initial), pose_from_xyzrpy(goal), mass=1.0)
    obstacles = (Obstacle("Obst", obstacle, "Obst", np.eye(4)),)
    lower, upper = (np.asarray(b, dtype=float) for b in bounds)
    return Task(name, Path(name), (part,), obstacles, None, None, (lower, upper), False, STEP)


def slot() -> Task:
    plate = box_mesh((8.0, 10.0, 1.5))
    wall = _wall_with_hole(0.0, 2.0, 30.0, (-7.0, 7.0), (-3.5, 3.5))
    initial = [-15.0, 0.0, 0.0, 1.2, 0.0, 0.4]
    goal = [15.0, 0.0, 0.0, -0.9, 0.3, 0.0]
    return _task("slot", plate, wall, initial, goal, ([-25, -25, -25], [25, 25, 25]))


def cage() -> Task:
    half, bar = 10.0, 1.5
    bars = []
    for axis in range(3):  # the 12 edges and, per face, a middle bar splitting it into two windows
        for a, b in ((-1, -1), (-1, 1), (1, -1), (1, 1)):
            centre = np.zeros(3)
            others = [i for i in range(3) if i != axis]
            centre[others[0]], centre[others[1]] = a * half, b * half
            extents = np.full(3, bar)
            extents[axis] = 2 * half + bar + OVERLAP
            bars.append((extents, centre))
        for side in (-1, 1):
            centre = np.zeros(3)
            centre[axis] = side * half
            extents = np.full(3, bar)
            extents[(axis + 1) % 3] = 2 * half - OVERLAP
            bars.append((extents, centre))
    cross = boxes_mesh([((12.0, 1.5, 1.5), (0.0, 0.0, 0.0)), ((1.5, 12.0, 1.5), (0.0, 0.0, 2.5))])
    return _task("cage", cross, boxes_mesh(bars), [0, 0, 0, 0.3, 0.2, 0.1], [22, 0, 0, 0, 0, 0.0],
                 ([-30, -30, -30], [30, 30, 30]))  # fmt: skip


def corner() -> Task:
    w, h, far, o = 6.0, 6.0, 30.0, OVERLAP  # corridor width and height, arm lengths
    solid = [  # the corridor runs along -y to the corner at the origin, then along +x
        ((far + w, far + w, 2.0), (far / 2, -far / 2, -h / 2 - 1.0 + o)),  # floor
        ((far + w, far + w, 2.0), (far / 2, -far / 2, h / 2 + 1.0 - o)),  # ceiling
        ((2.0, far + w, h + 2 * o), (-w / 2 - 1.0 + o, -far / 2, 0.0)),  # outer wall along y
        ((far + w, 2.0, h + 2 * o), (far / 2, w / 2 + 1.0 - o, 0.0)),  # outer wall along x
        ((far, far, h + 2 * o), (w / 2 + far / 2, -w / 2 - far / 2, 0.0)),  # the inner block
    ]
    piece = _l_prism(7.0, 5.0, 1.5, 1.5)
    # in along -y with the short arm across the corridor, out along +x the same way
    return _task("corner", piece, boxes_mesh(solid), [1.5, -24.0, 0.0, 0.0, 0.0, np.pi / 2],
                 [24.0, -1.5, 0.0, 0.0, 0.0, 0.0], ([-3, -30, -3], [30, 3, 3]))  # fmt: skip


def bar_gap() -> Task:
    bar = box_mesh((2.0, 16.0, 2.0))  # along y: parallel to the wall
    wall = _wall_with_hole(0.0, 2.0, 30.0, (-4.5, 4.5), (-4.5, 4.5))
    return _task("bar_gap", bar, wall, [-14.0, 0.0, 0.0, 0.0, 0.0, 0.0], [14.0, 0.0, 0.0, 0.3, 0.0, 0.0],
                 ([-28, -20, -20], [28, 20, 20]))  # fmt: skip


def grid() -> Task:
    """A cube through a wall with a 3 x 3 grid of square windows 0.45 wider than the cube.

    The passage (0.225 on each side) is narrower than the clearance margin at this step (0.25
    a side): only a smaller margin or the exact check finds the free path.
    """
    cube, window, pitch, half = 1.0, 1.45, 2.5, 4.0
    edges = [-half, *(c + s * window / 2 for c in (-pitch, 0.0, pitch) for s in (-1, 1)), half]
    bars = []  # solid strips between the windows; horizontal and vertical strips cross
    for k in range(0, len(edges) - 1, 2):
        z0, z1 = edges[k], edges[k + 1]
        bars.append(((1.0, 2 * half, z1 - z0), (0.0, 0.0, (z0 + z1) / 2)))
        bars.append(((1.0, z1 - z0, 2 * half), (0.0, (z0 + z1) / 2, 0.0)))
    return _task("grid", box_mesh((cube, cube, cube)), boxes_mesh(bars), [-4.0, 0.0, 0.0, 0.4, 0.3, 0.2],
                 [4.0, 0.0, 0.0, -0.3, 0.2, 0.5], ([-6, -half, -half], [6, half, half]))  # fmt: skip


PROBLEMS = {"slot": slot, "cage": cage, "corner": corner, "bar_gap": bar_gap, "grid": grid}


def write(name: str, root: Path) -> Path:
    """Write problem ``name`` as an MSL folder ``root/name``; returns the folder."""
    return msl_format.write_folder(PROBLEMS[name](), Path(root) / name, step=STEP)
