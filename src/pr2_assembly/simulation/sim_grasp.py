"""Friction-limited grasps: find the part between the finger pads, hold it, break when overloaded.

Closing. Rays cast from both finger pads along the closing direction (tool y) find the part
between them; the fingers (kinematic, moving at the gripper speed) stop on its outer surfaces
and the part is attached to the wrist-roll body: a ball joint at the centre of the contact patch
(rigid; the arms give the translational compliance) plus a rotational spring (an Euler AMotor
held at 0 by soft stops, ``stiffness`` N m/rad, the give of the rubber pads), both with feedback.

Holding. Each step their wrench on the part, taken about the patch centre in the tool frame
(x approach, y closing, z along the pads), is low-pass filtered and compared with what two pads
squeezed with force ``F`` hold:

- friction of both pads, limit surface approximated by an ellipse:
  ``hypot(|F_x, F_z| / (2 mu F), |T_y| / (2 mu F r_eff)) <= 1``, ``r_eff`` the RMS radius of the
  patch, ``sqrt((L_x^2 + L_z^2) / 12)``;
- tilting out of the pads (the pressure centre of each pad stays on the patch):
  ``|T_x| <= F L_z`` and ``|T_z| <= F L_x``.

Force along tool y is carried by the pads directly. When the largest ratio (the utilisation)
exceeds 1 the constraint is removed: the part slipped and falls or pivots freely; it ignores
contacts with that arm until the gripper opens. Numbers (PR2 tip pads 0.04 x 0.02 m, mu 1,
F = 50 N): the 1.34 kg, 0.8 m long board held at one end (0.36 m lever) needs ``T_x`` = 4.7 N m
against ``F L_z`` = 1.0 N m and slips; two arms at +-0.2 m carry ~0.3 N m each and hold; the
0.74 kg table top held 0.11 m from its centre needs 0.8 N m of ``T_z`` against ``F L_x`` = 2 N m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import ode

from pr2_assembly.model.errors import RequestError
from pr2_assembly.model.geometry import invert
from pr2_assembly.robot import robot_model
from pr2_assembly.simulation import sim_release
from pr2_assembly.simulation.pad_probe import PROBE_SAMPLES, Pads, Patch, exact_patch, pads, probe
from pr2_assembly.simulation.sim_fasten import fasten_if_seated
from pr2_assembly.simulation.sim_robot import PARAM, SimArm, body_pose
from pr2_assembly.simulation.sim_squeeze import squeeze_command

__all__ = [  # the pad probe is re-exported: callers of the simulator's grasp use it from here
    "PROBE_SAMPLES",
    "Capacity",
    "Grasp",
    "GripperResult",
    "Pads",
    "Patch",
    "command",
    "exact_patch",
    "pads",
    "probe",
]


@dataclass(frozen=True)
class GripperResult:
    """Outcome of a gripper command (mirrors pr2_controllers_msgs/Pr2GripperCommandResult).

    Attributes
    ----------
    side : str
    position : float
        Final finger gap (m).
    effort : float
        Squeeze force (N) on a grasped part, 0 if none.
    stalled : bool
        The fingers stopped on a part before the commanded gap.
    reached_goal : bool
        The commanded gap was reached.
    grasped : str
        Name of the part now held, "" if none.
    message : str
    """

    side: str
    position: float
    effort: float
    stalled: bool
    reached_goal: bool
    grasped: str
    message: str


@dataclass(frozen=True)
class Capacity:
    """What a grasp can hold: tangential force (N), torsion (N m), tilt about x and z (N m)."""

    force: float
    torsion: float
    tilt_x: float
    tilt_z: float

    @classmethod
    def of(cls, squeeze_n: float, mu: float, patch: Patch) -> Capacity:
        """Capacity of two pads squeezing with ``squeeze_n`` (N), friction ``mu``, on ``patch``."""
        r_eff = math.sqrt((patch.lx**2 + patch.lz**2) / 12.0)
        force = 2.0 * mu * squeeze_n
        return cls(force, force * r_eff, squeeze_n * patch.lz, squeeze_n * patch.lx)

    def utilisation(self, wrench) -> float:
        """Largest load ratio for a tool-frame wrench ``(Fx, Fy, Fz, Tx, Ty, Tz)``; > 1 slips."""
        fx, _fy, fz, tx, ty, tz = wrench
        friction = math.hypot(math.hypot(fx, fz) / self.force, ty / self.torsion) if self.force else math.inf
        tilt = max(abs(tx) / self.tilt_x, abs(tz) / self.tilt_z) if self.tilt_x and self.tilt_z else math.inf
        return max(friction, tilt)


class Grasp:
    """A held part: ball joint at the patch centre plus a rotational spring, gripper -> part.

    The ball joint is rigid (the arms give the translational compliance); an Euler ``AMotor``
    with both stops at 0 is a rotational spring ``stiffness`` (N m/rad) with ``damping``
    (N m s/rad), the give of the rubber pads. Without it two stiff arms holding one part fight
    over millirad tracking differences (internal torques of ~1 N m).

    Parameters
    ----------
    world : ode.World
    arm : SimArm
    part, part_body : str, ode.Body
    patch : Patch
        Tool-frame contact patch.
    capacity : Capacity
    filter_steps : float
        Time constant of the load filter in steps.
    spring : (float, float)
        (stiffness N m/rad, damping N m s/rad) of the pads in rotation.
    step_s : float
    """

    def __init__(
        self,
        world,
        arm: SimArm,
        part: str,
        part_body,
        patch: Patch,
        capacity: Capacity,
        filter_steps: float,
        spring: tuple[float, float],
        step_s: float,
    ):
        self.side, self.part, self.part_body = arm.side, part, part_body
        self.patch, self.capacity = patch, capacity
        self.body = arm.gripper.body
        tool = arm.tool_pose()
        centre = tool[:3, :3] @ patch.centre + tool[:3, 3]
        self._point = self.body.getPosRelPoint(tuple(centre))
        self._rot = arm.member_in_gripper(arm.tool_link)[:3, :3]  # tool axes in the body frame
        self.ball = ode.BallJoint(world)
        self.ball.attach(self.body, part_body)
        self.ball.setAnchor(tuple(centre))
        self.motor = _rotational_spring(world, self.body, part_body, tool, spring, step_s)
        for joint in (self.ball, self.motor):
            joint.setFeedback(True)
        self._alpha = 1.0 / max(1.0, filter_steps)
        self.load = np.zeros(6)
        self.utilisation = 0.0

    def update(self) -> float:
        """Filter this step's load on the part and return the utilisation (> 1: it slips)."""
        _f1, _t1, fb, tb = self.ball.getFeedback()
        tm = self.motor.getFeedback()[3]
        c = self.part_body.getPosition()
        p = self.body.getRelPointPos(self._point)
        d = (c[0] - p[0], c[1] - p[1], c[2] - p[2])
        torque = (
            tb[0] + tm[0] + d[1] * fb[2] - d[2] * fb[1],
            tb[1] + tm[1] + d[2] * fb[0] - d[0] * fb[2],
            tb[2] + tm[2] + d[0] * fb[1] - d[1] * fb[0],
        )
        wrench = np.concatenate(
            [self._rot.T @ self.body.vectorFromWorld(fb), self._rot.T @ self.body.vectorFromWorld(torque)]
        )
        self.load += self._alpha * (wrench - self.load)
        self.utilisation = self.capacity.utilisation(self.load)
        return self.utilisation

    def release(self) -> None:
        """Remove the constraint."""
        self.ball.attach(None, None)
        self.motor.attach(None, None)

    def part_in_tool(self, arm: SimArm) -> np.ndarray:
        """Pose (4x4) of the part body frame in the tool frame (for teleporting with the arm)."""
        return invert(arm.tool_pose()) @ body_pose(self.part_body)


def _rotational_spring(world, body, part_body, tool: np.ndarray, spring, step_s: float):
    """Euler AMotor (tool x on the gripper, tool z on the part) held at 0 by soft stops."""
    stiffness, damping = spring
    motor = ode.AMotor(world)
    motor.attach(body, part_body)
    motor.setMode(ode.AMotorEuler)
    motor.setAxis(0, 1, tuple(tool[:3, 0]))
    motor.setAxis(2, 2, tuple(tool[:3, 2]))
    erp = step_s * stiffness / (step_s * stiffness + damping)
    cfm = 1.0 / (step_s * stiffness + damping)
    for axis in range(3):
        group = 0x100 * axis  # dParamGroup: parameters of the 2nd and 3rd axes
        motor.setParam(group + PARAM["lo"], 0.0)
        motor.setParam(group + PARAM["hi"], 0.0)
        motor.setParam(group + PARAM["stop_erp"], erp)
        motor.setParam(group + PARAM["stop_cfm"], cfm)
    return motor


# ----------------------------------------------------------------------------- gripper commands
def command(sim, side: str, position_m: float, max_effort_n: float = -1.0) -> GripperResult:
    """Move one gripper of ``sim`` (a :class:`simulation.Simulation`) to a finger gap (m).

    The fingers move at ``settings.gripper_speed`` while the world steps and the arms hold.
    Closing on a part between the pads stops on it and grasps it with a squeeze of
    ``min(max_effort_n, settings.gripper_max_force_n)`` N (negative: the maximum); opening past
    the current gap releases it.

    Raises
    ------
    RequestError
        Non-finite values or a gap outside the gripper_joint limits (nothing moves).
    """
    arm = sim.robot.arms["right" if robot_model.side_prefix(side) == "r" else "left"]
    limits = robot_model.hard_joint_limits(f"{arm.prefix}_gripper_joint")
    if not (math.isfinite(position_m) and math.isfinite(max_effort_n)):
        raise RequestError("gripper command: position and max_effort must be finite")
    if not limits.lower - 1e-9 <= position_m <= limits.upper + 1e-9:
        raise RequestError(
            f"gripper command position: {position_m} m outside [{limits.lower}, {limits.upper}]"
        )
    pressed = squeeze_command(sim, arm, position_m, max_effort_n)  # closed fingertips on a face
    if pressed is not None:
        return GripperResult(arm.side, arm.gap, max(max_effort_n, 0.0), False, True, "", pressed)
    cap = sim.settings.gripper_max_force_n
    squeeze = cap if max_effort_n < 0 else min(max_effort_n, cap)
    held = [g for g in sim.grasps.values() if g.side == arm.side]
    if held and position_m <= arm.gap + 1e-9:  # already stalled on a part: only the squeeze changes
        held[0].capacity = Capacity.of(squeeze, sim.settings.pad_mu, held[0].patch)
        return GripperResult(arm.side, arm.gap, squeeze, True, False, held[0].part, f"holding {held[0].part}")
    with sim.arm_sleep.driving([arm.side]):  # the fingers and a grasp act on a dynamic arm
        if position_m > arm.gap + 1e-9:
            return _open(sim, arm, position_m)
        return _close(sim, arm, position_m, squeeze)


def _move_fingers(sim, arm: SimArm, target: float) -> None:
    per_step = sim.settings.gripper_speed * sim.settings.step_s
    zero = np.zeros(len(sim.robot.hold))
    while abs(arm.gap - target) > 1e-12:
        arm.set_gap(arm.gap + float(np.clip(target - arm.gap, -per_step, per_step)))
        sim.robot.drive(sim.robot.hold, zero)
        sim.physics_step()


def _open(sim, arm: SimArm, position_m: float) -> GripperResult:
    for key, grasp in list(sim.grasps.items()):
        if grasp.side == arm.side:
            fasten_if_seated(sim, grasp.part)  # the screws go in before the hand lets go
            grasp.release()
            del sim.grasps[key]
            sim.parts[grasp.part].wake()
            sim.parts[grasp.part].reference = sim.parts[grasp.part].pose()
    _move_fingers(sim, arm, position_m)
    for part in sim.parts.values():
        if arm.side in part.ignore_side and part.released_off != arm.side:  # offset: kept ignored
            sim_release.keep_overlapping(sim, arm.side, part)  # a fingertip still inside: no kick
            part.ignore_side.discard(arm.side)
    return GripperResult(arm.side, arm.gap, 0.0, False, True, "", "opened")


def _close(sim, arm: SimArm, position_m: float, squeeze: float) -> GripperResult:
    for part in sim.parts.values():
        if part.released_off == arm.side:
            part.released_off = ""
            part.ignore_side.discard(arm.side)
    found = probe(arm, {name: part.geoms for name, part in sim.parts.items()}, arm.gap)
    if found is None or found[1].closed_gap <= position_m:
        _move_fingers(sim, arm, position_m)
        return GripperResult(arm.side, arm.gap, 0.0, False, True, "", "closed on nothing")
    name, patch = found
    part = sim.parts[name]
    if any(getattr(g, "fitted", False) for g in part.geoms):  # stop on the surface, not the pieces
        mesh = sim.task.part(name).mesh
        triangles = np.asarray(mesh.triangles) @ part.pose()[:3, :3].T + part.pose()[:3, 3]
        patch = exact_patch(arm, triangles, arm.gap) or patch
    part.ignore_side.add(arm.side)  # the grasp constraint replaces the finger contacts
    sim_release.forget(part, arm.side)  # the next release measures them afresh; other parts keep theirs
    part.wake()
    _move_fingers(sim, arm, patch.closed_gap)
    s = sim.settings
    grasp = Grasp(
        sim.world,
        arm,
        name,
        part.body,
        patch,
        Capacity.of(squeeze, s.pad_mu, patch),
        s.grasp_filter_s / s.step_s,
        (s.grasp_stiffness, s.grasp_damping),
        s.step_s,
    )
    sim.grasps[f"{arm.side}:{name}"] = grasp
    part.slipped = False
    return GripperResult(arm.side, arm.gap, squeeze, True, False, name, f"grasped {name}")
