"""The fixed pieces of a part path: the straight depart and insert moves, and the final re-check.

A path is *depart* (a straight move along the step's removal direction until the part has room),
*transfer* (OMPL, between the lift-off and pre-insertion poses) and *insert* (a straight move
along the step's approach direction). A sideways insert (approach not mostly vertical) ends a
few millimetres above the target and sets the part down from there: sliding at the resting
height, a part that sags by a fraction of a millimetre in the gripper catches the front face of
its support (a shelf on its ledges pushes the whole frame over). One that cannot hover there
(its dowels already in their holes) is set down short of the target instead and slides the
last millimetres (:func:`set_down_short`), when that is the shorter insert. A part screwed to
one that is there does neither: it goes in along its thread (:func:`threaded`).

The straight lines touch things (a board resting on the table, a leg in a hole with 0.5 mm
clearance), so they are checked with the ``contact`` probe (shrunk by a small tolerance). Poses
are 4x4 world arrays (task units: m for the PR2's worlds); every length is the task's
(:mod:`pr2_assembly.object_planning.scale`). A free-flying part whose start (target) already has
room on every side has no depart (insert) line: its transfer starts (ends) there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pr2_assembly.model.errors import ErrorCode
from pr2_assembly.model.fastening import thread_pairs
from pr2_assembly.model.geometry import densify
from pr2_assembly.object_planning.part_probe import StepProbes
from pr2_assembly.object_planning.piece_probe import motion, segment_free
from pr2_assembly.object_planning.scale import WAYPOINT_STEP_M
from pr2_assembly.object_planning.screw_turn import ScrewTurn
from pr2_assembly.object_planning.triangle_probe import TriangleProbe

VERTICAL_COS = 0.7  # an approach with |z| above this is vertical: it sets the part down itself
WAYPOINT_STEP_RAD = math.radians(2.0)


class StepError(Exception):
    """An expected planning failure of one part (turned into a failed ObjectPlan)."""

    def __init__(self, code: ErrorCode, reason: str):
        super().__init__(reason)
        self.code = code


@dataclass(frozen=True, eq=False)
class Lines:
    """The fixed poses (4, 4) of one step's path, in path order."""

    start: np.ndarray
    lift_off: np.ndarray
    pre_insert: np.ndarray
    hover: np.ndarray
    target: np.ndarray
    waypoint_step: float = WAYPOINT_STEP_M
    screw: ScrewTurn | None = None  # turn the straight insert's end at the thread's pitch

    @property
    def fixed(self) -> tuple[np.ndarray, ...]:
        return self.start, self.lift_off, self.pre_insert, self.hover, self.target

    def depart(self) -> list[np.ndarray]:
        """Dense poses of the depart move (only the start when there is none)."""
        return self._dense([self.start, self.lift_off])

    def insert(self) -> list[np.ndarray]:
        """Dense poses of the insert move (and the set-down from the hover pose, if any). With
        a ``screw``, the move along the thread's axis turns: the whole insert, or after a part
        set down short of its target (:func:`set_down_short`) the slide in from there."""
        line = self._dense([self.pre_insert, self.hover])
        if self.screw is not None and self.hover is self.target:
            return self.screw.insert(line)
        slide = self._dense([self.hover, self.target])
        if self.screw is not None:  # the drop is off the thread; the slide starts unturned
            slide = self.screw.insert(slide)
        return line + slide[1:]

    def _dense(self, poses) -> list[np.ndarray]:
        if len(poses) == 2 and poses[0] is poses[1]:  # no line
            return [poses[0]]
        return densify(poses, self.waypoint_step, WAYPOINT_STEP_RAD)


def shifted(pose: np.ndarray, offset) -> np.ndarray:
    """``pose`` (4, 4) translated by ``offset`` (3,)."""
    out = pose.copy()
    out[:3, 3] += offset
    return out


def unit(vector) -> np.ndarray:
    vector = np.asarray(vector, dtype=float)
    return vector / np.linalg.norm(vector)


def straight_out(probes: StepProbes, pose: np.ndarray, direction: np.ndarray, min_m: float, what: str):
    """Length of the straight move out of ``pose`` (see :meth:`StepProbes.line_out`)."""
    lengths = probes.lengths
    length, reason = probes.line_out(
        pose, direction, min_m, lengths.line_step, lengths.line_extra, lengths.max_line
    )
    if length is None:
        raise StepError(ErrorCode.NO_PATH, f"{what} {reason}")
    return length


def threaded(probes: StepProbes) -> bool:
    """Is the step's part screwed to a part that is there? It goes in along the thread's axis
    (the step's approach) all the way: raised off the axis by a hover height, or set down onto
    it from above, the screw rule no longer holds (the thread is not coaxial) and a nut came
    down onto its bolt through the exact triangles' lower-bound depths."""
    if probes.scene is None or not probes.part:
        return False
    partners = thread_pairs(probes.scene.task).get(probes.part, {})
    return any(name in probes.world.names for name in partners)


def hover_pose(probes: StepProbes, target: np.ndarray, approach: np.ndarray) -> np.ndarray:
    """Where the insert along unit ``approach`` ends: above ``target`` for a sideways insert."""
    if abs(approach[2]) > VERTICAL_COS or threaded(probes):
        return target
    for height in probes.lengths.hover:
        raised = shifted(target, (0.0, 0.0, height))
        if segment_free(probes.contact, target, raised, probes.radius, probes.lengths.line_step):
            return raised
    return target


def plan_lines(
    probes: StepProbes, start: np.ndarray, target: np.ndarray, depart, approach, free: bool = False
) -> Lines:
    """The depart and insert moves of a step; raises :class:`StepError` when one is blocked.

    ``free`` (a free-flying task): no line out of an end that is free with the margin (nothing
    has to be lifted out of a hole; a body in a narrow corridor starts its search there).
    """
    depart, approach, lengths = unit(depart), unit(approach), probes.lengths
    if free and probes.margin.free(start):
        lift_off = start
    else:
        lift = straight_out(probes, start, depart, lengths.min_depart, "lifting out of the start")
        lift_off = shifted(start, lift * depart)
    if free and probes.margin.free(target):
        return Lines(start, lift_off, target, target, target, lengths.waypoint_step)
    hover, sideways = hover_pose(probes, target, approach), abs(approach[2]) <= VERTICAL_COS
    try:
        hover, back = _back_out(probes, hover, target, approach)
    except StepError:
        # a sideways insert skimming its support (a leg screwed in along the table, 1.5 mm above
        # it) never clears the margin along its approach: set down beyond its thread, slide in
        shortcut = (
            set_down_short(probes, target, approach, lengths.max_line, clear=True) if sideways else None
        )
        if shortcut is None:
            raise
        return Lines(start, lift_off, *shortcut, target, lengths.waypoint_step)
    pre_insert = shifted(hover, -back * approach)
    if hover is target and sideways and not threaded(probes):
        pre_insert, hover = set_down_short(probes, target, approach, back) or (pre_insert, hover)
    return Lines(start, lift_off, pre_insert, hover, target, lengths.waypoint_step)


def _back_out(probes: StepProbes, hover: np.ndarray, target: np.ndarray, approach: np.ndarray):
    """``(hover, length)`` of the straight line backed out of ``hover`` along ``-approach``, or
    out of ``target`` when the raised ``hover`` has none (a door lifted on its rod: in level)."""
    what = "backing out of the target"
    try:
        return hover, straight_out(probes, hover, -approach, probes.lengths.min_insert, what)
    except StepError:
        if hover is target:
            raise
    return target, straight_out(probes, target, -approach, probes.lengths.min_insert, what)


def set_down_short(
    probes: StepProbes, target: np.ndarray, approach: np.ndarray, back_m: float, clear: bool = False
):
    """``(pre_insert, engage)`` of an insert that comes down short of ``target`` and slides in the
    rest along unit ``approach``; None when that is not shorter than backing out ``back_m``.
    ``clear``: only where the part at ``engage`` touches nothing (the exact pieces), so a screwed
    part is set down wholly out of its thread and goes in along the axis all the way.

    A part that stands on its support at the target and goes in sideways (a drawer side's dowels
    into the back, a panel onto them) cannot hover above the target, and backing out along the
    support it touches never has room: that line runs to the table's edge (35 cm for the drawer
    box's sides) and the carry would drag the part along the table from beyond its edge, where
    its lower face catches the edge. Instead the part is set down (straight down, from where it
    has room above) at ``engage``, the first pose backed out along the approach from which it
    can rise by the hover height, and slides the last few millimetres.
    """
    lengths = probes.lengths
    up, rise = np.array([0.0, 0.0, 1.0]), lengths.hover[0]
    for k in range(1, math.ceil(back_m / lengths.line_step)):
        short = k * lengths.line_step
        if short + lengths.min_insert >= back_m:
            return None
        engage = shifted(target, -short * approach)  # on the straight line backed out: free
        if clear and not probes.contact.free(engage, along=-approach):
            return None  # the line backed out is blocked here (it was not checked this far)
        if clear and not probes.exact.free(engage):
            continue
        if not segment_free(
            probes.contact, engage, shifted(engage, rise * up), probes.radius, lengths.line_step
        ):
            continue
        down, _ = probes.line_out(
            engage, up, lengths.min_insert, lengths.line_step, lengths.line_extra, lengths.max_line
        )
        if down is not None and short + down < back_m:
            return shifted(engage, down * up), engage
    return None


def assemble(lines: Lines, transfer: list) -> tuple[list, list]:
    """Densified poses and phase labels of depart + transfer (its inner poses) + insert."""
    depart, middle, insert = lines.depart(), lines._dense(transfer)[1:-1], lines.insert()
    poses = depart + middle + insert
    phases = ["depart"] * len(depart) + ["transfer"] * len(middle) + ["insert"] * len(insert)
    return poses, phases


def path_free(probes: StepProbes, poses: list, phases: list, planned: bool = False) -> bool:
    """Re-check the waypoints and segments: straight phases with contact tolerance, else exact.

    ``planned``: the path is :func:`assemble`'s, from lines built here and a transfer whose every
    motion OMPL validated with the margin. Then the lines (built with the same probe and step)
    are not checked again, nor the transfer where the margin covers the motion between its
    checks (:meth:`StepProbes.margin_covers`); a transfer searched with triangles
    (:class:`TriangleProbe`) is then re-checked with the solid pieces at its densified poses
    only (the waypoint step, about the check step), for a body wholly inside another.
    """
    lengths = probes.lengths
    if not probes.contact.free(poses[0], along=motion(poses[0], poses[1]) if len(poses) > 1 else None):
        return False
    covered = planned and probes.margin_covers()
    triangles = isinstance(probes.margin, TriangleProbe)  # blind to a body inside another
    for i in range(len(poses) - 1):
        straight = phases[i] == phases[i + 1] and phases[i] != "transfer"
        if planned and (straight or (covered and not triangles)):
            continue
        if covered and not straight:  # the margin covers between checks: the solids at each pose
            if not probes.exact.free(poses[i + 1]):  # (densified to about the check step)
                return False
            continue
        probe = probes.contact if straight else probes.exact
        step = lengths.line_step if straight else lengths.recheck_step
        if not segment_free(probe, poses[i], poses[i + 1], probes.radius, step):
            return False
    return True
