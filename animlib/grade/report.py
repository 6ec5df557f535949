"""What a grading run writes for the teacher: grades.csv, weights, the identical-solutions report.

- :func:`lesson_exercises`: the exercises of a teacher's lesson (its ``check.expect`` cells),
  with the level and title of their headings (``### Exercise 2 (core, …) — title``).
- Weights: an INI file the teacher edits (:func:`load_weights`), one section per lesson, one key
  per exercise, and an optional ``[levels]`` section changing the defaults by the heading's level
  (warm-up 1, core 2, stretch 3; any other level 1)::

      [levels]
      stretch = 4

      [03_hermite]
      Exercise 2 = 5

- :func:`write_grades_csv`: one row per student, one column per exercise (``03_hermite
  Exercise 2``) holding the verdict (``passed``, ``failed``, ``error``, ``not attempted`` or
  ``missing`` when the lesson was not submitted), then ``points`` (the weights of the passed
  exercises), ``max points``, ``percent`` and ``problem``.
- :func:`identical_groups`: students whose normalised source of one exercise is the same. The
  normalisation (:func:`normalise_source`) drops comments, docstrings, blank lines and layout but
  keeps every name: the same function with renamed variables is *not* flagged (renaming is the
  cheapest disguise, but two honest students often write the same short line, so a report that
  also merged renamings would flag many of them; the teacher reads the groups and decides).

The feedback pages are :mod:`animlib.grade.feedback`. Every file is replaced atomically.
"""
from __future__ import annotations

import ast
import configparser
import csv
import hashlib
import html
import io
import json
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path

from animlib._atomic import write_text

__all__ = ["Exercise", "lesson_exercises", "lesson_title", "DEFAULT_LEVEL_WEIGHTS",
           "load_weights", "weights_ini", "column", "grade_table", "write_grades_csv",
           "normalise_source", "identical_groups", "write_identical"]

#: weight of an exercise by the level in its heading; any other level weighs 1
DEFAULT_LEVEL_WEIGHTS = {"warm-up": 1.0, "core": 2.0, "stretch": 3.0}

_HEADING = re.compile(r"^###\s+(Exercise\s+(\d+))\s*(?:\(([^)]*)\))?\s*(?:[—–-]+\s*(.*))?$",
                      re.MULTILINE)
_EXPECT_STOP = re.compile(r"cell \d+ raised AssertionError: check\.\w+: ")
_STUB = 'raise NotImplementedError("write your solution here")'


@dataclass
class Exercise:
    """One exercise of a teacher's lesson.

    Attributes
    ----------
    lesson : str
        Lesson stem, ``"03_hermite"``.
    exercise : str
        ``"Exercise 2"``, as in the heading.
    level : str
        First word in the heading's brackets (``"warm-up"``, ``"core"``, ``"stretch"``), or ``""``.
    title : str
        The heading's text after the dash.
    checker : str
        Name of the checker in its ``check.expect`` cell (``""`` if none follows the heading).
    weight : float
        Its weight in the total (set by :func:`load_weights`).
    """

    lesson: str
    exercise: str
    level: str
    title: str
    checker: str
    weight: float = 1.0

    @property
    def column(self) -> str:
        return column(self.lesson, self.exercise)


def column(lesson: str, exercise: str) -> str:
    """The CSV column of an exercise.

    Parameters
    ----------
    lesson, exercise : str

    Returns
    -------
    str
        ``"03_hermite Exercise 2"``.
    """
    return f"{lesson} {exercise}"


def _cells(path: Path) -> list[dict]:
    nb = json.loads(Path(path).read_text(encoding="utf-8"))
    return [{"type": c.get("cell_type"), "source": "".join(c.get("source", ""))}
            for c in nb.get("cells", [])]


def lesson_title(path) -> str:
    """The title of a lesson notebook.

    Parameters
    ----------
    path : path-like

    Returns
    -------
    str
        Its first ``# `` heading (its stem if it has none).
    """
    for c in _cells(Path(os.fspath(path))):
        if c["type"] == "markdown":
            m = re.search(r"^#\s+(.+)$", c["source"], re.MULTILINE)
            if m:
                return m.group(1).strip()
    return Path(os.fspath(path)).stem


def lesson_exercises(path) -> list[Exercise]:
    """The graded exercises of a teacher's lesson, in order, with their level and title.

    The exercises and their checkers are those the grader runs
    (:func:`animlib.grade.exercises.lesson_exercises`: one per ``check.expect`` cell, named by
    the heading above it); the level and the title come from that heading.

    Parameters
    ----------
    path : path-like
        The teacher's notebook ``NN_name.ipynb``.

    Returns
    -------
    list[Exercise]
        Weights at their default by level (:data:`DEFAULT_LEVEL_WEIGHTS`).

    Raises
    ------
    ValueError
        The notebook cannot be read or has no ``check.expect`` cell the grader understands.
    """
    from .exercises import lesson_exercises as graded

    path = Path(os.fspath(path))
    headings: dict[str, tuple[str, str]] = {}
    for c in _cells(path):
        if c["type"] == "markdown":
            for m in _HEADING.finditer(c["source"]):
                level = (m.group(3) or "").split(",")[0].strip().lower()
                headings[f"Exercise {int(m.group(2))}"] = (level, (m.group(4) or "").strip())
    out = []
    for g in graded(path):
        level, title = headings.get(g.exercise.split(" (check.")[0], ("", ""))
        out.append(Exercise(path.stem, g.exercise, level, title, g.checker,
                            DEFAULT_LEVEL_WEIGHTS.get(level, 1.0)))
    return out


def _weight(text: str, where: str) -> float:
    try:
        w = float(text)
    except ValueError:
        raise ValueError(f"weights: {where} = {text!r} is not a number") from None
    if not math.isfinite(w) or w < 0:
        raise ValueError(f"weights: {where} = {text!r} must be a finite number >= 0")
    return w


def load_weights(path, exercises: list[Exercise]) -> list[Exercise]:
    """Set the weights of ``exercises`` from the teacher's INI file (``None``: the defaults).

    Parameters
    ----------
    path : path-like or None
        The weights file (format in the module docstring).
    exercises : list[Exercise]
        Every exercise of the graded lessons; their ``weight`` is set in place.

    Returns
    -------
    list[Exercise]
        ``exercises``.

    Raises
    ------
    ValueError
        The file is missing or unreadable, names a lesson or an exercise that is not graded
        (the message names it and lists the known ones), or a weight is not a number >= 0.
    """
    levels = dict(DEFAULT_LEVEL_WEIGHTS)
    if path is None:
        for e in exercises:
            e.weight = levels.get(e.level, 1.0)
        return exercises
    path = Path(os.fspath(path))
    cp = configparser.ConfigParser(interpolation=None, delimiters=("=",),
                                   comment_prefixes=("#", ";"), inline_comment_prefixes=("#",))
    cp.optionxform = str  # keep "Exercise 2" as written
    try:
        with open(path, encoding="utf-8") as f:
            cp.read_file(f)
    except FileNotFoundError:
        raise ValueError(f"weights: {path} does not exist") from None
    except (configparser.Error, UnicodeDecodeError) as exc:
        raise ValueError(f"weights: {path} is not a readable INI file: {exc}") from None
    by_lesson: dict[str, dict[str, Exercise]] = {}
    for e in exercises:
        by_lesson.setdefault(e.lesson, {})[e.exercise] = e
    explicit: dict[tuple[str, str], float] = {}
    for section in cp.sections():
        if section == "levels":
            for key, val in cp.items(section):
                levels[key.strip().lower()] = _weight(val, f"[levels] {key}")
            continue
        if section not in by_lesson:
            raise ValueError(f"weights: {path}: [{section}] is not a graded lesson; known: "
                             + ", ".join(sorted(by_lesson)))
        for key, val in cp.items(section):
            name = " ".join(key.split())
            name = name[:1].upper() + name[1:]
            if name not in by_lesson[section]:
                raise ValueError(f"weights: {path}: unknown exercise '{section} {key}'; "
                                 f"{section} has: " + ", ".join(by_lesson[section]))
            explicit[(section, name)] = _weight(val, f"[{section}] {key}")
    for e in exercises:
        e.weight = explicit.get((e.lesson, e.exercise), levels.get(e.level, 1.0))
    return exercises


def weights_ini(exercises: list[Exercise]) -> str:
    """The weights in use as an INI file the teacher can copy, edit and pass to ``--weights``.

    Parameters
    ----------
    exercises : list[Exercise]

    Returns
    -------
    str
        The file's text (it reads back with :func:`load_weights` to the same weights).
    """
    lines = ["# Weights of the exercises in the total (numbers >= 0). Edit, then re-run with",
             "#   python -m animlib.grade SUBMISSIONS OUT --weights this-file.ini",
             "# [levels] sets the default by the level in the exercise's heading.", "",
             "[levels]"]
    lines += [f"{k} = {v:g}" for k, v in DEFAULT_LEVEL_WEIGHTS.items()]
    lesson = None
    for e in exercises:
        if e.lesson != lesson:
            lesson = e.lesson
            lines += ["", f"[{lesson}]"]
        lines.append(f"{e.exercise} = {e.weight:g}    # {e.level or 'no level'}: {e.title}")
    return "\n".join(lines) + "\n"


def grade_table(exercises: list[Exercise], students: list[dict], verdicts: list[dict],
                units: list[dict]) -> list[dict]:
    """The rows of grades.csv.

    Parameters
    ----------
    exercises : list[Exercise]
        The columns, with their weights.
    students : list of dict
        ``student`` and ``problem`` each.
    verdicts : list of dict
        ``student``, ``lesson``, ``exercise``, ``status`` each.
    units : list of dict
        ``student``, ``lesson``, ``notebook_error`` each (the notebooks graded).

    Returns
    -------
    list of dict
        One per student: ``student``, column -> verdict (``missing`` for a lesson not handed
        in, ``error`` for an exercise without a verdict), ``points``, ``max points``,
        ``percent``, ``problem`` (the submission's problem and what went wrong in its
        notebooks, less the checker cells that stopped on a wrong answer).
    """
    status = {(v["student"], v["lesson"], v["exercise"]): v["status"] for v in verdicts}
    graded = {(u["student"], u["lesson"]) for u in units}
    errors: dict[str, list[str]] = {}
    for u in units:
        # a checker cell stopping on a wrong answer is already in the exercise's column
        parts = [p for p in (u["notebook_error"] or "").split("; ")
                 if p and not _EXPECT_STOP.match(p)]
        if parts:
            errors.setdefault(u["student"], []).append(f"{u['lesson']}: " + "; ".join(parts))
    total = sum(e.weight for e in exercises)
    rows = []
    for s in students:
        name = s["student"]
        row: dict = {"student": name}
        points = 0.0
        for e in exercises:
            if (name, e.lesson) not in graded:
                st = "missing"
            else:
                st = status.get((name, e.lesson, e.exercise), "error")
            row[e.column] = st
            if st == "passed":
                points += e.weight
        row["points"] = f"{points:g}"
        row["max points"] = f"{total:g}"
        row["percent"] = f"{100 * points / total:.1f}" if total else "0.0"
        problems = ([s["problem"]] if s["problem"] else []) + errors.get(name, [])
        row["problem"] = " | ".join(p.replace("\n", " ")[:300] for p in problems)
        rows.append(row)
    return rows


def _cell(value: str) -> str:
    # a spreadsheet would run a cell starting with = + - @ as a formula
    text = str(value)
    return "'" + text if text[:1] in ("=", "+", "-", "@") else text


def write_grades_csv(path, exercises: list[Exercise], rows: list[dict]) -> Path:
    """Write ``grades.csv`` atomically.

    Parameters
    ----------
    path : path-like
    exercises : list[Exercise]
        The columns.
    rows : list of dict
        From :func:`grade_table`. A cell starting with ``= + - @`` gets a leading ``'``, so a
        spreadsheet never runs a student's name as a formula.

    Returns
    -------
    Path
        ``path``.
    """
    buf = io.StringIO()
    fields = ["student"] + [e.column for e in exercises] + ["points", "max points", "percent",
                                                             "problem"]
    w = csv.DictWriter(buf, fieldnames=fields, lineterminator="\n")
    w.writeheader()
    for row in rows:
        w.writerow({k: _cell(row[k]) for k in fields})
    return write_text(path, buf.getvalue())


class _Strip(ast.NodeTransformer):
    def _body(self, node):
        self.generic_visit(node)
        body = node.body
        if (body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant)
                and isinstance(body[0].value.value, str)):
            node.body = body[1:] or [ast.Pass()]
        return node

    visit_FunctionDef = visit_AsyncFunctionDef = visit_ClassDef = visit_Module = _body


def normalise_source(source: str) -> str:
    """Source with comments, docstrings, blank lines and layout removed; names kept.

    Parameters
    ----------
    source : str
        Python source.

    Returns
    -------
    str
        ``ast.unparse`` of it without docstrings; source that does not parse, line by line
        without comments and blank lines.
    """
    try:
        return ast.unparse(_Strip().visit(ast.parse(source)))
    except (SyntaxError, ValueError, RecursionError):
        lines = (ln.split("#", 1)[0].strip() for ln in source.splitlines())
        return "\n".join(ln for ln in lines if ln)


def identical_groups(verdicts: list[dict]) -> list[dict]:
    """Groups of ≥ 2 students with the same normalised source for one exercise.

    Parameters
    ----------
    verdicts : list of dict
        ``student``, ``lesson``, ``exercise``, ``status``, ``source`` each. Those ``not
        attempted``, with no source or still holding the stub are left out.

    Returns
    -------
    list[dict]
        ``lesson``, ``exercise``, ``students`` (sorted), ``statuses`` (in the same order),
        ``source`` (normalised), ``lines``, ``digest`` (sha256[:12] of the source); sorted by
        lesson, exercise, then size (largest first).
    """
    buckets: dict[tuple, list[dict]] = {}
    for v in verdicts:
        src = v.get("source") or ""
        if v["status"] == "not attempted" or not src.strip() or _STUB in src:
            continue
        norm = normalise_source(src)
        if not norm.strip():
            continue
        buckets.setdefault((v["lesson"], v["exercise"], norm), []).append(v)
    groups = []
    for (lesson, exercise, norm), vs in buckets.items():
        if len({v["student"] for v in vs}) < 2:
            continue
        vs = sorted(vs, key=lambda v: v["student"])
        groups.append({"lesson": lesson, "exercise": exercise,
                       "students": [v["student"] for v in vs],
                       "statuses": [v["status"] for v in vs], "source": norm,
                       "lines": norm.count("\n") + 1,
                       "digest": hashlib.sha256(norm.encode()).hexdigest()[:12]})
    groups.sort(key=lambda g: (g["lesson"], int(g["exercise"].split()[-1])
                               if g["exercise"].split()[-1].isdigit() else 0,
                               -len(g["students"]), g["digest"]))
    return groups


def write_identical(out_dir, groups: list[dict]) -> tuple[Path, Path]:
    """Write ``identical.csv`` and ``identical.html`` into ``out_dir`` atomically.

    Parameters
    ----------
    out_dir : path-like
    groups : list of dict
        From :func:`identical_groups`.

    Returns
    -------
    (Path, Path)
        The CSV (one row per group) and the HTML page (each group's source shown once).
    """
    out_dir = Path(os.fspath(out_dir))
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["lesson", "exercise", "students", "count", "statuses", "lines", "digest"])
    for g in groups:
        w.writerow([g["lesson"], g["exercise"], _cell("; ".join(g["students"])),
                    len(g["students"]), "; ".join(g["statuses"]), g["lines"], g["digest"]])
    csv_path = write_text(out_dir / "identical.csv", buf.getvalue())
    e = html.escape
    parts = []
    for g in groups:
        who = ", ".join(f"{e(s)} ({e(st)})" for s, st in zip(g["students"], g["statuses"],
                                                            strict=True))
        parts.append(f"<section><h2>{e(g['lesson'])} {e(g['exercise'])}: "
                     f"{len(g['students'])} students</h2><p>{who}</p>"
                     f"<pre><code>{e(g['source'])}</code></pre></section>")
    body = "\n".join(parts) or "<p>No two students handed in the same solution.</p>"
    page = (f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>Identical solutions</title><style>{_STYLE}</style></head><body>"
            f"<h1>Identical solutions</h1><p>Students whose source of an exercise is the same "
            f"once comments, docstrings and layout are ignored (names count). Short solutions "
            f"are often the same by honest work: read before you judge.</p>\n{body}\n"
            f"</body></html>\n")
    return csv_path, write_text(out_dir / "identical.html", page)


_STYLE = ("body{font-family:system-ui,sans-serif;max-width:60rem;margin:2rem auto;padding:0 1rem;"
          "color:#222}pre{background:#f4f4f4;padding:.6rem;overflow:auto}"
          "h2{font-size:1.1rem;border-top:1px solid #ccc;padding-top:.8rem}")
