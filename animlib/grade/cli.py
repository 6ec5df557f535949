"""``python -m animlib.grade SUBMISSIONS OUT``: grade a class and write what the teacher needs.

Usage::

    python -m animlib.grade SUBMISSIONS OUT [--lessons DIR] [--weights FILE] [--workers N]
                            [--scheduler ADDRESS] [--cell-seconds S] [--notebook-seconds S]
                            [--memory-mb MB] [--output-bytes B]

SUBMISSIONS holds one folder or one zip per student (:mod:`animlib.grade.submissions`); each
notebook that matches a teacher's lesson (``--lessons``, default the repository's
``notebooks/``) is executed and its checkers re-run (:mod:`animlib.grade.run`), in parallel
(:mod:`animlib.grade.pool`). OUT receives::

    grades.csv              one row per student, one column per exercise, points and percent
    gradebook.sqlite        every verdict, updated by each re-run (animlib.grade.gradebook)
    feedback/<student>.html the page to hand back: summary, then the checkers' cards by lesson
    identical.csv, .html    students who handed in the same source for an exercise
    weights-used.ini        the weights used, to copy, edit and pass back with --weights

OUT may not be inside SUBMISSIONS. Running again into the same OUT updates the gradebook: the
students and lessons graded now are replaced, the others kept (and reported).
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import time
from pathlib import Path

from animlib._atomic import UnsafeDestination, check_destination, write_text

from .feedback import feedback_page, write_feedback
from .gradebook import Gradebook, utc_now
from .pool import Progress, Unit, error_result, run_units
from .report import (grade_table, identical_groups, lesson_exercises, lesson_title,
                     load_weights, weights_ini, write_grades_csv, write_identical)
from .run import Limits
from .submissions import discover, teacher_lessons

__all__ = ["main", "grade_class", "write_outputs", "default_lessons"]


def default_lessons() -> Path | None:
    """The repository's ``notebooks/`` folder next to the package, if there is one.

    Returns
    -------
    Path or None
    """
    folder = Path(__file__).resolve().parents[2] / "notebooks"
    return folder if folder.is_dir() else None


def write_outputs(gb: Gradebook, out: Path, exercises, titles: dict[str, str]) -> dict:
    """Write grades.csv, the feedback pages, the identical solutions and weights-used.ini.

    Everything comes from the gradebook (so every student it holds is reported).

    Parameters
    ----------
    gb : Gradebook
    out : Path
        The output folder.
    exercises : list of animlib.grade.report.Exercise
        The graded exercises with their weights, in column order.
    titles : dict[str, str]
        Lesson stem -> title.

    Returns
    -------
    dict
        ``csv``, ``feedback`` (list of paths), ``identical`` (csv, html), ``weights``, ``rows``.
    """
    students = [dict(s) for s in gb.students()]
    verdicts = gb.verdicts()
    units = [dict(u) for u in gb.units()]
    rows = grade_table(exercises, students, verdicts, units)
    csv_path = write_grades_csv(out / "grades.csv", exercises, rows)
    now = utc_now()
    pages = []
    for s in students:
        name = s["student"]
        page = feedback_page(name, exercises, [v for v in verdicts if v["student"] == name],
                             [u for u in units if u["student"] == name], lessons=titles,
                             problem=s["problem"], graded=now)
        pages.append(write_feedback(out / "feedback", name, page))
    identical = write_identical(out, identical_groups(verdicts))
    weights = write_text(out / "weights-used.ini", weights_ini(exercises))
    return {"csv": csv_path, "feedback": pages, "identical": identical, "weights": weights,
            "rows": rows}


def grade_class(submissions, out, *, lessons=None, weights=None, workers: int = 1,
                scheduler=None, limits: Limits | None = None, grader=None,
                progress_stream=None) -> dict:
    """Grade every submission in ``submissions`` into ``out`` (what the command does).

    Parameters
    ----------
    submissions, out : path-like
        The class's folder and the output folder (created; not inside ``submissions``).
    lessons : path-like, optional
        The teacher's lessons (default :func:`default_lessons`).
    weights : path-like, optional
        The weights INI file (:func:`animlib.grade.report.load_weights`).
    workers, scheduler, limits, grader
        See :func:`animlib.grade.pool.run_units`.
    progress_stream : file, optional
        Where the progress line goes (default stderr).

    Returns
    -------
    dict
        :func:`write_outputs`'s dict plus ``run`` (its id), ``units`` and ``seconds``.

    Raises
    ------
    ValueError
        A bad folder, lesson folder, weights file, or OUT inside SUBMISSIONS.
    """
    t0 = time.perf_counter()
    submissions = Path(os.fspath(submissions))
    out = Path(os.fspath(out))
    if not submissions.is_dir():
        raise ValueError(f"SUBMISSIONS: {submissions} is not a folder")
    check_destination(submissions, out, what="OUT")
    lesson_dir = default_lessons() if lessons is None else Path(os.fspath(lessons))
    if lesson_dir is None:
        raise ValueError("--lessons: give the folder of the teacher's lesson notebooks")
    taught = teacher_lessons(lesson_dir)
    exercises = [x for p in taught.values() for x in lesson_exercises(p)]
    load_weights(weights, exercises)
    titles = {stem: lesson_title(p) for stem, p in taught.items()}
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="animlib-grade-") as work, \
            Gradebook(out / "gradebook.sqlite") as gb:
        subs = discover(submissions, taught, work)
        for stem, path in taught.items():
            gb.set_lesson(stem, str(path), titles[stem], [x for x in exercises if x.lesson == stem])
        units, shown = [], {}
        for sub in subs:
            for stem, nb in sub.notebooks.items():
                u = Unit(sub.student, stem, nb, taught[stem])
                units.append(u)
                try:
                    shown[u] = f"{sub.source.name}/{nb.relative_to(sub.source)}"
                except ValueError:  # extracted from a zip
                    shown[u] = f"{sub.source.name}:{nb.name}"
        sched = scheduler if scheduler is None or isinstance(scheduler, str) else "client"
        run = gb.start_run(submissions=str(submissions), lessons=str(lesson_dir),
                           workers=workers, scheduler=sched, units=len(units))
        for sub in subs:
            gb.set_student(sub.student, sub.source.name, sub.problem)
            for stem, note in sub.notes.items():  # not graded: several candidate notebooks
                unit = Unit(sub.student, stem, sub.source, taught[stem])
                gb.record(error_result(unit, note), run=run, notebook=sub.source.name)
            keep = set(sub.notebooks) | set(sub.notes)
            for row in gb.units(sub.student):
                if row["lesson"] not in keep:  # handed in before, not any more
                    gb.forget_unit(sub.student, row["lesson"])
        progress = Progress(units, stream=progress_stream)

        def on_result(u, r):
            gb.record(r, run=run, notebook=shown[u])
            progress(u, r)

        try:
            run_units(units, workers=workers, scheduler=scheduler, limits=limits,
                      on_result=on_result, grader=grader)
        except BaseException:
            gb.finish_run(run, "interrupted")
            raise
        gb.finish_run(run)
        written = write_outputs(gb, out, exercises, titles)
    written.update(run=run, units=len(units), seconds=time.perf_counter() - t0)
    return written


def _positive(kind):
    def parse(text: str):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not (isinstance(v, int) or math.isfinite(v)) or v <= 0:
            raise argparse.ArgumentTypeError(f"{text!r} must be > 0")
        return v
    return parse


def build_parser() -> argparse.ArgumentParser:
    d = Limits()
    p = argparse.ArgumentParser(
        prog="python -m animlib.grade",
        description="Grade a class: execute every student's lesson notebooks safely, re-run the "
                    "checkers, write grades.csv, a gradebook, feedback pages and a report of "
                    "identical solutions into OUT.")
    p.add_argument("submissions", metavar="SUBMISSIONS",
                   help="folder with one folder or one .zip per student")
    p.add_argument("out", metavar="OUT", help="output folder (created; updated when re-run)")
    p.add_argument("--lessons", metavar="DIR", help="the teacher's lesson notebooks "
                   "(default: the repository's notebooks/)")
    p.add_argument("--weights", metavar="FILE", help="INI file of exercise weights "
                   "(OUT/weights-used.ini shows the format and the defaults)")
    p.add_argument("--workers", type=_positive(int), default=os.cpu_count() or 1, metavar="N",
                   help="notebooks graded at once (default: the number of cores)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="a Dask scheduler (tcp://host:8786), "
                   "or 'local' for a local Dask cluster of --workers processes")
    p.add_argument("--cell-seconds", type=_positive(float), default=d.cell_seconds,
                   help=f"time limit of one cell, s (default {d.cell_seconds:g})")
    p.add_argument("--notebook-seconds", type=_positive(float), default=d.notebook_seconds,
                   help=f"time limit of one notebook, s (default {d.notebook_seconds:g})")
    p.add_argument("--memory-mb", type=_positive(int), default=d.memory_mb,
                   help=f"memory limit of one notebook, MiB (default {d.memory_mb})")
    p.add_argument("--output-bytes", type=_positive(int), default=d.output_bytes,
                   help=f"output kept per notebook, bytes (default {d.output_bytes})")
    return p


def main(argv=None) -> int:
    """The command.

    Parameters
    ----------
    argv : list of str, optional
        The arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit status: 0 graded (whatever the verdicts), 2 bad arguments or input.
    """
    args = build_parser().parse_args(argv)
    limits = Limits(cell_seconds=args.cell_seconds, notebook_seconds=args.notebook_seconds,
                    memory_mb=args.memory_mb, output_bytes=args.output_bytes)
    try:
        res = grade_class(args.submissions, args.out, lessons=args.lessons,
                          weights=args.weights, workers=args.workers,
                          scheduler=args.scheduler, limits=limits)
    except (ValueError, UnsafeDestination) as exc:
        print(f"animlib.grade: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # OUT is a file, a folder cannot be written, ...
        print(f"animlib.grade: error: {exc.strerror or exc}: {exc.filename or ''}",
              file=sys.stderr)
        return 2
    out = Path(args.out)
    print(f"graded {len(res['rows'])} students ({res['units']} notebooks) in "
          f"{res['seconds']:.0f} s:\n  {res['csv']}\n  {out / 'gradebook.sqlite'}\n"
          f"  {out / 'feedback'}/ ({len(res['feedback'])} pages)\n  {res['identical'][0]}\n"
          f"  {res['weights']}")
    return 0
