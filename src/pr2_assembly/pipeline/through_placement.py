"""Re-grasp through an intermediate placement: set a fallen part down on another face first.

A block a push knocked onto its side can be picked from above where it lies, but every such
grasp turns into a sideways approach toward the robot once the block stands at its goal, and no
grasp works at both poses (three_blocks seeds 1 and 4, stacked_blocks seed 3). The classic
manipulation-planning answer (a regrasp through an intermediate placement) is to set the part
down once, on the work surface, resting on a face from which a grasp works there and at the
goal: the pick grasp then has to work where it lies and at the set-down, the carry grasp at
the set-down and at the goal, and a quarter turn each is in reach where a half turn is not.

:func:`placements` searches the part's stable resting faces (``trimesh.poses.compute_stable_poses``
on its convex hull, the goal's own face-down orientation first), each turned about the vertical
in :data:`YAW_STEPS` steps, at the free spot of the work surface nearest where it lies; it
returns the first orientations with both a pick grasp (IK for one arm where it lies and at the
set-down, its open gripper clear of the scene at both) and a carry grasp (IK at the set-down
and at the goal, clear at the set-down). Only :mod:`.replanning` uses it, after every other
re-grasp of a recovery failed, and at most once a recovery.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import trimesh

from pr2_assembly.arm_planning import scene_clearance
from pr2_assembly.model.collision import CollisionBody, CollisionWorld
from pr2_assembly.object_planning import Scene, start_check
from pr2_assembly.pipeline import regrasp
from pr2_assembly.pipeline.parking import surface_lot

YAW_STEPS = 8  # each resting face is tried turned about the vertical by 45 deg steps
STABLE_FACES = 6  # the most probable resting faces of the hull tried
GRID_M = 0.04  # the set-down spot is searched on this grid of the work surface
CLEARANCE_M = 0.02  # kept this far from obstacles, the other parts where they lie and the goals
MAX_SPOT_M = 0.35  # and at most this far from where the part lies (a short, reachable carry)
MAX_PLACEMENTS = 3  # resting faces planned through, one after the other (each costs a replan)
LIFT_M = 0.003  # set down from this high: over the planners' 0.3 mm contact padding, and a drop
# well inside the run's 10 mm tolerance (from 1 cm, as the other set-downs, it lands 10.1 mm off
# its target and counts as misplaced, costing a recovery of the run's --max-recoveries)
KEPT_GRASPS = 6  # pick and carry grasps each handed to the arm planner, best first
PICK_PREFIX, CARRY_PREFIX = "through_pick", "through_carry"


@dataclasses.dataclass(frozen=True)
class Placement:
    """An intermediate set-down: ``pose`` (4, 4, world), the grasps that pick the part where
    it lies and set it down there (``picks``) and those that carry it on to its goal
    (``carries``), best first."""

    pose: np.ndarray
    picks: tuple
    carries: tuple


def placements(task, part: str, lying: np.ndarray, goal: np.ndarray, seed: int, placed=()) -> list:
    """Up to :data:`MAX_PLACEMENTS` intermediate set-downs of ``part`` of ``task`` (its parts at
    their initial poses, as a recovery's task has them where they lie), in the order tried,
    from which it can be carried to ``goal``, with a pick grasp from ``lying``; [] if no
    resting face, spot and grasps fit. ``placed``: the parts placed at their goals before
    ``part`` is (a carry grasp's gripper must clear them there)."""
    moved = task.part(part)
    world = regrasp.scene_world(task, part)
    at_goal = goal_world(task, part, placed)
    picks = regrasp.proposals_at(moved, lying, seed, world)  # the arm checker pads the fingertips:
    picks = [g for g in picks if not scene_clearance(world, part, g, [("where it lies", lying)], padded=True)]
    found = []
    for turn in resting_orientations(moved.mesh, goal) if picks else ():
        spot = free_spot(task, part, turn, lying)
        grasps = (
            None
            if spot is None
            else _grasps_through(task, moved, picks, (lying, spot, goal), (world, at_goal, seed))
        )
        if grasps is not None:
            found.append(Placement(spot, *grasps))
        if len(found) == MAX_PLACEMENTS:
            break
    return found


def _grasps_through(task, moved, picks, poses, scene) -> tuple | None:
    """(pick grasps, carry grasps) through the set-down ``poses[1]`` from ``poses[0]`` to
    ``poses[2]``, both non-empty and renamed, else None."""
    lying, spot, goal = poses
    world, at_goal, seed = scene
    at_spot = [("the set-down", spot)]
    kept = [g for g in picks if not scene_clearance(world, moved.name, g, at_spot, padded=True)]
    kept = [
        g
        for g in regrasp.reach_rank(kept, task, (lying, spot))
        if regrasp.one_arm_reaches(task, g, (lying, spot))
    ]
    if not kept:
        return None
    carries = [*moved.grasps, *regrasp.proposals_at(moved, spot, seed, world)]
    carries = [g for g in carries if not scene_clearance(world, moved.name, g, at_spot, padded=True)]
    carries = [g for g in carries if not scene_clearance(at_goal, moved.name, g, [("its goal", goal)])]
    carries = [
        g
        for g in regrasp.reach_rank(carries, task, (spot, goal))
        if regrasp.one_arm_reaches(task, g, (spot, goal))
    ]
    if not carries:
        return None
    return _named(kept, PICK_PREFIX), _named(carries, CARRY_PREFIX)


def goal_world(task, part: str, placed) -> CollisionWorld:
    """The scene ``part`` of ``task`` is placed into: the obstacles, the parts of ``placed`` at
    their goals and the others where they lie (their initial poses)."""
    world = CollisionWorld()
    for obstacle in task.obstacles:
        world.add(obstacle.name, obstacle.mesh, obstacle.pose)
    for other in task.parts:
        if other.name != part:
            world.add(other.name, other.mesh, other.goal if other.name in placed else other.initial)
    return world


def _named(grasps, prefix: str) -> tuple:
    return tuple(dataclasses.replace(g, name=f"{prefix}_{k}") for k, g in enumerate(grasps[:KEPT_GRASPS]))


def resting_orientations(mesh, goal: np.ndarray) -> list:
    """Rotations (3, 3) the part can rest in on a level surface: the goal's own first, then
    the :data:`STABLE_FACES` most probable faces of its convex hull, then each of them turned
    about the vertical by :data:`YAW_STEPS` steps; duplicates (rounded) dropped."""
    faces, _probabilities = _stable_faces(mesh)
    found, seen = [], set()
    for k in range(YAW_STEPS):  # every face once before its turns: the faces tried first differ
        turn = trimesh.transformations.rotation_matrix(2 * np.pi * k / YAW_STEPS, regrasp.UP)[:3, :3]
        for face in [np.asarray(goal, dtype=float)[:3, :3], *faces[:STABLE_FACES]]:
            turned = turn @ face
            key = tuple(np.round(turned, 3).ravel().tolist())
            if key not in seen:
                seen.add(key)
                found.append(turned)
    return found


def _stable_faces(mesh) -> tuple:
    """The resting rotations (3, 3) of ``mesh``'s convex hull, most probable first, and their
    probabilities."""
    transforms, probabilities = trimesh.poses.compute_stable_poses(regrasp.grasp_surface(mesh).convex_hull)
    order = np.argsort(-np.round(probabilities, 6), kind="stable")
    return [np.asarray(transforms[i])[:3, :3] for i in order], [float(probabilities[i]) for i in order]


def free_spot(task, part: str, turn: np.ndarray, lying: np.ndarray) -> np.ndarray | None:
    """A pose (4, 4) of ``part`` turned by ``turn`` (3, 3) resting on the surface it lies on
    (:func:`.parking.surface_lot` under its lowest point), :data:`CLEARANCE_M` clear of the
    obstacles, the other parts where they lie and every part's goal: the free spot of a
    :data:`GRID_M` grid nearest to where it lies, within :data:`MAX_SPOT_M`; None if none is."""
    lowest = float((np.asarray(task.part(part).mesh.vertices) @ lying[:3, :3].T)[:, 2].min() + lying[2, 3])
    surface = surface_lot(task, lowest)  # the one it lies on: set down beside where it lies
    if surface is None:
        return None
    world = regrasp.scene_world(task, part)
    for other in task.parts:
        world.add(f"goal of {other.name}", other.mesh, other.goal)
    vertices = np.asarray(task.part(part).mesh.vertices) @ turn.T
    body = CollisionBody(task.part(part).mesh, padding=CLEARANCE_M)
    spot = np.eye(4)
    spot[:3, :3] = turn
    spot[2, 3] = surface.z - vertices[:, 2].min() + LIFT_M
    planner_free = None  # the object planner's own target check, built at the first clear spot
    for xy in _grid_near(surface, vertices, lying[:2, 3]):
        spot[:2, 3] = xy
        probe = spot.copy()
        probe[2, 3] += CLEARANCE_M  # the grown body clear of the surface it rests on
        body.set_pose(probe)
        if world.collides(body):
            continue
        # its shapes (convex pieces) may fill what the mesh leaves open: a spot under a top's
        # rim clears the mesh, yet the planner calls it "target pose is in collision"
        planner_free = planner_free or start_check(Scene(task), {p.name: p.initial for p in task.parts}, part)
        if planner_free(spot):
            return spot.copy()
    return None


def _grid_near(surface, vertices: np.ndarray, near: np.ndarray) -> np.ndarray:
    """Centres (n, 2) on a :data:`GRID_M` grid keeping ``vertices`` (part frame turned, (n, 3))
    on ``surface``, within :data:`MAX_SPOT_M` of ``near``, nearest first (rounded ties)."""
    lower = np.asarray(surface.lower) - vertices[:, :2].min(axis=0)
    upper = np.asarray(surface.upper) - vertices[:, :2].max(axis=0)
    offsets = np.arange(-MAX_SPOT_M, MAX_SPOT_M + 1e-9, GRID_M)
    grid = np.stack(np.meshgrid(offsets, offsets, indexing="ij"), axis=-1).reshape(-1, 2) + near
    inside = np.all((grid >= lower) & (grid <= upper), axis=1)
    grid = grid[inside]
    distance = np.round(np.linalg.norm(grid - near, axis=1), 6)
    grid = grid[distance <= MAX_SPOT_M]
    order = np.lexsort((np.round(grid[:, 1], 6), np.round(grid[:, 0], 6), distance[distance <= MAX_SPOT_M]))
    return grid[order]


def with_placement(task, part: str, through: Placement):
    """``task`` with ``part``'s grasps those of ``through`` (picks first, then carries), one
    arm each: the arm planner picks the pick grasps for the set-down and the carry grasps for
    the move on."""
    moved = task.part(part)
    grown = dataclasses.replace(moved, grasps=(*through.picks, *through.carries), grasp_pairs=())
    return dataclasses.replace(task, parts=tuple(grown if p is moved else p for p in task.parts))
