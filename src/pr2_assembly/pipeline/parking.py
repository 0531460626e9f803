"""Where a recovery may park parts it has to take off again (a task's lot, or where the parts lay).

The task planner parks a part on ``task.parking_lot``. A task without one, or whose lot has no
free slot left from where the parts lie now, may park in a recovery on the rectangle of the
parts' initial footprints (:func:`footprint_lot`): the assembly has cleared it; failing that,
on the work surface within the arms' reach (:func:`surface_lot`). The task planner's own slot
search (free of the parts and obstacles, set down from above) picks the slot on each.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import trimesh

from pr2_assembly.model.task import ParkingLot


def with_parking(task):
    """``task`` as a recovery plans it: without a parking lot of its own, parts to take off
    again may be set down where the parts lay at the start (:func:`footprint_lot`)."""
    if task.parking_lot is not None:
        return task
    return dataclasses.replace(task, parking_lot=footprint_lot(task))


def footprint_lot(task) -> ParkingLot:
    """The rectangle of the parts' initial footprints, on the height of their lowest point:
    the assembly has cleared it. A recovery parks there when the task has no lot, or when its
    lot has no free slot (the parts that fell took the room, or it was sized for the first plan)."""
    points = np.vstack([trimesh.transform_points(p.mesh.vertices, p.initial) for p in task.parts])
    lower, upper = points[:, :2].min(axis=0), points[:, :2].max(axis=0)
    return ParkingLot(tuple(lower.tolist()), tuple(upper.tolist()), float(points[:, 2].min()))


REACH_M = 0.85  # how far from the base (x and y) a parking slot may be: the PR2 arm's reach
SUPPORT_M = 0.01  # an obstacle's top this near the parts' lowest start is their work surface


def surface_lot(task, lowest: float | None = None) -> ParkingLot | None:
    """The top of the obstacle the parts started on (the largest whose top lies within
    :data:`SUPPORT_M` of their lowest point, or of ``lowest`` (m) if given), cut to
    :data:`REACH_M` around the robot's base; None if there is none."""
    if lowest is None:
        lowest = min(
            float(trimesh.transform_points(p.mesh.vertices, p.initial)[:, 2].min()) for p in task.parts
        )
    base = np.asarray(task.robot.base_pose)[:2, 3]
    found = surface_top(task, lowest, (base - REACH_M, base + REACH_M))
    if found is None:
        return None
    lower, upper, top = found
    return ParkingLot(tuple(lower.tolist()), tuple(upper.tolist()), top)


def surface_top(task, lowest: float, within: tuple | None = None) -> tuple | None:
    """((x, y) lower, (x, y) upper, top z) of the top of the largest obstacle of ``task`` whose
    top lies within :data:`SUPPORT_M` of ``lowest`` (m): the surface a part lies on, cut to the
    rectangle ``within`` ((x, y) lower, (x, y) upper) if given (its real rim if not), largest
    as cut; None if there is none."""
    best, area = None, 0.0
    for obstacle in task.obstacles:
        points = trimesh.transform_points(obstacle.mesh.vertices, obstacle.pose)
        top = float(points[:, 2].max())
        lower, upper = points[:, :2].min(axis=0), points[:, :2].max(axis=0)
        if within is not None:
            lower, upper = np.maximum(lower, within[0]), np.minimum(upper, within[1])
        size = round(float(np.prod(np.clip(upper - lower, 0.0, None))), 9)  # ties not on float bits
        if abs(top - lowest) <= SUPPORT_M and size > area:
            best, area = (lower, upper, top), size
    return best


def fallback_lots(task) -> list:
    """The lots a recovery tries after the first has no free slot, in order."""
    lots = [footprint_lot(task)] if task.parking_lot is not None else []
    surface = surface_lot(task)
    return lots + ([surface] if surface is not None else [])
