"""Parts and obstacles in the ODE world: geoms from the meshes, masses, sleeping.

Every mesh collides as the solid pieces the planners read too
(:func:`pr2_assembly.model.solids.solid_shapes`: exact boxes, and a box or cylinder fitted to each
convex piece of a CoACD decomposition of a concave, open or hollow mesh), mapped to ODE geoms by
:mod:`sim_shapes`. A hollow frame stays hollow, an L-shaped panel stays an L, a round top is a
disc. A part is one body whose frame is at its centre of mass, with the part's axes. The centre
is the solid's own (:func:`pr2_assembly.model.solids.solid_centre_of_mass`, the one the planners
weigh), not the pieces': CoACD's overlapping hulls put the chair's back 6 mm off. Its mass
(``part.mass``) is spread over the pieces by volume for the inertia, taken about that centre, and
:meth:`SimPart.pose` reports the mesh frame. Obstacles are static geoms.
Units: m, kg; poses are 4x4 world arrays.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import ode

from pr2_assembly.model.solids import solid_centre_of_mass, solid_shapes
from pr2_assembly.simulation import sim_robot as sr
from pr2_assembly.simulation import sim_shapes


@dataclass(eq=False)
class SimPart:
    """One part in the world; ``com`` (3,) is the centre of mass in the part (mesh) frame."""

    name: str
    body: ode.Body
    geoms: list
    com: np.ndarray
    goal: np.ndarray
    reference: np.ndarray  # pose when last let go (or initial): the 'fell' reference
    slipped: bool = False
    idle_steps: int = 0
    ignore_side: set = field(default_factory=set)  # arms it does not touch (held / slipped)
    released_off: str = ""  # the arm an offset fault let it go from: ignored until it closes again
    release_overlaps: dict = field(default_factory=dict)  # (side, link) -> sim_release.Overlap
    asleep: bool = False

    def pose(self) -> np.ndarray:
        """Pose (4x4) of the part's mesh frame."""
        pose = sr.body_pose(self.body)
        pose[:3, 3] -= pose[:3, :3] @ self.com
        return pose

    def sleep(self) -> None:
        """Freeze the body; its geoms then meet only arms and awake parts."""
        self.body.disable()
        self._categorise(sr.CAT_SLEEPING)
        self.asleep, self.idle_steps = True, 0

    def wake(self) -> None:
        """Undo :meth:`sleep`."""
        self.body.enable()
        if self.asleep:
            self._categorise(sr.CAT_PART)
            self.asleep = False

    def _categorise(self, category: int) -> None:
        for geom in self.geoms:
            geom.setCategoryBits(category)
            geom.setCollideBits(sr.COLLIDE_BITS[category])


def part_mass(part) -> tuple[list, np.ndarray, np.ndarray]:
    """Solid pieces, centre of mass (3,) and inertia (3, 3) about it, part frame.

    The centre is the solid's (:func:`solid_centre_of_mass`); the inertia is the pieces' (mass by
    volume), moved to that centre by the parallel-axis rule.
    """
    shapes = solid_shapes(part.mesh)
    volumes = np.array([shape.volume for shape in shapes])
    masses = part.mass * volumes / volumes.sum()
    items = [(m, shape.pose[:3, 3], sim_shapes.inertia(shape, m)) for m, shape in zip(masses, shapes)]
    total, pieces_com, inertia = sr.rigid_mass(items)
    com = solid_centre_of_mass(part.mesh)
    d = pieces_com - com
    return shapes, com, inertia + total * (d @ d * np.eye(3) - np.outer(d, d))


def obstacle_geoms(space, obstacle) -> list:
    """Static geoms of an obstacle (category ``CAT_STATIC``)."""
    geoms = []
    for shape in solid_shapes(obstacle.mesh):
        geom = sim_shapes.geom(shape, space)
        pose = obstacle.pose @ shape.pose
        geom.setPosition(pose[:3, 3].tolist())
        geom.setRotation(pose[:3, :3].reshape(9).tolist())
        geom.setCategoryBits(sr.CAT_STATIC)
        geom.setCollideBits(sr.COLLIDE_BITS[sr.CAT_STATIC])
        geom.owner = obstacle.name
        geoms.append(geom)
    return geoms


def make_part(world, space, part) -> SimPart:
    """A dynamic body with the part's geoms, at its initial pose."""
    shapes, com, inertia = part_mass(part)
    body = ode.Body(world)
    body.setMass(sr.ode_mass(part.mass, inertia))
    frame = part.initial.copy()
    frame[:3, 3] += frame[:3, :3] @ com
    sr.set_body_pose(body, frame)
    geoms = []
    for shape in shapes:
        geom = sim_shapes.geom(shape, space)
        geom.setBody(body)
        offset = shape.pose.copy()
        offset[:3, 3] -= com
        sr.place_geom_offset(geom, offset)
        geom.setCategoryBits(sr.CAT_PART)
        geom.setCollideBits(sr.COLLIDE_BITS[sr.CAT_PART])
        geom.owner = part.name
        geoms.append(geom)
    return SimPart(part.name, body, geoms, com, part.goal, part.initial.copy())
