"""Base planning: where the PR2 stands for each step, and the drives between those stations.

For each step in order, the current station is kept when it reaches the step
(:func:`step_reach.reaches`); only otherwise a new station is chosen (:func:`placement.choose_station`)
and a drive to it planned (:mod:`.base_motion`) among the obstacles and the parts where they are
then, with the arms at HOME and the torso at its old height (it moves after arrival). A task
within the arms' reach from its start station plans no base move at all. Every station and
every timed drive sample is measured against the scene: the plan carries the smallest clearance.

A step whose pick and place no single station reaches is split (:mod:`.carry`): pick at one
station, drive with the part in hand (the body with the holding arm and the part, the drive
slowed until the grasp holds), place from another; the plan's ``steps`` then hold both halves.
Poses are 4x4 world arrays, planar poses ``(x, y, yaw)`` in m and rad.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from pr2_assembly.base_planning import base_motion, carry, placement
from pr2_assembly.base_planning.robot_body import PlanarValidity, RobotBody
from pr2_assembly.base_planning.step_reach import plan_scenes
from pr2_assembly.model import RobotSetup, Task
from pr2_assembly.model.errors import ErrorCode
from pr2_assembly.model.plan_types import Step
from pr2_assembly.robot.base import (
    BASE_LIMITS,
    BaseLimits,
    planar,
    planar_distance,
    planar_pose,
    torso_duration,
)

_LOG = logging.getLogger(__name__)

DRIVE_CLEARANCE_M = placement.DRIVE_CLEARANCE_M
"""Distance kept between the driving robot and everything else (on top of the check step)."""
BODY_RADIUS_M = 1.0
"""Bound on the distance of any robot point (arms at HOME) from base_footprint's origin."""
HELD_CLEARANCE_M = 0.01
"""Distance kept while driving with a part in hand that stands nearer than DRIVE_CLEARANCE_M to
something where it is picked or placed (a leg lifted beside its neighbour)."""
HELD_CHECK_STEP_M = 0.01
"""Check step of a drive holding a part (m; the smallest padding must cover what a point can cut
between two checks)."""
MARGIN_M = 1.5
"""The drive may leave the part workspace by this much on every side."""


@dataclass(frozen=True, eq=False)
class BaseMove:
    """A change of station before step ``step`` (0-based): drive, then torso."""

    step: int
    part: str
    start: tuple[float, float, float]
    end: tuple[float, float, float]
    torso_start_m: float
    torso_end_m: float
    trajectory: base_motion.BaseTrajectory | None
    torso_duration_s: float
    min_clearance_m: float  # FCL's distance estimate (RobotBody.clearance: box pairs may read far)
    held: carry.HeldPart | None = None  # the part in hand during the drive (pick, drive, place)

    def as_dict(self) -> dict:
        traj = self.trajectory
        held = self.held
        holding = (
            {"holding": held.part, "grasp": held.label, "grasp_load": round(held.load, 3)} if held else {}
        )
        return holding | {
            "step": self.step,
            "part": self.part,
            "from": [round(v, 4) for v in self.start],
            "to": [round(v, 4) for v in self.end],
            "torso_from_m": round(self.torso_start_m, 4),
            "torso_to_m": round(self.torso_end_m, 4),
            "drive_length_m": round(traj.length_m, 4) if traj else 0.0,
            "drive_s": round(traj.duration_s, 3) if traj else 0.0,
            "torso_s": round(self.torso_duration_s, 3),
            "min_clearance_m": round(self.min_clearance_m, 4),
        }


@dataclass(frozen=True, eq=False)
class BasePlan:
    """Stations (one :class:`RobotSetup` per step), the moves between them, the least clearance
    (FCL's distance estimates, :meth:`RobotBody.clearance`; a box pair may read too far)."""

    success: bool
    message: str
    error_code: ErrorCode
    stations: tuple[RobotSetup, ...] = ()
    moves: tuple[BaseMove, ...] = ()
    min_clearance_m: float = float("inf")
    failed_part: str = ""
    planning_time_s: float = 0.0
    start_clearance_m: float = float("inf")  # where the robot starts (an FCL estimate, as above)
    steps: tuple[Step, ...] = ()  # the steps planned, a split step as its two halves

    def move_before(self, k: int) -> BaseMove | None:
        """The move made before step ``k``, if any."""
        return next((m for m in self.moves if m.step == k), None)


def _bounds(task: Task, *poses) -> tuple[np.ndarray, np.ndarray]:
    lower, upper = task.workspace[0][:2].copy(), task.workspace[1][:2].copy()
    for pose in poses:
        lower, upper = np.minimum(lower, pose[:2]), np.maximum(upper, pose[:2])
    return lower - MARGIN_M, upper + MARGIN_M


def _drive(task, world, current: RobotSetup, target: RobotSetup, seed: int, budget_s: float, limits):
    """Timed drive from ``current`` to ``target`` (torso at its old height), or None."""
    path = _path(
        task, world, RobotBody(current.torso_height, DRIVE_CLEARANCE_M), current, target, seed, budget_s
    )
    return None if path is None else base_motion.time_parameterize(path, limits)


def held_drive(
    task, world, held, current: RobotSetup, target: RobotSetup, seed: int, budget_s: float, limits
):
    """Timed drive holding ``held`` (a :class:`carry.HeldPart`, not in ``world``) that the grasp
    holds: ``(trajectory, load)`` or None. The padding shrinks to :data:`HELD_CLEARANCE_M` when
    the part was picked closer than :data:`DRIVE_CLEARANCE_M` to a neighbour or placed so."""
    reach = float(np.linalg.norm(held.part_in_base[:2, 3]) + np.linalg.norm(held.mesh.vertices, axis=1).max())
    for padding in (DRIVE_CLEARANCE_M, HELD_CLEARANCE_M):
        body = held.body(current.torso_height, padding)
        if any(body.set_pose(s.base_pose).collides(world) for s in (current, target)):
            continue
        path = _path(
            task, world, body, current, target, seed, budget_s, max(BODY_RADIUS_M, reach), HELD_CHECK_STEP_M
        )
        part = task.part(held.part)
        return None if path is None else carry.timed_holding(part, held, current.torso_height, path, limits)
    return None


def _path(
    task, world, body, current, target, seed, budget_s, radius=BODY_RADIUS_M, step=base_motion.CHECK_STEP_M
):
    """Straight-edge SE(2) path (M, 3) of ``body`` among ``world``, or None."""
    start, goal = np.array(planar(current.base_pose)), np.array(planar(target.base_pose))
    valid = PlanarValidity(body, world)  # the collision query's answers, most without FCL
    bounds = _bounds(task, start, goal)
    return base_motion.plan_path(
        valid, start, goal, bounds, radius_m=radius, time_budget_s=budget_s, seed=seed, check_step_m=step
    )


def drive_clearance(world, trajectory, torso_height: float, held=None) -> float:
    """Smallest distance (m) of the unpadded robot (holding ``held``) to ``world`` over the drive,
    as FCL estimates it (:meth:`RobotBody.clearance`: a box pair may read too far, fcl#508)."""
    body = RobotBody(torso_height) if held is None else held.body(torso_height)
    return min(body.set_pose(planar_pose(*p)).clearance(world) for p in trajectory.positions)


def _move(task, k, step, world, current, target, seed, budget_s, limits) -> BaseMove | None:
    trajectory = _drive(task, world, current, target, seed, budget_s, limits)
    if trajectory is None:
        return None
    clearance = min(
        drive_clearance(world, trajectory, current.torso_height),
        RobotBody(target.torso_height).set_pose(target.base_pose).clearance(world),
    )
    return BaseMove(
        k, step.part, planar(current.base_pose), planar(target.base_pose), current.torso_height,
        target.torso_height, trajectory, torso_duration(current.torso_height, target.torso_height), clearance,
    )  # fmt: skip


def plan(
    task: Task,
    steps: Sequence[Step],
    *,
    seed: int = 0,
    time_budget_s: float = 5.0,
    limits: BaseLimits = BASE_LIMITS,
) -> BasePlan:
    """A station per step, keeping the current one while it reaches; drives between stations.

    Parameters
    ----------
    task : Task
        Its ``robot`` is the start station.
    steps : sequence of Step
    seed : int
        Seed of the OMPL drives (drive ``k`` uses ``seed * 1009 + k``).
    time_budget_s : float
        OMPL time per drive (s).
    limits : BaseLimits
        Velocity and acceleration limits of the timed drives.

    Its searches share one set of arm scenes (:func:`plan_scenes`), the plan's own: two plans
    at once (the task planner node's two calls) never share one.
    """
    with plan_scenes():
        return _plan(task, steps, seed, time_budget_s, limits)


def _plan(task: Task, steps: Sequence[Step], seed: int, time_budget_s: float, limits: BaseLimits) -> BasePlan:
    began = time.perf_counter()
    current, poses = task.robot, {p.name: p.initial for p in task.parts}
    stations, moves, planned = [], [], []
    start = (
        RobotBody(current.torso_height)
        .set_pose(current.base_pose)
        .clearance(placement.base_world(task, poses))
    )
    clearance = start
    unreached: set = set()  # (part kind, carry rule) whose pick search found no station (carry)
    for k, step in enumerate(steps):
        # the start station keeps any step it reaches (a task within reach plans as before); a
        # station chosen here keeps the later steps it reaches with room (see placement)
        strict = current is not task.robot
        margin = placement.STATION_MARGIN_M if strict else None
        entries = [(step, None, current)]
        if not placement.StepReach(task, step, poses=poses).label(task, current, margin, arms=strict):
            entries = _next_station(
                task, list(steps), k, len(planned), current, poses, seed, time_budget_s, limits, unreached
            )
            if isinstance(entries, tuple):
                return BasePlan(
                    False, f"step {k + 1} {step.part}: {entries[0]}", entries[1], tuple(stations),
                    tuple(moves), clearance, step.part, time.perf_counter() - began, start,
                )  # fmt: skip
        for planned_step, move, station in entries:
            if move is not None:
                moves.append(move)
                clearance = min(clearance, move.min_clearance_m)
            planned.append(planned_step)
            stations.append(station)
        current = stations[-1]
        poses[step.part] = step.target
    split = len(planned) - len(steps)
    message = f"{len(moves)} base move(s) for {len(steps)} step(s), min clearance {clearance:.3f} m"
    message += f", {split} step(s) picked, driven and placed" if split else ""
    return BasePlan(True, message, ErrorCode.SUCCESS, tuple(stations), tuple(moves), clearance,
                    planning_time_s=time.perf_counter() - began, start_clearance_m=start,
                    steps=tuple(planned))  # fmt: skip


def station_after(move: BaseMove) -> RobotSetup:
    """The station a move ends at."""
    return RobotSetup(planar_pose(*move.end), move.torso_end_m)


def _next_station(task, steps, k, j, current, poses, seed, budget_s, limits, unreached) -> list | tuple:
    """``[(step, move, station)]`` for step ``k`` (planned as step ``j``): a move to a station that
    reaches it, else its two halves (pick, drive, place); or ``(reason, code)``. ``unreached``:
    see :func:`carry.choose_handoff`."""
    world = placement.base_world(task, poses)
    choice = placement.choose_station(task, steps, k, current, poses)
    if choice is None:
        return _split(task, steps[k], j, current, poses, seed, budget_s, limits, unreached)
    target, label = choice
    move = _move(task, j, steps[k], world, current, target, seed * 1009 + j, budget_s, limits)
    if move is None:
        where = np.round(planar(target.base_pose), 3).tolist()
        return f"no collision-free drive to the station at {where}", ErrorCode.NO_PATH
    _LOG.info("step %d %s: base move %s -> %s (%s)", k + 1, steps[k].part, move.start, move.end, label)
    return [(steps[k], move, target)]


def _split(task, step, j, current, poses, seed, budget_s, limits, unreached) -> list | tuple:
    """Pick, drive, place: the two halves of ``step`` with their moves, or ``(reason, code)``."""
    world = placement.base_world(task, poses)
    held_world = placement.base_world(task, poses, without=step.part)

    def drive(held, a, b):
        return held_drive(task, held_world, held, a, b, seed * 1009 + j + 1, budget_s, limits)

    found = carry.choose_handoff(task, step, current, poses, drive, unreached)
    if isinstance(found, str):
        return f"no single station reaches the pick and the place, and {found}", ErrorCode.UNREACHABLE
    handoff, trajectory = found
    pick, place = handoff.pick_station, handoff.place_station
    to_pick = None
    if (
        max(planar_distance(planar(current.base_pose), planar(pick.base_pose))) > 1e-4
        or abs(current.torso_height - pick.torso_height) > 1e-6
    ):
        to_pick = _move(task, j, handoff.pick, world, current, pick, seed * 1009 + j, budget_s, limits)
        if to_pick is None:
            where = np.round(planar(pick.base_pose), 3).tolist()
            return f"no collision-free drive to the pick station at {where}", ErrorCode.NO_PATH
    clearance = min(
        drive_clearance(held_world, trajectory, pick.torso_height, handoff.held),
        handoff.held.body(place.torso_height).set_pose(place.base_pose).clearance(held_world),
    )
    held = BaseMove(
        j + 1, step.part, planar(pick.base_pose), planar(place.base_pose), pick.torso_height,
        place.torso_height, trajectory, 0.0, clearance, handoff.held,
    )  # fmt: skip
    _LOG.info("step %s: pick at %s, drive holding it (%s, load %.2f), place at %s", step.part, held.start,
              handoff.held.label, handoff.held.load, held.end)  # fmt: skip
    return [(handoff.pick, to_pick, pick), (handoff.place, held, place)]


def replan_held(
    task, plan: BasePlan, k: int, held, poses: dict, seed: int, budget_s: float, limits=BASE_LIMITS
):
    """``plan`` with the drive before step ``k`` holding ``held`` as the arm plan holds it (its
    grasp and arm positions, a :class:`carry.HeldPart`); None when no drive is found.

    Held in the planned grasp, the place station stays; in another grasp (the arm planner picked
    with another), a place station is sought again for it, and the drive leaving that station
    is planned again from the new one. ``poses``: the other parts before step ``k``.
    The place searches share arm scenes as :func:`plan`'s do.
    """
    with plan_scenes():
        return _replan_held(task, plan, k, held, poses, seed, budget_s, limits)


def _replan_held(task, plan: BasePlan, k: int, held, poses: dict, seed: int, budget_s: float, limits):
    move = plan.move_before(k)
    world = placement.base_world(task, poses, without=held.part)
    start = RobotSetup(planar_pose(*move.start), move.torso_start_m)
    place, at_place, depart = plan.stations[k], plan.steps[k].start, plan.steps[k].depart
    if held.label == move.held.label:
        found = held_drive(task, world, held, start, place, seed * 1009 + k, budget_s, limits)
    else:
        drive = lambda h, a, b: held_drive(task, world, h, a, b, seed * 1009 + k, budget_s, limits)  # noqa: E731
        found = carry.place_for(task, plan.steps[k], held, start, poses, drive)
        found = None if isinstance(found, str) else found
        if found is not None:
            place, at_place, found, depart = found
    if found is None:
        return None
    trajectory, load = found
    held = replace(held, load=load)
    clearance = min(
        drive_clearance(world, trajectory, start.torso_height, held),
        held.body(place.torso_height).set_pose(place.base_pose).clearance(world),
    )
    new = replace(
        move, end=planar(place.base_pose), trajectory=trajectory, held=held, min_clearance_m=clearance
    )
    return _moved_place(task, plan, k, new, place, (at_place, depart), poses, seed, budget_s, limits)


def _moved_place(task, plan: BasePlan, k: int, move: BaseMove, place, leaving, poses, seed, budget_s, limits):
    """``plan`` with ``move`` before step ``k`` ending at ``place``; ``leaving``: (the part's
    pose there, (4, 4); the direction the place half leaves it in, (3,))."""
    steps = list(plan.steps)
    steps[k] = replace(steps[k], start=leaving[0], depart=leaving[1])
    later = [m.step for m in plan.moves if m.step > k]
    end = later[0] if later else len(steps)
    stations = [*plan.stations[:k], *([place] * (end - k)), *plan.stations[end:]]
    moves = [move if m.step == k else m for m in plan.moves]
    after = plan.move_before(end)
    if after is not None and planar(place.base_pose) != after.start:
        placed = dict(poses, **{s.part: s.target for s in steps[k:end]})
        again = _move(task, end, steps[end], placement.base_world(task, placed), place, plan.stations[end],
                      seed * 1009 + end, budget_s, limits)  # fmt: skip
        if again is None:
            return None
        moves = [again if m is after else m for m in moves]
    clearance = min(plan.start_clearance_m, *(m.min_clearance_m for m in moves))
    return replace(
        plan, steps=tuple(steps), stations=tuple(stations), moves=tuple(moves), min_clearance_m=clearance
    )
