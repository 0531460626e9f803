"""Loading a task folder: ``task.yaml`` or MSL raw files, then the whole-task checks.

Kept apart from :mod:`.task` (the data model) so that the readers, which build the model, and the
checks, which read it, sit between the two without an import cycle.
"""

from __future__ import annotations

from pathlib import Path

from pr2_assembly.model import msl_format, task_yaml
from pr2_assembly.model.errors import ErrorCode, TaskFileError
from pr2_assembly.model.input_limits import check_text
from pr2_assembly.model.task import Task
from pr2_assembly.model.task_checks import validate


def load_task(folder) -> Task:
    """Load and validate a task folder (``task.yaml`` or MSL raw files).

    Raises
    ------
    TaskFileError
        One line naming the file and the field, for any unusable input.
    """
    root = Path(check_text(str(folder), "task_dir", None))  # a NUL byte would be a ValueError
    if not root.is_dir():
        raise TaskFileError(str(folder), None, "task folder not found", ErrorCode.FILE_NOT_FOUND)
    if (root / "task.yaml").is_file():
        task = task_yaml.load(root)
    elif msl_format.looks_like_msl(root):
        task = msl_format.load(root)
    else:
        raise TaskFileError(
            str(root),
            None,
            "no task.yaml and no MSL files (Robot*, InitialState* or Qinit*)",
            ErrorCode.FILE_NOT_FOUND,
        )
    validate(task)
    return task


PACKAGE_ROOT = Path(__file__).resolve().parents[3]


def resolve_task_folder(spec: str | Path) -> Path:
    """A task folder as given, else relative to the package root (``worlds/table`` works anywhere)."""
    if not str(spec).strip():
        raise TaskFileError("task_dir", None, "empty task folder name")
    path = Path(check_text(str(spec), "task_dir", None)).expanduser()
    if path.is_dir() or path.is_absolute():
        return path
    candidate = PACKAGE_ROOT / path
    return candidate if candidate.is_dir() else path
