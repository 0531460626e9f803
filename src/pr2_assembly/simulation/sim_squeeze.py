"""The pads' spin friction of a two-handed squeeze (:mod:`pr2_assembly.arm_planning.squeeze`).

A squeezed part is not attached to the grippers: the two closed fingertips press on opposite
faces (the arms' position controllers commanded into the faces by the squeeze depth), and ODE's
contact friction carries the weight. ODE's contacts are points, though, and a pair of points
across the part is a frictionless pivot: measured on the life-size square-table leg squeezed 11
cm above its centre of mass, it swung as a free pendulum (0 to 0.17 rad and back) even in a
slow straight lift. A real 3 x 2 cm pad pressed with ``F`` resists a spin about its normal up to
``mu F r`` (``r`` the patch's RMS radius). :class:`SpinFriction` adds exactly that: a one-axis
``AMotor`` between each gripper's wrist-roll body and the part about the squeeze axis, driven to
zero relative spin with its torque capped at that friction. It holds no weight and no
translation, and gives way (slips) once the torque it needs is larger. Units: N, N m, m.

The gripper commands that start and end a press (:func:`squeeze_command`, called by
:func:`.sim_grasp.command`, so the ROS simulator node's gripper service takes the same path):
a closed gripper commanded closed again with an effort while its fingertips touch a part.
"""

from __future__ import annotations

import numpy as np
import ode

from pr2_assembly.robot.squeeze_pads import torsion_capacity_nm
from pr2_assembly.simulation.sim_fasten import fasten_if_seated
from pr2_assembly.simulation.sim_robot import PARAM


class SpinFriction:
    """One pad's spin friction on a squeezed part, about the pad's normal.

    Parameters
    ----------
    world : ode.World
    gripper_body, part_body : ode.Body
        The arm's wrist-roll body (the fingertips' geoms ride on it) and the part.
    axis : (3,) array_like
        The squeeze axis in the world (the pad's normal), at the moment of contact.
    force, mu : float
        Squeeze force (N) and the pad's friction coefficient.

    Keep it referenced while the squeeze lasts: PyODE destroys a joint with its last reference.
    """

    def __init__(self, world, gripper_body, part_body, axis, force: float, mu: float):
        self.capacity_nm = torsion_capacity_nm(force, mu) / 2.0  # one of the two pads
        self.motor = ode.AMotor(world)
        self.motor.attach(gripper_body, part_body)
        self.motor.setMode(ode.AMotorUser)
        self.motor.setNumAxes(1)
        axis = np.asarray(axis, dtype=float)
        self.motor.setAxis(0, 1, tuple(axis / np.linalg.norm(axis)))  # rel 1: turns with the gripper
        self.motor.setParam(PARAM["vel"], 0.0)  # the linked ODE's numbering, not PyODE's names
        self.motor.setParam(PARAM["fmax"], self.capacity_nm)

    def release(self) -> None:
        """Let go: the pad no longer touches the part."""
        self.motor.attach(None, None)


CLOSED_M = 1e-9  # a finger gap this small is a closed gripper


def squeeze_command(sim, arm, position_m: float, effort_n: float) -> str | None:
    """The squeeze's side of a gripper command to ``arm`` (a :class:`.sim_robot.SimArm`), or
    None for an ordinary one (then a press of this gripper has ended already).

    A closed gripper that holds nothing, commanded closed again with a positive effort while
    its fingertips touch a part, presses that part: a :class:`SpinFriction` about the tool's
    approach axis with ``effort_n`` as the squeeze force (the arm's position controller makes
    the force; nothing attaches the part). Any other command ends the press first (the part is
    fastened if seated, and it is let go as from an opening gripper); a command to stay closed
    with effort 0 does only that. Returns a message when the command is handled here."""
    pressing = sim.pads.pop(arm.side, None)
    if pressing is not None:
        _stop(sim, *pressing)
    closed = position_m <= CLOSED_M and arm.gap <= CLOSED_M
    if not closed or any(g.side == arm.side for g in sim.grasps.values()):
        return None
    if effort_n == 0.0:
        return f"stopped pressing {pressing[0]}" if pressing else "closed"
    name = touched_part(sim, arm) if effort_n > 0.0 else ""
    if not name:
        return None
    part = sim.parts[name]
    part.wake()
    pad = SpinFriction(
        sim.world, arm.gripper.body, part.body, arm.tool_pose()[:3, 0], effort_n, sim.settings.mu
    )
    sim.pads[arm.side] = (name, pad)
    return f"pressing {name}"


def touched_part(sim, arm) -> str:
    """The part whose geoms touch the hand of ``arm`` (its wrist-roll body's geoms: the
    fingertips, pressed into a face; the first by name), or ``""``."""
    for name in sorted(sim.parts):
        for finger in arm.gripper.geoms:
            if any(ode.collide(finger, geom) for geom in sim.parts[name].geoms):
                return name
    return ""


def _stop(sim, name: str, pad: SpinFriction) -> None:
    """The press on part ``name`` ends: the screws go in first if it is seated, then it rests
    where it is let go (the 'fell' reference)."""
    fasten_if_seated(sim, name)
    pad.release()
    part = sim.parts[name]
    part.wake()
    part.reference = part.pose()
