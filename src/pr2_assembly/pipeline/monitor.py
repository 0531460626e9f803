"""Monitoring: after every executed segment, the simulated state against the plan.

:class:`Monitor` knows where every part should be now (``expected``: a part still lying at its
start, a placed part at its step's target) and which part the step carries. After each segment
:meth:`Monitor.check` compares the simulator's part poses with that, using the run's tolerances,
and returns the deviations as typed :class:`Event` s:

* ``slipped`` - the grasp of the carried part broke (the simulator says so) during the segment;
* ``dropped`` - at the end of the carry the part is not where the plan put it, without a slip
  (the hand let it go);
* ``misplaced`` - after the release the part is off its target beyond the tolerance;
* ``toppled`` - as misplaced or knocked, but tilted more than :data:`TOPPLE_RAD`;
* ``knocked`` - a part other than the carried one moved away from where it should lie.

A step whose motion ends holding its part (pick, drive, place) has its part checked only where
its other half releases it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pr2_assembly.model.geometry import pose_error

TOPPLE_RAD = 0.35  # the simulator's fall tilt: a part tilted more lies on another face
EVENT_KINDS = ("slipped", "dropped", "misplaced", "knocked", "toppled")


@dataclass(frozen=True)
class Event:
    """A deviation: ``kind`` (:data:`EVENT_KINDS`), the part, the step (1-based) and segment
    it was seen after, and the measured error against where the part should be (m, rad)."""

    kind: str
    part: str
    step: int
    segment: str
    error_m: float
    error_rad: float

    @property
    def error_mm(self) -> float:
        return round(self.error_m * 1000.0, 1)

    def as_dict(self) -> dict:
        return {
            "step": self.step,
            "event": self.kind,
            "part": self.part,
            "segment": self.segment,
            "error_mm": self.error_mm,
            "error_deg": round(math.degrees(self.error_rad), 2),
        }

    def text(self) -> str:
        return (
            f"event {self.kind}: {self.part} after step {self.step} {self.segment}, "
            f"{self.error_mm:.1f} mm / {math.degrees(self.error_rad):.1f} deg off"
        )


class Monitor:
    """Expected part poses and the checks after each segment (see the module docstring).

    Parameters
    ----------
    poses : dict of str -> (4, 4)
        Where every part lies when execution (re)starts (m).
    tolerances : (float, float)
        Position (m) and orientation (rad) tolerance of the run.
    releases : dict of str -> (4, 4), optional
        Where a part pushed home (``push`` in the task) is let go: its carry ends there, short
        of its target on purpose, so a carry followed by a push is judged against it.
    """

    def __init__(self, poses: dict, tolerances: tuple[float, float], releases: dict | None = None):
        self.expected = {name: pose.copy() for name, pose in poses.items()}
        self.tolerances = tolerances
        self.releases = dict(releases or {})

    def check(
        self, k: int, step, motion, index: int, poses: dict, slipped=(), label: str = ""
    ) -> list[Event]:
        """Events seen after segment ``index`` of step ``k`` (its ``motion``), given the parts'
        ``poses`` and the parts the simulator says ``slipped`` in it; ``label`` names the moment
        (default: the segment's kind; ``settle`` after the step)."""
        segment = label or motion.segments[index].kind
        if self.met_target(step, motion, index, poses):
            slipped = ()  # the grasp broke as the part met its target, where it lies: placed
        events = [
            self._event("slipped", p, k, segment, poses, step.target) for p in slipped if p == step.part
        ]
        if not events and self._released(motion, index):
            events += self._judge(step.part, k, segment, poses, step.target, "misplaced")
        elif not events and self._carried_to_target(motion, index):
            pushed = "push" in [s.kind for s in motion.segments[index + 1 :]]
            end = self.releases.get(step.part, step.target) if pushed else step.target
            events += self._judge(step.part, k, segment, poses, end, "dropped")
        for name, pose in self.expected.items():
            if name != step.part:
                events += self._judge(name, k, segment, poses, pose, "knocked")
        return events

    def met_target(self, step, motion, index: int, poses: dict) -> bool:
        """Segment ``index`` is the step's last carry and its part lies within the tolerances
        of the step's target: a grasp that broke there let go of a part already placed."""
        position, rotation = pose_error(poses[step.part], step.target)
        within = position <= self.tolerances[0] and rotation <= self.tolerances[1]
        return within and self._carried_to_target(motion, index)

    def placed(self, step) -> None:
        """The step's part now belongs at its target."""
        self.expected[step.part] = step.target.copy()

    def _judge(self, name: str, k: int, segment: str, poses: dict, goal, kind: str) -> list[Event]:
        position, rotation = pose_error(poses[name], goal)
        if position <= self.tolerances[0] and rotation <= self.tolerances[1]:
            return []
        if kind != "dropped" and rotation > TOPPLE_RAD:
            kind = "toppled"
        return [Event(kind, name, k, segment, position, rotation)]

    @staticmethod
    def _event(kind: str, name: str, k: int, segment: str, poses: dict, goal) -> Event:
        position, rotation = pose_error(poses[name], goal)
        return Event(kind, name, k, segment, position, rotation)

    @staticmethod
    def _released(motion, index: int) -> bool:
        """The part has been let go by segment ``index`` (a release at or before it) and is not
        still to be pushed home (a ``push`` segment after it: until then it lies short of its
        target on purpose)."""
        kinds = [s.kind for s in motion.segments]
        return "release" in kinds[: index + 1] and "push" not in kinds[index + 1 :]

    @staticmethod
    def _carried_to_target(motion, index: int) -> bool:
        """Segment ``index`` is the last carry of a motion that releases the part afterwards."""
        kinds = [s.kind for s in motion.segments]
        if kinds[index] != "carry" or "carry" in kinds[index + 1 :]:
            return False
        return "release" in kinds[index + 1 :]
