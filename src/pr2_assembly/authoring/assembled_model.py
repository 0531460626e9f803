"""What make_task decides before placing anything: the scene's work surface, the model's
contacts, its base part and the way up it is built (:class:`AssembledModel`), and that way up
checked for an assembly order (:func:`ordered_model`). Used by :mod:`.task_making`.

Build orientations, tried in this order (``auto``) until task planning orders the goal assembly
and every partial assembly stands: the way :func:`choose_upside_down` picks (upright, or upside
down when only that way the base is at the bottom), the other of those two where the base is at
the bottom too, then the model on each of its sides (:data:`SIDES`, a quarter turn each) with
the base chosen among the parts at the bottom that way (``--base``: only where it is)."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from trimesh.transformations import rotation_matrix

from pr2_assembly.authoring.assembled_contacts import pair_contacts
from pr2_assembly.authoring.assembly_placement import assembled_goals
from pr2_assembly.authoring.layout_surfaces import overlaps
from pr2_assembly.authoring.order_check import NoOrderError, check_order, order_task
from pr2_assembly.authoring.progress import current
from pr2_assembly.authoring.task_layout import Surface, footprint, rotation
from pr2_assembly.authoring.thread_fit import screw_connections, with_threads
from pr2_assembly.model import Part, Task
from pr2_assembly.model.errors import AssemblyError
from pr2_assembly.model.ordering import quantised
from pr2_assembly.model.solids import solid_volume
from pr2_assembly.model.task import DEFAULT_DENSITY

UPSIDE_DOWN_CHOICES = ("auto", "yes", "no")
SURFACE_Z_TOLERANCE_M = 0.01  # a declared surface this close to an obstacle's top lies on it


def _quarter(axis: str, quarters: int) -> np.ndarray:
    """An exact 4x4 rotation by ``quarters`` quarter turns about ``axis`` (no float noise)."""
    vector = {"x": (1, 0, 0), "y": (0, 1, 0)}[axis]
    return np.round(rotation_matrix(quarters * np.pi / 2, vector))


# the sides a model may lie on, in the order they are tried: the name says which of the
# assembled frame's faces goes down (a quarter turn about x puts -y down, ...)
SIDES = {
    "side_-y": _quarter("x", 1),
    "side_+y": _quarter("x", -1),
    "side_+x": _quarter("y", 1),
    "side_-x": _quarter("y", -1),
}
TURN_CHOICES = ("auto", "upright", "upside_down", *SIDES)


def build_way(upside_down: str, turn: str) -> str:
    """One choice of build orientation from make_task's two options: ``upside_down`` (one of
    :data:`UPSIDE_DOWN_CHOICES`) when ``turn`` is ``auto``, else ``turn`` (one of
    :data:`TURN_CHOICES`) as ``yes``/``no``/a side; both given and different is an error, and
    so is a value of either outside its choices (the Python API has no argparse to check them)."""
    if upside_down not in UPSIDE_DOWN_CHOICES:
        raise AssemblyError(f"--upside-down: expected one of {UPSIDE_DOWN_CHOICES}, got {upside_down!r}")
    if turn not in TURN_CHOICES:
        raise AssemblyError(f"--turn: expected one of {TURN_CHOICES}, got {turn!r}")
    way = {"upright": "no", "upside_down": "yes"}.get(turn, turn)
    if turn != "auto" and upside_down not in ("auto", way):
        raise AssemblyError(f"--turn {turn} and --upside-down {upside_down} disagree: give one")
    return upside_down if turn == "auto" else way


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


def parts_surfaces(scene: Task, surface: Surface, kept: list) -> tuple[Surface, ...]:
    """The further surfaces a robot that drives lays parts on (:mod:`.layout_surfaces`): in a
    scene with ``surfaces:`` (where the base planner's stations face a top), each obstacle that
    stays (``kept``: its top no higher than the work surface's, so the written task keeps it)
    with a top between 0.2 and 1.2 m over which a declared surface lies (:func:`declared_over`),
    cut to the declared rectangle (the stations and :meth:`.Task.surface_at` know only it: laid
    on the obstacle's whole top, a part lay where no surface is declared), the work surface
    itself and a top that overlaps one already taken left out, in the scene's order. Empty for a
    fixed base (no ``surfaces:``). Drop tests use the work surface's scene (the obstacles that
    stay), verdicts their own."""
    found = [surface]
    for obstacle in kept if scene.surfaces else ():
        lo, hi = obstacle.mesh.copy().apply_transform(obstacle.pose).bounds
        top = Surface(obstacle.name, float(hi[2]), np.asarray(lo[:2]), np.asarray(hi[:2]), surface.scene)
        declared = declared_over(scene, top) if 0.2 <= top.z <= 1.2 else None
        if declared is None:
            continue
        lower = np.maximum(top.lower, np.asarray(declared.lower, float)[:2])
        upper = np.minimum(top.upper, np.asarray(declared.upper, float)[:2])
        cut = Surface(obstacle.name, top.z, lower, upper, surface.scene)
        if not any(overlaps(cut, f) for f in found):
            found.append(cut)
    return tuple(found[1:])


def declared_over(scene: Task, top: Surface):
    """The first of the scene's ``surfaces:`` that lies on ``top`` (its centre on it, its z
    within :data:`SURFACE_Z_TOLERANCE_M`), or None."""
    for declared in scene.surfaces:
        centre = (np.asarray(declared.lower) + np.asarray(declared.upper)) / 2
        if abs(declared.z - top.z) <= SURFACE_Z_TOLERANCE_M and top.holds(centre, centre, 0.0):
            return declared
    return None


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
    bottom = [n for n in names if any(_at_bottom(sources, n, turn, tolerance) for turn in _TURNS)]
    return _ranked_base(bottom, sources, contacts)


def _ranked_base(bottom: list, sources, contacts) -> str:
    """The base among the parts ``bottom`` (all parts when empty): the one the source says
    stays when it is among them, else the first with most contacts, then the largest hull."""
    staying = [s.name for s in sources if s.stays]
    if len(staying) == 1 and staying[0] in bottom:
        return staying[0]
    names = bottom or [s.name for s in sources]
    count = {n: sum(n in c.parts for c in contacts) for n in names}
    volume = {s.name: quantised(s.mesh.convex_hull.volume) for s in sources}  # equal legs tie
    return max(names, key=lambda n: (count[n], volume[n]))


_TURNS = (np.eye(4), rotation("x", np.pi))


def _at_bottom(sources, name: str, turn: np.ndarray, tolerance: float) -> bool:
    """Whether part ``name`` reaches within ``tolerance`` of the model's lowest point at
    ``turn`` (on the quantised grid: a part at the edge of it is in or out on every machine)."""
    lows = {s.name: quantised(footprint(s.mesh, turn @ s.assembled)[2]) for s in sources}
    return lows[name] <= min(lows.values()) + quantised(tolerance)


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
    way: str = ""  # the build orientation's name (a key of TURN_CHOICES); "" = from flip

    @property
    def orientation(self) -> str:
        """The build orientation in words: upright, upside down, on its +y side, ..."""
        return _named(self.way or ("upside_down" if self.flip else "upright"))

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


def on_side(model: AssembledModel, side: str, base: str | None) -> AssembledModel | str:
    """``model`` turned onto ``side`` (a key of :data:`SIDES`), its base ``base`` or (None)
    the part the source says stays when it is at the bottom that way, else the one with most
    contacts, then the largest, among those at the bottom (:func:`_ranked_base`, as
    :func:`choose_base`); a short reason instead when ``base`` is not at the bottom that way."""
    turn, sources = SIDES[side], model.sources
    bottom = [s.name for s in sources if _at_bottom(sources, s.name, turn, model.tolerance)]
    if base is not None and base not in bottom:
        return f"base {base} not at the bottom"
    base = base or _ranked_base(bottom, sources, model.contacts)
    return replace(model, base=base, flip=False, turn=turn, way=side)


def _candidates(model: AssembledModel, way: str, base: str | None):
    """``(name, model or reason)`` of each build orientation :func:`ordered_model` tries, in order."""
    if way in SIDES:  # the one asked for: an asked base not at its bottom is bad input
        side = on_side(model, way, base)
        if isinstance(side, str):
            raise AssemblyError(f"--base {base}: not at the bottom {_named(way)}")
        yield way, side
        return
    yield model.orientation, model
    if way != "auto":
        return
    other = replace(model, flip=not model.flip, turn=_TURNS[0] if model.flip else _TURNS[1])
    if _at_bottom(model.sources, model.base, other.turn, model.tolerance):
        yield other.orientation, other
    for side in SIDES:
        yield side, on_side(model, side, base)


def ordered_model(model: AssembledModel, way: str, root: Path, base: str | None = None) -> AssembledModel:
    """The first build orientation of ``model`` (:func:`assembled_model`) in which task
    planning orders the goal assembly, so that every partial assembly stands too (``way``:
    ``auto`` tries them in the module's order; ``yes``/``no``, ``upright``/``upside_down`` or a
    side key: only that one; ``base``: the part asked for, if any). When none works: one line,
    the first orientation's reason whole, then each other one's after its name (and its base
    where that differs), e.g. ``...; upside down: the seat ...; on its -y side (base nut): ...``."""
    reasons, candidates = [], list(_candidates(model, way, base))
    for k, (name, candidate) in enumerate(candidates, 1):
        current().tick(f"build orientation {k}/{len(candidates)}: {name}")
        if isinstance(candidate, str):
            reasons.append((_named(name), candidate))
            continue
        try:
            check_order(candidate.goal_task(root))
            return candidate
        except NoOrderError as error:
            based = f" (base {candidate.base})" if candidate.base != model.base else ""
            reasons.append((candidate.orientation + based, error))
    name, first = reasons[0]
    first = str(first) if getattr(first, "task_name", "") else f"{name}: {first}"
    rest = [f"{name}: {_reason(why)}" for name, why in reasons[1:]]
    raise NoOrderError("; ".join([first, *rest])) from None


def _named(way: str) -> str:
    return f"on its {way[5:]} side" if way in SIDES else way.replace("_", " ")


def _reason(why) -> str:
    """A candidate's reason (a short text, or its :class:`NoOrderError`) without the leading
    "no assembly order for NAME: " (the first reason has it)."""
    return why.reason if getattr(why, "task_name", "") else str(why)
