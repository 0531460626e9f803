"""The assembled model's goal poses at one placement on the work surface, and what stands at
them when a part goes in (bottom-up, or by a disassembly's order): the obstruction each goal's
holds must miss. Split from :mod:`.assembly_placement`, which searches the placements.
"""

from __future__ import annotations

import numpy as np

from pr2_assembly.authoring.reach_checks import Obstruction
from pr2_assembly.authoring.task_layout import Surface, footprint

DEFAULT_TOLERANCE_M = 1e-3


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
    kept, parts: dict, goals: dict, name: str, tolerance: float, lows=None, named=False, before=None
) -> Obstruction:
    """The surface's obstacles and the assembly's parts placed before ``name`` at their goals
    (``named``: each body named, for an error that says what a gripper hits).

    Built bottom-up, a part is placed after those that reach lower than it does (or as low): the
    base, the legs beside a leg; a foot on a column comes after the column, so it is left out.
    ``lows``: each part's lowest z at its goal (name -> m), when the caller measured them already.
    ``before``: the parts placed before it when an assembly order says so (a part pushed home
    goes in by the order of the disassembly its push direction comes from).
    """
    before = placed_before(parts, goals, name, tolerance, lows, before)
    bodies = goal_bodies(kept, parts, goals, name, tolerance, lows, before)
    return Obstruction.of(bodies, [o.name for o in kept] + before if named else ())


def placed_before(parts: dict, goals: dict, name: str, tolerance: float, lows=None, before=None) -> list[str]:
    """The assembly's parts placed before ``name`` (see :func:`goal_obstruction`)."""
    if before is not None:
        return [n for n in parts if n in before]
    low = lows or goal_lows(parts, goals)
    return [n for n in parts if n != name and low[n] <= low[name] + tolerance]


def built_before(parts: dict, goals: dict, name: str, lows=None, build=None) -> tuple | None:
    """The parts that may stand when ``name`` goes in: those lower than it (:func:`placed_before`)
    and those the disassembly ``build`` (:class:`.assembly_placement._Insertions`) puts in
    before it (a top slid in over the doors); None (lower ones alone) without ``build`` or a
    removal for ``name`` in it.

    Both count, not one order: ``build`` is make_task's disassembly (its base taken out last),
    which the task planner's own need not repeat, so a lower part the build puts in after
    ``name`` is kept too (a higher door's obstruction holds the lower top, and the top's the
    doors)."""
    if build is None or name not in build:
        return None
    lower, ahead = placed_before(parts, goals, name, DEFAULT_TOLERANCE_M, lows), build.before(name)
    return tuple(n for n in parts if n in lower or n in ahead)


def goal_bodies(kept, parts: dict, goals: dict, name: str, tolerance: float, lows=None, before=None) -> list:
    """[(trimesh, (4, 4)), ...] of :func:`goal_obstruction`: what ``name`` may hit or rest on."""
    before = placed_before(parts, goals, name, tolerance, lows, before)
    return [(o.mesh, o.pose) for o in kept] + [(parts[n].mesh, goals[n]) for n in before]


def goal_lows(parts: dict, goals: dict) -> dict:
    """Each part's lowest z (m) at its goal (name -> float)."""
    return {n: footprint(parts[n].mesh, goals[n])[2] for n in parts}
