"""Screw threads found on real meshes (FurnitureBench), written as ``connections: screw``,
inserted along their axis, and not fought by the simulator's contacts."""

from __future__ import annotations

import re
import shutil
from types import SimpleNamespace

import numpy as np
import pytest
import trimesh
import yaml

from pr2_assembly.authoring.assembled_model import assembled_model
from pr2_assembly.authoring.assembly_placement import assembled_goals
from pr2_assembly.authoring.furniture_bench import files_root, furniture_bench_source
from pr2_assembly.authoring.order_check import order_task
from pr2_assembly.authoring.task_making import Design
from pr2_assembly.authoring.task_writer import write_task
from pr2_assembly.authoring.thread_fit import find_thread, screw_connections
from pr2_assembly.model import load_task
from pr2_assembly.model.connections import read_contacts
from pr2_assembly.model.errors import TaskFileError
from pr2_assembly.object_planning.object_planner import plan as plan_paths
from pr2_assembly.simulation.sim_robot import set_body_pose
from pr2_assembly.simulation.simulation import Simulation
from pr2_assembly.task_planning.disassembly import AssemblyModel
from pr2_assembly.task_planning.task_planner import plan as plan_task

needs_files = pytest.mark.skipif(
    not (files_root() / "furniture_bench" / "config.py").is_file(),
    reason="FurnitureBench files not fetched (make setup)",
)
LEGS = [f"square_table_leg{k}" for k in range(1, 5)]
TOP = "square_table_top"


@pytest.fixture(scope="module")
def square_table():
    return {s.name: s for s in furniture_bench_source("square_table")}


def _screw_error(mesh, thread, lead: float, faces: np.ndarray) -> float:
    """Median distance (m) from ``mesh``'s vertices of ``faces``, moved by the screw motion of
    ``lead`` (1 rad about the thread's axis), to the mesh's own surface."""
    points = mesh.vertices[np.unique(mesh.faces[faces])]
    turn = trimesh.transformations.rotation_matrix(1.0, thread.direction, thread.point)
    moved = trimesh.transform_points(points, turn) + thread.direction * lead / (2 * np.pi)
    return float(np.median(trimesh.proximity.ProximityQuery(mesh).on_surface(moved)[1]))


def _thread_band(mesh, thread) -> np.ndarray:
    """Faces of ``mesh`` between the thread's radii, along its length."""
    rel = mesh.triangles_center - thread.point
    along = rel @ thread.direction
    radial = np.linalg.norm(rel - np.outer(along, thread.direction), axis=1)
    inner, outer = thread.radii_m
    return np.nonzero((radial > inner) & (radial < outer) & (np.abs(along) < thread.length_m / 2))[0]


@needs_files
@pytest.mark.parametrize("leg", LEGS)
def test_square_table_legs_thread_axis_and_pitch(square_table, leg):
    source = square_table[leg]
    mesh = source.world_mesh(np.eye(4))
    thread = find_thread(mesh, square_table[TOP].world_mesh(np.eye(4)))
    assert thread is not None
    # the axis is the leg frame's up axis (FurnitureBench's y) through its origin (the pose file)
    up, origin = source.assembled[:3, 1], source.assembled[:3, 3]
    assert np.degrees(np.arccos(min(1.0, abs(thread.direction @ up)))) < 0.5
    offset = thread.point - origin
    assert np.linalg.norm(offset - (offset @ up) * up) < 1e-3
    assert 9e-3 < abs(thread.lead_m) < 9.8e-3  # a coarse 3D-printed thread, ~9.4 mm a turn
    assert 0.0095 < thread.radii_m[0] < thread.radii_m[1] < 0.0135
    # independently: the leg's thread maps onto itself by that screw motion, and worse by others
    band = _thread_band(mesh, thread)
    errors = {f: _screw_error(mesh, thread, f * thread.lead_m, band) for f in (1.0, 0.85, 1.15, 0.0)}
    assert errors[1.0] < 1.5e-4
    assert errors[1.0] < min(errors[0.85], errors[1.15])
    assert errors[1.0] < 0.3 * errors[0.0]  # not a surface of revolution


@needs_files
@pytest.mark.parametrize(
    "model, a, b",
    [
        ("cabinet", "cabinet_body", "cabinet_top"),  # flat faces, a groove
        ("lamp", "lamp_base", "lamp_hood"),  # a hood resting on the base
        ("chair", "chair_back", "chair_seat"),
    ],
)
def test_no_thread_on_plain_touching_pairs(model, a, b):
    parts = {s.name: s.world_mesh(np.eye(4)) for s in furniture_bench_source(model)}
    assert find_thread(parts[a], parts[b]) is None


def test_no_thread_on_a_dowel_in_its_hole_or_two_boxes():
    dowel = trimesh.creation.cylinder(radius=0.004, height=0.03, sections=96)
    tube = trimesh.creation.annulus(r_min=0.004, r_max=0.012, height=0.02, sections=96)
    assert find_thread(dowel, tube) is None  # a cylinder measures no pitch
    box = trimesh.creation.box((0.05, 0.05, 0.02))
    on_top = trimesh.creation.box((0.03, 0.03, 0.02)).apply_translation((0, 0, 0.02))
    assert find_thread(box, on_top) is None


THREAD = {"axis": [0, 0, 1], "point": [0, 0, -0.01], "pitch_m": 0.0094, "radius_m": 0.012, "length_m": 0.02}


def test_a_screw_entry_carries_its_thread_and_bad_ones_are_one_line_errors():
    entry = {"parts": ["leg", "top"], "type": "screw", **THREAD}
    contacts = read_contacts({"connections": [entry]}, {"leg", "top"}, "task.yaml")
    (screw,) = contacts.threads()
    assert screw.thread.pitch_m == pytest.approx(0.0094)
    assert screw.as_data() == {**entry, "axis": [0.0, 0.0, 1.0], "point": [0.0, 0.0, -0.01]}
    pose = np.eye(4)
    pose[:3, :3] = trimesh.transformations.rotation_matrix(np.pi / 2, (1, 0, 0))[:3, :3]
    pose[:3, 3] = (1.0, 2.0, 3.0)
    point, axis = screw.thread.in_world(pose)
    assert np.allclose(axis, (0, -1, 0)) and np.allclose(point, (1.0, 2.01, 3.0))
    bad = [
        ({**entry, "type": "dowel"}, "connections[0]"),
        ({**entry, "axis": [0, 0, 2]}, "connections[0].axis"),
        ({**entry, "pitch_m": 0}, "connections[0].pitch_m"),
        ({k: v for k, v in entry.items() if k != "length_m"}, "connections[0]"),
    ]
    for item, where in bad:
        with pytest.raises(TaskFileError, match=re.escape(f"{where}:")) as error:
            read_contacts({"connections": [item]}, {"leg", "top"}, "task.yaml")
        assert "\n" not in str(error.value)


def _chair_nut_task(tmp_path, threaded: bool):
    """The chair's seat and one nut (its real meshes) on worlds/table, the nut beside the seat."""
    sources = [s for s in furniture_bench_source("chair") if s.name in ("chair_seat", "chair_nut1")]
    m = assembled_model(sources, load_task("worlds/table"), "chair_seat", "auto", 1e-3)
    goals = assembled_goals(m.sources, m.turn, m.surface, (m.surface.lower + m.surface.upper) / 2)
    screws = screw_connections(m.contacts) if threaded else ()
    return order_task(m.scene, m.parts, goals, {}, m.kept, tmp_path, m.tolerance, m.overlaps, screws)


@needs_files
def test_a_nut_leaves_its_thread_only_along_the_axis(tmp_path):
    threaded = AssemblyModel(_chair_nut_task(tmp_path / "a", True)).build()
    (screw,) = threaded.task.contacts.threads()
    _, axis = screw.thread.in_world(threaded.task.part(screw.parts[0]).goal)
    assert abs(axis[1]) > 0.999  # the nut's thread is horizontal, along y
    for name in ("chair_nut1", "chair_seat"):
        for direction, blockers in zip(threaded.directions[name], threaded.block_parts[name]):
            if abs(direction @ axis) < 0.999:
                assert blockers, (name, direction)  # off the axis: the thread holds it
    free = [d for d, b in zip(threaded.directions["chair_nut1"], threaded.block_parts["chair_nut1"]) if not b]
    assert free and all(abs(d @ axis) > 0.999 for d in free)
    plain = AssemblyModel(_chair_nut_task(tmp_path / "b", False)).build()
    loose = [d for d, b in zip(plain.directions["chair_nut1"], plain.block_parts["chair_nut1"]) if not b]
    assert any(abs(d @ axis) < 0.999 for d in loose)  # without the thread, a slanted way out


def _written_table(square_table, tmp_path):
    """The top and one leg, written by make_task's writer with the leg lying beside the top."""
    sources = [square_table[TOP], square_table["square_table_leg1"]]
    m = assembled_model(sources, load_task("worlds/table"), TOP, "no", 1e-3)
    goals = assembled_goals(m.sources, m.turn, m.surface, (m.surface.lower + m.surface.upper) / 2)
    start = goals["square_table_leg1"].copy()
    start[:3, 3] += (-0.2, 0.0, 0.05)
    placed = {"square_table_leg1": SimpleNamespace(pose=start, holds=[])}
    design = Design(
        "table", m.scene, m.surface, m.parts, TOP, False, m.contacts, 1e-3, m.kept, goals, placed, {}
    )
    (tmp_path / "table").mkdir()
    return load_task(write_task(design, tmp_path / "table"))


@pytest.fixture(scope="module")
def written_table(square_table, tmp_path_factory):
    """(task, folder) of :func:`_written_table`, built once: the tests read it, and the one that
    edits its task.yaml edits a copy."""
    folder = tmp_path_factory.mktemp("threads")
    return _written_table(square_table, folder), folder / "table"


@needs_files
def test_the_written_task_screws_the_leg_in_along_its_axis(written_table):
    task, folder = written_table
    data = yaml.safe_load((folder / "task.yaml").read_text())
    (entry,) = data["connections"]
    assert entry["type"] == "screw" and set(entry["parts"]) == {TOP, "square_table_leg1"}
    assert 9e-3 < abs(entry["pitch_m"]) < 9.8e-3
    (screw,) = task.contacts.threads()
    point, axis = screw.thread.in_world(task.part(screw.parts[0]).goal)
    assert abs(axis[2]) > 0.999  # built upright: the leg stands in the top's hole
    leg_goal = task.part("square_table_leg1").goal[:3, 3]
    assert np.linalg.norm(np.cross(leg_goal - point, axis)) < 1e-3
    steps = plan_task(task, time_budget_s=20.0).steps
    (step,) = [s for s in steps if s.part == "square_table_leg1"]
    assert abs(step.approach @ axis) > 0.999
    paths = plan_paths(task, steps, time_budget_s=20.0, seed=0, carry=False)
    assert paths.success, paths.message
    (path,) = [p for p in paths.paths if p.part == "square_table_leg1"]
    inserting = path.poses[[k for k, phase in enumerate(path.phases) if phase == "insert"]]
    goal = task.part("square_table_leg1").goal
    assert np.allclose(inserting[-1], goal, atol=1e-6)
    travel = inserting[:, :3, 3] - goal[:3, 3]
    assert np.max(np.linalg.norm(travel, axis=1)) > 0.01
    off_axis = np.linalg.norm(np.cross(travel, axis), axis=1)
    # the final approach runs along the thread's axis (the world axis it fits to 0.2 deg)
    assert np.all(off_axis <= 0.005 * np.linalg.norm(travel, axis=1) + 1e-9)
    assert all(np.allclose(p[:3, :3], goal[:3, :3], atol=1e-6) for p in inserting)


def _drop_leg(task, offset) -> Simulation:
    """A simulation of ``task`` with its leg let go at its goal moved by ``offset`` (3,) (m)."""
    sim = Simulation(task)
    leg = sim.parts["square_table_leg1"]
    start = task.part("square_table_leg1").goal.copy()
    start[:3, 3] += offset
    body = start.copy()
    body[:3, 3] += start[:3, :3] @ leg.com
    set_body_pose(leg.body, body)
    leg.wake()
    return sim


@needs_files
def test_the_simulator_lets_a_leg_drop_into_its_thread(written_table, tmp_path):
    task, folder = written_table
    shutil.copytree(folder, tmp_path / "table")  # its task.yaml is edited below
    pair = frozenset(("square_table_leg1", TOP))
    sim = _drop_leg(task, (0.01, 0.0, 0.01))  # beside the hole: the thread's rule is off
    assert sim.contact_rules.coaxial_thread(sim, pair) is None
    sim = _drop_leg(task, (0.0, 0.0, 0.01))  # 1 cm up the axis, its thread in the hole's
    assert sim.contact_rules.coaxial_thread(sim, pair) is not None
    sim.step(1000)  # 1 s
    error = sim.part_poses()["square_table_leg1"][:3, 3] - task.part("square_table_leg1").goal[:3, 3]
    assert np.linalg.norm(error) < 1e-3  # slid down the axis onto its shoulder: seated
    data = yaml.safe_load((tmp_path / "table" / "task.yaml").read_text())
    del data["connections"]  # the same task without the thread: its pieces fight the hole's
    (tmp_path / "table" / "task.yaml").write_text(yaml.safe_dump(data))
    plain = load_task(tmp_path / "table")
    sim = _drop_leg(plain, (0.0, 0.0, 0.01))
    sim.step(100)
    error = sim.part_poses()["square_table_leg1"][:3, 3] - plain.part("square_table_leg1").goal[:3, 3]
    assert np.linalg.norm(error) > 3e-3


@needs_files
def test_with_turn_threads_the_last_centimetre_turns_at_the_pitch(written_table):
    task, _ = written_table
    (screw,) = task.contacts.threads()
    _, axis = screw.thread.in_world(task.part(screw.parts[0]).goal)
    steps = plan_task(task, time_budget_s=20.0).steps
    paths = plan_paths(task, steps, time_budget_s=20.0, seed=0, carry=False, turn_threads=True)
    assert paths.success, paths.message
    (path,) = [p for p in paths.paths if p.part == "square_table_leg1"]
    goal = task.part("square_table_leg1").goal
    inserting = path.poses[[k for k, phase in enumerate(path.phases) if phase == "insert"]]
    assert np.allclose(inserting[-1], goal, atol=1e-9)
    back = np.abs((inserting[:, :3, 3] - goal[:3, 3]) @ axis)
    last_cm = inserting[back <= 0.01 + 1e-9]
    turned = _unwrapped_turn(last_cm[::-1], goal, axis)  # from the goal back out
    expected = 2 * np.pi * 0.01 / abs(screw.thread.pitch_m)  # ~1.07 turns for 9.4 mm a turn
    assert abs(turned[-1]) == pytest.approx(expected, rel=1e-3)
    advance = (last_cm[0][:3, 3] - last_cm[-1][:3, 3]) @ axis
    assert abs(advance) == pytest.approx(0.01, abs=1e-6)
    steps_rad = np.abs(np.diff(turned))
    assert np.all(steps_rad <= np.radians(15.0) + 1e-9) and np.all(np.diff(np.sign(np.diff(turned))) == 0)
    plain = plan_paths(task, steps, time_budget_s=20.0, seed=0, carry=False).paths[-1]
    assert all(np.allclose(p[:3, :3], goal[:3, :3]) for p in plain.poses[-3:])  # off by default


def _unwrapped_turn(poses, goal, axis) -> np.ndarray:
    """Turn (rad) of each pose about ``axis`` relative to ``goal``, unwrapped along the path."""
    angles = []
    for pose in poses:
        relative = pose[:3, :3] @ goal[:3, :3].T
        sine = (
            0.5
            * np.array(
                [
                    relative[2, 1] - relative[1, 2],
                    relative[0, 2] - relative[2, 0],
                    relative[1, 0] - relative[0, 1],
                ]
            )
            @ axis
        )
        angles.append(np.arctan2(sine, (np.trace(relative) - 1) / 2))
    return np.unwrap(angles)
