"""Fasteners in the simulator: a part released at its goal is fixed to its placed partners.

This stands for the screwing, doweling or gluing the PR2 does not simulate: when a gripper opens
on a part that is seated (within ``seat_position_m`` / ``seat_orientation_rad`` of its goal),
an ODE fixed joint ties it to every partner (:func:`pr2_assembly.model.fastening.fastened_partners`)
that is itself seated, and contacts between the two bodies are no longer generated (a connector
drawn solid through its partner, listed under ``overlaps``, does not push them apart).

:func:`unfasten` undoes it: the recovery's plan step that takes a fastened part off again
(``unfasten`` segment, :mod:`pr2_assembly.pipeline.unfasten`) removes its fixed joints once the
gripper holds it, standing for the hand undoing the screws, pulling the dowels or cutting the
glue before the part is lifted off.
"""

from __future__ import annotations

import logging

import ode

from pr2_assembly.model.geometry import invert, pose_error

LOG = logging.getLogger(__name__)
SEAT_POSITION_M = 0.005  # a part this close to its goal is seated (the evaluation allows 10 mm)
SEAT_ORIENTATION_RAD = 0.05


def seated(sim, name: str) -> bool:
    """True when part ``name`` of ``sim`` lies within the seat tolerances of its goal."""
    part = sim.parts[name]
    dpos, drot = pose_error(part.pose(), part.goal)
    return dpos <= SEAT_POSITION_M and drot <= SEAT_ORIENTATION_RAD


def seated_against(sim, name: str, other: str) -> bool:
    """True when part ``name`` of ``sim`` sits against ``other`` as the assembly has them: its
    pose in ``other``'s frame within the seat tolerances of the goals' (the holes line up
    wherever the pair is). A push that moved a done sub-assembly 5.1-5.7 mm (kit_chair
    ``push@3``, within the run's 10 mm but over the 5 mm seat tolerance) left no partner
    seated at its own goal, so the backrest re-seated against the frames was never fastened
    and slid down out of its fit, each time."""
    a, b = sim.parts[name], sim.parts[other]
    dpos, drot = pose_error(invert(b.pose()) @ a.pose(), invert(b.goal) @ a.goal)
    return dpos <= SEAT_POSITION_M and drot <= SEAT_ORIENTATION_RAD


def fasten_if_seated(sim, name: str) -> tuple[str, ...]:
    """Fix part ``name`` to its partners (once) where both are seated at their goals, or it
    is seated against the partner (:func:`seated_against`); returns the names it is fastened to."""
    partners = sorted(sim.fasten_partners.get(name, ()))
    if not partners:
        return sim.fastened.get(name, ())
    done, here = set(sim.fastened.get(name, ())), seated(sim, name)
    for other in partners:
        if other in done or not ((here and seated(sim, other)) or seated_against(sim, name, other)):
            continue
        sim.parts[name].wake()
        sim.parts[other].wake()
        joint = ode.FixedJoint(sim.world)
        joint.attach(sim.parts[name].body, sim.parts[other].body)
        joint.setFixed()
        sim.fixed_joints.append(joint)
        sim.fixed_pairs.add(frozenset((name, other)))
        done.add(other)
        sim.fastened[other] = tuple(sorted({*sim.fastened.get(other, ()), name}))
        LOG.info("fastened %s to %s at t=%.2f s", name, other, sim.time_s)
    sim.fastened[name] = tuple(sorted(done))
    return sim.fastened[name]


def unfasten(sim, name: str) -> tuple[str, ...]:
    """Remove every fixed joint between part ``name`` of ``sim`` and its partners (their
    contacts are generated again); returns the names it was fastened to (sorted). A part
    released at its goal later is fastened anew (:func:`fasten_if_seated`)."""
    partners = tuple(sorted(sim.fastened.get(name, ())))
    body = sim.parts[name].body
    for joint in [j for j in sim.fixed_joints if body in (j.getBody(0), j.getBody(1))]:
        joint.attach(None, None)
        sim.fixed_joints.remove(joint)
    for other in partners:
        sim.fixed_pairs.discard(frozenset((name, other)))
        rest = tuple(p for p in sim.fastened.get(other, ()) if p != name)
        sim.fastened[other] = rest
        sim.parts[other].wake()
    sim.fastened[name] = ()
    sim.parts[name].wake()
    if partners:
        LOG.info("unfastened %s from %s at t=%.2f s", name, ", ".join(partners), sim.time_s)
    return partners
