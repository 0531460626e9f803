"""The way each part comes out of the assembled model: the removal direction the verified
disassembly takes (:func:`.removal_order.disassemble` of the heuristic order), world frame.

make_task pushes a part home along the reverse of this direction when no grasp holds it at its
goal (:mod:`pr2_assembly.arm_planning.push_motion`).
"""

from __future__ import annotations

import numpy as np

from pr2_assembly.model import work_clock
from pr2_assembly.task_planning.disassembly import AssemblyModel
from pr2_assembly.task_planning.removal_order import PlanTimeoutError, disassemble
from pr2_assembly.task_planning.task_planner import heuristic_order


def removal_directions(task, time_budget_s: float = 30.0, last=(), strict: bool = False) -> dict:
    """Part name -> (3,) unit removal direction (world) of ``task``'s parts at their goals;
    empty when the assembly has no order (make_task's order check says why) or none was found
    within ``time_budget_s`` (work seconds: :func:`.removal_order.check_deadline` counts them).
    ``last``: parts the disassembly takes out after the others where it can (the base that stays
    put: the others go in while it is there). ``strict``: running out of the budget raises
    :class:`.removal_order.PlanTimeoutError` rather than returning {}."""
    deadline = work_clock.deadline(time_budget_s)
    try:
        model = AssemblyModel(task).build(deadline)
        order, _ = heuristic_order(model)
        result = disassemble(model, order, deadline, last=last)
    except PlanTimeoutError:
        if strict:
            raise
        return {}
    if not result.success:
        return {}
    return {name: np.asarray(model.directions[name][k], dtype=float) for name, k in result.removals}
