"""IK benchmark: the closed-form PR2 arm IK against KDL NR_JL and IKFast, on the same poses.

Protocol (TRAC-IK README, reference 2.1): ``n`` random reachable targets = FK of uniform random
joint values inside the soft limits (continuous joints uniform in [-pi, pi]); every query seeded
at the mid-range pose; a solve counts only if it takes at most 5 ms of CPU time and its answer
has FK error <= 1e-5 m and <= 1e-4 rad (and, for the closed form and IKFast, lies inside the
soft limits). The cap is on the solving thread's CPU time (``time.thread_time``) because on a
shared machine a solve descheduled for 5 ms of wall time did not fail; the wall-clock rate is
reported beside it. Mean times include failed solves; each solver's time includes building its
arguments (KDL's JntArray/Frame, IKFast's lists).
Baselines: :mod:`ik_baselines` (same URDF chain; IKFast's base_link poses are converted).
"""

from __future__ import annotations

import gc
import json
import logging
import time
from pathlib import Path

import numpy as np

from pr2_assembly.bench import ompl_db
from pr2_assembly.bench.ik_baselines import IkFastSolver, KdlSolver
from pr2_assembly.model.msl_format import DEFAULT_TORSO_M
from pr2_assembly.robot.kinematics import ArmKinematics

_LOG = logging.getLogger(__name__)

TIME_CAP_S = 0.005
POSITION_TOL_M = 1e-5
ROTATION_TOL_RAD = 1e-4
SOLVERS = ("closed_form", "kdl", "ikfast")
"""Solver keys of the result and of ``bench/data/ik_times*.json``."""
_PREFIX = {"closed_form": "", "kdl": "kdl_", "ikfast": "ikfast_"}


def sample_targets_q(arm: ArmKinematics, n: int, seed: int) -> np.ndarray:
    """(n, 7) uniform random joints inside the soft limits (continuous joints in [-pi, pi])."""
    rng = np.random.default_rng(seed)
    lower = np.where(arm.continuous, -np.pi, arm.lower)
    upper = np.where(arm.continuous, np.pi, arm.upper)
    return np.array([rng.uniform(lower, upper) for _ in range(n)]).reshape(n, 7)


def sample_targets(arm: ArmKinematics, n: int, seed: int) -> list[np.ndarray]:
    """``n`` reachable tool poses (4, 4): FK of :func:`sample_targets_q`."""
    return [arm.fk(q) for q in sample_targets_q(arm, n, seed)]


def time_solves(solve, targets, seed: np.ndarray) -> tuple[list, np.ndarray, np.ndarray]:
    """Answers and per-solve (wall, CPU) times of ``solve(target, seed) -> q or None``.

    One untimed solve first (as ``timeit`` users warm up); the garbage collector is off while
    timing (as ``timeit`` does).

    Returns
    -------
    answers : list of (7,) ndarray or None
    wall_s, cpu_s : (n,) ndarray
        ``time.perf_counter`` and ``time.thread_time`` differences (s).
    """
    answers, wall, cpu = [], np.empty(len(targets)), np.empty(len(targets))
    solve(targets[0], seed)  # one untimed call: lazy imports, loaded kernels, warm caches
    gc_was_enabled = gc.isenabled()
    gc.disable()
    try:
        for i, target in enumerate(targets):
            w0, c0 = time.perf_counter(), time.thread_time()
            answers.append(solve(target, seed))
            cpu[i], wall[i] = time.thread_time() - c0, time.perf_counter() - w0
    finally:
        if gc_was_enabled:
            gc.enable()
    return answers, wall, cpu


def correct(arm: ArmKinematics, answers, targets, check_limits: bool) -> np.ndarray:
    """(n,) bool: the answer exists, is inside the limits (if checked) and within tolerance."""
    out = np.zeros(len(targets), dtype=bool)
    for i, (q, target) in enumerate(zip(answers, targets, strict=True)):
        if q is None or (check_limits and not arm.within_limits(q)):
            continue
        position, rotation = arm.pose_error(q, target)
        out[i] = position <= POSITION_TOL_M and rotation <= ROTATION_TOL_RAD
    return out


def score(arm, solve, targets, check_limits: bool) -> dict:
    """Rates and times of one solver on ``targets``, seeded at ``arm.mid``.

    Returns
    -------
    dict
        ``rate`` (5 ms CPU cap), ``rate_wall`` (5 ms wall cap), ``mean_ms``, ``median_ms``
        (wall), ``cpu_mean_ms``, ``cpu_median_ms``, and the raw ``wall_ms``, ``cpu_ms`` (n,) and
        ``correct`` (n,) bool.
    """
    answers, wall, cpu = time_solves(solve, targets, arm.mid)
    ok = correct(arm, answers, targets, check_limits)
    return {
        "rate": float(np.mean(ok & (cpu <= TIME_CAP_S))),
        "rate_wall": float(np.mean(ok & (wall <= TIME_CAP_S))),
        "mean_ms": 1e3 * float(wall.mean()),
        "median_ms": 1e3 * float(np.median(wall)),
        "cpu_mean_ms": 1e3 * float(cpu.mean()),
        "cpu_median_ms": 1e3 * float(np.median(cpu)),
        "wall_ms": 1e3 * wall,
        "cpu_ms": 1e3 * cpu,
        "correct": ok,
    }


def _closed_form_solve(arm: ArmKinematics):
    def solve(target, seed):
        result = arm.ik(target, seed)
        return result.q if result.success else None

    return solve


def run_ik_benchmark(
    n: int = 10000, seed: int = 0, side: str = "right", torso_height: float = DEFAULT_TORSO_M
) -> dict:
    """Run the protocol for the closed-form IK, KDL NR_JL and IKFast, side by side.

    Parameters
    ----------
    n : int
        Number of random targets.
    seed : int
        Seed of the target generator.
    side : str
        ``"right"`` or ``"left"``.
    torso_height : float
        torso_lift_joint (m) IKFast is held at (the targets are in torso_lift_link).

    Returns
    -------
    dict
        ``n``, ``side``, ``solvers``: {solver key: :func:`score` dict} for :data:`SOLVERS`.
    """
    arm = ArmKinematics(side)
    targets = sample_targets(arm, n, seed)
    _LOG.info("ik benchmark: %d targets, %s arm", n, arm.side)
    solvers = {
        "closed_form": (_closed_form_solve(arm), True),
        "kdl": (KdlSolver(arm).solve, False),
        "ikfast": (IkFastSolver(arm, torso_height).solve, True),
    }
    scores = {}
    for name, (solve, check_limits) in solvers.items():
        scores[name] = score(arm, solve, targets, check_limits)
        found = scores[name]
        _LOG.info(
            "%s: rate %.4f, mean %.3f ms wall, %.3f ms CPU",
            name,
            found["rate"],
            found["mean_ms"],
            found["cpu_mean_ms"],
        )
    return {"n": n, "side": arm.side, "solvers": scores}


def summary_rows(result: dict) -> list[dict]:
    """One table row a solver: rates and wall/CPU mean and median (ms)."""
    keys = ("rate", "rate_wall", "mean_ms", "median_ms", "cpu_mean_ms", "cpu_median_ms")
    return [
        {"solver": name, "n": result["n"], "side": result["side"], **{k: found[k] for k in keys}}
        for name, found in result["solvers"].items()
    ]


def write_times(result: dict, folder: Path, variant: str = "") -> list[Path]:
    """Per-solve times as ``{solver: [ms, ...]}``: ``ik_times.json`` (CPU), ``ik_times_wall.json``
    (``ik_times-<variant>.json`` ... for a sweep of other arguments: :meth:`.sweep.Options.named`).

    Values are rounded to 0.1 us; the order is the targets' order for every solver.
    """
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for key, name in (("cpu_ms", "ik_times"), ("wall_ms", "ik_times_wall")):
        data = {s: np.round(found[key], 4).tolist() for s, found in result["solvers"].items()}
        path = folder / f"{name}{'-' + variant if variant else ''}.json"
        path.write_text(json.dumps(data, separators=(",", ":")) + "\n")
        paths.append(path)
    return paths


# "time" is CPU time, the figure the machine's load does not inflate
OMPL_PROPERTIES = ompl_db.properties(
    "time_s",
    ("wall_time", "REAL", "wall_s"),
    ("correct", "BOOLEAN", "correct"),
)


def ompl_runs(result: dict) -> list[dict]:
    """Every solve as an OMPL benchmark run: experiment ``ik_<side>``, planner = solver, seed =
    the target's index; solved = a correct answer within the 5 ms CPU cap."""
    runs = []
    for name, found in result["solvers"].items():
        for k, (cpu, wall, ok) in enumerate(zip(found["cpu_ms"], found["wall_ms"], found["correct"])):
            run = {"world": f"ik_{result['side']}", "planner": name, "seed": k, "correct": bool(ok)}
            runs.append(
                run
                | {"time_s": cpu / 1e3, "wall_s": wall / 1e3, "success": bool(ok) and cpu <= 1e3 * TIME_CAP_S}
            )
    return runs


def write_database(result: dict, options) -> Path:
    """The solves as OMPL logs converted into ``<data_dir>/ik.db`` (:func:`ompl_db.to_database`;
    ``options``: a :class:`sweep.Options`)."""
    runs = ompl_runs(result)
    return ompl_db.to_database(
        runs,
        options.named("ik"),
        options,
        OMPL_PROPERTIES,
        description="one IK solve a run",
        time_limit_s=TIME_CAP_S,
    )


def format_ik_line(result: dict) -> str:
    """``ik: n=<n> rate=<r> mean_ms=<t> kdl_rate=<r> kdl_mean_ms=<t> ikfast_rate=<r> ikfast_mean_ms=<t>``.

    Rates as fractions (5 ms CPU cap), means of wall time.
    """
    parts = [f"ik: n={result['n']}"]
    for name in SOLVERS:
        found = result["solvers"][name]
        parts.append(f"{_PREFIX[name]}rate={found['rate']:.4f} {_PREFIX[name]}mean_ms={found['mean_ms']:.3f}")
    return " ".join(parts)


def main() -> None:
    """Run the default benchmark and log the summary line."""
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    _LOG.info(format_ik_line(run_ik_benchmark()))


if __name__ == "__main__":
    main()
