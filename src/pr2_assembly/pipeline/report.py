"""What a run leaves: one :class:`StepReport` a step, the :class:`AssemblyReport` (report.json),
and the one way a part's error is rounded and printed (the live log and the summary agree)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from pr2_assembly.arm_planning import ArmPlan
from pr2_assembly.model.plan_types import ObjectPlan, TaskPlan

STAGES = ("task", "base", "object", "arm", "sim")
ERROR_DECIMALS = 5  # report.json keeps a part's error to 0.01 mm / 1e-5 rad


def rounded_error(position_m: float, orientation_rad: float) -> tuple[float, float]:
    """A part's (position m, orientation rad) error as report.json stores it."""
    return round(position_m, ERROR_DECIMALS), round(orientation_rad, ERROR_DECIMALS)


def error_mm_deg(position_m: float, orientation_rad: float) -> tuple[float, float]:
    """The (mm, degrees) to print of an error in (m, rad), from its report.json value."""
    position_m, orientation_rad = rounded_error(position_m, orientation_rad)
    return position_m * 1000.0, math.degrees(orientation_rad)


def error_text(position_m: float, orientation_rad: float) -> str:
    """``"0.4 mm / 0.12 deg"``: an error in (m, rad) as the progress log prints it."""
    mm, deg = error_mm_deg(position_m, orientation_rad)
    return f"{mm:.1f} mm / {deg:.2f} deg"


@dataclass
class StepReport:
    """What happened to one step (errors against the step's target after it was executed)."""

    part: str
    stage: str
    planned: bool = False
    executed: bool = False
    arm: str = ""
    slipped: bool = False
    position_error_m: float | None = None
    orientation_error_rad: float | None = None
    message: str = ""
    fastened_to: tuple[str, ...] = ()  # parts the simulator fixed this one to (connections)
    base_move: dict | None = None  # the drive and torso change made before this step


@dataclass
class AssemblyReport:
    """The run's outcome; :meth:`as_dict` is the report.json content.

    ``steps`` are the last attempt's; ``attempts`` has one entry per attempt (see
    :func:`attempt_entry`). ``run_id`` pairs the report with the run's plan.json.
    """

    task: str
    seed: int
    run_id: str = ""
    success: bool = False
    message: str = ""
    error_code: int = 0
    order: list = field(default_factory=list)
    steps: list = field(default_factory=list)
    timings_s: dict = field(default_factory=lambda: dict.fromkeys(STAGES, 0.0))
    cpu_s: dict = field(default_factory=lambda: dict.fromkeys(STAGES, 0.0))  # CPU s, children too
    retries: int = 0
    final: list = field(default_factory=list)
    attempts: list = field(default_factory=list)
    base: dict = field(default_factory=dict)
    task_plan: TaskPlan | None = None
    base_plan: object = None
    object_plan: ObjectPlan | None = None
    arm_plan: ArmPlan | None = None
    events: list = field(default_factory=list)  # monitoring: one dict per deviation (pipeline.monitor)
    recoveries: list = field(default_factory=list)  # {step, event, part, error_mm, replanned_s, outcome}
    faults: list = field(default_factory=list)  # injected on purpose (simulation.faults), as applied
    recovery_plans: list = field(default_factory=list)  # the replans, for plan.json
    recovery_failure: str = ""  # why the last event could not be recovered from

    def as_dict(self) -> dict:
        keys = ("run_id", "task", "seed", "success", "message", "error_code", "order", "retries", "final")
        keys += ("base",)
        out = {k: getattr(self, k) for k in keys}
        out["steps"] = [vars(s) for s in self.steps]
        out["attempts"] = list(self.attempts)
        out.update(events=list(self.events), recoveries=list(self.recoveries), faults=list(self.faults))
        out["timings_s"] = {k: round(v, 3) for k, v in self.timings_s.items()}
        return out
