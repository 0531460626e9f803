"""Faults on purpose: physical causes injected into a :class:`~.simulation.Simulation` run.

``assemble --inject slip@2,push@3:1`` gives a list of :class:`Fault`; a :class:`FaultInjector`
(the pipeline's side) sends each one once, in the step it names (1-based, in execution order),
at a time of that step drawn from its own seeded generator, to a :class:`FaultSchedule` on the
simulator's side (in process, or the simulator node's ``~inject_fault`` service):

* ``slip@STEP`` - the finger pads of the carrying gripper lose their friction (``SLIP_MU``) at a
  random time of the step's carry: the grasp then breaks by the simulator's own load check.
* ``drop@STEP`` - the carrying gripper opens at a random time of the carry (the constraint goes
  and the fingers move apart): the part falls where it is.
* ``push@STEP[:N]`` - a horizontal impulse (``PUSH_SPEED_M_S`` times the part's mass, random
  direction) on the part placed by step N (default: the step before STEP), at a random time of
  step STEP, as an arm knocking it would.
* ``offset@STEP:MM`` - the hand lets the part go MM mm off its planned release pose (random
  horizontal direction): the part is moved by that much as the release begins (less, or a
  little higher, where that would put it into a neighbour or a finger: :func:`free_release`),
  then falls and settles by physics.

None of them edits where a part ends: the simulation decides that. Units: m, s, kg.
"""

from __future__ import annotations

import dataclasses
import logging
import re
from dataclasses import dataclass

import numpy as np

from pr2_assembly.model.errors import RequestError
from pr2_assembly.simulation import sim_release

LOG = logging.getLogger(__name__)

KINDS = ("slip", "drop", "push", "offset")
SLIP_MU = 1e-3  # greased pads: the squeeze holds almost nothing
PUSH_SPEED_M_S = 0.8  # a block on wood (mu 0.7) slides ~5 cm
SEED_STRIDE = 7919  # between the simulator seeds of two faults in one step (a prime)
OPEN_GAP_STEP_M = 0.01  # how far the fingers move apart when a drop opens them
RELEASE_LIFT_M = 0.001  # an offset release starts this far up, so nothing starts interpenetrated
OFFSET_FRACTIONS = (1.0, 0.75, 0.5, 0.25, 0.0)  # of the asked shift, tried longest first
OFFSET_TURNS = (0.0, np.pi / 2, np.pi, 3 * np.pi / 2)  # of its direction (a finger may block one)
OFFSET_LIFTS_M = (RELEASE_LIFT_M, 0.005, 0.01, 0.02, 0.04, 0.08)  # heights a release is tried at
OFFSET_OVERLAP_M = 0.001  # deeper overlap than at the planned release than this is a teleport
_SPEC = re.compile(r"^(slip|drop|push|offset)@(\d+)(?::(\d+(?:\.\d+)?))?$")


@dataclass(frozen=True)
class Fault:
    """One injected fault: ``kind`` (:data:`KINDS`), ``step`` (1-based) and ``value`` (push: the
    step whose part is pushed, 0 for the step before; offset: mm)."""

    kind: str
    step: int
    value: float = 0.0

    @property
    def label(self) -> str:
        return f"{self.kind}@{self.step}" + (f":{self.value:g}" if self.value else "")


def parse_faults(text: str) -> tuple[Fault, ...]:
    """``"slip@2,offset@3:20"`` -> Faults; raises :class:`RequestError` naming the bad item."""
    faults = []
    for item in filter(None, (s.strip() for s in text.split(","))):
        match = _SPEC.match(item)
        if match is None:
            raise RequestError(
                f"--inject: {item!r} is not slip@STEP, drop@STEP, push@STEP[:N] or offset@STEP:MM"
            )
        kind, step, value = match.group(1), int(match.group(2)), float(match.group(3) or 0.0)
        if step < 1 or (kind == "offset" and value <= 0) or (kind in ("slip", "drop") and value):
            raise RequestError(f"--inject: {item!r}: steps count from 1; offset needs MM > 0")
        if kind == "push" and value and (value != int(value) or value >= step):
            raise RequestError(f"--inject: {item!r}: N must be an earlier step than {step}")
        faults.append(Fault(kind, step, value))
    return tuple(faults)


@dataclass
class _Armed:
    fault: Fault
    segment: int  # index in the step's segments
    at_fraction: float  # of that segment's duration
    target: str  # the part it acts on
    seed: int = 0  # of what it does in the simulator (a push's direction): one a fault


class FaultInjector:
    """Which fault acts when (the pipeline's side); each :class:`Fault` acts once.

    The pipeline calls :meth:`start_step` before a step and :meth:`start_segment` before each
    of its segments; at the segment a fault falls in, it is sent with its delay into the
    segment to ``send(kind, part, value, delay_s, seed, label) -> (ok, message)``: a backend's
    ``inject_fault``, which a :class:`FaultSchedule` on the simulator's side applies.
    ``sent`` has one entry a fault: ``{fault, step, applied, detail}``.
    """

    def __init__(self, faults, seed: int):
        self.faults = tuple(faults)
        self.seed = int(seed)
        self.send = None
        self.armed: list[_Armed] = []
        self.sent: list[dict] = []
        self.used: set[Fault] = set()

    def start_step(self, k: int, motion, placed: dict) -> None:
        """Step ``k`` (1-based) runs ``motion`` (its segments); ``placed``: step number -> part
        of the steps done so far."""
        self.armed = []
        for index, fault in enumerate(self.faults):
            if fault.step != k or fault in self.used:
                continue
            rng = np.random.default_rng([self.seed, k, index])
            armed = _arm(fault, motion, placed, rng, k)
            if isinstance(armed, str):
                self._record(fault, False, armed)
            else:
                self.armed.append(dataclasses.replace(armed, seed=self.fault_seed(index)))

    def fault_seed(self, index: int) -> int:
        """The simulator-side seed of fault ``index``: the run's seed plus its step, plus
        ``SEED_STRIDE`` times the number of faults listed before it in the same step, so two
        faults of one step (``push@3:1,push@3:2``) push in their own directions while a step's
        first fault keeps the seed it always had."""
        fault = self.faults[index]
        earlier = sum(1 for f in self.faults[:index] if f.step == fault.step)
        return self.seed + fault.step + SEED_STRIDE * earlier

    def start_segment(self, index: int, segment) -> None:
        """Segment ``index`` of the step starts now: send its faults (an offset acts at once)."""
        for armed in [a for a in self.armed if a.segment == index]:
            self.armed.remove(armed)
            fault = armed.fault
            delay = 0.0 if fault.kind == "offset" else armed.at_fraction * segment.duration_s
            ok, detail = self.send(fault.kind, armed.target, fault.value, delay, armed.seed, fault.label)
            self._record(fault, ok, detail)

    def entries(self, applied=()) -> list[dict]:
        """``sent``, each completed by what the simulator logged applying it (``applied``:
        :attr:`FaultSchedule.log`, when the simulator is in this process)."""
        done = {entry["label"]: entry for entry in applied}
        out = []
        for entry in self.sent:
            log = done.get(entry["fault"])
            out.append({**entry, **({"applied": log["applied"], "detail": log["detail"]} if log else {})})
        return out

    def _record(self, fault: Fault, ok: bool, detail: str) -> None:
        self.used.add(fault)
        self.sent.append({"fault": fault.label, "step": fault.step, "applied": ok, "detail": detail})
        LOG.info("fault %s: %s", fault.label, detail)


@dataclass
class _Pending:
    kind: str
    part: str
    value: float
    at_s: float  # simulated time it acts at
    seed: int
    label: str


class FaultSchedule:
    """The simulator's side: faults applied to ``sim`` after a delay of simulated time.

    :meth:`schedule` fires a fault without delay at once, the others from the simulation's
    observer (chained with one already set, e.g. the ROS node's publisher). ``log`` has one
    entry a fault applied: ``{label, kind, part, applied, time_s, detail}``. A reset of the
    simulation (its clock goes back) drops the faults still pending.
    """

    def __init__(self):
        self.sim = None
        self.pending: list[_Pending] = []
        self.log: list[dict] = []
        self._chained = None
        self._last_s = 0.0

    def attach(self, sim) -> None:
        """Act on ``sim``; its observer keeps running."""
        if self.sim is not sim:
            self.sim, self._chained = sim, sim.observer
            sim.observer = self._observe

    def schedule(self, kind: str, part: str, value: float, delay_s: float, seed: int, label: str = ""):
        """Apply fault ``kind`` to ``part`` after ``delay_s`` s; (ok, message). Raises
        :class:`RequestError` for an unknown kind or part or a bad delay (nothing scheduled)."""
        if kind not in KINDS or part not in self.sim.parts:
            raise RequestError(f"inject fault: unknown kind {kind!r} or part {part!r}")
        if not (np.isfinite(delay_s) and delay_s >= 0.0 and np.isfinite(value)):
            raise RequestError(
                f"inject fault: delay_s {delay_s} and value {value} must be finite, delay >= 0"
            )
        if self.sim.time_s < self._last_s:  # reset since the last observe: drop the old run's faults
            self.pending.clear()
        self._last_s = self.sim.time_s
        pending = _Pending(kind, part, float(value), self.sim.time_s + delay_s, int(seed), label or kind)
        if delay_s <= 0.0:
            return self._fire(pending)
        self.pending.append(pending)
        return True, f"{pending.label} on {part} scheduled at t={pending.at_s:.3f} s"

    def _observe(self, sim) -> None:
        if self._chained is not None:
            self._chained(sim)
        if sim.time_s < self._last_s:  # reset: the faults were for the run before
            self.pending.clear()
        self._last_s = sim.time_s
        for pending in [p for p in self.pending if p.at_s <= sim.time_s]:
            self._fire(pending)

    def _fire(self, pending: _Pending) -> tuple[bool, str]:
        if pending in self.pending:
            self.pending.remove(pending)
        rng = np.random.default_rng([pending.seed, KINDS.index(pending.kind)])
        ok, detail = _APPLY[pending.kind](self.sim, pending.part, pending.value, rng)
        time_s = round(self.sim.time_s, 3)
        entry = {"label": pending.label, "kind": pending.kind, "part": pending.part}
        self.log.append({**entry, "applied": ok, "time_s": time_s, "detail": detail})
        LOG.info("fault %s: %s", pending.label, detail)
        return ok, detail


def _arm(fault: Fault, motion, placed: dict, rng, k: int) -> _Armed | str:
    """Where in step ``k`` the fault acts, or why it cannot."""
    kinds = [s.kind for s in motion.segments]
    if fault.kind in ("slip", "drop"):
        carries = [i for i, kind in enumerate(kinds) if kind == "carry"]
        if not carries:
            return f"step {k} carries nothing"
        fraction = float(rng.uniform(0.1, 0.5))  # in the transfer, before the insertion
        return _Armed(fault, carries[int(rng.integers(len(carries)))], fraction, motion.part)
    if fault.kind == "offset":
        releases = [i for i, kind in enumerate(kinds) if kind == "release"]
        return _Armed(fault, releases[-1], 0.0, motion.part) if releases else f"step {k} releases nothing"
    source = int(fault.value) or k - 1
    if source not in placed:
        return f"no part placed by step {source} to push in step {k}"
    timed = [i for i, s in enumerate(motion.segments) if s.duration_s > 0]
    if not timed:
        return f"step {k} has no timed segment to push in"
    return _Armed(fault, timed[int(rng.integers(len(timed)))], float(rng.uniform(0.1, 0.9)), placed[source])


def _grasp_of(sim, part: str):
    return next(((key, g) for key, g in sim.grasps.items() if g.part == part), (None, None))


def _slip(sim, part: str, _value: float, _rng) -> tuple[bool, str]:
    from pr2_assembly.simulation.sim_grasp import Capacity

    _key, grasp = _grasp_of(sim, part)
    if grasp is None:
        return False, f"{part} was not in hand"
    squeeze = grasp.capacity.force / (2.0 * sim.settings.pad_mu)
    grasp.capacity = Capacity.of(squeeze, SLIP_MU, grasp.patch)
    return True, f"t={sim.time_s:.3f} s: {part}: pad friction {sim.settings.pad_mu} -> {SLIP_MU}"


def _let_go(sim, part: str):
    """Release ``part``'s grasp in the simulator and return it (None: not in hand)."""
    key, grasp = _grasp_of(sim, part)
    if grasp is not None:
        grasp.release()
        del sim.grasps[key]
    return grasp


def _drop(sim, part: str, _value: float, _rng) -> tuple[bool, str]:
    grasp = _let_go(sim, part)
    if grasp is None:
        return False, f"{part} was not in hand"
    body = sim.parts[part]
    body.wake()
    body.reference = body.pose()
    arm = sim.robot.arms[grasp.side]
    arm.set_gap(arm.gap + OPEN_GAP_STEP_M)
    return True, f"t={sim.time_s:.3f} s: the {grasp.side} gripper opened on {part}"


def _push(sim, part: str, _value: float, rng) -> tuple[bool, str]:
    body = sim.parts[part].body
    angle = float(rng.uniform(0.0, 2.0 * np.pi))
    direction = np.array([np.cos(angle), np.sin(angle), 0.0])
    sim.parts[part].wake()
    body.setLinearVel(tuple(np.asarray(body.getLinearVel()) + PUSH_SPEED_M_S * direction))
    impulse = body.getMass().mass * PUSH_SPEED_M_S
    heading = np.round(direction[:2], 2).tolist()
    return True, f"t={sim.time_s:.3f} s: {part} pushed, {impulse:.3f} N s towards {heading}"


def _offset(sim, part: str, value: float, rng) -> tuple[bool, str]:
    grasp = _let_go(sim, part)
    if grasp is None:
        return False, f"{part} was not in hand"
    angle = float(rng.uniform(0.0, 2.0 * np.pi))
    shift = np.array([np.cos(angle), np.sin(angle), 0.0]) * value / 1000.0
    moved = sim.parts[part]
    start = np.asarray(moved.body.getPosition())
    position = free_release(sim, part, start, shift, grasp.side)
    moved.released_off = grasp.side  # that hand's fingers do not touch it until they close again
    moved.body.setPosition(tuple(position))
    moved.body.setLinearVel((0.0, 0.0, 0.0))
    moved.body.setAngularVel((0.0, 0.0, 0.0))
    moved.wake()
    moved.reference = moved.pose()
    heading = np.round((position - start)[:2] * 1000.0, 1).tolist()
    return True, f"t={sim.time_s:.3f} s: {part} released {heading} mm off (asked {value:g} mm)"


def free_release(sim, part: str, start: np.ndarray, shift: np.ndarray, side: str = "") -> np.ndarray:
    """Where an offset release puts the part's body: ``start + shift`` (lifted
    ``RELEASE_LIFT_M``), or the longest fraction of ``shift``, at the least lift of
    :data:`OFFSET_LIFTS_M`, in its direction or turned by :data:`OFFSET_TURNS`, at which no geom pair
    overlaps more than at ``start`` plus ``OFFSET_OVERLAP_M``. A teleport into a neighbour, a
    socket's wall or a finger pad let ODE push the part out at tens of m/s (the table's leg
    once ended 42 m away); a hand that lets go off target does not pass through what is there."""
    body = sim.parts[part].body
    baseline = _overlaps(sim, part)
    turns = [(np.cos(t), np.sin(t)) for t in OFFSET_TURNS]
    turned = [np.array([c * shift[0] - s * shift[1], s * shift[0] + c * shift[1], 0.0]) for c, s in turns]
    for fraction in OFFSET_FRACTIONS:
        for lift in OFFSET_LIFTS_M:
            for direction in turned:
                position = start + fraction * direction + np.array([0.0, 0.0, lift])
                body.setPosition(tuple(position))
                depths = _overlaps(sim, part, side)
                if all(d <= baseline.get(g, 0.0) + OFFSET_OVERLAP_M for g, d in depths.items()):
                    return position
    return start + np.array([0.0, 0.0, RELEASE_LIFT_M])


def _overlaps(sim, part: str, side: str = "") -> dict:
    """Deepest overlap (m) of the part's geoms with each other geom in the space (but those of
    the arm ``side``), by geom id (the part's boxes computed once for all of them)."""
    own = sim.parts[part].geoms
    own_ids, boxes = {id(g) for g in own}, sim_release.Boxes(own)
    depths = {}
    for index in range(sim.space.getNumGeoms()):
        other = sim.space.getGeom(index)
        if id(other) in own_ids or (side and getattr(other, "side", None) == side):
            continue
        depths[id(other)] = sim_release.depth([other], own, boxes)
    return depths


_APPLY = {"slip": _slip, "drop": _drop, "push": _push, "offset": _offset}
