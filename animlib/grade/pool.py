"""Grade many units in parallel: a local process pool or a Dask cluster, results as they finish.

A *unit* is one student's one lesson (:class:`Unit`). :func:`run_units` grades a list of them
with :func:`animlib.grade.run.grade_unit` and calls ``on_result(unit, result)`` in the calling
process as each one finishes (so one process writes the gradebook, while the others work):

- ``workers=1``: one after the other in this process (each notebook still runs in a kernel
  process of its own, see :mod:`animlib.grade.run`);
- ``workers=N``: a :class:`~concurrent.futures.ProcessPoolExecutor` of N spawned processes. A
  process that dies (killed, out of memory) breaks the pool: the units that were in flight are
  then graded one at a time, each in a fresh process, and one that kills its process again is
  tried at most ``retries`` more times, then gets an error result; the others go on;
- ``scheduler=ADDRESS`` (``tcp://host:8786``, or ``"local"`` for a
  :class:`~dask.distributed.LocalCluster` of ``workers`` processes, or a ``Client``): each unit is
  one Dask task; the notebooks travel as bytes (the workers need not see this machine's files)
  and the results are collected with :func:`~dask.distributed.as_completed`. A worker lost
  mid-run has its units rescheduled on the others by the scheduler, and a task that raises is
  retried (``retries=`` on ``submit``).

A grader that raises does not stop the run: that unit gets ``notebook_error`` naming the
exception and no verdicts (reported as errors). :class:`Progress` prints students done and the
time left.
"""
from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import shutil
import sys
import tempfile
import time
import traceback
import uuid
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from .gradebook import utc_now
from .run import Limits, UnitResult

__all__ = ["Unit", "run_units", "Progress", "error_result"]


@dataclass(frozen=True)
class Unit:
    """One student's one lesson: the student's notebook and the teacher's."""

    student: str
    lesson: str
    notebook: Path
    teacher: Path


def error_result(unit: Unit, message: str, seconds: float = 0.0) -> UnitResult:
    """A result with no verdicts and ``notebook_error = message`` (every exercise an error).

    Parameters
    ----------
    unit : Unit
    message : str
        Why it could not be graded.
    seconds : float
        Time spent on it, s.

    Returns
    -------
    animlib.grade.run.UnitResult
    """
    now = utc_now()
    return UnitResult(student=unit.student, lesson=unit.lesson, verdicts=[],
                      notebook_error=message, seconds=seconds, started=now, finished=now)


def _default_grader():
    from .run import grade_unit
    return grade_unit


def _grade_paths(grader, notebook: str, teacher: str, student: str, limits: Limits) -> dict:
    """Grade one unit from files; returns ``UnitResult.to_dict()`` (also on a grader error)."""
    t0 = time.perf_counter()
    try:
        res = grader(Path(notebook), Path(teacher), student=student, limits=limits)
        return res.to_dict()
    except Exception as exc:  # the grader's own failure is this unit's error, not the run's
        unit = Unit(student, Path(teacher).stem, Path(notebook), Path(teacher))
        tb = traceback.format_exception_only(type(exc), exc)[-1].strip()
        return error_result(unit, f"the grader failed: {tb}", time.perf_counter() - t0).to_dict()


def _grade_bytes(grader, nb_name: str, nb_data: bytes, teacher_name: str, teacher_data: bytes,
                 student: str, limits: Limits) -> dict:
    """A Dask task: write both notebooks into a scratch folder on the worker, grade, clean up."""
    folder = Path(tempfile.mkdtemp(prefix="animlib-grade-task-"))
    try:
        (folder / "student").mkdir()
        (folder / "teacher").mkdir()
        nb = folder / "student" / nb_name
        nb.write_bytes(nb_data)
        teacher = folder / "teacher" / teacher_name
        teacher.write_bytes(teacher_data)
        return _grade_paths(grader, str(nb), str(teacher), student, limits)
    finally:
        shutil.rmtree(folder, ignore_errors=True)


class Progress:
    """Students done, notebooks done and the time left, on one line of ``stream``.

    On a terminal the line is rewritten in place; elsewhere a line is printed each time a
    student is complete. The time left is the time so far per notebook times the notebooks left.
    """

    def __init__(self, units: list[Unit], *, stream=None, label: str = "grading"):
        self.stream = sys.stderr if stream is None else stream
        self.label = label
        self.left: dict[str, int] = {}
        for u in units:
            self.left[u.student] = self.left.get(u.student, 0) + 1
        self.n_students = len(self.left)
        self.total = len(units)
        self.done = 0
        self.errors = 0
        self.t0 = time.perf_counter()
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())

    @property
    def students_done(self) -> int:
        return sum(1 for n in self.left.values() if n == 0)

    def seconds_left(self) -> float | None:
        """The time left, s, at the pace so far.

        Returns
        -------
        float or None
            ``None`` before the first notebook is done.
        """
        if not self.done:
            return None
        return (time.perf_counter() - self.t0) / self.done * (self.total - self.done)

    def line(self) -> str:
        """The progress line.

        Returns
        -------
        str
            ``grading: 3/50 students, 9/150 notebooks (1 with errors), 4:10 left``.
        """
        left = self.seconds_left()
        eta = "…" if left is None else f"{int(left) // 60}:{int(left) % 60:02d}"
        return (f"{self.label}: {self.students_done}/{self.n_students} students, "
                f"{self.done}/{self.total} notebooks ({self.errors} with errors), {eta} left")

    def __call__(self, unit: Unit, result: UnitResult) -> None:
        self.done += 1
        self.errors += result.notebook_error is not None
        self.left[unit.student] -= 1
        if self.tty:
            end = "\n" if self.done == self.total else ""
            print("\r" + self.line() + "   ", end=end, file=self.stream, flush=True)
        elif self.left[unit.student] == 0:
            print(self.line(), file=self.stream, flush=True)


def _run_serial(units, grader, limits, on_result):
    for u in units:
        d = _grade_paths(grader, str(u.notebook), str(u.teacher), u.student, limits)
        on_result(u, UnitResult.from_dict(d))


def _run_pool(units, workers, grader, limits, on_result, retries):
    # At most `workers` units are in flight, so when a process dies (the pool breaks) the
    # suspects are known: each is then graded alone in a pool of its own, where a death is its
    # own (tried `retries` more times); the units that never started go back in the queue.
    ctx = multiprocessing.get_context("spawn")
    queue, solo = deque(range(len(units))), deque()
    attempts = dict.fromkeys(range(len(units)), 0)

    def submit(pool, i):
        u = units[i]
        return pool.submit(_grade_paths, grader, str(u.notebook), str(u.teacher), u.student,
                           limits)

    while queue or solo:
        if solo:
            i = solo.popleft()
            with cf.ProcessPoolExecutor(max_workers=1, mp_context=ctx) as pool:
                try:
                    d = submit(pool, i).result()
                except cf.process.BrokenProcessPool:
                    attempts[i] += 1
                    if attempts[i] > retries:
                        on_result(units[i], error_result(
                            units[i], f"the grading process died {attempts[i]} times on this "
                            "notebook (killed, or out of memory)"))
                    else:
                        solo.append(i)
                    continue
            on_result(units[i], UnitResult.from_dict(d))
            continue
        with cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
            inflight: dict = {}
            broken = False
            while (queue or inflight) and not broken:
                while queue and len(inflight) < workers:
                    i = queue.popleft()
                    try:
                        inflight[submit(pool, i)] = i
                    except cf.process.BrokenProcessPool:
                        queue.appendleft(i)
                        broken = True
                        break
                if not inflight:
                    break
                done, _ = cf.wait(list(inflight), return_when=cf.FIRST_COMPLETED)
                for fut in done:
                    i = inflight.pop(fut)
                    try:
                        d = fut.result()
                    except cf.process.BrokenProcessPool:
                        broken = True
                        solo.append(i)
                        continue
                    on_result(units[i], UnitResult.from_dict(d))
            if broken:
                solo.extend(inflight.values())


def _run_dask(units, scheduler, workers, grader, limits, on_result, retries):
    from dask.distributed import Client, LocalCluster, as_completed

    cluster = client = None
    own = False
    if isinstance(scheduler, Client):
        client = scheduler
    elif scheduler == "local":
        cluster = LocalCluster(n_workers=max(1, workers), threads_per_worker=1, processes=True,
                               dashboard_address=":0")
        client, own = Client(cluster), True
    else:
        client, own = Client(scheduler), True
    try:
        run_id = uuid.uuid4().hex[:8]
        futs = {}
        for i, u in enumerate(units):
            fut = client.submit(_grade_bytes, grader, u.notebook.name, u.notebook.read_bytes(),
                                u.teacher.name, u.teacher.read_bytes(), u.student, limits,
                                key=f"grade-{run_id}-{i}", retries=retries, pure=False)
            futs[fut] = i
        for fut in as_completed(list(futs)):
            u = units[futs[fut]]
            try:
                res = UnitResult.from_dict(fut.result())
            except Exception as exc:  # KilledWorker after too many lost workers, a cancel ...
                res = error_result(u, f"the cluster could not grade it: {type(exc).__name__}: "
                                   f"{exc}")
            on_result(u, res)
    finally:
        if own:
            client.close()
        if cluster is not None:
            cluster.close()


def run_units(units: list[Unit], *, workers: int = 1, scheduler=None,
              limits: Limits | None = None,
              on_result: Callable[[Unit, UnitResult], None] | None = None,
              grader: Callable | None = None, retries: int = 2) -> list[UnitResult]:
    """Grade every unit; call ``on_result`` in this process as each finishes.

    Parameters
    ----------
    units : list[Unit]
    workers : int
        Local processes (``>= 1``); with ``scheduler="local"`` the Dask workers.
    scheduler : str or dask.distributed.Client, optional
        A Dask scheduler's address, ``"local"``, or a client; ``None``: local processes.
    limits : Limits, optional
        Passed to the grader (default ``Limits()``).
    on_result : callable, optional
        ``on_result(unit, result)``, called in the finishing order.
    grader : callable, optional
        ``grader(notebook, lesson, *, student, limits) -> UnitResult``; default
        :func:`animlib.grade.run.grade_unit`. Must be importable by the workers (module level).
    retries : int
        How many more times a unit is tried after its process or Dask task died.

    Returns
    -------
    list[UnitResult]
        In the order of ``units``.

    Raises
    ------
    ValueError
        ``workers < 1`` or ``retries < 0``.
    """
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
    if isinstance(retries, bool) or not isinstance(retries, int) or retries < 0:
        raise ValueError(f"retries must be an integer >= 0, got {retries!r}")
    limits = Limits() if limits is None else limits
    grader = _default_grader() if grader is None else grader
    results: dict[Unit, UnitResult] = {}

    def collect(u: Unit, r: UnitResult) -> None:
        results[u] = r
        if on_result is not None:
            on_result(u, r)

    units = list(units)
    if len(set(units)) != len(units):
        raise ValueError("units: the same student's lesson is listed twice")
    if scheduler is not None:
        _run_dask(units, scheduler, workers, grader, limits, collect, retries)
    elif workers == 1 or len(units) <= 1:
        _run_serial(units, grader, limits, collect)
    else:
        _run_pool(units, min(workers, len(units)), grader, limits,
                  collect, retries)
    return [results[u] for u in units]
