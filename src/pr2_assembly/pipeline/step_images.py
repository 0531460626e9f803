"""Step images of a run, drawn beside it: one PNG a step, a final frame, a contact sheet, a GIF.

Every way of running an assembly (``assemble`` in process or through the ROS graph, ``make
demo``) gets the same images from the same states: after each executed step the recorder takes
the arm configurations the step ended in (the last point of its planned trajectories, which the
simulator tracks to about a millimetre) and the parts' simulated poses, and hands them to a worker
process that renders them (:mod:`render`) while the physics goes on. Nothing waits on a display.
"""

from __future__ import annotations

import logging
import multiprocessing
from concurrent.futures import Future, ProcessPoolExecutor
from pathlib import Path

import numpy as np

from pr2_assembly.pipeline.render import RobotState

_LOG = logging.getLogger(__name__)

SHEET_COLUMNS = 3
SHEET_TILE_PX = (512, 320)
GIF_WIDTH_PX = 640
GIF_FRAME_MS = 1000


def _render_job(task_root: str, path: str, q: dict, gap: dict, poses: dict, title: str, base=None) -> str:
    """Worker side: load the task (cached per process) and draw one picture; a picture of the
    state just drawn (the final frame after the last step) is the same one, titled anew."""
    from pr2_assembly.pipeline import render

    task = _task(task_root)
    key = _state_key(task_root, q, gap, poses, base)
    if _LAST[0] != key:
        _LAST[:] = [key, render.draw(task, RobotState(q, gap, base), poses)]
    return str(render.save(_LAST[1], Path(path), title))


def _state_key(task_root: str, q: dict, gap: dict, poses: dict, base=None) -> tuple:
    """What a picture shows, exactly (no rounding: only an unchanged state reuses one)."""
    arrays = [np.asarray(q[s], dtype=float).tobytes() for s in sorted(q)]
    arrays += [np.asarray(poses[n], dtype=float).tobytes() for n in sorted(poses)]
    return (task_root, tuple(sorted(gap.items())), tuple(sorted(poses)), tuple(arrays), base)


_TASKS: dict = {}
_LAST: list = [None, None]  # (state key, untitled picture) of the worker's last drawing


def _task(root: str):
    if root not in _TASKS:
        from pr2_assembly.model import load_task

        _TASKS[root] = load_task(Path(root))
    return _TASKS[root]


def advance(state: RobotState, motion) -> RobotState:
    """The arm state after ``motion`` (a StepMotion): last trajectory points, last gripper gaps."""
    q = {side: np.array(v, dtype=float) for side, v in state.q.items()}
    gap = dict(state.gap)
    for segment in motion.segments:
        for command in segment.gripper:
            gap[command.side] = float(command.position_m)
        for side, trajectory in segment.per_arm().items():
            q[side] = np.array(trajectory.positions[-1], dtype=float)
    return RobotState(q, gap, state.base)


def station_base(station) -> tuple:
    """``(x, y, yaw, torso)`` of a station (:class:`pr2_assembly.model.RobotSetup`)."""
    from pr2_assembly.robot.base import planar

    return (*planar(station.base_pose), float(station.torso_height))


class StepImages:
    """Renders a run's step images in a worker process while the run goes on.

    Parameters
    ----------
    task : Task
        The task being assembled (its folder is reloaded by the worker).
    folder : Path
        Where the images go (emptied of earlier step images first).
    part_poses : callable
        () -> dict name -> (4, 4): the parts' current simulated poses (the backend's).
    """

    def __init__(self, task, folder: Path, part_poses):
        self.task, self.folder, self.part_poses = task, Path(folder), part_poses
        self.folder.mkdir(parents=True, exist_ok=True)
        for old in self.folder.glob("*.png"):
            old.unlink()
        self.state = RobotState()
        self.executed = 0  # steps run so far (a run that fails in planning never simulates)
        self.jobs: list[Future] = []
        context = multiprocessing.get_context("spawn")  # no fork of a process with rospy threads
        self.pool = ProcessPoolExecutor(max_workers=1, mp_context=context)

    def _submit(self, name: str, title: str, poses: dict, state: RobotState | None = None) -> None:
        state = state or self.state
        args = (str(self.task.root.resolve()), str(self.folder / name), state.q, state.gap)
        self.jobs.append(self.pool.submit(_render_job, *args, poses, title, state.base))

    def start(self) -> None:
        """The scene before the first step."""
        self._submit("step_00_start.png", f"{self.task.name}: start", {})

    def on_step(self, k: int, step, motion, station=None, note: str = "") -> None:
        """After step ``k`` (1-based) of part ``step.part`` ran its ``motion`` from ``station``.

        A retried attempt starts again from step 1 with the arms at home; its images replace the
        failed attempt's. When the base drove to a new station for the step, a picture of the
        robot there, before the step (the part where the step starts), comes first. ``note``
        (e.g. what monitoring saw: ``slipped block_b 256.3 mm``) ends the picture's title."""
        before = RobotState() if k == 1 else self.state
        base = station_base(station) if station is not None else before.base
        start = station_base(self.task.robot) if self.task.robot is not None else None
        if base is not None and not np.allclose(base, before.base or start, atol=1e-4):
            arrived = RobotState(before.q, before.gap, base)
            poses = {**self.part_poses(), step.part: step.start}
            x, y, yaw, torso = base
            title = f"{self.task.name}: base to ({x:.2f}, {y:.2f}, {yaw:.2f}), torso {torso:.2f} m"
            self._submit(f"step_{k:02d}_{step.part}_0base.png", title, poses, arrived)
        self.state = advance(RobotState(before.q, before.gap, base), motion)
        self.executed = k
        self._submit(
            f"step_{k:02d}_{step.part}.png",
            f"{self.task.name}: step {k} {step.part}" + (f" - {note}" if note else ""),
            self.part_poses(),
        )

    def finish(self, success: bool) -> list[Path]:
        """The final frame, then wait for every picture and write the contact sheet and the GIF."""
        verdict = "assembled" if success else "FAILED"
        self._submit("final.png", f"{self.task.name}: {verdict}", self.part_poses() if self.executed else {})
        frames = []
        for job in self.jobs:
            try:
                frames.append(Path(job.result()))
            except Exception as exc:  # a picture is not worth the run: say so and go on
                _LOG.warning("step image failed: %s", exc)
        self.pool.shutdown()
        if frames:
            contact_sheet(frames, self.folder / "contact_sheet.png")
            animation(frames, self.folder / "assembly.gif")
        return frames

    def close(self) -> None:
        """Stop the worker without waiting (a run that ended without images)."""
        self.pool.shutdown(wait=False, cancel_futures=True)


def contact_sheet(frames: list[Path], path: Path) -> Path:
    """The frames side by side, :data:`SHEET_COLUMNS` a row, each scaled to :data:`SHEET_TILE_PX`."""
    from PIL import Image

    rows = -(-len(frames) // SHEET_COLUMNS)
    w, h = SHEET_TILE_PX
    sheet = Image.new("RGB", (SHEET_COLUMNS * w, rows * h), (48, 48, 56))
    for k, frame in enumerate(frames):
        with Image.open(frame) as image:
            sheet.paste(
                image.convert("RGB").resize((w, h)), ((k % SHEET_COLUMNS) * w, (k // SHEET_COLUMNS) * h)
            )
    sheet.save(path)
    return path


def animation(frames: list[Path], path: Path) -> Path:
    """A looping GIF of the frames, :data:`GIF_WIDTH_PX` wide, one second a frame."""
    from PIL import Image

    images = []
    for frame in frames:
        with Image.open(frame) as image:
            height = round(image.height * GIF_WIDTH_PX / image.width)
            images.append(image.convert("RGB").resize((GIF_WIDTH_PX, height)))
    images[0].save(path, save_all=True, append_images=images[1:], duration=GIF_FRAME_MS, loop=0)
    return path
