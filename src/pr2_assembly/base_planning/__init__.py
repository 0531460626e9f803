"""Base planning (the paper's first future work): where the PR2 stands for each step.

Entry: :func:`plan` ``(task, steps, *, seed, time_budget_s) -> BasePlan``: a station (base pose
and torso height, :class:`pr2_assembly.model.RobotSetup`) per step, kept while it reaches
(:mod:`.placement`: the object planner's carriers followed with exact IK), and for each change a
collision-free, timed SE(2) drive (:mod:`.base_motion`, OMPL) of the robot body
(:mod:`.robot_body`: base footprint, torso, arms at HOME). A task within reach plans no move.
A step no station reaches whole is picked, driven in hand and placed (:mod:`.carry`).
"""

from pr2_assembly.base_planning.base_motion import BaseTrajectory, time_parameterize
from pr2_assembly.base_planning.base_planner import BaseMove, BasePlan, plan, replan_held, station_after
from pr2_assembly.base_planning.carry import HeldPart, restrict_grasps
from pr2_assembly.base_planning.placement import STAND_CLEARANCE_M, TORSO_HEIGHTS_M, base_world
from pr2_assembly.base_planning.robot_body import RobotBody
from pr2_assembly.base_planning.step_reach import reaches

__all__ = [
    "STAND_CLEARANCE_M",
    "TORSO_HEIGHTS_M",
    "BaseMove",
    "BasePlan",
    "BaseTrajectory",
    "HeldPart",
    "RobotBody",
    "base_world",
    "plan",
    "reaches",
    "replan_held",
    "restrict_grasps",
    "station_after",
    "time_parameterize",
]
