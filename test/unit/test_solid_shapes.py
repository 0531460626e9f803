"""Planners and simulator see one solid per part (model.solids.solid_shapes).

For every part of every shipped world, the planners' grown-probe pieces
(:class:`pr2_assembly.object_planning.part_probe.Scene`) and the ODE geoms the simulator builds
(:func:`pr2_assembly.simulation.sim_parts.make_part`, read back from ODE) have the same bounds
and the same volume: equal for parts without round pieces; with a cylinder, the planners' turned
boxes contain it and are at most :data:`ROUND_EXCESS` larger (their union is 5.5 % larger than
a lone cylinder). A hollow shell and an L bracket (CoACD walls) keep their cavity and inner
corner free on both sides. Volumes are counted on the same seeded random points for both sides.
"""

from __future__ import annotations

import numpy as np
import ode
import pytest
import trimesh
from conftest import WORLDS

from pr2_assembly.model import Part, RobotSetup, Task, load_task
from pr2_assembly.model.collision import CollisionBody, CollisionWorld
from pr2_assembly.model.geometry import pose_from_xyzrpy
from pr2_assembly.model.shapes import boxes_mesh
from pr2_assembly.model.solids import solid_shapes
from pr2_assembly.object_planning.part_probe import Scene
from pr2_assembly.simulation import sim_parts

ROUND_EXCESS = 1.065  # planner / simulator volume with cylinders: 1.055 for one, + sampling
BOUNDS_TOLERANCE_M = 1e-6
SAMPLES = 60_000


def _ode_pieces(geoms, frame: np.ndarray) -> list[tuple]:
    """``(kind, pose (4, 4) in the part frame, extents (3,))`` of ODE geoms of a part at ``frame``."""
    to_part = np.linalg.inv(frame)
    pieces = []
    for geom in geoms:
        pose = np.eye(4)
        pose[:3, :3] = np.reshape(geom.getRotation(), (3, 3))
        pose[:3, 3] = geom.getPosition()
        if isinstance(geom, ode.GeomBox):
            pieces.append(("box", to_part @ pose, np.array(geom.getLengths())))
        else:
            radius, length = geom.getParams()
            pieces.append(("cylinder", to_part @ pose, np.array([2 * radius, 2 * radius, length])))
    return pieces


def _inside(pieces, points: np.ndarray) -> np.ndarray:
    """(N,) True where a point (N, 3) lies in any of the pieces."""
    found = np.zeros(len(points), dtype=bool)
    for kind, pose, extents in pieces:
        local = (points - pose[:3, 3]) @ pose[:3, :3]
        half = np.asarray(extents) / 2.0 + 1e-9
        if kind == "box":
            found |= np.all(np.abs(local) <= half, axis=1)
        else:
            found |= (np.linalg.norm(local[:, :2], axis=1) <= half[0]) & (np.abs(local[:, 2]) <= half[2])
    return found


def _bounds(pieces) -> np.ndarray:
    """(2, 3) lower and upper corners, part frame, of the pieces."""
    corners = []
    for kind, pose, extents in pieces:
        half = np.asarray(extents) / 2.0
        if kind == "box":
            signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
            corners.append((signs * half) @ pose[:3, :3].T + pose[:3, 3])
        else:  # a cylinder's reach per world axis: along its axis and across its rim
            axis = pose[:3, 2]
            reach = np.abs(axis) * half[2] + half[0] * np.sqrt(np.clip(1.0 - axis**2, 0.0, 1.0))
            corners.append(np.array([pose[:3, 3] - reach, pose[:3, 3] + reach]))
    stacked = np.vstack(corners)
    return np.array([stacked.min(axis=0), stacked.max(axis=0)])


def _world_parts():
    for world in sorted(path for path in WORLDS.iterdir() if (path / "task.yaml").is_file()):
        yield world.name


def _sides_of(task) -> dict:
    """``{part: (planner pieces, simulator pieces, has a cylinder)}`` of a task."""
    grown = Scene(task).grown
    out = {}
    for part in task.parts:
        made = sim_parts.make_part(ode.World(), ode.SimpleSpace(), part)
        simulated = _ode_pieces(made.geoms, part.initial)
        planned = [(p.kind, p.pose, p.extents) for p in grown[part.name]]
        round_ = any(p.kind == "cylinder" for p in solid_shapes(part.mesh))
        out[part.name] = (planned, simulated, round_)
    return out


def _hollow_task() -> Task:
    """A closed hollow cube (outer surface and inward-facing cavity) and an L-shaped bracket."""
    cavity = trimesh.creation.box([0.26] * 3)
    cavity.invert()
    shell = trimesh.util.concatenate([trimesh.creation.box([0.3] * 3), cavity])
    outline = np.array([(0, 0), (0.2, 0), (0.2, 0.02), (0.02, 0.02), (0.02, 0.2), (0, 0.2)])
    bracket = trimesh.creation.extrude_triangulation(
        outline, [(0, 1, 2), (0, 2, 3), (0, 3, 4), (0, 4, 5)], 0.04
    )
    start = pose_from_xyzrpy([0.5, 0.0, 0.8, 0.0, 0.0, 0.3])
    meshes = {"shell": shell, "bracket": bracket}
    parts = tuple(Part(name, mesh, "", start, start, mass=1.0) for name, mesh in meshes.items())
    return Task("hollow", WORLDS, parts, (), None, RobotSetup(np.eye(4), 0.2))


@pytest.fixture(scope="module", params=[*_world_parts(), "hollow"])
def sides(request):
    """``{part: (planner pieces, simulator pieces, has a cylinder)}`` of one world."""
    return _sides_of(_hollow_task() if request.param == "hollow" else load_task(WORLDS / request.param))


def test_planner_and_simulator_pieces_have_the_same_bounds_and_volume(sides):
    rng = np.random.default_rng(0)
    for name, (planned, simulated, round_) in sides.items():
        bounds = _bounds(simulated)
        np.testing.assert_allclose(_bounds(planned), bounds, atol=BOUNDS_TOLERANCE_M, err_msg=name)
        points = rng.uniform(bounds[0], bounds[1], (SAMPLES, 3))
        in_sim, in_plan = _inside(simulated, points), _inside(planned, points)
        assert not np.any(in_sim & ~in_plan), f"{name}: the planners' boxes miss simulated solid"
        ratio = in_plan.sum() / in_sim.sum()
        assert ratio <= (ROUND_EXCESS if round_ else 1.0 + 1e-12), f"{name}: volume ratio {ratio:.4f}"


def test_hollow_and_concave_parts_are_their_walls_on_both_sides():
    """The shell's cavity and the bracket's inner corner are free space for planner and ODE."""
    both = _sides_of(_hollow_task())
    centre, corner = np.zeros((1, 3)), np.array([[0.1, 0.1, 0.02]])  # part frames
    for name, point in (("shell", centre), ("bracket", corner)):
        planned, simulated, _round = both[name]
        assert len(simulated) > 1 and not _inside(simulated, point)[0] and not _inside(planned, point)[0]


def test_the_solid_model_is_cached_per_mesh_content():
    part = load_task(WORLDS / "round_table").part("top")
    first = solid_shapes(part.mesh)
    again = solid_shapes(part.mesh.copy())  # another mesh object with the same content
    assert len(first) == len(again) and all(a is b for a, b in zip(first, again))


def test_fcl_takes_the_cylinder_pieces_padded():
    """A body of solid_shapes pieces in FCL: the round top is a disc there too, grown by padding."""
    (disc,) = solid_shapes(load_task(WORLDS / "round_table").part("top").mesh)
    radius = disc.extents[0] / 2.0
    cases = [
        ((0.85, 0.0), 0.0, True),  # inside the disc
        ((0.8, 0.8), 0.0, False),  # 1.13 r out: inside the bounding box, outside the disc
        ((1.02, 0.0), 0.0, False),  # just beyond the rim ...
        ((1.02, 0.0), 0.01, True),  # ... within the padding
    ]
    for (x, y), padding, hit in cases:
        world = CollisionWorld()
        world.add("top", [disc], np.eye(4), padding=padding)
        probe = CollisionBody(boxes_mesh([((0.002,) * 3, (x * radius, y * radius, 0.0))]))
        assert world.collides(probe) == hit, ((x, y), padding)
