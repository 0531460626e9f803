"""Does a held part really press into its mating part? Judged on the exact triangles.

The simulator collides a part as its solid pieces (boxes and cylinders fitted to CoACD convex
pieces, :mod:`sim_parts`), the planners as its exact triangles. Where two parts mate, the two
disagree: a fitted piece sticks out of a round or threaded surface, and CoACD fills the roots of
a thread (its concavity bound is ~1 cm on a 3 to 21 cm part). On FurnitureBench's square table
the pieces of a leg's thread and of the top's threaded hole overlap by up to 8.8 mm at the goal,
where the exact surfaces meet within 0.4 mm. The object planner, which checks the exact
surfaces, inserts the leg; the simulator's pieces stop it 24 mm short, the arm keeps driving
the part along its plan, and the push (96 N) overcomes the pads' friction (2 mu F = 100 N): the
leg slips from the gripper.

Rule: while a part is held, a contact between a fitted piece of it and a part it touches at its
goal counts only where the exact triangles of the two penetrate deeper than the pair's allowed
depth (the task's contact tolerance, or its listed overlap plus the tolerance), as the task
planner's removal sweeps and the loader measure it, and then pushes only as deep as the exact
surfaces are beyond it (:meth:`HeldSurfaces.excess`): a piece that overlaps by 9 mm where the
surfaces cross by 1.2 mm pushes as a 0.2 mm contact, not a 9 mm one. The held carry is then judged as it
was planned; once let go, the part collides as its pieces again (a seated part is fastened
first). Exact boxes collide exactly already and are left alone (the kit's parts), and a held part
against a part it does not mate with keeps its piece contacts.

The same disagreement meets a gripper: CoACD's convex pieces of a thin curved shell (FurnitureBench's
lamp hood, a 4 mm cone) become boxes and slabs whose corners stand millimetres outside the
shell, and an open finger sliding down past the shell's outside, as the arm planner planned it
against the exact triangles, landed on one of them and tipped the hood 20 deg before the hand
closed (:meth:`HeldSurfaces.link_meets`, used by :func:`sim_contacts.link_play`).

Queries are remembered per pair and relative pose, rounded to :data:`POSITION_STEP_M` and
:data:`ANGLE_STEP_RAD` (a tracking arm moves a part by ~1 mm per 10 steps, so an insertion costs
tens of queries of 30 to 150 ms on 11,000- and 24,000-triangle parts). Units: m, rad.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

from pr2_assembly.model.collision import CollisionBody, CollisionWorld
from pr2_assembly.model.geometry import invert
from pr2_assembly.model.shapes import Piece

POSITION_STEP_M = 1e-3
ANGLE_STEP_RAD = 2e-3
MAX_REMEMBERED = 4096  # per simulator: queries kept before the memory is cleared


class HeldSurfaces:
    """Exact-surface penetration of mating part pairs, for contacts of a held part.

    Parameters
    ----------
    task : Task
        Its parts' meshes, goals, mating pairs (``mates``) and contact rules.
    mates : iterable of frozenset
        Pairs of part names that touch (or overlap as listed) at their goals.
    """

    def __init__(self, task, mates):
        self._parts = {p.name: p for p in task.parts}
        self._contacts = task.contacts
        self.mates = frozenset(mates)
        self._worlds: dict[str, CollisionWorld] = {}  # a part at the identity, alone
        self._probes: dict[str, CollisionBody] = {}
        self._seen: dict[tuple, bool] = {}

    def allowed(self, held: str, other: str) -> float:
        """Exact depth (m) accepted between ``held`` and ``other``: the loader's and the
        planners' :meth:`~pr2_assembly.model.connections.Contacts.allowance`."""
        return self._contacts.allowance(held, other)

    def presses(self, held: str, held_pose: np.ndarray, other: str, other_pose: np.ndarray) -> bool:
        """True if ``held`` at ``held_pose`` (4, 4) penetrates ``other`` at ``other_pose`` deeper
        than :meth:`allowed`, on the exact triangles; always True for a pair that does not mate."""
        return self.excess(held, held_pose, other, other_pose) > 0.0

    def excess(self, held: str, held_pose: np.ndarray, other: str, other_pose: np.ndarray) -> float:
        """How far (m) the exact triangles of ``held`` penetrate ``other`` beyond :meth:`allowed`
        (0 within it; a lower bound, the first deep pair found); inf for a pair that does not mate."""
        if frozenset((held, other)) not in self.mates:
            return math.inf
        cell = _cell(invert(other_pose) @ held_pose)
        key = (held, other, cell)
        if key not in self._seen:
            if len(self._seen) >= MAX_REMEMBERED:
                self._seen.clear()
            self._seen[key] = self._measure(held, other, _cell_pose(cell))
        return self._seen[key]

    def _measure(self, held: str, other: str, relative: np.ndarray) -> float:
        if held not in self._probes:
            self._probes[held] = CollisionBody(self._parts[held].mesh, np.eye(4))
        probe = self._probes[held]
        probe.set_pose(relative)
        allowance = self.allowed(held, other)
        depths = self._world(other).contact_depths(probe, only_beyond=allowance)  # stops once deeper
        return max([0.0, *(depth - allowance for depth in depths.values())])

    def link_meets(self, part: str, part_pose: np.ndarray, primitive, link_pose: np.ndarray) -> bool:
        """True if a robot link's collision primitive (``robot_model.CollisionPrimitive``: box,
        cylinder or sphere) at ``link_pose`` (4, 4, the primitive's own frame in the world)
        touches the exact triangles of ``part`` at ``part_pose``."""
        cell = _cell(invert(part_pose) @ link_pose)
        key = ("link", part, primitive.kind, tuple(primitive.size), cell)
        if key not in self._seen:
            if len(self._seen) >= MAX_REMEMBERED:
                self._seen.clear()
            probe = CollisionBody([_link_piece(primitive)], _cell_pose(cell))
            self._seen[key] = self._world(part).collides(probe)
        return self._seen[key]

    def _world(self, part: str) -> CollisionWorld:
        """A world holding ``part``'s exact mesh alone, at the identity (built once)."""
        if part not in self._worlds:
            self._worlds[part] = CollisionWorld()
            self._worlds[part].add(part, self._parts[part].mesh, np.eye(4))
        return self._worlds[part]


def _link_piece(primitive) -> Piece:
    """A link primitive as a :class:`Piece` at its own frame (a sphere as the cube holding it:
    kept contacts err on the side of the pieces)."""
    if primitive.kind == "cylinder":
        radius, length = primitive.size
        return Piece("cylinder", np.eye(4), np.array([2.0 * radius, 2.0 * radius, length], float))
    if primitive.kind == "sphere":
        return Piece("box", np.eye(4), np.full(3, 2.0 * primitive.size[0]))
    return Piece("box", np.eye(4), np.asarray(primitive.size, float))


def _cell(pose: np.ndarray) -> tuple:
    """Integer grid cell (6 ints) of a pose (4, 4): position in :data:`POSITION_STEP_M`, rotation
    vector in :data:`ANGLE_STEP_RAD`. The cell's centre is measured, so the answer depends on the
    cell alone, not on which pose in it came first."""
    position = np.round(pose[:3, 3] / POSITION_STEP_M).astype(int)
    angles = np.round(Rotation.from_matrix(pose[:3, :3]).as_rotvec() / ANGLE_STEP_RAD).astype(int)
    return (*position.tolist(), *angles.tolist())


def _cell_pose(cell: tuple) -> np.ndarray:
    """The pose (4, 4) at the centre of a :func:`_cell`."""
    pose = np.eye(4)
    pose[:3, :3] = Rotation.from_rotvec(np.asarray(cell[3:], float) * ANGLE_STEP_RAD).as_matrix()
    pose[:3, 3] = np.asarray(cell[:3], float) * POSITION_STEP_M
    return pose
