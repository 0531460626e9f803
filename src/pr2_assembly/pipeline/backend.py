"""The backend contract of the pipeline, and the backend that calls the library in process.

:func:`pr2_assembly.pipeline.stages.assemble` talks to planners and a simulator only through a
:class:`Backend`: four planning calls and seven execution calls. :class:`InProcessBackend`
calls the library directly (no ROS master); ``pr2_assembly.ros.ros_backend.RosBackend`` calls
the planner nodes' services and the simulator node. Both satisfy the Protocol structurally
(``test_backend_contract.py`` calls every method on both and compares their signatures).

Planning a station's steps takes the task *as seen from that station* (``pipeline.stations``:
its robot setup, the parts where earlier steps left them); the caller always passes it, and a
task without base moves passes the backend's own ``task``.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from pr2_assembly import arm_planning, base_planning, object_planning, task_planning
from pr2_assembly.arm_planning import CALL_BUDGET_S, ArmPlan, StepMotion
from pr2_assembly.model import Task
from pr2_assembly.model.errors import AssemblyError, ErrorCode
from pr2_assembly.model.plan_types import ObjectPlan, TaskPlan


@runtime_checkable
class Backend(Protocol):
    """What the pipeline needs from planners and a simulator.

    Expected failures come back as results (``success`` False, a message, an error code); a
    node that is gone raises :class:`pr2_assembly.model.errors.NodeLostError`.
    """

    task: Task  # the task as loaded from its folder

    def plan_task(self, method: str, budget_s: float = 0.0) -> TaskPlan:
        """The order of moves (``method``: ``heuristic`` or ``verified``; ``budget_s``: the
        whole search, 0 for the planner's default)."""

    def plan_base(self, steps, seed: int, budget_s: float):
        """A BasePlan: a station per step and the drives between (``budget_s``: OMPL s a drive)."""

    def plan_object_paths(
        self, task: Task, steps, planner: str, seed: int, budget_s: float, *, turn_threads: bool = False
    ) -> ObjectPlan:
        """Part paths for ``steps`` of ``task`` (a station's view of :attr:`task`, or it);
        ``turn_threads``: a screwed part turns at its pitch over the last centimetre."""

    def plan_arm_motion(
        self, task: Task, steps, paths, seed: int, vel: float, acc: float, *, held=None, start_q=None,
        hold_last: bool = False, call_budget_s: float = 0.0,
    ) -> ArmPlan:  # fmt: skip
        """Arm motions along ``paths``; ``held`` (side -> Grasp) with ``start_q`` (joint -> rad):
        the first step's part is in hand; ``hold_last``: the last step ends holding its part;
        ``call_budget_s``: no step starts after that long (0: the planner's default, which a
        backend may name as ``arm_call_budget_s``)."""

    def reset(self) -> None:
        """Put the simulated world back to the task's initial state."""

    def execute_base(self, request) -> tuple[bool, str, np.ndarray]:
        """Drive the base and torso (``stations.BaseRequest``); (ok, message, base poses (M, 3))."""

    def execute_motion(self, motion: StepMotion) -> tuple[bool, str, tuple[str, ...]]:
        """Run a step's segments; (ok, message, the parts that slipped)."""

    def settle(self) -> None:
        """Let the parts come to rest (at most 2 s of simulated time)."""

    def fastened_to(self, part: str) -> tuple[str, ...]:
        """The parts the simulator fixed ``part`` to."""

    def part_poses(self) -> dict:
        """Part name -> 4x4 pose in the world frame (m)."""

    def evaluate(self, position_tolerance_m: float, orientation_tolerance_rad: float) -> list:
        """One dict a part: part, position_error_m, orientation_error_rad, slipped, fell, success."""


def _arm_options(held, start_q, hold_last: bool) -> dict:
    """The keywords :func:`arm_planning.plan` gets (only those given, so its defaults hold);
    ``start_q`` alone: the arms start there (a recovery replans from where they are)."""
    options = {"held": held, "start_q": start_q} if held else {"start_q": start_q} if start_q else {}
    return {**options, "hold_last": True} if hold_last else options


def pushed_in(motion: StepMotion, index: int) -> tuple[str, ...]:
    """``(part,)`` while segment ``index`` of ``motion`` lies between its release and the end
    of its push (a part let go short of its goal meets its mates with the give of
    :func:`pr2_assembly.simulation.sim_contacts.pushed_give`), else ``()``."""
    kinds = [s.kind for s in motion.segments]
    if "push" not in kinds or "release" not in kinds:
        return ()
    return (motion.part,) if kinds.index("release") <= index else ()


class InProcessBackend:
    """Planners and simulator called in this process (no ROS)."""

    arm_call_budget_s = CALL_BUDGET_S

    def __init__(self, task: Task):
        self.task = task
        self.sim = None
        self.faults = None  # a simulation.FaultSchedule once a fault was injected
        self._window = ()  # the part pushed, while a motion runs one segment a call (_push_window)

    def plan_task(self, method: str, budget_s: float = 0.0) -> TaskPlan:
        if budget_s > 0.0:
            return task_planning.plan(self.task, method=method, time_budget_s=budget_s)
        return task_planning.plan(self.task, method=method)

    def plan_base(self, steps, seed: int, budget_s: float):
        return base_planning.plan(self.task, steps, seed=seed, time_budget_s=budget_s)

    def plan_object_paths(
        self, task: Task, steps, planner: str, seed: int, budget_s: float, *, turn_threads: bool = False
    ) -> ObjectPlan:
        return object_planning.plan(
            task, steps, planner=planner, time_budget_s=budget_s, seed=seed, turn_threads=turn_threads
        )

    def plan_arm_motion(
        self, task: Task, steps, paths, seed: int, vel: float, acc: float, *, held=None, start_q=None,
        hold_last: bool = False, call_budget_s: float = 0.0,
    ) -> ArmPlan:  # fmt: skip
        budget = {"call_budget_s": call_budget_s} if call_budget_s > 0.0 else {}
        return arm_planning.plan(
            task,
            steps,
            paths,
            seed=seed,
            velocity_scaling=vel,
            acceleration_scaling=acc,
            **_arm_options(held, start_q, hold_last),
            **budget,
        )

    def execute_base(self, request) -> tuple[bool, str, np.ndarray]:
        try:
            result, track = self.sim.execute_base(request)
        except AssemblyError as exc:
            return False, f"base: rejected by the simulator: {exc}", np.zeros((0, 3))
        return result.success, result.message, track

    def reset(self) -> None:
        from pr2_assembly.simulation import Simulation

        self.sim = Simulation(self.task) if self.sim is None else self.sim
        self.sim.reset()
        self._window = ()

    def execute_motion(self, motion: StepMotion) -> tuple[bool, str, tuple[str, ...]]:
        """Each segment: its gripper commands, then the trajectory of its arms. A part let go
        short of its goal is pushed (``sim.pushed``) from its release until its push ends
        (:func:`pushed_in`), then fastened if seated (``Simulation.pushed_home``)."""
        try:
            for index, segment in enumerate(motion.segments):
                pushed = self._push_window(motion, index)  # sim_contacts.pushed_give
                if pushed != self.sim.pushed:  # a push begins or ends: its start depths anew
                    self.sim.push_start_depth.clear()
                self.sim.pushed = pushed
                if segment.kind == "unfasten":  # a recovery takes a fastened part off again
                    self.sim.unfasten(motion.part)
                for command in segment.gripper:
                    self.sim.command_gripper(command.side, command.position_m, command.max_effort_n)
                if segment.trajectory is not None:
                    result = self.sim.execute_many(list(segment.per_arm().values()))
                    if not result.success:  # slipped parts only when the arms ran to the end
                        self._window = ()
                        slipped = result.slipped_parts if result.error_code == ErrorCode.SLIPPED else ()
                        return False, f"{segment.kind}: {result.message}", slipped
                if segment.kind == "push":
                    self.sim.pushed_home(motion.part)
        except AssemblyError as exc:  # the simulator refused a command (e.g. the arm is off its path)
            self._window = ()
            return False, f"{segment.kind}: rejected by the simulator: {exc}", ()
        finally:
            if not self._window:
                self.sim.pushed = ()
                self.sim.push_start_depth.clear()
        return True, "executed", ()

    def _push_window(self, motion: StepMotion, index: int) -> tuple[str, ...]:
        """:func:`pushed_in` of segment ``index``; for a motion of one segment (the recovery
        runner sends a step's segments one a call, each checked after it) the window opens at
        the release of a part the task pushes home and lasts until another part's motion, or
        the next grasp or carry: judged one segment at a time, no segment lay between a release
        and a push, so the push met its mates without their give."""
        if len(motion.segments) > 1:
            self._window = ()
            return pushed_in(motion, index)
        kind = motion.segments[0].kind
        pushed = next((p.push for p in self.task.parts if p.name == motion.part), None) is not None
        if kind == "release" and pushed:
            self._window = (motion.part,)
        elif kind in ("grasp", "carry") or self._window != (motion.part,):
            self._window = ()
        return self._window

    def settle(self) -> None:
        self._window = ()  # a step's end: no push goes on from here (its give ends with it)
        self.sim.pushed = ()
        self.sim.push_start_depth.clear()
        self.sim.run_until_settled()

    def fastened_to(self, part: str) -> tuple[str, ...]:
        return self.sim.fastened.get(part, ())

    def part_poses(self) -> dict:
        return self.sim.part_poses()

    def evaluate(self, position_tolerance_m: float, orientation_tolerance_rad: float) -> list:
        return [vars(r) for r in self.sim.evaluate(position_tolerance_m, orientation_tolerance_rad)]

    def inject_fault(self, kind: str, part: str, value: float, delay_s: float, seed: int, label: str = ""):
        """A fault on purpose after ``delay_s`` s of simulated time (``simulation.FaultSchedule``;
        not in the Protocol: only tests and ``bench recover`` inject); (ok, message)."""
        from pr2_assembly.simulation import FaultSchedule

        self.faults = self.faults or FaultSchedule()
        self.faults.attach(self.sim)
        return self.faults.schedule(kind, part, value, delay_s, seed, label)
