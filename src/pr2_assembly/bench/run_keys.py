"""What names a sweep and its runs in a partial log (:mod:`.partial`): the package's code, the
versions of the libraries that compute with it, and each run's job.

A key must not depend on where the package is installed or on the current folder: the same
sweep resumed from another folder, or on a machine where the package is installed rather than
checked out, keys the same.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import importlib.util
import json
import os
import platform
from collections import Counter
from pathlib import Path

# the pip distributions a run computes with; their versions go into the sweep's key
LIBRARIES = ("numpy", "scipy", "trimesh", "python-fcl", "ompl", "coacd", "numba")
NO_METADATA = ("ode",)  # PyODE from Debian has no pip metadata: its module file's digest instead


def folder_digest(folder: Path) -> str:
    """16 hex of SHA-256 over the folder's files (relative path and bytes, sorted): the same
    folder at another path, or shipped as a bundle, has the same digest."""
    digest = hashlib.sha256()
    for path in sorted(p for p in Path(folder).rglob("*") if p.is_file()):
        digest.update(path.relative_to(folder).as_posix().encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()[:16]


def package_folders() -> list[Path]:
    """The folder of the ``pr2_assembly`` package that holds this very module, found from its
    ``__file__``: ``src/pr2_assembly`` in a checkout or a catkin devel space, the package's folder
    in ``site-packages``, ``dist-packages`` or a catkin install space, or wherever it was copied
    and imported from. Not the rest of ``pr2_assembly.__path__``: a devel space's stub
    (generated messages and an ``__init__.py`` that names the workspace's absolute path) would
    make the key depend on where the workspace is."""
    return [Path(__file__).resolve().parents[1]]


def _not_found_errors() -> tuple[type[Exception], ...]:
    """What :func:`.robot_model.package_root` raises when the robot model is nowhere: rospkg
    missing (ImportError), or no ROS package path that holds ``pr2_assembly`` (ResourceNotFound)."""
    try:
        from rospkg import ResourceNotFound
    except ImportError:
        return (ImportError,)
    return (ImportError, ResourceNotFound)


def robot_folder() -> Path | None:
    """The robot model (``urdf/``) the runs load, or None when it cannot be found (the package
    imported from a copy, outside any ROS package path: the runs cannot load it either)."""
    from pr2_assembly.robot import robot_model

    try:
        folder = robot_model.package_root() / "urdf"
    except _not_found_errors():
        return None
    return folder if folder.is_dir() else None


def _files(folder: Path) -> list[Path]:
    """The files under ``folder``, sorted, without the caches (``__pycache__``: numba and Python
    write and rename files there while a sweep hashes); a folder that is missing has none."""
    found = []
    for parent, folders, names in os.walk(folder):  # os.walk skips a folder that vanished
        folders[:] = sorted(f for f in folders if f != "__pycache__")
        found += [Path(parent) / name for name in names]
    return sorted(p for p in found if p.is_file())


def code_digest(folders: tuple[Path | None, ...] | None = None) -> str:
    """16 hex of SHA-256 over the package's Python sources and robot model (default
    :func:`package_folders` and :func:`robot_folder`; not the caches), each file named relative
    to its folder's parent (``pr2_assembly/...``, ``urdf/...``), so the same folders at another
    path agree; a None folder (no robot model found) is hashed as such. Raises RuntimeError
    when no Python source is found, or (default folders) when this very module is not among
    them: a key of nothing would reuse the runs of any code."""
    mine, given = Path(__file__).resolve(), folders is not None
    folders = folders if given else (*package_folders(), robot_folder())
    digest, sources, seen_mine = hashlib.sha256(), 0, False
    for folder in folders:
        if folder is None:
            digest.update(b"\0robot model not found\0")
            continue
        for path in _files(Path(folder)):
            sources += path.suffix == ".py"
            seen_mine |= path.resolve() == mine
            name = path.relative_to(Path(folder).parent).as_posix()
            digest.update(name.encode() + b"\0" + path.read_bytes())
    if not sources or not (given or seen_mine):
        raise RuntimeError(
            f"code digest: the package's sources are not under {folders}: cannot key the sweep"
        )
    return digest.hexdigest()[:16]


def library_versions() -> dict[str, str | None]:
    """The versions of :data:`LIBRARIES` (None: not installed), of Python, and the file digest
    of :data:`NO_METADATA`'s modules: a sweep resumed after an upgrade runs again."""
    versions: dict[str, str | None] = {"python": platform.python_version()}
    for name in LIBRARIES:
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            versions[name] = None
    for name in NO_METADATA:
        spec = importlib.util.find_spec(name)
        origin = spec.origin if spec is not None else None
        versions[name] = hashlib.sha256(Path(origin).read_bytes()).hexdigest()[:16] if origin else None
    return versions


def _is_folder_path(value) -> bool:
    """A job element that names a task folder: a Path, or a string holding an absolute path,
    to a folder. A relative string (``"table"``, a kind) is a value, whatever the current folder."""
    if isinstance(value, Path) or (isinstance(value, str) and os.path.isabs(value)):
        return Path(value).is_dir()
    return False


def _canonical(value, digests: dict):
    """A job as JSON-able data that names what the run computes from: a task folder
    (:func:`_is_folder_path`, or a :class:`.sweep.TaskBundle`) by its name and content, not its
    path, so a temporary folder of the same task keys the same and an edited world does not.
    ``digests`` holds the folders' digests already taken (one read a folder a sweep)."""
    if hasattr(value, "digest") and hasattr(value, "data"):  # a TaskBundle (no import cycle)
        return {"task": value.name, "digest": value.digest}
    if _is_folder_path(value):
        if str(value) not in digests:
            digests[str(value)] = folder_digest(Path(value))
        return {"task": Path(value).name, "digest": digests[str(value)]}
    if isinstance(value, (list, tuple)):
        return [_canonical(v, digests) for v in value]
    if isinstance(value, dict):
        return {str(k): _canonical(v, digests) for k, v in sorted(value.items(), key=lambda kv: str(kv[0]))}
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    # anything else by its repr: a value's repr (a numpy integer, a dataclass) is stable and
    # matches on --resume; one that shows an address differs each process, so its run runs again
    return repr(value)


def job_key(job, digests: dict | None = None) -> str:
    """The key of a run: its job as canonical JSON (:func:`_canonical`)."""
    return json.dumps(_canonical(job, {} if digests is None else digests), sort_keys=True)


def job_keys(jobs) -> list[str]:
    """The keys of ``jobs``; equal jobs (two runs all the same) get ``#1``, ``#2``, ... so each
    one is saved and reused once."""
    seen, digests = Counter(), {}
    keys = []
    for job in jobs:
        key = job_key(job, digests)
        keys.append(f"{key}#{seen[key]}")
        seen[key] += 1
    return keys


def sweep_key(arguments: dict, code: str, libraries: dict) -> str:
    """16 hex naming a sweep: its arguments (those that shape the runs), code and libraries."""
    text = json.dumps(
        {"arguments": arguments, "code": code, "libraries": libraries}, sort_keys=True, default=str
    )
    return hashlib.sha256(text.encode()).hexdigest()[:16]
