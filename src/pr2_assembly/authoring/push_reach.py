"""The reach model as the push search asks it: does a hold work at a release? Cheapest check first.

:func:`.push_release.find_push` reads only whether a hold's :meth:`.grasp_reach.ReachModel.
verdict` works at a release (the first that works is kept), never which check failed. A hold
works when some torso passes both IK checks of each arm, each open gripper misses the
obstruction, and a pair's grippers miss each other: an *and*, whatever the order. The verdict
solves the IK first (it names the first failed check of :data:`.reach_checks.CHECKS`), but at a
release the part is still in the neighbour it is pushed into, and nearly every hold's gripper
hits it (the cabinet's doors at one yaw: 10,558 of 12,855 verdicts failed the clearance, 2,272
the IK): one gripper query (3 work units) each, against two IK solves (4 units each) before it.
So here the grippers are checked first, and only a hold whose grippers are clear is given the
full verdict: the same holds work, so the same push is found, for less work. Poses are 4x4
world arrays; units m.
"""

from __future__ import annotations

import numpy as np

from pr2_assembly.authoring.grasp_reach import approach_of
from pr2_assembly.authoring.reach_checks import CHECK_CLEARANCE, Verdict


class ClearanceFirst:
    """``reach`` (a :class:`.grasp_reach.ReachModel`) for the push search: every attribute its
    own, but :meth:`verdict`, whose answer is only to be read as works or not."""

    def __init__(self, reach):
        self._reach = reach

    def __getattr__(self, name: str):
        if name == "_reach":  # not set yet (copy, pickle): looking it up here would recurse
            raise AttributeError(name)
        return getattr(self._reach, name)

    def verdict(self, hold, part_pose: np.ndarray, obstruction, torsos=None) -> Verdict:
        """A failed clearance when an open gripper of ``hold`` hits ``obstruction`` at
        ``part_pose`` (no IK solved: its detail says so, as the IK may fail too, so it is not
        the first failed check of :data:`.reach_checks.CHECKS`), else the reach model's own.
        The gripper is the reach model's own check (:meth:`.grasp_reach.ReachModel.gripper_clear`:
        its FCL objects moved, not built anew for every hold and release)."""
        back = approach_of(hold)
        for side, grasp in hold.grasps:
            if not self._reach.gripper_clear(part_pose, grasp, obstruction, back):
                return Verdict(CHECK_CLEARANCE, f"{side} gripper hits something (IK not checked)")
        return self._reach.verdict(hold, part_pose, obstruction, torsos)
