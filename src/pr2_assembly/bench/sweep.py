"""Run a bench's runs in parallel: local worker processes, or a Dask distributed cluster.

:func:`run_sweep` maps one picklable function over a list of jobs and returns the results in
job order, whichever process or machine ran them, under one tqdm progress bar for the whole
sweep. ``workers=1`` runs the jobs one after the other in this process (the serial reference).

Isolation of a run:

* every run gets its own ROS master port in ``ROS_MASTER_URI`` (``ROS_PORT_BASE`` + its index),
  so a run that starts or asks a ROS graph never meets another run's master (the benches run
  the pipeline in process today, so no run starts one);
* the caches shared between processes are safe: the CoACD decompositions
  (``~/.cache/pr2_assembly/coacd``) are content-addressed and written atomically, numba's
  machine code (``__pycache__``) is written atomically by numba, the other caches live in memory;
* output folders are the caller's (one a run: :mod:`bench_all`).

Local workers run in parallel for real: each limits every numeric library to one thread
(:func:`one_thread_worker`: OpenBLAS otherwise runs a thread a core in each worker, and two
workers on two cores would fight over four threads); they are forked from this process once it
has imported the planners and warmed the robot model (:mod:`worker_preload`), so no worker
rebuilds those; ``cost(job)`` (expected seconds) starts the longest runs first, so that the
sweep does not end on one long run while the other workers idle. No lock is shared between
runs. Dask's nanny gives its worker processes the same one-thread environment.

Every finished run is appended at once to the sweep's partial log (:mod:`.partial`), from this
process whichever process ran it, so a sweep stopped (Ctrl-C, SIGTERM, SIGKILL) keeps its
finished runs, and ``--resume`` runs only the others.

On a cluster a run's task folder travels with the job as a :class:`TaskBundle` (the folder's
files, tar.gz), unpacked once per worker machine into a content-addressed folder, so a run needs
``pr2_assembly`` installed on the workers but no copy of the worlds. furniture-bench's make_task
gets its scene that way too, but reads FurnitureBench's files on the worker: each worker needs
them (``make setup``, or ``PR2_ASSEMBLY_FURNITURE_BENCH``), the same as the sweep's machine
(their digest is in the job's key: a worker's other copy makes other tasks, not reused ones).
"""

from __future__ import annotations

import ctypes
import gzip
import hashlib
import importlib
import io
import logging
import multiprocessing
import os
import shutil
import signal
import sys
import tarfile
import tempfile
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

from tqdm import tqdm

from pr2_assembly.bench import stopping
from pr2_assembly.bench.bench_data import DATA_DIR
from pr2_assembly.bench.partial import PartialLog
from pr2_assembly.bench.run_keys import job_keys

ROS_PORT_BASE = 11411  # above roscore's default 11311, which a user's own graph may hold
ONE_THREAD = {name: "1" for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")}
ONE_THREAD["NUMBA_NUM_THREADS"] = "1"
PRELOAD = "pr2_assembly.bench.worker_preload"
PR_SET_PDEATHSIG = 1  # linux/prctl.h
PARENT_GONE = 70  # a worker's exit status when its sweep died before it could watch for that
_LOG = logging.getLogger(__name__)


@dataclass(frozen=True)
class TaskBundle:
    """A task folder's files (tar.gz ``data``) and their SHA-256 ``digest``, to ship with a job."""

    name: str
    digest: str
    data: bytes


def bundle(folder: Path) -> TaskBundle:
    """Pack ``folder`` (a task folder) into a :class:`TaskBundle`; the digest, and the bytes,
    depend on the files' names and contents only (not their times or owners), so one folder
    packed twice, or on two machines, gives the same bundle."""
    folder = Path(folder)
    files = sorted(p for p in folder.rglob("*") if p.is_file())
    digest = hashlib.sha256()
    buffer = io.BytesIO()
    # gzip's own header holds a time too: mtime=0 keeps it out
    with (
        gzip.GzipFile(fileobj=buffer, mode="wb", mtime=0) as packed,
        tarfile.open(fileobj=packed, mode="w") as tar,
    ):
        for path in files:
            relative = path.relative_to(folder).as_posix()
            digest.update(relative.encode() + b"\0" + path.read_bytes())
            tar.add(path, arcname=relative, filter=_anonymous)
    return TaskBundle(folder.name, digest.hexdigest()[:16], buffer.getvalue())


def _anonymous(member: tarfile.TarInfo) -> tarfile.TarInfo:
    """A bundle's member without its time and owner (a file's mode stays)."""
    member.mtime, member.uid, member.gid, member.uname, member.gname = 0, 0, 0, "", ""
    return member


def unpack(task: TaskBundle, root: Path | None = None) -> Path:
    """The folder of ``task`` on this machine, unpacked once (atomically: first writer wins)."""
    root = Path(root or Path(tempfile.gettempdir()) / "pr2_assembly-tasks")
    target = root / task.digest / task.name
    if target.is_dir():
        return target
    target.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{task.name}.", dir=target.parent))
    try:
        with tarfile.open(fileobj=io.BytesIO(task.data), mode="r:gz") as tar:
            tar.extractall(staging, members=_safe_members(tar))
        staging.rename(target)
    except OSError:  # another worker unpacked the same digest first: identical content
        if not target.is_dir():
            raise
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return target


def _safe_members(tar: tarfile.TarFile) -> list[tarfile.TarInfo]:
    """The bundle's regular files and folders; a path leaving the folder is refused (this
    Python's tarfile predates ``filter="data"``)."""
    members = []
    for member in tar.getmembers():
        parts = Path(member.name).parts
        if Path(member.name).is_absolute() or ".." in parts or not (member.isfile() or member.isdir()):
            raise ValueError(f"task bundle: refusing member {member.name!r}")
        members.append(member)
    return members


def folder_name(folder) -> str:
    """The world name of a job's task folder (a path or a :class:`TaskBundle`)."""
    return folder.name if isinstance(folder, TaskBundle) else Path(folder).name


def isolated_call(fn: Callable, job, index: int):
    """``fn(job)`` with this run's own ROS master port (see the module docstring); the
    process's own ``ROS_MASTER_URI`` is back afterwards (a serial sweep runs in the caller's)."""
    before = os.environ.get("ROS_MASTER_URI")
    os.environ["ROS_MASTER_URI"] = f"http://localhost:{ROS_PORT_BASE + index}"
    try:
        return fn(job)
    finally:
        if before is None:
            os.environ.pop("ROS_MASTER_URI", None)
        else:
            os.environ["ROS_MASTER_URI"] = before


@dataclass(frozen=True)
class Options:
    """How and where a bench sweep runs: ``workers`` local processes (None: one a core) or a
    Dask ``scheduler`` (an address or a ``distributed.Client``); ``out_dir`` for the runs'
    output folders (None: ``out/bench/<data>``), ``data_dir`` for the saved data; ``command``
    and ``machine`` describe the sweep in its OMPL logs; ``partial`` saves each finished run
    (and gives back those saved before: ``--resume``); ``variant`` tells the sweep from its
    bench's default one (:meth:`named`)."""

    workers: int | None = None
    scheduler: object = ""
    out_dir: Path | None = None
    data_dir: Path = DATA_DIR
    command: str = ""
    machine: str = ""
    partial: PartialLog | None = None
    variant: str = ""

    def named(self, name: str) -> str:
        """The name of a file of this sweep (its data, database, OMPL logs' folder, figure):
        ``<name>-<variant>`` when the bench ran with other arguments than its defaults
        (``furniture_bench-scale4``), so two sweeps of one bench that compute other runs never
        write the same file; ``name`` itself for the default sweep."""
        return f"{name}-{self.variant}" if self.variant else name

    def engine(self) -> dict:
        """The keyword arguments of :func:`run_sweep` that choose where the runs go and where
        each finished run is saved."""
        return {"workers": self.workers, "scheduler": self.scheduler, "partial": self.partial}


def default_workers() -> int:
    """Worker processes when ``--workers`` is not given: the cores of this machine."""
    return os.cpu_count() or 1


def run_sweep(
    fn: Callable,
    jobs: Sequence,
    *,
    workers: int | None = None,
    scheduler: str = "",
    partial: PartialLog | None = None,
    desc: str = "bench",
    describe: Callable = str,
    cost: Callable | None = None,
    keep: Callable | None = None,
) -> list:
    """``[fn(job) for job in jobs]``, run on ``workers`` local processes or on ``scheduler``.

    ``scheduler`` is a Dask scheduler address (``tcp://HOST:8786``) or a
    ``distributed.Client``; ``describe(job)`` names a finished job on the progress bar;
    ``cost(job)`` (expected seconds) orders the runs, longest first (default: job order). The
    results are in job order whatever the order of the runs.

    ``partial``: every finished run is appended to it at once (:mod:`.partial`), and the runs
    of ``desc`` it saved before (``--resume``) are taken from it instead of run again. Ctrl-C
    or SIGTERM ends the workers and raises :exc:`.stopping.Stopped`, whose one line says how
    many runs are saved (the command prints it). ``keep(result)`` False: that result is not
    saved, so a resumed sweep runs its job again (a failure of the moment, not of the job).
    """
    keys = job_keys(jobs) if partial is not None else []
    reused = partial.reused(desc, keys) if partial is not None else {}
    results: list = [None] * len(jobs)
    for k, result in reused.items():
        results[k] = result
    order = [k for k in longest_first(jobs, cost) if k not in reused]
    ran, finished = 0, None
    with stopping.stopping() as stop:
        try:  # the pool's start too: stopped there, its workers end (finished.close)
            finished = _finished_runs(fn, jobs, order, workers, scheduler)
            with tqdm(total=len(jobs), initial=len(reused), desc=desc, unit="run", file=sys.stderr) as bar:
                for k, result in finished:
                    if stop.requested:  # asked during this run, which may have caught it: not saved
                        raise KeyboardInterrupt("stop asked")
                    results[k] = result
                    if partial is not None and (keep is None or keep(result)):
                        partial.append(desc, keys[k], result)
                    ran += 1
                    bar.set_postfix_str(describe(jobs[k]))
                    bar.update()
        except BaseException as error:
            if not (stop.requested or isinstance(error, KeyboardInterrupt)):
                raise  # a programming error: the saved runs stay, the error is the message
            line = _stopped_line(desc, len(jobs), ran + len(reused), partial)
            raise stopping.Stopped(line, stop.signum) from error  # numba makes a SystemError of it
        finally:
            if finished is not None:
                finished.close()  # before its end, it ends its workers at once
    return results


def _finished_runs(fn: Callable, jobs: Sequence, order: list[int], workers: int | None, scheduler):
    """A generator of ``(index, result)`` of the runs ``order`` as they finish."""
    if not order:
        return (pair for pair in ())
    if scheduler:
        return _run_dask(fn, jobs, order, scheduler)
    if (workers or default_workers()) <= 1:
        return ((k, isolated_call(fn, jobs[k], k)) for k in order)
    # the workers are forked here, before the progress bar's thread starts
    return _run_local(fn, jobs, order, workers or default_workers())


def _stopped_line(desc: str, total: int, saved: int, partial: PartialLog | None) -> str:
    """``stopped: ...``: how many runs are saved, and how to run the others."""
    if partial is None:
        return f"stopped: {desc}: {saved} of {total} runs finished, not saved (this sweep keeps none)"
    return (
        f"stopped: {desc}: {saved} of {total} runs saved in {partial.path}; the same "
        f"command with --resume runs only the other {total - saved}"
    )


def longest_first(jobs: Sequence, cost: Callable | None) -> list[int]:
    """The indices of ``jobs``, the highest ``cost`` first (ties, and no cost: job order)."""
    if cost is None:
        return list(range(len(jobs)))
    expected = [round(float(cost(job)), 3) for job in jobs]  # rounded: no order by float noise
    return sorted(range(len(jobs)), key=lambda k: (-expected[k], k))


def one_thread_worker(parent: int | None = None) -> None:
    """Initializer of a local worker process: one thread a numeric library (:data:`ONE_THREAD`
    for the libraries it loads from now on, threadpoolctl for those already loaded); it dies
    with ``parent``, the sweep's process (:func:`_die_with_parent`)."""
    # first: the sweep's process decides on Ctrl-C and SIGTERM and ends its workers
    # (_end_pool); the handler forked from it would make a traceback of the SIGTERM
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _die_with_parent(parent)
    from threadpoolctl import threadpool_limits

    os.environ.update(ONE_THREAD)
    threadpool_limits(limits=1)


def _die_with_parent(parent: int | None) -> None:
    """Linux: this worker is killed when the sweep's process (pid ``parent``) dies, even by
    SIGKILL, which leaves it no time to end its workers (they would run on, orphans, on shared
    cores). The sweep may die before ``prctl`` is called: then this process has been adopted
    already and exits at once (:data:`PARENT_GONE`)."""
    if not sys.platform.startswith("linux"):
        return
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL) != 0:
        errno = ctypes.get_errno()
        _LOG.warning("sweep worker %d: prctl(PR_SET_PDEATHSIG): %s", os.getpid(), os.strerror(errno))
    if parent is not None and os.getppid() != parent:
        os._exit(PARENT_GONE)


def _run_local(fn: Callable, jobs: Sequence, order: list[int], workers: int):
    """Fork the pool (from this process, warmed by :data:`PRELOAD` first), submit every run and
    return the runs as they finish (:class:`_PoolRuns`); stopped while it submits (Ctrl-C), the
    pool ends at once."""
    importlib.import_module(PRELOAD)
    context = multiprocessing.get_context("fork")  # the workers inherit the warm modules
    pool = ProcessPoolExecutor(
        max_workers=min(workers, max(len(jobs), 1)),
        mp_context=context,
        initializer=one_thread_worker,
        initargs=(os.getpid(),),
    )
    try:
        # the pool hands runs out in submission order: the longest are submitted first
        futures = {pool.submit(isolated_call, fn, jobs[k], k): k for k in order}
    except BaseException:
        _end_pool(pool)
        raise
    return _PoolRuns(pool, futures)


class _PoolRuns:
    """``(index, result)`` of the pool's runs as they finish. :meth:`close` before the last
    (Ctrl-C, SIGTERM, an error) ends the pool at once (:func:`_end_pool`), even when no run was
    taken yet (a generator not started would run no cleanup on close)."""

    def __init__(self, pool: ProcessPoolExecutor, futures: dict):
        self.pool, self.futures, self.done = pool, futures, False

    def __iter__(self):
        for future in as_completed(self.futures):
            yield self.futures[future], future.result()
        self.done = True
        self.pool.shutdown()

    def close(self) -> None:
        if not self.done:
            _end_pool(self.pool)


def _end_pool(pool: ProcessPoolExecutor) -> None:
    """Drop the runs not started and end the running ones: the pool's own shutdown would wait
    for every run submitted (hours of a sweep). ``pool._processes`` is private (Python 3.11 has
    no public API for the processes; 3.14 adds ``terminate_workers()``)."""
    processes = list((pool._processes or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        process.terminate()
    for process in processes:
        process.join(5)
        if process.is_alive():
            process.kill()
            process.join()


def _run_dask(fn: Callable, jobs: Sequence, order: list[int], scheduler):
    """Submit every run to the cluster; a generator of ``(index, result)`` as they finish."""
    from distributed import Client, as_completed

    client = scheduler if isinstance(scheduler, Client) else Client(scheduler)
    futures = []
    try:
        # pure=False: two jobs with equal arguments are still two runs; priority: longest first
        futures = [
            client.submit(isolated_call, fn, jobs[k], k, pure=False, priority=len(jobs) - rank)
            for rank, k in enumerate(order)
        ]
        index = {future.key: k for future, k in zip(futures, order)}
        for future in as_completed(futures):
            yield index[future.key], future.result()
    finally:  # stopped early: the cluster drops the runs left (a shared cluster runs on)
        client.cancel([f for f in futures if not f.done()])
        if client is not scheduler:
            client.close()
