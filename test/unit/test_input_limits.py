"""Input limits and reasons: oversized meshes, booleans as numbers, missing libraries, long messages."""

from __future__ import annotations

import tracemalloc
from types import SimpleNamespace

import numpy as np
import pytest
import trimesh

from pr2_assembly.model import load_task
from pr2_assembly.model import task as task_module
from pr2_assembly.model.errors import ErrorCode, RequestError, TaskFileError
from pr2_assembly.model.task import MAX_TRIANGLES_PER_MESH


def _binary_stl(path, mesh: trimesh.Trimesh, copies: int) -> int:
    """Write ``copies`` side-by-side copies of ``mesh`` as one binary STL; returns its triangle count."""
    triangles = mesh.triangles.astype("<f4")
    offsets = np.arange(copies, dtype="<f4")[:, None, None, None] * np.array([0.2, 0.0, 0.0], "<f4")
    tiled = (triangles[None] + offsets).reshape(-1, 3, 3)
    record = np.dtype([("normal", "<f4", 3), ("points", "<f4", (3, 3)), ("attr", "<u2")])
    data = np.zeros(len(tiled), dtype=record)
    data["points"] = tiled
    with open(path, "wb") as handle:
        handle.write(b"pr2_assembly test mesh".ljust(80, b" "))
        handle.write(np.uint32(len(tiled)).tobytes())
        handle.write(data.tobytes())
    return len(tiled)


def test_a_two_million_triangle_part_is_refused_with_one_line(world_copy):
    folder, _, _ = world_copy("three_blocks")
    sphere = trimesh.creation.icosphere(subdivisions=7, radius=0.02)  # 327,680 triangles
    count = _binary_stl(folder / "meshes" / "block.stl", sphere, 7)
    assert count > 2_000_000
    with pytest.raises(TaskFileError) as info:
        load_task(folder)
    message = str(info.value)
    assert "\n" not in message and info.value.code == ErrorCode.INVALID_MESH
    assert message.startswith("meshes/block.stl: parts[block_a].mesh:"), message
    assert f"{count:,} triangles" in message and f"({MAX_TRIANGLES_PER_MESH:,})" in message


@pytest.mark.parametrize(("limit", "refused"), [(1000, True), (2000, False)])
def test_a_task_can_raise_the_triangle_limit(world_copy, limit, refused):
    folder, data, save = world_copy("three_blocks")
    trimesh.creation.icosphere(subdivisions=3, radius=0.02).export(folder / "meshes" / "ball.obj")  # 1280
    data["parts"][0]["mesh"] = "meshes/ball.obj"
    data["limits"] = {"max_triangles_per_mesh": limit}
    if not refused:
        assert len(load_task(save()).part("block_a").mesh.faces) == 1280
        return
    with pytest.raises(TaskFileError, match=r"meshes/ball\.obj: parts\[block_a\]\.mesh: 1,280 triangles"):
        load_task(save())


@pytest.mark.parametrize("value", [0, -5, 2.5, True, "many"])
def test_a_bad_triangle_limit_names_the_field(world_copy, value):
    _, data, save = world_copy("three_blocks")
    data["limits"] = {"max_triangles_per_mesh": value}
    with pytest.raises(TaskFileError, match=r"task\.yaml: limits\.max_triangles_per_mesh"):
        load_task(save())


@pytest.mark.parametrize("where", [("initial", 3), ("goal", 0)])
def test_a_boolean_is_not_a_pose_number(world_copy, where):
    _, data, save = world_copy("three_blocks")
    data["parts"][0][where[0]][where[1]] = True
    with pytest.raises(TaskFileError, match=rf"task\.yaml: parts\[block_a\]\.{where[0]}: a boolean"):
        load_task(save())


def test_a_broken_mesh_is_named_relative_to_the_task_folder(world_copy):
    folder, _, _ = world_copy("three_blocks")
    (folder / "meshes" / "block.stl").write_bytes(b"\x00garbage\x01" * 9)
    with pytest.raises(TaskFileError) as info:
        load_task(folder)
    assert str(info.value).startswith("meshes/block.stl: parts[block_a].mesh: ")


def test_a_missing_library_is_not_an_unreadable_mesh(world_copy, monkeypatch):
    folder, _, _ = world_copy("three_blocks")

    def load(*_args, **_kwargs):
        raise ModuleNotFoundError("No module named 'networkx'", name="networkx")

    monkeypatch.setattr(task_module.trimesh, "load", load)
    with pytest.raises(TaskFileError) as info:
        load_task(folder)
    message = str(info.value)
    assert "missing Python dependency networkx" in message and "unreadable" not in message
    assert info.value.code == ErrorCode.INTERNAL


# ----------------------------------------------------------------------------- trajectories


@pytest.fixture(scope="module")
def sim():
    from conftest import WORLDS

    from pr2_assembly.simulation import Simulation

    return Simulation(load_task(WORLDS / "three_blocks"))


def _pan_trajectory(sim, times, swing_rad: float = 0.3):
    """The right arm from where it is, its shoulder pan swung by ``swing_rad`` over ``times`` (N,) s."""
    from pr2_assembly.robot.robot_model import arm_joint_names

    names = arm_joint_names("right")
    q = np.repeat([[sim.joint_positions()[n] for n in names]], len(times), axis=0)
    q[:, 0] -= np.linspace(0.0, swing_rad, len(times))
    return SimpleNamespace(joint_names=names, times=np.asarray(times, float), positions=q, velocities=None)


def test_a_1e5_s_goal_is_refused_before_anything_is_sampled(sim):
    steps = sim.steps
    tracemalloc.start()
    refused = r"lasts 100000\.0 s, more than .*max_trajectory_duration_s"
    with pytest.raises(RequestError, match=refused) as info:
        sim.execute(_pan_trajectory(sim, [0.0, 1e5]))
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert info.value.code == ErrorCode.LIMIT_VIOLATION and sim.steps == steps
    assert peak < 1e6  # the samples at 1 ms would have been 1e8 x 14 floats (11 GB)


def test_too_many_points_are_refused_naming_the_limit(sim):
    limit = sim.settings.max_trajectory_points
    with pytest.raises(RequestError, match=rf"{limit + 1:,} points, more than .*max_trajectory_points"):
        sim.execute(_pan_trajectory(sim, np.linspace(0.0, 5.0, limit + 1)))


def test_a_long_allowed_goal_runs_in_constant_memory(sim):
    """12 s at 1 ms: sampled whole, targets and feed were 2 x 12,001 x 14 floats (2.7 MB)."""
    tracemalloc.start()
    result = sim.execute(_pan_trajectory(sim, [0.0, 12.0]))
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert result.success and result.duration_s == pytest.approx(12.0)
    assert result.max_tracking_error_rad < 0.01
    assert peak < 1.5e6, peak


def test_chunked_targets_are_the_whole_grid(sim):
    from pr2_assembly.simulation.sim_trajectory import CHUNK_STEPS, Targets, check_for, sample_plan

    plan = check_for(sim, _pan_trajectory(sim, [0.4, 1.3, 2.5]))  # starts later than t = 0
    hold = sim.robot.hold
    whole = sample_plan(plan, hold[plan.index], sim.settings.step_s)
    chunks = list(Targets([plan], hold, sim.settings.step_s).chunks())
    assert len(chunks) == 3 and all(len(b) == CHUNK_STEPS + 1 for _k, b in chunks[:2])
    rows = np.vstack([chunks[0][1]] + [b[1:] for _k, b in chunks[1:]])
    np.testing.assert_allclose(rows[:, plan.index], whole, atol=1e-12)
    others = np.setdiff1d(np.arange(14), plan.index)
    assert np.all(rows[:, others] == hold[others])


# ----------------------------------------------------------------------------- service requests


def test_an_oversized_request_is_refused_and_long_messages_are_cut():
    from geometry_msgs.msg import Pose
    from pr2_assembly.msg import PartPath
    from pr2_assembly.srv import PlanArmMotionRequest, PlanTaskRequest, PlanTaskResponse

    from pr2_assembly.ros import responses

    calls = []

    @responses.service_handler(PlanTaskResponse)
    def plan_task(request):
        calls.append(request)
        raise RequestError(f"task folder {request.task_dir!r} not found")

    huge = plan_task(PlanTaskRequest(task_dir="x" * 1_000_000, method="verified"))
    assert not huge.success and not calls and huge.error_code == ErrorCode.INVALID_INPUT
    assert huge.message == "task_dir: 1,000,000 characters, more than 4,096"
    long = plan_task(PlanTaskRequest(task_dir="y" * 4000, method="verified"))
    assert calls and len(long.message) == responses.MAX_MESSAGE_CHARS
    full = f"task folder {'y' * 4000!r} not found"
    assert long.message.endswith(f"... ({len(full):,} characters)") and long.message.startswith(full[:400])

    too_many = PlanArmMotionRequest(paths=[PartPath(poses=[Pose()] * (responses.MAX_LIST_ITEMS + 1))])
    with pytest.raises(RequestError, match=r"^paths\[0\]\.poses: 100,001 items, more than 100,000$"):
        responses.check_request_size(too_many)
    responses.check_request_size(PlanArmMotionRequest(paths=[PartPath(poses=[Pose()] * 100)]))


# ----------------------------------------------------------------------------- call budgets


class FakeClock:
    """``work_clock.units`` stand-in: each planned step takes ``step_s`` more work seconds."""

    def __init__(self, step_s: float):
        from pr2_assembly.model import work_clock

        self.extra, self.step_s, self.real = 0, work_clock.units_for(step_s), work_clock.units

    def __call__(self) -> int:
        return self.real() + self.extra

    def timed(self, fn):
        def run(*args, **kwargs):
            result = fn(*args, **kwargs)
            self.extra += self.step_s
            return result

        return run


@pytest.fixture(scope="module")
def three_blocks_plan():
    from conftest import WORLDS

    from pr2_assembly.object_planning import object_planner
    from pr2_assembly.task_planning import task_planner

    task = load_task(WORLDS / "three_blocks")
    steps = task_planner.plan(task).steps
    return task, steps, object_planner.plan(task, steps, seed=3, time_budget_s=20.0)


def test_no_object_step_starts_once_the_budget_is_spent(three_blocks_plan, monkeypatch):
    from pr2_assembly.object_planning import object_planner

    task, steps, _ = three_blocks_plan
    clock = FakeClock(step_s=3.0)
    monkeypatch.setattr(object_planner.work_clock, "units", clock)
    monkeypatch.setattr(object_planner, "_plan_step", clock.timed(object_planner._plan_step))
    result = object_planner.plan(task, steps, time_budget_s=5.0, seed=3)
    assert not result.success and result.error_code == ErrorCode.TIMEOUT
    assert len(result.paths) == 2 and result.failed_part == steps[2].part
    assert result.message == f"{steps[2].part}: the time budget of 5.00 s was spent before step 3/3"


def test_no_arm_step_starts_once_the_call_budget_is_spent(three_blocks_plan, monkeypatch):
    from pr2_assembly.arm_planning import arm_planner

    task, steps, objects = three_blocks_plan
    assert objects.success, objects.message
    clock = FakeClock(step_s=100.0)
    monkeypatch.setattr(arm_planner.work_clock, "units", clock)
    monkeypatch.setattr(arm_planner, "plan_step", clock.timed(arm_planner.plan_step))
    result = arm_planner.plan(task, steps, objects.paths, seed=3, call_budget_s=150.0)
    assert not result.success and result.error_code == ErrorCode.TIMEOUT
    assert len(result.motions) == 2 and result.failed_part == steps[2].part
    assert "step 3/3): the call's time budget of 150 s was spent" in result.message
