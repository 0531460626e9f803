"""How high a part is carried while the base drives it from its pick to its place station.

The *carry pose* is the part straight above its start (its orientation kept), its lowest point
:data:`CARRY_LIFT_M` above its start and above everything standing near the place, then raised
until it is clear of its neighbours at the pick (:func:`carry_pose`); lower ones are tried when
that one finds no handoff (:func:`lower_carry_poses`). Used by :mod:`.carry`.
Poses are 4x4 world arrays; units m.
"""

from __future__ import annotations

import numpy as np
import trimesh

from pr2_assembly.base_planning import placement
from pr2_assembly.model import Task
from pr2_assembly.model.collision import CollisionBody
from pr2_assembly.model.plan_types import Step

CARRY_LIFT_M = 0.08
"""Height (m) of the carried part's lowest point above the highest thing near the pick or place."""
RISE_STEPS = 20
NEAR_M = 0.05
"""Things within this (m, on the floor plan, plus the part's radius) of the target count."""
SIDE_APPROACH_Z = 0.5
"""An approach whose downward part (its unit vector's -z) is under this goes in from the side."""


def top_near(world, xy, reach: float, ceiling: float = 3.0) -> float:
    """Highest point (m, to 5 mm) of ``world`` above the square of half-side ``reach`` around ``xy``."""
    centre = np.asarray(xy, dtype=float)[:2]
    return top_over(world, centre - reach, centre + reach, ceiling)


def top_over(world, lower, upper, ceiling: float = 3.0) -> float:
    """Highest point (m, to 5 mm) of ``world`` above the rectangle ``lower`` .. ``upper`` (x, y).

    Found by bisection on the height of a box column that reaches up to ``ceiling``.
    """
    lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    lo, hi = 0.0, ceiling

    def above(z: float) -> bool:
        column = trimesh.creation.box(extents=(*(upper - lower), ceiling - z))
        pose = np.eye(4)
        pose[:3, 3] = *(0.5 * (lower + upper)), 0.5 * (ceiling + z)
        return world.collides(CollisionBody(column, pose))

    if not above(lo):
        return 0.0
    while hi - lo > 0.005:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if above(mid) else (lo, mid)
    return hi


def horizontal_radius(mesh: trimesh.Trimesh, pose: np.ndarray) -> float:
    """Farthest reach (m) on the floor plan of ``mesh`` posed at ``pose`` (4, 4) from its origin.

    Measured as the part lies in the world: a long side lying along the table reaches far
    sideways however thin it is in its own frame's x-y plane (yaw does not change it).
    """
    tilted = pose[:3, :3] @ np.asarray(mesh.vertices, dtype=float).T  # (3, N) about the origin
    return float(np.linalg.norm(tilted[:2], axis=0).max())


def carry_pose(task: Task, poses: dict, step: Step) -> np.ndarray:
    """The part straight above ``step.start`` (see the module docstring), clear of the scene.

    Its lowest point rises :data:`CARRY_LIFT_M` above its start and above everything near the
    target (it hovers over the target's neighbours at the place station), then in 2 cm steps
    until it touches nothing (a neighbour at the pick standing taller).
    """
    part = task.part(step.part)
    radius = max(horizontal_radius(part.mesh, step.start), horizontal_radius(part.mesh, step.target))
    world = placement.base_world(task, poses, without=step.part)
    bottom = float((step.start[:3, :3] @ part.mesh.vertices.T)[2].min())  # lowest point below the origin
    floor = max(top_near(world, step.target[:2, 3], radius + NEAR_M), step.start[2, 3] + bottom)
    pose = step.start.copy()
    pose[2, 3] = floor + CARRY_LIFT_M - bottom
    return _risen(world, part.mesh, pose)


def lower_carry_poses(
    task: Task, poses: dict, step: Step, over: np.ndarray | None = None
) -> list[np.ndarray]:
    """Carry poses lower than :func:`carry_pose`'s, highest first (maybe none), tried in turn
    when it finds no handoff: it lifts the part over everything within its radius of the
    target, and that may be beyond the arm's reach (a board on its edge over a 1.2 m bookcase:
    the tool at 1.55 m, the PR2 reaches 1.26 m pointing down).

    A part lowered onto its target (an approach from above) need only clear what stands within
    :data:`NEAR_M` of its own footprint there (a bookcase's side beside the next bookcase's, 12 cm
    apart centre to centre, is not under it), or nothing but its start, hovering beside its target
    (a bookcase's top carried on its edge over the sides: the tool at 1.42 m; the place half's
    object path lifts it over them, turned as at its target). A part inserted from the side (the
    approach less than 30 degrees below horizontal: :data:`SIDE_APPROACH_Z`) never passes over
    what stands near its target, which stands beside or above its insertion line (a board slid
    into a bookcase between its sides, under its top): its lowest point :data:`CARRY_LIFT_M` above
    its lowest point at the target (carried at the slot's height), and above its start (the place
    half's object path takes it up: carried at a high slot's height, a board was lifted out of
    reach). Each then rises in 2 cm steps until it touches nothing at the pick; the drive and the
    place station are checked for collisions as for any carry pose. ``over``: :func:`carry_pose`
    of the step when already found (computed otherwise).
    """
    part = task.part(step.part)
    world = placement.base_world(task, poses, without=step.part)
    bottom = float((step.start[:3, :3] @ part.mesh.vertices.T)[2].min())
    start = step.start[2, 3] + bottom
    at_target = (step.target[:3, :3] @ part.mesh.vertices.T).T + step.target[:3, 3]
    if -float(np.asarray(step.approach, dtype=float)[2]) >= SIDE_APPROACH_Z:
        lower, upper = at_target[:, :2].min(axis=0) - NEAR_M, at_target[:, :2].max(axis=0) + NEAR_M
        floors = [max(top_over(world, lower, upper), start), start]
    else:
        floors = [max(start, float(at_target[:, 2].min())), start]
    found, ceiling = [], (carry_pose(task, poses, step) if over is None else over)[2, 3]
    for floor in floors:
        pose = step.start.copy()
        pose[2, 3] = floor + CARRY_LIFT_M - bottom
        pose = _risen(world, part.mesh, pose)
        if pose[2, 3] < ceiling - 1e-6:
            found.append(pose)
            ceiling = pose[2, 3]
    return found


def _risen(world, mesh, pose: np.ndarray) -> np.ndarray:
    """``pose`` raised in 2 cm steps (at most :data:`RISE_STEPS`) until ``mesh``, padded by half
    :data:`CARRY_LIFT_M`, touches nothing in ``world``."""
    body = CollisionBody(mesh, pose, CARRY_LIFT_M / 2)
    for _ in range(RISE_STEPS):
        if not world.collides(body):
            break
        pose[2, 3] += 0.02
        body.set_pose(pose)
    return pose


def swept_carry_pose(
    task: Task, poses: dict, step: Step, over: np.ndarray | None = None
) -> np.ndarray | None:
    """A carry pose higher than :func:`carry_pose`'s (``over`` when already found), tried when
    neither it nor the lower ones find a handoff, or None when it would be no higher.

    :func:`carry_pose` clears only what stands near the target. Between the pick and the place
    the held part passes over what lies between them: its lowest point then rises
    :data:`CARRY_LIFT_M` above the highest thing over the rectangle spanned by its start and its
    target (widened by its radius and :data:`NEAR_M`), then in 2 cm steps until it touches nothing
    at the pick. The 32-part table of ``bench scale``: its second leg, carried 8 cm over the top
    (lowest point at 0.71 m), was lower than the legs standing round the table (0.85 m) and the
    leg placed at the corner the drive turns round (0.875 m): every held drive round that
    corner failed (twelve at 5 s, five at 30 s); carried over them (0.96 m), the first drive found.
    """
    part = task.part(step.part)
    radius = max(horizontal_radius(part.mesh, step.start), horizontal_radius(part.mesh, step.target))
    world = placement.base_world(task, poses, without=step.part)
    ends = np.array([step.start[:2, 3], step.target[:2, 3]])
    lower, upper = ends.min(axis=0) - radius - NEAR_M, ends.max(axis=0) + radius + NEAR_M
    bottom = float((step.start[:3, :3] @ part.mesh.vertices.T)[2].min())
    pose = step.start.copy()
    pose[2, 3] = max(top_over(world, lower, upper), step.start[2, 3] + bottom) + CARRY_LIFT_M - bottom
    pose = _risen(world, part.mesh, pose)
    over = carry_pose(task, poses, step) if over is None else over
    return pose if pose[2, 3] > over[2, 3] + 1e-6 else None
