"""Whole-task checks after loading: grasp widths, interpenetration at the initial and goal states.

Penetration is measured (FCL's EPA depth for primitives, the triangle-pair depth for meshes, see
:mod:`pr2_assembly.model.contact_depth`): touching, and overlap up to the task's
``contact_tolerance_m`` (for a pair listed under ``overlaps``, its depth plus the tolerance:
:meth:`~pr2_assembly.model.connections.Contacts.allowance`, the planners' rule), is accepted;
anything deeper is an error that names both bodies and the measured depth.
"""

from __future__ import annotations

import numpy as np

from pr2_assembly.model.collision import CollisionBody, CollisionWorld
from pr2_assembly.model.errors import AssemblyError, ErrorCode, TaskFileError
from pr2_assembly.model.task import GRIPPER_MAX_OPENING_M, Task


def validate(task: Task) -> None:
    """Raise a one-line :class:`TaskFileError` for an infeasible task description."""
    file = task.file_for("grasps")
    for part in task.parts:
        for grasp in part.grasps:
            if grasp.width > GRIPPER_MAX_OPENING_M:
                raise TaskFileError(
                    file,
                    f"parts[{part.name}].grasps[{grasp.name}].width",
                    f"{grasp.width:.3f} m is wider than the PR2 gripper ({GRIPPER_MAX_OPENING_M} m)",
                )
    for state in ("initial", "goal"):
        _check_state(task, state)
        _check_workspace(task, state)


def state_world(task: Task, state: str) -> CollisionWorld:
    """Obstacles plus every part at its ``state`` pose (``"initial"`` or ``"goal"``)."""
    world = CollisionWorld()
    bodies = [("obstacles", o, o.pose) for o in task.obstacles]
    bodies += [("parts", p, getattr(p, state)) for p in task.parts]
    for kind, body, pose in bodies:
        try:
            world.add(body.name, body.mesh, pose)
        except AssemblyError as exc:  # a decomposition's work limit (shapes.MAX_SOLID_COMPONENTS)
            if exc.code == ErrorCode.TIMEOUT:  # make_task's --time-limit: it names the stage
                raise
            field_name = f"{kind}[{body.name}].mesh"
            raise TaskFileError(body.mesh_file, field_name, str(exc), exc.code) from None
    return world


def penetrations(task: Task, world: CollisionWorld, part: str, pose: np.ndarray) -> dict[str, float]:
    """``{body: measured depth (m)}`` of the bodies ``part`` at ``pose`` penetrates beyond what
    the task allows for that pair (:meth:`Contacts.allowance`)."""
    pieces = world.body(part).pieces
    tolerance = task.contact_tolerance_m
    ignore = [part] + [p.name for p in task.parts if not task.collides(part, p.name)]
    suspects = world.colliding_with(CollisionBody(pieces, pose, -tolerance), ignore=ignore)
    if not suspects:
        return {}
    depths = world.contact_depths(CollisionBody(pieces, pose), ignore=ignore)
    return {
        name: depths.get(name, tolerance)
        for name in suspects
        if depths.get(name, np.inf) > task.contacts.allowance(part, name) + 1e-9
    }


def state_penetrations(task: Task, state: str) -> dict[tuple[str, str], float]:
    """``{(part, body): measured depth (m)}`` of :func:`penetrations` of every part at its
    ``state`` pose in :func:`state_world` (measured once: the loader's check and make_task's
    listed depths, :func:`pr2_assembly.authoring.task_writer.goal_depths`), in part order."""
    world = state_world(task, state)
    return {
        (part.name, name): depth
        for part in task.parts
        for name, depth in penetrations(task, world, part.name, getattr(part, state)).items()
    }


def goal_penetrations(task: Task) -> dict[tuple[str, str], float]:
    """:func:`state_penetrations` at the goals."""
    return state_penetrations(task, "goal")


def _check_state(task: Task, state: str) -> None:
    found = state_penetrations(task, state)
    for part in task.parts:
        deep = {name: depth for (a, name), depth in found.items() if a == part.name}
        if deep:
            name, depth = max(deep.items(), key=lambda item: item[1])
            allowed = task.contacts.allowance(part.name, name)
            raise TaskFileError(
                task.file_for(f"parts[{part.name}].{state}"),
                f"parts[{part.name}].{state}",
                f"{part.name} and {name} interpenetrate by {task.length_text(depth)} (measured), more"
                f" than the {task.length_text(allowed)} allowed (contact_tolerance_m / overlaps)",
                ErrorCode.COLLISION_IN_INPUT,
            )


def _check_workspace(task: Task, state: str) -> None:
    lower, upper = task.workspace
    for part in task.parts:
        position = getattr(part, state)[:3, 3]
        if np.any(position < lower) or np.any(position > upper):
            raise TaskFileError(
                task.file_for(f"parts[{part.name}].{state}"),
                f"parts[{part.name}].{state}",
                f"position {position.round(3).tolist()} outside the workspace ({task.file_for('workspace')})",
                ErrorCode.INVALID_POSE,
            )
