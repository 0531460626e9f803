"""PR2 arm forward and inverse kinematics, chain torso_lift_link -> {r,l}_gripper_tool_frame.

The chain (joint origins, axes, limits) is read from the parsed URDF (:mod:`robot_model`).
IK is closed form with the shoulder pan as the free angle (:mod:`ik_closed_form`), searched
on a pan grid that always contains the seed's pan, refined where the grid misses a narrow
feasible interval (:mod:`ik_search`, compiled), and verified by FK of the URDF chain.
Continuous joints (forearm roll, wrist roll) are unwrapped to the value nearest the seed, so a
path never jumps between -pi and pi.
Poses are 4x4 homogeneous matrices in torso_lift_link; units are m and rad.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from pr2_assembly.model import work_clock
from pr2_assembly.model.errors import AssemblyError, ErrorCode
from pr2_assembly.model.geometry import interpolate
from pr2_assembly.robot import ik_closed_form as cf
from pr2_assembly.robot import ik_search, robot_model
from pr2_assembly.robot.kinematic_tree import ArmTree, rotation_error

_LOG = logging.getLogger(__name__)

ROOT_LINK = "torso_lift_link"
POSITION_TOLERANCE_M = 1e-5
ORIENTATION_TOLERANCE_RAD = 1e-4
PAN_STEP_RAD = 0.02
"""Coarse shoulder-pan grid step; narrow feasible intervals are found by refinement."""
ZOOM_STOP_RAD = 1e-3
"""Stop refining the pan near the best solution once the joint distance improves less."""


@dataclass(frozen=True)
class IKResult:
    """Outcome of one IK query (a failure is a return value, not an exception).

    Attributes
    ----------
    success : bool
    q : (7,) ndarray or None
        Joint values (rad) in chain order; None on failure.
    message : str
    position_error_m, orientation_error_rad : float
        FK error of ``q`` against the target (inf on failure).
    error_code : ErrorCode
        ``SUCCESS``, ``UNREACHABLE`` or ``LIMIT_VIOLATION`` (too large a step from the seed).
    """

    success: bool
    q: np.ndarray | None
    message: str
    position_error_m: float = float("inf")
    orientation_error_rad: float = float("inf")
    error_code: ErrorCode = field(default=ErrorCode.SUCCESS)


def _fail(message: str, code: ErrorCode = ErrorCode.UNREACHABLE) -> IKResult:
    return IKResult(False, None, message, error_code=code)


_WARM = [False]
"""Whether an IK query has run in this process (the numba kernels are loaded)."""


@lru_cache(maxsize=2)
def _arm_tree(prefix: str) -> ArmTree:
    return ArmTree.from_urdf(robot_model.robot_urdf(), ROOT_LINK, prefix)


class ArmKinematics:
    """FK/IK of one PR2 arm.

    Parameters
    ----------
    side : str
        ``"right"`` or ``"left"`` (``"r"`` / ``"l"`` accepted).

    Attributes
    ----------
    joint_names : tuple of str
        The 7 arm joints in chain order.
    lower, upper : (7,) ndarray
        Soft limits (rad); -inf / inf for the continuous joints.
    continuous : (7,) bool ndarray
        True for forearm roll and wrist roll.
    mid : (7,) ndarray
        Mid-range pose (continuous joints at 0), the default IK seed.
    tool_link : str
        ``{r,l}_gripper_tool_frame``.
    """

    def __init__(self, side: str):
        prefix = robot_model.side_prefix(side)
        self.side = "right" if prefix == "r" else "left"
        self.joint_names = robot_model.arm_joint_names(prefix)
        self.tool_link = f"{prefix}_gripper_tool_frame"
        self._tree = _arm_tree(prefix)
        limits = [robot_model.joint_limits(name) for name in self.joint_names]
        self.lower = np.array([lim.lower for lim in limits])
        self.upper = np.array([lim.upper for lim in limits])
        self.continuous = np.array([lim.continuous for lim in limits])
        finite = ~self.continuous
        self.mid = np.zeros(7)
        self.mid[finite] = 0.5 * (self.lower[finite] + self.upper[finite])
        self.geometry = self._tree.arm_geometry(self.joint_names, self.tool_link)
        self._packed = self.geometry.packed()
        steps, tail = self._tree.folded_chain(self.tool_link)
        self._fk_chain = (
            np.array([origin for origin, _joint in steps]),
            np.array([joint.axis for _origin, joint in steps], dtype=float),
            np.ascontiguousarray(tail),
        )
        self._grids: dict[float, np.ndarray] = {}
        self._ones = np.ones(7)
        self._settings = np.array([ZOOM_STOP_RAD, POSITION_TOLERANCE_M, ORIENTATION_TOLERANCE_RAD])
        if not _WARM[0]:  # load the compiled kernels now (~0.2 s), not inside a timed first query
            with work_clock.uncounted():  # once a process: a later make_task would not count it
                _WARM[0] = self.ik(self.fk(self.mid), self.mid).success

    # ----------------------------------------------------------------- forward kinematics
    def fk(self, q) -> np.ndarray:
        """Tool-frame pose in torso_lift_link.

        Parameters
        ----------
        q : (7,) array_like
            Arm joint values (rad).

        Returns
        -------
        (4, 4) ndarray
        """
        return self._tree.chain_pose(self._values(q), self.tool_link)

    def link_poses(self, q, gripper_gap: float = 0.0) -> dict[str, np.ndarray]:
        """Poses of every arm link (shoulder to finger tips, palm and tool frame).

        Parameters
        ----------
        q : (7,) array_like
            Arm joint values (rad).
        gripper_gap : float
            Finger opening (m, 0 .. 0.09); sets the finger joints.

        Returns
        -------
        dict of str -> (4, 4) ndarray
            Link name -> pose in torso_lift_link.
        """
        values = self._values(q)
        values.update(self._tree.finger_values(gripper_gap))
        return self._tree.link_poses(values)

    def _values(self, q) -> dict[str, float]:
        q = np.asarray(q, dtype=float).reshape(-1)
        if q.shape != (7,):
            raise AssemblyError(f"arm configuration must have 7 values, got {q.size}")
        return dict(zip(self.joint_names, q.tolist(), strict=True))

    def within_limits(self, q, tol: float = 1e-9) -> bool:
        """True if ``q`` (7,) lies inside the soft limits (continuous joints always do)."""
        q = np.asarray(q, dtype=float)
        return bool(np.all((q >= self.lower - tol) & (q <= self.upper + tol)))

    def pose_error(self, q, target: np.ndarray) -> tuple[float, float]:
        """(position error m, orientation error rad) of FK(q) against ``target`` (4, 4)."""
        pose = self.fk(q)
        position = float(np.linalg.norm(pose[:3, 3] - target[:3, 3]))
        return position, rotation_error(pose[:3, :3], target[:3, :3])

    # ----------------------------------------------------------------- inverse kinematics
    def ik(
        self,
        target: np.ndarray,
        seed=None,
        *,
        max_joint_step: float | None = None,
        weights=None,
        pan_step: float = PAN_STEP_RAD,
    ) -> IKResult:
        """Joint values reaching ``target``, nearest to ``seed``.

        Parameters
        ----------
        target : (4, 4) ndarray
            Tool-frame pose in torso_lift_link (m).
        seed : (7,) array_like, optional
            Reference configuration (rad); defaults to :attr:`mid`. Continuous joints of the
            answer are unwrapped to the values nearest the seed.
        max_joint_step : float, optional
            Fail (``LIMIT_VIOLATION``) if the nearest solution moves any joint by more (rad).
        weights : (7,) array_like, optional
            Weights of the joint distance used to choose the nearest solution (default 1).
        pan_step : float
            Shoulder-pan grid step (rad).

        Returns
        -------
        IKResult
        """
        work_clock.tick(work_clock.IK_UNITS)  # the planners' clock counts work, not wall time
        target = np.ascontiguousarray(target, dtype=float)
        seed = self.mid if seed is None else np.ascontiguousarray(seed, dtype=float)
        if target.shape != (4, 4):
            raise AssemblyError("IK target must be a finite 4x4 pose")
        if seed.shape != (7,):
            raise AssemblyError("IK seed must be 7 finite joint values")
        weights = self._ones if weights is None else np.ascontiguousarray(weights, dtype=float)
        if weights.shape != (7,):  # the compiled search reads 7 values unchecked
            raise AssemblyError("IK weights must be 7 values")
        status, answer = ik_search.query(
            self._packed, self._fk_chain, target, seed, weights, self._coarse_grid(pan_step), pan_step,
            self.lower, self.upper, self.continuous, self._settings,
        )  # fmt: skip
        if status != ik_search.OK:
            return self._failure(status, answer)
        step = answer[9]
        if max_joint_step is not None and step > max_joint_step:
            msg = f"{self.side} arm: nearest IK solution needs a {step:.3f} rad joint step"
            return _fail(f"{msg} > max_joint_step {max_joint_step:.3f}", ErrorCode.LIMIT_VIOLATION)
        return IKResult(True, answer[:7], "solved", float(answer[7]), float(answer[8]))

    def _failure(self, status: int, answer: np.ndarray) -> IKResult:
        """The exception or failed IKResult of a non-OK :func:`ik_search.query` status."""
        if status == ik_search.BAD_TARGET:
            raise AssemblyError("IK target must be a finite 4x4 pose")
        if status == ik_search.BAD_SEED:
            raise AssemblyError("IK seed must be 7 finite joint values")
        if status == ik_search.OUT_OF_REACH:
            return _fail(
                f"{self.side} arm: target out of reach: wrist centre {answer[7]:.3f} m from the "
                f"shoulder, reach {self.geometry.reach:.3f} m"
            )
        if status == ik_search.NO_CANDIDATE:
            return _fail(f"{self.side} arm: no IK solution inside the soft joint limits")
        return _fail(f"{self.side} arm: IK candidates failed the FK check")

    def ik_all(self, target: np.ndarray, seed=None, pan_step: float = 0.01) -> list[np.ndarray]:
        """Every solution on a shoulder-pan grid.

        Parameters
        ----------
        target : (4, 4) ndarray
            Tool-frame pose in torso_lift_link (m).
        seed : (7,) array_like, optional
            Continuous joints are unwrapped to it (default: into (-pi, pi]).
        pan_step : float
            Grid step (rad).

        Returns
        -------
        list of (7,) ndarray
            Solutions inside the soft limits, ordered by pan then roll branch.
        """
        seed = np.zeros(7) if seed is None else np.asarray(seed, dtype=float)
        work_clock.tick(work_clock.IK_SWEEP_UNITS)
        pans = self._pan_grid(pan_step)
        q, violation = cf.solve_for_pans(self.geometry, target, pans, self.lower, self.upper)
        q = cf.unwrap_to_seed(q[violation == 0.0], seed, self.continuous)
        order = np.lexsort((np.arange(len(q)), q[:, 0]))
        return [q[i] for i in order if self._verified(q[i], target)]

    def _coarse_grid(self, step: float) -> np.ndarray:
        """The pan grid of :meth:`_pan_grid` (without a seed pan), cached per step."""
        grid = self._grids.get(step)
        if grid is None:
            grid = self._grids[step] = self._pan_grid(step)
        return grid

    def _pan_grid(self, step: float, seed_pan: float | None = None) -> np.ndarray:
        lo, hi = self.lower[0], self.upper[0]
        pans = np.linspace(lo, hi, int(np.ceil((hi - lo) / step)) + 1)
        if seed_pan is not None:
            pans = np.append(pans, np.clip(seed_pan, lo, hi))
        return pans

    def _verified(self, q: np.ndarray, target: np.ndarray) -> bool:
        position, rotation = self.pose_error(q, target)
        return position <= POSITION_TOLERANCE_M and rotation <= ORIENTATION_TOLERANCE_RAD


REFINE_PARTS = 10
"""A tool step whose nearest IK solution moves a joint too far is retried in this many parts."""


def ik_refined(
    kin: ArmKinematics, previous: np.ndarray, target: np.ndarray, seed: np.ndarray, max_joint_step: float
) -> np.ndarray | None:
    """Configurations (REFINE_PARTS, 7) along the tool move ``previous`` -> ``target`` (4, 4).

    Near a wrist singularity the arm turns fast but continuously: a 1 cm tool step may need a
    0.4 rad joint step that 1 mm steps split into 0.05 rad ones. Each configuration is the IK
    solution nearest the one before, within ``max_joint_step``; the last reaches ``target``.
    None when a part still needs a larger step (a real branch change, e.g. at a joint limit).
    """
    path, current = [], np.asarray(seed, dtype=float)
    for pose in interpolate(previous, target, np.arange(1, REFINE_PARTS + 1) / REFINE_PARTS):
        result = kin.ik(pose, current, max_joint_step=max_joint_step)
        if not result.success:
            return None
        current = result.q
        path.append(current)
    return np.array(path)
