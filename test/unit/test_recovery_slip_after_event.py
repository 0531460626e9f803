"""A slip in the segments run after an event (issue 26, ``recovery._finish_step``): the
simulator runs a trajectory with a slip to its end, so the arms are on the plan and the run
goes on to recover (kit_chair seed 4 push@2: frame_right knocked, then the seat slipped)."""

from __future__ import annotations

from dataclasses import dataclass, field

from pr2_assembly.pipeline import recovery


@dataclass
class Segment:
    kind: str
    trajectory: None = None


@dataclass
class Motion:
    segments: tuple


@dataclass
class Event:
    kind: str = "knocked"
    part: str = "frame_right"

    def text(self) -> str:
        return f"event {self.kind}: {self.part}"


@dataclass
class Backend:
    results: dict  # segment kind -> (ok, message, slipped)

    def execute_motion(self, motion):
        return self.results.get(motion.segments[0].kind, (True, "trajectory executed", ()))


@dataclass
class Run:
    backend: Backend
    arm_q: dict = field(default_factory=dict)
    arms_lost: str = ""
    log: list = field(default_factory=list)

    def progress(self, message: str) -> None:
        self.log.append(message)

    def timed(self, _stage: str, call):
        return call()


MOTION = Motion(tuple(Segment(k) for k in ("move", "approach", "grasp", "carry", "release", "retreat")))


def test_a_slip_after_an_event_is_a_slip_not_arms_off_the_plan():
    run = Run(Backend({"carry": (False, "seat slipped from the gripper", ("seat",))}))
    ok, message, slipped, events = recovery._finish_step(run, MOTION, 1, (), [Event()])
    assert ok and message == "executed" and slipped == ("seat",) and len(events) == 1
    assert not run.arms_lost
    assert any("seat slipped from the gripper after the knocked of frame_right" in m for m in run.log)


def test_a_segment_that_failed_without_a_slip_still_leaves_the_plan():
    run = Run(Backend({"carry": (False, "tracking error 0.3 rad", ())}))
    ok, message, _slipped, _events = recovery._finish_step(run, MOTION, 1, (), [Event()])
    assert not ok and message == "tracking error 0.3 rad"
    assert run.arms_lost.startswith("after knocked of frame_right the arms left the plan")
