"""A push on its own: one closed gripper pushes a part from its release to its goal.

:func:`plan_push` is the push-home motion (:func:`.push_step.push_segments`) without the carry
before it, for a part that already lies where its push starts: a recovery slides a fallen part
along the table to where it can be picked (:mod:`pr2_assembly.pipeline.slide`). Units m, rad.
"""

from __future__ import annotations

from pr2_assembly.arm_planning.arm_planner import _joint_segment, make_planner
from pr2_assembly.arm_planning.arm_types import Failure, StepMotion
from pr2_assembly.arm_planning.held_carry import set_static
from pr2_assembly.arm_planning.push_motion import PUSHERS
from pr2_assembly.arm_planning.push_step import push_segments


def plan_push(task, part_name: str, pushers=PUSHERS, **options) -> StepMotion | Failure:
    """The motion that pushes ``part_name`` of ``task`` from its release (its ``push`` back from
    its goal) to its goal with one closed gripper (:func:`.push_step.push_segments`: ``move``,
    ``approach``, ``push``, ``retreat``), the arms starting at ``start_q``; or the Failure.
    ``pushers``: the (roll, lift, pitch[, inset]) tried; ``options`` as :func:`make_planner`'s."""
    planner = make_planner(task, **options)
    segments = push_segments(planner, task.part(part_name), _joint_segment, set_static, pushers)
    if isinstance(segments, Failure):
        return segments
    sides = tuple(dict.fromkeys(side for segment in segments for side in segment.arms))
    return StepMotion(part_name, sides, ("push",) * len(sides), tuple(segments), 0, 0.0, ())
