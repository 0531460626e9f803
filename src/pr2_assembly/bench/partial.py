"""A sweep's finished runs, saved one by one, so that a stopped sweep keeps them (``--resume``).

:func:`.sweep.run_sweep` appends every finished run to a :class:`PartialLog`
(``bench/data/<bench>.partial.jsonl``, or under the bench's ``--out``) at once, from the
sweep's own process (the only writer: local workers and Dask return their results to it). The
file is JSON lines:

* line 1, the header: ``{"sweep": <key>, "partial": 1, "arguments", "code", "libraries"}``;
  the key hashes the bench's arguments that shape its runs, the package's code and the
  libraries' versions (:mod:`.run_keys`), so a sweep of other arguments, code or libraries
  never reuses a run;
* then a record a finished run: ``{"sweep", "stage", "job", "result"}``, ``stage`` being the
  sweep's ``desc`` (a bench may run several sweeps) and ``job`` the run's key
  (:func:`.run_keys.job_key`). A result that JSON gives back exactly is stored as JSON, any
  other (tuples, numpy) pickled (``"pickle"``, base64), so a reused run is the very value the
  run returned.

The sweep holds an exclusive ``flock`` on the file from :meth:`PartialLog.open` to
:meth:`PartialLog.close`, through one descriptor: a second sweep of the same file is refused
(:exc:`BusyError`) instead of sharing, emptying or deleting it. The file is never replaced
while locked (emptied in place), so the lock stays on the file that has the name.

Each record is one ``write`` of one line, then ``fsync``. A kill can only leave a torn last line
(no newline at its end): reading ignores it, and :meth:`PartialLog.open` cuts it off before
appending, so it can never glue to the next record. Saved runs are never dropped unasked:
without ``resume`` or ``fresh`` a file holding runs is refused (:exc:`PartialLogError`).
"""

from __future__ import annotations

import base64
import contextlib
import fcntl
import json
import os
import pickle
from dataclasses import dataclass, field
from pathlib import Path

from pr2_assembly.bench.run_keys import code_digest, library_versions, sweep_key

FORMAT = 1
RUN_FIELDS = ("sweep", "stage", "job")

_LOCKED_FDS: set[int] = set()
"""Descriptors of the partial logs this process holds locked. A flock belongs to the open file,
which every forked child shares: a worker or a CoACD child outliving a stopped sweep would keep
the lock, and the ``--resume`` the sweep prints would be refused as busy. So a child closes them
(close, never ``LOCK_UN``: that would release the parent's lock too)."""


def _close_in_child() -> None:
    for fd in _LOCKED_FDS:
        with contextlib.suppress(OSError):
            os.close(fd)
    _LOCKED_FDS.clear()


os.register_at_fork(after_in_child=_close_in_child)


class PartialLogError(ValueError):
    """The partial log cannot be used as asked; the message (one line) says why and what to do."""


class OtherSweepError(PartialLogError):
    """``--resume`` found a partial log of another sweep (other arguments, code or libraries)."""


class BusyError(PartialLogError):
    """Another running sweep holds the partial log (its lock)."""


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


def _parse(line: bytes):
    """A line as JSON, or None when it is not JSON (damaged by hand)."""
    try:
        return json.loads(line)
    except ValueError:
        return None


def _is_header(record) -> bool:
    return (
        isinstance(record, dict) and record.get("partial") == FORMAT and isinstance(record.get("sweep"), str)
    )


def _is_run(record) -> bool:
    """A run record: a JSON object with its keys (any other line is skipped, never raises)."""
    return (
        isinstance(record, dict)
        and all(isinstance(record.get(k), str) for k in RUN_FIELDS)
        and ("result" in record or isinstance(record.get("pickle"), str))
    )


def _whole_lines(data: bytes) -> tuple[list[bytes], int]:
    """The whole lines of ``data`` (a torn last line left out) and their byte length."""
    whole = data[: data.rfind(b"\n") + 1]
    return whole.splitlines(), len(whole)


def read_records(path: Path) -> tuple[list[dict], int]:
    """The whole lines of ``path`` that are JSON objects (a torn last line, a line damaged by
    hand left out) and the byte length of the whole lines."""
    data = Path(path).read_bytes() if Path(path).is_file() else b""
    lines, length = _whole_lines(data)
    return [r for r in map(_parse, lines) if isinstance(r, dict)], length


def _locked(path: Path) -> int:
    """A descriptor of ``path`` (made if missing) under this process's exclusive lock, held
    until it is closed; :exc:`BusyError` if another sweep holds it. Another sweep may have
    removed the file while this one waited to lock it: then the file at ``path`` is opened
    again, so the lock is always on the file that has the name."""
    path.parent.mkdir(parents=True, exist_ok=True)
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_APPEND, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise BusyError(
                f"{path} is in use by another running sweep of this bench: wait for it to end, or "
                "give this one its own --out FOLDER (its partial log then goes there)"
            ) from None
        try:
            if os.path.samestat(os.fstat(fd), os.stat(path)):
                _LOCKED_FDS.add(fd)
                return fd
        except FileNotFoundError:
            pass
        os.close(fd)


def _read_all(fd: int) -> bytes:
    return os.pread(fd, os.fstat(fd).st_size, 0)


@dataclass
class PartialLog:
    """The partial log of one sweep (see the module docstring), open and locked (``fd``) until
    :meth:`close`: ``saved`` holds the runs read back on ``--resume``,
    ``{(stage, job key): result}``; :meth:`append` adds one."""

    path: Path
    sweep: str
    fd: int
    saved: dict = field(default_factory=dict)
    reused_runs: int = 0  # taken from ``saved`` by the sweeps so far (not run again)
    appended_runs: int = 0  # saved by this process

    @classmethod
    def open(
        cls,
        path: Path,
        arguments: dict,
        resume: bool,
        *,
        fresh: bool = False,
        code: str | None = None,
        libraries: dict | None = None,
    ):
        """``(log, message)``, the log locked: with ``resume`` the saved runs of this sweep
        (:exc:`OtherSweepError` when they are another sweep's); with ``fresh`` a new file
        (header only), the saved runs dropped; with neither, a new file if none is saved,
        else :exc:`PartialLogError` (saved runs are never dropped unasked). :exc:`BusyError`
        when another sweep has the file open."""
        path = Path(path)
        code = code or code_digest()
        libraries = library_versions() if libraries is None else libraries
        header = {"partial": FORMAT, "arguments": arguments, "code": code, "libraries": libraries}
        header = {"sweep": sweep_key(arguments, code, libraries), **header}
        log = cls(path, header["sweep"], _locked(path))
        try:
            return _opened(log, header, resume, fresh)
        except BaseException:
            log.close()
            raise

    def reused(self, stage: str, keys: list[str]) -> dict[int, object]:
        """``{index: result}`` of the runs of ``stage`` (their ``keys``) saved before."""
        found = {k: self.saved[stage, key] for k, key in enumerate(keys) if (stage, key) in self.saved}
        self.reused_runs += len(found)
        return found

    def append(self, stage: str, key: str, result) -> None:
        """Save one finished run: one line in one write, on disk before this returns."""
        view = memoryview(_encode({"sweep": self.sweep, "stage": stage, "job": key}, result))
        while view:  # a regular file takes it whole; the loop is for a short write
            view = view[os.write(self.fd, view) :]
        os.fsync(self.fd)
        self.appended_runs += 1

    def runs_in_file(self) -> int:
        """The runs the file holds: those read back and those appended since."""
        return len(self.saved) + self.appended_runs

    def remove(self) -> None:
        """Delete the file (every run is in the bench's own data now) and release the lock."""
        if self.fd >= 0:
            self.path.unlink(missing_ok=True)  # still ours: only the lock holder empties or removes it
        self.close()

    def close(self) -> None:
        """Release the lock (the file stays, for ``--resume``)."""
        if self.fd >= 0:
            _LOCKED_FDS.discard(self.fd)
            os.close(self.fd)
            self.fd = -1

    def __enter__(self):
        return self

    def __exit__(self, *_exc):
        self.close()


def _opened(log: PartialLog, header: dict, resume: bool, fresh: bool) -> tuple[PartialLog, str]:
    """:meth:`PartialLog.open` once the file is locked: read it, refuse, or start it again."""
    lines, length = _whole_lines(_read_all(log.fd))
    theirs = _parse(lines[0]) if lines else None
    runs = [r for r in map(_parse, lines[1:]) if _is_run(r)]
    if not runs or fresh:  # nothing to lose, or dropping was asked
        _start(log, header)
        return log, _fresh_note(log.path, resume, len(runs))
    if not _is_header(theirs):
        raise PartialLogError(
            f"{log.path}: line 1 is not a partial log's header (damaged?), {len(runs)} runs after "
            "it; --fresh drops them and starts again"
        )
    if theirs["sweep"] != header["sweep"]:
        raise OtherSweepError(_mismatch(log.path, len(runs), theirs, header))
    if not resume:
        raise PartialLogError(
            f"{log.path} holds {len(runs)} saved runs of this sweep: the same command with "
            "--resume runs only the others, --fresh drops them"
        )
    os.ftruncate(log.fd, length)  # a torn last line goes, so the next record starts a line
    log.saved = _saved(runs, header["sweep"])
    return log, f"resume: {len(log.saved)} saved runs in {log.path}"


def _saved(runs: list[dict], sweep: str) -> dict:
    """``{(stage, job): result}`` of this sweep's runs; a record that does not decode (damaged
    by hand) is left out: its run runs again."""
    saved = {}
    for run in runs:
        if run["sweep"] == sweep:
            try:
                saved[run["stage"], run["job"]] = _decode(run)
            except Exception:  # any damage (bad base64, pickle protocol, a module gone): run again
                continue
    return saved


def _start(log: PartialLog, header: dict) -> None:
    """The file emptied in place (the lock is on it) and its header written, on disk."""
    os.ftruncate(log.fd, 0)
    os.write(log.fd, (json.dumps(header, default=str) + "\n").encode())
    os.fsync(log.fd)
    _sync_folder(log.path.parent)  # the new file's name is on disk too, not only its bytes


def _sync_folder(folder: Path) -> None:
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fresh_note(path: Path, resume: bool, dropped: int) -> str:
    """The note of a partial log started empty: why, and what it dropped (``--fresh``)."""
    if dropped:
        return f"{path} started again: its {dropped} saved runs are dropped (--fresh)"
    if resume:
        return f"resume: no saved runs in {path}, running every run"
    return ""


def _mismatch(path: Path, runs: int, theirs: dict, header: dict) -> str:
    """The one line that says why a saved partial log is not this sweep's."""
    if theirs.get("code") != header["code"]:
        why = f"the code differs: {theirs.get('code')} there, {header['code']} here"
    elif theirs.get("libraries") != header["libraries"]:
        why = "the libraries differ: " + _changed(theirs.get("libraries"), header["libraries"])
    else:
        why = _changed(theirs.get("arguments"), header["arguments"])
    return f"{path} holds {runs} runs of another sweep ({why}); --fresh drops them and starts again"


def _changed(old, new: dict) -> str:
    """``k=old there, new here`` for each key that differs (as JSON holds them)."""
    old = old if isinstance(old, dict) else {}
    new = json.loads(json.dumps(new, default=str))
    changed = [k for k in sorted(set(new) | set(old)) if old.get(k) != new.get(k)]
    return "; ".join(f"{k}={old.get(k)!r} there, {new.get(k)!r} here" for k in changed)
