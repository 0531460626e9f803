"""Where the assembled model goes on the work surface: a yaw and a position at which an arm (or
two) reaches every part's goal, built bottom-up, with the open gripper clear of what is already
there (:mod:`.grasp_reach`). When none is found the error names, for the best placement, which
reach check failed (:mod:`.reach_report`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np

from pr2_assembly.arm_planning import squeeze_proposals
from pr2_assembly.authoring.assembly_goals import DEFAULT_TOLERANCE_M as DEFAULT_TOLERANCE_M
from pr2_assembly.authoring.assembly_goals import assembled_goals as assembled_goals
from pr2_assembly.authoring.assembly_goals import built_before as built_before
from pr2_assembly.authoring.assembly_goals import goal_bodies as goal_bodies
from pr2_assembly.authoring.assembly_goals import goal_lows as goal_lows
from pr2_assembly.authoring.assembly_goals import goal_obstruction as goal_obstruction
from pr2_assembly.authoring.assembly_goals import placed_before as placed_before
from pr2_assembly.authoring.assembly_positions import FINE_REACH_M, around, grid_positions, half_extent
from pr2_assembly.authoring.goal_verdicts import first_working as _first_working
from pr2_assembly.authoring.goal_verdicts import flush_verdicts
from pr2_assembly.authoring.grasp_holds import all_proposals, holds_at
from pr2_assembly.authoring.pinch_blocked import blocked_parts
from pr2_assembly.authoring.placement_memo import PassMemo
from pr2_assembly.authoring.progress import current
from pr2_assembly.authoring.push_reach import ClearanceFirst
from pr2_assembly.authoring.push_release import MAX_RELEASE_M, RELEASE_STEP_M, find_push, insertion
from pr2_assembly.authoring.reach_report import JAWS, Miss, best_miss, placements_tried, summary_of
from pr2_assembly.authoring.release_support import MAX_TILT_RAD
from pr2_assembly.authoring.squeeze_holds import squeeze_holds
from pr2_assembly.authoring.task_layout import YAWS, Surface, rotation
from pr2_assembly.model.errors import AssemblyError, ErrorCode

RELEASE_CLAUSE = (  # a part that could be pushed home (a removal direction) and was not
    f"; nor let go {RELEASE_STEP_M * 100:.0f} to {MAX_RELEASE_M * 100:.0f} cm short and pushed home:"
    " no release where a hold works, the planners' closed gripper misses its neighbours and the"
    f" part tips no more than {MAX_TILT_RAD} rad"
)
BLOCKED = "every pinch grasp proposal's open gripper hits the parts placed before it"  # + where
MAX_PUSHED_PLACEMENTS = 4  # placements with a push held back (searched no further) for the layout


class PlacedGoals(dict):
    """Goal poses (name -> 4x4) of one placement, and ``pushes`` (name ->
    :class:`.push_release.PushChoice`): the parts let go short of their goal and pushed home."""

    def __init__(self, goals: dict, pushes: dict, squeeze: bool = False, build=None):
        super().__init__(goals)
        self.pushes = dict(pushes)
        self.squeeze = squeeze  # found by the second pass, with two-handed squeezes
        self.build = build  # the build order and insertions (_Insertions), None without removals


class PlacementError(AssemblyError):
    """A part cannot be placed in reach (the message names it)."""

    code = ErrorCode.UNREACHABLE


def _reaches_goals(
    reach, kept, parts, goals, order, proposals: dict, pushes=None, insertions=None, squeeze=False,
    pinchless=frozenset(), build=None, memo=None,
):  # fmt: skip
    """``(name, reached, verdicts)`` of the first part of ``order`` no hold reaches at its goal
    (``reached``: parts of ``order`` reached before it; ``verdicts``: the
    :class:`.grasp_reach.Verdict` of each hold tried, the last the first that works), or None
    when every one is reached.

    ``proposals`` caches each part's holds for one orientation of the assembly (name -> holds):
    one arm's, or two-arm pairs for a part no single grasp holds at its goal.
    ``insertions`` (name -> world insertion direction (3,)): a part no hold reaches at its goal
    may be let go short of it and pushed home (:func:`.push_release.find_push`), recorded in
    ``pushes`` (name -> PushChoice). ``pinchless``: parts no pinch reaches at any placement
    (:mod:`.pinch_blocked`), tried by their squeezes alone (no pinch, flush hold or push).
    ``build`` (:class:`_Insertions`, or None): each goal's obstruction holds the parts placed
    before it in the build order too, and a hold's held gripper must miss them there
    (:mod:`.insert_clearance`). ``memo`` (:class:`.placement_memo.PassMemo`, or None: none): the
    verdicts and pushes this placement had in the other pass (the same inputs, the same answers).
    """
    lows = goal_lows(parts, goals)  # once a placement, not once a part: N parts, N^2 footprints
    here = memo.at(goals) if memo is not None else None  # its key once a placement too
    progress = current()
    for reached, name in enumerate(order):
        progress.beat(f"part {name}")
        if name not in proposals:
            part, goal = parts[name], goals[name]  # squeezes after every pinch hold (second pass)
            squeezes = squeeze_holds(part, goal, None, reach.torso_inv) if squeeze else []
            pinches = [] if name in pinchless else holds_at(part, goal, reach.torso_inv)
            proposals[name] = pinches + squeezes
        before = built_before(parts, goals, name, lows, build)
        obstruction = goal_obstruction(kept, parts, goals, name, DEFAULT_TOLERANCE_M, lows, before=before)
        torsos = reach.torsos(goals[name])
        held = obstruction if before is not None else None  # see .insert_clearance
        known = here.verdicts(name) if here is not None else None
        verdicts = _first_working(reach, name, proposals[name], goals[name], obstruction, torsos, held, known)
        if (not verdicts or not verdicts[-1].works) and name not in pinchless:
            verdicts += flush_verdicts(
                reach, parts[name], goals[name], proposals, obstruction, torsos, held, known
            )  # fmt: skip
        if not verdicts or not verdicts[-1].works:
            pushed = None
            if insertions and name not in pinchless and name in insertions and proposals[name]:
                progress.beat(f"part {name}: a release short of the goal, pushed home")
                pinches = [h for h in proposals[name] if not h.squeeze]  # a push is one gripper's
                find = functools.partial(
                    _push_home, reach, kept, parts, goals, name, lows, insertions, pinches, torsos
                )  # fmt: skip
                pushed = here.push(name, pinches, find) if here is not None else find()
            if pushed is None:
                return name, reached, verdicts
            pushes[name] = pushed
    return None


def _push_home(reach, kept, parts, goals, name, lows, insertions, pinches, torsos):
    """:func:`.push_release.find_push` of ``name`` into its goal along its insertion, the
    obstruction and bodies those the disassembly puts in before it; the reach model checks a
    hold's grippers before its IK (:class:`.push_reach.ClearanceFirst`: the same push)."""
    before = insertions.before(name)
    bodies = goal_bodies(kept, parts, goals, name, DEFAULT_TOLERANCE_M, lows, before)
    ahead = goal_obstruction(kept, parts, goals, name, DEFAULT_TOLERANCE_M, lows, before=before)
    part, goal, along = parts[name], goals[name], insertions[name]
    return find_push(ClearanceFirst(reach), part, goal, along, pinches, ahead, torsos, bodies, before)


def place_assembly(sources, parts, base, turn, surface, kept, reach, removals=None):
    """:func:`_placements` with pinch holds alone; when none works, once more with two-handed
    squeezes (:mod:`.squeeze_holds`) after them, for a model with a part wider than the jaws:
    every model that had a placement keeps it, and its plan. When both fail, the error is the
    first pass's, then the second's. Only the last pass that runs tries the points off the grid
    round its best placement (``refine``): a squeezable model the squeeze pass's grid places
    keeps that placement.

    A moving part without a single pinch proposal (no feature the open jaws fit round) is held
    by no pinch hold and pushed by none (a push is a pinch's) at any placement, so the pinch
    pass cannot place the model: it is skipped (:func:`unpinched`), with the same result.
    The squeeze pass takes the pinch pass's verdicts and pushes at the placements both search
    (:mod:`.placement_memo`: the same inputs there).
    """
    squeezable = functools.cache(
        lambda: any(squeeze_proposals(part.mesh) for name, part in parts.items() if name != base)
    )
    memo = None  # the passes' memo: made by the pinch pass of a squeezable model alone
    removals = functools.cache(removals) if removals else None  # the blocked check and both passes
    blocked: dict = {}  # parts no pinch reaches anywhere: the squeeze pass tries none on them
    try:
        bare = unpinched(parts, base)
        if bare is not None and squeezable():
            raise PlacementError(f"part {bare}: no pinch grasp proposal ({JAWS})")
        blocked = _blocked(sources, parts, base, turn, surface, reach, removals) if squeezable() else {}
        if blocked:
            name, where = next(iter(blocked.items()))
            raise PlacementError(f"part {name}: {BLOCKED} {where}")
        last = not squeezable()  # the squeeze pass's grid comes before any point off the grid
        memo = PassMemo() if squeezable() else None  # a second pass may read it: nothing else does
        yield from _placements(
            sources, parts, base, turn, surface, kept, reach, removals, refine=last, memo=memo
        )  # fmt: skip
    except PlacementError as pinched:
        if not squeezable():
            raise
        current().stage("placing the assembly again, with two-handed squeezes")
        try:
            pinchless = frozenset(blocked)
            if memo is not None:
                memo.frozen = True  # the last pass: what it would keep is never read
            yield from _placements(
                sources, parts, base, turn, surface, kept, reach, removals, squeeze=True, pinchless=pinchless,
                refine=True, memo=memo,
            )  # fmt: skip
        except PlacementError as squeezed:  # the pinch holds' account first, as without squeezes
            raise PlacementError(f"{pinched}; with two-handed squeezes too: {squeezed}") from None


def _blocked(sources, parts, base, turn, surface, reach, removals) -> dict[str, str]:
    """:func:`.pinch_blocked.blocked_parts` of the assembly turned by ``turn`` (yaw 0)."""
    current().stage("pinch grasps of the moving parts against the assembly")
    goals = assembled_goals(sources, turn, surface, (0.0, 0.0))
    lows = goal_lows(parts, goals)

    def placed(name: str, before) -> list:
        return goal_bodies([], parts, goals, name, DEFAULT_TOLERANCE_M, lows, before)

    return blocked_parts(parts, base, goals, reach, removals, placed)


def unpinched(parts: dict, base: str) -> str | None:
    """The first moving part (not ``base``) with no pinch grasp proposal at all, or None."""
    progress = current()
    progress.stage("grasp proposals of the moving parts")
    for name, part in parts.items():
        if name == base:
            continue
        progress.beat(f"part {name}")
        if not all_proposals(part):
            return name
    return None


def _placements(
    sources, parts, base, turn, surface, kept, reach, removals=None, squeeze=False, pinchless=frozenset(),
    refine=True, memo=None,
):  # fmt: skip
    """Goals (:class:`PlacedGoals`) of each placement (yaw x position, nearest the middle of
    reach first) where an arm, or two, reaches every part's goal, or its release short of the
    goal and the push home; a generator, best first.

    ``removals``: a callable giving each part's removal direction (name -> (3,), the assembly
    turned by ``turn`` alone), asked once, at the first goal checked: its order puts parts in
    each goal's obstruction (:func:`built_before`), and a goal no hold reaches may be pushed home
    along it; without it no part is pushed and each goal's obstruction is the parts lower. A
    placement that needs a push is held back: the search goes on for one that needs none (a
    model that assembles without pushes is built as before), and only when there is none are
    the first :data:`MAX_PUSHED_PLACEMENTS` that push yielded (the push search stops once it
    has them). When no grid point works and ``refine``, the points round the best one
    (:func:`.assembly_positions.around`, at its yaw) are searched by the same rule. ``memo``
    (:class:`.placement_memo.PassMemo`, or None): what another pass found at the same placements.

    Raises
    ------
    PlacementError
        When none works: naming the best placement's part and, there (:mod:`.reach_report`),
        which check failed for each of its holds.
    """
    order = [n for n in parts if n != base]  # the part missed last is tried first (fail first)
    search = _Search(sources, parts, turn, surface, kept, reach, removals, squeeze, pinchless, order, memo)
    middle = (0.6, 0.0) if reach.fixed_base else (surface.lower + surface.upper) / 2
    grid: dict[str, int] = {}  # part -> grid points where it was missed first
    if (yield from search.placements(_grid_points(search, middle, grid), grid)):
        return  # the caller laid out none of the placements it took
    if not grid:
        raise PlacementError(f"the assembly does not fit on {surface.name} at any yaw")
    fine: dict[str, int] = {}  # the same, at the points round the best
    if refine and (yield from search.placements(_points_around(search), fine, keep_best=True)):
        return
    raise search.error(grid, fine)


@dataclass
class _Search:
    """One pass's model, and what its search learnt: ``order`` (the parts, the one missed last
    first), ``asked`` (the removal directions, asked once) and ``best`` (:class:`.Miss`);
    ``memo``: the verdicts and pushes found at each placement, shared with the other pass."""

    sources: list
    parts: dict
    turn: np.ndarray
    surface: Surface
    kept: list
    reach: object
    removals: object
    squeeze: bool
    pinchless: frozenset
    order: list
    memo: PassMemo | None
    asked: dict = field(default_factory=dict)
    best: Miss | None = None

    def placements(self, points, misses: dict, keep_best=False):
        """:class:`PlacedGoals` of ``points`` ((yaw, xy), ...) where every goal is reached, those
        with a push held back as :func:`_placements` says; a generator that returns whether it
        yielded any. Counts each miss's part in ``misses``; ``keep_best``: the best miss stays."""
        found, pushed, proposals = False, [], {}  # proposals: each yaw's holds
        for yaw, xy in points:
            turned, spin = rotation("z", yaw) @ self.turn, rotation("z", yaw)[:3, :3]
            goals = assembled_goals(self.sources, turned, self.surface, xy)
            pushes: dict = {}
            build = _Insertions(self.removals, self.asked, spin) if self.removals else None
            more = build and len(pushed) < MAX_PUSHED_PLACEMENTS and not found
            held = proposals.setdefault(yaw, {})
            missing = _reaches_goals(
                self.reach, self.kept, self.parts, goals, self.order, held, pushes, build if more else None,
                self.squeeze, self.pinchless, build, self.memo,
            )  # fmt: skip
            if missing is None and pushes:
                pushed.append(PlacedGoals(goals, pushes, self.squeeze, build))
            elif missing is None:
                found = True
                yield PlacedGoals(goals, pushes, self.squeeze, build)
            else:
                self._missed(Miss(yaw, xy, goals, *missing, held[missing[0]]), misses, keep_best)
        if not found:
            yield from pushed
        return found or bool(pushed)

    def _missed(self, miss: Miss, misses: dict, keep_best: bool) -> None:
        misses[miss.part] = misses.get(miss.part, 0) + 1
        self.best = self.best if keep_best else best_miss(self.best, miss)
        self.order.remove(miss.part)
        self.order.insert(0, miss.part)

    def error(self, grid: dict, fine: dict) -> PlacementError:
        """The error when no point works (``grid``, ``fine``: part -> points where it was missed
        first): the best grid placement's part and its account."""
        best, parts, removals = self.best, self.parts, self.removals
        build = _Insertions(removals, self.asked, rotation("z", best.yaw)[:3, :3]) if removals else None
        before = built_before(parts, best.goals, best.part, None, build)  # as the search checked it
        at_goal = goal_obstruction(
            self.kept, parts, best.goals, best.part, DEFAULT_TOLERANCE_M, named=True, before=before
        )
        return PlacementError(
            f"part {best.part}: goal out of reach of both arms at every placement of the assembly on "
            f"{self.surface.name} ({placements_tried(grid, fine, FINE_REACH_M)}); "
            + summary_of(best, self.reach, at_goal, len(all_proposals(parts[best.part])))
            + (RELEASE_CLAUSE if removals and best.part in self.asked.get("directions", {}) else "")
        )


def _grid_points(search: _Search, middle, misses: dict):
    """(yaw, xy) of each grid point (:func:`_assembly_positions`), yaw by yaw."""
    progress = current()
    for yaw in YAWS:
        progress.stage(f"placing the assembly: yaw {np.degrees(yaw):.0f} deg ({sum(misses.values())} tried)")
        turned = rotation("z", yaw) @ search.turn
        for xy in _assembly_positions(search.sources, turned, search.surface, middle):
            progress.tick(f"at x {xy[0]:.2f} y {xy[1]:.2f} m")
            yield yaw, xy


def _points_around(search: _Search):
    """(yaw, xy) of the points round the best miss (:func:`.assembly_positions.around`, its yaw):
    at most 16, so a model that fails anyway tries at most that many more placements a pass."""
    progress, best = current(), search.best
    progress.stage(f"placing the assembly within {FINE_REACH_M * 1000:.0f} mm of the best placement")
    half = _half(search.sources, rotation("z", best.yaw) @ search.turn, search.surface)
    for xy in around(best.xy, half, search.surface):
        progress.tick(f"at x {xy[0]:.3f} y {xy[1]:.3f} m")
        yield best.yaw, xy


class _Insertions:
    """Insertion directions (name -> world (3,)) at one yaw (``spin``, 3x3), the removals asked
    for at the first lookup (``asked`` shared across yaws)."""

    def __init__(self, removals, asked: dict, spin: np.ndarray):
        self.removals, self.asked, self.spin = removals, asked, spin

    def _all(self) -> dict:
        if "directions" not in self.asked:
            self.asked["directions"] = self.removals()
        return self.asked["directions"]

    def __contains__(self, name: str) -> bool:
        return name in self._all()

    def __getitem__(self, name: str) -> np.ndarray:
        return insertion(self.spin @ self._all()[name])

    def before(self, name: str) -> tuple:
        """The parts the disassembly puts in before ``name`` (it takes them out after it)."""
        names = list(self._all())  # in the order of removal
        return tuple(names[names.index(name) + 1 :])

    def __bool__(self) -> bool:
        return True


def _assembly_positions(sources, turned, surface: Surface, middle) -> list[tuple[float, float]]:
    """Grid centres where the turned assembly fits on the surface, x nearest ``middle`` first
    (:func:`.assembly_positions.grid_positions`)."""
    return grid_positions(_half(sources, turned, surface), surface, middle)


def _half(sources, turned, surface: Surface) -> np.ndarray:
    return half_extent(sources, assembled_goals(sources, turned, surface, (0.0, 0.0)))
