"""The PR2's own meshes against the collision primitives fitted to them: frames and sizes agree.

A mesh placed in the wrong frame (a missing rpy, a link offset) or a primitive that no longer
covers its link shows as a shifted centroid or bounding box in the link frame. Both shapes are
compared by their surfaces, sampled with a fixed seed; the bounds drop the outer 0.5 % of the
samples so that a few-millimetre stray piece of a CAD mesh does not decide.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh

from pr2_assembly.robot import link_meshes, robot_model

TOLERANCE_M = 0.035
"""Bounds (1 % and 99 % of the surface samples per axis) must agree this well (m). The widest
gap is the fingers' outer bow (3.2 cm beyond the boxes ODE grasps with, which stay as they are;
the planner collides the finger meshes too, see arm_collision)."""
CENTROID_TOLERANCE_M = 0.05
"""Surface centroids weigh a mesh's inner walls that a solid primitive does not have: looser,
and only for links of one primitive (overlapping primitives count their hidden faces too)."""
SAMPLES_PER_M2 = 50_000


def _primitive_mesh(p: robot_model.CollisionPrimitive) -> trimesh.Trimesh:
    if p.kind == "box":
        mesh = trimesh.creation.box(extents=p.size)
    elif p.kind == "cylinder":
        mesh = trimesh.creation.cylinder(radius=p.size[0], height=p.size[1], sections=48)
    else:
        mesh = trimesh.creation.icosphere(radius=p.size[0])
    return mesh.apply_transform(p.origin)


def _posed(shapes) -> trimesh.Trimesh:
    return trimesh.util.concatenate([mesh.copy().apply_transform(pose) for mesh, pose in shapes])


def _surface(mesh: trimesh.Trimesh, seed: int) -> np.ndarray:
    count = max(2000, int(mesh.area * SAMPLES_PER_M2))
    points, _ = trimesh.sample.sample_surface(mesh, count, seed=seed)
    return points


def _bounds(points: np.ndarray) -> np.ndarray:
    """(2, 3): 1 % and 99 % bounds per axis (m)."""
    return np.percentile(points, [1.0, 99.0], axis=0)


MESH_LINKS = [link.name for link in robot_model.robot_urdf().links if link_meshes.visual_meshes(link.name)]


def test_every_geometric_link_has_a_pr2_mesh():
    robot = robot_model.robot_urdf()
    geometric = {link.name for link in robot.links if robot_model.collision_primitives(link.name)}
    assert geometric - {"base_footprint"} <= set(MESH_LINKS)
    assert len(MESH_LINKS) == 2 + 2 * len(link_meshes.COLLISION_MESHES)  # base, torso, arms


@pytest.mark.parametrize("link", MESH_LINKS)
def test_visual_mesh_matches_primitives_in_the_link_frame(link):
    mesh = _posed(link_meshes.visual_meshes(link))
    primitives = trimesh.util.concatenate(
        [_primitive_mesh(p) for p in robot_model.collision_primitives(link)]
    )
    got, want = _surface(mesh, 1), _surface(primitives, 2)
    np.testing.assert_allclose(_bounds(got), _bounds(want), atol=TOLERANCE_M, err_msg=f"{link}: bounds")
    if len(robot_model.collision_primitives(link)) > 1:
        return
    np.testing.assert_allclose(
        got.mean(axis=0), want.mean(axis=0), atol=CENTROID_TOLERANCE_M, err_msg=f"{link}: centroid"
    )


@pytest.mark.parametrize("side", "rl")
def test_collision_meshes_match_the_visuals(side):
    """The planner's (``_L``) collision meshes sit where the visuals are."""
    for suffix in link_meshes.COLLISION_MESHES:
        link = f"{side}_{suffix}"
        mesh, offset = link_meshes.collision_mesh(link)
        visual = _posed(link_meshes.visual_meshes(link))
        got = _bounds(_surface(mesh.copy().apply_transform(offset), 3))
        np.testing.assert_allclose(got, _bounds(_surface(visual, 4)), atol=0.015, err_msg=link)


def test_right_finger_mesh_is_the_mirrored_left_one():
    left, _ = link_meshes.collision_mesh("r_gripper_l_finger_link")
    right, offset = link_meshes.collision_mesh("r_gripper_r_finger_link")
    mirrored = right.copy().apply_transform(offset)
    assert mirrored.bounds[:, 1] == pytest.approx(-left.bounds[::-1, 1])
    assert robot_model.collision_primitives("r_gripper_r_finger_link")[0].origin[1, 3] < 0.0


def test_missing_mesh_is_a_clear_error():
    with pytest.raises(robot_model.AssemblyError, match=r"nope\.stl: PR2 link mesh missing"):
        link_meshes.load_mesh("base_v0/nope.stl")


def _probe_outside_primitives(link: str, link_poses: dict, margin: float) -> np.ndarray:
    """A point (3,) on ``link``'s collision mesh, in the torso frame, at least ``margin`` outside the
    padded primitives of every link of its arm (the farthest such point)."""
    from pr2_assembly.robot import link_shapes as link_geometry

    mesh, offset = link_meshes.collision_mesh(link)
    samples, _ = trimesh.sample.sample_surface(mesh, 3000, seed=5)
    pose = link_poses[link] @ offset
    points = np.vstack([mesh.vertices, samples]) @ pose[:3, :3].T + pose[:3, 3]
    clearance = np.full(len(points), np.inf)
    for other, other_pose in link_poses.items():
        for p in robot_model.collision_primitives(other):
            local = (points - other_pose[:3, 3]) @ other_pose[:3, :3]
            clearance = np.minimum(clearance, -p.padded(link_geometry.padding_of(other)).depth(local))
    assert clearance.max() > margin, link
    return points[int(np.argmax(clearance))]


@pytest.mark.parametrize(
    "suffix", ["gripper_l_finger_link", "gripper_l_finger_tip_link", "gripper_palm_link", "elbow_flex_link"]
)
def test_planner_sees_what_only_the_real_arm_would_touch(suffix, monkeypatch):
    """A 4 mm cube on the PR2 mesh, clear of every padded primitive of the arm: a collision for
    the planner (the mesh is checked there), none for the primitives alone."""
    from pr2_assembly.model import load_task
    from pr2_assembly.model.shapes import box_mesh
    from pr2_assembly.robot import arm_collision as ac
    from pr2_assembly.robot import link_shapes as link_geometry
    from pr2_assembly.robot.gripper import torso_pose
    from pr2_assembly.robot.kinematics import ArmKinematics
    from pr2_assembly.robot.robot_model import home

    task = load_task(Path(__file__).resolve().parents[2] / "worlds" / "three_blocks")
    link, q = f"r_{suffix}", home("right")
    assert link_geometry.mesh_outside(link, link_geometry.padding_of(link))
    poses = ArmKinematics("right").link_poses(q, 0.0)
    probe = _probe_outside_primitives(
        link, {n: p for n, p in poses.items() if n in link_geometry.arm_links("r")}, 0.004
    )
    torso = torso_pose(task)
    pose = np.eye(4)
    pose[:3, 3] = torso[:3, :3] @ probe + torso[:3, 3]
    obstacles = [("probe", box_mesh((0.004,) * 3), pose)]
    checker = ac.ArmCollisionChecker(obstacles, [], torso, task.robot.base_pose)
    hit = checker.check({"right": (q, 0.0)})
    assert "probe" in hit and " r_" in f" {hit}", hit  # an arm mesh (this link's or a neighbour's)
    monkeypatch.setattr(link_geometry, "mesh_shape", lambda *_args: [])
    primitives_only = ac.ArmCollisionChecker(obstacles, [], torso, task.robot.base_pose)
    assert primitives_only.check({"right": (q, 0.0)}) == ""
    assert not link_geometry.mesh_outside(
        "r_forearm_link", link_geometry.padding_of("r_forearm_link")
    )  # inside: not checked
