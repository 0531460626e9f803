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
"""

from __future__ import annotations

import numpy as np
import ode

from pr2_assembly.robot.squeeze_pads import torsion_capacity_nm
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
