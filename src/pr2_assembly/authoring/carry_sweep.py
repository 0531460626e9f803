"""Where an arm sweeps while it carries a part from its resting place to its goal.

The layout checks grasps at the pick, the goal and the pre-grasp only; an arm reaching across
the table to the assembly passes over the parts still lying there, so a panel standing in front
of the assembly blocks every carry that crosses it (the desk's modesty panel and side, the
chair's backrest and seat). The sweep models a carry as the arm planner's lift-out, transfer and
insertion are shaped: straight up :data:`LIFT_M` from the pick, across to the same height above
the goal while the part turns (slerp), straight down. The arm is the one the object and arm
planners check (one rule, so make_task lays a part out where the planners can pick it): it
starts from the arm planner's first solutions at the pick (nearest HOME, then the other
branches: :func:`~pr2_assembly.arm_planning.first_solutions`), follows the carry with the
closed-form IK nearest the previous waypoint, and its every link is its padded primitives and
the PR2 meshes that reach outside them (``arm_shapes(side)``, the planners' world set, the
fingers closed to the grasp's width), kept at :data:`SAMPLES` waypoints as FCL objects. A start
whose sweep hits what lies on the table is passed over for the next, as the planner passes
over a start whose carry collides. The layout keeps each part's sweep clear of the parts laid
out so far, and each new resting place clear of the sweeps before it. Poses are 4x4 world
arrays; units m.
"""

from __future__ import annotations

import fcl
import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from pr2_assembly.arm_planning import approach_followed, continuous_track, densify_path, first_solutions
from pr2_assembly.robot.arm_collision import arm_shapes

LIFT_M = 0.12  # above the higher of the pick and the goal: the object planner's depart and insert
LOW_LIFT_M = 0.03  # the low carry, tried where LIFT_M has no IK (a slanted grasp near the robot)
LIFTS_M = (LIFT_M, LOW_LIFT_M)  # in order of trial
SAMPLES = 16  # waypoints of the transfer (each end adds the lift and the set-down)


def carry_poses(pick: np.ndarray, goal: np.ndarray, lift: float = LIFT_M) -> np.ndarray:
    """Part poses (N, 4, 4): lift from ``pick``, transfer above ``goal`` (turning), set down."""
    height = max(pick[2, 3], goal[2, 3]) + lift
    above_pick, above_goal = pick.copy(), goal.copy()
    above_pick[2, 3] = above_goal[2, 3] = height
    turn = Slerp([0.0, 1.0], Rotation.from_matrix([pick[:3, :3], goal[:3, :3]]))
    poses = [pick, above_pick]
    for s in np.linspace(0.0, 1.0, SAMPLES)[1:-1]:
        pose = np.eye(4)
        pose[:3, :3] = turn(s).as_matrix()
        pose[:3, 3] = (1.0 - s) * above_pick[:3, 3] + s * above_goal[:3, 3]
        poses.append(pose)
    return np.stack([*poses, above_goal, goal])


def arm_sweeps(reach, side: str, grasp, pick: np.ndarray, goal: np.ndarray, clear=None):
    """FCL objects of the arm along :func:`carry_poses`, one list for each of the arm planner's
    first solutions at the pick whose IK follows the whole carry (nearest the previous waypoint),
    in the planner's order of trial, lifted :data:`LIFT_M`, then lower (:func:`_tracks`); with
    ``clear(objects) -> bool``, only those it accepts, asked of the same objects moved to each
    track (building them was a third of a layout whose carries all hit), each accepted one then
    built afresh.

    The low carry: a part held low near the robot with a slanted grasp (the tool 30 cm under
    the torso, 40 cm before it) turns with the shoulder lift at its soft limit; 12 cm up, the
    turn has no IK inside the soft limits at all, 3 cm up it has (the cabinet's doors).
    """
    kin = reach.kin[side]
    shapes = arm_shapes(side)
    offsets = np.stack([s.offset for s in shapes])
    torso = np.linalg.inv(reach.torso_inv)
    tool = reach.torso_inv @ pick @ grasp.tool_in_part
    starts = [q for q in first_solutions(kin, tool) if approach_followed(kin, tool, q)]  # every lift's

    def frames(track) -> list:
        links = [kin.link_poses(q, grasp.width) for q in track]
        return [torso @ np.stack([at[s.link] for s in shapes]) @ offsets for at in links]

    def accepted(track) -> bool:
        return clear is None or clear(_moved(side, shapes, frames(track)))

    for track in _tracks(kin, grasp, reach.torso_inv, (pick, goal), starts, accepted):
        yield [
            fcl.CollisionObject(s.geometry, fcl.Transform(m[:3, :3], m[:3, 3]))
            for placed in frames(track)
            for s, m in zip(shapes, placed)
        ]


def _tracks(kin, grasp, torso_inv: np.ndarray, ends: tuple, starts: list, accepted):
    """Joint tracks (one row a pose of :func:`carry_poses` between ``ends``, pick and goal) that
    ``accepted(track)`` takes, from each start at :data:`LIFT_M`, then at the lower lifts from
    the starts whose track IK could not follow. Per start: a start whose carry is followed but
    hits something is not tried lower (the low carry answers the IK, not a collision), but the
    other starts' low tracks are, so a place whose followed carries all hit may get a low one.

    A track is followed as the planners follow it (:func:`_continuous`), checked once the
    nearest solutions at the carry poses alone (:func:`_track`: no dense pose has a solution
    where they have none) are followed and accepted: most carries hit, and those cost as before.
    """
    failed = starts
    for lift in LIFTS_M:
        poses = carry_poses(*ends, lift)
        coarse = [torso_inv @ pose @ grasp.tool_in_part for pose in poses]
        missed = []
        for start in failed:
            track = _track(kin, coarse, start)
            if track is not None and not accepted(track):
                continue
            track = None if track is None else _continuous(kin, torso_inv, grasp, poses, start)
            if track is None:
                missed.append(start)
            elif accepted(track):
                yield track
        failed = missed


def _continuous(kin, torso_inv: np.ndarray, grasp, poses: np.ndarray, start: np.ndarray):
    """The track (N, 7), one row a carry pose, followed as the planners follow a path: densified
    as they densify it (1 cm / 2 deg) and within their joint-step bound (no branch jump); None
    where it breaks off."""
    dense, source = densify_path(poses)
    track = continuous_track(kin, torso_inv @ dense @ grasp.tool_in_part, start)
    return None if track is None else track[np.searchsorted(source, np.arange(len(poses)), side="right") - 1]


_MOVED: dict = {}  # side -> FCL objects moved to each sweep that is only checked


def _moved(side: str, shapes, frames: list) -> list:
    """The arm's objects at ``frames`` (one (S, 4, 4) a waypoint), reused from sweep to sweep."""
    pool = _MOVED.setdefault(side, [])
    count = len(frames) * len(shapes)
    while len(pool) < count:
        shape = shapes[len(pool) % len(shapes)]
        pool.append(fcl.CollisionObject(shape.geometry, fcl.Transform()))
    for k, m in enumerate(m for placed in frames for m in placed):
        pool[k].setRotation(m[:3, :3])
        pool[k].setTranslation(m[:3, 3])
    return pool[:count]


def _track(kin, targets: list, start: np.ndarray) -> list | None:
    """The nearest solution at each carry pose, unbounded: a cheap first answer (see _tracks)."""
    track = [start]
    for target in targets[1:]:
        found = kin.ik(target, track[-1])
        if not found.success:
            return None
        track.append(found.q)
    return track


def arm_sweep(reach, side: str, grasp, pick: np.ndarray, goal: np.ndarray, clear=None) -> list | None:
    """The first of :func:`arm_sweeps` that ``clear(objects) -> bool`` accepts (default: the
    first), or None when none (the arm cannot carry the part that way)."""
    return next(arm_sweeps(reach, side, grasp, pick, goal, clear), None)


def hold_sweep(reach, hold, pick: np.ndarray, goal: np.ndarray, clear=None) -> list | None:
    """:func:`arm_sweep` of every arm of a hold (both for a two-arm pair), or None if one fails."""
    objects = []
    for side, grasp in hold.grasps:
        sweep = arm_sweep(reach, side, grasp, pick, goal, clear)
        if sweep is None:
            return None
        objects += sweep
    return objects
