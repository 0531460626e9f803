"""Why no grasp of the cabinet's top works at the front row, and the placement 2 mm back where it
does (issue 27, the FurnitureBench cabinet at scale 1 on worlds/table).

The top (30 mm along the rods, 120 mm across, 57.5 mm tall) slides in along +x last. At its goal
its +x face is 1 mm from the body's end and the doors' ends over all but its upper 6 mm, its
bottom 1 mm over the table, and its ends 120 mm apart (the jaws open 88 mm): no pair of faces the
jaws could close on is free, so every proposal's gripper at the goal hits the body or a door.
Let go short and pushed home, the jaws close across its 30 mm with one finger in the gap it
leaves: the padded open fingertip reaches 30.0 mm past the face, so the release is 30 mm short
or more; at the front row (the cabinet 20 mm inside the table's edge, where the doors' grasps
work) the top let go 30 mm short has its centre of mass 4.8 mm inside the table's edge, short
of the release support's 5 mm margin. 2 mm farther back (:mod:`.assembly_positions`) every part
has its release and push, and the arm planner's checker takes the top's hold there.
"""

from __future__ import annotations

import numpy as np
import pytest
from cabinet_models import FETCHED_ONLY, PLACEMENT_XY, ROD_OUT, cabinet_goals, cabinet_on_table

from pr2_assembly.authoring import push_release
from pr2_assembly.authoring.assembly_placement import (
    DEFAULT_TOLERANCE_M,
    _Insertions,
    _reaches_goals,
    goal_bodies,
    goal_obstruction,
)
from pr2_assembly.authoring.assembly_positions import FINE_STEP_M, around, half_extent
from pr2_assembly.authoring.grasp_holds import Hold, all_proposals, holds_at
from pr2_assembly.authoring.insert_clearance import insert_hit
from pr2_assembly.authoring.reach_report import placements_tried
from pr2_assembly.authoring.release_support import MAX_TILT_RAD, SUPPORT_MARGIN_M, release_tilt
from pr2_assembly.model import load_task
from pr2_assembly.model.geometry import invert
from pr2_assembly.model.solids import solid_centre_of_mass
from pr2_assembly.model.task import Push
from pr2_assembly.robot import ArmCollisionChecker, ArmKinematics, CarriedPart
from pr2_assembly.robot.gripper import release_widths, torso_pose

pytestmark = FETCHED_ONLY
TOP, BODY = "cabinet_top", "cabinet_body"
DOORS = ("cabinet_door_left", "cabinet_door_right")
BEFORE = (BODY, *DOORS)  # the disassembly puts them in before the top
REMOVALS = {TOP: -ROD_OUT, DOORS[0]: -ROD_OUT, DOORS[1]: -ROD_OUT, BODY: np.array([0.0, 0.0, 1.0])}
TABLE_EDGE_X = 0.3501  # m: work_table's near edge


def _scene(shift):
    _, model, _, reach = cabinet_on_table()
    goals = cabinet_goals(shift)
    obstruction = goal_obstruction(model.kept, model.parts, goals, TOP, DEFAULT_TOLERANCE_M, before=BEFORE)
    bodies = goal_bodies(model.kept, model.parts, goals, TOP, DEFAULT_TOLERANCE_M, before=BEFORE)
    return model, reach, goals, obstruction, bodies


@pytest.fixture(scope="module")
def front_row():
    return _scene((0.0, 0.0))


def test_every_proposal_hits_the_parts_built_before_at_the_goal(front_row):
    model, _, goals, obstruction, _ = front_row
    proposals = all_proposals(model.parts[TOP])
    assert len(proposals) == 55
    hits = [insert_hit(Hold((("right", g),)), goals[TOP], obstruction) for g in proposals]
    assert all(hits)


def test_the_tops_fingers_need_30_mm_where_its_support_fails(front_row):
    """At the front row no release distance works: 29 mm short no hold fits its fingers between
    the top and the body's end, 30 mm short one does and the top tips off the table's edge."""
    model, reach, goals, obstruction, bodies = front_row
    top, goal = model.parts[TOP], goals[TOP]
    holds = push_release.release_holds(top, goal, holds_at(top, goal, reach.torso_inv))

    def releasing(distance):
        pose = Push(ROD_OUT, distance).release(goal)
        return [h for h in holds if push_release._releases(reach, h, pose, obstruction, reach.torsos(pose))]

    assert not releasing(0.029)
    assert [h.grasps[0][1].name for h in releasing(0.030)] == ["auto_10", "auto_10"]  # either arm
    pose = Push(ROD_OUT, 0.030).release(goal)
    inside = (pose @ np.append(solid_centre_of_mass(top.mesh), 1.0))[0] - TABLE_EDGE_X
    assert 0.0045 < inside < SUPPORT_MARGIN_M  # 4.8 mm inside the edge
    assert release_tilt(top.mesh, pose, bodies) > MAX_TILT_RAD
    assert release_tilt(top.mesh, Push(ROD_OUT, 0.029).release(goal), bodies) == 0.0


def test_the_points_around_the_front_row_put_2_mm_back_second():
    """:func:`around`: the nearest points first, x before y, the lower coordinate first; 8 mm
    forward (and 6 mm) the cabinet would stand within the surface's 15 mm margin of its edge."""
    sources, model, _, _ = cabinet_on_table()
    half = half_extent(sources, cabinet_goals())
    assert PLACEMENT_XY[0] - half[0] == pytest.approx(TABLE_EDGE_X + 0.02, abs=2e-4)  # 20 mm in
    points = around(PLACEMENT_XY, half, model.surface)
    assert points[:2] == [
        pytest.approx((PLACEMENT_XY[0] - FINE_STEP_M, 0.0)),
        pytest.approx((PLACEMENT_XY[0] + FINE_STEP_M, 0.0)),
    ]
    offsets = [np.subtract(p, PLACEMENT_XY) for p in points]
    assert len(points) == 14 and min(o[0] for o in offsets) == pytest.approx(-0.004)
    steps = [round(float(np.abs(o).max()), 6) for o in offsets]
    assert steps == sorted(steps) and max(steps) == pytest.approx(0.008)


@pytest.fixture(scope="module")
def two_mm_back():
    model, reach, goals, _, _ = _scene((FINE_STEP_M, 0.0))
    build = _Insertions(lambda: REMOVALS, {}, np.eye(3))
    pushes: dict = {}
    order = [DOORS[1], DOORS[0], TOP]
    missing = _reaches_goals(
        reach, model.kept, model.parts, goals, order, {}, pushes, build, False, frozenset(), build
    )
    return model, goals, missing, pushes


def test_2_mm_back_every_part_is_let_go_and_pushed_home(two_mm_back):
    _, _, missing, pushes = two_mm_back
    assert missing is None
    assert set(pushes) == {TOP, *DOORS}
    top = pushes[TOP]
    assert top.push.distance_m == pytest.approx(0.03)
    assert np.allclose(top.push.direction, ROD_OUT)
    assert [g.name for _, g in top.hold.grasps] == ["auto_10"]


def test_the_arm_checker_takes_the_tops_hold_at_its_release(two_mm_back):
    """Every IK solution of the hold's arm at the release is clear in the arm planner's own
    checker, the gripper closed to the grasp's width with the top carried and opened to each
    release width (the doors and the body at their goals)."""
    model, goals, _, pushes = two_mm_back
    choice = pushes[TOP]
    release = choice.push.release(goals[TOP])
    scene = load_task("worlds/table")
    torso = torso_pose(scene)
    parts = [(n, model.parts[n].mesh, goals[n]) for n in model.parts if n != TOP]
    parts.append((TOP, model.parts[TOP].mesh, release))
    checker = ArmCollisionChecker(
        [(o.name, o.mesh, o.pose) for o in model.kept], parts, torso, scene.robot.base_pose
    )
    ((side, grasp),) = choice.hold.grasps
    solutions = ArmKinematics(side).ik_all(invert(torso) @ release @ grasp.tool_in_part)
    assert solutions
    carried = CarriedPart(TOP, release, (side,))
    assert not any(checker.check({side: (q, grasp.width)}, carried) for q in solutions)
    for width in release_widths(grasp):
        assert not any(checker.check({side: (q, width)}) for q in solutions)


def test_the_error_names_the_part_its_account_is_about():
    """The placement error leads with the best placement's part (whose account follows) and
    counts which part was missed first how often; before, it led with the part missed most
    often (the cabinet's left door) and went on about the top."""
    text = placements_tried({DOORS[0]: 400, TOP: 130}, {TOP: 14, DOORS[1]: 2}, 0.008)
    assert text == (
        "530 placements tried, and 16 within 8 mm of the best;"
        " missed first: cabinet_door_left at 400, cabinet_top at 144, cabinet_door_right at 2"
    )
    assert placements_tried({"post_2": 12}, {}, 0.008) == "12 placements tried"  # none round the best
