"""Pick, drive, place: a step no single station reaches, the part held while the base drives.

The step is split at a *carry pose*: the part straight above its start (its orientation kept),
its lowest point :data:`CARRY_LIFT_M` above its start and above everything standing near the
place (and clear of its neighbours at the pick).
The *pick half* (start -> carry pose, ending with the part in hand) is served by a pick station
whose arm reaches the lift-off and the rise into the carry pose; the arm then holds still, so the
part rides in ``base_footprint`` (``part_in_base``) while the base drives. The *place half* (the
carry pose as seen from the place station -> target) is served by a place station, at the same
torso height, chosen so that the held part hovers over or next to the target and that carrier
reaches the lift out of the carry pose and the insertion. The drive between them is an SE(2) path
of the robot body with that arm and the part (FCL, :class:`RobotBody`), timed within the base
limits and slowed until the grasp-load model says the gripper holds the part's accelerations.
Poses are 4x4 world arrays; planar poses ``(x, y, yaw)``; units m, rad, s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import trimesh

from pr2_assembly.arm_planning import MAX_CARRY_UTILISATION, carry_utilisation, held_squeeze
from pr2_assembly.base_planning import base_motion, placement
from pr2_assembly.base_planning.carry_height import carry_pose, lower_carry_poses, swept_carry_pose
from pr2_assembly.base_planning.held_drives import (
    PICK_DRIVE_FAILURES,
    STEP_DRIVE_FAILURES,
    DriveBudget,
    RememberedDrive,
)
from pr2_assembly.base_planning.place_stations import Remembered, place_candidates
from pr2_assembly.base_planning.robot_body import RobotBody
from pr2_assembly.base_planning.step_reach import _carrier_key, station_key
from pr2_assembly.model import RobotSetup, Task
from pr2_assembly.model.geometry import invert
from pr2_assembly.model.mesh_identity import mesh_key
from pr2_assembly.model.plan_types import Step
from pr2_assembly.robot.base import BASE_LIMITS, planar_pose, torso_in_footprint
from pr2_assembly.robot.kinematics import ArmKinematics

PLACE_TRIES = 40
"""Collision-free place stations tried (cheapest first) per pick station."""
FIRST_ROUND = PICK_DRIVE_FAILURES
"""Failed held drives of a carry pose's first round (see :func:`choose_handoff`), counted across
its pick stations: the first three failures, at one pick station or several. A carry pose whose
first drives all fail is less likely to work than the next carry pose: the 32-part table's
second leg spent 24 drives of 5 s at the two lower carries before the carry over the legs found
one at its first drive."""
PICK_LATERALS_M = (0.0, -0.1, 0.1, -0.2, 0.2, -0.3, 0.3, -0.4, 0.4)
"""Sideways shifts (m) of a square pick station: a part near a side table's edge of parts may be
reachable only from where its neighbours do not block the arm (as from the paper's start)."""
PICK_PASSES = ((True, True, None), (False, False, placement.STATION_MARGIN_M), (False, False, None))
"""(grasps proposed on the mesh too, arm clear along the lines, reach margin) of the pick searches
in turn: first a station whose arm track clears its neighbours (the arm planner then picks in
that grasp), else one the IK reaches (the arm planner finds its own way, or another grasp)."""
SLOWER_DRIVES = (1.0, 0.5, 0.25)
"""Acceleration scalings tried in turn for a drive that would overload the grasp."""
LOAD_SAMPLE_S = 0.01
UP = np.array([0.0, 0.0, 1.0])
PLACE_DEPARTS = (UP, -UP)
"""Directions the place half leaves the carry pose in, in turn: up, clear of what the part hovers
over, else back down its rise (the arm followed that line at the pick, and the part sits at the
same place in the base: a carry at the top of the arm's reach has no room above it; the 16-part
table's legs, held 0.6 m out, failed the lift at every place station)."""


@dataclass(frozen=True, eq=False)
class HeldPart:
    """A part in hand while the base drives: carrier (label, side -> Grasp), arms, pose in the base.

    ``arms``: side -> (7,) rad of the holding arm(s); ``part_in_base`` (4, 4) in base_footprint.
    """

    part: str
    label: str
    grasps: dict
    arms: dict
    part_in_base: np.ndarray
    mesh: trimesh.Trimesh
    load: float = 0.0  # largest grasp load ratio along the timed drive (one-arm hold)

    def body(self, torso_height: float, padding_m: float = 0.0) -> RobotBody:
        """The robot body holding the part (the other arm at HOME)."""
        arms = {s: (q, self.grasps[s].width) for s, q in self.arms.items()}
        return RobotBody(torso_height, padding_m, arms, (self.mesh, self.part_in_base))


@dataclass(frozen=True, eq=False)
class Handoff:
    """A split step: ``pick`` at ``pick_station``, ``place`` at ``place_station``, ``held`` between."""

    pick: Step
    place: Step
    pick_station: RobotSetup
    place_station: RobotSetup
    held: HeldPart


def halves(step: Step, carry_at_pick: np.ndarray, carry_at_place: np.ndarray, depart=UP) -> tuple[Step, Step]:
    """The pick half (rising into the carry pose) and the place half (leaving it along
    ``depart``, (3,): up, or down: :data:`PLACE_DEPARTS`)."""
    note = "pick, drive, place"
    pick = Step(step.part, step.stage, step.start, carry_at_pick, step.depart, UP, f"{note}: pick")
    place = Step(step.part, step.stage, carry_at_place, step.target, depart, step.approach, f"{note}: place")
    return pick, place


def restrict_grasps(task: Task, part: str, grasps: dict) -> Task:
    """``task`` with ``part``'s grasps replaced by ``grasps`` (side -> Grasp, each bound to its
    side), or, when they are one of its two-handed squeezes, with that squeeze alone."""
    bound = {s: replace(g, arm=s) for s, g in grasps.items()}
    pairs = ((bound["right"].name, bound["left"].name),) if len(bound) == 2 else ()
    held = held_squeeze(task.part(part), grasps)
    kept = {"grasps": (), "grasp_pairs": (), "squeezes": (held,)} if held else {}
    kept = kept or {"grasps": tuple(bound.values()), "grasp_pairs": pairs, "squeezes": ()}
    parts = tuple(replace(p, **kept) if p.name == part else p for p in task.parts)
    return replace(task, parts=parts)


def drive_load(part, held: HeldPart, torso_height: float, trajectory) -> float:
    """Largest grasp load ratio of a one-arm hold along a timed drive (0 for two arms: shared)."""
    if len(held.arms) != 1 or trajectory.times.size < 3:
        return 0.0
    ((side, q),) = held.arms.items()
    times = np.arange(0.0, trajectory.duration_s + 1e-9, LOAD_SAMPLE_S)
    if times.size < 3:
        return 0.0
    track = np.column_stack(
        [np.interp(times, trajectory.times, trajectory.positions[:, j]) for j in range(3)]
    )
    tool = torso_in_footprint(torso_height) @ ArmKinematics(side).fk(q)
    tools = np.stack([planar_pose(*p) @ tool for p in track])
    return carry_utilisation(part, held.grasps[side], times, tools)


def timed_holding(part, held: HeldPart, torso_height: float, path, limits=BASE_LIMITS):
    """The drive along ``path`` (M, 3) timed so that the grasp holds: (trajectory, load) or None."""
    load = math.inf
    for factor in SLOWER_DRIVES:
        trajectory = base_motion.time_parameterize(path, limits.scaled(1.0, factor), LOAD_SAMPLE_S)
        load = drive_load(part, held, torso_height, trajectory)
        if load <= MAX_CARRY_UTILISATION:
            return trajectory, load
    return None


def held_part(task: Task, part: str, carrier, station: RobotSetup, carry: np.ndarray, insert) -> HeldPart:
    """``part`` at ``carry`` in ``carrier``'s hand(s) at ``station`` (arms at the rise's last IK)."""
    arms = {s: np.asarray(insert.q[s][-1], dtype=float) for s in carrier.grasps}
    in_base = invert(station.base_pose) @ carry
    return HeldPart(part, carrier.label, dict(carrier.grasps), arms, in_base, task.part(part).mesh)


def choose_handoff(
    task: Task, step: Step, current: RobotSetup, poses: dict, drive, unreached: set | None = None
) -> tuple | str:
    """``(Handoff, trajectory)`` of the held drive for ``step``, or the reason there is none.

    ``poses``: where every part is before the step (name -> (4, 4)); ``drive(held, start, goal)``
    plans the drive holding the part between two stations: ``(trajectory, load)`` or None.
    The part is carried at :func:`carry_pose`, else at :func:`lower_carry_poses`, else at
    :func:`swept_carry_pose`; the reason is that of every carry pose tried. Each carry pose is
    searched first until :data:`PICK_DRIVE_FAILURES` held drives fail (:data:`FIRST_ROUND`), and
    only when every one has been so is each searched again to :data:`STEP_DRIVE_FAILURES`, in
    the same order, the drives that failed answered from memory.

    ``unreached``: the plan's (part kind, carry rule) pairs whose pick search kept no station
    (none reached the pick, or no place station reached the target from any that did; added
    to here); a rule in it is tried after the others (:func:`_ordered`).
    """
    drive = RememberedDrive(drive)
    kind = part_kind(task, step)
    searches = []
    for rule, carry in _ordered(_carries(task, poses, step), kind, unreached):
        search = _CarrySearch(task, step, current, poses, carry)
        found = search.run(drive, FIRST_ROUND)
        if not isinstance(found, str):
            return found
        if search.no_pick and unreached is not None:
            unreached.add((kind, rule))
        searches.append((rule, search, found if search.complete else None))
    reasons = []
    for rule, search, reason in searches:
        if reason is None:  # cut short by the first round: searched in full, as it would be alone
            reason = search.run(drive, STEP_DRIVE_FAILURES)
            if not isinstance(reason, str):
                return reason
        reasons.append((rule, reason))
    return reasons[0][1] + "".join(f"; carried {rule}: {reason}" for rule, reason in reasons[1:])


def _carries(task: Task, poses: dict, step: Step):
    """``(rule, carry pose)`` to try in turn (each only when the ones before found no handoff).
    The lower and swept poses are measured against the first (:func:`carry_pose`), found once."""
    over = carry_pose(task, poses, step)
    yield "over", over
    for k, pose in enumerate(lower_carry_poses(task, poses, step, over)):
        yield f"lower{k}", pose
    swept = swept_carry_pose(task, poses, step, over)
    if swept is not None:
        yield "swept", swept


def _ordered(carries, kind: tuple, unreached: set | None):
    """``carries`` with the rules whose pick search found no station for a part of the same
    ``kind`` earlier in the plan moved last, the order kept otherwise (the 32-board shelf's
    boards, tops and sides: 41 of 52 pick searches at the first carry pose found no station,
    each 4 to 10 CPU seconds, before a lower carry pose found one). Lazily: a rule moved last
    is held back, and a carry pose is computed only when the ones before it found no handoff
    (the swept one, over the whole row between the pick and the place, was 0.27 CPU s a step
    of the 16-board shelf, computed for a sort and mostly unused)."""
    deferred = []
    for rule, carry in carries:
        if unreached and (kind, rule) in unreached:
            deferred.append((rule, carry))
        else:
            yield rule, carry
    yield from deferred


def part_kind(task: Task, step: Step) -> tuple:
    """What makes two steps alike for :func:`_ordered`: the part's mesh (:func:`mesh_key`, rounded)
    and the direction it goes in by (rounded)."""
    approach = tuple(round(float(v), 3) + 0.0 for v in np.asarray(step.approach, dtype=float))
    return mesh_key(task.part(step.part).mesh), approach


class _CarrySearch:
    """The pick, drive, place search of ``step`` with the part carried at ``carry`` (4, 4),
    run again with a larger drive budget from what it remembers (IK tracks, arm and stand checks,
    the carriers of each grasp set)."""

    def __init__(self, task: Task, step: Step, current: RobotSetup, poses: dict, carry: np.ndarray):
        self.task, self.step, self.current, self.poses, self.carry = task, step, current, poses, carry
        self.world = placement.base_world(task, poses)
        self.memo: dict = {}  # IK tracks and arm checks of the pick passes, place stations per pick
        self._place_world = None  # the world of the place search, built at its first use
        self.reaches: dict[bool, placement.StepReach] = {}
        self.complete = False  # the last run ended within its drive budget
        self.no_pick = False  # the last run kept no pick station (see choose_handoff's unreached)

    def run(self, drive, limit: int) -> tuple | str:
        """:func:`choose_handoff` at this carry pose, ending after ``limit`` failed held drives."""
        task, step, carry = self.task, self.step, self.carry
        pick_step = halves(step, carry, carry)[0]
        reason = f"no station reaches the pick and the rise to the carry pose at z {carry[2, 3]:.2f} m"
        drives = DriveBudget(drive, limit)
        self.complete, self.no_pick, drove = False, True, False
        for proposals, arms, margin in PICK_PASSES:
            if proposals not in self.reaches:  # the carriers, built once per grasp set
                self.reaches[proposals] = placement.StepReach(
                    task, pick_step, proposals, self.poses, kept=True, memo=self.memo
                )
            reach = self.reaches[proposals]
            placeable = _Placeable(self, reach, margin, arms)
            found = placement.reachers(  # lazily: the first pick's drive usually ends the search
                task, reach, self.current, self.world, margin, arms, placeable, laterals=PICK_LATERALS_M
            )
            picked = False
            for pick, label in found:
                picked, self.no_pick = True, False  # a pick station reached and placeable
                if drives.failed >= limit:
                    return f"{reason} ({drives.failed} held drives failed)"
                carrier, _, insert = reach.match(task, pick, margin, arms, label)
                held, stations = self.placed(carrier, pick, insert)
                placed = place_for(task, step, held, pick, self.poses, drives.from_pick(), stations)
                if isinstance(placed, str):
                    reason, drove = placed, True
                    continue
                place, at_place, (trajectory, load), depart = placed
                pick_half, place_half = halves(step, carry, at_place, depart)
                return Handoff(pick_half, place_half, pick, place, replace(held, load=load)), trajectory
            if not picked and placeable.rejected and not drove:  # a failed drive says more
                reason = placeable.reason()
        self.complete = drives.failed < limit
        return reason

    def placed(self, carrier, pick: RobotSetup, insert) -> tuple[HeldPart, Remembered]:
        """The part held at the carry pose as ``carrier`` picks it at ``pick`` (arms at the last
        IK of ``insert``) and its place stations (:func:`place_stations`, each found once),
        remembered per pick station and carrier: the pick check (:class:`_Placeable`) asks for
        the first, the handoff drives to them in turn, and the pick passes and rounds ask the
        same pick again. The station and the carrier fix the answer: the task, step, poses and
        carry pose are the search's, and the IK track of a (station, carrier) is remembered in
        :attr:`memo` (:meth:`StepReach._tracks`)."""
        key = ("placed", station_key(pick), carrier.label, _carrier_key(carrier))
        if key not in self.memo:
            task, step = self.task, self.step
            held = held_part(task, step.part, carrier, pick, self.carry, insert)
            if self._place_world is None:
                self._place_world = place_world(task, step, self.poses)
            stations = place_stations(task, step, held, pick, self.poses, self._place_world)
            self.memo[key] = held, Remembered(stations)
        return self.memo[key]


class _Placeable:
    """``placeable(pick, label)``: some place station reaches the target holding the part as
    picked there (:func:`place_stations`; the drive aside). The held part rides in the base as
    the pick station holds it, so a pick station fixes where the part can go: from a station
    shifted sideways, the life-size stool's squeezed leg rode 0.4 m right of the base's centre
    line, and no place station beside the island reached its target so (every one hit the
    island or left the wrists' reach). Remembered per station and carrier
    (:meth:`_CarrySearch.placed`)."""

    def __init__(self, search: _CarrySearch, reach, margin, arms):
        self.search, self.reach, self.margin, self.arms = search, reach, margin, arms
        self.rejected: list[str] = []  # the labels of the pick stations rejected, in turn

    def __call__(self, pick: RobotSetup, label: str) -> bool:
        carrier, _, insert = self.reach.match(self.search.task, pick, self.margin, self.arms, label)
        if self.search.placed(carrier, pick, insert)[1].first() is not None:
            return True
        self.rejected.append(label)
        return False

    def reason(self) -> str:
        """Why the rejected pick stations do not count (each carrier rejected named once)."""
        labels = ", ".join(sorted(set(self.rejected)))
        return f"no place station reaches {self.search.step.part}'s target holding it as picked ({labels})"


def place_for(
    task: Task, step: Step, held: HeldPart, pick: RobotSetup, poses: dict, drive, stations=None
) -> tuple | str:
    """``(place station, carry pose there, drive, depart)`` for the held part (``depart``: the
    place half's, :data:`PLACE_DEPARTS`), or the reason there is none.

    ``step``: the whole step or its place half (its part, target and approach count);
    ``stations``: its :func:`place_stations` when already asked (:meth:`_CarrySearch.placed`).
    """
    reason = f"no place station reaches {step.part}'s target holding it as picked ({held.label})"
    if stations is None:
        stations = place_stations(task, step, held, pick, poses)
    for place, at_place, depart in stations:
        if getattr(drive, "exhausted", False):  # see DriveBudget
            break
        found = drive(held, pick, place)
        if found is None:
            reason = f"no collision-free drive holding {step.part} ({held.label}) that the grasp holds"
            continue
        return place, at_place, found, depart
    return reason


def place_world(task: Task, step: Step, poses: dict):
    """What a place station must clear: :func:`placement.base_world` without the held part."""
    return placement.base_world(task, poses, without=step.part)


def place_stations(task: Task, step: Step, held: HeldPart, pick: RobotSetup, poses: dict, world=None):
    """``(place station, carry pose there, depart)`` of each of the first :data:`PLACE_TRIES`
    collision-free place candidates whose place half the held part's carrier reaches.
    ``world``: :func:`place_world` of the step (built when not given; only read)."""
    world = place_world(task, step, poses) if world is None else world
    body = held.body(pick.torso_height, placement.STAND_CLEARANCE_M)
    only = restrict_grasps(task, step.part, held.grasps)
    tried = 0
    for place in place_candidates(task, step, held.part_in_base, pick):
        if tried >= PLACE_TRIES:
            break
        if body.set_pose(place.base_pose).collides(world):
            continue
        tried += 1
        at_place = place.base_pose @ held.part_in_base
        depart = _place_depart(only, step, held.label, place, at_place, poses)
        if depart is not None:
            yield place, at_place, depart


def _place_depart(only: Task, step: Step, label: str, place: RobotSetup, at_place: np.ndarray, poses: dict):
    """The first of :data:`PLACE_DEPARTS` whose place half ``place`` reaches holding the part
    (carrier ``label``, the part at ``at_place``), or None."""
    for depart in PLACE_DEPARTS:
        place_step = halves(step, at_place, at_place, depart)[1]
        reach = placement.StepReach(only, place_step, poses=dict(poses, **{step.part: at_place}))
        if reach.match(only, place, None, True, label) is not None:
            return depart
    return None
