"""Whether the PR2 reaches a step from a station: :class:`StepReach` and :func:`reaches`.

A *station* reaches a step when one grasp/arm choice of the arm planner (the object planner's
:func:`carriers`, in the arm planner's order) follows, with exact IK and no branch jump, both
straight ends of the part's path from it: the lift-off from the start along ``depart`` and
the insertion into the target along ``approach``. :class:`StepReach` does the work that does
not depend on the station once per step (the grasp/arm choices, the station-free part of the
reach filter) and remembers the IK tracks and arm checks it asks (:mod:`.placement` samples
the stations). Poses are 4x4 world arrays; units m, rad.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import replace

import numpy as np

from pr2_assembly.arm_planning import candidates as grasp_candidates
from pr2_assembly.arm_planning import proposed_grasps
from pr2_assembly.base_planning.wrist_bound import WristBound, shoulders_in_footprint
from pr2_assembly.model import RobotSetup, Task
from pr2_assembly.model.geometry import densify
from pr2_assembly.model.mesh_identity import mesh_key
from pr2_assembly.model.plan_types import Step
from pr2_assembly.object_planning import MIN_DEPART_M, MIN_INSERT_M, ArmScene, Carrier, carriers

ARM_LENGTH_M = 1.01
"""Bound on the shoulder-pan origin to tool point distance (0.1 + 0.4 + 0.321 + 0.18 m, arm stretched)."""

SCENE_CACHE = 4
"""Arm scenes an :class:`ArmScenes` keeps, one a scene (obstacles and parts): a base plan's
searches share one."""

WORLD_CACHE = 4
"""Base worlds an :class:`ArmScenes` keeps (a step's: with every part, and without the held one)."""

PROPOSAL_CACHE = 32
"""Grasp proposal sets kept (a base plan asks for each part's several times; equal legs share one)."""

_PROPOSALS: OrderedDict = OrderedDict()
_PROPOSALS_LOCK = threading.Lock()  # concurrent plans (the task planner node serves two calls)


def _proposed(part, pose: np.ndarray) -> tuple:
    """:func:`proposed_grasps` of ``part`` at ``pose`` (4, 4), remembered: they depend only on the
    mesh (:func:`mesh_key`) and the world's up in the part frame (computed as they compute it).

    Shared by every plan of the process, under a lock: a value is a tuple of frozen grasps that
    no one changes and that holds no task (no mesh, no BVH), so sharing it cannot mix two
    plans' answers; the lock keeps the dictionary whole. Built outside the lock (two plans may
    both build one, the same one: seeded) and the first stored is the one every caller gets."""
    up = np.asarray(pose, dtype=float)[:3, :3].T @ np.array([0.0, 0.0, 1.0])
    key = (mesh_key(part.mesh), up.tobytes())
    with _PROPOSALS_LOCK:
        found = _PROPOSALS.get(key)
        if found is not None:
            _PROPOSALS.move_to_end(key)
            return found
    built = proposed_grasps(part, pose)
    with _PROPOSALS_LOCK:
        found = _PROPOSALS.setdefault(key, built)
        _PROPOSALS.move_to_end(key)
        while len(_PROPOSALS) > PROPOSAL_CACHE:
            _PROPOSALS.popitem(last=False)
    return found


def _straight(pose: np.ndarray, direction, length: float, outward: bool) -> np.ndarray:
    """Poses (N, 4, 4) along a straight line at ``pose``: away along ``direction`` or into it."""
    other = pose.copy()
    other[:3, 3] += (1.0 if outward else -1.0) * length * np.asarray(direction, dtype=float)
    ends = [pose, other] if outward else [other, pose]
    return np.asarray(densify(ends, 0.01, 0.02))


def reaches(task: Task, robot: RobotSetup, step: Step) -> str:
    """Label of the first grasp/arm choice that follows both straight ends of ``step`` from
    ``robot``'s station, ``""`` when none does (the object planner's carriers at that station)."""
    station = replace(task, robot=robot)
    lift, insert = _ends(step)
    for carrier in carriers(station, step.part, [lift[0], lift[-1], insert[0], insert[-1]]):
        if carrier.verify(station, lift).success and carrier.verify(station, insert).success:
            return carrier.label
    return ""


def _ends(step: Step) -> tuple[np.ndarray, np.ndarray]:
    lift = _straight(step.start, step.depart, MIN_DEPART_M + 0.02, outward=True)
    insert = _straight(step.target, step.approach, MIN_INSERT_M + 0.03, outward=False)
    return lift, insert


class StepReach:
    """:func:`reaches` for one step at many stations, with the station-independent work done once.

    The grasp/arm choices (the arm planner's candidates, holdability included) do not depend on
    where the robot stands, only the reach filter and the IK do. ``proposals``: also the grasps
    proposed on the mesh (slow to build; tried when the listed grasps reach from nowhere).
    ``scenes``: where the arm scenes come from (:class:`ArmScenes`); by default the base
    plan's running in this thread (:func:`plan_scenes`), else one of its own.
    """

    def __init__(
        self,
        task: Task,
        step: Step,
        proposals: bool = False,
        poses: dict | None = None,
        kept: bool = False,
        memo: dict | None = None,
        scenes: ArmScenes | None = None,
    ):
        self.step, self.lift, self.insert = step, *_ends(step)
        self.poses = poses or {}
        self.memo = {} if memo is None else memo  # see _tracks: shared by one step's searches
        self.scenes = _plan_or_own(scenes)
        self.kept = kept  # the part stays in hand at the target (the pick half of pick, drive, place)
        part = task.part(step.part)
        self.fixed = np.array([self.lift[0], self.lift[-1], self.insert[0], self.insert[-1]])
        sets = [part.grasps] if part.grasps or part.squeezes else []  # squeezes: in candidates
        if (proposals or not part.grasps) and not part.squeezes:
            sets.append(_proposed(part, step.start))
        self.carriers = [
            Carrier(c.label, dict(c.grasps))
            for grasps in sets
            for c in grasp_candidates(task, part, grasps, self.fixed)[0]
        ]
        keys = [_carrier_key(c) for c in self.carriers]  # the reach filter: station-free part once
        self.bound = WristBound(self.carriers, self.fixed, self.memo, keys)
        self.radius = float(np.linalg.norm(part.mesh.vertices, axis=1).max())
        self._near: dict = {}  # station -> near(station): a step's passes ask the same candidates
        self._may: tuple | None = None  # (stations, may_pass(stations)) of the last list asked
        self._last_hit: int | None = None  # the pose where the arm last hit (_collision_free)
        self._stood: tuple | None = None  # (task, poses' bytes, parts at poses): stood_parts

    def may_pass(self, stations: list[RobotSetup]) -> np.ndarray:
        """(M,) bool: False where :meth:`match` surely finds no carrier, its reach filter
        failing at every margin (:meth:`WristBound.may_pass`), for all ``stations`` at once;
        remembered for the last list asked (a search's passes ask one list)."""
        if self._may is None or self._may[0] is not stations:
            self._may = (stations, self.bound.may_pass(stations))
        return self._may[1]

    def near(self, robot: RobotSetup) -> bool:
        """Cheap bound: both ends lie within an arm's length of a shoulder (else surely out of
        reach). Remembered per station: a search asks each candidate at every margin, twice."""
        key = station_key(robot)
        if key not in self._near:
            self._near[key] = self._near_ends(robot)
        return self._near[key]

    def _near_ends(self, robot: RobotSetup) -> bool:
        shoulders = robot.base_pose @ shoulders_in_footprint(robot.torso_height)
        for pose in (self.step.start, self.step.target):
            gaps = np.linalg.norm(shoulders[:3].T - pose[:3, 3], axis=1)
            if gaps.min() > ARM_LENGTH_M + self.radius:
                return False
        return True

    def label(self, task: Task, robot: RobotSetup, margin_m: float | None = None, arms: bool = False) -> str:
        """As :func:`reaches`; ``margin_m``: the reach filter must pass with this margin (m);
        ``arms``: the arm must also clear the scene (parts at ``poses``) along both lines, and
        approach the grasp and retreat from the release (the object planner's :class:`ArmScene`)."""
        found = self.match(task, robot, margin_m, arms)
        return found[0].label if found else ""

    def match(self, task: Task, robot: RobotSetup, margin_m=None, arms: bool = False, only: str = ""):
        """``(carrier, lift, insert)`` of the first choice that reaches (see :meth:`label`), or None.

        ``lift`` and ``insert`` are the IK tracks (``PathCheck``, ``q[side]`` (N, 7) rad) of the
        two straight lines; ``only``: the one carrier of that label (a part already in hand).
        """
        if not self.near(robot):
            return None
        station = replace(task, robot=robot)
        for index, carrier in enumerate(self.carriers):
            if only and carrier.label != only:
                continue
            if not self.bound.passes(station, index, margin_m):  # the carrier's reach filter
                continue
            lift, insert = self._tracks(station, carrier)
            if not (lift.success and insert.success):
                continue
            if not arms or self._arms_ok(task, robot, carrier, lift, insert, only):
                return carrier, lift, insert
        return None

    def _tracks(self, station: Task, carrier: Carrier) -> tuple:
        """The carrier's IK tracks of both lines from ``station``'s robot, remembered in
        :attr:`memo` (a step's station search asks each candidate again at every reach margin
        and grasp set, and a failing step tries them all: the same tracks, the same answer)."""
        key = ("ik", station_key(station.robot), _carrier_key(carrier))
        if key not in self.memo:
            self.memo[key] = self._both(station, carrier)
        return self.memo[key]

    def _both(self, station: Task, carrier: Carrier) -> tuple:
        """``(lift, insert)`` IK tracks; the second line asked only when the first is followed (a
        station reaches the step only if both are; a failed line stands for both). A part kept in
        hand asks its insertion first: the rise into a carry pose high above the table is the
        line that fails (the 16-board shelf's tops carried at 1.34 m: 9 s a pick search)."""
        lines = [self.insert, self.lift] if self.kept else [self.lift, self.insert]
        first = carrier.verify(station, lines[0])
        second = carrier.verify(station, lines[1]) if first.success else first
        return (second, first) if self.kept else (first, second)

    def _arms_ok(self, task: Task, robot: RobotSetup, carrier: Carrier, lift, insert, only: str) -> bool:
        """:meth:`_arms_clear`, remembered in :attr:`memo` as :meth:`_tracks` is."""
        key = ("arms", station_key(robot), _carrier_key(carrier), bool(only), self.kept)
        if key not in self.memo:
            self.memo[key] = self._arms_clear(task, robot, carrier, lift, insert, bool(only))
        return self.memo[key]

    def arm_scene(self, task: Task, robot: RobotSetup) -> ArmScene:
        """The arm planner's scene of ``task`` (parts at :attr:`poses`) with ``robot`` standing
        there: one of :attr:`scenes`, re-stood at each candidate station (the BVHs of every
        part and obstacle were built again for every candidate: N parts, N steps, N^2)."""
        return self.scenes.scene(task, replace(task, robot=robot, parts=self.stood_parts(task)))

    def stood_parts(self, task: Task) -> tuple:
        """``task``'s parts, each at :attr:`poses` (else where it starts), remembered while the
        task and the poses are as they were: built at every candidate, they were a copy of every
        part a candidate (1,601 candidates of 57 parts in the 32-board shelf's failing carries).
        The poses are compared by value (the dict is the caller's and may change)."""
        at = self.poses.get
        found = tuple(np.asarray(at(p.name, p.initial), dtype=float).tobytes() for p in task.parts)
        if self._stood is None or self._stood[0] is not task or self._stood[1] != found:
            parts = tuple(replace(p, initial=self.poses.get(p.name, p.initial)) for p in task.parts)
            self._stood = (task, found, parts)  # the task kept: its id stays its own
        return self._stood[2]

    def _arms_clear(self, task: Task, robot: RobotSetup, carrier: Carrier, lift, insert, held=False) -> bool:
        """The arm clear along both lines, with its approach and retreat; ``held``: the part is
        in hand already (pick, drive, place), so only the retreat from the release counts;
        :attr:`kept`: it stays in hand, so only the approach to the grasp counts."""
        scene = self.arm_scene(task, robot)
        poses = np.concatenate([self.lift, self.insert])
        track = {s: np.vstack([lift.q[s], insert.q[s]]) for s in carrier.grasps}
        if not held and not self.kept:
            return scene.check(self.step.part, poses, carrier.grasps, track).success
        if self.kept:  # no release at the carry pose: only the approach to the grasp counts
            first = {s: q[:1] for s, q in track.items()}
            return bool(
                self._collision_free(scene, poses, carrier, track)
                and scene.escapes(self.step.part, poses[:1], carrier.grasps, first).success
            )
        if not self._collision_free(scene, poses, carrier, track):
            return False
        last = {s: q[-1:] for s, q in track.items()}  # the escape at the target only
        return scene.escapes(self.step.part, poses[-1:], carrier.grasps, last).success

    def _collision_free(self, scene: ArmScene, poses: np.ndarray, carrier: Carrier, track: dict) -> bool:
        """``scene.collisions(...).success`` along the lines, the pose where the arm hit at the
        last station asked first: a hit anywhere fails the lines, and like stations hit alike
        (the 32-board shelf's failing carries: 1,601 arm checks, 17,332 poses, each check
        from the first pose to the hit)."""
        k = self._last_hit
        if k is not None and k < len(poses):
            one = {s: q[k : k + 1] for s, q in track.items()}
            if not scene.collisions(self.step.part, poses[k : k + 1], carrier.grasps, one).success:
                return False
        found = scene.collisions(self.step.part, poses, carrier.grasps, track)
        if not found.success:
            self._last_hit = found.fail_index
        return found.success


class ArmScenes:
    """The arm scenes of one base plan: ``scene(task, stood)`` is ``ArmScene(stood)``
    (``stood``: ``task`` with its robot and parts' poses changed), built once a scene of
    ``task`` and then re-stood (:meth:`ArmScene.stand`): a step's place search made a
    :class:`StepReach` for each place candidate, and each built the scene's BVHs of every part
    again (296 scenes of 29 parts for the 16-board shelf). Keyed by the obstacles (name, mesh,
    pose) and the parts (name, mesh): a task with other grasps or another robot
    (:func:`dataclasses.replace`) shares its scene; the task is kept so its meshes' ids stay
    theirs. The last :data:`SCENE_CACHE` scenes are kept.

    One plan's, not the process's (:func:`plan_scenes`): a scene is stood at a station and then
    asked, so two plans at once (the task planner node serves two calls, each in its thread, on
    one loaded task) sharing it would ask each other's stations; and the scenes, with their
    tasks' BVHs, go with the plan. Not thread-safe: one plan runs in one thread."""

    def __init__(self):
        self._scenes: OrderedDict = OrderedDict()  # key -> (task, ArmScene)
        self._worlds: OrderedDict = OrderedDict()  # key -> (task, base world): see world

    def __len__(self) -> int:
        return len(self._scenes)

    def clear(self) -> None:
        """Drop every scene and base world: the next ask builds its own anew (a caller that
        clears wants fresh answers; a kept world would answer for bodies built before)."""
        self._scenes.clear()
        self._worlds.clear()

    def scene(self, task: Task, stood: Task) -> ArmScene:
        key = (
            tuple((o.name, id(o.mesh), np.asarray(o.pose, dtype=float).tobytes()) for o in task.obstacles),
            tuple((p.name, id(p.mesh)) for p in task.parts),
        )
        if key in self._scenes:
            self._scenes[key][1].stand(stood)
        else:
            self._scenes[key] = (task, ArmScene(stood))
            while len(self._scenes) > SCENE_CACHE:
                self._scenes.popitem(last=False)
        self._scenes.move_to_end(key)
        return self._scenes[key][1]

    def world(self, task: Task, poses: dict, without, build):
        """``build(task, poses, without)`` (a base world: :func:`placement.base_world`), built
        once for the task, the parts' poses (by value: the dict is the caller's) and the part
        left out; the last :data:`WORLD_CACHE` kept (a step's searches ask the same ones)."""
        at = poses.get
        key = (
            id(task),
            without,
            tuple(np.asarray(at(p.name, p.initial), dtype=float).tobytes() for p in task.parts),
        )
        if key not in self._worlds:
            self._worlds[key] = (task, build(task, poses, without))  # the task kept: its id stays
            while len(self._worlds) > WORLD_CACHE:
                self._worlds.popitem(last=False)
        self._worlds.move_to_end(key)
        return self._worlds[key][1]


_PLAN_SCENES: ContextVar[ArmScenes | None] = ContextVar("plan_scenes", default=None)
"""The running base plan's scenes: a thread starts with none (each its own context)."""


@contextmanager
def plan_scenes() -> Iterator[ArmScenes]:
    """Scenes shared by every :class:`StepReach` made inside (in this thread) and dropped at
    the end: a base plan's entry (:func:`pr2_assembly.base_planning.plan`) opens one. A
    context variable rather than an argument: the place searches make their reaches four
    calls down in :mod:`.carry`."""
    token = _PLAN_SCENES.set(ArmScenes())
    try:
        yield _PLAN_SCENES.get()
    finally:
        _PLAN_SCENES.reset(token)


def plan_worlds() -> ArmScenes | None:
    """The running base plan's :class:`ArmScenes` (its base worlds too), None outside a plan."""
    return _PLAN_SCENES.get()


def _plan_or_own(scenes: ArmScenes | None) -> ArmScenes:
    if scenes is not None:
        return scenes
    running = _PLAN_SCENES.get()
    return ArmScenes() if running is None else running


def station_key(robot: RobotSetup) -> tuple:
    """A station as a memo key: its base pose's bytes and torso height (the exact station asked
    again, as the searches ask them: their stations come from one grid)."""
    return (np.asarray(robot.base_pose, dtype=float).tobytes(), float(robot.torso_height))


def _carrier_key(carrier: Carrier) -> tuple:
    return tuple(
        (side, g.name, np.asarray(g.tool_in_part, dtype=float).tobytes(), float(g.width))
        for side, g in sorted(carrier.grasps.items())
    )
