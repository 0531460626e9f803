"""The PR2's link shapes for FCL: the URDF collision primitives (padded) and the collision meshes.

The paddings and link groups that :mod:`.arm_collision` checks with, and the gripper's shapes in
the tool frame that grasp proposals screen their approach with. Why each link is both a mesh and
a primitive, and why the primitives are padded: :mod:`.arm_collision`.
Poses are 4x4 arrays; units m.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import fcl
import numpy as np
import trimesh

from pr2_assembly.robot import link_meshes, robot_model
from pr2_assembly.robot.kinematics import ArmKinematics

ARM_PADDING_M = 0.01
"""Growth of the arm-link primitives (shoulder to wrist) against the world."""
GRIPPER_PADDING_M = 0.005
"""Growth of the palm and finger primitives against the world. Tracking error at the tool is
about 1 mm (sim_robot gains); the approach opens the fingers 1 cm wider than the part on each
side (:data:`gripper.APPROACH_CLEARANCE_M`), so the margin must stay below that."""
BODY_PADDING_M = 0.01
"""Growth of the torso and base primitives against a carried part."""
FINGER_SUFFIXES = (
    "gripper_l_finger_link",
    "gripper_r_finger_link",
    "gripper_l_finger_tip_link",
    "gripper_r_finger_tip_link",
)
GRIPPER_SUFFIXES = ("gripper_palm_link", *FINGER_SUFFIXES)
MOUNT_SUFFIXES = ("shoulder_pan_link", "shoulder_lift_link")
"""Links that overlap the torso box they are mounted on: their contacts with the body are expected."""
BODY_LINKS = ("torso_lift_link", "base_link")
MAX_CONTACTS = 1000


@dataclass(frozen=True, eq=False)
class LinkShape:
    """One collision primitive: ``link`` name, FCL ``geometry``, ``offset`` (4x4) in the link frame."""

    link: str
    geometry: object
    offset: np.ndarray


def fcl_geometry(primitive: robot_model.CollisionPrimitive):
    """The FCL box, cylinder or sphere of a URDF collision primitive."""
    if primitive.kind == "box":
        return fcl.Box(*primitive.size)
    if primitive.kind == "cylinder":
        return fcl.Cylinder(*primitive.size)
    return fcl.Sphere(primitive.size[0])


def padding_of(link: str) -> float:
    """World padding (m) of a link's primitives: gripper links get the smaller margin."""
    return GRIPPER_PADDING_M if link.endswith(GRIPPER_SUFFIXES) else ARM_PADDING_M


def link_shapes(link: str, padding: float = 0.0) -> list[LinkShape]:
    """Fresh FCL shapes of one link's URDF collision primitives, grown by ``padding`` (m)."""
    primitives = robot_model.collision_primitives(link)
    return [LinkShape(link, fcl_geometry(p.padded(padding)), p.origin) for p in primitives]


@lru_cache(maxsize=2)
def arm_links(side: str) -> tuple[str, ...]:
    """Links of one arm (shoulder pan to finger tips) that have collision primitives."""
    names = ArmKinematics(side).link_poses(np.zeros(7)).keys()
    return tuple(n for n in names if robot_model.collision_primitives(n))


@lru_cache(maxsize=64)
def mesh_outside(link: str, padding: float) -> bool:
    """True if the link's PR2 collision mesh reaches outside its primitives grown by ``padding``.

    Judged on the mesh's vertices and 4,000 seeded surface samples (a triangle whose corners lie
    in one convex primitive lies in it). A mesh inside its primitives adds nothing to a check
    against them, so :func:`mesh_shape` leaves it out (the forearm and wrist links, padded).
    """
    found = link_meshes.collision_mesh(link)
    if found is None:
        return False
    mesh, offset = found
    samples, _ = trimesh.sample.sample_surface(mesh, 4000, seed=0)
    points = np.vstack([mesh.vertices, samples]) @ offset[:3, :3].T + offset[:3, 3]
    depth = np.max([p.padded(padding).depth(points) for p in robot_model.collision_primitives(link)], axis=0)
    return bool(np.any(depth < 0.0))


def mesh_shape(link: str, padding: float = 0.0) -> list[LinkShape]:
    """The FCL BVH model of an arm link's PR2 collision mesh; empty if it has none or if it
    lies inside the link's primitives grown by ``padding`` (:func:`mesh_outside`).

    Built once per link and shared (read-only: FCL objects only point at their geometry); the
    per-candidate scenes of base placement spent a third of their set-up building them."""
    return list(_mesh_shape(link, round(float(padding), 9)))


@lru_cache(maxsize=64)
def _mesh_shape(link: str, padding: float) -> tuple[LinkShape, ...]:
    found = link_meshes.collision_mesh(link)
    if found is None or not mesh_outside(link, padding):
        return ()
    mesh, offset = found
    model = fcl.BVHModel()
    model.beginModel(len(mesh.vertices), len(mesh.faces))
    model.addSubModel(np.asarray(mesh.vertices, dtype=float), np.asarray(mesh.faces))
    model.endModel()
    offset = np.array(offset, dtype=float)
    offset.flags.writeable = False
    return (LinkShape(link, model, offset),)


def arm_shapes(side: str, padded: bool = True, meshes: bool = True) -> list[LinkShape]:
    """Shapes of one arm: fresh primitives (``padded``: grown by :func:`padding_of`, the world
    set) and, with ``meshes``, the (shared) PR2 collision meshes that reach outside them."""
    pad = {n: padding_of(n) if padded else 0.0 for n in arm_links(side)}
    shapes = [s for n in arm_links(side) for s in link_shapes(n, pad[n])]
    return shapes + ([s for n in arm_links(side) for s in mesh_shape(n, pad[n])] if meshes else [])


@lru_cache(maxsize=32)
def _tool_from_links(gap: float) -> dict[str, np.ndarray]:
    kin = ArmKinematics("right")
    poses = kin.link_poses(np.zeros(7), gap)
    tool_inv = np.linalg.inv(poses[kin.tool_link])
    return {link: tool_inv @ pose for link, pose in poses.items()}


def gripper_links_in_tool(gap: float) -> dict[str, np.ndarray]:
    """Right-arm link poses (4x4) in ``r_gripper_tool_frame`` at finger opening ``gap`` (m)."""
    return _tool_from_links(round(float(gap), 4))


def gripper_shapes_in_tool(
    gap: float, padded: bool = True, meshes: bool = False
) -> list[tuple[object, np.ndarray]]:
    """The right gripper's palm, finger and wrist primitives posed in its tool frame.

    Parameters
    ----------
    gap : float
        Finger opening (m).
    padded : bool
        Grown by the world padding (what the planner checks), else the simulator's primitives.
    meshes : bool
        Also the PR2 collision meshes that reach outside them (the planners' whole model).

    Returns
    -------
    list of (fcl geometry, (4, 4) ndarray)
        Geometry and its pose in ``r_gripper_tool_frame`` (x = approach, y = closing axis).
    """
    in_tool = gripper_links_in_tool(gap)
    suffixes = (*GRIPPER_SUFFIXES, "wrist_roll_link", "wrist_flex_link")
    shapes = [s for s in arm_shapes("right", padded, meshes) if s.link.endswith(suffixes)]
    return [(s.geometry, in_tool[s.link] @ s.offset) for s in shapes]
