"""Contacts in the ODE world: which geom pairs touch, and how, per pair of parts.

The task's contact rules hold in the simulator as in the planners:

- parts that touch at their goals (mating parts: a shelf on its pins, a dowel in its hole, a
  panel in its groove) may overlap by ``contact_tolerance_m`` where one of the two ODE pieces is
  fitted to a CoACD convex piece (those stick out of the CAD surface by a fraction of a
  millimetre, so a zero-clearance fit would jam): such a contact pushes only past that depth,
  and the insertion slides. Exact box pieces collide exactly (a stack does not sink), and a part
  resting on a fitted piece of its partner may sink into it by up to the tolerance;
- a pair listed under ``overlaps`` (a connector drawn solid through its partner) makes no
  contacts once seated, i.e. within its overlap depth (plus the seat tolerance) of its relative
  goal pose, so the final insertion and the seated parts are not pushed apart;
- a screw with a thread axis makes no contacts between its two parts inside the thread while
  the two are coaxial (:meth:`~pr2_assembly.model.connections.ThreadPair.cylinder`): none for a piece
  centred in the thread's cylinder (its radius and length, plus a margin,
  :func:`~pr2_assembly.model.connections.in_thread`, the rule the task planner's sweeps use: the
  convex pieces of a thread and of its hole overlap by up to a centimetre at the goal), none
  whose point lies in that cylinder. The threads would catch a part inserted straight, as the
  planners insert it, and the PR2 does not turn it; contacts elsewhere (a shoulder on the top
  face) still hold;
- a fastened pair (:mod:`sim_fasten`) makes no contacts at all.

Units: m, rad; poses are 4x4 world arrays.
"""

from __future__ import annotations

import sys

import numpy as np
import ode

from pr2_assembly.model.connections import in_thread
from pr2_assembly.model.fastening import SEAT_ORIENTATION_RAD, SEAT_POSITION_M, thread_pairs, touching_at_goal
from pr2_assembly.model.geometry import invert, pose_error
from pr2_assembly.simulation import sim_release
from pr2_assembly.simulation.held_surfaces import HeldSurfaces

PUSH_COS = 0.5  # a contact within 60 deg of a push's direction opposes it
COLLIDE_CALLBACK = "ode.collide_callback"
"""How PyODE names its collide callback to ``sys.unraisablehook``."""


class ContactRules:
    """Per pair of part names (frozensets): the contact margin (m) and the listed overlaps."""

    def __init__(self, task):
        goals = {p.name: p.goal for p in task.parts}
        tolerance = task.contact_tolerance_m
        self.margins = {frozenset(pair): tolerance for pair in touching_at_goal(task)}
        self.overlaps = {}  # pair -> (a, b, relative goal pose of b in a (4, 4), depth m)
        for a, b, depth in task.contacts.overlaps:
            self.overlaps[frozenset((a, b))] = (a, b, invert(goals[a]) @ goals[b], float(depth))
        screws = [p for partners in thread_pairs(task).values() for p in partners.values()]
        self.threads = {frozenset((p.first, p.second)): p for p in screws}  # pair -> ThreadPair
        self.surfaces = HeldSurfaces(task, [*self.margins, *self.overlaps])  # see held_play

    def seated_overlap(self, sim, pair: frozenset) -> bool:
        """True for a listed overlap whose parts are within its depth of their relative goal."""
        a, b, relative, depth = self.overlaps[pair]
        now = invert(sim.parts[a].pose()) @ sim.parts[b].pose()
        dpos, drot = pose_error(now, relative)
        return dpos <= depth + SEAT_POSITION_M and drot <= SEAT_ORIENTATION_RAD

    def coaxial_thread(self, sim, pair: frozenset):
        """(point (3,), axis (3,), thread) in the world of a threaded pair whose two parts are
        coaxial now, else None (:meth:`.connections.ThreadPair.cylinder`)."""
        screw = self.threads[pair]
        found = screw.cylinder(sim.parts[screw.first].pose(), sim.parts[screw.second].pose())
        return None if found is None else (*found, screw.thread)

    def in_thread(self, sim, pair: frozenset, g1, g2, contacts: list) -> list:
        """``contacts`` of a threaded pair, while coaxial, without those of a piece centred in the
        thread (the convex pieces of a thread and of its hole: they overlap by millimetres at the
        goal) and without those inside the thread's cylinder."""
        found = self.coaxial_thread(sim, pair)
        if found is None:
            return contacts
        point, axis, thread = found
        if in_thread([g.getPosition() for g in (g1, g2)], point, axis, thread).any():
            return []
        if not contacts:
            return contacts
        inside = in_thread([c.getContactGeomParams()[0] for c in contacts], point, axis, thread)
        return [c for c, drop in zip(contacts, inside) if not drop]


def near(sim, g1, g2) -> None:
    """ODE's near callback for ``sim`` (a :class:`simulation.Simulation`): contact joints for a
    colliding geom pair, under the task's :class:`ContactRules`.

    A part let go short of its goal and pushed home (``sim.pushed``) meets the parts it mates
    with (touching at the goal, or a listed overlap) with the pair's allowed depth as give (the
    contact model's: fitted pieces that overlap no deeper than the tolerance, or the listed
    overlap plus it, are in contact, not in collision): a drawer's pieces overlap its box's by
    2.6 mm 2 cm out of it, which wedged it between the walls until ODE's solver failed. The
    contacts deeper than that still hold it up and stop it."""
    b1, b2 = g1.getBody(), g2.getBody()
    awake1, awake2 = b1 is not None and b1.isEnabled(), b2 is not None and b2.isEnabled()
    if not (awake1 or awake2):
        return
    pair = frozenset((getattr(g1, "owner", None), getattr(g2, "owner", None)))
    if pair in sim.fixed_pairs:
        return  # fastened together (sim_fasten; not ode.areConnected: contact joints count there)
    rules = sim.contact_rules
    if pair in rules.overlaps and rules.seated_overlap(sim, pair):
        return
    side1, side2 = getattr(g1, "side", None), getattr(g2, "side", None)
    if side1 or side2:  # robot link against a part: skip the arms a part ignores
        part = sim.parts.get(getattr(g2 if side1 else g1, "owner", None))
        if part is not None and (side1 or side2) in part.ignore_side:
            return
        if part is not None and part.body.isEnabled() and not part.body.isKinematic():
            sim.arm_sleep.touched(side1 or side2)  # an awake part wakes a sleeping arm
    s = sim.settings
    fitted = getattr(g1, "fitted", False) or getattr(g2, "fitted", False)
    margin = rules.margins.get(pair, 0.0) if fitted else 0.0
    if (side1 or side2) and part is not None:  # inside the part since the hand let go: no kick
        margin = max(margin, sim_release.margin(part, *((g1, g2) if side1 else (g2, g1))))
    found = ode.collide(g1, g2)
    pushing = fitted and pair & set(sim.pushed) and pair in rules.surfaces.mates
    if pushing:
        margin = max(margin, pushed_give(sim, pair, (g1, g2), found))
    if found and (side1 or side2):
        found = link_play(sim, g1 if side1 else g2, g2 if side1 else g1, found)
    if pair in rules.threads:
        found = rules.in_thread(sim, pair, g1, g2, found)
    contacts = _within_margin(held_play(sim, g1, g2, found)[: s.max_contacts], margin)
    if pushing and contacts:
        contacts = against_push(sim, pair, contacts)
    if contacts and not (awake1 and awake2) and b1 is not None and b2 is not None:
        b1, b2 = _touch_sleeper(sim, g1, b1, awake1, g2, b2)
    for contact in contacts:
        contact.setMode(sim.contact_mode)
        contact.setMu(s.mu)
        contact.setSoftERP(s.contact_erp)
        contact.setSoftCFM(s.contact_cfm)
        ode.ContactJoint(sim.world, sim.contacts, contact).attach(b1, b2)


def pushed_give(sim, pair: frozenset, geoms, found: list) -> float:
    """The give (m) between two pieces of a part pushed home and a part it mates with: how deep
    the two pieces overlapped when the push began (their deepest contact the first time they
    are asked about during the push), plus the pair's allowed depth. The task planner's
    removal sweeps judge a motion the same way: blocked only where a piece's depth grows past
    its start by more than allowed."""
    key = frozenset(map(id, geoms))
    if key not in sim.push_start_depth:
        sim.push_start_depth[key] = max([0.0, *(c.getContactGeomParams()[2] for c in found)])
    return sim.push_start_depth[key] + sim.task.contacts.allowed_depth(*pair)


def against_push(sim, pair: frozenset, contacts: list) -> list:
    """The contacts of a part pushed home against a mate, those that oppose the push (normal
    within 60 deg of its direction) counted only as deep as the exact triangles press in
    beyond the pair's allowed depth (:mod:`held_surfaces`, as for a held part): the way in is
    free by the contact model, so a fitted piece in the way (a box's piece filling its cavity)
    does not stop the part nor drag its mate along. Contacts across the push (it rests on,
    or slides along) keep holding it."""
    mine = next(name for name in sorted(pair) if name in sim.pushed)
    other = next(iter(pair - {mine}), mine)
    direction = sim.task.part(mine).push.direction
    blocking = [c for c in contacts if abs(float(np.dot(c.getContactGeomParams()[1], direction))) >= PUSH_COS]
    if not blocking:
        return contacts
    excess = sim.contact_rules.surfaces.excess(mine, sim.parts[mine].pose(), other, sim.parts[other].pose())
    return [c for c in contacts if c not in blocking] + _capped(blocking, excess)


def _within_margin(contacts: list, margin: float) -> list:
    """The contacts deeper than ``margin`` (m), their depth reduced by it."""
    if margin <= 0.0:
        return contacts
    kept = []
    for contact in contacts:
        position, normal, depth, geom1, geom2 = contact.getContactGeomParams()
        if depth > margin:
            contact.setContactGeomParams(position, normal, depth - margin, geom1, geom2)
            kept.append(contact)
    return kept


def _touch_sleeper(sim, g1, b1, awake1: bool, g2, b2):
    """An awake body touches a sleeping part: an arm or a moving part wakes it (after the
    collide pass: the space is locked now); a slow part just leans on it as on a static body
    (else two resting parts would keep waking each other)."""
    mover, mover_geom, sleeper_geom = (b1, g1, g2) if awake1 else (b2, g2, g1)
    lin_tol, ang_tol = sim.settings.sleep_speed
    if getattr(mover_geom, "side", None) or (
        np.linalg.norm(mover.getLinearVel()) > lin_tol or np.linalg.norm(mover.getAngularVel()) > ang_tol
    ):
        sim.to_wake.append(sleeper_geom.owner)
        return b1, b2
    return (b1, None) if awake1 else (None, b2)


def held_play(sim, g1, g2, contacts: list) -> list:
    """``contacts`` without those of a held part against another part no deeper than the task's
    allowed depth for the pair (``contact_tolerance_m``, or its listed overlap), as the planners
    drop them: a shelf cut to the exact gap between two panels (touching in the CAD model) slides
    in with that much give, as a real one does; rigid, its millimetre of tracking error wedged it
    and levered it out of the gripper. Where a fitted piece meets a mating part, the deeper
    contacts too count only if the exact triangles press in, and only as deep as they do
    (:mod:`held_surfaces`): a leg's thread pieces overlap the top's by millimetres where the
    threads meet. Once released it collides fully."""
    owners = (getattr(g1, "owner", None), getattr(g2, "owner", None))
    if not (contacts and sim.grasps and all(o in sim.parts for o in owners)):
        return contacts
    held = {grasp.part for grasp in sim.grasps.values()}.intersection(owners)
    if not held:
        return contacts
    play = sim.task.contacts.allowed_depth(*owners)
    deep = [c for c in contacts if c.getContactGeomParams()[2] > play]
    if deep and (getattr(g1, "fitted", False) or getattr(g2, "fitted", False)):
        mine = owners[0] if owners[0] in held else owners[1]
        other = owners[1] if mine == owners[0] else owners[0]
        surfaces = sim.contact_rules.surfaces
        excess = surfaces.excess(mine, sim.parts[mine].pose(), other, sim.parts[other].pose())
        return _capped(deep, excess)
    return deep


def link_play(sim, link_geom, part_geom, contacts: list) -> list:
    """``contacts`` of a robot link's geom with a part's geom, or none when the part's geom is a
    fitted piece and the link does not touch the part's exact triangles (:mod:`held_surfaces`):
    the arm planner clears the exact surfaces, and a fitted piece's corner outside a curved shell
    is not there. A link that does touch them keeps every contact of the piece, and so does the
    hand of a two-handed squeeze on the part it presses: its fingertips stand at the exact face,
    where the test flickered on and off and the part slid out of the squeeze."""
    part = sim.parts.get(getattr(part_geom, "owner", None))
    primitive = getattr(link_geom, "primitive", None)
    if part is None or primitive is None or not getattr(part_geom, "fitted", False):
        return contacts
    if getattr(sim, "pads", {}).get(getattr(link_geom, "side", None), ("",))[0] == part.name:
        return contacts  # a squeeze's hand (sim_squeeze): at the exact face the test flickers
    surfaces = sim.contact_rules.surfaces
    return contacts if surfaces.link_meets(part.name, part.pose(), primitive, geom_pose(link_geom)) else []


def geom_pose(geom) -> np.ndarray:
    """World pose (4, 4) of a placeable ODE geom."""
    pose = np.eye(4)
    pose[:3, :3] = np.reshape(geom.getRotation(), (3, 3))
    pose[:3, 3] = geom.getPosition()
    return pose


def _capped(contacts: list, depth: float) -> list:
    """``contacts`` with their depths cut to ``depth`` (m); none when it is 0."""
    if depth <= 0.0:
        return []
    for contact in contacts:
        position, normal, own, geom1, geom2 = contact.getContactGeomParams()
        if own > depth:
            contact.setContactGeomParams(position, normal, depth, geom1, geom2)
    return contacts


def collide(space: ode.Space, callback) -> None:
    """ODE's collide pass over ``space``, raising what ``callback`` raised.

    PyODE drops what its callback raises: it prints it through ``sys.excepthook`` and hands it to
    ``sys.unraisablehook``. A Ctrl-C raised at the callback's very first instruction, before any
    ``try`` in it could catch it, was lost that way (a run interrupted then finished with exit 0).
    For the pass both hooks keep the callback's exception instead; it is raised after. What else
    is unraisable meanwhile (a finalizer run by the GC) goes to the usual hook: kept, it would
    bring back the object being finalized.
    """
    dropped: list[BaseException] = []
    hooks = sys.excepthook, sys.unraisablehook
    sys.excepthook = lambda _type, value, _tb: dropped.append(value)
    sys.unraisablehook = lambda unraisable: _keep_callback_error(unraisable, dropped, hooks[1])
    try:
        space.collide(None, callback)
    finally:
        sys.excepthook, sys.unraisablehook = hooks
    if dropped:
        _forget_printed(dropped)
        error = dropped[0]
        dropped.clear()
        try:
            raise error
        finally:  # break error -> traceback -> this frame -> error: with that cycle (or with
            del error  # sys.last_value) holding the space, the simulation tests crashed in the GC


def _forget_printed(errors: list[BaseException]) -> None:
    """Drop ``sys.last_*``, which PyODE's printing of one of ``errors`` set: held there, its
    traceback kept the space to the end, and PyODE crashed when pytest's last GC pass freed it."""
    if any(getattr(sys, "last_value", None) is error for error in errors):
        for name in ("last_type", "last_value", "last_traceback", "last_exc"):
            if hasattr(sys, name):
                delattr(sys, name)


def _keep_callback_error(unraisable, kept: list, usual_hook) -> None:
    """``sys.unraisablehook`` during collide: keep what the collide callback raised, pass on the rest."""
    if unraisable.object == COLLIDE_CALLBACK:
        kept.append(unraisable.exc_value)
    else:
        usual_hook(unraisable)
