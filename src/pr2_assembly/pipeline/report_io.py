"""Write report.json and plan.json atomically (a crash never leaves a half-written file)."""

from __future__ import annotations

import json
import math
import os
import re
from pathlib import Path

import numpy as np

from pr2_assembly.model.geometry import quat_from_pose


def write_json_atomic(path: Path, data) -> Path:
    """Write ``data`` as JSON to ``path`` via a temporary file in the same folder and a rename.

    On any error the temporary file is removed and an existing ``path`` is left as it was.
    """
    return write_text_atomic(path, json.dumps(data, indent=1, default=_plain))


def write_text_atomic(path: Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically (temporary file + fsync + rename).

    The temporary file is ``.<name>.<pid>.tmp`` next to ``path``: a process killed mid-write
    leaves one that :func:`remove_stale_temp_files` recognises.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    temp = path.parent / f".{path.name}.{os.getpid()}.tmp"
    try:
        with open(temp, "w") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(temp, path)
    except BaseException:
        temp.unlink(missing_ok=True)
        raise
    return path


_TEMP_NAMES = (
    re.compile(r"^\..+\.\d+\.tmp$"),  # write_text_atomic's
    re.compile(r"^tmp[a-z0-9_]{8}\.tmp$"),  # tempfile's, written by earlier versions
)


def remove_stale_temp_files(folder: Path) -> list[str]:
    """Remove the temporary files killed writers left in ``folder``; returns their names.

    Only safe while no other writer uses ``folder`` (the caller holds its lock).
    """
    removed = []
    for entry in folder.iterdir() if folder.is_dir() else ():
        if entry.is_file() and any(p.match(entry.name) for p in _TEMP_NAMES):
            entry.unlink(missing_ok=True)
            removed.append(entry.name)
    return removed


def _plain(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return str(value)


def pose_list(pose: np.ndarray) -> list[float]:
    """4x4 -> [x, y, z, qx, qy, qz, qw] rounded to 0.1 mm / 1e-6."""
    return [round(float(v), 6) for v in (*pose[:3, 3], *quat_from_pose(pose))]


def plan_dict(report) -> dict:
    """The plan itself: order (steps), part paths and arm trajectories.

    Whatever was planned before the run stopped: a run interrupted before it planned anything
    (no report yet, or no task plan) has an empty plan.
    """
    task_plan = getattr(report, "task_plan", None)
    steps = task_plan.steps if task_plan else ()
    out = {"order": [_step(s) for s in steps], "paths": [], "motions": []}
    if getattr(report, "object_plan", None) is not None:
        out["paths"] = [_path(p) for p in report.object_plan.paths]
    if getattr(report, "arm_plan", None) is not None:
        out["motions"] = [_motion(m) for m in report.arm_plan.motions]
    if getattr(report, "base_plan", None) is not None:
        out["base_moves"] = [_base_move(m) for m in report.base_plan.moves]
    if getattr(report, "recovery_plans", None):  # only a run that recovered has them
        out["recoveries"] = [_recovery(r) for r in report.recovery_plans]
    return out


def _recovery(plan: dict) -> dict:
    """A replan from the simulated state (:mod:`.recovery`): its steps, paths and motions."""
    return {
        "order": [_step(s) for s in plan["steps"]],
        "paths": [_path(p) for p in plan["object_plan"].paths],
        "motions": [_motion(m) for m in plan["arm_plan"].motions],
    }


def _base_move(move) -> dict:
    drive = move.trajectory
    return {**move.as_dict(), "times": drive.times.tolist(), "positions": drive.positions.tolist()}


def _step(step) -> dict:
    return {
        "part": step.part,
        "stage": step.stage,
        "start": pose_list(step.start),
        "target": pose_list(step.target),
        "depart": np.round(step.depart, 6).tolist(),
        "approach": np.round(step.approach, 6).tolist(),
        "reason": step.reason,
    }


def _path(path) -> dict:
    return {
        "part": path.part,
        "planner": path.planner,
        "length_m": path.length_m,
        "rotation_rad": path.rotation_rad,
        "straight_length_m": path.straight_length_m,
        "straight_rotation_rad": path.straight_rotation_rad,
        "clearance": None if math.isnan(path.clearance) else path.clearance,  # task units; None: not measured
        "margin": None if math.isnan(path.margin) else path.margin,
        "poses": [pose_list(p) for p in path.poses],
        "phases": list(path.phases),
    }


def _motion(motion) -> dict:
    segments = []
    for seg in motion.segments:
        entry = {
            "kind": seg.kind,
            "arms": list(seg.arms),
            "gripper": [
                {"arm": g.side, "position": g.position_m, "max_effort": g.max_effort_n} for g in seg.gripper
            ],
        }
        if seg.trajectory is not None:
            traj = seg.trajectory
            entry.update(
                joint_names=list(traj.joint_names),
                times=np.round(traj.times, 4).tolist(),
                positions=np.round(traj.positions, 5).tolist(),
            )
        segments.append(entry)
    return {
        "part": motion.part,
        "arms": list(motion.arms),
        "grasps": list(motion.grasp_names),
        "segments": segments,
    }
