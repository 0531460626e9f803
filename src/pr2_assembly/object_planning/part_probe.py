"""Fast FCL queries of one moving part against the rest of a task (obstacles and other parts).

The world of a step is fixed while its part moves, so it goes into one FCL broad-phase manager;
the part is a few FCL objects whose transforms are set per query. A query stops at the first
contact. Padding grows (+, clearance margin) or shrinks (-, contact tolerance) the part's box
pieces, as in :mod:`pr2_assembly.model.collision`. This module holds the task's decomposed
pieces (:class:`Scene`) and one step's probes (:class:`StepProbes`, with the contact probe's
measured re-check rules); the probe itself and the queries along motions are in
:mod:`.piece_probe`. Poses are 4x4 world arrays (m).
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass, field

import fcl
import numpy as np

from pr2_assembly.model import Task
from pr2_assembly.model.collision import CollisionBody, CollisionWorld
from pr2_assembly.model.fastening import thread_pairs
from pr2_assembly.model.shapes import decompose
from pr2_assembly.model.solids import solid_boxes
from pr2_assembly.object_planning.piece_probe import PartProbe
from pr2_assembly.object_planning.scale import PR2, Lengths, lengths_for
from pr2_assembly.object_planning.triangle_probe import TriangleProbe

_SCENES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # free-flying task -> Scene


class Scene:
    """A task's obstacle and part pieces, decomposed once (the slow step) for many queries."""

    def __init__(self, task: Task):
        self.task = task
        self.obstacles = [(o.name, decompose(o.mesh), o.pose) for o in task.obstacles]
        self.pieces = {p.name: decompose(p.mesh) for p in task.parts}
        # Triangle pieces cannot grow by a margin: the grown probes use the shared solid as boxes
        # that contain it (solids.solid_boxes), the same solid the simulator collides.
        self.grown = {
            name: pieces if all(x.kind == "box" for x in pieces) else solid_boxes(task.part(name).mesh)
            for name, pieces in self.pieces.items()
        }
        self.radius = {p.name: float(np.max(np.linalg.norm(p.mesh.vertices, axis=1))) for p in task.parts}
        self.lengths = lengths_for(task)
        self._arms = None
        self._triangles: dict = {}  # (part, padding, world poses) -> TriangleProbe (free-flying)

    @classmethod
    def of(cls, task: Task) -> Scene:
        """The scene of ``task``: kept for a free-flying task (no arm state), so that repeated
        plans of one problem decompose it and fit its probes once; new for a task with a robot."""
        if task.robot is not None:
            return cls(task)
        scene = _SCENES.get(task)
        if scene is None:
            scene = _SCENES[task] = cls(task)
        return scene

    def triangle_probe(self, world: CollisionWorld, part: str, padding: float):
        """A :class:`TriangleProbe` of ``part`` grown by ``padding`` in ``world``, built once."""
        poses = tuple((n, world.body(n).pose.round(9).tobytes()) for n in world.names)
        key = (part, round(padding, 12), poses)
        # Read once into a local: another thread serving the same free-flying task may clear
        # the dict between a membership test and a lookup.
        probe = self._triangles.get(key)
        if probe is None:
            if len(self._triangles) > 64:
                self._triangles.clear()
            probe = self._triangles[key] = TriangleProbe(self.grown[part], padding, world)
        return probe

    def arms(self):
        """The arm planner's collision scene of the task (:class:`carry_check.ArmScene`), built once."""
        if self._arms is None:
            from pr2_assembly.object_planning.carry_check import (
                ArmScene,  # the arm model loads only when needed
            )

            self._arms = ArmScene(self.task)
        return self._arms

    def world(self, world_poses: dict, moving: str) -> CollisionWorld:
        """Obstacles plus every part ``moving`` may collide with, at ``world_poses`` (default: initial).

        An MSL multi-body folder names the body pairs that collide (``CollisionPairs``); the others
        pass through each other, as in MSL.
        """
        world = CollisionWorld()
        for name, pieces, pose in self.obstacles:
            world.add(name, pieces, pose)
        for part in self.task.parts:
            if part.name != moving and self.task.collides(moving, part.name):
                world.add(part.name, self.pieces[part.name], world_poses.get(part.name, part.initial))
        return world


@dataclass
class StepProbes:
    """One step's part against its world, padded four ways.

    ``margin`` by the clearance, ``exact`` not at all, ``contact`` shrunk by the contact
    tolerance, ``room`` grown by the room wanted around the ends of straight moves.
    ``radius`` is the largest distance (m) of a part point from the part frame origin;
    ``scene`` and ``poses`` are the task geometry and every part's current pose (4, 4).
    """

    world: CollisionWorld
    pieces: list
    radius: float
    margin: PartProbe | TriangleProbe
    exact: PartProbe
    contact: PartProbe
    room: PartProbe
    scene: Scene | None = None
    poses: dict = field(default_factory=dict)
    part: str = ""  # the step's part

    @classmethod
    def build(cls, scene: Scene, world_poses: dict, part: str, paddings: tuple[float, float, float]):
        """Probes for ``paddings = (clearance_m, tolerance_m, room_m)`` (m)."""
        world = scene.world(world_poses, part)
        manager = fcl.DynamicAABBTreeCollisionManager()
        manager.registerObjects([o for name in world.names for o in world.body(name).objects])
        manager.setup()
        pieces = scene.pieces[part]
        clearance, tolerance, room = paddings
        grown = scene.grown[part]
        margin, roomy = (PartProbe(grown, pad, manager) for pad in (clearance, room))
        if scene.task.robot is None:  # a free-flying body searches as MSL checks: triangles
            margin = scene.triangle_probe(world, part, clearance)
        exact = PartProbe(pieces, 0.0, manager)
        contact = PartProbe(pieces, -tolerance, manager, _measured(scene.task, world, part, pieces))
        return cls(
            world, pieces, scene.radius[part], margin, exact, contact, roomy, scene, dict(world_poses), part
        )

    def margin_covers(self) -> bool:
        """True when the margin probe covers the motion between two checks of a transfer.

        A point of the part moves at most ``check_step`` between two checks, so it stays within
        half of it from a checked pose: a margin of half the step on every piece covers it.
        Only box pieces are padded (:mod:`pr2_assembly.model.collision`).
        """
        boxes = all(piece.kind == "box" for piece in self.pieces)
        return boxes and self.margin.padding >= 0.5 * self.lengths.check_step - 1e-12

    @property
    def lengths(self) -> Lengths:
        """The task's planner lengths (:mod:`pr2_assembly.object_planning.scale`)."""
        return self.scene.lengths if self.scene is not None else PR2

    def line_out(self, pose, direction, min_m: float, step_m: float, extra_m: float, max_m: float):
        """Length (m) of a straight move of the part from ``pose`` along unit ``direction`` (3,).

        The line is sampled every ``step_m`` with the ``contact`` probe. It ends at the first
        pose, at least ``min_m`` out, with room on every side (``room`` probe free), so that a
        planner starts in the open (a block lifted from between parked blocks must clear their
        tops). Where there is never that much room, it ends ``extra_m`` beyond the first
        ``margin``-free pose. Returns ``(length, "")``, or ``(None, reason)`` when the line is
        blocked before either or nothing clears within ``max_m``.
        """
        first_clear = fallback = None
        for k in range(1, round(max_m / step_m) + 1):
            length = k * step_m
            moved = pose.copy()
            moved[:3, 3] += length * np.asarray(direction)
            if not self.contact.free(moved, along=direction):
                if fallback is not None:
                    return fallback, ""
                blockers = self.blockers(moved, self.contact.padding)
                return None, f"along {_vec(direction)} blocked by {blockers} at {self._length(length, 3)}"
            if not self.margin.free(moved):
                continue
            first_clear = length if first_clear is None else first_clear
            if length >= min_m - 1e-9 and self.room.free(moved):
                return length, ""
            if fallback is None and length >= max(min_m, first_clear + extra_m) - 1e-9:
                fallback = length
        if fallback is not None:
            return fallback, ""
        return None, f"along {_vec(direction)}: no pose within {self._length(max_m, 2)} clears by the margin"

    def _length(self, value: float, digits: int) -> str:
        """A length in the task's unit (none for an MSL folder)."""
        unit = self.scene.task.unit if self.scene is not None else "m"
        return f"{value:.{digits}f}" + (f" {unit}" if unit else "")

    def blockers(self, pose: np.ndarray, padding: float) -> str:
        """Comma-separated names of the bodies the part at ``pose`` touches with ``padding``."""
        hits = self.world.colliding_with(CollisionBody(self.pieces, pose, padding))
        return ", ".join(hits) or "nothing"


def _measured(task: Task, world: CollisionWorld, part: str, pieces):
    """``(world, allowed)`` for the contact probe, or None when shrunk boxes already decide.

    Triangle pieces cannot shrink, and a pair listed under ``overlaps`` may overlap deeper than
    the tolerance (a dowel drawn through an undrilled board): both need the measured depth,
    accepted up to the task's ``contact_tolerance_m``, or for a listed pair its overlap depth plus
    the tolerance (a listed depth is a measurement too: the task planner's sweeps allow the same,
    :meth:`AssemblyModel._surface_check`; a door's clip drawn 6.1 mm into its hinge rod measured
    up to 6.1 mm at its release, short of its goal, without it). A partner
    screwed to the part by a thread makes no contacts inside the thread while the two are
    coaxial (the screw rule of :class:`pr2_assembly.model.connections.ThreadPair`, as in the task
    planner and the simulator): a thread inserted straight stands for one turned in.
    """
    partners = {n for pair in task.contacts.overlap_pairs() if part in pair for n in pair} - {part}
    screws = {n: pair for n, pair in thread_pairs(task)[part].items() if n in world.names}
    bodies = [world.body(name).pieces for name in world.names] + [pieces]
    if all(p.kind == "box" for group in bodies for p in group) and not partners and not screws:
        return None
    return world, _allowance(task, part), _thread_rule(part, world, screws)


def _allowance(task: Task, part: str):
    """``allowed(name) -> depth (m)`` that ``part`` may penetrate body ``name`` by anywhere
    (:meth:`~pr2_assembly.model.connections.Contacts.allowance`, the loader's rule)."""
    return lambda name: task.contacts.allowance(part, name)


def _thread_rule(part: str, world: CollisionWorld, screws: dict):
    """``threads(pose) -> {partner: drop(points)}`` for ``part`` at ``pose`` (4, 4) against its
    screwed partners (``screws``: name -> ThreadPair) where ``world`` holds them."""

    def threads(pose: np.ndarray) -> dict:
        rules = {}
        for name, pair in screws.items():
            other = world.body(name).pose
            rules[name] = pair.leave_out(pose, other) if pair.first == part else pair.leave_out(other, pose)
        return rules

    return threads


def _vec(direction) -> str:
    return "[" + ", ".join(f"{v:+.2f}" for v in direction) + "]"
