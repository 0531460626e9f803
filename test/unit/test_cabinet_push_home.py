"""The cabinet's left door pushed home in the simulator (issue 27, FurnitureBench cabinet, scale 1).

make_task lets the door go 5 cm short along its rods (+x at yaw -90 deg) and the closed right
gripper pushes it home by its rear face's upper edge: the fingertips' lowest face 2 mm below the
face's top (the padded fingertips must clear the body's end piece at the goal). In ``assemble``
the door ended its push 50.6 mm from its goal, where it was let go, on every seed. Measured: at
the release the push's give (each pair of pieces may deepen by the listed 6.1 mm overlap) let the
door sink 6.2 mm, 4 mm below the fingertips, which passed over it; and within the listed overlap
plus the seat tolerance of its goal (11.1 mm) the pair made no contacts at all, and the door fell
9 mm through the body. Now a contact that lifts a pushed part counts past the depth its pieces
had at the release or have at the goal, and a listed overlap keeps its contacts while pushed
(:func:`pr2_assembly.simulation.sim_contacts.pushed_contacts`). The top's push (the next step)
is not tested here: it still drags the body (docs/furniture_bench.md, branch doorpush).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from cabinet_models import FETCHED_ONLY, ROD_OUT, cabinet_goals, cabinet_on_table

from pr2_assembly.authoring.assembly_positions import FINE_STEP_M
from pr2_assembly.model.geometry import pose_error
from pr2_assembly.model.task import Push

pytestmark = FETCHED_ONLY
DOOR, BODY, TOP = "cabinet_door_left", "cabinet_body", "cabinet_top"
DOORS = (DOOR, "cabinet_door_right")
RELEASE_M = 0.05  # make_task's release of the doors (bench/RESULTS.md, "cabtop2")


def _pushed_task(pushed: str, distance: float, aside: tuple):
    """The cabinet 2 mm back from the front row (as make_task places it), ``pushed`` at its
    release ``distance`` (m) short along the rods, the parts ``aside`` 30 cm off to +y, the
    others at their goals."""
    from dataclasses import replace

    from pr2_assembly.authoring.order_check import order_task

    _, model, _, _ = cabinet_on_table()
    goals = cabinet_goals((FINE_STEP_M, 0.0))
    push = Push(ROD_OUT, distance)
    initials = {name: goals[name].copy() for name in goals}
    for name in aside:
        initials[name][1, 3] += 0.3
    initials[pushed] = push.release(goals[pushed])
    task = order_task(model.scene, model.parts, goals, initials, model.kept, Path("/tmp/cabinet_push_home"),
                      model.tolerance, model.overlaps)  # fmt: skip
    return replace(task, parts=tuple(replace(p, push=push) if p.name == pushed else p for p in task.parts))


def _push_of(task, name: str):
    """The arm planner's push segments for part ``name`` at its release."""
    from pr2_assembly.arm_planning.arm_planner import _joint_segment, make_planner
    from pr2_assembly.arm_planning.held_carry import set_static
    from pr2_assembly.arm_planning.push_step import push_segments

    return push_segments(make_planner(task), task.part(name), _joint_segment, set_static)


def _played(task, name: str, segments, observe=None):
    """The backend after ``segments`` (a push of ``name``) ran from its release, settled; the
    doors already at their goals fastened first (as after their own steps)."""
    from pr2_assembly.arm_planning import StepMotion
    from pr2_assembly.arm_planning.arm_types import GripperCommand, gripper_segment
    from pr2_assembly.pipeline import InProcessBackend
    from pr2_assembly.simulation.sim_fasten import fasten_if_seated

    assert isinstance(segments, list), segments
    assert [s.kind for s in segments] == ["move", "approach", "push", "retreat"]
    side = segments[2].arms[0]
    backend = InProcessBackend(task)
    backend.reset()
    for door in DOORS:
        if pose_error(task.part(door).initial, task.part(door).goal)[0] < 1e-9:
            assert fasten_if_seated(backend.sim, door) == (BODY,)
    if observe is not None:
        backend.sim.observer, backend.sim.observer_period_s = observe(backend.sim, side), 0.01
    release = gripper_segment("release", [GripperCommand(side, 0.0, 10.0)])
    ok, message, _ = backend.execute_motion(StepMotion(name, (side,), ("push",), (release, *segments), 0))
    assert ok, message
    backend.settle()
    return backend


@pytest.fixture(scope="module")
def door_task():
    """The left door at its release, the right door and the top aside."""
    return _pushed_task(DOOR, RELEASE_M, aside=(DOORS[1], TOP))


@pytest.fixture(scope="module")
def door_push(door_task):
    return _push_of(door_task, DOOR)


def _rear_face(task, pose: np.ndarray) -> tuple[float, float]:
    """(where along the push, its top's height) (m) of the door's rear face at ``pose`` (the
    vertices within 3 mm of its rearmost one along the push)."""
    vertices = np.asarray(task.part(DOOR).mesh.vertices) @ pose[:3, :3].T + pose[:3, 3]
    along = vertices @ ROD_OUT
    return float(along.min()), float(vertices[along <= along.min() + 0.003][:, 2].max())


def test_the_door_let_go_at_its_release_rests_there(door_task):
    """Let go at its release with the push's give, the door keeps its height (it sank 6.2 mm)."""
    from pr2_assembly.simulation import Simulation

    sim = Simulation(door_task)
    sim.reset()
    sim.pushed = (DOOR,)
    release = door_task.part(DOOR).release
    sim.step(500)
    position, rotation = pose_error(sim.parts[DOOR].pose(), release)
    assert position < 5e-4 and rotation < np.radians(0.2)


def test_the_pushed_door_seats_in_the_simulator(door_task, door_push):
    """The arm planner's push played in ODE: the fingertips meet the rear face 2 mm below its top
    (the simulator's fingertip boxes), the door stays at its height along the whole push (it
    fell 9 mm at 11 mm from its goal) and ends at its goal, fastened to the body."""
    goal = door_task.part(DOOR).goal
    heights, overlaps = [], []

    def observe(sim, side):
        tips = [g for g in sim.robot.arms[side].gripper.geoms if g.link.endswith("finger_tip_link")]

        def sample(sim):
            pose = sim.parts[DOOR].pose()
            heights.append(pose[2, 3] - goal[2, 3])
            rear, top = _rear_face(door_task, pose)
            pushed = 1e-3 < pose_error(pose, goal)[0] < RELEASE_M - 1e-3  # moved, not home yet
            if pushed and abs(max(g.getAABB()[1] for g in tips) - rear) < 1.5e-3:  # the tips' front on it
                overlaps.append(top - min(g.getAABB()[4] for g in tips))

        return sample

    backend = _played(door_task, DOOR, door_push, observe)
    position, rotation = pose_error(backend.part_poses()[DOOR], goal)
    assert position < 0.002 and rotation < np.radians(0.5)
    assert backend.fastened_to(DOOR) == (BODY,)
    assert np.abs(heights).max() < 1e-3  # never sank or rose a millimetre
    assert overlaps and min(overlaps) > 1.5e-3 and max(overlaps) < 2.5e-3
