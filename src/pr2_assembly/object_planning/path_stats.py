"""What an object plan reports about its paths: lengths, rotations, search statistics."""

from __future__ import annotations

import itertools
import logging
import math
from collections.abc import Sequence

import numpy as np

from pr2_assembly.model.geometry import pose_error, rotation_angle
from pr2_assembly.model.plan_types import PartPath, Step
from pr2_assembly.object_planning.object_transfer import StepStats

_LOG = logging.getLogger("pr2_assembly.object_planning.object_planner")  # the planner's log, as before


def path_length(poses) -> float:
    """Sum of the translation distances (m) between consecutive poses (N, 4, 4)."""
    points = np.asarray(poses)[:, :3, 3]
    return float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))


def path_rotation(poses) -> float:
    """Sum of the rotation angles (rad) between consecutive poses (N, 4, 4)."""
    return float(sum(rotation_angle(a[:3, :3], b[:3, :3]) for a, b in itertools.pairwise(poses)))


def part_path(step: Step, poses: list, phases: list, planner: str, elapsed: float) -> PartPath:
    straight_length, straight_rotation = pose_error(step.start, step.target)
    return PartPath(
        part=step.part,
        poses=np.asarray(poses),
        phases=tuple(phases),
        length_m=path_length(poses),
        rotation_rad=path_rotation(poses),
        straight_length_m=straight_length,
        straight_rotation_rad=straight_rotation,
        planner=planner,
        planning_time_s=elapsed,
    )


def plan_stats(paths: Sequence[PartPath], step_stats: Sequence[StepStats]) -> dict:
    checks = sum(s.checks for s in step_stats)
    ompl_s = sum(s.ompl_s for s in step_stats)
    straight = sum(p.straight_length_m for p in paths)
    return {
        "validity_checks": checks,
        "ompl_time_s": ompl_s,
        "search_time_s": sum(s.search_s for s in step_stats),
        "smooth_time_s": sum(s.smooth_s for s in step_stats),
        "least_clearance": min((p.clearance for p in paths), default=math.nan),
        "checks_per_s": checks / ompl_s if ompl_s > 0 else 0.0,
        "length_m": sum(p.length_m for p in paths),
        "straight_length_m": straight,
        "length_ratio": sum(p.length_m for p in paths) / straight if straight > 0 else float("nan"),
        "rotation_rad": sum(p.rotation_rad for p in paths),
        "straight_rotation_rad": sum(p.straight_rotation_rad for p in paths),
        "unsmoothed_paths": sum(not s.smoothed for s in step_stats[: len(paths)]),
        "unverified_paths": sum(s.unverified for s in step_stats),
        "parts": [
            {
                "part": p.part,
                "checks": s.checks,
                "ompl_time_s": s.ompl_s,
                "smoothed": s.smoothed,
                "carrier": s.carrier,
                "transfer": s.kind,
                "margin": p.margin,
                "clearance": p.clearance,
            }
            for p, s in zip(paths, step_stats)
        ],
    }


def log_path(k: int, n: int, step: Step, path: PartPath) -> None:
    ratio = path.length_m / path.straight_length_m if path.straight_length_m > 1e-6 else float("nan")
    _LOG.info(
        "step %d/%d %s (%s): %.2f s, length %.3f m (straight %.3f, x%.2f), rotation %.0f deg (straight %.0f)",
        k, n, step.part, step.stage, path.planning_time_s, path.length_m, path.straight_length_m, ratio,
        math.degrees(path.rotation_rad), math.degrees(path.straight_rotation_rad),
    )  # fmt: skip
