"""A stand-in for ``animlib.grade.run.grade_unit`` in the class-level tests (cheap, no kernel).

It runs the ``def`` cells of the teacher's and of the student's notebook in this process and
compares each exercise's function with the teacher's on a few inputs -- a real verdict, made
from the files, never from a name. Markers in a student's notebook drive the hostile cases:
``# SLEEP <s>`` waits (to be caught mid-run), ``# KILL MY PROCESS`` kills the grading
process when it runs in a worker process (never the test process itself).
Standard library only, so the pool's and Dask's worker processes import it fast.
"""
from __future__ import annotations

import ast
import json
import multiprocessing
import os
import re
import signal
import time
from datetime import datetime, timezone
from pathlib import Path

from animlib.grade.run import ExerciseVerdict, UnitResult

EXPECT = re.compile(r"check\.expect\(\s*check\.(\w+)\((\w+)")
HEADING = re.compile(r"^###\s+(Exercise\s+\d+)", re.MULTILINE)
STUB = "write your solution here"
INPUTS = (0.0, 1.0, 2.5, -3.0)
#: a 1x1 PNG: the fake card's "picture"
PIXEL = ("iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAIAAACQd1PeAAAADElEQVR4nGM4IScHAAK2AQU0"
         "pnWqAAAAAElFTkSuQmCC")


def _cells(path: Path) -> list[dict]:
    return [{"type": c["cell_type"], "source": "".join(c["source"])}
            for c in json.loads(Path(path).read_text(encoding="utf-8"))["cells"]]


def _defs(cells) -> tuple[dict, dict]:
    ns, sources = {}, {}
    for c in cells:
        if c["type"] != "code" or "def " not in c["source"]:
            continue
        try:
            tree = ast.parse(c["source"])
            exec(compile(tree, "<cell>", "exec"), ns)  # noqa: S102 (test data only)
        except Exception:  # noqa: BLE001 -- a broken student cell leaves its names undefined
            continue
        for node in tree.body:
            if isinstance(node, ast.FunctionDef):
                sources[node.name] = ast.get_source_segment(c["source"], node)
    return ns, sources


def fake_grade(notebook: Path, lesson: Path, *, student: str, limits=None) -> UnitResult:
    t0 = time.perf_counter()
    started = datetime.now(timezone.utc).isoformat()
    student_cells = _cells(notebook)
    text = "\n".join(c["source"] for c in student_cells)
    m = re.search(r"# SLEEP ([0-9.]+)", text)
    if m:
        time.sleep(float(m.group(1)))
    if "# KILL MY PROCESS" in text and multiprocessing.parent_process() is not None:
        os.kill(os.getpid(), signal.SIGKILL)
    teacher_cells = _cells(lesson)
    teacher_ns, _ = _defs(teacher_cells)
    ns, sources = _defs(student_cells)
    verdicts, current = [], None
    for c in teacher_cells:
        if c["type"] == "markdown" and HEADING.search(c["source"]):
            current = HEADING.search(c["source"]).group(1)
        m = EXPECT.search(c["source"]) if c["type"] == "code" else None
        if not m or current is None:
            continue
        checker, fn = m.groups()
        src = sources.get(fn, "")
        status, failed, message = "passed", [], ""
        if fn not in ns:
            status, message = "error", f"{fn} is not defined"
        elif STUB in src:
            status, message = "not attempted", "the stub is still there"
        else:
            for x in INPUTS:
                try:
                    ok = abs(ns[fn](x) - teacher_ns[fn](x)) < 1e-9
                except Exception as exc:  # noqa: BLE001
                    status, message = "error", f"{type(exc).__name__}: {exc}"
                    break
                if not ok:
                    failed.append(f"x = {x:g}")
            if failed and status == "passed":
                status, message = "failed", f"wrong at {len(failed)} of {len(INPUTS)} inputs"
        card = (f'<div class="fake-card"><b>{checker}</b>: {status}'
                f'<img alt="{checker} picture" src="data:image/png;base64,{PIXEL}"></div>')
        verdicts.append(ExerciseVerdict(current, checker, status, failed, message, 0.001, card,
                                        src))
        current = None
    return UnitResult(student, Path(lesson).stem, verdicts, None, time.perf_counter() - t0,
                      started, datetime.now(timezone.utc).isoformat())
