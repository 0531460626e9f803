"""ODE simulation of a task: the PR2 (from the URDF), the parts and the obstacles (no ROS).

The world steps at a fixed ``step_s`` (1 ms) under gravity. Obstacles are static geoms and
each part one dynamic body (:mod:`sim_parts`); the robot is :class:`sim_robot.SimRobot` (a
kinematic base and torso, two arms driven within their effort limits); grasps are
friction-limited constraints (:mod:`sim_grasp`); trajectories are checked and tracked by
:mod:`sim_trajectory`. Robot links never collide with each other or with the base. Resting free
parts and idle arms sleep until they are commanded or something touches them (:mod:`sim_sleep`).

Contacts follow the task's rules (:mod:`sim_contacts`: mating parts overlap up to the contact
tolerance, listed overlaps are ignored once seated, fastened pairs do not collide); an arm's
links still inside a part it let go push it only past their depth then (:mod:`sim_release`).

Interface (a PR2 in Gazebo; the ROS node wraps it): :meth:`Simulation.execute`, :meth:`execute_many`
(FollowJointTrajectory), :meth:`execute_base` (base controller, torso), :meth:`command_gripper`,
joint/link/part states, :meth:`reset`, :meth:`run_until_settled` and :meth:`evaluate`. Invalid
requests raise :class:`errors.RequestError` before anything moves. Units: m, rad, s, kg, N.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
import ode

from pr2_assembly.model import Task
from pr2_assembly.model.errors import RequestError
from pr2_assembly.model.fastening import fastened_partners
from pr2_assembly.model.geometry import pose_error, rotation_angle
from pr2_assembly.simulation import sim_contacts, sim_drive, sim_grasp, sim_lifetime, sim_release, sim_sleep
from pr2_assembly.simulation import sim_parts as sp
from pr2_assembly.simulation import sim_robot as sr
from pr2_assembly.simulation import sim_trajectory as st
from pr2_assembly.simulation.sim_trajectory import ExecutionResult

__all__ = ["ExecutionResult", "PartResult", "SimSettings", "Simulation"]

_LOG = logging.getLogger(__name__)


@dataclass(frozen=True)
class SimSettings:
    """Simulation parameters (SI units).

    World: ``step_s``, ``gravity``, global ``world_erp``/``world_cfm`` (joints). Contacts: Coulomb
    pyramid ``mu`` (wood on wood), soft ``contact_erp``/``contact_cfm``, at most ``max_contacts``
    per geom pair, ``surface_layer_m``, ``max_correcting_vel`` (m/s). Arms: ``gains`` (see
    :data:`sim_robot.ARM_GAINS`), ``home`` ((joint, rad) pairs; empty: robot_model.HOME_POSITIONS).
    Grasp (:mod:`sim_grasp`): rubber pads of friction ``pad_mu``, squeeze
    ``min(max_effort, gripper_max_force_n)``, finger speed ``gripper_speed`` (URDF 0.2 m/s), load
    filter ``grasp_filter_s``, pad rotational spring ``grasp_stiffness`` (N m/rad) and
    ``grasp_damping`` (N m s/rad). Trajectories: ``start_tolerance_rad`` (first point at t = 0 vs
    the current targets), ``path_tolerance_rad`` (abort), and the largest request the simulator
    takes: ``max_trajectory_duration_s`` (s from its start), ``max_trajectory_points``.
    Sleeping: ``sleep_speed`` (m/s, rad/s), ``sleep_s``. Evaluation: ``fall_drop_m``,
    ``fall_tilt_rad``, ``position_tolerance_m``, ``orientation_tolerance_rad``.
    """

    step_s: float = 0.001
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)
    mu: float = 0.7
    contact_erp: float = 0.2
    contact_cfm: float = 1e-6
    world_erp: float = 0.2
    world_cfm: float = 1e-7
    max_contacts: int = 6
    surface_layer_m: float = 1e-4
    max_correcting_vel: float = 0.5
    gains: tuple = sr.ARM_GAINS
    pad_mu: float = 1.0
    gripper_max_force_n: float = 100.0
    gripper_speed: float = 0.2
    grasp_filter_s: float = 0.02
    grasp_stiffness: float = 100.0
    grasp_damping: float = 1.0
    start_tolerance_rad: float = 0.05
    path_tolerance_rad: float = 0.2
    max_trajectory_duration_s: float = 600.0  # the longest planned step motion is ~30 s
    max_trajectory_points: int = 100_000
    sleep_speed: tuple[float, float] = (0.002, 0.02)
    sleep_s: float = 0.2
    fall_drop_m: float = 0.03
    fall_tilt_rad: float = 0.35
    position_tolerance_m: float = 0.01
    orientation_tolerance_rad: float = math.radians(3.0)
    home: tuple = ()  # ((joint, rad), ...); empty: robot_model.HOME_POSITIONS


@dataclass(frozen=True)
class PartResult:
    """A part's final pose against its goal, whether it slipped or fell (see ``evaluate``), and
    the parts it is fastened to (:mod:`sim_fasten`)."""

    part: str
    position_error_m: float
    orientation_error_rad: float
    slipped: bool
    fell: bool
    success: bool
    fastened_to: tuple[str, ...] = ()


class Simulation:
    """The task world in ODE; see the module docstring.

    Parameters
    ----------
    task : Task
    settings : SimSettings

    Attributes
    ----------
    observer : callable(Simulation) or None
        Called every ``observer_period_s`` of simulated time while stepping (e.g. to publish
        joint states, tf and /clock from inside a long ``execute``).
    robot : sim_robot.SimRobot
    parts : dict of str -> sim_parts.SimPart
    grasps : dict of "side:part" -> sim_grasp.Grasp
        The grasps holding now.
    slips : list of (time s, part, side)
        Every grasp that broke since the reset.
    """

    def __init__(self, task: Task, settings: SimSettings | None = None):
        if task.robot is None:
            raise RequestError(f"task {task.name} has no robot (robot: none): nothing to simulate")
        self.task = task
        self.settings = settings or SimSettings()
        self.observer = None  # optional callable(sim), called every observer_period_s of sim time
        self.observer_period_s = 0.04
        self.fasten_partners = fastened_partners(task)  # part -> parts it is fixed to when seated
        self.contact_rules = sim_contacts.ContactRules(task)  # margins of mating parts, overlaps
        self.reset()

    # ------------------------------------------------------------------ building
    def reset(self, torso_height: float | None = None) -> None:
        """Rebuild the world in the task's initial state: parts at their initial poses, arms home."""
        s = self.settings
        self.world = ode.World()
        self.world.setGravity(s.gravity)
        self.world.setERP(s.world_erp)
        self.world.setCFM(s.world_cfm)
        self.world.setContactSurfaceLayer(s.surface_layer_m)
        self.world.setContactMaxCorrectingVel(s.max_correcting_vel)
        self.space = ode.SimpleSpace()  # 6 us for ~60 geoms; HashSpace was 18 us
        self.contacts = ode.JointGroup()
        sim_lifetime.keep(self.world, self.space, self.contacts)  # outlive the bodies when collected
        height = self.task.robot.torso_height if torso_height is None else torso_height
        self.robot = sr.SimRobot(self.world, self.space, self.task.robot.base_pose, height, s.gains)
        self.static_geoms = [
            g for obstacle in self.task.obstacles for g in sp.obstacle_geoms(self.space, obstacle)
        ]
        self.parts = {part.name: sp.make_part(self.world, self.space, part) for part in self.task.parts}
        self.grasps: dict[str, sim_grasp.Grasp] = {}
        self.pads: dict = {}  # side -> (part, sim_squeeze.SpinFriction) of a two-handed squeeze
        self.fastened: dict[str, tuple[str, ...]] = {}  # part -> parts it is fixed to (sim_fasten)
        self.pushed: tuple[str, ...] = ()  # a part let go short of its goal, until pushed home
        self.push_start_depth: dict = {}  # pair -> piece depth when its push began (sim_contacts)
        self.fixed_joints: list = []
        self.fixed_pairs: set[frozenset] = set()  # {part, part} fixed together: no contacts
        self.slips: list[tuple[float, str, str]] = []  # (time s, part, side)
        self.steps = 0
        self.to_wake: list[str] = []  # sleeping parts touched during the collide pass (sim_contacts)
        self.contact_mode = ode.ContactApprox1 | ode.ContactSoftERP | ode.ContactSoftCFM
        for side in ("right", "left"):
            self.robot.teleport(side, self._home(side))
            self.robot.arms[side].set_gap(0.0)
        self.arm_sleep = sim_sleep.ArmSleep(self)

    def _home(self, side: str) -> np.ndarray:
        from pr2_assembly.robot.robot_model import HOME_POSITIONS

        table = dict(self.settings.home) or HOME_POSITIONS
        return np.array([table[name] for name in self.robot.arms[side].joint_names])

    # ------------------------------------------------------------------ stepping
    @property
    def time_s(self) -> float:
        """Simulated time since the last reset (s)."""
        return self.steps * self.settings.step_s

    def step(self, n: int = 1) -> None:
        """Advance ``n`` steps holding the current joint targets."""
        zero = np.zeros(14)
        for _ in range(int(n)):
            self.robot.drive(self.robot.hold, zero)
            self.physics_step()

    def physics_step(self) -> None:
        """One step: contacts, ODE step, joint readings, grasp loads, sleeping, observer (the joint
        motors keep the speeds last set by :meth:`SimRobot.drive`)."""
        sim_contacts.collide(self.space, self._near)
        while self.to_wake:
            self.parts[self.to_wake.pop()].wake()
        self.arm_sleep.wake_touched()
        self.world.step(self.settings.step_s)
        self.contacts.empty()
        self.steps += 1
        self.robot.read()
        sim_release.update(self)
        if self.grasps:
            self._check_grasps()
        if self.steps % 20 == 0:
            sim_sleep.sleep_resting_parts(self, 20)
            self.arm_sleep.update(20)
        if (
            self.observer is not None
            and self.steps % max(1, round(self.observer_period_s / self.settings.step_s)) == 0
        ):
            self.observer(self)

    def _near(self, _data, g1, g2) -> None:
        sim_contacts.near(self, g1, g2)

    def _check_grasps(self) -> None:
        for key, grasp in list(self.grasps.items()):
            if grasp.update() > 1.0:
                self._slip(key, grasp)

    def _slip(self, key: str, grasp: sim_grasp.Grasp) -> None:
        grasp.release()
        del self.grasps[key]
        part = self.parts[grasp.part]
        part.wake()
        part.slipped = True
        part.reference = part.pose()
        self.slips.append((self.time_s, grasp.part, grasp.side))
        _LOG.info(
            "t=%.3f s: %s slipped from the %s gripper (load %.2f x capacity)",
            self.time_s,
            grasp.part,
            grasp.side,
            grasp.utilisation,
        )

    # ------------------------------------------------------------------ queries
    def joint_positions(self) -> dict[str, float]:
        """Joint name -> position (rad, m): arms, torso, gripper gaps and finger joints."""
        out = dict(zip(self.robot.joint_names, self.robot.q.tolist()))
        out[sr.TORSO_JOINT] = self.robot.torso_height
        for arm in self.robot.arms.values():
            out.update(arm.tree.finger_values(arm.gap))
        return out

    def joint_velocities(self) -> dict[str, float]:
        """Arm joint name -> speed (rad/s); torso and grippers are at rest."""
        return dict(zip(self.robot.joint_names, self.robot.velocities().tolist()))

    def link_poses(self) -> dict[str, np.ndarray]:
        """Robot link name -> world pose (4x4)."""
        return self.robot.link_poses()

    def part_poses(self) -> dict[str, np.ndarray]:
        """Part name -> world pose (4x4) of its mesh frame."""
        return {name: part.pose() for name, part in self.parts.items()}

    def held_parts(self) -> dict[str, str]:
        """Side -> name of the part its gripper holds."""
        return {grasp.side: grasp.part for grasp in self.grasps.values()}

    # ------------------------------------------------------------------ commands
    def set_arm_positions(self, side: str, q) -> None:
        """Teleport one arm to ``q`` (7,) rad at rest (tests, reset); a held part moves with it."""
        q = np.asarray(q, float).reshape(-1)
        if q.shape != (7,) or not np.all(np.isfinite(q)):
            raise RequestError(f"set_arm_positions: expected 7 finite values, got {q.tolist()}")
        side = "right" if sr.robot_model.side_prefix(side) == "r" else "left"
        arm = self.robot.arms[side]
        for name, value in zip(arm.joint_names, q):
            st.check_limits(name, np.array([value]), None)
        carried = [(g, g.part_in_tool(arm)) for g in self.grasps.values() if g.side == side]
        self.robot.teleport(side, q)
        for grasp, rel in carried:
            sr.set_body_pose(grasp.part_body, arm.tool_pose() @ rel)

    def execute(self, trajectory) -> ExecutionResult:
        """Run one ``JointTrajectory`` (``timing.JointTrajectory`` or alike) to its end."""
        return self.execute_many([trajectory])

    def execute_many(self, trajectories) -> ExecutionResult:
        """Run several trajectories (e.g. one per arm) at the same time from now; see
        :func:`sim_trajectory.execute`.

        Raises
        ------
        RequestError
            Any invalid trajectory (nothing has been simulated then), or joints shared between two.
        """
        return st.execute(self, trajectories)

    def execute_base(self, trajectory) -> tuple[ExecutionResult, np.ndarray]:
        """Drive the base and torso (joints ``odom_x``, ``odom_y``, ``odom_theta``, ``torso_lift_joint``)
        along ``trajectory``; returns the result and the base poses (M, 3) it went through
        (:func:`sim_drive.execute`). Raises :class:`RequestError` before moving for an invalid one."""
        return sim_drive.execute(self, trajectory)

    def base_pose(self) -> np.ndarray:
        """base_footprint in the world (4x4): the ``odom`` -> ``base_footprint`` transform."""
        return self.robot.mount.base_pose()

    def command_gripper(
        self, side: str, position_m: float, max_effort_n: float = -1.0
    ) -> sim_grasp.GripperResult:
        """Pr2GripperCommand: move the finger gap to ``position_m`` (m); see :func:`sim_grasp.command`."""
        return sim_grasp.command(self, side, position_m, max_effort_n)

    def pushed_home(self, name: str) -> tuple[str, ...]:
        """A push of part ``name`` ended: it is fastened as a part let go at its goal is
        (:func:`sim_fasten.fasten_if_seated`: to partners seated with it, or against which it is
        seated); the names it is fixed to. It keeps its give (``pushed``) until the backend
        closes the push window (the step's end, a failure, or another part's motion)."""
        from pr2_assembly.simulation.sim_fasten import fasten_if_seated

        return fasten_if_seated(self, name)

    def unfasten(self, name: str) -> tuple[str, ...]:
        """Undo the fastening of part ``name`` (:func:`sim_fasten.unfasten`: a recovery takes it
        off again); the names it was fastened to."""
        from pr2_assembly.simulation.sim_fasten import unfasten

        if name not in self.parts:
            raise RequestError(f"unfasten: no part {name!r} in task {self.task.name}")
        return unfasten(self, name)

    def run_until_settled(self, max_s: float = 2.0, lin_tol: float = 0.002, ang_tol: float = 0.02) -> float:
        """Step (holding the arms) until every free part moves slower than the tolerances (m/s, rad/s)
        for 0.1 s, or ``max_s`` passed; returns the simulated time spent (s)."""
        start, calm, window = self.steps, 0, max(1, round(0.1 / self.settings.step_s))
        held = set(self.held_parts().values())
        while (self.steps - start) * self.settings.step_s < max_s and calm < window:
            self.step(10)
            moving = [
                p
                for n, p in self.parts.items()
                if n not in held
                and p.body.isEnabled()
                and (
                    np.linalg.norm(p.body.getLinearVel()) > lin_tol
                    or np.linalg.norm(p.body.getAngularVel()) > ang_tol
                )
            ]
            calm = 0 if moving else calm + 10
        return (self.steps - start) * self.settings.step_s

    def evaluate(
        self, position_tolerance_m: float | None = None, orientation_tolerance_rad: float | None = None
    ) -> list[PartResult]:
        """Per part: pose error against the goal, slipped (a grasp broke), fell (dropped more than
        ``fall_drop_m`` or tilted more than ``fall_tilt_rad`` since it was last let go, while not
        held), success (within the tolerances and neither).

        This is the one rule that judges an assembly; the tolerances (m, rad) default to the
        settings' when None. Raises :class:`RequestError` for one that is not a positive number.
        """
        for field_name, value in (
            ("position_tolerance_m", position_tolerance_m),
            ("orientation_tolerance_rad", orientation_tolerance_rad),
        ):
            if value is not None and not (math.isfinite(value) and value > 0.0):
                raise RequestError(f"{field_name}: expected a positive tolerance, got {value}")
        s, held = self.settings, set(self.held_parts().values())
        if position_tolerance_m is None:
            position_tolerance_m = s.position_tolerance_m
        if orientation_tolerance_rad is None:
            orientation_tolerance_rad = s.orientation_tolerance_rad
        out = []
        for name, part in self.parts.items():
            pose = part.pose()
            dpos, drot = pose_error(pose, part.goal)
            fell = name not in held and (
                part.reference[2, 3] - pose[2, 3] > s.fall_drop_m
                or rotation_angle(part.reference[:3, :3], pose[:3, :3]) > s.fall_tilt_rad
            )
            ok = dpos <= position_tolerance_m and drot <= orientation_tolerance_rad and not fell
            ok = ok and not part.slipped
            out.append(PartResult(name, dpos, drot, part.slipped, fell, ok, self.fastened.get(name, ())))
        return out
