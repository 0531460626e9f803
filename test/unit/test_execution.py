"""Execution in simulation: the planner's models cover the simulator's, and the table assembles.

The planner's arm shapes contain the simulator's link geoms (with the padding to spare) and see
every obstacle those geoms touch; the planner samples trajectories as the simulator plays them;
its grasp patch and load model are the simulator's, and a carry that would overload its grasp is
slowed or refused; the table assembles on seeds that failed in execution before the planner
checked the simulator's geometry.
"""

from pathlib import Path

import fcl
import numpy as np
import ode
import pytest

from pr2_assembly.arm_planning import arm_verify, grasp_load
from pr2_assembly.arm_planning.arm_paths import ArmContext
from pr2_assembly.arm_planning.arm_verify import carry_load
from pr2_assembly.arm_planning.grasp_choice import Candidate
from pr2_assembly.arm_planning.timing import hermite_between, sample_uniform, time_parameterize
from pr2_assembly.model import load_task
from pr2_assembly.model.errors import ErrorCode
from pr2_assembly.model.frames import ARMS
from pr2_assembly.model.geometry import translation
from pr2_assembly.model.shapes import box_mesh
from pr2_assembly.pipeline import InProcessBackend, Settings, assemble
from pr2_assembly.robot import arm_collision as ac
from pr2_assembly.robot import link_shapes as link_geometry
from pr2_assembly.robot.gripper import gripper_poses_in_torso, open_width, torso_pose
from pr2_assembly.robot.kinematics import ArmKinematics
from pr2_assembly.robot.robot_model import home
from pr2_assembly.simulation import sim_grasp
from pr2_assembly.simulation import sim_robot as sr
from pr2_assembly.simulation.sim_trajectory import Plan, sample_plan
from pr2_assembly.simulation.simulation import Simulation

WORLDS = Path(__file__).resolve().parents[2] / "worlds"
KIN = {side: ArmKinematics(side) for side in ARMS}
GAPS = (0.0, 0.035, 0.09)


@pytest.fixture(scope="module")
def robot():
    """A simulated PR2 (base at the origin, torso at 0.2 m) and a planner checker on an empty scene."""
    world, space = ode.World(), ode.SimpleSpace()
    sim = sr.SimRobot(world, space, np.eye(4), 0.2)
    checker = ac.ArmCollisionChecker([], [], sim.static_poses["torso_lift_link"], np.eye(4))
    return sim, checker


def random_configurations(rng, count: int):
    for _ in range(count):
        yield {
            s: rng.uniform(np.maximum(KIN[s].lower, -np.pi), np.minimum(KIN[s].upper, np.pi)) for s in ARMS
        }


def geom_points(geom, rng, count: int = 40) -> np.ndarray:
    """Corners / rims and random interior points of an ODE box, cylinder or sphere, world frame (N, 3)."""
    if isinstance(geom, ode.GeomBox):
        half = np.asarray(geom.getLengths()) / 2.0
        signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
        local = np.vstack([signs * half, rng.uniform(-half, half, (count, 3))])
    elif isinstance(geom, ode.GeomCylinder):
        radius, length = geom.getParams()
        angle = np.linspace(0.0, 2.0 * np.pi, 24, endpoint=False)
        rims = [np.c_[radius * np.cos(angle), radius * np.sin(angle), np.full(24, z)] for z in (-1, 1)]
        local = np.vstack(rims) * [1.0, 1.0, length / 2.0]
    else:
        direction = rng.normal(size=(count, 3))
        local = geom.getRadius() * direction / np.linalg.norm(direction, axis=1, keepdims=True)
    rotation = np.reshape(geom.getRotation(), (3, 3))
    return local @ rotation.T + np.asarray(geom.getPosition())


def depth_inside(obj: fcl.CollisionObject, geometry, points: np.ndarray) -> np.ndarray:
    """How deep (m) each point (N, 3) lies inside an FCL box / cylinder / sphere (< 0: outside)."""
    local = (points - obj.getTranslation()) @ obj.getRotation()
    if isinstance(geometry, fcl.Box):
        return np.min(np.asarray(geometry.side) / 2.0 - np.abs(local), axis=1)
    if isinstance(geometry, fcl.Cylinder):
        radial = geometry.radius - np.hypot(local[:, 0], local[:, 1])
        return np.minimum(radial, geometry.lz / 2.0 - np.abs(local[:, 2]))
    return geometry.radius - np.linalg.norm(local, axis=1)


def test_planner_arm_shapes_contain_the_simulator_geoms_with_the_padding(robot):
    sim, checker = robot
    rng = np.random.default_rng(7)
    for q in random_configurations(rng, 6):
        for gap in GAPS:
            for side in ARMS:
                sim.arms[side].teleport(q[side], gap)
                checker.arms[side].place(q[side], gap)
                shapes = checker.arms[side].padded
                for body in sim.arms[side].bodies:
                    for geom in body.geoms:
                        points = geom_points(geom, rng)
                        mine = [
                            (o, s)
                            for o, s in zip(shapes.objects, shapes.shapes)
                            if s.link == geom.link and not isinstance(s.geometry, fcl.BVHModel)
                        ]
                        assert mine, geom.link
                        depth = np.max([depth_inside(o, s.geometry, points) for o, s in mine], axis=0)
                        assert depth.min() >= link_geometry.padding_of(geom.link) - 1e-6, (
                            geom.link,
                            gap,
                            depth.min(),
                        )


def test_planner_body_contains_the_simulator_torso_and_base(robot):
    sim, _ = robot
    rng = np.random.default_rng(3)
    torso, base_link = sim.static_poses["torso_lift_link"], sim.static_poses["base_link"]
    padded = {
        link: link_geometry.link_shapes(link, link_geometry.BODY_PADDING_M)
        for link in link_geometry.BODY_LINKS
    }
    for geom in sim.static_geoms:
        if geom.link not in padded:
            continue
        frame = torso if geom.link == "torso_lift_link" else base_link
        points = geom_points(geom, rng)
        depth = []
        for shape in padded[geom.link]:
            pose = frame @ shape.offset
            obj = fcl.CollisionObject(shape.geometry, fcl.Transform(pose[:3, :3], pose[:3, 3]))
            depth.append(depth_inside(obj, shape.geometry, points))
        assert np.max(depth, axis=0).min() >= link_geometry.BODY_PADDING_M - 1e-6, geom.link


def test_planner_sees_every_obstacle_a_simulated_link_touches(robot):
    """A small box on a corner or rim of a simulator geom (ODE says they touch) is a collision."""
    sim, _ = robot
    torso = sim.static_poses["torso_lift_link"]
    rng = np.random.default_rng(11)
    probe_space = ode.SimpleSpace()
    size = 0.004
    tested = 0
    for q in random_configurations(rng, 6):
        gap = float(rng.choice(GAPS))
        side = str(rng.choice(ARMS))
        sim.arms[side].teleport(q[side], gap)
        for geom in (g for b in sim.arms[side].bodies for g in b.geoms):
            for centre in geom_points(geom, rng, 0)[rng.choice(8, 2, replace=False)]:
                box = ode.GeomBox(probe_space, (size, size, size))
                box.setPosition(centre.tolist())
                if not ode.collide(geom, box):
                    continue
                pose = np.eye(4)
                pose[:3, 3] = centre
                checker = ac.ArmCollisionChecker(
                    [("probe", box_mesh((size,) * 3), pose)], [], torso, np.eye(4)
                )
                assert checker.check({side: (q[side], gap)}), (geom.link, centre)
                tested += 1
    assert tested >= 100


def test_hermite_samples_are_what_the_simulator_plays():
    rng = np.random.default_rng(5)
    path = np.cumsum(rng.normal(0.0, 0.05, (25, 7)), axis=0)
    traj = time_parameterize(path, np.ones(7), 2.0 * np.ones(7))
    played = sample_plan(Plan(np.arange(7), traj.times, traj.positions, traj.velocities), path[0], 0.001)
    times, positions = sample_uniform(traj, 0.001)
    np.testing.assert_allclose(positions, played[: len(times)], atol=1e-12)
    between, segment = hermite_between(traj, 0.01)
    assert np.all(np.abs(np.diff(between, axis=0)).max(axis=1)[np.diff(segment) == 0] <= 0.01 + 1e-9)
    for x, k in zip(between, segment):  # each sample lies on the played spline of its segment
        t0, t1 = traj.times[k], traj.times[k + 1]
        near = played[int(t0 / 0.001) : int(np.ceil(t1 / 0.001)) + 1]
        assert np.min(np.abs(near - x).max(axis=1)) < 5e-3


@pytest.mark.parametrize(
    "world, part_name, grasp_name, side",
    [
        ("table", "top_board", "right_edge", "right"),
        ("table", "leg_near_right", "top_x", "right"),
        ("table", "leg_near_left", "side", "left"),
        ("three_blocks", "block_a", "top_y", "right"),
    ],
)
def test_grasp_patch_and_load_are_the_simulators(world, part_name, grasp_name, side):
    task = load_task(WORLDS / world)
    part = task.part(part_name)
    grasp = part.grasp(grasp_name)
    target = gripper_poses_in_torso(task, part.initial, grasp)
    q = KIN[side].ik(target, home(side))
    assert q.success, q.message
    sim = Simulation(task)
    sim.set_arm_positions(side, q.q)
    arm = sim.robot.arms[side]
    arm.set_gap(open_width(grasp))
    name, patch = sim_grasp.probe(arm, {part_name: sim.parts[part_name].geoms}, arm.gap)
    mine = grasp_load.contact_patch(part.mesh, grasp)
    assert name == part_name
    np.testing.assert_allclose(mine.centre, patch.centre, atol=2e-3)
    assert (mine.lx, mine.lz) == pytest.approx((patch.lx, patch.lz), abs=2e-3)
    wrench = np.random.default_rng(1).normal(size=(5, 6))
    capacity = sim_grasp.Capacity.of(grasp_load.GRIPPER_SQUEEZE_N, grasp_load.GRIPPER_FRICTION, patch)
    expected = [capacity.utilisation(w) for w in wrench]
    np.testing.assert_allclose(grasp_load.utilisation(mine, wrench), expected, rtol=0.1)


def test_accelerations_load_the_grasp():
    task = load_task(WORLDS / "table")
    part = task.part("top_board")
    grasp = part.grasp("right_edge")
    tool = part.initial @ grasp.tool_in_part
    times = np.arange(0.0, 0.5, 0.01)
    still = np.repeat(tool[None], len(times), axis=0)
    shaken = still.copy()
    shaken[:, 1, 3] += 0.05 * np.sin(2.0 * np.pi * 2.0 * times)  # +-8 m/s^2 sideways
    at_rest = grasp_load.carry_utilisation(part, grasp, times, still)
    assert at_rest == pytest.approx(grasp_load.grasp_utilisation(part, grasp, part.initial[None, :3, :3]))
    assert grasp_load.carry_utilisation(part, grasp, times, shaken) > 1.5 * at_rest


@pytest.mark.parametrize("seed", [2, 7])
def test_table_assembles_on_seeds_that_failed_in_execution(seed, monkeypatch):
    """Seeds 2 and 7 pushed the standing top board with a finger (0.8 mm planned clearance) and
    blocked the arm; with the simulator's padded geometry they assemble, each leg with one arm,
    and the planner's carry load matches the simulated grasp load. With the PR2's real-size
    forearm (6.6 cm radius, to 0.357 m) the right arm's grasps of leg_far_right beside the
    standing top board are refused on some attempts (the forearm would touch the board), so
    the run gets the default retries and that leg may go with the left arm."""
    peaks = {}
    update = sim_grasp.Grasp.update

    def recorded(grasp):
        load = update(grasp)
        peaks[grasp.part] = max(peaks.get(grasp.part, 0.0), load)
        return load

    monkeypatch.setattr(sim_grasp.Grasp, "update", recorded)
    task = load_task(WORLDS / "table")
    report = assemble(task, Settings(seed=seed), InProcessBackend(task), progress=lambda _m: None)
    assert report.success, report.message
    assert all(step.executed and not step.slipped for step in report.steps)
    for result in report.final:
        assert result["position_error_m"] <= 0.01 and result["orientation_error_rad"] <= np.radians(3.0)
        assert not result["slipped"] and not result["fell"], result["part"]
    arms = {step.part: step.arm for step in report.steps}
    assert all(arms[name] in ("right", "left") for name in arms if "leg" in name)
    motion = next(m for m in report.arm_plan.motions if m.part == "top_board")
    carry = next(s for s in motion.segments if s.kind == "carry")
    ctx = ArmContext(KIN, None, 0.25)
    predicted = carry_load(
        ctx, task.part("top_board"), {motion.arms[0]: motion.grasps[0]}, torso_pose(task), carry
    )
    assert predicted <= grasp_load.MAX_CARRY_UTILISATION
    assert predicted == pytest.approx(peaks["top_board"], rel=0.15)


def test_a_carry_that_would_overload_its_grasp_is_slowed_then_refused(monkeypatch):
    task = load_task(WORLDS / "table")
    part, torso = task.part("top_board"), torso_pose(task)
    grasp = part.grasp("right_edge")
    checker = ac.ArmCollisionChecker([], [(part.name, part.mesh, part.initial)], torso, np.eye(4))
    ctx = ArmContext(KIN, checker, 0.25)
    q = [KIN["right"].ik(gripper_poses_in_torso(task, part.initial, grasp), home("right")).q]
    for dz in np.linspace(0.01, 0.15, 15):  # a 15 cm lift
        target = gripper_poses_in_torso(task, translation(0.0, 0.0, dz) @ part.initial, grasp)
        q.append(KIN["right"].ik(target, q[-1]).q)
    cand, path = Candidate({"right": grasp}), np.array(q)
    fast = arm_verify.holdable_carry(ctx, torso, part, cand, path, (1.0, 1.0))
    fast_load = carry_load(ctx, part, {"right": grasp}, torso, fast)
    static = grasp_load.grasp_utilisation(part, grasp, part.initial[None, :3, :3])
    assert fast_load > static
    monkeypatch.setattr(arm_verify, "MAX_CARRY_UTILISATION", 0.5 * (static + fast_load))
    slowed = arm_verify.holdable_carry(ctx, torso, part, cand, path, (1.0, 1.0))
    assert slowed.duration_s > fast.duration_s
    assert carry_load(ctx, part, {"right": grasp}, torso, slowed) <= 0.5 * (static + fast_load)
    monkeypatch.setattr(arm_verify, "MAX_CARRY_UTILISATION", 0.9 * static)
    refused = arm_verify.holdable_carry(ctx, torso, part, cand, path, (1.0, 1.0))
    assert refused.code == ErrorCode.SLIPPED and "would slip" in refused.reason


def test_a_two_arm_carry_that_would_overload_its_grasps_is_slowed_then_refused(monkeypatch):
    """The long board lifted 10 cm by both arms: the played accelerations load the pads more
    than the board at rest does; a tighter limit slows the carry, one below the static load
    refuses it."""
    task = load_task(WORLDS / "long_board")
    part, torso = task.part("long_board"), torso_pose(task)
    grasps = {"right": part.grasp("edge_right"), "left": part.grasp("edge_left")}
    checker = ac.ArmCollisionChecker([], [(part.name, part.mesh, part.initial)], torso, np.eye(4))
    ctx = ArmContext(KIN, checker, 0.25)
    columns = []
    for side, grasp in grasps.items():
        q = [KIN[side].ik(gripper_poses_in_torso(task, part.initial, grasp), home(side)).q]
        for dz in np.linspace(0.01, 0.10, 10):  # higher, the elbow folds past its limit
            target = gripper_poses_in_torso(task, translation(0.0, 0.0, dz) @ part.initial, grasp)
            q.append(KIN[side].ik(target, q[-1]).q)
        columns.append(np.array(q))
    cand, path = Candidate(grasps), np.hstack(columns)
    fast = arm_verify.holdable_carry(ctx, torso, part, cand, path, (1.0, 1.0))
    fast_load = carry_load(ctx, part, grasps, torso, fast)
    static = grasp_load.pair_utilisation(part, grasps, part.initial[None, :3, :3])
    assert fast_load > static > 0.0
    monkeypatch.setattr(arm_verify, "MAX_CARRY_UTILISATION", 0.5 * (static + fast_load))
    slowed = arm_verify.holdable_carry(ctx, torso, part, cand, path, (1.0, 1.0))
    assert slowed.duration_s > fast.duration_s
    assert carry_load(ctx, part, grasps, torso, slowed) <= 0.5 * (static + fast_load)
    monkeypatch.setattr(arm_verify, "MAX_CARRY_UTILISATION", 0.9 * static)
    refused = arm_verify.holdable_carry(ctx, torso, part, cand, path, (1.0, 1.0))
    assert refused.code == ErrorCode.SLIPPED and "would slip" in refused.reason


def test_the_timed_pair_load_at_rest_is_the_static_one():
    task = load_task(WORLDS / "long_board")
    part = task.part("long_board")
    grasps = {"right": part.grasp("edge_right"), "left": part.grasp("edge_left")}
    still = np.repeat(part.initial[None], 5, axis=0)
    timed = grasp_load.pair_carry_utilisation(part, grasps, np.arange(5) * 0.01, still)
    assert timed == pytest.approx(grasp_load.pair_utilisation(part, grasps, part.initial[None, :3, :3]))


@pytest.mark.parametrize("field_name", ["position_tolerance_m", "orientation_tolerance_rad"])
@pytest.mark.parametrize("value", [0.0, -0.01, float("nan"), float("inf")])
def test_settings_refuse_a_tolerance_that_is_not_positive(field_name, value):
    from pr2_assembly.model.errors import RequestError

    with pytest.raises(RequestError, match=field_name):
        Settings(**{field_name: value})
