"""Pushing a part home: the closed gripper behind a part let go short of its goal.

A part that no grasp holds at its goal (a door in its grooves, a drawer inside its box) is let
go where it is still clear of its neighbours, ``distance_m`` back along its insertion direction
(:class:`pr2_assembly.model.task.Push`), and pushed home along that direction by the closed
fingertips on its rear face: the face farthest back along the direction, at the point of it
nearest the line through the part's centre along the direction (the push passes as near its
centre as the face allows, so it turns the part least). The tool frame's x (the approach) is the
direction, so the fingertips lead and the wrist trails; four rolls about it are offered (which
one an arm reaches depends on the arm). While pushed, the part moves rigidly with the tool, so
the push is a carry whose "grasp" is the fingertips' pose on the rear face
(:func:`push_grasp`) with the fingers closed. Poses are 4x4 (world unless named); units m, rad.
"""

from __future__ import annotations

import numpy as np

from pr2_assembly.arm_planning.arm_types import CARTESIAN_STEP_M, DEFAULT_MAX_JOINT_STEP_RAD
from pr2_assembly.arm_planning.ik_follow import PathCheck, _follow_one, first_solutions
from pr2_assembly.model import Grasp

FINGERTIP_M = 0.0283
"""The closed fingertips' front face along tool x (measured on the simulator's unpadded
gripper primitives, :func:`pr2_assembly.robot.arm_collision.gripper_shapes_in_tool` at gap 0)."""
PUSH_GAP_M = 0.005
"""The fingertips start this far behind the rear face: the arm's tracking error must not shove
the part before the push starts."""
OVERTRAVEL_M = 0.0
"""How far past the rear face's goal the fingertips go. The arm's controller lags its plan by
millimetres at the end of the push (the drawer ends 5 mm short); 4 mm more drove the part into
its box until ODE's solver failed, so none."""
REAR_BAND_M = 0.003
"""Vertices this close to the rearmost one along the direction make the rear face."""
PRE_PUSH_M = 0.05
"""The push's approach starts this far behind its first pose (back along the direction)."""
ROLLS_RAD = (0.0, np.pi / 2, np.pi, -np.pi / 2)
HIGH_INSET_M = 0.008
"""A raised push holds the fingertips' centre at least this far below the rear face's top."""
LIFTS_M = (0.0, 0.005, 0.01, 0.015, 0.02, 0.03, np.inf)
"""How far above the centre line a horizontal push is tried, lowest first (a part low on the
surface, whose centre line leaves no room for the fingers above the surface, is pushed as low
as they fit: pushed high, it tips over its front edge); ``inf``: at the rear face's top."""
PITCHES_RAD = (np.radians(30.0), np.radians(50.0))
"""Downward tilts of the tool (from the push direction toward the floor) tried after the level
pushes, at the rear face's top: the palm of a level gripper behind a part low on the surface
hits the surface unless the part lies at its edge."""
PUSHERS = tuple((roll, lift, 0.0) for lift in LIFTS_M for roll in ROLLS_RAD) + tuple(
    (roll, np.inf, pitch) for pitch in PITCHES_RAD for roll in ROLLS_RAD
)
"""(roll, lift, pitch) of the pushes tried, in order."""
ABOVE_TOP_M = (0.004, 0.006, 0.008)
"""How far above the rear face's top the fingertips' centre is held by a level push at the top
edge (the fingertips, 20 mm tall, still cover the face's upper 2 to 6 mm): a part let go flush
with a neighbour's face (a door ending flush with its body's end wall, its rear face 12.5 mm
tall, the wall's top a few mm above the door's underside) is pushed home by fingertips above
that neighbour, whose padding, 5 mm round them, meets the wall at any height on the face."""
EDGE_PUSHERS = tuple((roll, np.inf, 0.0, -above) for above in ABOVE_TOP_M for roll in ROLLS_RAD)
"""(roll, lift, pitch, inset) of the pushes at the rear face's top edge, tried after
:data:`PUSHERS` by the push home (make_task's release and the arm planner): negative insets."""
HOME_PUSHERS = PUSHERS + EDGE_PUSHERS
"""The pushes a part let go short of its goal is pushed home by, in order."""


def rear_point(vertices: np.ndarray, centre: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """The point (3,) the fingertips push: where the line through ``centre`` along
    ``direction`` (3,) meets the rearmost plane of ``vertices`` (N, 3), kept inside the rear
    face's rectangle (the extent, across the direction, of the vertices within
    :data:`REAR_BAND_M` of that plane); all in one frame."""
    rear = _rear_face(vertices, direction)
    across = tool_frame(direction, 0.0)[:, 1:]  # (3, 2): the two axes across the direction
    inside = np.clip(centre @ across, (rear @ across).min(axis=0), (rear @ across).max(axis=0))
    return float((vertices @ direction).min()) * direction + across @ inside


def tool_frame(direction: np.ndarray, roll: float) -> np.ndarray:
    """A rotation (3, 3) whose x is ``direction``, rolled by ``roll`` (rad) from the frame whose
    z is world up projected across the direction (world x for a vertical direction)."""
    x = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
    up = np.array([0.0, 0.0, 1.0]) if abs(x[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    z = up - (up @ x) * x
    z /= np.linalg.norm(z)
    y = np.cross(z, x)
    c, s = np.cos(roll), np.sin(roll)
    return np.column_stack([x, c * y + s * z, -s * y + c * z])


def push_grasp(
    part,
    goal: np.ndarray,
    direction: np.ndarray,
    roll: float,
    lift: float = 0.0,
    pitch: float = 0.0,
    inset: float = HIGH_INSET_M,
) -> Grasp:
    """The fingertips' tool pose on ``part``'s rear face (part frame; the fingertips touching
    it) for a push along ``direction`` (world, at ``goal``), as a closed (width 0)
    :class:`Grasp` named by the roll; ``lift`` (m): a horizontal push that far above the
    centre, at most ``inset`` (m, default :data:`HIGH_INSET_M`) below the rear face's top;
    ``pitch`` (rad): the tool tilted down from the direction by that much (the fingertips still
    move along it)."""
    local = goal[:3, :3].T @ np.asarray(direction, dtype=float)
    centre = np.asarray(part.mesh.center_mass, dtype=float)
    above = np.zeros(3)  # a negative inset: the fingertips' centre that far above the face's top
    if lift > 0.0:
        up = goal[:3, :3].T @ np.array([0.0, 0.0, 1.0])  # world up in the part frame
        across = up - (up @ local) * local
        if np.linalg.norm(across) > 1e-6:  # a horizontal push: its centre line raised to the top
            across /= np.linalg.norm(across)
            top = float(np.max(_rear_face(np.asarray(part.mesh.vertices), local) @ across))
            height = min(centre @ across + lift, top - inset)
            centre = centre + (min(height, top) - centre @ across) * across
            above = max(height - top, 0.0) * across
    frame = _tilted(np.asarray(direction, dtype=float), pitch) @ tool_frame(direction, roll)
    tool = np.eye(4)
    tool[:3, :3] = goal[:3, :3].T @ frame
    tool[:3, 3] = rear_point(np.asarray(part.mesh.vertices), centre, local) + above
    tool[:3, 3] -= FINGERTIP_M * tool[:3, 0]
    raised = f"_up{'top' if np.isinf(lift) else round(lift * 1000)}" if lift > 0.0 else ""
    tilted = f"_down{round(np.degrees(pitch))}" if pitch else ""
    edge = f"_inset{round(inset * 1000)}" if inset != HIGH_INSET_M else ""  # negative: above the top
    return Grasp(f"push_{round(np.degrees(roll))}{raised}{tilted}{edge}", "any", tool, 0.0)


def _tilted(direction: np.ndarray, pitch: float) -> np.ndarray:
    """The rotation (3, 3) that tips ``direction`` down toward the floor by ``pitch`` (rad),
    about the horizontal axis across it (identity for a vertical direction or no pitch)."""
    axis = np.cross([0.0, 0.0, 1.0], direction)
    if not pitch or np.linalg.norm(axis) < 1e-6:
        return np.eye(3)
    k = axis / np.linalg.norm(axis)
    cross = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(pitch) * cross + (1.0 - np.cos(pitch)) * cross @ cross


def _rear_face(vertices: np.ndarray, direction: np.ndarray) -> np.ndarray:
    along = vertices @ direction
    return vertices[along <= along.min() + REAR_BAND_M]


def push_poses(push, goal: np.ndarray) -> np.ndarray:
    """Part poses (N, 4, 4) along the push, from the release to the goal and
    :data:`OVERTRAVEL_M` past it, every :data:`CARTESIAN_STEP_M` or finer (the fingertips' gap
    is closed on the way: the first :data:`PUSH_GAP_M` the tool moves alone)."""
    length = push.distance_m + PUSH_GAP_M + OVERTRAVEL_M
    count = max(2, int(np.ceil(length / CARTESIAN_STEP_M)) + 1)
    start = push.release(goal)
    start[:3, 3] -= PUSH_GAP_M * push.direction  # the tool 5 mm behind: the part as if there
    poses = np.repeat(start[None], count, axis=0)
    travel = np.linspace(0.0, length, count)
    poses[:, :3, 3] = start[:3, 3] + np.outer(travel, push.direction)
    return poses


def follow_tools(kin, targets: np.ndarray, current=None) -> PathCheck:
    """IK along tool poses (N, 4, 4, torso frame) for one arm with the arm planner's continuity
    (nearest branch, joint steps within its bound, joint limits), from its first solutions at
    the first pose (``current``: the configuration before, default HOME)."""
    starts = first_solutions(kin, targets[0], current)
    best = PathCheck(False, 0, f"{kin.side} arm: no IK solution at the first pose")
    for start in starts:
        result = _follow_one(kin, targets, start, DEFAULT_MAX_JOINT_STEP_RAD)
        if result.success:
            return result
        best = result if result.fail_index > best.fail_index else best
    return best


def tool_line(start: np.ndarray, end: np.ndarray, step: float = CARTESIAN_STEP_M) -> np.ndarray:
    """Tool poses (N, 4, 4) on the straight line (same rotation) from ``start`` to ``end``."""
    count = max(2, int(np.ceil(np.linalg.norm(end[:3, 3] - start[:3, 3]) / step)) + 1)
    poses = np.repeat(start[None], count, axis=0)
    poses[:, :3, 3] = np.linspace(start[:3, 3], end[:3, 3], count)
    return poses
