"""OMPL planning of one rigid part in ``SE3StateSpace`` between two collision-free poses.

The problem definition (space, bounds, start, goal, validity callback) is kept apart from the
planner, which is chosen by name. Poses are 4x4 world arrays (m); the callback receives the
part pose as a rotation (3, 3) and a translation (3,) and returns True when the pose is free.

Motion checking: OMPL's compound SE(3) space splits a motion into
``max(translation / (r E), half_angle / (r pi / 2))`` steps for resolution fraction ``r``
(``E`` = diagonal of the bounds; measured on OMPL 2.0.1), so a point at radius ``rho`` from the
part origin moves at most ``r (E + pi rho)`` between two checks. :func:`resolution_fraction`
inverts that for a wanted step in metres.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from pr2_assembly.model import work_clock
from pr2_assembly.model.errors import RequestError

_LOG = logging.getLogger(__name__)

PLANNERS = ("RRTConnect", "RRT", "KPIECE1", "BKPIECE1", "LBKPIECE1", "RRTstar", "BITstar")
"""OMPL geometric planners accepted by name; RRTConnect is the nearest relative of MSL's RRTExtExt."""
NOT_REPRODUCIBLE = {"PRM": "it grows its roadmap on a thread of its own, so one seed gives different plans"}
"""OMPL planners refused by name, and why (every plan must follow from its seed alone)."""

SHORTCUT_BATCH = 5  # shortcut attempts between two looks at the work clock
IDLE_BATCHES = 2  # shortcutting stops after this many batches in a row that change nothing
BATCHES_PER_STATE = 2  # ... or after this many batches per state of the path it started from
ValidityFn = Callable[[np.ndarray, np.ndarray], bool]


@dataclass
class TransferResult:
    """Outcome of one OMPL query.

    ``raw`` holds the planner's waypoints and ``smoothed`` the PathSimplifier output, both
    lists of (4, 4) poses from start to goal (empty when unsolved). ``checks`` counts calls of
    the validity callback during solve and simplification, which took ``ompl_s`` wall seconds
    (reported only: the work clock, :mod:`pr2_assembly.model.work_clock`, made the decisions).
    """

    solved: bool
    status: str
    raw: list = field(default_factory=list)
    smoothed: list = field(default_factory=list)
    checks: int = 0
    solve_s: float = 0.0
    simplify_s: float = 0.0
    relaxed: bool = False  # the search went on with the looser check (see plan_transfer)

    @property
    def ompl_s(self) -> float:
        """Wall time spent inside OMPL calls (s)."""
        return self.solve_s + self.simplify_s


def _ompl():
    """Import OMPL late, with a clear message when the bindings are missing."""
    try:
        from ompl import base, geometric, util
    except ImportError as exc:  # optional heavy dependency, as trimesh does with fcl
        raise ImportError(f"object planning needs OMPL's Python bindings (pip install ompl): {exc}") from exc
    util.setLogLevel(util.LOG_WARN)
    return base, geometric, util


def check_planner(name: str) -> str:
    """Return ``name`` if it is one of :data:`PLANNERS`, else raise :class:`RequestError`."""
    if name in NOT_REPRODUCIBLE:
        raise RequestError(f"planner {name!r} is not supported: {NOT_REPRODUCIBLE[name]}")
    if name not in PLANNERS:
        raise RequestError(f"unknown planner {name!r}; choose one of {', '.join(PLANNERS)}")
    return name


def seed_ompl(seed: int) -> None:
    """Seed OMPL's global seed generator; every RNG allocated afterwards is deterministic.

    OMPL logs an error when a seed is set after the first RNG exists; the new seed is still
    used for RNGs created later (planner, samplers, simplifier), so the message is silenced.
    """
    _, _, util = _ompl()
    util.setLogLevel(util.LOG_NONE)
    try:
        util.RNG.setSeed(int(seed) % (2**31 - 2) + 1)  # OMPL rejects 0
    finally:
        util.setLogLevel(util.LOG_WARN)


def make_space(lower, upper, rotation_weight: float = 1.0):
    """An ``SE3StateSpace`` whose translation is bounded by ``lower``/``upper`` (3,) in m.

    ``rotation_weight`` multiplies the SO(3) distance (half the rotation angle) in the metric.
    """
    base, _, _ = _ompl()
    space = base.SE3StateSpace()
    bounds = base.RealVectorBounds(3)
    for axis in range(3):
        bounds.setLow(axis, float(lower[axis]))
        bounds.setHigh(axis, float(upper[axis]))
    space.setBounds(bounds)
    space.setSubspaceWeight(1, float(rotation_weight))
    return space


def resolution_fraction(lower, upper, step_m: float, radius_m: float) -> float:
    """Validity-checking resolution (fraction of the extent) for at most ``step_m`` point motion.

    Parameters
    ----------
    lower, upper : (3,) arrays
        Translation bounds (m).
    step_m : float
        Wanted bound on the motion of any point of the part between two checks (m).
    radius_m : float
        Largest distance of a part point from the part frame origin (m).
    """
    extent = float(np.linalg.norm(np.asarray(upper, dtype=float) - np.asarray(lower, dtype=float)))
    return step_m / (extent + math.pi * radius_m)


def set_state(state, pose: np.ndarray) -> None:
    """Write a 4x4 pose into an ``SE3State``."""
    from scipy.spatial.transform import Rotation

    state.setXYZ(*(float(v) for v in pose[:3, 3]))
    x, y, z, w = Rotation.from_matrix(pose[:3, :3]).as_quat()
    rotation = state.rotation()
    rotation.x, rotation.y, rotation.z, rotation.w = float(x), float(y), float(z), float(w)


def quat_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    """Rotation matrix (3, 3) of a unit quaternion (ROS order x, y, z, w)."""
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def state_pose(state) -> np.ndarray:
    """The 4x4 pose of an ``SE3State``."""
    rotation = state.rotation()
    pose = np.eye(4)
    pose[:3, :3] = quat_matrix(rotation.x, rotation.y, rotation.z, rotation.w)
    pose[:3, 3] = (state.getX(), state.getY(), state.getZ())
    return pose


class CountingChecker:
    """The OMPL validity callback: state -> ``valid(rotation, translation)``, counted."""

    def __init__(self, valid: ValidityFn):
        self.valid = valid
        self.calls = 0

    def __call__(self, state) -> bool:
        self.calls += 1
        work_clock.tick()
        rotation = state.rotation()
        matrix = quat_matrix(rotation.x, rotation.y, rotation.z, rotation.w)
        return self.valid(matrix, np.array((state.getX(), state.getY(), state.getZ())))


def _allocate_planner(name: str, si):
    _, geometric, _ = _ompl()
    return getattr(geometric, check_planner(name))(si)


def _setup(space, checker: CountingChecker, start, goal, planner: str, fraction: float):
    """SimpleSetup with callback, resolution, start/goal and the named planner."""
    base, geometric, _ = _ompl()
    setup = geometric.SimpleSetup(space)
    setup.setStateValidityChecker(checker)
    si = setup.getSpaceInformation()
    si.setStateValidityCheckingResolution(fraction)
    # Any solution satisfies the objective: optimizing planners stop at their first path too;
    # shortening is the PathSimplifier's job.
    objective = base.PathLengthOptimizationObjective(si)
    objective.setCostThreshold(base.Cost(math.inf))
    setup.setOptimizationObjective(objective)
    states = []
    for pose in (start, goal):
        state = space.allocState()
        set_state(state, pose)
        states.append(state)
    setup.setStartAndGoalStates(states[0], states[1])
    setup.setPlanner(_allocate_planner(planner, si))
    return setup


def _path_poses(path) -> list[np.ndarray]:
    return [state_pose(path.getState(i)) for i in range(path.getStateCount())]


def _slerp_targets(poses: list[np.ndarray]) -> np.ndarray:
    """Rotations (N, 3, 3) slerped between the end rotations by fraction of translation length."""
    from scipy.spatial.transform import Rotation, Slerp

    steps = np.linalg.norm(np.diff([p[:3, 3] for p in poses], axis=0), axis=1)
    fractions = np.clip(
        np.concatenate([[0.0], np.cumsum(steps)]) / max(float(np.sum(steps)), 1e-12), 0.0, 1.0
    )
    ends = Rotation.from_matrix(np.stack([poses[0][:3, :3], poses[-1][:3, :3]]))
    return Slerp([0.0, 1.0], ends)(fractions).as_matrix()


def straighten_rotation(si, path, deadline: float = math.inf) -> int:
    """Give interior waypoints the slerped end orientation where both adjacent motions stay valid.

    RRT-style paths keep the random orientations of their samples; shortcutting keeps some of
    them when a straight connection is blocked. Waypoints are tried in order, each accepted
    only if the motions to its neighbours are valid, until ``deadline`` (work clock). Returns the
    number of waypoints changed.
    """
    count = path.getStateCount()
    if count < 3:
        return 0
    targets = _slerp_targets(_path_poses(path))
    changed = 0
    for i in range(1, count - 1):
        if work_clock.passed(deadline):
            break
        state = path.getState(i)
        backup = state_pose(state)
        pose = backup.copy()
        pose[:3, :3] = targets[i]
        set_state(state, pose)
        if si.checkMotion(path.getState(i - 1), state) and si.checkMotion(state, path.getState(i + 1)):
            changed += 1
        else:
            set_state(state, backup)
    return changed


def _simplify_until(simplifier, path, deadline: float) -> None:
    """OMPL's ``simplify`` (reduction, shortcuts, B-spline, until nothing improves) up to
    ``deadline`` (work clock: OMPL looks at it between its operations)."""
    if not work_clock.passed(deadline):
        simplifier.simplify(path, work_clock.until(deadline))
        work_clock.check_wall()


def shortcut_path(si, path, deadline: float) -> int:
    """Shortcut the path with the search's own motion checker, in small batches, until ``deadline``.

    Each batch is :data:`SHORTCUT_BATCH` attempts of OMPL's vertex reduction and partial
    shortcuts (one ``checkMotion`` each), so the work clock is read every few checks; it stops
    after :data:`IDLE_BATCHES` batches in a row that change nothing or
    :data:`BATCHES_PER_STATE` per state of the path, or at ``deadline`` (work clock: all counts,
    so the same seed smooths the same way on any machine). Returns the batches run.
    """
    if work_clock.passed(deadline):
        return 0
    _, geometric, _ = _ompl()
    simplifier = geometric.PathSimplifier(si)
    batches = idle = 0
    most = BATCHES_PER_STATE * path.getStateCount()
    while idle < IDLE_BATCHES and batches < most and not work_clock.passed(deadline):
        work_clock.check_wall()
        changed = simplifier.reduceVertices(path, SHORTCUT_BATCH, SHORTCUT_BATCH)
        if not work_clock.passed(deadline):
            changed = simplifier.partialShortcutPath(path, SHORTCUT_BATCH, SHORTCUT_BATCH) or changed
        idle = 0 if changed else idle + 1
        batches += 1
    return batches


def smooth_path(
    si, path, deadline: float = math.inf, rope: tuple[float, float] = (1.0, 0.1), thorough: bool = False
) -> None:
    """Shortcut the path and straighten its orientations, by ``deadline`` (work clock, s).

    Default: orientation straightening, :func:`shortcut_path`, straightening again, each
    looking at the work clock between checks, so the smoothing ends by ``deadline`` (the free-flying
    paths: the bench found OMPL's full ``simplify`` costing up to 10 times the search).

    ``thorough`` (a path the PR2 must carry): OMPL's full ``simplify`` until nothing improves
    (``rope``: kept for callers, OMPL's defaults are used), before and after the orientation
    straightening, still ending by ``deadline``. The smoother path passes the arm planner's IK
    check more often, which saves whole attempts (bookshelf: 0.95 of the paths verified against
    0.8, two thirds of the CPU time).
    """
    _, geometric, _ = _ompl()
    if thorough:
        simplifier = geometric.PathSimplifier(si)
        straighten_rotation(si, path, deadline)
        _simplify_until(simplifier, path, deadline)
        if straighten_rotation(si, path, deadline):
            _simplify_until(simplifier, path, deadline)
        return
    straighten_rotation(si, path, deadline)
    shortcut_path(si, path, deadline)
    straighten_rotation(si, path, deadline)


@work_clock.one_search_at_a_time
def plan_transfer(
    valid: ValidityFn,
    start: np.ndarray,
    goal: np.ndarray,
    bounds: tuple[np.ndarray, np.ndarray],
    *,
    planner: str = "RRTConnect",
    time_budget_s: float = 1.0,
    seed: int = 0,
    fraction: float = 1e-3,
    radius_m: float | None = None,
    smooth: bool = True,
    deadline: float | None = None,
    rope: tuple[float, float] = (1.0, 0.1),
    thorough: bool = False,
    smooth_s: float = math.inf,
    relaxed: tuple[ValidityFn, float] | None = None,
) -> TransferResult:
    """Plan a free path of the part from ``start`` to ``goal`` (4x4) with OMPL.

    Parameters
    ----------
    valid : callable
        ``valid(rotation (3, 3), translation (3,)) -> bool``, one collision query.
    bounds : ((3,), (3,))
        Translation bounds of the part frame origin (m).
    planner, time_budget_s, seed
        Planner name (one of :data:`PLANNERS`), work budget of ``solve`` (work clock s), OMPL seed.
    fraction : float
        State validity checking resolution (see :func:`resolution_fraction`).
    radius_m : float, optional
        Part radius (m). When given, the metric weighs rotation by it (translation +
        ``radius_m`` x angle bounds the motion of every part point), so that nearest-neighbour
        queries of small parts are not dominated by orientation; default: OMPL's weight 1.
    smooth : bool
        Smooth with :func:`smooth_path` (OMPL's PathSimplifier plus orientation straightening).
    deadline : float, optional
        Work clock count (units: :func:`~pr2_assembly.model.work_clock.deadline`) by which the
        smoothing ends (default: ``time_budget_s`` from now):
        the search and the smoothing together stay within it.
    rope : (float, float)
        Step and tolerance of the rope shortcut (see :func:`smooth_path`).
    thorough : bool
        Smooth until nothing improves (a path the PR2 must carry, see :func:`smooth_path`).
    smooth_s : float
        Most work seconds the smoothing may take after the search (still ending by ``deadline``).
    relaxed : (callable, float), optional
        ``(valid, after_s)``: when the search has no path after ``after_s`` work seconds, the same
        search (its trees: every state and motion valid for ``valid`` already) goes on with the
        looser ``valid`` (a smaller margin) for the rest of ``time_budget_s``;
        ``result.relaxed`` says so. The smoothing then uses the looser check too.

    Raises
    ------
    WallCapError
        An enclosing wall cap (:func:`pr2_assembly.model.work_clock.wall_cap`) passed.
    """
    search_end = work_clock.deadline(time_budget_s)  # units: where the search part ends
    deadline = search_end if deadline is None else deadline
    seed_ompl(seed)  # before anything allocates an RNG
    space = make_space(*bounds, rotation_weight=1.0 if radius_m is None else 2.0 * radius_m)
    checker = CountingChecker(valid)
    setup = _setup(space, checker, start, goal, planner, fraction)
    began = time.perf_counter()
    first_s = float(time_budget_s) if relaxed is None else min(relaxed[1], float(time_budget_s))
    status = work_clock.solve(setup, first_s)
    relax = relaxed is not None and not setup.haveExactSolutionPath()
    if relax:  # the same trees grow on with the looser check
        checker.valid = relaxed[0]
        status = work_clock.solve(setup, work_clock.left_s(search_end))
    result = TransferResult(solved=bool(setup.haveExactSolutionPath()), status=status.asString())
    result.relaxed = relax
    result.solve_s = time.perf_counter() - began
    if result.solved:
        path = setup.getSolutionPath()
        result.raw = _path_poses(path)
        began = time.perf_counter()
        if smooth:
            end = min(deadline, work_clock.deadline(smooth_s))
            smooth_path(setup.getSpaceInformation(), path, end, rope, thorough)
        result.simplify_s = time.perf_counter() - began
        result.smoothed = _path_poses(path)
    result.checks = checker.calls
    setup.clear()
    _LOG.debug("%s: %s in %.3f s, %d checks", planner, result.status, result.ompl_s, result.checks)
    return result
