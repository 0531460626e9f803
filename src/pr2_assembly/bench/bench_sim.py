"""Simulation benchmark: real-time factor and tracking error executing the table scene's motions.

Motions: ``trajectories`` given by the caller, or the arm planner's plan of the task (task ->
object -> arm planners in process; if a step cannot be planned, the steps before it), executed
step by step as the pipeline does (gripper commands, trajectories, settling); then, as a second
row, a synthetic set: each arm, then both together, swept through joint-space waypoints clear of
the table at the pr2_moveit_config limits (30 s of simulated time). Only execution is timed (not
planning or building the world). Last line, from the first row:
``sim: rtf=<x> max_tracking_err_rad=<e>``.
"""

from __future__ import annotations

import logging
import time
from pathlib import Path

import numpy as np

from pr2_assembly.arm_planning import JointTrajectory, time_parameterize
from pr2_assembly.bench import ompl_db, sweep
from pr2_assembly.model import load_task
from pr2_assembly.robot import robot_model
from pr2_assembly.robot.robot_model import home
from pr2_assembly.simulation import Simulation

_LOG = logging.getLogger(__name__)

# Right-arm waypoints (rad) above the table and beside it; the left arm mirrors them.
SWEEP_RIGHT = (
    (-0.9, -0.2, -0.8, -1.6, 1.0, -0.8, 1.5),
    (-1.6, 0.1, -0.3, -1.0, -1.0, -1.5, -1.5),
    (-1.1, -0.3, -1.4, -0.6, 2.0, -0.5, 3.0),
    (-1.3, 0.0, 0.0, -2.0, 0.0, -1.0, 0.0),
)
MIRROR = np.array([-1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0])  # pan and roll joints change sign


def _mirrored(side: str, right_q) -> np.ndarray:
    return np.asarray(right_q, dtype=float) * (MIRROR if side == "left" else 1.0)


def synthetic_trajectories() -> list[list[JointTrajectory]]:
    """Groups of trajectories to run together: right sweep, left sweep, both arms at once."""
    out = []
    for sides in (("right",), ("left",), ("right", "left")):
        names = sum((robot_model.arm_joint_names(side) for side in sides), ())
        path = [np.concatenate([home(side) for side in sides])]
        path += [np.concatenate([_mirrored(side, q) for side in sides]) for q in SWEEP_RIGHT]
        limits = [robot_model.moveit_joint_limits(name) for name in names]
        vmax, amax = [v for v, _a in limits], [a for _v, a in limits]
        out.append([time_parameterize(np.array(path), vmax, amax, joint_names=names)])
    return out


def planned_motions(task, seed: int = 0, time_budget_s: float = 5.0):
    """The arm planner's step motions for ``task``, or for the longest prefix of its steps that
    plans; ``(motions, planned steps, total steps)`` or None if nothing plans (or it raises)."""
    try:
        from pr2_assembly import arm_planning, object_planning, task_planning

        order = task_planning.plan(task)
        steps = list(order.steps) if order.success else []
        total = len(steps)
        while steps:
            paths = object_planning.plan(
                task, steps, planner="RRTConnect", time_budget_s=time_budget_s, seed=seed
            )
            arms = arm_planning.plan(task, steps, paths.paths, seed=seed) if paths.success else None
            if arms is not None and arms.success:
                return list(arms.motions), len(steps), total
            failed = arms.failed_part if arms is not None else paths.failed_part
            _LOG.warning("planning failed at %s; trying the steps before it", failed or "the last step")
            cut = next((k for k, step in enumerate(steps) if step.part == failed), len(steps) - 1)
            steps = steps[:cut]
    except Exception as exc:  # any planner failure means: fall back to the synthetic set
        _LOG.warning("arm planner unusable (%s: %s)", type(exc).__name__, exc)
    return None


def _execute(sim: Simulation, item) -> tuple[float, bool, str]:
    """Run a StepMotion (gripper commands, trajectories, then settling) or a list of trajectories;
    returns (max tracking error rad, success, message)."""
    if not hasattr(item, "segments"):
        result = sim.execute_many(list(item))
        return result.max_tracking_error_rad, result.success, result.message
    worst, ok, message = 0.0, True, "executed"
    for segment in item.segments:
        for command in segment.gripper:
            sim.command_gripper(command.side, command.position_m, command.max_effort_n)
        if segment.trajectory is not None:
            result = sim.execute_many(list(segment.per_arm().values()))
            worst = max(worst, result.max_tracking_error_rad)
            if not result.success:
                ok, message = False, f"{item.part} {segment.kind}: {result.message}"
    sim.run_until_settled()
    return worst, ok, message


def _measure(task, source: str, items) -> dict:
    """Execute ``items`` on a fresh simulation of ``task``; one result row."""
    sim = Simulation(task)
    started = time.perf_counter()
    outcomes = [_execute(sim, item) for item in items]
    wall = time.perf_counter() - started
    err = max((worst for worst, _ok, _m in outcomes), default=0.0)
    failures = "; ".join(m for _w, ok, m in outcomes if not ok) or "none"
    row = {
        "scene": task.name,
        "source": source,
        "items": len(outcomes),
        "sim_s": round(sim.time_s, 3),
        "wall_s": round(wall, 3),
        "rtf": round(sim.time_s / wall, 2) if wall else 0.0,
        "max_tracking_err_rad": round(err, 5),
        "failures": failures,
        "success": failures == "none",
    }
    _LOG.info("sim bench: %s", row)
    return row


def run(task_dir, trajectories=None, plan: bool = True, options=None) -> tuple[list[dict], str]:
    """Benchmark the simulation on the task in ``task_dir`` (normally ``worlds/table``).

    Parameters
    ----------
    task_dir : path
    trajectories : list of list of JointTrajectory, optional
        Groups to execute (each group runs its trajectories together).
    plan : bool
        Try the arm planner when no trajectories are given.
    options : sweep.Options, optional
        Where the OMPL log and ``sim.db`` go (default: ``out/bench/sim``, ``bench/data``).

    Returns
    -------
    rows : list of dict
        One row per motion source (given or planned, then the synthetic sweeps) with simulated
        time (s, settling included), wall time (s), real-time factor and max tracking error
        (rad), read back from ``sim.db``.
    last_line : str
        From the first row (the planned motions when the planner works).
    """
    task = load_task(Path(task_dir))
    rows = []
    if trajectories is not None:
        rows.append(_measure(task, "given", trajectories))
    elif plan and (planned := planned_motions(task)) is not None:
        motions, done, total = planned
        rows.append(_measure(task, f"arm_planner ({done}/{total} steps)", motions))
    rows.append(_measure(task, "synthetic sweeps", synthetic_trajectories()))
    first = (rows := _through_database(rows, options))[0]
    return rows, f"sim: rtf={first['rtf']:.1f} max_tracking_err_rad={first['max_tracking_err_rad']:.4f}"


# a run: one motion source executed ("time": its wall seconds)
OMPL_PROPERTIES = ompl_db.properties(
    "wall_s",
    ("sim_time", "REAL", "sim_s"),
    ("real_time_factor", "REAL", "rtf"),
    ("max_tracking_error", "REAL", "max_tracking_err_rad"),
    ("items", "INTEGER", "items"),
    ("source", "VARCHAR(128)", "source"),
    ("failures", "VARCHAR(512)", "failures"),
)
TABLE_KEYS = ("scene", "source", "items", "sim_s", "wall_s", "rtf", "max_tracking_err_rad", "failures")


def _config(source: str) -> str:
    """The planner configuration of a motion source: ``arm_planner``, ``synthetic``, ``given``."""
    return source.split()[0]


def _through_database(rows: list[dict], options) -> list[dict]:
    """The rows as OMPL runs into ``sim.db``, and the table's rows read back from it."""
    runs = [row | {"world": row["scene"], "planner": _config(row["source"]), "seed": 0} for row in rows]
    options = options or sweep.Options(workers=1)
    database = ompl_db.to_database(
        runs,
        options.named("sim"),
        options,
        OMPL_PROPERTIES,
        description="execute the motions in ODE, one source a run",
    )
    order = [run["planner"] for run in runs]  # the database holds its logs sorted by name
    back = sorted(ompl_db.load_runs(database, OMPL_PROPERTIES), key=lambda r: order.index(r["planner"]))
    return [{"scene": r["world"], **{key: r[key] for key in TABLE_KEYS[1:]}} for r in back]


if __name__ == "__main__":
    logging.basicConfig(level=logging.INFO)
    rows, line = run(robot_model.package_root() / "worlds" / "table", plan=False)
    _LOG.info("%s", rows)
    _LOG.info("%s", line)
