"""Where the assembled model goes on the work surface: a yaw and a position at which an arm (or
two) reaches every part's goal, built bottom-up, with the open gripper clear of what is already
there (:mod:`.grasp_reach`). When none is found the error names, for the best placement, which
reach check failed (:mod:`.reach_report`).
"""

from __future__ import annotations

import numpy as np

from pr2_assembly.authoring.grasp_holds import all_proposals, holds_at
from pr2_assembly.authoring.grasp_reach import Obstruction
from pr2_assembly.authoring.progress import current
from pr2_assembly.authoring.reach_report import Miss, best_miss, summary_of
from pr2_assembly.authoring.task_layout import (
    YAWS,
    Surface,
    footprint,
    rotation,
)
from pr2_assembly.model.errors import AssemblyError, ErrorCode
from pr2_assembly.model.ordering import quantised

DEFAULT_TOLERANCE_M = 1e-3
ASSEMBLY_STEP_M = 0.02
ASSEMBLY_OFFSETS_Y = (0.0, -0.04, 0.04, -0.08, 0.08)


class PlacementError(AssemblyError):
    """A part cannot be placed in reach (the message names it)."""

    code = ErrorCode.UNREACHABLE


def assembled_goals(sources, turn: np.ndarray, surface: Surface, xy) -> dict:
    """Goal poses (name -> 4x4) of the turned assembly centred at ``xy``, lowest vertex on the top."""
    poses = {s.name: turn @ s.assembled for s in sources}
    corners = [footprint(s.mesh, poses[s.name]) for s in sources]
    lo = np.min([c[0] for c in corners], axis=0)
    hi = np.max([c[1] for c in corners], axis=0)
    shift = np.eye(4)
    shift[:2, 3] = np.asarray(xy, dtype=float) - (lo + hi) / 2
    shift[2, 3] = surface.z - min(c[2] for c in corners)
    return {name: shift @ pose for name, pose in poses.items()}


def goal_obstruction(
    kept, parts: dict, goals: dict, name: str, tolerance: float, lows=None, named=False
) -> Obstruction:
    """The surface's obstacles and the assembly's parts placed before ``name`` at their goals
    (``named``: each body named, for an error that says what a gripper hits).

    Built bottom-up, a part is placed after those that reach lower than it does (or as low): the
    base, the legs beside a leg; a foot on a column comes after the column, so it is left out.
    ``lows``: each part's lowest z at its goal (name -> m), when the caller measured them already.
    """
    low = lows or goal_lows(parts, goals)
    before = [n for n in parts if n != name and low[n] <= low[name] + tolerance]
    bodies = [(o.mesh, o.pose) for o in kept] + [(parts[n].mesh, goals[n]) for n in before]
    return Obstruction.of(bodies, [o.name for o in kept] + before if named else ())


def goal_lows(parts: dict, goals: dict) -> dict:
    """Each part's lowest z (m) at its goal (name -> float)."""
    return {n: footprint(parts[n].mesh, goals[n])[2] for n in parts}


def _reaches_goals(reach, kept, parts, goals, order, proposals: dict):
    """``(name, reached, verdicts)`` of the first part of ``order`` no hold reaches at its goal
    (``reached``: parts of ``order`` reached before it; ``verdicts``: the
    :class:`.grasp_reach.Verdict` of each hold tried, the last the first that works), or None
    when every one is reached.

    ``proposals`` caches each part's holds for one orientation of the assembly (name -> holds):
    one arm's, or two-arm pairs for a part no single grasp holds at its goal.
    """
    lows = goal_lows(parts, goals)  # once a placement, not once a part: N parts, N^2 footprints
    progress = current()
    for reached, name in enumerate(order):
        progress.beat(f"part {name}")
        if name not in proposals:
            proposals[name] = holds_at(parts[name], goals[name], reach.torso_inv)
        obstruction = goal_obstruction(kept, parts, goals, name, DEFAULT_TOLERANCE_M, lows)
        torsos = reach.torsos(goals[name])
        verdicts = []
        for k, hold in enumerate(proposals[name]):  # up to the first that works
            progress.beat(f"part {name}, hold {k + 1}/{len(proposals[name])}")
            verdicts.append(reach.verdict(hold, goals[name], obstruction, torsos))
            if verdicts[-1].works:
                break
        if not verdicts or not verdicts[-1].works:
            return name, reached, verdicts
    return None


def place_assembly(sources, parts, base, turn, surface, kept, reach):
    """Goals (name -> 4x4) of each placement (yaw x position, nearest the middle of reach first)
    where an arm, or two, reaches every part's goal; a generator, best first.

    Raises
    ------
    PlacementError
        When none works: naming the part that was out of reach at most placements, and at the
        best placement (:mod:`.reach_report`) which check failed for each of its holds.
    """
    misses: dict[str, int] = {}
    found, best = False, None
    middle = (0.6, 0.0) if reach.fixed_base else (surface.lower + surface.upper) / 2
    progress = current()
    order = [n for n in parts if n != base]  # the part missed last is tried first (fail first)
    for yaw in YAWS:
        turned, proposals = rotation("z", yaw) @ turn, {}
        progress.stage(f"placing the assembly: yaw {np.degrees(yaw):.0f} deg ({sum(misses.values())} tried)")
        for xy in _assembly_positions(sources, turned, surface, middle):
            progress.tick(f"at x {xy[0]:.2f} y {xy[1]:.2f} m")
            goals = assembled_goals(sources, turned, surface, xy)
            missing = _reaches_goals(reach, kept, parts, goals, order, proposals)
            if missing is None:
                found = True
                yield goals
            else:
                name, reached, verdicts = missing
                misses[name] = misses.get(name, 0) + 1
                best = best_miss(best, Miss(yaw, xy, goals, name, reached, verdicts, proposals[name]))
                order.remove(name)
                order.insert(0, name)
    if found:
        return  # the caller laid out none of the placements it took
    if not misses:
        raise PlacementError(f"the assembly does not fit on {surface.name} at any yaw")
    worst = max(misses, key=misses.get)
    at_goal = goal_obstruction(kept, parts, best.goals, best.part, DEFAULT_TOLERANCE_M, named=True)
    raise PlacementError(
        f"part {worst}: goal out of reach of both arms at every placement of the assembly on "
        f"{surface.name} ({sum(misses.values())} placements tried); "
        + summary_of(best, reach, at_goal, len(all_proposals(parts[best.part])))
    )


def _assembly_positions(sources, turned, surface: Surface, middle) -> list[tuple[float, float]]:
    """Centres where the turned assembly fits on the surface, x nearest ``middle`` first (the
    fixed arm's middle reach, 0.6 m ahead; the surface's centre for a robot that drives)."""
    origin = assembled_goals(sources, turned, surface, (0.0, 0.0))
    corners = [footprint(s.mesh, origin[s.name]) for s in sources]
    half = (np.max([c[1] for c in corners], axis=0) - np.min([c[0] for c in corners], axis=0)) / 2
    xs = np.arange(surface.lower[0] + half[0], surface.upper[0] - half[0], ASSEMBLY_STEP_M)
    xs = sorted(xs, key=lambda x: quantised(abs(x - middle[0])))  # equally near: the lower x first
    found = []
    for x in xs:
        for y in (middle[1] + dy for dy in ASSEMBLY_OFFSETS_Y):
            if surface.holds(np.array([x, y]) - half, np.array([x, y]) + half):
                found.append((float(x), y))
    return found
