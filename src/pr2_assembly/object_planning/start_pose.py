"""Is a pose free as a path's start? The object planner's own end-pose check, for callers.

A recovery (:mod:`pr2_assembly.pipeline.unstick`) asks it of a part the simulator left pressed
into a neighbour, before planning from there: the same probe, shrunk by the same contact
tolerance, that makes :func:`.object_planner.plan` refuse a start "in collision".
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from pr2_assembly.object_planning.object_planner import Scene, line_tolerance
from pr2_assembly.object_planning.part_probe import StepProbes


def start_check(scene: Scene, world_poses: dict, part: str) -> Callable[[np.ndarray], bool]:
    """A test ``free(pose) -> bool`` of ``part`` at a (4, 4) world pose among the obstacles and
    the other parts at ``world_poses`` (m), with the planner's contact tolerance."""
    return _probes(scene, world_poses, part).contact.free


def start_blockers(scene: Scene, world_poses: dict, part: str) -> Callable[[np.ndarray], set]:
    """``blockers(pose) -> set`` of the names of what ``part`` at a (4, 4) world pose touches,
    as :func:`start_check` measures it (empty: free)."""
    probes = _probes(scene, world_poses, part)

    def blockers(pose: np.ndarray) -> set:
        if probes.contact.free(pose):
            return set()
        return set(probes.blockers(pose, probes.contact.padding).split(", ")) - {"nothing"}

    return blockers


def _probes(scene: Scene, world_poses: dict, part: str) -> StepProbes:
    lengths = scene.lengths  # the object planner's paddings: margin, contact, room
    paddings = (lengths.clearance, line_tolerance(scene.task, lengths), lengths.room)
    return StepProbes.build(scene, world_poses, part, paddings)
