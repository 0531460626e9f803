"""Does a part stay where it is laid? The simulator's answer, for one part alone on a scene.

make_task lays parts in the stable poses of their convex hulls on the exact triangles; the
simulator collides a part as its solid model (fitted boxes and cylinders,
:func:`pr2_assembly.model.solids.solid_shapes`), and a rest that stands on a ridge of the
triangles can stand on less there (the FurnitureBench drawer's top container upside down, on
its front panel's edge and its knob: in ODE it rolled off the table before the first step).
:func:`rest_drift` builds the task's world with that part alone at the pose, lets it settle
and measures how far it went. Poses are 4x4 world arrays; units m, rad.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from pr2_assembly.model import Part, Task
from pr2_assembly.model.connections import Contacts
from pr2_assembly.model.geometry import pose_error
from pr2_assembly.simulation.simulation import Simulation

SETTLE_S = 1.5  # simulated seconds a part laid down is given to come to rest


def rest_drift(scene: Task, part: Part, pose: np.ndarray) -> tuple[float, float]:
    """(m, rad) the part laid at ``pose`` moves in the simulator of ``scene`` (its robot at
    HOME, its obstacles, no other part) before it comes to rest (at most :data:`SETTLE_S`)."""
    pose = np.asarray(pose, dtype=float)
    alone = replace(part, initial=pose, goal=pose, push=None)
    task = replace(scene, parts=(alone,), contacts=Contacts(scene.contacts.tolerance_m))
    sim = Simulation(task)
    sim.run_until_settled(SETTLE_S)
    return pose_error(sim.part_poses()[part.name], alone.initial)
