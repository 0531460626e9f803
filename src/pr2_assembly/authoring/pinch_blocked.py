"""A moving part that no pinch reaches at any placement of the assembly (make_task's reach).

The placement search's pinch holds, flush holds and pushes are all made of the part's pinch
proposals (:func:`.grasp_holds.all_proposals`, :func:`.grasp_holds.flush_proposals`), and each
one fails when the open gripper at the grasp hits a part placed before it: at the goal, and at
each release short of it (:mod:`.push_release`: 1 to 8 cm back along the insertion, with the
parts the disassembly puts in before it). Those parts lie where they lie relative to it at
every yaw and position of the assembly, and the work surface and the parts laid out only add
to what a gripper must miss. So when every proposal's gripper hits them at the goal and at
every release, the pinch pass fails at every placement, and :func:`.assembly_placement.
place_assembly` may skip it, and the squeeze pass tries no pinch, flush hold or push
for such a part. A life-size desk leg is such a part: the jaws fit round its
thread alone, which is inside the desk top at the goal and at each release. Poses are 4x4
world arrays; units m.
"""

from __future__ import annotations

import numpy as np

from pr2_assembly.authoring.grasp_holds import all_proposals, flush_proposals
from pr2_assembly.authoring.progress import current
from pr2_assembly.authoring.push_release import MAX_RELEASE_M, RELEASE_STEP_M, insertion
from pr2_assembly.authoring.reach_checks import Obstruction
from pr2_assembly.model.task import Push
from pr2_assembly.robot.gripper import open_width

AT_GOAL = "at its goal (no removal direction to let it go short along)"
AT_RELEASES = f"at its goal and at every release up to {MAX_RELEASE_M * 100:.0f} cm short"


def blocked_parts(parts: dict, base: str, goals: dict, reach, removals, placed) -> dict[str, str]:
    """The moving parts (not ``base``) with pinch proposals, every one of which leaves the
    open gripper in a part placed before it at its goal and at every release (module doc):
    name -> where (:data:`AT_GOAL` when it has no removal direction, so no release is tried,
    else :data:`AT_RELEASES`), in the order of ``parts``.

    ``goals``: the goals of one placement (name -> 4x4; any placement: the parts move
    together); ``removals``: the callable giving the removal directions (name -> (3,), the
    assembly as in ``goals``), asked only once a part is blocked at its goal (None: no push, as
    in the placement search); ``placed(name, before)``: the (mesh, pose) bodies placed before
    ``name`` at the goals, by height (``before`` None) or by the disassembly (a tuple of names).
    """
    progress, directions, found = current(), None, {}
    for name, part in parts.items():
        if name == base:
            continue
        progress.beat(f"part {name}: pinch grasps against the assembly")
        at_goal = placed(name, None)
        grasps = all_proposals(part)
        if not grasps or not _all_hit(reach, grasps, goals[name], at_goal):
            continue
        grasps = (*grasps, *flush_proposals(part))  # asked only here: ray-traced, seconds
        if not _all_hit(reach, grasps, goals[name], at_goal):
            continue
        directions = removals() if directions is None and removals else directions or {}
        if name not in directions:
            found[name] = AT_GOAL
            continue
        along = insertion(directions[name])
        names = list(directions)  # in the order of removal: the later ones go in before it
        bodies = placed(name, tuple(names[names.index(name) + 1 :]))
        steps = range(1, round(MAX_RELEASE_M / RELEASE_STEP_M) + 1)
        releases = [Push(along, k * RELEASE_STEP_M).release(goals[name]) for k in steps]
        if all(_all_hit(reach, grasps, pose, bodies) for pose in releases):
            found[name] = AT_RELEASES
    return found


def _all_hit(reach, grasps, pose: np.ndarray, bodies: list) -> bool:
    """Every grasp's open gripper at ``pose`` (the part's) hits ``bodies`` [(mesh, 4x4), ...]."""
    if not bodies:
        return False
    obstruction = Obstruction.of(bodies)
    return all(obstruction.hits(reach._gripper_objects(pose @ g.tool_in_part, open_width(g))) for g in grasps)
