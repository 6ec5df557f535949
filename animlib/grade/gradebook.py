"""The gradebook: every verdict of every student in one SQLite file, updated by each run.

Tables (``OUT/gradebook.sqlite``)::

    students  (student PK, source, problem, updated)
    lessons   (lesson PK, path, title)
    exercises (lesson, exercise, checker, level, title, weight;          PK lesson, exercise)
    units     (student, lesson, notebook, notebook_error, seconds, started, finished, run;
                                                                        PK student, lesson)
    verdicts  (student, lesson, exercise, checker, status, failed_subtests (JSON list), message,
               seconds, card_html, source, started, finished, run;    PK student, lesson, exercise)
    runs      (run PK, started, finished, submissions, lessons, workers, scheduler, units, status)

A re-run updates the rows in place (``INSERT … ON CONFLICT DO UPDATE``): a student's lesson graded
again replaces its verdicts, the others stay. Results are written one unit at a time, as the
units finish, each in its own transaction, by the one process that owns the :class:`Gradebook`
(the workers only return results), so a run cut short keeps what it finished.
Timestamps are ISO 8601 UTC.
"""
from __future__ import annotations

import json
import os
import sqlite3
from datetime import datetime, timezone
from pathlib import Path

__all__ = ["Gradebook", "utc_now"]

_SCHEMA = """
CREATE TABLE IF NOT EXISTS students (
    student TEXT PRIMARY KEY, source TEXT, problem TEXT, updated TEXT);
CREATE TABLE IF NOT EXISTS lessons (
    lesson TEXT PRIMARY KEY, path TEXT, title TEXT);
CREATE TABLE IF NOT EXISTS exercises (
    lesson TEXT NOT NULL, exercise TEXT NOT NULL, checker TEXT, level TEXT, title TEXT,
    weight REAL, PRIMARY KEY (lesson, exercise));
CREATE TABLE IF NOT EXISTS units (
    student TEXT NOT NULL, lesson TEXT NOT NULL, notebook TEXT, notebook_error TEXT,
    seconds REAL, started TEXT, finished TEXT, run INTEGER, PRIMARY KEY (student, lesson));
CREATE TABLE IF NOT EXISTS verdicts (
    student TEXT NOT NULL, lesson TEXT NOT NULL, exercise TEXT NOT NULL, checker TEXT,
    status TEXT NOT NULL, failed_subtests TEXT, message TEXT, seconds REAL, card_html TEXT,
    source TEXT, started TEXT, finished TEXT, run INTEGER,
    PRIMARY KEY (student, lesson, exercise));
CREATE TABLE IF NOT EXISTS runs (
    run INTEGER PRIMARY KEY AUTOINCREMENT, started TEXT, finished TEXT, submissions TEXT,
    lessons TEXT, workers INTEGER, scheduler TEXT, units INTEGER, status TEXT);
"""


def utc_now() -> str:
    """The current time.

    Returns
    -------
    str
        ISO 8601 UTC to the second (``2026-12-17T06:30:00+00:00``).
    """
    return datetime.now(timezone.utc).replace(microsecond=0).isoformat()


class Gradebook:
    """The SQLite gradebook at ``path`` (created with its tables when missing).

    Use as a context manager or call :meth:`close`. One process writes (the one that made it).
    """

    def __init__(self, path):
        self.path = Path(os.fspath(path))
        self.db = sqlite3.connect(self.path, timeout=30)
        self.db.row_factory = sqlite3.Row
        with self.db:
            self.db.executescript(_SCHEMA)

    def close(self) -> None:
        """Close the database.

        Returns
        -------
        None
        """
        self.db.close()

    def __enter__(self) -> Gradebook:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- writing -------------------------------------------------------------
    def start_run(self, *, submissions: str, lessons: str, workers: int | None,
                  scheduler: str | None, units: int) -> int:
        """Record a new run (status ``running``).

        Parameters
        ----------
        submissions, lessons : str
            The folders graded and graded against.
        workers : int or None
            Local processes.
        scheduler : str or None
            The Dask scheduler's address, if any.
        units : int
            Notebooks to grade.

        Returns
        -------
        int
            The run's id (1, 2, … in the order of the runs).
        """
        with self.db:
            cur = self.db.execute(
                "INSERT INTO runs (started, submissions, lessons, workers, scheduler, units, "
                "status) VALUES (?, ?, ?, ?, ?, ?, 'running')",
                (utc_now(), submissions, lessons, workers, scheduler, units))
        return int(cur.lastrowid)

    def finish_run(self, run: int, status: str = "finished") -> None:
        """Mark a run finished (or ``"interrupted"``) now.

        Parameters
        ----------
        run : int
            Its id (:meth:`start_run`).
        status : str
            What became of it.

        Returns
        -------
        None
        """
        with self.db:
            self.db.execute("UPDATE runs SET finished = ?, status = ? WHERE run = ?",
                            (utc_now(), status, run))

    def set_lesson(self, lesson: str, path: str, title: str, exercises) -> None:
        """Record a teacher's lesson and its exercises (replacing the lesson's old exercises).

        Parameters
        ----------
        lesson : str
            Its stem, ``"03_hermite"``.
        path, title : str
            Its notebook and its title.
        exercises : list of animlib.grade.report.Exercise
            With their weights.

        Returns
        -------
        None
        """
        with self.db:
            self.db.execute(
                "INSERT INTO lessons (lesson, path, title) VALUES (?, ?, ?) ON CONFLICT (lesson) "
                "DO UPDATE SET path = excluded.path, title = excluded.title", (lesson, path, title))
            self.db.execute("DELETE FROM exercises WHERE lesson = ?", (lesson,))
            self.db.executemany(
                "INSERT INTO exercises (lesson, exercise, checker, level, title, weight) "
                "VALUES (?, ?, ?, ?, ?, ?)",
                [(lesson, e.exercise, e.checker, e.level, e.title, e.weight) for e in exercises])

    def set_student(self, student: str, source: str, problem: str | None) -> None:
        """Record a student (inserted or updated).

        Parameters
        ----------
        student : str
        source : str
            The folder or zip handed in.
        problem : str or None
            Why nothing of it could be graded.

        Returns
        -------
        None
        """
        with self.db:
            self.db.execute(
                "INSERT INTO students (student, source, problem, updated) VALUES (?, ?, ?, ?) "
                "ON CONFLICT (student) DO UPDATE SET source = excluded.source, "
                "problem = excluded.problem, updated = excluded.updated",
                (student, source, problem, utc_now()))

    def record(self, result, *, run: int | None = None, notebook: str = "") -> None:
        """Write one unit's result in one transaction, replacing that unit's old rows.

        Parameters
        ----------
        result : animlib.grade.run.UnitResult
        run : int, optional
            The run that graded it.
        notebook : str
            The notebook as handed in (``jana/03_hermite.ipynb``, ``petr.zip:03_x.ipynb``).

        Returns
        -------
        None
        """
        r = result
        with self.db:
            self.db.execute(
                "INSERT INTO units (student, lesson, notebook, notebook_error, seconds, started, "
                "finished, run) VALUES (?, ?, ?, ?, ?, ?, ?, ?) "
                "ON CONFLICT (student, lesson) DO UPDATE SET notebook = excluded.notebook, "
                "notebook_error = excluded.notebook_error, seconds = excluded.seconds, "
                "started = excluded.started, finished = excluded.finished, run = excluded.run",
                (r.student, r.lesson, notebook, r.notebook_error, float(r.seconds), r.started,
                 r.finished, run))
            names = [v.exercise for v in r.verdicts]
            marks = ",".join("?" * len(names))
            self.db.execute(f"DELETE FROM verdicts WHERE student = ? AND lesson = ? "
                            f"AND exercise NOT IN ({marks})", (r.student, r.lesson, *names))
            self.db.executemany(
                "INSERT INTO verdicts (student, lesson, exercise, checker, status, "
                "failed_subtests, message, seconds, card_html, source, started, finished, run) "
                "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?) "
                "ON CONFLICT (student, lesson, exercise) DO UPDATE SET "
                "checker = excluded.checker, status = excluded.status, "
                "failed_subtests = excluded.failed_subtests, message = excluded.message, "
                "seconds = excluded.seconds, card_html = excluded.card_html, "
                "source = excluded.source, started = excluded.started, "
                "finished = excluded.finished, run = excluded.run",
                [(r.student, r.lesson, v.exercise, v.checker, v.status,
                  json.dumps(list(v.failed_subtests)), v.message, float(v.seconds), v.card_html,
                  v.source, r.started, r.finished, run) for v in r.verdicts])

    def forget_unit(self, student: str, lesson: str) -> None:
        """Remove a unit and its verdicts (the student no longer hands in that lesson).

        Parameters
        ----------
        student, lesson : str

        Returns
        -------
        None
        """
        with self.db:
            self.db.execute("DELETE FROM units WHERE student = ? AND lesson = ?",
                            (student, lesson))
            self.db.execute("DELETE FROM verdicts WHERE student = ? AND lesson = ?",
                            (student, lesson))

    # -- reading -------------------------------------------------------------
    def students(self) -> list[sqlite3.Row]:
        """Every student.

        Returns
        -------
        list of sqlite3.Row
            Columns of the ``students`` table, sorted by name.
        """
        return self.db.execute("SELECT * FROM students ORDER BY student").fetchall()

    def lessons(self) -> list[sqlite3.Row]:
        """Every lesson recorded.

        Returns
        -------
        list of sqlite3.Row
            Columns of the ``lessons`` table, sorted by stem.
        """
        return self.db.execute("SELECT * FROM lessons ORDER BY lesson").fetchall()

    def exercises(self) -> list[sqlite3.Row]:
        """Every exercise recorded.

        Returns
        -------
        list of sqlite3.Row
            Columns of the ``exercises`` table, by lesson and exercise number.
        """
        return self.db.execute("SELECT * FROM exercises ORDER BY lesson, "
                               "CAST(substr(exercise, 10) AS INTEGER), exercise").fetchall()

    def units(self, student: str | None = None) -> list[sqlite3.Row]:
        """The graded units, of one student or of all.

        Parameters
        ----------
        student : str, optional

        Returns
        -------
        list of sqlite3.Row
            Columns of the ``units`` table, by student and lesson.
        """
        if student is None:
            return self.db.execute("SELECT * FROM units ORDER BY student, lesson").fetchall()
        return self.db.execute("SELECT * FROM units WHERE student = ? ORDER BY lesson",
                               (student,)).fetchall()

    def verdicts(self, student: str | None = None) -> list[dict]:
        """The verdicts, of one student or of all.

        Parameters
        ----------
        student : str, optional

        Returns
        -------
        list of dict
            Columns of the ``verdicts`` table, ``failed_subtests`` decoded to a list; by
            student, lesson and exercise.
        """
        if student is None:
            rows = self.db.execute("SELECT * FROM verdicts ORDER BY student, lesson, exercise")
        else:
            rows = self.db.execute("SELECT * FROM verdicts WHERE student = ? "
                                   "ORDER BY lesson, exercise", (student,))
        out = []
        for row in rows:
            d = dict(row)
            d["failed_subtests"] = json.loads(d["failed_subtests"] or "[]")
            out.append(d)
        return out

    def runs(self) -> list[sqlite3.Row]:
        """Every run so far.

        Returns
        -------
        list of sqlite3.Row
            Columns of the ``runs`` table, oldest first.
        """
        return self.db.execute("SELECT * FROM runs ORDER BY run").fetchall()
