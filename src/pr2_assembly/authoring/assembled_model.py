"""What make_task decides before placing anything: the scene's work surface, the model's
contacts, its base part and the way up it is built (:class:`AssembledModel`), and that way up
checked for an assembly order (:func:`ordered_model`). Used by :mod:`.task_making`."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from pr2_assembly.authoring.assembled_contacts import pair_contacts
from pr2_assembly.authoring.assembly_placement import assembled_goals
from pr2_assembly.authoring.order_check import NoOrderError, check_order, order_task
from pr2_assembly.authoring.task_layout import Surface, footprint, rotation
from pr2_assembly.authoring.thread_fit import screw_connections, with_threads
from pr2_assembly.model import Part, Task
from pr2_assembly.model.errors import AssemblyError
from pr2_assembly.model.ordering import quantised
from pr2_assembly.model.solids import solid_volume
from pr2_assembly.model.task import DEFAULT_DENSITY

UPSIDE_DOWN_CHOICES = ("auto", "yes", "no")


def work_surface(scene: Task) -> tuple[Surface, list]:
    """The scene's widest obstacle top between 0.2 and 1.2 m, and the obstacles not on it.

    Obstacles standing on the surface (racks, rails of the scene's own parts) are left out: the
    layout makes its own room.
    """
    tops = []
    for obstacle in scene.obstacles:
        lo, hi = obstacle.mesh.copy().apply_transform(obstacle.pose).bounds
        if 0.2 <= hi[2] <= 1.2:
            tops.append(((hi[0] - lo[0]) * (hi[1] - lo[1]), obstacle.name, hi[2], lo[:2], hi[:2]))
    if not tops:
        raise AssemblyError(f"scene {scene.root}: no work surface (an obstacle with a top at 0.2..1.2 m)")
    _, name, z, lower, upper = max(tops, key=lambda t: quantised(t[0]))  # the first of equals
    kept = [o for o in scene.obstacles if o.mesh.copy().apply_transform(o.pose).bounds[1][2] <= z + 1e-9]
    scene_kept = replace(scene, obstacles=tuple(kept), parts=())  # what a part laid out rests on
    return Surface(name, float(z), np.asarray(lower), np.asarray(upper), scene_kept), kept


def _as_part(source) -> Part:
    eye = np.eye(4)
    mass = (source.density or DEFAULT_DENSITY) * solid_volume(source.mesh)
    return Part(source.name, source.mesh, f"meshes/{source.name}.stl", eye, eye, mass)


def choose_base(sources, contacts, base: str | None, tolerance: float) -> str:
    """``base`` if given (it must name a part), else the part the source says stays put
    (:attr:`.assembled_source.SourcePart.stays`) when it is at the bottom, else the part with
    most contacts, then the largest (hull volume), among those that are at the bottom of the
    model upright or upside down (a fixed base must stand on the surface)."""
    names = [s.name for s in sources]
    if base is not None:
        if base not in names:
            raise AssemblyError(f"--base: no part {base!r} in the model (parts: {', '.join(names)})")
        return base
    staying = [s.name for s in sources if s.stays]
    if len(staying) == 1 and any(_at_bottom(sources, staying[0], turn, tolerance) for turn in _TURNS):
        return staying[0]
    count = {n: sum(n in c.parts for c in contacts) for n in names}
    volume = {s.name: quantised(s.mesh.convex_hull.volume) for s in sources}  # equal legs tie
    bottom = [n for n in names if any(_at_bottom(sources, n, turn, tolerance) for turn in _TURNS)]
    return max(bottom or names, key=lambda n: (count[n], volume[n]))


_TURNS = (np.eye(4), rotation("x", np.pi))


def _at_bottom(sources, name: str, turn: np.ndarray, tolerance: float) -> bool:
    lows = {s.name: footprint(s.mesh, turn @ s.assembled)[2] for s in sources}
    return lows[name] <= min(lows.values()) + tolerance


def choose_upside_down(sources, base: str, choice: str, tolerance: float) -> bool:
    """Upside down when asked, or (auto) when the base is at the bottom only that way up."""
    if choice not in UPSIDE_DOWN_CHOICES:
        raise AssemblyError(f"--upside-down: expected one of {UPSIDE_DOWN_CHOICES}, got {choice!r}")
    if choice != "auto":
        return choice == "yes"

    upright, flipped = (_at_bottom(sources, base, turn, tolerance) for turn in _TURNS)
    return not upright and flipped


@dataclass
class AssembledModel:
    """What make_task decides before placing anything: surface, contacts, base, turn, parts."""

    scene: Task
    surface: Surface
    kept: list
    contacts: list
    tolerance: float
    overlaps: list  # [a, b, depth] as written under overlaps
    base: str
    flip: bool
    turn: np.ndarray
    parts: dict
    sources: list

    def goal_task(self, root: Path) -> Task:
        """The assembly at its goal in the middle of the work surface (parts start there too)."""
        goals = assembled_goals(
            self.sources, self.turn, self.surface, (self.surface.lower + self.surface.upper) / 2
        )
        screws = screw_connections(self.contacts)
        m = self
        return order_task(m.scene, m.parts, goals, {}, m.kept, root, m.tolerance, m.overlaps, screws)


def assembled_model(sources, scene_task: Task, base, upside_down: str, tolerance: float) -> AssembledModel:
    """Contacts, base and build orientation of ``sources`` on ``scene_task``'s work surface."""
    from pr2_assembly.authoring.task_writer import overlap_entries

    surface, kept = work_surface(scene_task)
    contacts = pair_contacts({s.name: s.world_mesh(np.eye(4)) for s in sources}, tolerance)
    contacts = with_threads(contacts, sources)
    base = choose_base(sources, contacts, base, tolerance)
    flip = choose_upside_down(sources, base, upside_down, tolerance)
    turn = rotation("x", np.pi) if flip else np.eye(4)
    parts = {s.name: _as_part(s) for s in sources}
    overlaps = overlap_entries(contacts, tolerance)
    return AssembledModel(
        scene_task, surface, kept, contacts, tolerance, overlaps, base, flip, turn, parts, sources
    )


def ordered_model(model: AssembledModel, upside_down: str, root: Path) -> AssembledModel:
    """``model`` (:func:`assembled_model`) when task planning orders it at its goal, else
    (``auto``) the model the other way up when the base is at the bottom that way too (a build
    whose partial assembly topples one way up may stand the other); neither: both reasons."""
    sources, tolerance = model.sources, model.tolerance
    try:
        check_order(model.goal_task(root))
        return model
    except NoOrderError as first:
        other = _TURNS[0] if model.flip else _TURNS[1]
        if upside_down != "auto" or not _at_bottom(sources, model.base, other, tolerance):
            raise
        turned = assembled_model(sources, model.scene, model.base, "no" if model.flip else "yes", tolerance)
        try:
            check_order(turned.goal_task(root))
        except NoOrderError as second:
            way = "upright" if model.flip else "upside down"
            raise NoOrderError(f"{first}; {way}: {second}") from None
        return turned
