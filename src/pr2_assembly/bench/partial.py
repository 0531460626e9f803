"""A sweep's finished runs, saved one by one, so that a stopped sweep keeps them (``--resume``).

:func:`.sweep.run_sweep` appends every finished run to a :class:`PartialLog`
(``bench/data/<bench>.partial.jsonl``) at once, from the sweep's own process (the only writer:
local workers and Dask return their results to it). The file is JSON lines:

* line 1, the header: ``{"partial": 1, "sweep": <key>, "arguments": {...}, "code": <digest>}``;
  the key hashes the bench's arguments that shape its runs and the package's code
  (:func:`code_digest`), so a sweep of other arguments or other code never reuses a run;
* then a record a finished run: ``{"sweep", "stage", "job", "result"}``, ``stage`` being the
  sweep's ``desc`` (a bench may run several sweeps) and ``job`` the run's key (:func:`job_key`).
  A result that JSON gives back exactly is stored as JSON, any other (tuples, numpy) pickled
  (``"pickle"``, base64), so a reused run is the very value the run returned.

Each record is one ``write`` of one line, then ``fsync``. A kill can only leave a torn last line
(no newline at its end): reading ignores it, and :meth:`PartialLog.open` cuts it off before
appending, so it can never glue to the next record.
"""

from __future__ import annotations

import base64
import hashlib
import json
import os
import pickle
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from pr2_assembly.model import PACKAGE_ROOT
from pr2_assembly.pipeline import write_text_atomic

FORMAT = 1
CODE_FOLDERS = ("src/pr2_assembly", "urdf")  # what a run computes with (worlds: by content)


class OtherSweepError(ValueError):
    """``--resume`` found a partial log of another sweep (other arguments or code)."""


def folder_digest(folder: Path) -> str:
    """16 hex of SHA-256 over the folder's files (relative path and bytes, sorted): the same
    folder at another path, or shipped as a bundle, has the same digest."""
    digest = hashlib.sha256()
    for path in sorted(p for p in Path(folder).rglob("*") if p.is_file()):
        digest.update(path.relative_to(folder).as_posix().encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()[:16]


def code_digest(root: Path = PACKAGE_ROOT) -> str:
    """16 hex of SHA-256 over the package's Python sources and robot model (not the caches)."""
    digest = hashlib.sha256()
    for top in CODE_FOLDERS:
        for path in sorted(p for p in (Path(root) / top).rglob("*") if p.is_file()):
            if "__pycache__" not in path.parts:
                digest.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()[:16]


def _canonical(value, digests: dict):
    """A job as JSON-able data that names what the run computes from: a task folder (a path
    to a folder, or a :class:`.sweep.TaskBundle`) by its name and content, not its path, so
    a temporary folder of the same task keys the same and an edited world does not.
    ``digests`` holds the folders' digests already taken (one read a folder a sweep)."""
    if hasattr(value, "digest") and hasattr(value, "data"):  # a TaskBundle (no import cycle)
        return {"task": value.name, "digest": value.digest}
    if isinstance(value, (str, Path)) and str(value) and Path(value).is_dir():
        if str(value) not in digests:
            digests[str(value)] = folder_digest(Path(value))
        return {"task": Path(value).name, "digest": digests[str(value)]}
    if isinstance(value, (list, tuple)):
        return [_canonical(v, digests) for v in value]
    if isinstance(value, dict):
        return {str(k): _canonical(v, digests) for k, v in sorted(value.items(), key=lambda kv: str(kv[0]))}
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    return repr(value)  # an object without a stable key: never matches, so it runs again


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


def sweep_key(arguments: dict, code: str) -> str:
    """16 hex naming a sweep: its arguments (those that shape the runs) and its code."""
    text = json.dumps({"arguments": arguments, "code": code}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _exact_json(value) -> bool:
    """JSON gives ``value`` back as it is (exact types: a tuple would come back a list)."""
    if type(value) in (type(None), bool, int, float, str):
        return True
    if type(value) is list:
        return all(map(_exact_json, value))
    if type(value) is dict:
        return all(type(k) is str and _exact_json(v) for k, v in value.items())
    return False


def _encode(record: dict, result) -> bytes:
    if _exact_json(result):
        record["result"] = result
    else:
        record["pickle"] = base64.b64encode(pickle.dumps(result)).decode()
    return (json.dumps(record, allow_nan=True) + "\n").encode()


def _decode(record: dict):
    if "pickle" in record:
        return pickle.loads(base64.b64decode(record["pickle"]))
    return record["result"]


def read_records(path: Path) -> tuple[list[dict], int]:
    """The whole lines of ``path`` as dicts (a torn last line left out) and the byte length of
    those lines; a line that is not JSON (damaged by hand) is skipped."""
    data = Path(path).read_bytes() if Path(path).is_file() else b""
    whole = data[: data.rfind(b"\n") + 1]
    records = []
    for line in whole.splitlines():
        try:
            records.append(json.loads(line))
        except ValueError:
            continue
    return records, len(whole)


@dataclass
class PartialLog:
    """The partial log of one sweep (see the module docstring): ``saved`` holds the runs read
    back on ``--resume``, ``{(stage, job key): result}``; :meth:`append` adds one."""

    path: Path
    sweep: str
    saved: dict = field(default_factory=dict)
    reused_runs: int = 0  # taken from ``saved`` by the sweeps so far (not run again)

    @classmethod
    def open(cls, path: Path, arguments: dict, resume: bool, code: str | None = None):
        """``(log, message)``: a fresh file (header only) unless ``resume``; with ``resume``
        the saved runs of this sweep (:exc:`OtherSweepError` when the file is another sweep's)."""
        path, code = Path(path), code or code_digest()
        key = sweep_key(arguments, code)
        header = {"partial": FORMAT, "sweep": key, "arguments": arguments, "code": code}
        records, length = read_records(path)
        if not resume or not records or records[0].get("partial") != FORMAT:
            path.parent.mkdir(parents=True, exist_ok=True)
            write_text_atomic(path, json.dumps(header, default=str) + "\n")
            path.chmod(0o644)
            _sync_folder(path.parent)  # the new file's name is on disk too, not only its bytes
            return cls(path, key), _fresh(path, resume, len(records[1:]))
        if records[0]["sweep"] != key:
            raise OtherSweepError(_mismatch(path, records, header))
        with open(path, "r+b") as log:  # a torn last line goes, so the next record starts a line
            log.truncate(length)
        mine = [r for r in records[1:] if r.get("sweep") == key]
        saved = {(r["stage"], r["job"]): _decode(r) for r in mine}
        return cls(path, key, saved), f"resume: {len(saved)} saved runs in {path}"

    def reused(self, stage: str, keys: list[str]) -> dict[int, object]:
        """``{index: result}`` of the runs of ``stage`` (their ``keys``) saved before."""
        found = {k: self.saved[stage, key] for k, key in enumerate(keys) if (stage, key) in self.saved}
        self.reused_runs += len(found)
        return found

    def append(self, stage: str, key: str, result) -> None:
        """Save one finished run: one line in one write, on disk before this returns."""
        line = _encode({"sweep": self.sweep, "stage": stage, "job": key}, result)
        fd = os.open(self.path, os.O_WRONLY | os.O_APPEND)
        try:
            view = memoryview(line)
            while view:  # a regular file takes it whole; the loop is for a short write
                view = view[os.write(fd, view) :]
            os.fsync(fd)
        finally:
            os.close(fd)


def _sync_folder(folder: Path) -> None:
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fresh(path: Path, resume: bool, dropped: int) -> str:
    """The note of a partial log started empty: why, and what it dropped."""
    if resume:
        return f"resume: no saved runs in {path}, running every run"
    if dropped:
        return f"{path} started empty: its {dropped} saved runs are dropped (--resume reuses them)"
    return ""


def _mismatch(path: Path, records: list[dict], header: dict) -> str:
    """The one line that says why a saved partial log is not this sweep's."""
    theirs = records[0]
    if theirs.get("code") != header["code"]:
        why = f"the code differs: {theirs.get('code')} there, {header['code']} here"
    else:
        old = theirs.get("arguments") or {}
        new = json.loads(json.dumps(header["arguments"], default=str))  # as the file holds them
        changed = [k for k in sorted(set(new) | set(old)) if old.get(k) != new.get(k)]
        why = "; ".join(f"{k}={old.get(k)!r} there, {new.get(k)!r} here" for k in changed)
    return (
        f"--resume: {path} holds {len(records) - 1} runs of another sweep ({why}); "
        "run without --resume to start again"
    )
