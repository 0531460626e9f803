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

from pr2_assembly.model.fastening import seated_pair

LOG = logging.getLogger(__name__)


def fasten_if_seated(sim, name: str) -> tuple[str, ...]:
    """Fix part ``name`` to its partners (once) where both are seated at their goals, or it
    is seated against the partner (:func:`.fastening.seated_pair`: a push that moved a done
    sub-assembly 5.1-5.7 mm, kit_chair ``push@3``, left no partner seated at its own goal, so a
    backrest re-seated against the frames was never fastened and slid out of its fit); returns
    the names it is fastened to."""
    partners = sorted(sim.fasten_partners.get(name, ()))
    if not partners:
        return sim.fastened.get(name, ())
    done, part = set(sim.fastened.get(name, ())), sim.parts[name]
    for other in partners:
        mate = sim.parts[other]
        if other in done or not seated_pair(part.pose(), part.goal, mate.pose(), mate.goal):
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
