"""Slide to the rim: draw a board lying flat on the table until it overhangs the table's edge.

A board lying flat on the work surface is picked only by an edge pinch whose lower jaw goes
under it, which needs it to overhang the surface's rim (:func:`.regrasp.free_spot` sets a board
down so, :data:`.regrasp.OVERHANG_M` over it). :mod:`.slide` slides a part 5-15 cm, never toward
the robot, and keeps its centre of mass 6 cm inside the rim: a board in the middle of the table
(kit_chair's seat fallen between the chair's two side frames, which leave it no other way out
than along them) or 1 cm over the rim nearest the robot has no such slide. A person draws it
toward them with the fingers behind its far edge, just until it sticks out enough to pinch.

:func:`rim_slides` searches, along :data:`DIRECTIONS` horizontal directions (toward the robot's
base first, alternating either side of it), the shortest slide on a :data:`STEP_M` grid, at most
:data:`MAX_SLIDE_M`, after which the part overhangs the rim of the surface it lies on by
:data:`.regrasp.OVERHANG_M` and :data:`MARGIN_M`, its centre of mass :data:`COM_INSIDE_M` inside
the rim (a part less than :data:`.regrasp.RIM_DEPTH_SHARES` overhangs deep along the slide
would tip off: none), its sweep clear of the scene and a pick there (the screen of
:mod:`.slide`). A slide toward the robot is planned with the downward pushes of
:mod:`pr2_assembly.arm_planning.push_hook` only (the hand reaches over and behind the part);
another with the pushes of :mod:`.slide`, then those. Only :mod:`.replanning` uses this, after
every other re-grasp of a recovery (and the slides of :mod:`.slide`) failed. Poses are 4x4
(world), units m and rad.
"""

from __future__ import annotations

import numpy as np
import trimesh

from pr2_assembly.arm_planning import hook_pushers
from pr2_assembly.pipeline import parking, regrasp, slide

DIRECTIONS = 8  # horizontal directions, 45 deg apart, the one toward the robot first
STEP_M = 0.01  # slide lengths tried on this grid
MAX_SLIDE_M = 0.30  # and at most this far (the arms' reach across the table)
MAX_RIM_SLIDES = 2  # slides handed to the planners, one after the other (each costs a replan)
MARGIN_M = 0.01  # slid this much further over the rim: friction and the arm's lag leave a part
# short of the slid pose (kit_chair's seat drawn 3 cm: 5-8 mm short)
COM_INSIDE_M = 0.02  # and its centre of mass kept this far inside the rim (it does not tip off)


def rim_slides(task, part: str, lying: np.ndarray, goal: np.ndarray, seed: int, placed=()) -> list:
    """Up to :data:`MAX_RIM_SLIDES` :class:`.slide.Slide` of ``part`` of ``task`` (its parts
    where they lie) from ``lying`` to where it overhangs the rim with a pick that also reaches
    ``goal`` (see the module docstring), in the order tried; ``placed``: the parts placed at
    their goals before ``part`` is."""
    moved = task.part(part)
    vertices = trimesh.transform_points(moved.mesh.vertices, lying)
    top = parking.surface_top(task, float(vertices[:, 2].min()))  # its real rim, not cut to reach
    if top is None:
        return []
    world, at_goal, proposals = slide.search_scenes(task, part, lying, seed, placed)
    found = []
    for direction in directions(task, lying):
        distance = rim_distance(moved, lying, direction, top)
        if distance is None or slide._sweep_hits(world, moved, lying, direction, distance):
            continue
        pose = slide.slid_pose(lying, direction, distance)
        picks = slide._picks(task, moved, proposals, pose, (world, at_goal, goal))
        if picks:
            found.append(slide.Slide(direction, distance, pose, picks, pushers(task, lying, direction)))
        if len(found) == MAX_RIM_SLIDES:
            break
    return found


def overhang(points: np.ndarray, top: tuple) -> float:
    """How far (m) the points (N, >=2) stick out over the rectangle ``top`` ((x, y) lower,
    (x, y) upper, anything after: :func:`.parking.surface_top`) at most (<= 0: inside it)."""
    lower, upper = (np.asarray(t, dtype=float) for t in top[:2])
    return float(max((lower - points[:, :2].min(axis=0)).max(), (points[:, :2].max(axis=0) - upper).max()))


def rim_distance(part, lying: np.ndarray, direction: np.ndarray, top: tuple) -> float | None:
    """The shortest slide (m, on the :data:`STEP_M` grid, at most :data:`MAX_SLIDE_M`) of
    ``part`` from ``lying`` along ``direction`` (3,) after which it overhangs ``top``'s rim by
    :data:`.regrasp.OVERHANG_M` (and :data:`MARGIN_M`) with its centre of mass at least
    :data:`COM_INSIDE_M` inside the rim; None
    when it overhangs so already, is too shallow along the slide to stay on, or no slide does."""
    vertices = trimesh.transform_points(part.mesh.vertices, lying)
    d = np.asarray(direction, dtype=float)
    if np.ptp(vertices @ d) < regrasp.RIM_DEPTH_SHARES * regrasp.OVERHANG_M:
        return None
    if overhang(vertices, top) >= regrasp.OVERHANG_M:
        return None
    centre = trimesh.transform_points([part.mesh.center_mass], lying)
    for distance in np.arange(1, round(MAX_SLIDE_M / STEP_M) + 1) * STEP_M:
        if overhang(vertices + distance * d, top) < regrasp.OVERHANG_M + MARGIN_M:
            continue
        stays = overhang(centre + distance * d, top) <= -COM_INSIDE_M
        return round(float(distance), 3) if stays else None
    return None


def directions(task, lying: np.ndarray) -> list:
    """Unit horizontal directions (3,), :data:`DIRECTIONS` around, from the one from the part
    toward the robot's base, alternating either side of it (rounded: the same on any machine)."""
    toward = np.asarray(task.robot.base_pose)[:2, 3] - lying[:2, 3]
    start = float(np.arctan2(toward[1], toward[0]))
    order = [0, *[s * k for k in range(1, DIRECTIONS // 2 + 1) for s in (1, -1)][: DIRECTIONS - 1]]
    turns = 2 * np.pi * np.array(order) / DIRECTIONS
    return [np.round([np.cos(start + t), np.sin(start + t), 0.0], 9) for t in turns]


def pushers(task, lying: np.ndarray, direction: np.ndarray) -> tuple:
    """The pushes a slide along ``direction`` is planned with: a pull (within
    :data:`.slide.PULL_ANGLE_RAD` of straight toward the robot) the downward ones only, another
    the pushes of :mod:`.slide` first."""
    toward = np.asarray(task.robot.base_pose)[:2, 3] - lying[:2, 3]
    cos = float(np.asarray(direction)[:2] @ toward / max(np.linalg.norm(toward), 1e-9))
    if cos >= np.cos(slide.PULL_ANGLE_RAD):
        return hook_pushers()
    return (*slide.SLIDE_PUSHERS, *hook_pushers())
