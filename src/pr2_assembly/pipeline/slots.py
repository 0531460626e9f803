"""Parts a recovery takes out of the assembly again: from where they lie, the way they went in.

The order of a replan is planned with each done part (within the run's tolerances of its goal)
at its goal (:func:`.replanning._done_at_goal`), so a done part the task planner takes off
again, to put a knocked part back under it (the top over a side panel knocked 19 mm), gets a
first move that starts at its goal. It lies a few millimetres off it, and its neighbours, a few
millimetres off theirs, overlap that goal: "start pose is in collision". A hand picks it where
it lies: :func:`from_where_they_lie`.

A part knocked a centimetre out of its slot between two panels (a shelf) is given a way out by
the task planner's boxes, which prefer up and sweep only the part's own height; the meshes
meet a panel on the way up ("lifting out of the start ... blocked"). A hand slides it out the
way it went in: :func:`depart_the_way_in`. Both are reached only in a recovery's replan.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from pr2_assembly.model.geometry import pose_error
from pr2_assembly.model.plan_types import STAGE_PREPARE
from pr2_assembly.object_planning import Scene, start_check
from pr2_assembly.pipeline.regrasp import first_depart

# The object planner's refusal of a step's straight move out of its start
DEPART_SIGN = "lifting out of the start"
NEAR_GOAL_M = 0.05  # a part this near its goal lies in its slot: it leaves the way it went in
SQUARE_RAD = 0.002  # a part turned more than this off its goal's orientation may jam in its slot


def from_where_they_lie(steps: list, ordering, current) -> list:
    """``steps`` with each part's first move starting where it lies (its initial pose in the
    task ``current``) when the order (planned on the task ``ordering``) started it elsewhere."""
    planned = {p.name: p.initial for p in ordering.parts}
    lying = {p.name: p.initial for p in current.parts}
    out, seen = [], set()
    for step in steps:
        name, first = step.part, step.part not in seen
        seen.add(name)
        elsewhere = name in lying and not np.array_equal(planned[name], lying[name])
        if first and elsewhere and np.array_equal(step.start, planned[name]):
            step = dataclasses.replace(step, start=np.array(lying[name], dtype=float))
        out.append(step)
    return out


def depart_the_way_in(steps: list, part: str) -> list | None:
    """``steps`` with the first step of ``part`` departing along the reverse of the way it goes
    in to its slot: the approach of its step whose target lies within :data:`NEAR_GOAL_M` of
    that start (the same step, or its move back after it is parked); None when there is none or
    it departs so already."""
    mine = [k for k, step in enumerate(steps) if step.part == part]
    if not mine:
        return None
    first = steps[mine[0]]
    slot = [steps[k] for k in mine if pose_error(first.start, steps[k].target)[0] <= NEAR_GOAL_M]
    if not slot:
        return None
    back = -np.asarray(slot[0].approach, dtype=float)
    if np.allclose(back, first.depart):
        return None
    return [*steps[: mine[0]], dataclasses.replace(first, depart=back), *steps[mine[0] + 1 :]]


def straightened(task, poses: dict) -> tuple[dict, list]:
    """``(poses, names)``: ``poses`` with each part within :data:`NEAR_GOAL_M` of its goal but
    turned more than :data:`SQUARE_RAD` off its orientation turned about its mesh's centre to
    the goal's orientation, where the object planner's start check passes; ``names`` of those
    (a done part too: the replan may take it off again, from where it lies).

    A shelf knocked 13 mm and 1.5 deg out of its slot jams against a side panel on every
    straight way out; a hand squares it in its slot (a turn of a degree or two, under the
    grasp's tolerance) before it slides it out."""
    scene, out, names = None, dict(poses), []
    for part in task.parts:
        position, rotation = pose_error(poses[part.name], part.goal)
        if position > NEAR_GOAL_M or rotation <= SQUARE_RAD:
            continue
        centre = np.append(part.mesh.bounds.mean(axis=0), 1.0)
        square = np.array(part.goal, dtype=float)
        square[:3, 3] = (poses[part.name] @ centre)[:3] - square[:3, :3] @ centre[:3]
        scene = scene or Scene(task)
        if rotation > 1e-6 and start_check(scene, out, part.name)(square):
            out[part.name] = square
            names.append(part.name)
    return out, names


def park_where_they_started(task, steps: list, poses: dict, first_steps=()) -> tuple[list, list]:
    """``(steps, names)``: each parking move of a part taken off again from near its goal
    retargeted to the part's initial pose, where the first plan picked it, when that is free
    among the parts where they lie (and the parts parked before it); its move back then starts
    there, departing as the first plan's move out of it did (``first_steps``). ``names``: those.

    The parking lot is the free table: the bookshelf's top laid flat there has no grasp the
    gripper can let go of without touching the table. Where it started (the board rack), the
    first plan's pick reaches it both ways, if the parts parked there before it were still
    there when it was picked (picked after it in the first plan): the rack's shelf_1 next to
    the top put back first has no grasp that clears the top."""
    steps = _in_reverse_of_first(task, steps, [s.part for s in first_steps])
    scene, placed, out, names = Scene(task), dict(poses), list(steps), []
    for k, step in enumerate(steps):
        if step.stage != STAGE_PREPARE or pose_error(step.start, task.part(step.part).goal)[0] > NEAR_GOAL_M:
            placed[step.part] = step.target
            continue
        initial = task.part(step.part).initial
        back = next((j for j in range(k + 1, len(steps)) if steps[j].part == step.part), None)
        picked = [s.part for s in first_steps]
        # it was picked with those parked there before it still there only if they went later
        later = step.part in picked and all(  # a part the first plan never moved: not "later"
            picked.index(n) > picked.index(step.part) for n in names if n in picked
        )
        if back is None or not later or not start_check(scene, placed, step.part)(initial):
            placed[step.part] = step.target
            continue
        depart = first_depart(first_steps, step.part, initial)
        out[k] = dataclasses.replace(step, target=initial, approach=-depart)
        out[back] = dataclasses.replace(steps[back], start=initial, depart=depart)
        placed[step.part] = initial
        names.append(step.part)
    return out, names


def _in_reverse_of_first(task, steps: list, picked: list) -> list:
    """``steps`` with the parking moves of the parts taken off again from near their goal in
    the reverse of the first plan's order (the last one put in comes off first: the reverse of
    an assembly order takes it apart), each in one of the places those moves had."""
    taken = [
        k
        for k, s in enumerate(steps)
        if s.stage == STAGE_PREPARE and s.part in picked
        if pose_error(s.start, task.part(s.part).goal)[0] <= NEAR_GOAL_M
    ]
    ranked = sorted((steps[k] for k in taken), key=lambda s: -picked.index(s.part))
    out = list(steps)
    for k, step in zip(taken, ranked, strict=True):
        out[k] = step
    return out
