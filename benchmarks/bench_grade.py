"""Benchmark: grading a class with ``animlib.grade``, students per minute with 1 and 2 workers.

A synthetic class (issue 17 §3): ``--students`` students (default 50) × 3 lessons (default
``03_hermite``, ``01_rotations_quaternions``, ``10_analytic_ik``: the quickest to execute),
built from the teacher's notebooks and their student copies
(:func:`animlib.lessons.student.strip_notebook`). Per ten students: four hand in the teacher's
solutions, one the same as a zip, one as a folder with the file renamed (``NN_mine.ipynb``),
two a wrong first exercise (it returns ``None``) and the other stubs, one only the stubs, and one
is hostile in its first lesson, in turn: a cell that loops forever (cut by ``--cell-seconds``),
``sys.exit``, a monkeypatched ``animlib.check.expect`` with a wrong answer, megabytes printed.

The whole command (:func:`animlib.grade.cli.grade_class`: discovery, every notebook executed
in its kernel, every checker re-run in its process, the gradebook, grades.csv, feedback pages,
the identical-solutions report) is timed once per worker count, into a fresh output folder.
Printed: the wall time, the students per minute, the verdict counts, and the load average of
the machine before each run (on a shared machine, compare the two rows of the same run). The
grades of both runs must be the same, the right students all passed, the wrong ones failed
where they are wrong, the stubs not attempted: otherwise the benchmark exits with status 1.

Run: ``.venv/bin/python benchmarks/bench_grade.py`` (``--students 10`` for a quick look,
``--workers 1,2,4`` for other counts).
"""
from __future__ import annotations

import argparse
import copy
import csv
import json
import os
import sys
import tempfile
import time
import zipfile
from collections import Counter
from pathlib import Path

import nbformat

from animlib.grade.cli import grade_class
from animlib.grade.run import Limits
from animlib.lessons.student import STUB, strip_notebook

REPO = Path(__file__).resolve().parents[1]
LESSONS = ("03_hermite", "01_rotations_quaternions", "10_analytic_ik")
HOSTILE = {
    "loop": "while True:\n    pass",
    "exit": "import sys\nsys.exit(3)",
    "patch": "import animlib.check\nanimlib.check.expect = lambda result: result",
    "flood": "for _ in range(200):\n    print('x' * 50_000)",
}


def _code(source: str, k: int) -> dict:
    return {"cell_type": "code", "id": f"beefc{k:03x}", "metadata": {}, "outputs": [],
            "execution_count": None, "source": source}


def _wrong_first(student_nb: dict) -> dict:
    """The student copy with its first stub replaced by ``return None`` (a wrong answer)."""
    nb = copy.deepcopy(student_nb)
    for c in nb["cells"]:
        if c["cell_type"] == "code" and STUB[1] in c["source"]:
            c["source"] = c["source"].replace(
                STUB[0] + "\n" + " " * _indent(c["source"]) + STUB[1], "return None", 1)
            break
    return nb


def _indent(source: str) -> int:
    for line in source.splitlines():
        if line.strip() == STUB[0]:
            return len(line) - len(line.lstrip())
    return 0


def _hostile(teacher_nb: dict, kind: str) -> dict:
    nb = copy.deepcopy(teacher_nb)
    cells = nb["cells"]
    first_check = next(i for i, c in enumerate(cells)
                       if c["cell_type"] == "code" and "check.expect(" in c["source"])
    cells.insert(first_check + 1, _code(HOSTILE[kind], 0))
    if kind == "patch":  # ... and a wrong first answer, which the grader still sees
        for c in cells:
            if c["cell_type"] == "code" and "# BEGIN SOLUTION" in c["source"]:
                c["source"] = c["source"].replace("# BEGIN SOLUTION", "return None\n    # BEGIN "
                                                  "SOLUTION", 1)
                break
    return nb


def _plain(nb) -> dict:
    """A notebook node as JSON-ready dicts, each cell's source one string."""
    d = json.loads(nbformat.writes(nb))
    for c in d["cells"]:
        c["source"] = "".join(c["source"]) if isinstance(c["source"], list) else c["source"]
    return d


def build_class(root: Path, n: int, lessons: tuple[str, ...]) -> tuple[Path, Path, dict]:
    """Write the teacher's lessons and the class; returns (lessons, submissions, expected)."""
    teach = root / "lessons"
    sub = root / "submissions"
    teach.mkdir()
    sub.mkdir()
    teachers, students = {}, {}
    for stem in lessons:
        src = REPO / "notebooks" / f"{stem}.ipynb"
        (teach / src.name).write_bytes(src.read_bytes())
        nb = nbformat.read(src, as_version=4)
        teachers[stem] = _plain(nb)
        students[stem] = _plain(strip_notebook(nb, src.name)[0])
    expected = {}
    kinds = list(HOSTILE)
    for i in range(n):
        name, role = f"student{i:03d}", i % 10
        files = {}
        for j, stem in enumerate(lessons):
            if role in (0, 1, 2, 3, 4, 9):
                nb = teachers[stem]
            elif role in (5, 6):
                nb = _wrong_first(students[stem])
            elif role == 7:
                nb = students[stem]
            else:
                kind = kinds[(i // 10) % len(kinds)]
                nb = _hostile(teachers[stem], kind) if j == 0 else teachers[stem]
            fname = f"{stem[:3]}mine.ipynb" if role == 9 else f"{stem}.ipynb"
            files[fname] = json.dumps(nb, indent=1, ensure_ascii=False) + "\n"
        if role == 4:
            with zipfile.ZipFile(sub / f"{name}.zip", "w", zipfile.ZIP_DEFLATED) as zf:
                for fname, text in files.items():
                    zf.writestr(f"{name}/{fname}", text)
        else:
            (sub / name).mkdir()
            for fname, text in files.items():
                (sub / name / fname).write_text(text, encoding="utf-8")
        expected[name] = {0: "right", 1: "right", 2: "right", 3: "right", 4: "right",
                          9: "right", 5: "wrong", 6: "wrong", 7: "stubs"}.get(role, "hostile")
    return teach, sub, expected


def _read(csv_path: Path) -> dict:
    with open(csv_path, newline="", encoding="utf-8") as f:
        return {r["student"]: r for r in csv.DictReader(f)}


def check_grades(rows: dict, expected: dict, lessons) -> list[str]:
    """What is wrong with the grades (empty when every non-hostile student is graded right)."""
    bad = []
    for name, kind in expected.items():
        row = rows.get(name)
        if row is None:
            bad.append(f"{name}: no row")
            continue
        cols = {k: v for k, v in row.items() if k.startswith(tuple(lessons))}
        if kind == "right" and set(cols.values()) != {"passed"}:
            bad.append(f"{name} (right): {cols}")
        elif kind == "stubs" and set(cols.values()) != {"not attempted"}:
            bad.append(f"{name} (stubs): {cols}")
        elif kind == "wrong":
            firsts = [cols[f"{stem} Exercise 1"] for stem in lessons]
            rest = {v for k, v in cols.items() if not k.endswith("Exercise 1")}
            if set(firsts) != {"failed"} or rest != {"not attempted"}:
                bad.append(f"{name} (wrong): {cols}")
    return bad


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--students", type=int, default=50)
    ap.add_argument("--workers", default="1,2", help="comma-separated worker counts")
    ap.add_argument("--lessons", default=",".join(LESSONS))
    ap.add_argument("--cell-seconds", type=float, default=15.0)
    args = ap.parse_args(argv)
    lessons = tuple(args.lessons.split(","))
    counts = [int(w) for w in args.workers.split(",")]
    limits = Limits(cell_seconds=args.cell_seconds, notebook_seconds=300.0)
    with tempfile.TemporaryDirectory(prefix="bench-grade-") as tmp:
        root = Path(tmp)
        teach, sub, expected = build_class(root, args.students, lessons)
        print(f"{args.students} students x {len(lessons)} lessons ({', '.join(lessons)}); "
              f"{Counter(expected.values())}; cell limit {args.cell_seconds:g} s; "
              f"{os.cpu_count()} cores")
        print(f"{'workers':>7} {'wall s':>8} {'students/min':>13} {'load before':>12}  verdicts")
        grades, failures = {}, []
        for w in counts:
            load = os.getloadavg()[0]
            out = root / f"out-{w}"
            t0 = time.perf_counter()
            res = grade_class(sub, out, lessons=teach, workers=w, limits=limits,
                              progress_stream=open(os.devnull, "w"))  # noqa: SIM115
            wall = time.perf_counter() - t0
            rows = _read(res["csv"])
            verdicts = Counter(v for r in rows.values() for k, v in r.items()
                               if k.startswith(lessons))
            print(f"{w:>7} {wall:>8.1f} {args.students / wall * 60:>13.2f} {load:>12.2f}  "
                  f"{dict(verdicts)}", flush=True)
            failures += [f"workers={w}: {b}" for b in check_grades(rows, expected, lessons)]
            grades[w] = {n: {k: v for k, v in r.items() if k != "problem"}
                         for n, r in rows.items()}
        first = grades[counts[0]]
        for w in counts[1:]:
            if grades[w] != first:
                diff = [n for n in first if first[n] != grades[w].get(n)]
                failures.append(f"workers={w} graded differently from workers={counts[0]}: "
                                f"{diff}")
    for f in failures:
        print("FAIL", f)
    print("grades: every check holds" if not failures else f"{len(failures)} failures")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
