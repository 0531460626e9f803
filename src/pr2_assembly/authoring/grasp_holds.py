"""Which grasps hold a part through its carry: one arm's, or a right/left pair when none does.

A hold is kept when the arm planner's grasp-load model (:mod:`pr2_assembly.arm_planning`, with
its margin) says it holds the part at every orientation of the carry from the pick to the goal
(:func:`.carry_sweep.carry_poses`): a grasp on the top edge of a board standing on its edge
carries no torque there, but once the board lies flat at its goal the same grasp is at the front
edge with the weight 10 cm out, and slips. A part that no single grasp holds (a wide or heavy
panel, as the paper's board slid out of one hand) gets two-arm pairs: two grasps along one edge
or on opposite sides (a tray carried by its sides), :data:`PAIR_SPAN_M` apart, the right hand on
the robot's right at the pick and at the goal (the arms do not cross), held as the arm planner's
lever-rule model says. Poses are 4x4 world arrays; units m.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pr2_assembly.arm_planning import one_arm_can_hold, pair_can_hold, propose_grasps
from pr2_assembly.authoring.carry_sweep import carry_poses
from pr2_assembly.authoring.progress import current
from pr2_assembly.model import Grasp, Part, work_clock
from pr2_assembly.model.frames import ARMS
from pr2_assembly.model.ordering import banded, quantised

MAX_GRASPS = 10  # single grasps tried at each pose, best ranked first
MAX_PROPOSALS = 400  # all distinct proposals: they are re-ranked per pose
PAIR_POOL = 60  # best-ranked proposals that pairs are made from
MAX_PAIRS = 6  # pairs tried at each pose
PAIR_SPAN_M = (0.15, 0.45)  # tool points apart: the arm planner's automatic pairs start at 0.15 m
BALANCE_STEP_M = 0.02  # pairs whose midpoints lie this near the centre of mass rank alike
PARALLEL_COS = 0.95  # both hands approach along one edge, or towards each other
# mesh content -> proposals (identical legs share them; the grasps stay alive)
_PROPOSALS = work_clock.memo("grasp_holds.proposals")
_FLUSH = work_clock.memo("grasp_holds.flush")  # mesh content -> flush proposals (see flush_proposals)
_HELD = work_clock.memo("grasp_holds.held")


@dataclass(frozen=True, eq=False)
class Hold:
    """One arm's grasp ``((side, grasp),)``, or two: ``(("right", g), ("left", h))``;
    ``squeeze``: the two are closed grippers pressing opposite faces (:mod:`.squeeze_holds`)."""

    grasps: tuple
    squeeze: bool = False

    @property
    def sides(self) -> tuple[str, ...]:
        return tuple(side for side, _ in self.grasps)

    @property
    def is_pair(self) -> bool:
        return len(self.grasps) == 2


def all_proposals(part: Part) -> tuple[Grasp, ...]:
    """Every distinct proposal on the part's mesh (part frame), computed once a part.

    Which grasps exist does not depend on how the part lies, only their ranking does, so the
    (slow, ray-traced) proposals are made once and re-ranked per pose.
    """
    key = _mesh_key(part.mesh)
    if key not in _PROPOSALS:
        beat = current().beat  # make_task's heartbeat and time limit: seconds on a fine mesh
        _PROPOSALS[key] = propose_grasps(part.mesh, max_grasps=MAX_PROPOSALS, seed=0, heartbeat=beat)
    return _PROPOSALS[key]


def flush_proposals(part: Part) -> tuple[Grasp, ...]:
    """The flush variants of the part's proposals (part frame), computed once a part: the tool
    point slid back along the approach until the padded fingertips end at the part's far face
    under the jaws (:mod:`pr2_assembly.arm_planning.flush_grasps`; a nut held from outside
    along its bolt, clear of the part it is screwed against). Asked only for a goal that no
    usual hold reaches, so a part one of those reaches keeps its holds."""
    key = _mesh_key(part.mesh)
    if key not in _FLUSH:
        all_proposals(part)  # the flush variants reuse its surface samples
        beat = current().beat
        _FLUSH[key] = propose_grasps(part.mesh, max_grasps=MAX_PROPOSALS, seed=0, heartbeat=beat, flush=True)
    return _FLUSH[key]


def carry_rotations(pick: np.ndarray, goal: np.ndarray | None) -> np.ndarray:
    """World rotations (M, 3, 3) of the part along its carry (the pick's alone without a goal)."""
    if goal is None:
        return pick[None, :3, :3]
    return carry_poses(pick, goal)[:, :3, :3]


def single_grasps(
    part: Part, pick: np.ndarray, goal: np.ndarray | None = None, limit: int | None = MAX_GRASPS, flush=False
) -> tuple[Grasp, ...]:
    """The best ``limit`` proposals (None: all; ``flush``: of :func:`flush_proposals`) ranked at
    ``pick`` that one gripper holds all along the carry to ``goal`` (ranked as the arm planner
    ranks: from above first, then nearest the centre of mass)."""
    rotations = carry_rotations(pick, goal)
    ranked = _ranked(part, pick, flush)[:limit]
    progress, held = current(), []  # a grasp-load verdict probes the contact patch: seconds
    for k, grasp in enumerate(ranked):
        progress.beat(f"grasp load {k + 1}/{len(ranked)}")
        if _held(part, (grasp,), rotations):
            held.append(grasp)
    return tuple(held)


def pair_grasps(part: Part, pick: np.ndarray, goal, torso_inv: np.ndarray) -> list[tuple[Grasp, Grasp]]:
    """Up to :data:`MAX_PAIRS` (right, left) grasp pairs that hold the part along the carry.

    Made from the :data:`PAIR_POOL` best proposals at ``pick``: same or opposite approach, tool
    points :data:`PAIR_SPAN_M` apart, the right one at lower y in the torso frame at both ends; best
    first by how near their midpoint is to the centre of mass (:data:`BALANCE_STEP_M` steps: a
    pair on opposite sides through it shares the weight and no torque), then by their ranks.
    """
    rotations = carry_rotations(pick, goal)
    pool = _ranked(part, pick)[:PAIR_POOL]
    com = np.asarray(part.mesh.convex_hull.center_mass)
    ends = [pick] if goal is None else [pick, goal]
    scored = []
    for i, a in enumerate(pool):
        for j in range(i + 1, len(pool)):
            pair = _right_left(a, pool[j], ends, torso_inv)
            if pair is None:
                continue
            middle = (pair[0].tool_in_part[:3, 3] + pair[1].tool_in_part[:3, 3]) / 2
            scored.append((banded(np.linalg.norm(middle - com), BALANCE_STEP_M), i + j, i, pair))
    scored.sort(key=lambda item: item[:3])
    pairs, progress = [], current()
    for *_key, pair in scored:
        progress.beat(f"pair load {len(pairs) + 1}")
        if _held(part, pair, rotations):
            pairs.append(pair)
            if len(pairs) == MAX_PAIRS:
                break
    return pairs


def single_holds(
    part: Part, pick: np.ndarray, goal=None, limit: int | None = MAX_GRASPS, flush=False
) -> list[Hold]:
    """Each grasp of :func:`single_grasps` for either arm."""
    return [Hold(((side, g),)) for g in single_grasps(part, pick, goal, limit, flush) for side in ARMS]


def pair_holds(part: Part, pick: np.ndarray, goal, torso_inv: np.ndarray) -> list[Hold]:
    """The pairs of :func:`pair_grasps` as holds."""
    return [Hold((("right", r), ("left", left))) for r, left in pair_grasps(part, pick, goal, torso_inv)]


def holds_at(part: Part, pose: np.ndarray, torso_inv: np.ndarray) -> list[Hold]:
    """Holds at one pose: the single ones if any grasp holds the part there, else pairs."""
    return single_holds(part, pose) or pair_holds(part, pose, None, torso_inv)


def _right_left(a: Grasp, b: Grasp, ends, torso_inv: np.ndarray) -> tuple[Grasp, Grasp] | None:
    """``(right, left)`` of two grasps that can be a pair at every pose of ``ends``, or None."""
    if abs(a.tool_in_part[:3, 0] @ b.tool_in_part[:3, 0]) < PARALLEL_COS:
        return None  # neither along one edge nor across the part (a tray carried by its sides)
    span = float(np.linalg.norm(a.tool_in_part[:3, 3] - b.tool_in_part[:3, 3]))
    if not PAIR_SPAN_M[0] <= span <= PAIR_SPAN_M[1]:
        return None
    y = [quantised((torso_inv @ pose @ g.tool_in_part)[1, 3]) for pose in ends for g in (a, b)]
    a_right = [ya < yb for ya, yb in zip(y[0::2], y[1::2])]
    if all(a_right):
        return a, b
    if not any(a_right):
        return b, a
    return None  # the hands would cross between the pick and the goal


def _ranked(part: Part, pose: np.ndarray, flush: bool = False) -> list[Grasp]:
    down = pose[:3, :3].T @ np.array([0.0, 0.0, -1.0])
    com = np.asarray(part.mesh.convex_hull.center_mass)

    def score(grasp: Grasp) -> int:  # ties keep the proposals' (canonical) order
        tool = grasp.tool_in_part
        return quantised(-(tool[:3, 0] @ down) + 2.0 * float(np.linalg.norm(tool[:3, 3] - com)))

    return sorted(flush_proposals(part) if flush else all_proposals(part), key=score)


def _held(part: Part, grasps: tuple, rotations: np.ndarray) -> bool:
    """The grasp-load verdict for one grasp or a (right, left) pair (memoized: parts repeat)."""
    key = (_mesh_key(part.mesh), round(part.mass, 6), *map(id, grasps), np.round(rotations, 6).tobytes())
    if key not in _HELD:
        if len(grasps) == 1:
            _HELD[key] = one_arm_can_hold(part, grasps[0], rotations)
        else:
            _HELD[key] = pair_can_hold(part, dict(zip(("right", "left"), grasps)), rotations)
    return _HELD[key]


def _mesh_key(mesh) -> tuple:
    return (hash(mesh), len(mesh.vertices), len(mesh.faces))
