"""Task planning (paper IV.B): the order in which the parts are moved.

Entry: :func:`plan` ``(task, *, method, time_budget_s, seed) -> TaskPlan``: the paper's
bottom-to-top heuristic with "inner" parts, or (default) that order verified by disassembly with
FCL sweeps and gravity support (:mod:`.disassembly`, :mod:`.sweeps`, :mod:`.support`).
"""

from pr2_assembly.task_planning.order_diagnosis import explain_no_order
from pr2_assembly.task_planning.removal import removal_directions
from pr2_assembly.task_planning.removal_order import PlanTimeoutError
from pr2_assembly.task_planning.task_planner import METHODS, plan

__all__ = ["METHODS", "PlanTimeoutError", "explain_no_order", "plan", "removal_directions"]
