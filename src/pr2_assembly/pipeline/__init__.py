"""The three planning stages plus execution, and the reports they leave.

Entry: :func:`assemble` ``(task, Settings, backend) -> AssemblyReport``: task, base, object and
arm planning, then execution, retried with another seed from the initial state
(:mod:`.stages`). :class:`Backend` (:mod:`.backend`) is the contract the stages call;
:class:`InProcessBackend` calls the library directly (the ROS backend lives in
``pr2_assembly.ros``). The report types are in :mod:`.report`; :mod:`.report_io` writes
report.json and plan.json atomically; :class:`OutputFolder` (:mod:`.out_folder`) checks and
locks ``--out`` and writes them as a pair.
:class:`StepImages` draws a run's step pictures beside it (:mod:`.step_images`, :mod:`.render`).
"""

from pr2_assembly.pipeline.backend import Backend, InProcessBackend
from pr2_assembly.pipeline.out_folder import OutputFolder
from pr2_assembly.pipeline.replay import read_paths, replay_frames
from pr2_assembly.pipeline.report import AssemblyReport, StepReport, error_mm_deg
from pr2_assembly.pipeline.report_io import plan_dict, write_json_atomic, write_text_atomic
from pr2_assembly.pipeline.stages import Settings, assemble
from pr2_assembly.pipeline.step_images import StepImages

__all__ = [
    "AssemblyReport",
    "Backend",
    "InProcessBackend",
    "OutputFolder",
    "Settings",
    "StepImages",
    "StepReport",
    "assemble",
    "error_mm_deg",
    "plan_dict",
    "read_paths",
    "replay_frames",
    "write_json_atomic",
    "write_text_atomic",
]
