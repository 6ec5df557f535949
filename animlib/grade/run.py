"""Grade one unit: one student's one lesson notebook, executed safely, its checkers re-run.

:func:`grade_unit` (issue 17 §1–2) works in five steps:

1. **What to grade** comes from the teacher's lesson, which is trusted and never executed:
   each ``check.expect(check.<name>(<fn>, ...))`` cell is an exercise, named by the
   ``### Exercise N`` heading above it (:func:`animlib.grade.exercises.lesson_exercises`).
2. **The student's notebook** is read once (never written; its saved outputs are ignored) and
   its code cells run top to bottom in a fresh kernel, in a new temporary folder holding a
   read-only copy of it: cwd, ``HOME`` and ``TMPDIR`` there, a minimal headless environment
   (no variable of the grader's shell but ``PATH``, locale, ``PYTHONPATH``), the kernel
   confined before its first line (:mod:`animlib.grade.sandbox`: ``RLIMIT_AS`` memory
   limit, no writing outside the temporary folder where Landlock exists). A failing cell does
   not stop the rest (like nbgrader's ``allow_errors``); a cell past ``cell_seconds`` is
   interrupted and the notebook goes on -- unless the kernel does not answer within
   ``execute.GRACE_SECONDS`` (the loop swallows ``KeyboardInterrupt``): then it is ended and
   the cells after it do not run; so do they when ``notebook_seconds`` is up or the kernel
   dies (``os._exit``, a crash; ``sys.exit()`` in a cell is just an error of that cell).
   Output is cut after ``output_bytes`` per notebook, in the kernel (``print`` floods) and
   again in the grader as it arrives; a message over ``execute.MAX_MESSAGE_BYTES`` (a huge
   ``display``) makes ZeroMQ drop the kernel's channel, so the grader's memory stays small and
   the rest of that notebook is stopped (:mod:`animlib.grade.execute`).
3. **The functions** an exercise names are taken from the kernel with cloudpickle (by value:
   a function of the notebook travels with the globals and helpers it uses, modules by
   name) right after each cell that defines one, and once more at the end; so when the
   notebook is stopped, what it defined before still counts.
4. **Each checker** runs in a clean, confined Python process of its own
   (:mod:`animlib.grade._checker`): a fresh ``import animlib``, the checker looked up before
   the function is loaded, a ``check_seconds`` limit. Whatever the notebook did to
   ``animlib`` or ``animlib.check`` in its kernel is not there, and a saved output or an
   edited "passed" text counts for nothing.
5. **The verdict** of each exercise, with the failed sub-tests, the checker's message, the
   seconds the check took (the checker's call and its card, not the process start), the
   card's HTML with its picture embedded, and the normalised source of the student's
   function (:func:`animlib.grade.exercises.normalised_source`) for the report of identical
   solutions.

Verdicts the grader gives itself: a name the notebook never defines is **"not attempted"**
when the notebook ran to its end (the exercise's cells deleted, or the function renamed: the
message says which name is missing) and **"error"** when the notebook was stopped before
(time limit, dead kernel: the message says where and why); a function cloudpickle cannot
take (it uses a lock, an open file, ...) is an "error" naming the reason. A stub (the
student copy's ``raise NotImplementedError``) is "not attempted" by the checker's own rule.
``UnitResult.notebook_error`` lists what stopped or cut the run and the first cells that
raised; ``None`` when every cell ran cleanly.
"""
from __future__ import annotations

import base64
import json
import math
import os
import pickle
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from datetime import datetime, timezone
from pathlib import Path

from .execute import MAX_PICKLE_BYTES, Run, execute

__all__ = ["ExerciseVerdict", "Limits", "UnitResult", "grade_unit", "STATUSES"]

#: the four verdicts an exercise can get
STATUSES = ("passed", "failed", "error", "not attempted")


@dataclass
class Limits:
    """Resource limits of one unit (a teacher can override them from the command line).

    Attributes
    ----------
    cell_seconds : float
        Wall-clock limit of one notebook cell, s.
    notebook_seconds : float
        Wall-clock limit of the whole notebook (all cells together), s.
    memory_mb : int
        Address-space limit (``RLIMIT_AS``) of the kernel and of each checker process, MiB.
    output_bytes : int
        Most bytes of output kept per notebook; the rest is cut off.
    check_seconds : float
        Wall-clock limit of one checker process (start-up, the check, its picture), s.
    """

    cell_seconds: float = 120.0
    notebook_seconds: float = 600.0
    memory_mb: int = 3072
    output_bytes: int = 2_000_000
    check_seconds: float = 120.0


#: the limits :func:`grade_unit` uses when none are given
DEFAULT_LIMITS = Limits()


@dataclass
class ExerciseVerdict:
    """The grader's verdict on one exercise."""

    exercise: str
    checker: str
    status: str
    failed_subtests: list[str] = field(default_factory=list)
    message: str = ""
    seconds: float = 0.0
    card_html: str = ""
    source: str = ""

    def to_dict(self) -> dict:
        """This verdict as a dict.

        Returns
        -------
        dict
            JSON-safe (str, float, list of str only).
        """
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> ExerciseVerdict:
        """The verdict :meth:`to_dict` wrote.

        Parameters
        ----------
        d : dict
            The fields; an unknown or missing field is a ``TypeError``.

        Returns
        -------
        ExerciseVerdict
        """
        d = dict(d)
        d["failed_subtests"] = list(d.get("failed_subtests", []))
        return cls(**d)


@dataclass
class UnitResult:
    """Everything the grader learnt about one student's one lesson."""

    student: str
    lesson: str
    verdicts: list[ExerciseVerdict]
    notebook_error: str | None
    seconds: float
    started: str
    finished: str

    def to_dict(self) -> dict:
        """This unit as a dict.

        Returns
        -------
        dict
            JSON-safe (str, float, list, dict, None only); ``verdicts`` a list of dicts.
        """
        d = asdict(self)
        d["verdicts"] = [v.to_dict() for v in self.verdicts]
        return d

    @classmethod
    def from_dict(cls, d: dict) -> UnitResult:
        """The unit :meth:`to_dict` wrote.

        Parameters
        ----------
        d : dict
            The fields, ``verdicts`` as dicts; an unknown or missing field is a ``TypeError``.

        Returns
        -------
        UnitResult
        """
        d = dict(d)
        d["verdicts"] = [ExerciseVerdict.from_dict(v) for v in d.get("verdicts", [])]
        return cls(**d)


# --------------------------------------------------------------------------- checking

#: the largest student notebook the grader reads, bytes
MAX_NOTEBOOK_BYTES = 100 * 2**20


def _check(ex, functions: list[bytes], folder: Path, limits: Limits) -> dict:
    """Run ``check.<ex.checker>`` on the unpickled functions in a clean confined process."""
    from .sandbox import child_env

    folder.mkdir(parents=True)
    (folder / "input.pickle").write_bytes(pickle.dumps({
        "checker": ex.checker, "functions": functions, "args": ex.args, "kwargs": ex.kwargs}))
    env = child_env(folder / "home")
    cmd = [sys.executable, "-m", "animlib.grade._checker", "--memory-mb",
           str(limits.memory_mb), "--folder", str(folder)]
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, env=env, cwd=folder, stdin=subprocess.DEVNULL,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    timed_out = False
    try:
        proc.wait(timeout=limits.check_seconds)
    except subprocess.TimeoutExpired:
        timed_out = True
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        proc.wait()
    seconds = time.perf_counter() - t0
    res = folder / "result.json"
    if timed_out:
        return {"status": "error", "failed": [], "card_html": "", "seconds": seconds,
                "message": f"the check did not finish within {limits.check_seconds:g} s"}
    try:
        if res.stat().st_size > 4 * MAX_PICKLE_BYTES:
            raise ValueError("too large")
        out = json.loads(res.read_text(encoding="utf-8"))
        if out.get("status") not in STATUSES:
            raise ValueError(f"status {out.get('status')!r}")
        return out
    except (OSError, ValueError, AttributeError) as exc:
        tail = ""
        try:
            with open(folder / "log.txt", "rb") as f:
                f.seek(max(0, (folder / "log.txt").stat().st_size - 600))
                tail = f.read().decode("utf-8", "replace").strip()
        except OSError:
            pass
        how = (f"ended with code {proc.returncode}" if proc.returncode else "ended")
        msg = (f"the check's process {how} without a verdict ({type(exc).__name__}: {exc}); "
               "did the function end the process or exhaust its memory?")
        if tail:
            msg += f" Last output: {tail[-400:]}"
        return {"status": "error", "failed": [], "card_html": "", "seconds": seconds,
                "message": msg}


def _card(ex, status: str, message: str) -> str:
    """A card for a verdict the grader gives without running the checker."""
    import html

    colour = "#6e7781" if status == "not attempted" else "#cf222e"
    return (f"<div class='animlib-check' data-status='{html.escape(status)}' "
            f"style='border:2px solid {colour};border-radius:6px;padding:6px 10px;margin:4px 0'>"
            f"<div style='font-weight:bold;color:{colour}'>check.{html.escape(ex.checker)}: "
            f"{html.escape(status)}</div><div>{html.escape(message)}</div></div>")


def _verdict(ex, run: Run, source: str, folder: Path, limits: Limits) -> ExerciseVerdict:
    def given(status: str, message: str) -> ExerciseVerdict:
        return ExerciseVerdict(ex.exercise, ex.checker, status, [], message, 0.0,
                               _card(ex, status, message), source)

    functions = []
    for name in ex.functions:
        entry = run.snapshots.get(name)
        if entry is None or entry.get("missing"):
            if run.unreadable:
                return given("error", run.stopped)
            if run.stopped:
                return given("error", f"{name} was not graded: the notebook stopped before "
                                      f"it was taken ({run.stopped})")
            return given("not attempted", f"the notebook defines no {name} (the exercise's "
                                          "cell deleted, or the function renamed?)")
        if "error" in entry:
            return given("error", f"{name} could not be taken from the notebook's kernel "
                                  f"(cloudpickle: {entry['error']})")
        try:
            functions.append(base64.b64decode(entry["pickle"], validate=True))
        except (KeyError, TypeError, ValueError):
            return given("error", f"{name}: the grader could not read its pickle")
    out = _check(ex, functions, folder, limits)
    status = out["status"]
    failed = [str(s) for s in out.get("failed", [])] if status in ("failed", "error") else []
    return ExerciseVerdict(ex.exercise, ex.checker, status, failed,
                           str(out.get("message", ""))[:4000], float(out.get("seconds", 0.0)),
                           str(out.get("card_html", "")) or _card(ex, status,
                                                                   out.get("message", "")),
                           source)


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def grade_unit(notebook: Path, lesson: Path, *, student: str,
               limits: Limits = DEFAULT_LIMITS) -> UnitResult:
    """Grade one student's one lesson: execute the notebook safely, re-run its checkers.

    Parameters
    ----------
    notebook : path
        The student's notebook. Read once, never written, never executed in its folder.
    lesson : path
        The teacher's notebook of the same lesson (trusted, not executed): which exercises,
        checkers and function names (:func:`animlib.grade.exercises.lesson_exercises`).
    student : str
        The student's name or id, copied into the result.
    limits : Limits
        Time, memory and output limits.

    Returns
    -------
    UnitResult
        One verdict per exercise of the lesson, in its order (see the module docstring).

    Raises
    ------
    ValueError
        If ``lesson`` cannot be read or has no exercise, or a limit is out of range. A broken
        or hostile *student* notebook never raises: it gets error verdicts.
    """
    from .exercises import lesson_exercises, normalised_source

    t0 = time.perf_counter()
    started = _now()
    _check_limits(limits)
    exercises = lesson_exercises(lesson)
    names = tuple(dict.fromkeys(n for ex in exercises for n in ex.functions))
    notebook = Path(notebook)
    cells, numbers, unreadable = _read_student(notebook)
    tmp = Path(tempfile.mkdtemp(prefix="animlib-grade-"))
    try:
        for d in ("work", "home", "checks"):
            (tmp / d).mkdir()
        if unreadable:
            run = Run(stopped=unreadable, unreadable=True)
        else:
            copy = tmp / "work" / notebook.name
            copy.write_bytes(notebook.read_bytes())
            copy.chmod(0o444)
            run = execute(cells, numbers, names, tmp, limits)
        verdicts = [_verdict(ex, run, normalised_source(cells, ex.functions),
                             tmp / "checks" / str(i), limits) for i, ex in enumerate(exercises)]
    finally:
        _remove(tmp)
    problems = ([run.stopped] if run.stopped else []) + run.problems
    return UnitResult(student, Path(lesson).stem, verdicts,
                      "; ".join(problems) if problems else None,
                      time.perf_counter() - t0, started, _now())


def _check_limits(limits: Limits) -> None:
    from .sandbox import MIN_MEMORY_MB

    for name in ("cell_seconds", "notebook_seconds", "check_seconds"):
        v = getattr(limits, name)
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ValueError(f"limits.{name}: must be a positive number of seconds, got {v!r}")
    if not isinstance(limits.memory_mb, int) or limits.memory_mb < MIN_MEMORY_MB:
        raise ValueError(f"limits.memory_mb: must be an integer ≥ {MIN_MEMORY_MB}, "
                         f"got {limits.memory_mb!r}")
    if not isinstance(limits.output_bytes, int) or limits.output_bytes < 0:
        raise ValueError(f"limits.output_bytes: must be an integer ≥ 0, got "
                         f"{limits.output_bytes!r}")


def _read_student(notebook: Path) -> tuple[list[str], list[int], str]:
    """The code cells of the student's notebook (outputs ignored) and their indices in it, or
    why it cannot be read."""
    import nbformat

    try:
        size = notebook.stat().st_size
        if size > MAX_NOTEBOOK_BYTES:
            return [], [], f"the notebook has {size} bytes, more than {MAX_NOTEBOOK_BYTES}"
        nb = nbformat.reads(notebook.read_bytes().decode("utf-8"), as_version=4)
        code = [(k, c.source) for k, c in enumerate(nb.cells) if c.cell_type == "code"]
        return [src for _, src in code], [k for k, _ in code], ""
    except Exception as exc:  # noqa: BLE001 - any broken file, in words
        return [], [], f"the notebook cannot be read ({type(exc).__name__}: {str(exc)[:300]})"


def _remove(tmp: Path) -> None:
    """Remove the unit's folder, also what the notebook made unreadable."""
    for root, dirs, _files in os.walk(tmp):
        for d in dirs:
            try:
                os.chmod(os.path.join(root, d), 0o700, follow_symlinks=False)
            except OSError:
                pass
    shutil.rmtree(tmp, ignore_errors=True)
