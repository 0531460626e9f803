"""Off-screen pictures of an assembly state: the PR2's meshes, the obstacles and the parts (no X, no GL).

The step images of every run (``assemble`` in or outside a ROS graph, ``make demo``) come from
here, drawn from the states the run reached (planned arm configurations, simulated part poses)
rather than screenshots of a live rviz, so that rendering never slows the physics down. The view
is the one of ``rviz/assembly.rviz`` (orbit about (0.45, 0, 0.72), yaw 0.75, pitch 0.62). Pictures
are drawn with Pillow: flat-shaded triangles (the ``_L`` low-poly variant of a PR2 mesh where
pr2_description ships one) projected by a pinhole camera and painted far to near, a fraction of
a second a picture. Units: m, rad.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import lru_cache
from pathlib import Path

import numpy as np
import trimesh

from pr2_assembly.model import RobotSetup
from pr2_assembly.model.frames import ARMS
from pr2_assembly.robot import link_meshes, robot_model
from pr2_assembly.robot.base import planar_pose
from pr2_assembly.robot.gripper import torso_pose
from pr2_assembly.robot.kinematic_tree import origin_matrix
from pr2_assembly.robot.kinematics import ArmKinematics

IMAGE_SIZE_PX = (1280, 800)
FOCAL_POINT = np.array([0.45, 0.0, 0.72])
VIEW_YAW_RAD, VIEW_PITCH_RAD = 0.75, 0.62
VIEW_DISTANCE_M = 2.8
VIEW_FOV_RAD = 0.785398
"""rviz's default vertical field of view."""
NEAR_M = 0.05
SUPERSAMPLE = 2
"""Drawn at this many times the size, then scaled down: smooth edges without anti-aliasing."""
LIGHT = np.array([0.4, 0.3, 0.85]) / np.linalg.norm([0.4, 0.3, 0.85])
MAX_EDGE_M = 0.1
"""Scene triangles are split down to this edge length: the back-to-front sort is per triangle,
and a large one (a floor, a table top) would otherwise be drawn over what stands on it."""
MAX_RENDER_FACES = 800
"""Meshes with more triangles (and no ``_L`` variant) are drawn as their convex hull."""
ROBOT_RGB = (0.72, 0.72, 0.74)
OBSTACLE_RGB = (0.55, 0.42, 0.30)
PART_RGBS = ((0.85, 0.45, 0.2), (0.3, 0.6, 0.85), (0.45, 0.75, 0.35), (0.85, 0.75, 0.3), (0.7, 0.4, 0.75))
BACKGROUND = (48, 48, 56)


@dataclass
class RobotState:
    """Arm configurations (side -> (7,) rad) and finger gaps (side -> m) of both arms; ``base``:
    ``(x, y, yaw, torso)`` (m, rad, m) of a station the base drove to, None at the task's start."""

    q: dict = field(default_factory=lambda: {side: robot_model.home(side) for side in ARMS})
    gap: dict = field(default_factory=lambda: dict.fromkeys(ARMS, 0.0))
    base: tuple | None = None


@lru_cache(maxsize=64)
def _render_mesh(filename: str) -> trimesh.Trimesh:
    relative = filename.removeprefix(link_meshes.MESH_URI)
    low = relative.replace(".stl", "_L.stl")
    if (robot_model.package_root() / link_meshes.MESH_DIR / low).is_file():
        relative = low
    mesh = link_meshes.load_mesh(relative)
    return _split(mesh.convex_hull if len(mesh.faces) > MAX_RENDER_FACES else mesh)


@lru_cache(maxsize=64)
def _link_visuals(link: str) -> tuple:
    visuals = robot_model.robot_urdf().link_map[link].visuals or []
    return tuple(
        (_render_mesh(v.geometry.filename), origin_matrix(v.origin))
        for v in visuals
        if getattr(v.geometry, "filename", None)
    )


def robot_link_poses(task, state: RobotState) -> dict[str, np.ndarray]:
    """World poses (4x4) of the base, the torso and every arm link in ``state``."""
    if state.base is not None:  # drawn where the base drove to
        x, y, yaw, torso_height = state.base
        task = replace(task, robot=RobotSetup(planar_pose(x, y, yaw), torso_height))
    torso = torso_pose(task)
    joint = robot_model.robot_urdf().joint_map["base_footprint_joint"]
    poses = {"base_link": task.robot.base_pose @ origin_matrix(joint.origin), "torso_lift_link": torso}
    for side in ARMS:
        links = ArmKinematics(side).link_poses(state.q[side], state.gap[side])
        poses.update({name: torso @ pose for name, pose in links.items()})
    return poses


def _triangles(mesh: trimesh.Trimesh, pose: np.ndarray) -> np.ndarray:
    vertices = mesh.vertices @ pose[:3, :3].T + pose[:3, 3]
    return vertices[mesh.faces]


@lru_cache(maxsize=256)
def _split(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    vertices, faces = trimesh.remesh.subdivide_to_size(mesh.vertices, mesh.faces, MAX_EDGE_M)
    return trimesh.Trimesh(vertices, faces, process=False)


def scene_triangles(task, state: RobotState, part_poses: dict) -> tuple[np.ndarray, np.ndarray]:
    """World triangles (N, 3, 3) and their RGBA colours (N, 4) of robot, obstacles and parts."""
    pieces = []
    for link, pose in robot_link_poses(task, state).items():
        pieces += [(_triangles(m, pose @ off), ROBOT_RGB, 1.0) for m, off in _link_visuals(link)]
    pieces += [
        (_triangles(_split(o.mesh), o.pose), OBSTACLE_RGB, 1.0) for o in task.obstacles if not _is_floor(o)
    ]
    for k, part in enumerate(task.parts):
        rgb, mesh = PART_RGBS[k % len(PART_RGBS)], _split(part.mesh)
        pieces.append((_triangles(mesh, part_poses.get(part.name, part.initial)), rgb, 1.0))
        pieces.append((_triangles(mesh, part.goal), rgb, 0.18))
    triangles = np.concatenate([p[0] for p in pieces])
    colours = np.concatenate([_shaded(p[0], p[1], p[2]) for p in pieces])
    return triangles, colours


def _is_floor(obstacle) -> bool:
    """An obstacle wholly below z = 1 mm (the floor slab): drawn first, under everything."""
    return float((obstacle.mesh.bounds[1] @ obstacle.pose[:3, :3].T + obstacle.pose[:3, 3])[2]) < 1e-3 and (
        float(np.max(np.abs(obstacle.pose[:3, :3] - np.eye(3)))) < 1e-9
    )


def floor_triangles(task) -> tuple[np.ndarray, np.ndarray]:
    """Triangles and colours of the floor slabs (see :func:`_is_floor`)."""
    floors = [_triangles(o.mesh, o.pose) for o in task.obstacles if _is_floor(o)]
    if not floors:
        return np.zeros((0, 3, 3)), np.zeros((0, 4))
    triangles = np.concatenate(floors)
    return triangles, _shaded(triangles, (0.42, 0.42, 0.46), 1.0)


def _shaded(triangles: np.ndarray, rgb, alpha: float) -> np.ndarray:
    normals = np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
    light = 0.35 + 0.65 * np.abs(normals @ LIGHT)  # two-sided: CAD meshes are not all outward
    colours = np.empty((len(triangles), 4))
    colours[:, :3] = np.clip(np.outer(light, rgb), 0.0, 1.0)
    colours[:, 3] = alpha
    return colours


def render(path: Path, task, state: RobotState, part_poses: dict, title: str = "") -> Path:
    """Draw the scene in ``state`` with the parts at ``part_poses`` (name -> 4x4) into a PNG.

    Parts missing from ``part_poses`` are drawn at their initial pose; every goal is drawn as a
    translucent ghost on top. Returns ``path`` (an RGB PNG of :data:`IMAGE_SIZE_PX`).
    """
    return save(draw(task, state, part_poses), path, title)


def save(image, path: Path, title: str = "") -> Path:
    """Write a :func:`draw` picture (a copy, titled) to the PNG ``path``; returns ``path``."""
    from PIL import ImageDraw

    image = image.copy()
    if title:
        _title(ImageDraw.Draw(image), title)
    path.parent.mkdir(parents=True, exist_ok=True)
    image.save(path)
    return path


def draw(task, state: RobotState, part_poses: dict):
    """The untitled picture (a PIL RGB image of :data:`IMAGE_SIZE_PX`) of :func:`render`."""
    from PIL import Image, ImageDraw

    camera = Camera.orbit()
    size = (IMAGE_SIZE_PX[0] * SUPERSAMPLE, IMAGE_SIZE_PX[1] * SUPERSAMPLE)
    image = Image.new("RGB", size, BACKGROUND)
    draw = ImageDraw.Draw(image)
    floor, floor_colours = floor_triangles(task)
    _fill(draw, camera, floor, floor_colours, size, sort=False)
    _grid(draw, camera, size)
    triangles, colours = scene_triangles(task, state, part_poses)
    solid = colours[:, 3] >= 1.0
    _fill(draw, camera, triangles[solid], colours[solid], size)
    overlay = Image.new("RGBA", size, (0, 0, 0, 0))
    _fill(ImageDraw.Draw(overlay), camera, triangles[~solid], colours[~solid], size)
    image = Image.alpha_composite(image.convert("RGBA"), overlay).convert("RGB")
    return image.resize(IMAGE_SIZE_PX, Image.LANCZOS)


@dataclass(frozen=True)
class Camera:
    """A pinhole camera: ``position`` (3,) m, orthonormal ``right``, ``up``, ``forward`` (3,)."""

    position: np.ndarray
    right: np.ndarray
    up: np.ndarray
    forward: np.ndarray

    @classmethod
    def orbit(cls, focal=FOCAL_POINT, yaw=VIEW_YAW_RAD, pitch=VIEW_PITCH_RAD, distance=VIEW_DISTANCE_M):
        """rviz's orbit view: the camera ``distance`` from ``focal`` at ``yaw``/``pitch``, z up."""
        offset = distance * np.array(
            [np.cos(pitch) * np.cos(yaw), np.cos(pitch) * np.sin(yaw), np.sin(pitch)]
        )
        forward = -offset / distance
        right = np.cross(forward, [0.0, 0.0, 1.0])
        right /= np.linalg.norm(right)
        return cls(np.asarray(focal) + offset, right, np.cross(right, forward), forward)

    def project(self, points: np.ndarray, size) -> tuple[np.ndarray, np.ndarray]:
        """Pixel coordinates (..., 2) and depths (...) m of world points (..., 3)."""
        v = points - self.position
        depth = v @ self.forward
        focal_px = 0.5 * size[1] / np.tan(0.5 * VIEW_FOV_RAD)
        safe = np.maximum(depth, NEAR_M)
        px = 0.5 * size[0] + focal_px * (v @ self.right) / safe
        py = 0.5 * size[1] - focal_px * (v @ self.up) / safe
        return np.stack([px, py], axis=-1), depth


def _fill(draw, camera: Camera, triangles, colours, size, sort: bool = True) -> None:
    """Painter's algorithm: the triangles in front of the camera, far ones first."""
    if len(triangles) == 0:
        return
    pixels, depth = camera.project(triangles, size)
    keep = np.all(depth > NEAR_M, axis=1)
    order = np.argsort(-depth.mean(axis=1)[keep]) if sort else np.arange(int(keep.sum()))
    pixels, rgba = pixels[keep][order], np.round(255 * colours[keep][order]).astype(int)
    for corners, colour in zip(pixels.tolist(), rgba.tolist()):
        draw.polygon([tuple(c) for c in corners], fill=tuple(colour))


def _grid(draw, camera: Camera, size, cell: float = 0.25, count: int = 12) -> None:
    ticks = (np.arange(count + 1) - count / 2) * cell
    for t in ticks:
        for ends in (((t, ticks[0], 0.0), (t, ticks[-1], 0.0)), ((ticks[0], t, 0.0), (ticks[-1], t, 0.0))):
            pixels, depth = camera.project(np.array(ends), size)
            if np.all(depth > NEAR_M):
                draw.line([tuple(p) for p in pixels.tolist()], fill=(160, 160, 164), width=SUPERSAMPLE)


def _title(draw, text: str) -> None:
    from PIL import ImageFont

    try:
        font = ImageFont.load_default(size=22)
    except TypeError:  # Pillow built without FreeType: the small bitmap font
        font = ImageFont.load_default()
    draw.text((20, 16), text, fill=(255, 255, 255), font=font)
