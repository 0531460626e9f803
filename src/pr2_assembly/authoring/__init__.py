"""Task authoring: from an assembled model (CAD meshes, a YAML, FurnitureBench) to a task folder.

Entry: :func:`make_task` ``(source, out, *, scene, base, upside_down, seed) -> (Task, Design)``
lays an assembled model out as a task (:mod:`.task_making`) and writes it only once task planning
orders it (:mod:`.order_check`); :func:`make_task_summary` prints its design. The importers are
its front door: :func:`read_source` (an ``assembled`` folder or YAML, :mod:`.assembled_source`)
and :func:`furniture_bench_source` (FurnitureBench's meshes and poses, :mod:`.furniture_bench`);
an MSL folder needs no authoring (``model.load_task`` reads it). Authoring sits above the
planners: its reach model is the arm planner's grasps, approach distance and closed-form IK, and
the base planner's torso heights.
"""

from pr2_assembly.authoring.assembled_model import TURN_CHOICES, UPSIDE_DOWN_CHOICES, build_way
from pr2_assembly.authoring.assembled_source import SourcePart, read_source
from pr2_assembly.authoring.furniture_bench import MODELS as FURNITURE_BENCH_MODELS
from pr2_assembly.authoring.furniture_bench import files_root as furniture_bench_files
from pr2_assembly.authoring.furniture_bench import furniture_bench_source
from pr2_assembly.authoring.order_check import NoOrderError, check_order
from pr2_assembly.authoring.progress import DEFAULT_TIME_LIMIT_S, TimeLimitError
from pr2_assembly.authoring.task_making import DEFAULT_SCENE, Design, PlacementError, make_task
from pr2_assembly.authoring.task_writer import summary as make_task_summary

__all__ = [
    "DEFAULT_SCENE",
    "DEFAULT_TIME_LIMIT_S",
    "FURNITURE_BENCH_MODELS",
    "TURN_CHOICES",
    "UPSIDE_DOWN_CHOICES",
    "Design",
    "NoOrderError",
    "PlacementError",
    "SourcePart",
    "TimeLimitError",
    "build_way",
    "check_order",
    "furniture_bench_files",
    "furniture_bench_source",
    "make_task",
    "make_task_summary",
    "read_source",
]
