"""Repair of a part path where the carrying arm cannot follow it: a bridge in joint space.

The SE(3) transfer only keeps the wrist inside the arm's reach; along it the IK may still have
to jump between branches or lose the wrist orientation. The arm follows the path forward from
its first solutions as far as it can, and backward from the target as far as it can; between a
configuration on the forward track and one on the backward track (a few poses inside each, and
never inside the straight lines) a joint-space path is planned (RRTConnect, simplified). Along
it every state is a configuration and every motion is continuous, so the repaired path passes
the exact IK check by construction (up to its re-interpolation in SE(3), which is checked).

The validity callback computes the part pose by FK and asks ``free(q, pose)`` (the caller's
part collision query; the arm itself is checked afterwards, with the whole path, since the
arm's collision checks would make the joint-space search several times slower). OMPL
works on joint angles scaled by lever arms (m per rad: the largest distance of a part point from
each joint axis), so its motion resolution bounds the motion of every point of the part.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from pr2_assembly.arm_planning import kinematics, longest_track
from pr2_assembly.model import work_clock
from pr2_assembly.model.geometry import densify, invert
from pr2_assembly.object_planning import se3_planning
from pr2_assembly.robot.gripper import torso_pose

TOOL_LEVERS_M = np.array([1.001, 0.901, 0.501, 0.501, 0.18, 0.18, 0.0])
"""Largest distance of the tool point from each joint axis (shoulder pan ... wrist roll), m."""
POSE_STEP_M = 0.01
POSE_STEP_RAD = math.radians(2.0)
BRIDGE_SLACK = 8
"""The bridge starts and ends this many path poses inside the followed tracks (room to move)."""


def _levers(part, grasp) -> np.ndarray:
    """Lever arm (m) of every joint over the held part: tool lever + part extent from the tool."""
    points = np.asarray(part.mesh.vertices) - grasp.tool_in_part[:3, 3]
    return TOOL_LEVERS_M + float(np.max(np.linalg.norm(points, axis=1)))


def _unwrapped(q: np.ndarray, reference: np.ndarray, continuous: np.ndarray) -> np.ndarray:
    out = q.copy()
    out[continuous] += 2.0 * math.pi * np.round((reference - q) / (2.0 * math.pi))[continuous]
    return out


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def tool_pose(geometry, q) -> np.ndarray:
    """Tool pose (4, 4) in torso_lift_link for ``q`` (7,): the chain of :class:`ArmGeometry`
    (pan z, lift y, roll x, elbow y, forearm roll x, wrist flex y, wrist roll x; offsets along x),
    twice as fast as the general tree FK, which it matches to rounding."""
    rotation = _rz(q[0])
    point = geometry.shoulder + geometry.lift_offset * rotation[:, 0]
    for (j, k), length in zip(
        ((1, 2), (3, 4), (5, 6)), (geometry.upper_arm, geometry.forearm, geometry.tool_offset)
    ):
        rotation = rotation @ _ry(q[j]) @ _rx(q[k])
        point = point + length * rotation[:, 0]
    pose = np.eye(4)
    pose[:3, :3], pose[:3, 3] = rotation, point
    return pose


class _PartByFK:
    """Joint vector (7,) -> the held part's world pose (4, 4)."""

    def __init__(self, task, kin, grasp):
        self.geometry = kin.geometry
        self.torso = torso_pose(task)
        self.part_in_tool = invert(grasp.tool_in_part)

    def __call__(self, q: np.ndarray) -> np.ndarray:
        return self.torso @ tool_pose(self.geometry, q) @ self.part_in_tool


def _space(lower, upper):
    from ompl import base

    space = base.RealVectorStateSpace(7)
    bounds = base.RealVectorBounds(7)
    for i in range(7):
        bounds.setLow(i, float(lower[i]))
        bounds.setHigh(i, float(upper[i]))
    space.setBounds(bounds)
    return space


def _bounds(kin, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    lower, upper = kin.lower.copy(), kin.upper.copy()
    free = kin.continuous
    lower[free] = np.minimum(a, b)[free] - math.pi
    upper[free] = np.maximum(a, b)[free] + math.pi
    return np.minimum(lower, np.minimum(a, b)), np.maximum(upper, np.maximum(a, b))


def _solve(free, levers, kin, ends, budget_s: float, step_m: float) -> list[np.ndarray] | None:
    """RRTConnect between two configurations in lever-scaled joint space; simplified path (M, 7).

    ``budget_s`` is work seconds (:mod:`pr2_assembly.model.work_clock`): the search and its
    simplification (a quarter of it, at least 0.05 s) stop on a check count, not a wall time.
    """
    from ompl import geometric

    lower, upper = _bounds(kin, *ends)
    space = _space(lower * levers, upper * levers)
    setup = geometric.SimpleSetup(space)
    unscale = 1.0 / np.where(levers > 0, levers, 1.0)

    def valid(s) -> bool:
        work_clock.tick()
        return bool(free(np.array([s[i] for i in range(7)]) * unscale))

    setup.setStateValidityChecker(valid)
    # part motion <= sum_j lever_j |dq_j| <= sqrt(7) * (Euclidean step in scaled space)
    setup.getSpaceInformation().setStateValidityCheckingResolution(
        step_m / math.sqrt(7.0) / space.getMaximumExtent()
    )
    states = []
    for q in ends:
        state = space.allocState()
        for i in range(7):
            state[i] = float(q[i] * levers[i])
        states.append(state)
    setup.setStartAndGoalStates(states[0], states[1])
    setup.setPlanner(geometric.RRTConnect(setup.getSpaceInformation()))
    if not (work_clock.solve(setup, budget_s) and setup.haveExactSolutionPath()):
        return None
    setup.simplifySolution(work_clock.until(work_clock.deadline(max(0.05, 0.25 * budget_s))))
    work_clock.check_wall()
    path = setup.getSolutionPath()
    return [np.array([path.getState(k)[i] for i in range(7)]) * unscale for k in range(path.getStateCount())]


def _part_poses(part_at, joints: list[np.ndarray], levers: np.ndarray, step_m: float) -> list[np.ndarray]:
    """Part poses along the joint path, no part point moving more than ``step_m`` between two."""
    poses = [part_at(joints[0])]
    for a, b in itertools.pairwise(joints):
        n = max(1, math.ceil(float(np.sum(levers * np.abs(b - a))) / step_m))
        poses.extend(part_at(a + (b - a) * (k / n)) for k in range(1, n + 1))
    return poses


def _bridge_ends(tracks, phases: list, slack: int) -> tuple[int, int] | None:
    """Path indices (a, b), a <= b, between which the bridge runs; None if the lines fail."""
    forward, backward = tracks
    n, first = len(phases), phases.index("transfer") - 1  # lift-off: the last depart pose
    last = n - phases[::-1].index("transfer")  # pre-insertion: the first insert pose
    reached, from_end = len(forward) - 1, n - len(backward)  # last / first index with a config
    if reached < first or from_end > last:
        return None
    a = max(first, min(reached, from_end) - slack)
    return a, max(a, min(last, max(reached, from_end) + slack))


@work_clock.one_search_at_a_time
def repair(task, part, poses: list, phases: list, side: str, grasp, free, settings: tuple, arms=None):
    """``(poses, phases)`` with the stretch the arm cannot follow replaced by a bridge; or None.

    Parameters
    ----------
    poses, phases : list
        The part path (4, 4) world poses and their phase labels (depart / transfer / insert).
    side, grasp
        The carrying arm and its grasp.
    free : callable
        ``free(q (7,), part pose (4, 4)) -> bool``: the part and the arm touch nothing.
    settings : (float, int, float)
        Wall-time cap (s) of the OMPL query, OMPL's seed, and the largest motion (m) of any
        part point between two collision checks.
    arms : tuple, optional
        The arm's configuration before the step (the arm planner's first IK seed; default HOME)
        and the configurations at the target to follow the path back from (default: the first
        solutions there).
    """
    current, ends = arms or (None, None)
    budget_s, seed, step_m = settings
    if "transfer" not in phases:
        return None
    kin = kinematics()[side]
    forward = longest_track(task, poses, side, grasp, current)
    backward = longest_track(task, poses[::-1], side, grasp, starts=ends)[::-1]
    ends = _bridge_ends((forward, backward), phases, BRIDGE_SLACK)
    if ends is None:
        return None
    a, b = ends
    q_a = forward[a]
    q_b = _unwrapped(backward[b - (len(poses) - len(backward))], q_a, kin.continuous)
    part_at, levers = _PartByFK(task, kin, grasp), _levers(part, grasp)

    def valid(q: np.ndarray) -> bool:
        return free(q, part_at(q))

    se3_planning.seed_ompl(seed)
    joints = _solve(valid, levers, kin, (q_a, q_b), budget_s, step_m)
    if joints is None:
        return None
    bridge = densify(_part_poses(part_at, joints, levers, step_m), POSE_STEP_M, POSE_STEP_RAD)[1:-1]
    return (
        list(poses[: a + 1]) + bridge + list(poses[b:]),
        list(phases[: a + 1]) + ["transfer"] * len(bridge) + list(phases[b:]),
    )
