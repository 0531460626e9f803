"""Parts and obstacles in the ODE world: box geoms from the meshes, masses, sleeping.

Every mesh is cut into the planners' solid pieces (:func:`pr2_assembly.model.solids.solid_pieces`:
exact boxes, and the convex pieces of a CoACD decomposition for concave, open or hollow meshes);
Debian's PyODE is built without trimesh or convex geoms, so each convex piece collides as its
box, or a slanted one as a few slabs (:func:`pr2_assembly.model.solids.fitted_boxes`). A hollow
frame stays hollow, an L-shaped panel stays an L. A part is one body whose frame is at its centre of mass,
with the part's axes; its mass (``part.mass``) is spread over the boxes by volume, and
:meth:`SimPart.pose` reports the mesh frame. Obstacles are static geoms.
Units: m, kg; poses are 4x4 world arrays.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import ode

from pr2_assembly.model.solids import solid_boxes
from pr2_assembly.simulation import sim_robot as sr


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


def boxes_of(mesh) -> list[tuple[np.ndarray, np.ndarray]]:
    """Box pieces ``(extents (3,), pose (4, 4) in the mesh frame)`` (:func:`solid_boxes`)."""
    return [(np.asarray(box.extents, float), np.asarray(box.pose, float)) for box in solid_boxes(mesh)]


def part_mass(part) -> tuple[list, np.ndarray, np.ndarray]:
    """Box pieces, centre of mass (3,) and inertia (3, 3) about it, part frame (mass by volume)."""
    boxes = boxes_of(part.mesh)
    volumes = np.array([np.prod(e) for e, _p in boxes])
    masses = part.mass * volumes / volumes.sum()
    items = [
        (m, p[:3, 3], p[:3, :3] @ sr.box_inertia(m, e) @ p[:3, :3].T) for m, (e, p) in zip(masses, boxes)
    ]
    _total, com, inertia = sr.rigid_mass(items)
    return boxes, com, inertia


def obstacle_geoms(space, obstacle) -> list:
    """Static box geoms of an obstacle (category ``CAT_STATIC``)."""
    geoms = []
    for piece_extents, piece_pose in boxes_of(obstacle.mesh):
        geom = ode.GeomBox(space, tuple(piece_extents.tolist()))
        pose = obstacle.pose @ piece_pose
        geom.setPosition(pose[:3, 3].tolist())
        geom.setRotation(pose[:3, :3].reshape(9).tolist())
        geom.setCategoryBits(sr.CAT_STATIC)
        geom.setCollideBits(sr.COLLIDE_BITS[sr.CAT_STATIC])
        geom.owner = obstacle.name
        geoms.append(geom)
    return geoms


def make_part(world, space, part) -> SimPart:
    """A dynamic body with the part's box geoms, at its initial pose."""
    boxes, com, inertia = part_mass(part)
    body = ode.Body(world)
    body.setMass(sr.ode_mass(part.mass, inertia))
    frame = part.initial.copy()
    frame[:3, 3] += frame[:3, :3] @ com
    sr.set_body_pose(body, frame)
    geoms = []
    for extents, pose in boxes:
        geom = ode.GeomBox(space, tuple(extents.tolist()))
        geom.setBody(body)
        offset = pose.copy()
        offset[:3, 3] -= com
        sr.place_geom_offset(geom, offset)
        geom.setCategoryBits(sr.CAT_PART)
        geom.setCollideBits(sr.COLLIDE_BITS[sr.CAT_PART])
        geom.owner = part.name
        geoms.append(geom)
    return SimPart(part.name, body, geoms, com, part.goal, part.initial.copy())


def geom_contacts(sim, g1, g2) -> list:
    """ODE contacts of two geoms (at most ``max_contacts``), the play of a joint in hand left out.

    Between a held part and another part, contacts no deeper than the task's allowed depth for
    the pair (``contact_tolerance_m``, or its listed overlap) are dropped, as the planners drop
    them: a shelf cut to the exact gap between two panels (touching in the CAD model) slides in
    with that much give, as a real one does between wooden panels; rigid, its millimetre of
    tracking error wedged it and levered it out of the gripper. Once released it collides fully.
    """
    contacts = ode.collide(g1, g2)
    owners = (getattr(g1, "owner", None), getattr(g2, "owner", None))
    if contacts and all(o in sim.parts for o in owners) and sim.grasps:
        held = {grasp.part for grasp in sim.grasps.values()}
        if held.intersection(owners):
            play = sim.task.contacts.allowed_depth(*owners)
            contacts = [c for c in contacts if c.getContactGeomParams()[2] > play]
    return contacts[: sim.settings.max_contacts]
