"""Assembly by disassembly: the blocking graph of straight removals (the search over it is
:mod:`.removal_order`).

From the goal assembly, a part may leave when a straight translation along one of its candidate
directions (+-x, +-y, +-z, its principal axes and its thread axes) is collision-free until its
AABB clears the assembly's AABB, and every part left in place stays supported
(:mod:`pr2_assembly.task_planning.sweeps`, :mod:`pr2_assembly.task_planning.support`).
Straight sweeps only depend on which parts are still present, so each (part, direction) is swept
once against the whole goal assembly and remembered as the set of parts it hits (the blocking
graph); a removal is then free when none of those parts is present. Reversing the removals
gives the build order; each insertion runs opposite to its removal. A part screwed to a partner
by a thread (``connections: screw`` with an axis) leaves it only along that axis: every other
direction counts the partner as a blocker, whatever the sweep measured; along the axis it turns
out of the thread, which the sweep judges with the thread's contacts left out
(:mod:`.thread_sweep`). A part threaded on two axis lines (a seat with legs and bolts) never
turns, so each thread partner blocks it along every direction
(:func:`pr2_assembly.model.fastening.unturnable_partners`).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from pr2_assembly.model.collision import CollisionBody, CollisionWorld
from pr2_assembly.model.fastening import fastened_partners, screw_axes, thread_pairs, unturnable_partners
from pr2_assembly.model.solids import solid_centre_of_mass, solid_pieces
from pr2_assembly.task_planning.boxes import Boxes, body_boxes
from pr2_assembly.task_planning.inside_depth import InsideDepth
from pr2_assembly.task_planning.overlap_clear import cleared_before
from pr2_assembly.task_planning.removal_order import check_deadline
from pr2_assembly.task_planning.rocking import rock_reason
from pr2_assembly.task_planning.standing import topple_reason
from pr2_assembly.task_planning.support import support_info, unsupported_reason
from pr2_assembly.task_planning.sweeps import sweep_hits
from pr2_assembly.task_planning.thread_sweep import ThreadSweep

# Preference among free directions: up, towards the robot, sideways, away, down.
WORLD_DIRECTIONS = np.array([[0, 0, 1], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [1, 0, 0], [0, 0, -1]], float)
CLEAR_MARGIN_M = 0.01
MAX_SWEEP_M = 0.6
AXIS_ALIGN = 0.999  # |cos| of a direction along a thread axis (2.6 deg)
# How a removal refused by a standing rule begins (order_diagnosis names these refusals).
TOPPLED_WHY = "the parts left without it do not stand"
ROCKED_WHY = "putting it on last rocks the parts over"


def candidate_directions(mesh, goal: np.ndarray, extra=()) -> np.ndarray:
    """(k, 3) unit removal directions: world axes, then the mesh's principal axes at ``goal``,
    then the ``extra`` axes (both ways), each once."""
    dirs = list(WORLD_DIRECTIONS)
    for axis in [*(np.asarray(mesh.principal_inertia_vectors) @ goal[:3, :3].T), *extra]:
        for vec in (axis, -axis):
            vec = vec / np.linalg.norm(vec)
            if max(abs(float(vec @ d)) for d in dirs) < 0.999:
                dirs.append(vec)
    return np.array(dirs)


def clear_distance(lo, hi, bounds, direction) -> float:
    """Travel (m) along ``direction`` until the AABB ``lo, hi`` leaves ``bounds`` (+ margin, capped)."""
    travel = np.inf
    for axis in range(3):
        step = direction[axis]
        if step > 1e-9:
            travel = min(travel, (bounds[1][axis] - lo[axis]) / step)
        elif step < -1e-9:
            travel = min(travel, (bounds[0][axis] - hi[axis]) / step)
    return float(np.clip(travel + CLEAR_MARGIN_M, 0.0, MAX_SWEEP_M))


def _pieces(mesh, shapes: dict) -> list:
    key = (np.asarray(mesh.vertices).tobytes(), np.asarray(mesh.faces).tobytes())
    if key not in shapes:
        shapes[key] = solid_pieces(mesh)  # support needs solids: an open panel carries as a board
    return shapes[key]


@dataclass(eq=False)
class AssemblyModel:
    """Geometry of a task: piece boxes (cached per pose), goal support and the blocking graph.

    directions[p] : (k, 3) candidate removal directions; block_parts[p][k] / block_obstacles[p][k]:
    parts / obstacles hit when ``p`` leaves its goal along direction ``k``.
    """

    task: object
    exact_boxes: bool = True
    pieces: dict = field(default_factory=dict)
    obstacles: Boxes | None = None
    obstacle_names: frozenset = frozenset()
    goal: dict = field(default_factory=dict)
    goal_all: Boxes | None = None
    bounds: tuple = ()
    support: dict = field(default_factory=dict)
    dependents: dict = field(default_factory=dict)
    directions: dict = field(default_factory=dict)
    block_parts: dict = field(default_factory=dict)
    block_obstacles: dict = field(default_factory=dict)
    fastened: dict = field(default_factory=dict)  # part -> parts it is fastened to once seated
    threads: dict = field(default_factory=dict)  # part -> {partner: world thread axis (3,)}
    screws: dict = field(default_factory=dict)  # part -> {partner: ThreadPair}
    unturnable: dict = field(default_factory=dict)  # part on two thread lines -> its thread partners
    standing: dict = field(default_factory=dict)  # parts present -> why a group topples ('')
    _cache: dict = field(default_factory=dict)
    _surfaces: dict | None = None  # body name -> (mesh, pose at the goal): the exact triangles
    _probes: dict = field(default_factory=dict)  # part -> its CollisionBody, moved per query
    _owner_worlds: dict = field(default_factory=dict)  # body -> a CollisionWorld of it at its goal
    _twins: set | None = None  # bodies whose mesh another body of the task has too
    _inside: dict = field(default_factory=dict)  # body -> InsideDepth (closed bodies)
    _inside_start: dict = field(default_factory=dict)  # (part, body, direction) -> depth at the goal

    def build(self, deadline: float = np.inf) -> AssemblyModel:
        """Decompose the meshes, sweep every part at its goal; returns ``self``."""
        task = self.task
        shapes: dict = {}  # identical meshes (40 shelves) are decomposed once
        self.pieces = {p.name: _pieces(p.mesh, shapes) for p in task.parts}
        self.obstacles = Boxes.concat(
            body_boxes(o.name, _pieces(o.mesh, shapes), o.pose) for o in task.obstacles
        )
        self.obstacle_names = frozenset(o.name for o in task.obstacles)
        self.goal = {p.name: self.boxes(p.name, p.goal) for p in task.parts}
        self.goal_all = Boxes.concat([*self.goal.values(), self.obstacles])
        self.bounds = Boxes.concat(self.goal.values()).bounds()
        self.threads = screw_axes(task)
        self.screws = thread_pairs(task)
        self.unturnable = unturnable_partners(task)
        for part in task.parts:
            check_deadline(deadline)
            self._sweep_goal(part)
        self.fastened = fastened_partners(task)
        self.dependents = {p.name: set() for p in task.parts}
        for name, info in self.support.items():
            for other in (info.neighbours | self.fastened[name]) & set(self.dependents):
                self.dependents[other].add(name)
        return self

    def boxes(self, name: str, pose: np.ndarray) -> Boxes:
        """Boxes of part ``name`` at ``pose`` (4x4), cached."""
        key = (name, np.round(pose, 9).tobytes())
        if key not in self._cache:
            self._cache[key] = body_boxes(name, self.pieces[name], pose)
        return self._cache[key]

    def com_xy(self, name: str, pose: np.ndarray) -> np.ndarray:
        """xy (2,) of part ``name``'s centre of mass at ``pose``: the solid's, as the simulator's."""
        part = self.task.part(name)
        return (pose[:3, :3] @ solid_centre_of_mass(part.mesh) + pose[:3, 3])[:2]

    def _sweep_goal(self, part) -> None:
        moving = self.goal[part.name]
        self.support[part.name] = support_info(moving, self.com_xy(part.name, part.goal), self.goal_all)
        dirs = candidate_directions(part.mesh, part.goal, list(self.threads[part.name].values()))
        hits = [self.removal_blockers(part, direction) for direction in dirs]
        self.directions[part.name] = dirs
        self.block_parts[part.name] = [frozenset(h - self.obstacle_names) for h in hits]
        self.block_obstacles[part.name] = [frozenset(h & self.obstacle_names) for h in hits]

    def removal_blockers(self, part, direction: np.ndarray, *, skip_decided: bool = True) -> set:
        """Bodies (parts and obstacles) that ``part`` hits leaving its goal along ``direction`` (3,).

        A thread blocks every off-axis way whatever the sweep measures, so with ``skip_decided``
        its partner is not swept along those ways at all (the costliest sweeps are a threaded leg
        against its hole, triangle by triangle); the set is the same either way.
        """
        threads = self.threads[part.name]
        forced = {other for other, axis in threads.items() if abs(float(axis @ direction)) < AXIS_ALIGN}
        forced |= self.unturnable.get(part.name, frozenset())  # on two thread lines: it never turns
        lo, hi = self.goal[part.name].bounds()
        contacts = self.task.contacts
        allowed = {n: contacts.allowed_depth(part.name, n) for n in set(self.goal_all.owner)}
        screws = self.thread_sweeps(part, direction)
        hits = sweep_hits(
            self.goal[part.name],
            direction,
            clear_distance(lo, hi, self.bounds, direction),
            self.goal_all,
            [part.name, *forced] if skip_decided else [part.name],
            exact_boxes=self.exact_boxes,
            allowed=allowed,
            surfaces=self._surface_check(part, direction, screws),
            threads=screws,
        )
        return hits | forced

    def thread_sweeps(self, part, direction: np.ndarray) -> dict:
        """``{partner: ThreadSweep}`` of ``part``'s threads whose axis ``direction`` (3,) runs along."""
        out = {}
        for other, pair in self.screws[part.name].items():
            if abs(float(self.threads[part.name][other] @ direction)) >= AXIS_ALIGN:
                goals = (self.task.part(pair.first).goal, self.task.part(pair.second).goal)
                moves_first = pair.first == part.name
                out[other] = ThreadSweep(pair, *goals, moves_first, np.asarray(direction, float))
        return out

    def _surface_check(self, part, direction, screws=None):
        """``check(owner, t)``: does ``part``'s mesh, moved ``t`` (m) along ``direction`` from its
        goal, penetrate body ``owner`` deeper than the task allows the pair (``Contacts.allowance``,
        the loader's rule), measured on the exact triangles as the task loader measures it (but a
        face the motion slides along against one square to it exactly:
        :func:`pr2_assembly.model.contact_depth.deepest_pair`), without the contacts in the thread
        of a ``screws`` partner (``{owner: ThreadSweep}``)? A listed pair deeper than the
        tolerance, within its allowance, is blocked only once it had cleared its crossing
        (:func:`.overlap_clear.cleared_before`). Steps are rounded to 1 mm and remembered."""
        screws = screws or {}
        if self._surfaces is None:
            bodies = [(p.name, p.mesh, p.goal) for p in self.task.parts]
            self._surfaces = {n: (m, pose) for n, m, pose in bodies}
            self._surfaces.update({o.name: (o.mesh, o.pose) for o in self.task.obstacles})
            self._twins = _twins(self._surfaces)
        probes, seen, worlds = self._probes, {}, self._owner_worlds
        contacts = self.task.contacts
        listed, tolerance = contacts.overlap_pairs(), contacts.tolerance_m

        def deeper(owner: str, t: float, allowance: float) -> bool:
            key = (owner, round(t, 3), allowance)
            if key not in seen:
                if part.name not in probes:  # one probe a part and one world a body, built on
                    shared = part.name not in self._twins  # BVHs built once a mesh (and warm
                    probes[part.name] = CollisionBody(part.mesh, part.goal, shared=shared)  # in make_task)
                probe = probes[part.name]
                if owner not in worlds:
                    worlds[owner] = CollisionWorld()
                    worlds[owner].add(owner, *self._surfaces[owner], shared=owner not in self._twins)
                pose = part.goal.copy()
                pose[:3, 3] += key[1] * np.asarray(direction, float)
                probe.set_pose(pose)
                leave_out = (
                    {owner: lambda pts, t=key[1]: screws[owner].inside(pts, t)} if owner in screws else None
                )
                depths = worlds[owner].contact_depths(
                    probe, only_beyond=allowance, leave_out=leave_out, along=direction
                )
                seen[key] = any(depth > allowance for depth in depths.values())
                if not seen[key]:  # a deep crossing of fine triangles: the vertices tell
                    seen[key] = self._inside_grows(
                        part, owner, direction, key[1], allowance, screws.get(owner)
                    )
            return seen[key]

        def check(owner: str, t: float) -> bool:
            t = round(t, 3)
            if deeper(owner, t, contacts.allowance(part.name, owner)):
                return True
            if frozenset((part.name, owner)) not in listed:
                return False
            clear = lambda s: not deeper(owner, s, tolerance)  # noqa: E731
            return deeper(owner, t, tolerance) and cleared_before(clear, t)

        return check

    def _inside_grows(self, part, owner: str, direction, t: float, allowance: float, screw=None) -> bool:
        """Do ``part``'s vertices, moved ``t`` along ``direction``, lie deeper inside the closed
        body ``owner`` than at the goal by more than ``allowance`` (:mod:`.inside_depth`), the
        vertices in the thread of a ``screw`` partner (its ThreadSweep) left out?"""
        mesh, pose = self._surfaces[owner]
        if not (mesh.is_watertight and part.mesh.is_watertight):
            return False
        if owner not in self._inside:
            self._inside[owner] = InsideDepth(mesh, pose)
        inside = self._inside[owner]
        vertices = np.asarray(part.mesh.vertices) @ part.goal[:3, :3].T + part.goal[:3, 3]
        start = (part.name, owner, tuple(np.round(direction, 6)))
        if start not in self._inside_start:
            drop = None if screw is None else (lambda pts: screw.inside(pts, 0.0))
            self._inside_start[start] = inside.depth(vertices, drop)
        drop = None if screw is None else (lambda pts: screw.inside(pts, t))
        moved = vertices + t * np.asarray(direction, float)
        return inside.depth(moved, drop) > self._inside_start[start] + allowance

    def free_direction(self, name: str, present) -> int | None:
        """Index of the first direction along which ``name`` leaves while ``present`` parts stay."""
        for k, (parts, obstacles) in enumerate(zip(self.block_parts[name], self.block_obstacles[name])):
            if not obstacles and not parts & present:
                return k
        return None

    def blockers(self, name: str, present) -> set:
        """Present parts (and obstacles) that block ``name`` along some direction."""
        out = set()
        for parts, obstacles in zip(self.block_parts[name], self.block_obstacles[name]):
            out |= (parts & present) | obstacles
        return out

    def unsupported(self, names, present) -> dict:
        """``{part: why}`` for the parts in ``names`` that ``present`` parts + obstacles do not carry."""
        bodies = set(present) | self.obstacle_names
        out = {}
        for name in sorted(names):
            if self.fastened[name] & bodies:
                continue  # screwed, doweled or glued to a part that is there
            why = unsupported_reason(self.support[name], bodies)
            if why:
                out[name] = why
        return out

    def removal(self, name: str, state: frozenset) -> tuple[int | None, str]:
        """(direction index, '') when ``name`` can leave ``state``, else (None, why not)."""
        rest = state - {name}
        k = self.free_direction(name, rest)
        if k is None:
            return None, f"blocked along every direction by {', '.join(sorted(self.blockers(name, rest)))}"
        dropped = self.unsupported(self.dependents[name] & rest, rest)
        if dropped:
            return None, "removing it drops " + ", ".join(f"{q} ({why})" for q, why in dropped.items())
        toppled = topple_reason(self, rest)  # every prefix of the build stands
        if toppled:
            return None, f"{TOPPLED_WHY}: {toppled}"
        rocked = rock_reason(self, rest, name)  # nor does putting it on knock them over
        if rocked:
            return None, f"{ROCKED_WHY}: {rocked}"
        return k, ""


def _twins(surfaces: dict) -> set:
    """Names of the bodies of ``surfaces`` (``{name: (mesh, pose)}``) whose mesh content another
    body has too: a probe and a world body of equal meshes must not share FCL geometries (a world
    tells its bodies apart by geometry), so these get their own."""
    keys = {name: (hash(mesh), len(mesh.vertices), len(mesh.faces)) for name, (mesh, _) in surfaces.items()}
    counts = Counter(keys.values())
    return {name for name, key in keys.items() if counts[key] > 1}
