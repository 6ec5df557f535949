"""Grading a class (issue 17 §1, §3): submissions, gradebook, grades.csv, feedback, pools, Dask.

Tiny synthetic lessons graded by ``_grade_fake.fake_grade`` (a real comparison of each
student's function with the teacher's, without a kernel) for the class-level logic; one run of
the real command on a real lesson end to end (``notebooks`` mark) and its feedback page in
Debian's chromium (``browser`` mark).
"""
from __future__ import annotations

import csv
import json
import os
import signal
import sqlite3
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from _grade_fake import fake_grade

from animlib.grade import pool, report
from animlib.grade.cli import grade_class, main
from animlib.grade.feedback import feedback_page, page_name
from animlib.grade.gradebook import Gradebook
from animlib.grade.submissions import discover, extract_zip, teacher_lessons

REPO = Path(__file__).resolve().parents[1]
ARTIFACTS = REPO / "tests" / "artifacts" / "grade"


# -- tiny synthetic lessons ----------------------------------------------------------------------

def _nb(cells) -> dict:
    out = []
    for i, (kind, src) in enumerate(cells):
        c = {"cell_type": kind, "id": f"{i:08x}", "metadata": {}, "source": src}
        if kind == "code":
            c.update(outputs=[], execution_count=None)
        out.append(c)
    return {"cells": out, "metadata": {}, "nbformat": 4, "nbformat_minor": 5}


def _solution(name, body, doc="", comment=""):
    doc = f'    """{doc}"""\n' if doc else ""
    return ("code", f"def {name}(x):\n{doc}    # BEGIN SOLUTION\n{comment}"
                    f"    return {body}\n    # END SOLUTION")


TINY = [("markdown", "# Tiny lesson"), ("code", "from animlib import check"),
        ("markdown", "### Exercise 1 (warm-up) — double it"), _solution("my_double", "2 * x"),
        ("code", "check.expect(check.double(my_double))"),
        ("markdown", "### Exercise 2 (core, predict then verify) — square it"),
        _solution("my_square", "x * x"), ("code", "check.expect(check.square(my_square))")]
SMALL = [("markdown", "# Small lesson"), ("code", "from animlib import check"),
         ("markdown", "### Exercise 1 (stretch) — one more"), _solution("my_inc", "x + 1"),
         ("code", "check.expect(check.inc(my_inc))")]


def _write(path: Path, nb: dict) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(nb, indent=1), encoding="utf-8")
    return path


def _student(cells, **replace) -> dict:
    """A student's copy of a lesson: solutions replaced (``name=body``, None = the stub)."""
    out = []
    for kind, src in cells:
        for name, body in replace.items():
            if kind == "code" and src.startswith(f"def {name}("):
                src = (f"def {name}(x):\n    # YOUR CODE HERE\n    raise NotImplementedError("
                       f'"write your solution here")') if body is None else \
                    _solution(name, body)[1]
        out.append((kind, src))
    return _nb(out)


@pytest.fixture(scope="module")
def lessons(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("lessons")
    _write(folder / "01_tiny.ipynb", _nb(TINY))
    _write(folder / "02_small.ipynb", _nb(SMALL))
    _write(folder / "00_index.ipynb", _nb([("markdown", "# Index")]))  # no exercises: not graded
    return folder


def _class(root: Path) -> Path:
    """ann right everywhere, ben wrong in 01 ex 2, cat's stubs (a zip), dan only lesson 02."""
    sub = root / "submissions"
    _write(sub / "ann" / "01_tiny.ipynb", _nb(TINY))
    _write(sub / "ann" / "02_small.ipynb", _nb(SMALL))
    _write(sub / "ben" / "work" / "01_tiny (1).ipynb", _student(TINY, my_square="x + x"))
    _write(sub / "ben" / "02_small.ipynb", _student(SMALL, my_inc="1 + x"))
    cat = root / "cat-src"
    _write(cat / "01_tiny.ipynb", _student(TINY, my_double=None, my_square=None))
    with zipfile.ZipFile(sub / "cat.zip", "w") as zf:
        zf.write(cat / "01_tiny.ipynb", "cat/01_tiny.ipynb")
    _write(sub / "dan" / "02_small.ipynb", _student(SMALL, my_inc="x - 1"))
    return sub


# -- submissions ---------------------------------------------------------------------------------

def test_discover_folders_zips_and_matching(tmp_path, lessons):
    sub = _class(tmp_path)
    _write(sub / "ann" / ".ipynb_checkpoints" / "01_tiny-checkpoint.ipynb", _nb(TINY))
    _write(sub / "eve" / "01_a.ipynb", _nb(TINY))
    _write(sub / "eve" / "01_b.ipynb", _nb(TINY))
    (sub / "fay").mkdir()
    (sub / "fay" / "notes.txt").write_text("nothing here")
    (sub / "gus").mkdir()
    os.symlink(sub / "ann" / "01_tiny.ipynb", sub / "gus" / "01_tiny.ipynb")  # not his own file
    (sub / "README.txt").write_text("not a student")
    taught = teacher_lessons(lessons)
    assert list(taught) == ["01_tiny", "02_small"]
    work = tmp_path / "work"
    work.mkdir()
    subs = {s.student: s for s in discover(sub, taught, work)}
    assert sorted(subs) == ["ann", "ben", "cat", "dan", "eve", "fay", "gus"]
    assert subs["ann"].notebooks == {"01_tiny": sub / "ann" / "01_tiny.ipynb",
                                     "02_small": sub / "ann" / "02_small.ipynb"}
    assert subs["ben"].notebooks["01_tiny"].name == "01_tiny (1).ipynb"  # by its prefix
    assert subs["cat"].notebooks["01_tiny"].is_relative_to(work)  # extracted from the zip
    assert list(subs["dan"].notebooks) == ["02_small"]
    assert subs["eve"].notebooks == {} and "several notebooks for 01_tiny" in subs["eve"].notes[
        "01_tiny"]
    assert "no lesson notebook" in subs["fay"].problem
    assert "no lesson notebook" in subs["gus"].problem  # the link is not followed
    assert all(s.problem is None for k, s in subs.items() if k not in ("fay", "gus"))


def _zip(path: Path, members: list, **kw) -> Path:
    with zipfile.ZipFile(path, "w", **kw) as zf:
        for m in members:
            if isinstance(m, zipfile.ZipInfo):
                zf.writestr(m, "x")
            else:
                zf.writestr(*m)
    return path


def _link_member(name: str, target: str) -> zipfile.ZipInfo:
    info = zipfile.ZipInfo(name)
    info.external_attr = (0o120777 << 16)
    info.create_system = 3
    return info


HOSTILE = {
    "traversal": ([("../escaped.ipynb", "{}")], "'..'"),
    "absolute": ([("/tmp/animlib-absolute.ipynb", "{}")], "absolute path"),
    "symlink": ([_link_member("01_tiny.ipynb", "/etc/passwd")], "symbolic link"),
    "members": ([(f"f{i}.txt", "x") for i in range(30)], "30 members, more than the 20"),
    "bomb": ([("01_tiny.ipynb", "0" * 3_000_000)], "more than the 1000000"),
}


@pytest.mark.parametrize("kind", sorted(HOSTILE))
def test_hostile_zips_are_refused_and_the_others_go_on(tmp_path, lessons, kind):
    members, why = HOSTILE[kind]
    sub = tmp_path / "sub"
    sub.mkdir()
    _zip(sub / "mallory.zip", members, compression=zipfile.ZIP_DEFLATED)
    _write(sub / "ann" / "01_tiny.ipynb", _nb(TINY))
    work = tmp_path / "work"
    work.mkdir()
    subs = {s.student: s for s in discover(sub, teacher_lessons(lessons), work, max_members=20,
                                           max_bytes=1_000_000)}
    assert why in subs["mallory"].problem, subs["mallory"].problem
    assert subs["mallory"].notebooks == {}
    assert list(subs["ann"].notebooks) == ["01_tiny"]
    assert not (tmp_path / "escaped.ipynb").exists()
    assert not Path("/tmp/animlib-absolute.ipynb").exists()
    assert list(work.iterdir()) == []  # nothing of mallory's zip stays


def test_a_zip_with_lying_sizes_and_a_broken_zip(tmp_path):
    (tmp_path / "junk.zip").write_bytes(b"PK\x03\x04 not really a zip")
    with pytest.raises(ValueError, match="junk.zip: not a readable zip"):
        extract_zip(tmp_path / "junk.zip", tmp_path / "x")
    # a header that declares 10 bytes for a member of 2 MB: counted while writing
    z = _zip(tmp_path / "liar.zip", [("a.txt", "0" * 2_000_000)], compression=zipfile.ZIP_DEFLATED)
    data = bytearray(z.read_bytes())
    for sig in (b"PK\x03\x04", b"PK\x01\x02"):
        at = data.find(sig)
        off = at + (22 if sig == b"PK\x03\x04" else 24)
        data[off:off + 4] = (10).to_bytes(4, "little")
    z.write_bytes(bytes(data))
    with pytest.raises(ValueError, match="liar.zip") as err:
        extract_zip(z, tmp_path / "liar", max_bytes=1000)
    assert "more than 1000 bytes" in str(err.value) or "broken zip" in str(err.value)
    assert not (tmp_path / "liar").exists()


# -- weights -------------------------------------------------------------------------------------

def test_exercises_and_default_weights(lessons):
    xs = report.lesson_exercises(lessons / "01_tiny.ipynb")
    assert [(x.exercise, x.level, x.checker, x.weight) for x in xs] == [
        ("Exercise 1", "warm-up", "double", 1.0), ("Exercise 2", "core", "square", 2.0)]
    assert xs[1].title == "square it" and xs[1].column == "01_tiny Exercise 2"
    (x,) = report.lesson_exercises(lessons / "02_small.ipynb")
    assert (x.level, x.weight) == ("stretch", 3.0)


def _all_exercises(lessons):
    return [x for p in teacher_lessons(lessons).values() for x in report.lesson_exercises(p)]


def test_weights_file_and_its_errors(tmp_path, lessons):
    ini = tmp_path / "w.ini"
    ini.write_text("[levels]\nstretch = 5\n\n[01_tiny]\nexercise 2 = 0.5  # halved\n")
    xs = report.load_weights(ini, _all_exercises(lessons))
    assert [x.weight for x in xs] == [1.0, 0.5, 5.0]
    # the file written for the teacher reads back to the same weights
    (tmp_path / "back.ini").write_text(report.weights_ini(xs))
    assert [x.weight for x in report.load_weights(tmp_path / "back.ini",
                                                  _all_exercises(lessons))] == [1.0, 0.5, 5.0]
    bad = {"[01_tiny]\nExercise 7 = 2\n": "unknown exercise '01_tiny Exercise 7'",
           "[05_nothing]\nExercise 1 = 2\n": r"\[05_nothing\] is not a graded lesson",
           "[01_tiny]\nExercise 1 = lots\n": "is not a number",
           "[01_tiny]\nExercise 1 = -1\n": ">= 0",
           "[levels]\ncore = nan\n": "finite",
           "Exercise 1 = 2\n": "not a readable INI"}
    for text, match in bad.items():
        ini.write_text(text)
        with pytest.raises(ValueError, match=match):
            report.load_weights(ini, _all_exercises(lessons))
    with pytest.raises(ValueError, match="does not exist"):
        report.load_weights(tmp_path / "missing.ini", _all_exercises(lessons))


# -- the class run: csv, gradebook, feedback ----------------------------------------------------

def _rows(path: Path) -> dict:
    with open(path, newline="", encoding="utf-8") as f:
        return {r["student"]: r for r in csv.DictReader(f)}


def test_grades_csv_and_gradebook_upsert_on_rerun(tmp_path, lessons):
    sub = _class(tmp_path)
    out = tmp_path / "out"
    ini = tmp_path / "w.ini"
    ini.write_text("[01_tiny]\nExercise 2 = 4\n")
    _zip(sub / "mallory.zip", [("../01_tiny.ipynb", "{}")])
    res = grade_class(sub, out, lessons=lessons, weights=ini, grader=fake_grade,
                      progress_stream=open(os.devnull, "w"))  # noqa: SIM115
    rows = _rows(out / "grades.csv")
    cols = ["student", "01_tiny Exercise 1", "01_tiny Exercise 2", "02_small Exercise 1",
            "points", "max points", "percent", "problem"]
    assert list(next(iter(rows.values()))) == cols
    assert [rows["ann"][c] for c in cols[1:6]] == ["passed", "passed", "passed", "8", "8"]
    assert [rows["ben"][c] for c in cols[1:5]] == ["passed", "failed", "passed", "4"]
    assert [rows["cat"][c] for c in cols[1:5]] == ["not attempted", "not attempted", "missing",
                                                   "0"]
    assert [rows["dan"][c] for c in cols[1:5]] == ["missing", "missing", "failed", "0"]
    assert rows["ben"]["percent"] == "50.0"
    assert [rows["mallory"][c] for c in cols[1:5]] == ["missing"] * 3 + ["0"]
    assert "'..' component" in rows["mallory"]["problem"]
    assert "could not be graded: mallory.zip: member" in (out / "feedback" / "mallory.html"
                                                          ).read_text(encoding="utf-8")
    assert not [p for p in out.iterdir() if p.name.endswith(".tmp")]
    assert sorted(p.name for p in (out / "feedback").iterdir()) == [
        "ann.html", "ben.html", "cat.html", "dan.html", "mallory.html"]
    db = sqlite3.connect(out / "gradebook.sqlite")
    n_verdicts = db.execute("SELECT count(*) FROM verdicts").fetchone()[0]
    assert n_verdicts == 3 + 3 + 2 + 1
    st, failed = db.execute("SELECT status, failed_subtests FROM verdicts WHERE student='ben' "
                            "AND lesson='01_tiny' AND exercise='Exercise 2'").fetchone()
    assert st == "failed" and json.loads(failed) == ["x = 1", "x = 2.5", "x = -3"]
    assert res["run"] == 1

    # ben fixes his square, dan hands in lesson 01 too, ann takes lesson 02 back: re-run
    _write(sub / "ben" / "work" / "01_tiny (1).ipynb", _nb(TINY))
    _write(sub / "dan" / "01_tiny.ipynb", _nb(TINY))
    (sub / "ann" / "02_small.ipynb").unlink()
    grade_class(sub, out, lessons=lessons, weights=ini, grader=fake_grade,
                progress_stream=open(os.devnull, "w"))  # noqa: SIM115
    rows = _rows(out / "grades.csv")
    assert rows["ben"]["01_tiny Exercise 2"] == "passed" and rows["ben"]["points"] == "8"
    assert rows["dan"]["01_tiny Exercise 1"] == "passed"
    assert rows["ann"]["02_small Exercise 1"] == "missing"
    assert db.execute("SELECT count(*) FROM verdicts").fetchone()[0] == n_verdicts + 2 - 1
    assert db.execute("SELECT count(*) FROM verdicts WHERE student='ben' AND lesson='01_tiny'"
                      ).fetchone()[0] == 2  # updated in place, not added
    assert db.execute("SELECT status, run FROM verdicts WHERE student='ben' AND "
                      "exercise='Exercise 2' AND lesson='01_tiny'").fetchone() == ("passed", 2)
    assert [r[0] for r in db.execute("SELECT status FROM runs ORDER BY run")] == ["finished"] * 2
    db.close()


def test_a_student_name_that_looks_like_a_formula_or_a_path(tmp_path, lessons):
    sub = tmp_path / "sub"
    _write(sub / "=HYPERLINK(x)" / "01_tiny.ipynb", _nb(TINY))
    _write(sub / "Zoë Nováková" / "01_tiny.ipynb", _nb(TINY))
    out = tmp_path / "out"
    grade_class(sub, out, lessons=lessons, grader=fake_grade,
                progress_stream=open(os.devnull, "w"))  # noqa: SIM115
    text = (out / "grades.csv").read_text(encoding="utf-8")
    assert "\n'=HYPERLINK(x)," in text  # a spreadsheet shows it, never runs it
    pages = sorted(p.name for p in (out / "feedback").iterdir())
    assert pages == sorted([page_name("=HYPERLINK(x)"), page_name("Zoë Nováková")])
    assert all("/" not in p and not p.startswith(".") for p in pages)
    with pytest.raises(ValueError, match="inside the source folder"):
        grade_class(sub, sub / "out", lessons=lessons, grader=fake_grade)


def test_the_command_refuses_bad_input_with_a_message(tmp_path, lessons, capsys):
    sub = _class(tmp_path)
    ini = tmp_path / "w.ini"
    ini.write_text("[01_tiny]\nExercise 9 = 2\n")
    common = [str(sub), str(tmp_path / "out"), "--lessons", str(lessons)]
    assert main(common + ["--weights", str(ini)]) == 2
    assert "unknown exercise '01_tiny Exercise 9'" in capsys.readouterr().err
    assert main([str(sub), str(sub / "out"), "--lessons", str(lessons)]) == 2
    assert "inside the source folder" in capsys.readouterr().err
    assert main([str(sub), str(tmp_path / "out"), "--lessons", str(tmp_path / "none")]) == 2
    assert "not a folder of lesson notebooks" in capsys.readouterr().err
    for bad in (["--workers", "0"], ["--cell-seconds", "nan"], ["--memory-mb", "lots"]):
        with pytest.raises(SystemExit):
            main(common + bad)
        err = capsys.readouterr().err
        assert f"argument {bad[0]}:" in err and ("must be > 0" in err or "not a number" in err)
    assert not (tmp_path / "out").exists()  # nothing written on a refusal


def test_feedback_page_shows_the_failed_card_with_its_picture():
    from animlib import check

    def wrong_midpoint(p0, p1, m0, m1):
        return 0.5 * (p0 + p1) + 0.25 * (m0 - m1)

    result = check.hermite_midpoint(wrong_midpoint)
    assert not result.passed
    card = result._repr_html_()
    assert "data:image/png;base64," in card
    xs = [report.Exercise("03_hermite", "Exercise 2", "core", "where does the middle point go?",
                          "hermite_midpoint", 2.0),
          report.Exercise("03_hermite", "Exercise 3", "stretch", "any interval",
                          "hermite_on_interval", 3.0)]
    verdicts = [{"lesson": "03_hermite", "exercise": "Exercise 2", "checker": "hermite_midpoint",
                 "status": "failed", "failed_subtests": ["equal tangents <b>"],
                 "message": "Q(1/2) is off", "seconds": 0.21, "card_html": card},
                {"lesson": "03_hermite", "exercise": "Exercise 3",
                 "checker": "hermite_on_interval", "status": "not attempted",
                 "failed_subtests": [], "message": "", "seconds": 0.01, "card_html": ""}]
    units = [{"lesson": "03_hermite", "notebook": "bob/03_hermite.ipynb", "notebook_error": None,
              "seconds": 3.5, "finished": "2026-12-17T06:00:00+00:00"}]
    page = feedback_page("Bob <script>", xs, verdicts, units,
                         lessons={"03_hermite": "Hermite curves"}, graded="2026-12-17T06:00Z")
    assert "Feedback for Bob &lt;script&gt;" in page and "<script>" not in page
    assert "Content-Security-Policy" in page and "default-src 'none'" in page
    assert "Summary: 0 of 5 points" in page and "2026-12-17T06:00Z" in page
    ex2 = page.index("Exercise 2 (core) — where does the middle point go?")
    ex3 = page.index("Exercise 3 (stretch)")
    assert ex2 < page.index(card) < ex3  # the failed card, picture and all, in its exercise
    assert page[ex2:ex3].count("data:image/png;base64,") >= 1
    assert "equal tangents &lt;b&gt;" in page and "Q(1/2) is off" in page
    assert "Hermite curves" in page and ">not attempted<" in page


# -- identical solutions -------------------------------------------------------------------------

def test_identical_solutions_keep_names(lessons):
    a = 'def f(x):\n    """Twice."""\n    y = 2 * x   # double\n\n    return y\n'
    b = "def f(x):\n    # my own words\n    y = 2*x\n    return (y)\n"
    renamed = "def f(x):\n    z = 2 * x\n    return z\n"
    assert report.normalise_source(a) == report.normalise_source(b)
    assert report.normalise_source(a) != report.normalise_source(renamed)
    stub = 'def f(x):\n    raise NotImplementedError("write your solution here")\n'

    def v(student, src, status="passed", exercise="Exercise 1"):
        return {"student": student, "lesson": "01_tiny", "exercise": exercise, "source": src,
                "status": status}

    groups = report.identical_groups([
        v("ann", a), v("ben", b), v("cat", renamed), v("dan", stub, "not attempted"),
        v("eve", stub, "error"), v("fay", "", "error"), v("gus", renamed, "failed"),
        v("ann", "def g(x):\n    return x * x", exercise="Exercise 2"),
        v("hal", "def g(x):\n    return x ** 2", exercise="Exercise 2")])
    assert [(g["exercise"], g["students"], g["statuses"]) for g in groups] == [
        ("Exercise 1", ["ann", "ben"], ["passed", "passed"]),
        ("Exercise 1", ["cat", "gus"], ["passed", "failed"])]


def test_identical_report_from_a_class_run(tmp_path, lessons):
    sub = tmp_path / "sub"
    _write(sub / "ann" / "01_tiny.ipynb", _nb(TINY))
    copy = [(k, s.replace("    return 2 * x", "    # mine!\n    return 2*x")) for k, s in TINY]
    _write(sub / "ben" / "01_tiny.ipynb", _nb(copy))
    _write(sub / "cat" / "01_tiny.ipynb", _student(TINY, my_double="x + x", my_square=None))
    _write(sub / "dan" / "01_tiny.ipynb", _student(TINY, my_double=None, my_square=None))
    out = tmp_path / "out"
    grade_class(sub, out, lessons=lessons, grader=fake_grade,
                progress_stream=open(os.devnull, "w"))  # noqa: SIM115
    with open(out / "identical.csv", newline="", encoding="utf-8") as f:
        got = [(r["exercise"], r["students"]) for r in csv.DictReader(f)]
    assert got == [("Exercise 1", "ann; ben"), ("Exercise 2", "ann; ben")]  # no stubs grouped
    page = (out / "identical.html").read_text(encoding="utf-8")
    assert "return 2 * x" in page and "ann (passed), ben (passed)" in page


# -- parallel --------------------------------------------------------------------------------------

def _units(root: Path, lessons: Path, n: int = 6, marker: str = "") -> list[pool.Unit]:
    units = []
    for i in range(n):
        body = ["2 * x", "2 + x", None][i % 3]
        cells = _student(TINY, my_double=body)["cells"]
        if marker:
            cells.append({"cell_type": "code", "id": "ffffffff", "metadata": {}, "outputs": [],
                          "execution_count": None, "source": marker})
        nb = _write(root / f"s{i}" / "01_tiny.ipynb", {**_nb([]), "cells": cells})
        units.append(pool.Unit(f"s{i}", "01_tiny", nb, lessons / "01_tiny.ipynb"))
    return units


def _summary(results):
    return [(r.student, r.lesson, r.notebook_error, [(v.exercise, v.status, v.failed_subtests)
                                                     for v in r.verdicts]) for r in results]


def test_two_workers_give_the_grades_of_one_and_survive_a_killed_process(tmp_path, lessons):
    units = _units(tmp_path, lessons)
    killer = _write(tmp_path / "zz" / "01_tiny.ipynb",
                    _nb(TINY + [("code", "# KILL MY PROCESS")]))
    seen = []
    one = pool.run_units(units, workers=1, grader=fake_grade)
    two = pool.run_units(units + [pool.Unit("zz", "01_tiny", killer, lessons / "01_tiny.ipynb")],
                         workers=2, grader=fake_grade, retries=1,
                         on_result=lambda u, r: seen.append(u.student))
    assert _summary(two[:-1]) == _summary(one)
    assert {v[1] for r in one for v in _summary([r])[0][3]} == {"passed", "failed",
                                                                 "not attempted"}
    assert "died 2 times" in two[-1].notebook_error and two[-1].verdicts == []
    assert sorted(seen) == sorted(u.student for u in units) + ["zz"]  # each reported once
    with pytest.raises(ValueError, match="workers"):
        pool.run_units(units, workers=0, grader=fake_grade)


@pytest.fixture(scope="module")
def dask_client():
    from dask.distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=":0") as cluster, Client(cluster) as client:
        yield client


def test_dask_local_cluster_streams_results_and_retries_a_lost_worker(tmp_path, lessons,
                                                                      dask_client):
    units = _units(tmp_path, lessons, n=8, marker="# SLEEP 0.6")
    serial = pool.run_units(units, workers=1, grader=fake_grade)
    killed = []
    order = []

    def on_result(u, r):
        order.append(u.student)
        if not killed:  # the first result in: kill a worker that has units in hand
            busy = {w: len(ks) for w, ks in dask_client.processing().items() if ks}
            pids = dask_client.run(os.getpid, workers=[max(busy, key=busy.get)])
            (pid,) = pids.values()
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)

    got = pool.run_units(units, scheduler=dask_client, grader=fake_grade, on_result=on_result)
    assert killed and sorted(order) == sorted(u.student for u in units)
    assert [r.notebook_error for r in got] == [None] * len(units)  # every unit, none lost
    assert _summary(got) == _summary(serial)
    assert killed[0] not in dask_client.run(os.getpid).values()  # the worker was really lost


def test_the_command_on_a_local_dask_cluster(tmp_path, lessons):
    sub = _class(tmp_path)
    quiet = open(os.devnull, "w")  # noqa: SIM115
    grade_class(sub, tmp_path / "serial", lessons=lessons, grader=fake_grade,
                progress_stream=quiet)
    res = grade_class(sub, tmp_path / "dask", lessons=lessons, grader=fake_grade, workers=2,
                      scheduler="local", progress_stream=quiet)
    assert _rows(res["csv"]) == _rows(tmp_path / "serial" / "grades.csv")
    with Gradebook(tmp_path / "dask" / "gradebook.sqlite") as gb:
        (run,) = gb.runs()
        assert (run["scheduler"], run["workers"], run["units"], run["status"]) == (
            "local", 2, 6, "finished")


def test_progress_line():
    import io

    units = [pool.Unit(s, l, Path("x"), Path("y")) for s in "ab" for l in ("01", "02")]
    buf = io.StringIO()
    p = pool.Progress(units, stream=buf)
    r = pool.error_result(units[0], "boom")
    for u in units[:3]:
        p(u, r)
    lines = buf.getvalue().splitlines()  # not a terminal: a line when a student is complete
    assert len(lines) == 1
    assert lines[0].startswith("grading: 1/2 students, 2/4 notebooks (2 with errors), ")
    assert p.line().startswith("grading: 1/2 students, 3/4 notebooks (3 with errors), ")
    assert p.seconds_left() is not None and p.seconds_left() >= 0


# -- the command, end to end, on a real lesson ---------------------------------------------------

def _fill(nb: dict, name: str, body: str) -> dict:
    """Put ``body`` in place of the stub in the cell defining ``name`` (a student's answer)."""
    for c in nb["cells"]:
        src = "".join(c["source"]) if isinstance(c["source"], list) else c["source"]
        if c["cell_type"] == "code" and src.lstrip().startswith(f"def {name}("):
            c["source"] = src.replace('    # YOUR CODE HERE\n    raise NotImplementedError('
                                      '"write your solution here")', body)
    return nb


@pytest.fixture(scope="module")
def real_class(tmp_path_factory):
    """Three students graded by the real command on lesson 03: right, wrong + stubs, a zip."""
    import nbformat

    from animlib.lessons.student import strip_notebook

    root = tmp_path_factory.mktemp("real-class")
    lessons = root / "lessons"
    lessons.mkdir()
    teacher = REPO / "notebooks" / "03_hermite.ipynb"
    (lessons / teacher.name).write_bytes(teacher.read_bytes())
    sub = root / "submissions"
    (sub / "ann").mkdir(parents=True)
    (sub / "ann" / teacher.name).write_bytes(teacher.read_bytes())
    stub, n = strip_notebook(nbformat.read(teacher, as_version=4), teacher.name)
    assert n == 3
    ben = _fill(json.loads(nbformat.writes(stub)), "my_midpoint",
                "    return 0.5 * (p0 + p1) + 0.25 * (m0 - m1)   # 1/4, not 1/8")
    _write(sub / "ben" / teacher.name, ben)
    with zipfile.ZipFile(sub / "cat.zip", "w") as zf:  # ann's solutions, renamed file
        zf.writestr("cat/03_mine.ipynb", teacher.read_bytes())
    out = root / "out"
    proc = subprocess.run([sys.executable, "-m", "animlib.grade", str(sub), str(out),
                           "--lessons", str(lessons), "--workers", "2", "--cell-seconds", "60"],
                          capture_output=True, text=True, timeout=600)
    return proc, out


@pytest.mark.notebooks
def test_the_command_end_to_end_on_a_real_lesson(real_class):
    proc, out = real_class
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "graded 3 students (3 notebooks)" in proc.stdout
    rows = _rows(out / "grades.csv")
    ex = [f"03_hermite Exercise {i}" for i in (1, 2, 3)]
    assert [rows["ann"][c] for c in ex] == ["passed"] * 3 and rows["ann"]["points"] == "6"
    assert [rows["cat"][c] for c in ex] == ["passed"] * 3
    assert [rows["ben"][c] for c in ex] == ["not attempted", "failed", "not attempted"]
    assert rows["ben"]["points"] == "0" and rows["ben"]["max points"] == "6"
    assert rows["ben"]["problem"] == ""  # the checker cell stopping on his answer is no problem
    page = (out / "feedback" / "ben.html").read_text(encoding="utf-8")
    ex2, ex3 = page.index("Exercise 2 (core)"), page.index("Exercise 3 (stretch)")
    assert "data:image/png;base64," in page[ex2:ex3]  # the failed card's picture
    assert ">failed<" in page[ex2:ex3]
    with open(out / "identical.csv", newline="", encoding="utf-8") as f:
        same = [(r["exercise"], r["students"]) for r in csv.DictReader(f)]
    assert same == [(e, "ann; cat") for e in ("Exercise 1", "Exercise 2", "Exercise 3")]
    with Gradebook(out / "gradebook.sqlite") as gb:
        assert len(gb.verdicts()) == 9
        assert {u["notebook"] for u in gb.units()} == {"ann/03_hermite.ipynb",
                                                       "ben/03_hermite.ipynb",
                                                       "cat.zip:03_mine.ipynb"}
    assert main(["/nonexistent-submissions", str(out / "x")]) == 2


@pytest.mark.browser
def test_screenshot_of_a_feedback_page(real_class):
    from jupyterlab_harness import chromium, require_browser

    require_browser()
    from playwright.sync_api import sync_playwright

    proc, out = real_class
    assert proc.returncode == 0, proc.stderr[-3000:]
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    shot = ARTIFACTS / "feedback.png"
    with sync_playwright() as p:
        context = chromium(p, out / "chromium-profile")
        try:
            page = context.new_page()
            page.route("**/*", lambda route: route.continue_() if route.request.url.startswith(
                "file://") else route.abort())
            page.goto((out / "feedback" / "ben.html").as_uri())
            images = page.evaluate("Array.from(document.images).map(i => [i.complete, "
                                   "i.naturalWidth])")
            assert len(images) >= 1 and all(ok and w > 0 for ok, w in images), images
            assert "0 of 6 points" in page.inner_text("h2")
            page.screenshot(path=str(shot), full_page=True)
        finally:
            context.close()
    assert shot.stat().st_size > 20_000
