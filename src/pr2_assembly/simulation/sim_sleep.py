"""Sleeping bodies: resting parts are disabled, idle arms become kinematic.

A free part that moved slower than the simulation's ``sleep_speed`` for ``sleep_s`` is disabled
(frozen, tested only against arms and awake parts) until something touches it. Idle arms sleep
too, as kinematic bodies: the cost of ODE's step is cubic in its constraint rows, so one awake
arm steps in a quarter of the time of two (13 against 51 us of CPU on this machine), and most of
an assembly moves one arm while the other holds still.

An arm falls asleep when it has held still (every joint slower than :data:`ARM_SLEEP_SPEED_RAD_S`)
for ``sleep_s``, holds no part and is not being driven (a trajectory, its gripper, a base move):
its bodies become kinematic where they are, at rest, which is what its position controller holds
them at. It wakes, dynamic again from that rest, when it is commanded or when an awake part (a
carried or falling one) touches it, so nothing that pushes on an arm meets an immovable one for
more than the step of the first contact.
"""

from __future__ import annotations

from contextlib import contextmanager

import numpy as np


def sleep_steps(settings) -> int:
    """Steps a body must have rested before it sleeps (``sleep_s`` of ``settings``)."""
    return max(1, round(settings.sleep_s / settings.step_s))


def sleep_resting_parts(sim, every: int) -> None:
    """Called every ``every`` steps: disable the free parts that rested for ``sleep_s``."""
    lin_tol, ang_tol = sim.settings.sleep_speed
    held = {g.part for g in sim.grasps.values()}
    for part in sim.parts.values():
        body = part.body
        # Fastened parts stay awake: ODE re-enables a disabled body jointed to an enabled one,
        # which would leave it enabled with a sleeper's collide bits (falling through things).
        if part.name in held or sim.fastened.get(part.name) or not body.isEnabled():
            continue
        slow = (
            np.linalg.norm(body.getLinearVel()) < lin_tol and np.linalg.norm(body.getAngularVel()) < ang_tol
        )
        part.idle_steps = part.idle_steps + every if slow else 0
        if part.idle_steps >= sleep_steps(sim.settings):
            part.sleep()


ARM_SLEEP_SPEED_RAD_S = 2e-3
"""An arm whose joints all move slower than this (rad/s) is holding still."""


class ArmSleep:
    """Which arms of ``sim`` (a :class:`Simulation`) sleep, and the rules that put them to sleep."""

    def __init__(self, sim):
        self.sim = sim
        self.asleep: set[str] = set()
        self.busy: set[str] = set()  # sides being driven now: never put to sleep
        self._still_steps = dict.fromkeys(sim.robot.arms, 0)
        self._to_wake: set[str] = set()

    def wake(self, sides) -> None:
        """Make the arms of ``sides`` dynamic again (at rest where they are)."""
        for side in sides:
            if side in self.asleep:
                for arm_body in self.sim.robot.arms[side].bodies:
                    arm_body.body.setDynamic()
                self.asleep.discard(side)
            self._still_steps[side] = 0

    @contextmanager
    def driving(self, sides):
        """Wake the arms of ``sides`` and keep them awake while the block drives them."""
        sides = set(sides)
        self.wake(sides)
        self.busy |= sides
        try:
            yield
        finally:
            self.busy -= sides

    def touched(self, side: str) -> None:
        """An awake body touches the arm of ``side`` (during collision: wake it after the pass)."""
        if side in self.asleep:
            self._to_wake.add(side)

    def wake_touched(self) -> None:
        """Wake the arms touched during the last collision pass."""
        if self._to_wake:
            self.wake(tuple(self._to_wake))
            self._to_wake.clear()

    def update(self, every: int) -> None:
        """Called every ``every`` steps: put to sleep the arms that held still for ``sleep_s``."""
        sim = self.sim
        holding = {grasp.side for grasp in sim.grasps.values()}
        for side, arm in sim.robot.arms.items():
            if side in self.asleep:
                continue
            if side in self.busy or side in holding:  # (a hand that holds a part never sleeps)
                self._still_steps[side] = 0
                continue
            speeds = np.fromiter((h.getAngleRate() for h in arm.hinges), float, len(arm.hinges))
            still = bool(np.all(np.abs(speeds) < ARM_SLEEP_SPEED_RAD_S))
            self._still_steps[side] = self._still_steps[side] + every if still else 0
            if self._still_steps[side] >= sleep_steps(sim.settings):
                self._sleep(side)

    def _sleep(self, side: str) -> None:
        for arm_body in self.sim.robot.arms[side].bodies:
            body = arm_body.body
            body.setLinearVel((0.0, 0.0, 0.0))
            body.setAngularVel((0.0, 0.0, 0.0))
            body.setKinematic()
        self.asleep.add(side)
