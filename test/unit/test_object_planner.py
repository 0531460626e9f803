"""Object planning: every world's parts get paths that this test re-checks with its own FCL calls."""

from __future__ import annotations

import dataclasses
import math

import fcl
import numpy as np
import pytest
from conftest import FIXED_BASE_WORLD_NAMES, WORLDS

from pr2_assembly import task_planning
from pr2_assembly.bench.bench_object import simple_steps, summary_line
from pr2_assembly.model import Obstacle, load_task, msl_format
from pr2_assembly.model.errors import ErrorCode, RequestError
from pr2_assembly.model.geometry import interpolate, pose_error, translation
from pr2_assembly.model.plan_types import PartPath, Step
from pr2_assembly.model.shapes import boxes_mesh, decompose
from pr2_assembly.object_planning import object_lines, object_planner, scale, se3_planning
from pr2_assembly.robot.gripper import gripper_poses_in_torso
from pr2_assembly.robot.kinematics import ArmKinematics
from pr2_assembly.robot.robot_model import home

PENETRATION_TOLERANCE_M = 5e-4  # resting contact and 0.5 mm hole clearances are not collisions
SEGMENT_SAMPLE_M = 0.002


def fcl_pieces(mesh, padding: float):
    """(CollisionObject, local 4x4) per piece of ``mesh``, grown by ``padding`` (boxes exactly,
    mesh pieces along their vertex normals).

    An open CAD mesh (a board exported without a face) is checked as the solid it bounds, its
    holes closed, so that its boxes can shrink by the tolerance like every other box.
    """
    out = []
    if not mesh.is_watertight:
        mesh = mesh.copy()
        mesh.fill_holes()
    for piece in decompose(mesh):
        if piece.kind == "box":
            geometry = fcl.Box(*(piece.extents + 2.0 * padding))
        else:
            # a mesh piece (chamfered, round) is eroded by the same amount: every vertex moved
            # along its normal, so a touching contact at the goal is not a collision
            vertices = np.asarray(piece.mesh.vertices) + padding * np.asarray(piece.mesh.vertex_normals)
            geometry = fcl.BVHModel()
            geometry.beginModel(len(vertices), len(piece.mesh.faces))
            geometry.addSubModel(vertices, np.asarray(piece.mesh.faces))
            geometry.endModel()
        out.append((fcl.CollisionObject(geometry, fcl.Transform()), piece.pose))
    return out


def place(pieces, pose):
    for obj, local in pieces:
        world = pose @ local
        obj.setTransform(fcl.Transform(world[:3, :3], world[:3, 3]))
    return [obj for obj, _ in pieces]


class OwnChecker:
    """The moving part against obstacles and the other parts at ``poses``, pair by pair."""

    def __init__(self, task, moving: str, poses: dict):
        self.static = [o for ob in task.obstacles for o in place(fcl_pieces(ob.mesh, 0.0), ob.pose)]
        for part in task.parts:
            if part.name != moving:
                self.static += place(fcl_pieces(part.mesh, 0.0), poses[part.name])
        self.moving = fcl_pieces(task.part(moving).mesh, -PENETRATION_TOLERANCE_M)
        self.radius = float(np.max(np.linalg.norm(task.part(moving).mesh.vertices, axis=1)))
        self.request = fcl.CollisionRequest()

    def free(self, pose) -> bool:
        for obj in place(self.moving, pose):
            for other in self.static:
                if fcl.collide(obj, other, self.request, fcl.CollisionResult()):
                    return False
        return True

    def segment_free(self, a, b) -> bool:
        dpos, drot = pose_error(a, b)
        n = max(1, math.ceil((dpos + self.radius * drot) / SEGMENT_SAMPLE_M))
        return all(self.free(p) for p in interpolate(a, b, np.arange(1, n + 1) / n))


@pytest.fixture(scope="module")
def world_plans():
    """{world: (task, steps, plan)} for every world, seed 0, default planner, a budget that a
    loaded machine needs (it bounds the whole call; the bookshelf takes ~2 s unloaded)."""
    from pr2_assembly.task_planning import plan as plan_order

    out = {}
    for name in FIXED_BASE_WORLD_NAMES:
        task = load_task(WORLDS / name)
        # The kit's order is the task planner's: simple_steps' bottom-up name order puts the
        # drawer box's back and front before its sides, which then have no straight way in.
        steps = list(plan_order(task).steps) if name.startswith("kit_") else simple_steps(task)
        out[name] = (task, steps, object_planner.plan(task, steps, seed=0, time_budget_s=20.0))
    return out


def assert_paths_recheck(task, steps, result):
    """Every waypoint and every segment of every path is free, by this file's own FCL calls."""
    assert result.success, result.message
    assert result.error_code == ErrorCode.SUCCESS and len(result.paths) == len(steps)
    poses = {p.name: p.initial for p in task.parts}
    for step, path in zip(steps, result.paths):
        assert path.part == step.part and path.poses.shape[1:] == (4, 4)
        assert np.allclose(path.poses[0], step.start) and np.allclose(path.poses[-1], step.target)
        checker = OwnChecker(task, step.part, poses)
        assert not checker.free(translation(0, 0, -0.01) @ step.start)  # the checker sees the support
        assert all(checker.free(p) for p in path.poses), f"{step.part}: a waypoint collides"
        for i in range(len(path.poses) - 1):
            assert checker.segment_free(path.poses[i], path.poses[i + 1]), f"{step.part}: segment {i}"
        poses[step.part] = step.target


@pytest.mark.parametrize("name", FIXED_BASE_WORLD_NAMES)
def test_every_world_gets_paths_that_pass_an_independent_recheck(world_plans, name):
    assert_paths_recheck(*world_plans[name])


def test_the_task_planners_bookshelf_order_plans_too():
    """The task planner puts the top on before the shelves, which then slide into a closed frame."""
    task = load_task(WORLDS / "bookshelf")
    task_plan = task_planning.plan(task)
    assert task_plan.success, task_plan.message
    result = object_planner.plan(task, task_plan.steps, seed=2, time_budget_s=20.0)
    assert_paths_recheck(task, task_plan.steps, result)
    carried = [(path, part["carrier"]) for path, part in zip(result.paths, result.stats["parts"])]
    assert sum(bool(c) for _, c in carried) >= 4  # a step may run out of its share of the budget
    for path, carrier in carried:
        if carrier:
            assert_arm_follows(task, path, carrier)


def assert_arm_follows(task, path, carrier: str):
    """IK along the whole path with the arm planner's joint-step bound, from a first solution."""
    side, name = carrier.split("/")
    grasp = next(g for g in task.part(path.part).grasps if g.name == name)
    kin = ArmKinematics(side)
    targets = gripper_poses_in_torso(task, path.poses, grasp)
    starts = [kin.ik(targets[0], seed) for seed in (home(side), kin.mid)]
    for start in (r.q for r in starts if r.success):
        q = start
        for target in targets[1:]:
            result = kin.ik(target, q, max_joint_step=0.25)
            if not result.success:
                break
            q = result.q
        else:
            return
    raise AssertionError(f"{path.part}: the {side} arm cannot follow the path with {name}")


def test_planning_without_the_arms_ignores_their_reach():
    """carry=False is the plain object planner; carry=True names the grasp/arm each path is for."""
    task = load_task(WORLDS / "bookshelf")
    steps = [s for s in simple_steps(task) if s.part in ("side_left", "side_right")]
    result = object_planner.plan(task, steps, seed=0, carry=False)
    assert result.success and all(p["carrier"] == "" for p in result.stats["parts"])
    carried = object_planner.plan(task, steps, seed=0)
    assert [p["carrier"] for p in carried.stats["parts"]] == ["left/top_edge", "right/top_edge"]


@pytest.mark.parametrize("name", FIXED_BASE_WORLD_NAMES)
def test_paths_are_dense_and_report_length_against_the_straight_line(world_plans, name):
    _, steps, result = world_plans[name]
    assert result.success, result.message  # else the loop below checks only the paths found
    for k, (step, path) in enumerate(zip(steps, result.paths)):
        for a, b in zip(path.poses[:-1], path.poses[1:]):
            dpos, drot = pose_error(a, b)
            assert dpos <= 0.01 + 1e-9 and drot <= math.radians(2) + 1e-9
        straight, turn = pose_error(step.start, step.target)
        assert path.straight_length_m == pytest.approx(straight)
        assert path.straight_rotation_rad == pytest.approx(turn)
        assert path.length_m >= straight - 1e-9 and path.rotation_rad >= turn - 1e-6
        steps_m = np.linalg.norm(np.diff(path.poses[:, :3, 3], axis=0), axis=1)
        assert path.length_m == pytest.approx(np.sum(steps_m))
        # Kept within the arms' reach, a part may have to turn more than the straight line does;
        # a joint-space bridge ("repaired") turns it as the arm re-configures.
        part = result.stats["parts"][k]
        extra = {"": 10, "se3": 360}.get(part["transfer"] if part["carrier"] else "", math.inf)
        assert path.rotation_rad <= turn + math.radians(extra), f"{step.part}: needless rotation"
    assert result.stats["validity_checks"] > 0 and result.stats["checks_per_s"] > 0


def _straight_along(poses, direction) -> float:
    """Length of a straight, rotation-free motion of ``poses`` along ``direction`` (asserted)."""
    offsets = poses[:, :3, 3] - poses[0, :3, 3]
    along = offsets @ direction
    assert np.allclose(offsets, np.outer(along, direction), atol=1e-9)
    assert all(pose_error(poses[0], p)[1] < 1e-9 for p in poses)
    assert np.all(np.diff(along) >= -1e-12)
    return float(along[-1])


def _insert_shape(poses, approach) -> tuple[float, float]:
    """(straight length along ``approach``, set-down height) of an insert phase (asserted).

    A sideways insert ends a few millimetres above the target and sets the part straight down.
    """
    if abs(approach[2]) > 0.7:
        return _straight_along(poses, approach), 0.0
    above = np.all(np.abs(poses[:, :2, 3] - poses[-1, :2, 3]) < 1e-9, axis=1)
    k = int(np.argmax(above))  # the first pose straight above the target ends the slide
    assert np.all(above[k:]) and all(pose_error(p, poses[-1])[1] < 1e-9 for p in poses[k:])
    assert np.all(np.diff(poses[k:, 2, 3]) <= 1e-12)
    return _straight_along(poses[: k + 1], approach), float(poses[k, 2, 3] - poses[-1, 2, 3])


@pytest.mark.parametrize("name", ["table", "bookshelf"])
def test_path_shape_is_lift_transfer_straight_insert(world_plans, name):
    _, steps, result = world_plans[name]
    heights = {}
    for step, path in zip(steps, result.paths):
        phases = np.array(path.phases)
        assert phases[0] == "depart" and phases[-1] == "insert" and "transfer" in phases
        assert list(phases) == sorted(phases, key=["depart", "transfer", "insert"].index)
        lift = _straight_along(path.poses[phases == "depart"], np.asarray(step.depart))
        insert, heights[step.part] = _insert_shape(path.poses[phases == "insert"], np.asarray(step.approach))
        assert lift >= object_planner.MIN_DEPART_M - 1e-9 and insert >= object_planner.MIN_INSERT_M - 1e-9
        assert 0.0 <= heights[step.part] <= max(scale.HOVER_M) + 1e-9
    if name == "bookshelf":  # shelves slide in above their ledges; nothing else inserts sideways
        approaches = {s.part: tuple(np.round(s.approach, 6)) for s in steps}
        assert approaches["shelf_1"] == (1.0, 0.0, 0.0) and approaches["side_left"] == (0.0, 0.0, -1.0)
        assert heights["shelf_1"] == pytest.approx(max(scale.HOVER_M))
        assert heights["side_left"] == 0.0


def test_a_doweled_panel_is_set_down_short_of_its_goal_and_slid_in():
    """The drawer box's sides slide their dowels into the back's holes and the front onto them:
    standing on the table, they cannot hover over their goals, and backing out along the table
    used to run to its front edge (35 cm); each comes straight down a few millimetres short of
    its goal and slides the rest, over the table all the way."""
    from pr2_assembly.object_planning.part_probe import Scene, StepProbes
    from pr2_assembly.task_planning import plan as plan_order

    task = load_task(WORLDS / "kit_drawer_box")
    scene, poses = Scene(task), {p.name: p.initial for p in task.parts}
    table_front = next(o for o in task.obstacles if o.name == "work_table")
    table_x = float(table_front.mesh.bounds[0][0] + table_front.pose[0, 3])
    sideways = 0
    for step in plan_order(task).steps:
        probes = StepProbes.build(scene, poses, step.part, (0.005, 3e-4, 0.02))
        lines = object_lines.plan_lines(probes, step.start, step.target, step.depart, step.approach)
        poses[step.part] = step.target
        approach = np.asarray(step.approach)
        if abs(approach[2]) > 0.7:
            continue
        sideways += 1
        short = lines.target[:3, 3] - lines.hover[:3, 3]
        assert 0.0 < short @ approach <= 0.02 and np.allclose(short, (short @ approach) * approach)
        drop = lines.pre_insert[:3, 3] - lines.hover[:3, 3]
        assert drop[2] >= scale.MIN_INSERT_M - 1e-9 and np.allclose(drop[:2], 0.0)
        mesh = task.part(step.part).mesh
        for pose in lines.insert():  # the part stays over the table: nothing to catch its edge
            assert (mesh.vertices @ pose[:3, :3].T + pose[:3, 3])[:, 0].min() > table_x
        assert all(probes.contact.free(pose) for pose in lines.insert())
    assert sideways == 3  # both sides and the front


def test_same_seed_gives_the_same_path():
    task = load_task(WORLDS / "table")
    steps = simple_steps(task)
    first, second = (object_planner.plan(task, steps, seed=7) for _ in range(2))
    assert first.success and second.success
    for a, b in zip(first.paths, second.paths):
        assert a.phases == b.phases and np.array_equal(a.poses, b.poses)


def _with_cage(task, inner_height: float):
    """``task`` with a closed box of 1 cm walls around block_a's goal (2 cm room on each side)."""
    goal = task.part("block_a").goal[:3, 3]
    bottom, half, wall = goal[2] - 0.025, 0.045, 0.01
    top = bottom + inner_height
    boxes = [((2 * half + 2 * wall, 2 * half + 2 * wall, wall), (0, 0, top + wall / 2))]
    for sx, sy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        size = (wall, 2 * half, inner_height) if sx else (2 * half + 2 * wall, wall, inner_height)
        boxes.append((size, (sx * (half + wall / 2), sy * (half + wall / 2), bottom + inner_height / 2)))
    cage = Obstacle("cage", boxes_mesh(boxes), "cage.stl", translation(goal[0], goal[1], 0.0))
    return dataclasses.replace(task, obstacles=(*task.obstacles, cage))


def test_enclosed_goal_fails_clearly():
    task = _with_cage(load_task(WORLDS / "three_blocks"), inner_height=0.06)
    result = object_planner.plan(task, simple_steps(load_task(WORLDS / "three_blocks")), time_budget_s=1.0)
    assert not result.success and result.failed_part == "block_a" and result.paths == ()
    assert result.error_code == ErrorCode.NO_PATH
    assert result.message.startswith("block_a:") and "cage" in result.message


def test_goal_reachable_only_from_an_enclosure_times_out_within_the_budget():
    task = _with_cage(load_task(WORLDS / "three_blocks"), inner_height=0.20)
    steps = simple_steps(load_task(WORLDS / "three_blocks"))
    result = object_planner.plan(task, steps, time_budget_s=0.3)
    assert not result.success and result.failed_part == "block_a"
    assert result.error_code == ErrorCode.TIMEOUT and "within" in result.message
    assert result.planning_time_s < 2.0  # stops near the budget (loose: the machine is shared)


def _block_step(task, **changes) -> Step:
    part = task.part("block_a")
    fields = {
        "start": part.initial,
        "target": part.goal,
        "depart": np.array([0.0, 0, 1]),
        "approach": np.array([0.0, 0, -1]),
    }
    fields.update(changes)
    return Step("block_a", "build", **fields)


@pytest.mark.parametrize(
    "where, z, code, words",
    [
        ("target", 0.60, ErrorCode.GOAL_IN_COLLISION, "work_table"),
        ("start", 0.59, ErrorCode.START_IN_COLLISION, "work_table"),
        ("target", 1.70, ErrorCode.OUT_OF_BOUNDS, "outside the workspace"),
    ],
)
def test_bad_endpoints_fail_with_a_code_naming_the_part(where, z, code, words):
    task = load_task(WORLDS / "three_blocks")
    pose = task.part("block_a").goal.copy() if where == "target" else task.part("block_a").initial.copy()
    pose[2, 3] = z
    result = object_planner.plan(task, [_block_step(task, **{where: pose})])
    assert not result.success and result.error_code == code and result.failed_part == "block_a"
    assert result.message.startswith("block_a:") and words in result.message


def test_unknown_planner_and_bad_settings_raise_request_error():
    task = load_task(WORLDS / "three_blocks")
    with pytest.raises(RequestError, match="RRTConnect"):
        object_planner.plan(task, [_block_step(task)], planner="MSL-RRTExtExt")
    with pytest.raises(RequestError):
        object_planner.plan(task, [_block_step(task)], time_budget_s=0.0)


@pytest.mark.parametrize("planner", se3_planning.PLANNERS)
def test_every_planner_by_name_plans_a_block(planner):
    task = load_task(WORLDS / "three_blocks")
    poses = {p.name: p.initial for p in task.parts}
    # 10 s of wall time: each planner stops at its first path (well under 1 s idle), but with three
    # runs on the two cores LBKPIECE1's transfer was left 0.15 s of a 3 s budget
    path = object_planner.plan_step(
        task, _block_step(task), poses, planner=planner, time_budget_s=10.0, seed=1
    )
    assert isinstance(path, PartPath), path.message
    assert path.planner == planner and np.allclose(path.poses[-1], task.part("block_a").goal)


def test_msl_format_folder_loads_and_plans(tmp_path):
    msl_format.write_folder(load_task(WORLDS / "three_blocks"), tmp_path / "msl")
    task = load_task(tmp_path / "msl")
    # no listed grasps: proposing and verifying them takes ~6 s, and the budget bounds the call
    result = object_planner.plan(task, simple_steps(task), seed=2, time_budget_s=20.0)
    assert result.success, result.message
    assert [p.part for p in result.paths] == ["part0", "part1", "part2"]


def test_a_thin_leg_cannot_pass_through_a_board_between_two_checks():
    """A 2 cm leg and a 1.5 cm wall across the whole workspace, no margin: no path may exist."""
    leg = fcl_pieces(boxes_mesh([((0.02, 0.02, 0.16), (0, 0, 0))]), 0.0)[0][0]
    wall = fcl.CollisionObject(fcl.Box(0.015, 4.0, 4.0), fcl.Transform(np.eye(3), np.array([0.5, 0.0, 1.0])))
    request = fcl.CollisionRequest()

    def valid(rotation, position):
        leg.setTransform(fcl.Transform(rotation, position))
        return not fcl.collide(leg, wall, request, fcl.CollisionResult())

    bounds = (np.array([-0.2, -1.0, 0.0]), np.array([1.2, 1.0, 1.6]))
    fraction = se3_planning.resolution_fraction(*bounds, object_planner.CHECK_STEP_M, 0.081)
    result = se3_planning.plan_transfer(
        valid,
        translation(0.3, 0, 0.8),
        translation(0.7, 0, 0.8),
        bounds,
        time_budget_s=0.3,
        fraction=fraction,
    )
    assert not result.solved and result.checks > 1000
    coarse = se3_planning.plan_transfer(  # the control: 10 cm between checks tunnels through
        valid,
        translation(0.3, 0, 0.8),
        translation(0.7, 0, 0.8),
        bounds,
        time_budget_s=0.3,
        fraction=10 * fraction,
    )
    assert coarse.solved


def test_summary_line_format():
    rows = [
        {"planner": "RRTConnect", "runs": 20, "success": 20, "median_s": 0.4, "checks": 6000, "ompl_s": 0.1},
        {"planner": "RRTConnect", "runs": 20, "success": 19, "median_s": 0.9, "checks": 4000, "ompl_s": 0.1},
        {"planner": "RRT", "runs": 20, "success": 1, "median_s": 9.0, "checks": 1, "ompl_s": 1.0},
    ]
    assert summary_line(rows) == "object: worlds=2 success=39/40 median_s=0.900 checks_per_s=50000"


def test_enclosing_box_precheck_changes_no_answer():
    """A part of several pieces is first checked as one enclosing box; the answers stay exact."""
    from pr2_assembly.object_planning.part_probe import Scene, StepProbes

    task = load_task(WORLDS / "bookshelf")
    scene = Scene(task)
    poses = {p.name: p.goal for p in task.parts}  # the assembled shelf: a crowded scene
    probes = StepProbes.build(scene, poses, "top", (0.005, 3e-4, 0.02))
    probe = probes.contact  # fitted onto the sides' tenons at its goal, the board touches nothing
    assert probe.hull is not None and len(probe.pieces) > 1
    rng = np.random.default_rng(7)
    goal, answers, box_decided = task.part("top").goal, [], 0
    for k in range(1500):
        pose = goal.copy()
        if k % 2:  # anywhere around the shelf, any orientation
            pose[:3, :3] = se3_planning.quat_matrix(*(q := rng.normal(size=4)) / np.linalg.norm(q))
            pose[:3, 3] += rng.uniform(-0.25, 0.25, size=3)
        else:  # lifted off its goal by up to 3 cm: the notches still straddle the tenons
            pose[2, 3] += rng.uniform(0.0, 0.03)
        with_hull = probe.free(pose)
        hull, probe.hull = probe.hull, None
        answers.append((with_hull, probe.free(pose)))
        probe.hull = hull
        box_decided += _box_free(probe, pose)
    assert all(a == b for a, b in answers)
    free = sum(a for a, _ in answers)
    assert 0 < box_decided < free < len(answers)  # the box answers some free poses, pieces others


def _box_free(probe, pose) -> bool:
    """True when the enclosing box alone is free at ``pose`` (the pre-check decides)."""
    obj, (rotation, centre) = probe.hull
    obj.setTransform(fcl.Transform(pose[:3, :3] @ rotation, pose[:3, :3] @ centre + pose[:3, 3]))
    hit = [False]

    def first_contact(o1, o2, flag):
        flag[0] = flag[0] or fcl.collide(o1, o2, fcl.CollisionRequest(), fcl.CollisionResult()) > 0
        return flag[0]

    probe.manager.collide(obj, hit, first_contact)
    return not hit[0]


def test_decomposition_is_memoized_by_content():
    mesh = boxes_mesh([((0.1, 0.2, 0.3), (0.0, 0.0, 0.0)), ((0.05, 0.05, 0.05), (0.3, 0.0, 0.0))])
    first, again = decompose(mesh), decompose(mesh.copy())
    assert len(first) == 2 and [p.kind for p in first] == ["box", "box"]
    assert all(a is b for a, b in zip(first, again))  # same content: the cached pieces
    first.pop()  # callers get their own list
    assert len(decompose(mesh)) == 2
    moved = mesh.copy()
    moved.apply_translation((1.0, 0.0, 0.0))
    assert not np.allclose(decompose(moved)[0].pose, again[0].pose)


@pytest.mark.xfail(
    strict=True,
    reason="with the PR2's real-size forearm and elbow (issue 17) every right/top_x start of this "
    "leg meets the standing top board: the start hand-over needs another case",
)
def test_carry_check_passes_a_colliding_start_to_the_next_first_solution():
    """The table's first leg: the arm planner's first IK start puts the forearm into the standing
    top board, the next one is free; the check must take it as the arm planner does."""
    from pr2_assembly.task_planning import task_planner

    task = load_task(WORLDS / "table")
    first = task_planner.plan(task).steps[0]
    assert first.part == "leg_far_right"
    plan = object_planner.plan(task, [first], seed=0)
    assert plan.success, plan.message
    assert plan.stats["parts"][0]["carrier"] == "right/top_x"
    assert plan.stats["unverified_paths"] == 0


def test_the_measured_recheck_reuses_its_body_with_the_same_answers():
    """The contact probe's exact re-check keeps one body and moves it: its answers at poses
    around the goal are those of a probe built afresh for every pose."""
    from pr2_assembly.object_planning.part_probe import Scene, StepProbes

    task = load_task(WORLDS / "kit_stool")
    scene = Scene(task)
    poses = {p.name: p.goal for p in task.parts}
    paddings = (0.005, 3e-4, 0.02)
    kept = StepProbes.build(scene, poses, "leg_1", paddings).contact
    assert kept.measured is not None
    rng = np.random.default_rng(3)
    goal, answers = task.part("leg_1").goal, []
    for _ in range(40):
        pose = goal.copy()
        pose[:3, 3] += rng.uniform(-0.004, 0.004, size=3)  # in and out of the socket's contact
        fresh = StepProbes.build(scene, poses, "leg_1", paddings).contact
        answers.append((kept.free(pose), fresh.free(pose)))
    assert all(a == b for a, b in answers)
    assert {a for a, _ in answers} == {True, False}  # both verdicts were met
    assert kept._measuring is not None  # and the re-check ran
