"""The reference of ``bench msl``: plain OMPL SE(3) RRTConnect with a python-fcl mesh-vs-mesh check.

What a user would write from OMPL's Python demos: an ``SE3StateSpace`` with the task's bounds, a
plain Python callable as the validity checker (``fcl.collide`` of the body's triangles against
the obstacles' triangles, both ``BVHModel``), ``solve`` with a time budget, no simplification.

Fair to the project's planner: the same planner (RRTConnect), the same metric (rotation weighed
by twice the body's radius, :func:`pr2_assembly.object_planning.make_space`) and the same check
resolution, the task's step for the largest motion of any body point
(:func:`pr2_assembly.object_planning.resolution_fraction`; OMPL 2.0's SE(3) motion check splits
translation and rotation by the fraction alone, the subspace weight does not enter it).
"""

from __future__ import annotations

import time

import fcl
import numpy as np

from pr2_assembly.object_planning import make_space, quat_matrix, resolution_fraction


def _bvh(mesh, pose: np.ndarray) -> fcl.CollisionObject:
    model = fcl.BVHModel()
    vertices = np.asarray(mesh.vertices) @ pose[:3, :3].T + pose[:3, 3]
    model.beginModel(len(vertices), len(mesh.faces))
    model.addSubModel(vertices, np.asarray(mesh.faces))
    model.endModel()
    return fcl.CollisionObject(model, fcl.Transform())


def _state(space, pose: np.ndarray):
    from scipy.spatial.transform import Rotation

    state = space.allocState()
    state.setXYZ(*(float(v) for v in pose[:3, 3]))
    x, y, z, w = Rotation.from_matrix(pose[:3, :3]).as_quat()
    rotation = state.rotation()
    rotation.x, rotation.y, rotation.z, rotation.w = float(x), float(y), float(z), float(w)
    return state


def plan(task, step: float, *, time_budget_s: float, seed: int) -> tuple[bool, float]:
    """Solve the task's first part from its initial to its goal pose: (solved, wall seconds)."""
    from ompl import geometric, util

    began = time.perf_counter()
    util.setLogLevel(util.LOG_NONE)
    util.RNG.setSeed(int(seed) % (2**31 - 2) + 1)
    part = task.parts[0]
    body = _bvh(part.mesh, np.eye(4))
    obstacles = [_bvh(o.mesh, o.pose) for o in task.obstacles]
    request = fcl.CollisionRequest()

    def valid(state) -> bool:
        q = state.rotation()
        body.setTransform(
            fcl.Transform(quat_matrix(q.x, q.y, q.z, q.w), [state.getX(), state.getY(), state.getZ()])
        )
        return not any(fcl.collide(body, o, request, fcl.CollisionResult()) for o in obstacles)

    radius = float(np.max(np.linalg.norm(part.mesh.vertices, axis=1)))
    space = make_space(*task.workspace, rotation_weight=2.0 * radius)
    setup = geometric.SimpleSetup(space)
    setup.setStateValidityChecker(valid)
    setup.getSpaceInformation().setStateValidityCheckingResolution(
        resolution_fraction(*task.workspace, step, radius)
    )
    setup.setStartAndGoalStates(_state(space, part.initial), _state(space, part.goal))
    setup.setPlanner(geometric.RRTConnect(setup.getSpaceInformation()))
    setup.solve(float(time_budget_s))
    solved = bool(setup.haveExactSolutionPath())
    util.setLogLevel(util.LOG_WARN)
    return solved, time.perf_counter() - began
