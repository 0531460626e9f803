"""From an assembled model to a task folder: base, build orientation, goals in reach, a layout.

:func:`make_task` reads the model (:mod:`.assembled_source`), finds its contacts
(:mod:`.assembled_contacts`), picks the base part (``base``, else the part with the most contacts,
i.e. the one the others rest on or fasten to, else the largest), turns the assembly so that the
base is at the bottom (upside down for a table whose legs go under its top), puts it on the
scene's work surface where both the IK and the open gripper reach every other part's goal
(:mod:`.assembly_placement`), and lays the other parts out in stable resting poses in reach of an arm
that also reaches their goals (:mod:`.task_layout`). In a scene the base drives in
(``surfaces:``) the reach is a robot that walks round the work surface
(:class:`.station_reach.StationReach`) and the assembly goes to the surface's centre. The folder
is written by :mod:`.task_writer`, only once task planning orders it (:mod:`.order_check`), and
validated by the task loader before it is reported.
"""

from __future__ import annotations

import shutil
import threading
from dataclasses import dataclass, replace
from functools import partial
from pathlib import Path

import numpy as np

from pr2_assembly.authoring.assembled_model import (
    UPSIDE_DOWN_CHOICES,
    assembled_model,
    build_way,
    ordered_model,
    parts_surfaces,
)
from pr2_assembly.authoring.assembled_source import read_source
from pr2_assembly.authoring.assembly_placement import (
    DEFAULT_TOLERANCE_M,
    PlacementError,
    built_before,
    goal_obstruction,
    place_assembly,
)
from pr2_assembly.authoring.grasp_holds import MAX_GRASPS
from pr2_assembly.authoring.grasp_reach import ReachModel
from pr2_assembly.authoring.insert_clearance import inserting_holds
from pr2_assembly.authoring.order_check import check_order, goal_removals
from pr2_assembly.authoring.progress import DEFAULT_TIME_LIMIT_S, Progress, current, finished, running
from pr2_assembly.authoring.push_release import letting_go_holds
from pr2_assembly.authoring.reach_report import pick_account
from pr2_assembly.authoring.station_reach import StationReach
from pr2_assembly.authoring.task_layout import (
    Layout,
    Surface,
    footprint,
    pick_options,
    place_part,
    take,
)
from pr2_assembly.base_planning import base_world
from pr2_assembly.model import Part, Task, load_task, resolve_task_folder, work_clock
from pr2_assembly.model.errors import AssemblyError, ErrorCode
from pr2_assembly.model.ordering import quantised
from pr2_assembly.robot.gripper import torso_pose

DEFAULT_SCENE = "worlds/table"
MAX_LAYOUT_TRIES = 8  # assembly placements tried when the parts cannot be laid out around one


@dataclass
class Design:
    """What :func:`make_task` decided, for the writer and the summary."""

    name: str
    scene: Task
    surface: Surface
    parts: dict  # name -> Part (initial == goal for the base)
    base: str
    upside_down: bool
    contacts: list  # PairContact of the assembled model
    tolerance_m: float
    kept: list  # the scene's obstacles that stay (not on the surface)
    goals: dict  # name -> 4x4 goal pose
    placed: dict  # name -> Placement (initial pose, working holds)
    densities: dict  # name -> kg/m^3 the source gave (the others have the loader's default)
    pushes: dict = None  # name -> PushChoice: let go short of the goal, pushed home
    orientation: str = ""  # built upright, upside down, on its +y side, ... ("": from upside_down)


def lay_out(design_parts, base, goals, surface, kept, reach, rng, room_m: float = 0.0, others=()) -> dict:
    """Initial poses and working holds of the moving parts, largest footprint first; a part
    pushed home (``goals.pushes``, :class:`.assembly_placement.PlacedGoals`) is carried to its
    release pose, and its holds work there. ``room_m``: free surface (m) kept round the
    assembly's footprint, no part laid nearer (see :func:`make_task`). ``others``: further
    surfaces the parts may be laid on (:func:`.assembled_model.parts_surfaces`).

    Raises
    ------
    PlacementError
        Naming the first part that has no resting place in reach.
    """
    layout = Layout(surface, resting=[(o.mesh, o.pose) for o in kept], others=tuple(others))
    lo, hi = _assembly_footprint(design_parts, goals)
    layout.taken.append((lo - room_m, hi + room_m))
    layout.resting.append((design_parts[base].mesh, goals[base]))
    placed = {}
    moving = [n for n in design_parts if n != base]
    for name in sorted(moving, key=lambda n: -quantised(_area(design_parts[n]))):  # equal: in order
        current().stage(f"laying out part {name} ({len(placed) + 1}/{len(design_parts) - 1})")
        part = design_parts[name]
        pushed = getattr(goals, "pushes", {}).get(name)  # in by the disassembly's order
        build = getattr(goals, "build", None)  # a part carried home: also the parts built before it
        before = pushed.before if pushed is not None else built_before(design_parts, goals, name, None, build)
        at_goal = goal_obstruction(kept, design_parts, goals, name, DEFAULT_TOLERANCE_M, before=before)
        inserting = None  # the held gripper at the goal (a pushed part's carry ends at its release)
        if pushed is None and before is not None:
            inserting = partial(inserting_holds, goal=goals[name], obstruction=at_goal)
        placement, options = _lay_part(part, goals, at_goal, layout, reach, rng, inserting)
        if placement is None:
            names = [o.name for o in kept] + [base, *placed]  # as layout.resting lists them
            on = " or ".join(s.name for s in layout.surfaces)
            raise PlacementError(
                f"part {name}: no free resting place on {on} where an arm takes it and also "
                f"reaches its goal (after {len(placed)} of {len(design_parts) - 1} parts were laid out); "
                + pick_account(options, layout, reach, names)
            )
        take(layout, part, placement.pose, placement.sweep)
        placed[name] = placement
    return placed


def _lay_part(part: Part, goals, at_goal, layout: Layout, reach, rng, inserting=None):
    """``(placement or None, options)`` of one part: carried to its goal, or for a part pushed
    home (``goals.pushes``) to the nearest release whose holds a resting place also takes, every
    release first where the carry keeps clear (:mod:`.carry_sweep`), then anywhere picked: the
    nearest release's fingers may hit the neighbour the part is pushed into, a farther one's not.
    ``inserting(holds) -> holds``: a part carried to its goal keeps the holds whose held gripper
    misses the parts built before it at the goal (:mod:`.insert_clearance`)."""
    pushes = getattr(goals, "pushes", {})
    choices = pushes[part.name].choices() if part.name in pushes else [None]
    seed = int(rng.integers(2**32)) if choices[0] is not None else None  # each release: one order
    passes = [(True,), (False,)] if len(choices) > 1 else [(True, False)]  # clear carries first
    targets = [goals[part.name] if c is None else c.push.release(goals[part.name]) for c in choices]
    limit = MAX_GRASPS if choices[0] is None else None  # a release: every grasp (release_holds)
    squeeze = getattr(goals, "squeeze", False)  # the placement was found with squeezes
    surface = layout.surface
    found = {}
    for k, (choice, target) in enumerate(zip(choices, targets)):
        # a release: the gripper must open there (the planners' model), in every tier of holds
        keep = inserting if choice is None else partial(letting_go_holds, release=target, obstruction=at_goal)
        found[k] = pick_options(part, target, surface, at_goal, reach, squeeze, limit, keep)
    options = next((found[k] for k in found if found[k]), [])
    for swept in passes:
        for k, choice in enumerate(choices):
            if not found[k]:
                continue
            order = rng if seed is None else np.random.default_rng(seed)
            placement = place_part(part, targets[k], found[k], layout, reach, order, swept)
            if placement is not None:
                if choice is not None:
                    pushes[part.name] = choice
                return placement, found[k]
    if (
        not options
        and choices[0] is not None
        and _held_anywhere(part, targets, surface, at_goal, reach, squeeze, limit)
    ):
        raise PlacementError(
            f"part {part.name}: no grasp that holds it at a release short of its goal lets go there "
            "(opened to a release width, the planners' gripper meets the surface or a placed part)"
        )
    if (
        not options
        and inserting is not None
        and pick_options(part, targets[0], surface, at_goal, reach, squeeze, limit)
    ):
        raise PlacementError(
            f"part {part.name}: no grasp that works at its goal keeps the held gripper clear of the parts "
            "built before it at its goal (the planners' gripper closed to the grasp's width)"
        )
    if not options:
        raise PlacementError(
            f"part {part.name}: no grasp of it in any stable resting pose works at its goal "
            "(IK or the open gripper's clearance)"
        )
    return None, options


def _held_anywhere(part, targets, surface, at_goal, reach, squeeze, limit) -> bool:
    """Whether some release has holds before the let-go test (asked only to word the error)."""
    return any(pick_options(part, t, surface, at_goal, reach, squeeze, limit) for t in targets)


def _reach_model(scene: Task, surface: Surface, others=()) -> ReachModel:
    """The fixed base's reach, or for a scene the base drives in (``surfaces:``) the reach from
    stations round the work surface and the ``others`` parts are laid on
    (:class:`.station_reach.StationReach`)."""
    if not scene.surfaces:
        return ReachModel(torso_pose(scene), float(scene.robot.torso_height))
    obstacles = base_world(replace(scene, parts=()), {})  # where the base planner's body stands
    tops = [(o.lower, o.upper) for o in others]
    return StationReach(torso_pose(scene), surface.lower, surface.upper, scene.workspace, obstacles, tops)


def _goals_and_layout(
    sources, parts, base, turn, surfaces, kept, reach, seed: int, removals=None, room_m=0.0
):
    """The first of :data:`MAX_LAYOUT_TRIES` assembly placements whose parts can all be laid out.

    A goal one arm reaches only from a slant (a board's front edge at the near end of reach) may
    have no resting pose that the same grasp also takes; the next placement, farther out, can.
    The error is the first placement's when every try fails. ``surfaces``: the work surface
    (the assembly's), then the further ones the parts may be laid on.
    """
    first_error = None
    surface, others = surfaces[0], surfaces[1:]
    placements = place_assembly(sources, parts, base, turn, surface, kept, reach, removals)
    for _, goals in zip(range(MAX_LAYOUT_TRIES), placements):
        try:
            rng = np.random.default_rng(seed)
            return goals, lay_out(parts, base, goals, surface, kept, reach, rng, room_m, others)
        except PlacementError as error:
            first_error = first_error or error
    raise first_error


def _assembly_footprint(parts: dict, goals: dict) -> tuple[np.ndarray, np.ndarray]:
    corners = [footprint(parts[n].mesh, goals[n]) for n in parts]
    return np.min([c[0] for c in corners], axis=0), np.max([c[1] for c in corners], axis=0)


def _area(part: Part) -> float:
    extents = np.sort(part.mesh.extents)
    return float(extents[1] * extents[2])


def write_checked(design: Design, out: Path) -> tuple[Task, Design]:
    """Write the task beside ``out``, its overlaps listed as deep as the loader measures them
    there (:func:`.task_writer.goal_depths`), load it and task-plan it as it was written (which
    also decomposes its meshes once, for the pipeline), then move it to ``out``; on failure
    nothing is left behind and ``out`` is untouched. Returns the task and the design as written
    (a copy with the deeper contacts: ``design`` itself is never changed)."""
    from pr2_assembly.authoring.task_writer import goal_depths, swap_in, write_task

    staging = out.parent / f".{out.name}.writing"
    shutil.rmtree(staging, ignore_errors=True)
    staging.mkdir(parents=True)
    try:
        deeper = goal_depths(write_task(design, staging), design.contacts)
        if deeper != design.contacts:  # the overlaps as the loader measures them at the goals
            design = replace(design, contacts=deeper)
            write_task(design, staging)
        check_order(load_task(staging))
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    if not out.is_dir():
        staging.rename(out)
        return load_task(out), design
    swap_in(staging, out)
    return load_task(out), design


_ONE_AT_A_TIME = threading.Lock()
"""make_task empties the counted caches at its start (:func:`.work_clock.fresh_memos`): a second
one running in another thread of the process would lose its caches midway and count more."""


def make_task(
    source,
    out,
    *,
    scene=DEFAULT_SCENE,
    base=None,
    upside_down="auto",
    seed=0,
    tolerance=None,
    time_limit_s=DEFAULT_TIME_LIMIT_S,
    assembly_room_m=0.0,
    turn="auto",
):
    """Write a task folder for an assembled model; return the loaded task and the design.

    Parameters
    ----------
    source : path or list of SourcePart
        Folder of meshes in the assembled frame, a YAML ``parts: [{name, mesh, pose}]``, or the
        parts already read (:func:`.furniture_bench.furniture_bench_source`).
    out : path
        Task folder to (re)write.
    scene : path
        Task folder whose robot, workspace and work surface are used (``worlds/table``).
    base : str, optional
        The part that stays put; default: most contacts, then largest.
    upside_down : {"auto", "yes", "no"}
        Upside down, upright, or (auto) the first build orientation that task planning orders
        (:mod:`.assembled_model`: upright or upside down as the base is at the bottom, the
        other of the two, then on each side).
    seed : int
        Seed of the layout (the order in which positions are tried).
    tolerance : float, optional
        Contact tolerance (m) for detecting connections and overlaps (default 1 mm).
    time_limit_s : float or None
        Limit in work seconds (counted work, :mod:`.progress`: the same verdict idle or under
        load); past it a :class:`.progress.TimeLimitError` names the stage, and past a wall cap
        of ``max(60, 30 x limit)`` s a ``WallCapError`` does. None: no limit.
        Progress lines go to the ``pr2_assembly.make_task`` logger (INFO).
    assembly_room_m : float
        Free room (m) kept on the work surface round the assembly's footprint: no part is laid
        nearer (0: only ``GRIPPER_ROOM_M``). Room for the arm that reaches into the assembly
        from the side (a board slid into a bookcase over boards laid in front of it).
    turn : str
        One of :data:`.assembled_model.TURN_CHOICES`: ``auto`` (``upside_down`` decides), or
        the one build orientation to use (``upright``, ``upside_down``, ``side_-y``, ...).

    Returns
    -------
    (Task, Design)

    Raises
    ------
    AssemblyError
        One line: an unreadable source or scene, (:class:`PlacementError`) a part out of reach,
        or (:class:`.order_check.NoOrderError`) a model task planning cannot order.
    """
    way = build_way(upside_down, turn)  # a clash of the two is reported before any reading
    tolerance = DEFAULT_TOLERANCE_M if tolerance is None else float(tolerance)
    if not _ONE_AT_A_TIME.acquire(blocking=False):
        raise AssemblyError(
            "make_task: another make_task is running in this process (each empties the caches the "
            "other counts on): run them one after the other, or in separate processes",
            ErrorCode.BUSY,
        )
    try:
        return _make_task(source, out, scene, base, way, seed, tolerance, time_limit_s, assembly_room_m)
    finally:
        _ONE_AT_A_TIME.release()


def _make_task(source, out, scene, base, way, seed, tolerance, time_limit_s, assembly_room_m):
    """:func:`make_task`'s work, with its arguments checked, one a process at a time."""
    work_clock.fresh_memos()  # cold caches: the count (and the limit's verdict) a function of the inputs
    progress = Progress(time_limit_s)
    token = running(progress)
    try:
        progress.stage("reading the model")
        sources = list(source) if isinstance(source, (list, tuple)) else read_source(source)
        scene_task = load_task(resolve_task_folder(scene))
        progress.stage("measuring contacts")
        model = assembled_model(
            sources, scene_task, base, way if way in UPSIDE_DOWN_CHOICES else "auto", tolerance
        )
        progress.stage("task planning the goal assembly")  # fail fast, before the slow layout
        model = ordered_model(model, way, Path(out), base)
        m = model
        others = parts_surfaces(scene_task, m.surface, m.kept)  # a robot that drives: every table
        reach = _reach_model(scene_task, m.surface, others)
        goal_task = model.goal_task(Path(out))  # its removals are asked for at the first goal checked
        removals = partial(goal_removals, goal_task, m.base, progress)
        goals, placed = _goals_and_layout(
            sources,
            m.parts,
            m.base,
            m.turn,
            (m.surface, *others),
            m.kept,
            reach,
            seed,
            removals,
            float(assembly_room_m),
        )
        densities = {s.name: s.density for s in sources if s.density is not None}
        design = Design(
            Path(out).name,
            scene_task,
            m.surface,
            m.parts,
            m.base,
            m.flip,
            m.contacts,
            tolerance,
            m.kept,
            goals,
            placed,
            densities,
            getattr(goals, "pushes", {}),
            m.orientation,
        )
        progress.stage("writing and task planning the laid-out task")
        written = write_checked(design, Path(out))
        progress.done("task written")  # the CLI prints where
        return written
    finally:
        finished(token)
