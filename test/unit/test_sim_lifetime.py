"""ODE containers outlive their bodies when the cyclic collector frees a simulation."""

from __future__ import annotations

import gc

import ode
from conftest import WORLDS

from pr2_assembly.model import load_task
from pr2_assembly.simulation import Simulation, sim_lifetime


def test_a_world_is_kept_while_a_body_lives_and_let_go_after():
    world, space, contacts = ode.World(), ode.SimpleSpace(), ode.JointGroup()
    sim_lifetime.keep(world, space, contacts)
    body, key = ode.Body(world), id(world)
    del world, space, contacts
    sim_lifetime.release()
    assert any(id(kept[0]) == key for kept in sim_lifetime._KEPT)  # the body still needs it
    del body
    sim_lifetime.release()
    assert not any(id(kept[0]) == key for kept in sim_lifetime._KEPT)


def test_a_collected_simulation_lets_its_world_go_after_its_bodies():
    gc.collect()
    before = len(sim_lifetime._KEPT)
    sim = Simulation(load_task(WORLDS / "three_blocks"))
    for _ in range(10):
        sim.physics_step()
    assert len(sim_lifetime._KEPT) == before + 1
    del sim
    assert gc.collect() > 0  # the simulation lies in cycles: the collector frees it
    assert len(sim_lifetime._KEPT) == before  # its world went after its bodies, no segfault
