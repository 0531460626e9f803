"""Lay an assembled model out on a scene's work surface: goals in reach, parts at rest beside them.

Frames: world = the scene's (PR2 ``base_footprint`` at ``robot.base_pose``); an assembled model
is turned (:func:`orientations`: upright or upside down, then a yaw) and put down so that its
lowest vertex lies exactly on the surface. The parts that move are laid in their convex hulls'
stable resting poses (:mod:`.rest_poses`: trimesh's quasi-static analysis), their lowest
vertex exactly on the surface, footprints (bounding rectangles grown by :data:`GRIPPER_ROOM_M`)
apart from each other and from the assembly, and where the arm carrying a part to its goal
sweeps past no part laid out (:mod:`.carry_sweep`) and the open gripper of no part laid out
before it. Rests whose grasp comes straight down at both ends, then those the carry turns
least (a panel standing as it stands at its goal), are tried at every position before the
others. Units m, rad; poses 4x4.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np
import trimesh

from pr2_assembly.authoring.approach_room import driven_holds
from pr2_assembly.authoring.carry_sweep import hold_sweep
from pr2_assembly.authoring.grasp_holds import MAX_GRASPS, pair_holds, single_holds
from pr2_assembly.authoring.grasp_reach import ReachModel
from pr2_assembly.authoring.grid_prune import SurfaceTop, doomed
from pr2_assembly.authoring.layout_surfaces import inside_any, nearest_positions, station_turn
from pr2_assembly.authoring.progress import current
from pr2_assembly.authoring.reach_checks import Obstruction
from pr2_assembly.authoring.rest_poses import footprint, rotation, stable_rotations
from pr2_assembly.authoring.rest_stability import rest_key, stays
from pr2_assembly.authoring.squeeze_holds import squeeze_holds
from pr2_assembly.model import Part
from pr2_assembly.model.collision import CollisionBody
from pr2_assembly.model.geometry import rotation_angle
from pr2_assembly.model.ordering import banded, quantised
from pr2_assembly.model.shapes import decompose

LOG = logging.getLogger(__name__)
GRIPPER_ROOM_M = 0.035  # fingers and palm beside a part lying on the surface (palm ~8 cm wide)
EDGE_MARGIN_M = 0.015  # part footprints stay this far inside the surface's edges
GRID_M = 0.02  # spacing of the candidate positions on the surface
MAX_SWEPT_PICKS = 60  # picks whose carries are swept before the layout stops asking for clear ones
YAWS = (0.0, np.pi / 2, np.pi, -np.pi / 2)
TURN_TIER_RAD = np.pi / 4  # carries that turn a part within the same 45 degrees are equally good


@dataclass(frozen=True)
class Surface:
    """A horizontal work surface: top ``z`` and the (x, y) rectangle ``lower``..``upper`` (m)."""

    name: str
    z: float
    lower: np.ndarray
    upper: np.ndarray
    scene: object = field(default=None, compare=False, repr=False)  # its Task: rests drop-tested there
    # the drop tests' verdicts (rest key -> stays), one make_task call's: a Surface per call
    rests: dict = field(default_factory=dict, compare=False, repr=False)

    def holds(self, lo: np.ndarray, hi: np.ndarray, margin: float = EDGE_MARGIN_M) -> bool:
        """True if the rectangle ``lo``..``hi`` (x, y) lies inside, ``margin`` from the edges."""
        return bool(np.all(lo >= self.lower + margin) and np.all(hi <= self.upper - margin))


@dataclass
class Placement:
    """Where a moving part waits: pose, the holds that work (:class:`.grasp_holds.Hold`, best
    first), the stable pose's probability."""

    pose: np.ndarray
    holds: list
    probability: float
    sweep: list = field(default_factory=list)  # FCL objects of the first hold's carry (carry_sweep)


@dataclass
class Layout:
    """Footprints taken on the layout's surfaces (each ``(lo, hi)`` in x, y) and what lies
    there. ``surface``: the work surface, where the assembly stands; ``others``: the further
    surfaces a robot that drives lays parts on (:mod:`.layout_surfaces`)."""

    surface: Surface
    taken: list = field(default_factory=list)
    resting: list = field(default_factory=list)  # (mesh, pose) of the surface and laid-out parts
    sweeps: list = field(default_factory=list)  # FCL objects where the laid-out parts' arms pass
    # (a fixed base: the carries; a robot that drives: the picks' approaches, approach_room)
    _fixed: tuple = ()  # (count, Obstruction): see obstruction
    others: tuple = ()  # Surface, none overlapping another (assembled_model.parts_surfaces)

    @property
    def surfaces(self) -> tuple:
        """The surfaces parts are laid on: ``surface`` first, then ``others``."""
        return (self.surface, *self.others)

    def obstruction(self) -> Obstruction:
        """What the open gripper must miss at a pick: everything resting, layered
        (:meth:`.grasp_reach.Obstruction.layered`): what rested at the first call (the scene, the
        base part at its goal: nothing is ever taken off) is built once and remembers its
        verdicts from one part to the next; the parts laid out since are the other layer."""
        if not self._fixed:
            self._fixed = (len(self.resting), Obstruction.of(self.resting))
        count, fixed = self._fixed
        return Obstruction.layered(fixed, Obstruction.of(self.resting[count:]))

    def free(self, lo: np.ndarray, hi: np.ndarray) -> bool:
        """True if the rectangle is on one of the layout's surfaces (:attr:`surfaces`) and
        ``GRIPPER_ROOM_M`` from every taken one."""
        if not any(s.holds(lo, hi) for s in self.surfaces):
            return False
        room = GRIPPER_ROOM_M
        return all(np.any(lo > t_hi + room) or np.any(hi < t_lo - room) for t_lo, t_hi in self.taken)

    def free_at(self, lo: np.ndarray, hi: np.ndarray, positions: np.ndarray) -> np.ndarray:
        """``(P,)`` bool: :meth:`free` of the rectangle moved to each of ``positions`` (P, 2),
        the same comparisons in one array operation (a Python loop over the taken rectangles
        at every grid point was a third of a long layout)."""
        lows, highs = lo + positions, hi + positions
        found = inside_any(self.surfaces, lows, highs, EDGE_MARGIN_M)
        if self.taken:
            t_lo, t_hi = (np.array([t[k] for t in self.taken]) for k in (0, 1))
            apart = np.any(lows[:, None] > t_hi[None] + GRIPPER_ROOM_M, axis=2)
            apart |= np.any(highs[:, None] < t_lo[None] - GRIPPER_ROOM_M, axis=2)
            found &= np.all(apart, axis=1)
        return found


def on_surface(mesh: trimesh.Trimesh, pose: np.ndarray, surface: Surface, xy) -> np.ndarray:
    """``pose`` moved so that the mesh's footprint centre is at ``xy`` and its lowest vertex at the top."""
    lo, hi, z_min = footprint(mesh, pose)
    moved = pose.copy()
    moved[:2, 3] += np.asarray(xy, dtype=float) - (lo + hi) / 2
    moved[2, 3] += surface.z - z_min
    return moved


def candidate_positions(surface: Surface, rng: np.random.Generator, toward_y: float = 0.0) -> np.ndarray:
    """Grid points (N, 2) on the surface, nearest the front edge first; within a row in 10 cm
    bands nearest ``toward_y`` first (the part's goal: a short carry keeps the arm in its middle
    reach), shuffled (seeded) within a band."""
    xs = np.arange(surface.lower[0] + EDGE_MARGIN_M, surface.upper[0] - EDGE_MARGIN_M, GRID_M)
    ys = np.arange(surface.lower[1] + EDGE_MARGIN_M, surface.upper[1] - EDGE_MARGIN_M, GRID_M)
    ys = rng.permutation(ys)
    bands = [banded(abs(y - toward_y), 0.1) for y in ys]  # 10 cm bands
    ys = ys[np.argsort(bands, kind="stable")]
    return np.concatenate([np.column_stack([np.full(ys.size, x), ys]) for x in xs])


def layout_positions(layout: Layout, rng: np.random.Generator, goal: np.ndarray):
    """``(positions (P, 2), owners (P,))``: the grid points a part is tried at, in order, and
    the index in ``layout.surfaces`` of each one's surface. One surface: its
    :func:`candidate_positions` (the front row first); several (a robot that drives): every
    surface's points nearest the goal first (:func:`.layout_surfaces.nearest_positions`)."""
    if not layout.others:
        positions = candidate_positions(layout.surface, rng, float(goal[1, 3]))
        return positions, np.zeros(len(positions), dtype=int)
    return nearest_positions(layout.surfaces, rng, goal[:2, 3], EDGE_MARGIN_M, GRID_M)


def pick_options(
    part: Part,
    goal: np.ndarray,
    surface: Surface,
    at_goal: Obstruction,
    reach: ReachModel,
    squeeze: bool = False,
    limit=MAX_GRASPS,
    keep=None,
):
    """Resting poses at the surface origin (stable rotation x yaw) with the holds that work at the goal.

    Holds (:mod:`.grasp_holds`) are one arm's grasps that hold the part all along the carry;
    only a part that has none in any resting pose gets the flush variants of its grasps
    (:func:`.grasp_holds.flush_proposals`), then two-arm pairs, and with ``squeeze`` (a
    placement found with squeezes) a part with neither two-handed squeezes. Best first: by how
    straight down the best hold approaches at both poses (a leg taken from above on the end
    that is up at its goal, rather than a slanted grasp whose wrist sweeps past the
    neighbours), then by the rest's probability. Holds are sorted the same way.

    Returns
    -------
    list of (pose (4, 4), lo (2,), hi (2,), holds, probability)
        Only the options with at least one hold that works at ``goal``; ``limit``: the single
        grasps tried, best ranked first (None: all, for a release short of the goal:
        :func:`.push_release.release_holds`). ``keep(holds) -> holds``: a further test of
        the holds, applied before a tier counts as found (a release's let-go test), so that a
        tier whose holds all fail it gives way to the next.
    """

    def tier(holds_of):
        return _options(part, goal, surface, at_goal, reach, holds_of, keep)

    singles = tier(lambda pose: single_holds(part, pose, goal, limit))
    if singles:
        return singles
    flush = tier(lambda pose: single_holds(part, pose, goal, None, flush=True))  # fingertips at its far face
    if flush:
        return flush
    pairs = tier(lambda pose: pair_holds(part, pose, goal, reach.torso_inv))
    if pairs or not squeeze:
        return pairs
    return tier(
        lambda pose: squeeze_holds(part, pose, goal, reach.torso_inv)
    )  # both closed grippers press it


def _options(
    part: Part, goal: np.ndarray, surface: Surface, at_goal: Obstruction, reach, holds_of, keep=None
):
    options = []
    for rest, probability in stable_rotations(part, goal[2, :3]):  # row 2: world up in the part
        for yaw in YAWS:
            pose = on_surface(part.mesh, rotation("z", yaw) @ rest, surface, (0.0, 0.0))
            holds = reach.working(goal, holds_of(pose), at_goal)
            holds = keep(holds) if keep is not None and holds else holds
            if holds:
                holds.sort(key=lambda hold: -quantised(_downward(hold, pose, goal)))
                lo, hi, _ = footprint(part.mesh, pose)
                quality = banded(_downward(holds[0], pose, goal), 0.1)
                options.append((quality, quantised(probability, 1e-6), (pose, lo, hi, holds, probability)))
    options.sort(key=lambda item: (-item[0], -item[1]))
    return [option for _, _, option in options]


def _downward(hold, pick: np.ndarray, goal: np.ndarray) -> float:
    """How straight down (cosine) the hold's grasps approach, the worst at the pick and the goal."""
    return min(
        float((pose[:3, :3] @ grasp.tool_in_part[:3, 0])[2] * -1.0)
        for pose in (pick, goal)
        for _, grasp in hold.grasps
    )


def place_part(
    part: Part, goal: np.ndarray, options, layout: Layout, reach: ReachModel, rng, passes=(True, False)
):
    """The first free position (nearest the robot first, a seeded shuffle within each row; on a
    layout of several surfaces, nearest the goal first: :func:`layout_positions`) where one of
    the ``options`` (:func:`pick_options`) keeps an (arm, grasp) that works at the pick.

    The options are tried in tiers (:func:`_tiers`: how straight down their best hold
    approaches, then how far the carry turns the part), the best tier at every position before
    the next: a panel that can stand as it stands at its goal, taken from above, is not laid on
    its end with a slanted grasp (a carry that turns it by 120 degrees, through the IK's branch
    changes) because that fits a row nearer the robot.
    First only where the carry to ``goal`` keeps clear (:mod:`.carry_sweep`: the arm follows it
    with IK, its sweep misses the parts laid out, the part misses their sweeps); where nowhere
    is, anywhere the pick works (a two-arm hold only where both arms follow the carry).
    ``passes``: which of the two (swept, then not) to try, for a caller that tries several goals
    (a pushed part's release distances) with a clear carry before any without.
    """
    order_seed = int(rng.integers(2**32))  # every pass tries the positions in the same order
    turns = [0.0, *(station_turn(layout.surface, s, goal[:2, 3]) for s in layout.others)]
    tiers = _tiers(options, goal, turns)
    for swept in passes if reach.fixed_base else (False,):  # a driving robot's arm: no sweep
        for tier in tiers:
            placement = _first_place(
                part, goal, tier, layout, reach, np.random.default_rng(order_seed), swept
            )
            if placement is not None:
                if not swept and reach.fixed_base:
                    LOG.warning("%s: no resting place keeps its carry clear; laid where picked", part.name)
                return placement
    return None


def _tiers(options, goal: np.ndarray, turns=(0.0,)) -> list[list]:
    """``options`` grouped by the downward quality of their best hold (0.1 steps, best first),
    then by how far the carry turns the part (:data:`TURN_TIER_RAD` steps, least first); each
    group keeps the options' order. ``turns[k]``: the yaw the robot turns between a pick on
    surface ``k`` of the layout and the goal (:func:`.layout_surfaces.station_turn`; 0 on the
    first), by which the goal's orientation is turned before the carry's turn is measured.

    Returns
    -------
    list of list of (option, surfaces)
        ``surfaces``: the indices of the layout's surfaces where the option is tried in that
        tier (None: every one; always so for one surface).
    """
    tiers: dict[tuple, dict] = {}
    for j, option in enumerate(options):
        pose, _, _, holds, _ = option
        down = -banded(_downward(holds[0], pose, goal), 0.1)
        for k, yaw in enumerate(turns):
            turned = goal[:3, :3] if yaw == 0.0 else rotation("z", yaw)[:3, :3] @ goal[:3, :3]
            turn = rotation_angle(pose[:3, :3], turned)
            tiers.setdefault((down, banded(turn, TURN_TIER_RAD)), {}).setdefault(j, set()).add(k)
    whole = set(range(len(turns)))
    return [
        [(options[j], None if on == whole else frozenset(on)) for j, on in tiers[key].items()]
        for key in sorted(tiers)
    ]


def _first_place(part, goal, entries, layout: Layout, reach: ReachModel, rng, swept: bool):
    options = [option for option, _ in entries]
    obstruction = layout.obstruction()
    sweeps = Obstruction.of_objects(layout.sweeps if swept else ())
    approaches = Obstruction.of_objects(() if reach.fixed_base else layout.sweeps)  # approach_room
    body = CollisionBody(decompose(part.mesh))  # one body, moved: a BVH build per pose is slow
    budget = MAX_SWEPT_PICKS
    progress = current()  # make_task's time limit and heartbeat, inside a long part
    positions, owners = layout_positions(layout, rng, goal)
    top = SurfaceTop.of(layout.resting, layout.surface.z)  # holds whose gripper hits it: skipped
    known_failing = doomed(reach, options, top, positions)
    tried = [  # per option: (P,) worth a check (free: taken does not change during the walk)
        (layout.free_at(lo, hi, positions) & ~failing.all(axis=0) & _on(owners, surfaces)).tolist()
        for ((_, lo, hi, _, _), surfaces), failing in zip(entries, known_failing)
    ]
    some_fail = [failing.any(axis=0).tolist() for failing in known_failing]
    rests = [rest_key(part, option[0]) for option in options]  # the drop tests' verdicts' keys
    owners = owners.tolist()  # ints: read once a position
    for i, xy in enumerate(positions):
        progress.tick(f"at x {xy[0]:.2f} y {xy[1]:.2f} m")
        surface = layout.surfaces[owners[i]]
        for j, (pose, _, _, holds, probability) in enumerate(options):
            if not tried[j][i] or surface.rests.get(rests[j]) is False:  # rolled off before
                continue
            failing = known_failing[j]
            if some_fail[j][i]:  # the same working holds: these fail the clearance here
                holds = [hold for hold, fails in zip(holds, failing[:, i]) if not fails]
            pick = pose.copy()
            pick[:2, 3] += xy
            if owners[i]:  # the options lie on the first surface's top
                pick[2, 3] += surface.z - layout.surface.z
            if sweeps.objects:
                body.set_pose(pick)
                if sweeps.hits(body.objects):
                    continue
            working = reach.working(pick, holds, obstruction)
            if not reach.fixed_base:  # no carry sweep: the picks' approaches kept clear instead
                working, sweep = driven_holds(reach, body, pick, working, obstruction, approaches)
                if working and stays(part, pick, surface):
                    return Placement(pick, working, probability, sweep)
                continue
            if not swept and working and working[0].is_pair and reach.fixed_base:  # coupled arms
                working = [h for h in working if hold_sweep(reach, h, pick, goal) is not None]
            if not working:
                continue
            if not stays(part, pick, surface):
                continue
            if not swept:
                return Placement(pick, working, probability)
            budget -= 1
            for k, hold in enumerate(working):
                sweep = hold_sweep(reach, hold, pick, goal, lambda objects: not obstruction.hits(objects))
                if sweep is not None:
                    for _, grasp in hold.grasps:  # the parts laid later keep out of its way
                        sweep += reach.gripper_at(pick, grasp)
                    return Placement(pick, [working[k], *working[:k], *working[k + 1 :]], probability, sweep)
            if budget <= 0:
                return None
    return None


def _on(owners: np.ndarray, surfaces) -> np.ndarray:
    """``(P,)`` bool: the positions whose surface index (``owners``) is one of ``surfaces``
    (None: every position)."""
    return np.ones(len(owners), dtype=bool) if surfaces is None else np.isin(owners, sorted(surfaces))


def take(layout: Layout, part: Part, pose: np.ndarray, sweep=()) -> None:
    """Mark the part's footprint as taken and add it to what the next grippers must miss."""
    lo, hi, _ = footprint(part.mesh, pose)
    layout.taken.append((lo, hi))
    layout.resting.append((part.mesh, pose))
    layout.sweeps.extend(sweep)
