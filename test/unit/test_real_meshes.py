"""Meshes as CAD exports them (open, degenerate, hollow) and touching contacts: they load, and
penetration is measured against the task's contact tolerance."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from pr2_assembly.arm_planning.grasp_load import grasp_utilisation
from pr2_assembly.cli import validate_task
from pr2_assembly.model import Grasp, Part, load_task
from pr2_assembly.model.collision import CollisionBody, CollisionWorld
from pr2_assembly.model.contact_depth import deepest_pair, triangle_depth
from pr2_assembly.model.errors import ErrorCode, TaskFileError
from pr2_assembly.model.geometry import pose_from_xyzrpy
from pr2_assembly.model.shapes import decompose
from pr2_assembly.model.solids import solid_centre_of_mass, solid_pieces
from pr2_assembly.simulation.sim_parts import part_mass

TABLE_TOP_Z = 0.6  # the work table of the shipped worlds


def open_box(size: float) -> trimesh.Trimesh:
    """A cube with its top face missing (a CAD export of an open tray)."""
    box = trimesh.creation.box((size, size, size))
    keep = box.face_normals[:, 2] < 0.5
    return trimesh.Trimesh(box.vertices, box.faces[keep], process=False)


def degenerate_box(size: float) -> trimesh.Trimesh:
    """A closed cube plus triangles with two equal corners (zero area)."""
    box = trimesh.creation.box((size, size, size))
    faces = np.vstack([box.faces, [[0, 0, 1], [2, 3, 3]]])
    return trimesh.Trimesh(box.vertices, faces, process=False)


def shell(outer: float, wall: float) -> trimesh.Trimesh:
    """A closed hollow cube: the outer surface and the inward-facing cavity surface."""
    inside = trimesh.creation.box([outer - 2 * wall] * 3)
    inside.invert()
    return trimesh.util.concatenate([trimesh.creation.box([outer] * 3), inside])


def _set(data, part, **values):
    for item in data["parts"]:
        if item["name"] == part:
            item.update(values)


def _pose(x, y, z):
    return [x, y, z, 0.0, 0.0, 0.0]


@pytest.fixture
def cad_world(world_copy):
    """three_blocks with an open, a degenerate and a hollow mesh; goals touch (0 mm)."""
    folder, data, save = world_copy("three_blocks")
    open_box(0.05).export(folder / "meshes" / "open.stl")
    degenerate_box(0.05).export(folder / "meshes" / "degenerate.obj")
    shell(0.12, 0.01).export(folder / "meshes" / "shell.stl")
    _set(data, "block_a", mesh="meshes/shell.stl", initial=_pose(0.46, -0.3, 0.66), goal=_pose(0.58, 0, 0.66))
    _set(data, "block_b", mesh="meshes/open.stl", goal=_pose(0.58, 0.0, 0.745))  # on the shell
    _set(data, "block_c", mesh="meshes/degenerate.obj", goal=_pose(0.58, 0.0, 0.795))  # on block_b
    return folder, data, save


def test_open_degenerate_and_hollow_meshes_load_and_touch(cad_world, capsys):
    folder, _data, save = cad_world
    save()
    assert validate_task.main([str(folder)]) == 0
    assert "task three_blocks: 3 parts" in capsys.readouterr().out
    task = load_task(folder)
    kinds = {p.name: sorted({x.kind for x in decompose(p.mesh)}) for p in task.parts}
    assert kinds == {"block_a": ["mesh"], "block_b": ["mesh"], "block_c": ["box"]}
    shell_mass = task.part("block_a").mass
    assert shell_mass == pytest.approx(600.0 * (0.12**3 - 0.10**3), rel=1e-6)  # hollow: walls only


def test_part_inside_a_hollow_shell_10mm_clear_is_free(cad_world):
    folder, data, save = cad_world
    trimesh.creation.box((0.08, 0.08, 0.08)).export(folder / "meshes" / "inner.stl")
    inside = _pose(0.58, 0.0, 0.66)  # 10 mm from each wall
    _set(data, "block_b", mesh="meshes/inner.stl", initial=_pose(0.62, -0.28, 0.64), goal=inside)
    load_task(save())
    _set(data, "block_b", goal=_pose(0.593, 0.0, 0.66))  # 3 mm into the +x wall
    with pytest.raises(TaskFileError) as info:
        load_task(save())
    message = str(info.value)
    assert info.value.code == ErrorCode.COLLISION_IN_INPUT and "parts[block_a].goal" in message
    assert "block_a and block_b interpenetrate by 3.00 mm (measured)" in message


@pytest.mark.parametrize(
    ("gap_m", "ok"), [(1e-3, True), (1e-9, True), (0.0, True), (-5e-4, True), (-0.9e-3, True), (-2e-3, False)]
)
def test_open_meshes_touch_within_the_contact_tolerance(cad_world, gap_m, ok):
    _folder, data, save = cad_world
    # 1 cm off in x, so its walls cross the open tray's rim (sunk straight in, it would just fit)
    _set(data, "block_c", mesh="meshes/open.stl", goal=_pose(0.59, 0.0, 0.795 + gap_m))
    if ok:
        load_task(save())
        return
    with pytest.raises(TaskFileError, match=r"block_b and block_c interpenetrate by 2.00 mm \(measured\)"):
        load_task(save())


def test_task_tolerance_and_listed_overlaps(cad_world):
    _folder, data, save = cad_world
    _set(data, "block_c", mesh="meshes/open.stl", goal=_pose(0.59, 0.0, 0.792))  # 3 mm overlap
    with pytest.raises(TaskFileError, match=r"3\.00 mm"):
        load_task(save())
    data["overlaps"] = [["block_c", "block_b", 0.004]]  # a dowel drawn solid through the board
    assert load_task(save()).contacts.allowed_depth("block_b", "block_c") == 0.004
    data.pop("overlaps")
    data["contact_tolerance_m"] = 0.0035
    assert load_task(save()).contact_tolerance_m == 0.0035
    data["contact_tolerance_m"] = -1
    with pytest.raises(TaskFileError, match=r"task\.yaml: contact_tolerance_m"):
        load_task(save())


@pytest.mark.parametrize(
    ("key", "value", "field"),
    [
        ("overlaps", [["block_a", "nope", 0.001]], "overlaps[0]"),
        ("overlaps", [["block_a", "block_b"]], "overlaps[0]"),
        ("connections", [{"parts": ["block_a", "block_b"], "type": "nail"}], "connections[0].type"),
        ("connections", [{"parts": ["block_a", "block_a"], "type": "screw"}], "connections[0].parts"),
        ("fasten", "always", "fasten"),
    ],
)
def test_bad_contact_keys_name_the_field(cad_world, key, value, field):
    _folder, data, save = cad_world
    data[key] = value
    with pytest.raises(TaskFileError) as info:
        load_task(save())
    assert f"task.yaml: {field}:" in str(info.value)


def test_hollow_shell_decomposes_into_walls_not_a_block():
    pieces = solid_pieces(shell(0.3, 0.02))
    assert all(p.kind in ("box", "convex") for p in pieces) and len(pieces) >= 6
    volume = sum(abs(p.mesh.volume) if p.kind == "convex" else np.prod(p.extents) for p in pieces)
    assert volume == pytest.approx(0.3**3 - 0.26**3, rel=0.1)
    centre = np.zeros((1, 3))
    assert not any(p.mesh.contains(centre)[0] for p in pieces if p.kind == "convex")


def test_contact_depth_is_measured_for_triangle_pieces():
    world = CollisionWorld()
    world.add("tray", open_box(0.1), np.eye(4))
    for gap, expected in [(1e-3, None), (0.0, 0.0), (-4e-4, 4e-4), (-3e-3, 3e-3)]:
        pose = np.eye(4)
        pose[:3, 3] = [0.02, 0.03, 0.1 + gap]
        depths = world.contact_depths(CollisionBody(open_box(0.1), pose))
        if expected is None:
            assert depths == {}
        else:
            assert depths["tray"] == pytest.approx(expected, abs=1e-9)
        padded = CollisionBody(open_box(0.1), pose, padding=-1e-3)
        assert world.colliding_with(padded) == ([] if expected is None or expected <= 1e-3 else ["tray"])


def test_open_peg_slides_into_a_zero_clearance_open_cup(cad_world):
    """The straight insert slides along contact: walls coincide (0 mm clearance), both meshes open."""
    from pr2_assembly.model.plan_types import PartPath, Step
    from pr2_assembly.object_planning import object_planner

    folder, data, save = cad_world
    peg = open_box(0.05)
    peg.apply_transform(trimesh.transformations.rotation_matrix(np.pi, [1, 0, 0]))  # open at the bottom
    peg.export(folder / "meshes" / "peg.stl")
    cup = _pose(0.58, 0.0, 0.625)
    _set(data, "block_a", mesh="meshes/open.stl", initial=_pose(0.46, -0.3, 0.625), goal=cup)
    _set(data, "block_b", mesh="meshes/peg.stl", goal=cup)
    _set(data, "block_c", goal=_pose(0.58, 0.2, 0.625))
    task = load_task(save())
    poses = {p.name: p.initial for p in task.parts} | {"block_a": task.part("block_a").goal}
    part = task.part("block_b")
    step = Step("block_b", "build", part.initial, part.goal, np.array([0, 0, 1.0]), np.array([0, 0, -1.0]))
    path = object_planner.plan_step(task, step, poses, time_budget_s=3.0, seed=1, carry=False)
    assert isinstance(path, PartPath), path.message
    assert np.allclose(path.poses[-1], part.goal) and path.phases[-1] == "insert"
    inserted = [p[2, 3] for p, phase in zip(path.poses, path.phases) if phase == "insert"]
    assert max(inserted) - min(inserted) >= 0.05  # the whole depth of the cup, along its walls


def test_batched_pair_depth_matches_the_per_pair_depth():
    """deepest_pair (one numpy batch, EPA only past the bound) = the max of triangle_depth."""
    rng = np.random.default_rng(3)
    tris_a = rng.uniform(-0.01, 0.01, (40, 3, 3))
    tris_b = tris_a + rng.normal(0.0, 0.002, (40, 3, 3))
    tris_b[:5] = tris_a[:5]  # coincident walls: depth 0
    for enough in (0.0, 5e-4, 2e-3):
        each = [triangle_depth(a, b, enough) for a, b in zip(tris_a, tris_b)]
        assert deepest_pair(tris_a, tris_b, enough) == pytest.approx(max(each), abs=1e-12)
        if max(each) > enough:
            assert deepest_pair(tris_a, tris_b, enough, first=True) > enough
    assert deepest_pair(tris_a[:5], tris_b[:5]) == pytest.approx(0.0, abs=1e-15)


def test_panels_face_to_face_touch_and_an_overlap_is_measured():
    """Two open panels lying face to face (many triangle pairs in one batch): 0 depth while they
    touch, the overlap's depth when pushed 0.8 mm into each other."""
    panel = trimesh.creation.box((0.3, 0.2, 0.012)).subdivide().subdivide()
    panel = trimesh.Trimesh(panel.vertices, panel.faces[panel.face_normals[:, 0] > -0.5], process=False)
    world = CollisionWorld()
    world.add("lower", panel, np.eye(4))
    for gap, depth in [(0.0, 0.0), (-8e-4, 8e-4)]:
        pose = np.eye(4)
        pose[:3, 3] = [0.05, 0.0, 0.012 + gap]
        assert world.contact_depths(CollisionBody(panel, pose))["lower"] == pytest.approx(depth, abs=1e-9)
        tolerant = CollisionBody(panel, pose, padding=-1e-3)
        assert world.colliding_with(tolerant) == []


def test_open_export_weighs_as_its_solid_in_the_grasp_load_model():
    """A shelf exported without its back face: the planner's load model puts its centre of mass
    where the simulator does (the board's centre), so a grasp near one edge is loaded as on the
    closed board (trimesh's surface integral puts the open board's centre 3 cm off)."""
    closed = trimesh.creation.box((0.13, 0.34, 0.014))
    shelf = trimesh.Trimesh(closed.vertices, closed.faces[closed.face_normals[:, 0] > -0.5], process=False)
    assert np.linalg.norm(shelf.center_mass) > 0.02  # the failure being fixed
    assert np.allclose(solid_centre_of_mass(shelf), 0.0, atol=1e-6)
    start = np.eye(4)
    part = Part("shelf", shelf, "", start, start, mass=0.37)
    assert np.allclose(part_mass(part)[1], solid_centre_of_mass(shelf), atol=1e-6)
    tool = pose_from_xyzrpy([0.05, 0.0, 0.0, -np.pi / 2, 0.0, np.pi])  # across the thickness, near +x
    grasp = Grasp("edge", "left", tool, 0.014)
    solid = Part("shelf", closed, "", start, start, mass=0.37)
    assert grasp_utilisation(part, grasp) == pytest.approx(grasp_utilisation(solid, grasp), rel=1e-6)
