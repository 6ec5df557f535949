"""Tests of the student workspace (``animlib.lessons.workspace``, ``bash dev lessons``).

The promise: a re-run adds new lessons and updates the ones the student has not touched, and
never overwrites, deletes or writes through a symlink a file the student has.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import nbformat
import pytest

from animlib.lessons import workspace as ws
from animlib.lessons.student import STUB, write_student_copies

REPO = Path(__file__).resolve().parents[1]
NOTEBOOKS = REPO / "notebooks"
LESSON = "04_catmull_rom_kochanek_bartels.ipynb"
OTHER = "03_hermite.ipynb"


@pytest.fixture
def lessons(tmp_path) -> Path:
    """A temporary copy of four of the teacher's lessons, free to change."""
    dst = tmp_path / "notebooks"
    dst.mkdir()
    for p in NOTEBOOKS.glob("0[0345]_*.ipynb"):
        shutil.copy(p, dst / p.name)
    return dst


def _edit(path: Path, text: str) -> None:
    """Append a code cell, the way a student (or the teacher) changes a notebook."""
    nb = nbformat.read(path, as_version=4)
    nb.cells.append(nbformat.v4.new_code_cell(text))
    nbformat.write(nb, path)


def _has(path: Path, text: str) -> bool:
    return any(text in c.source for c in nbformat.read(path, as_version=4).cells)


def _no_temp_files(folder: Path) -> bool:
    return not [p for p in folder.iterdir() if p.name.endswith(".tmp")]


# ------------------------------------------------------------------ first run


def test_first_run_writes_a_student_copy_of_every_lesson(tmp_path):
    lessons, student = tmp_path / "notebooks", tmp_path / "student"
    shutil.copytree(NOTEBOOKS, lessons, ignore=shutil.ignore_patterns(".*"))
    report = ws.prepare(lessons, student)
    names = sorted(p.name for p in lessons.glob("*.ipynb"))
    assert [c.name for c in report.changes] == names
    assert {c.action for c in report.changes} == {"created"}
    assert sorted(p.name for p in student.glob("*.ipynb")) == names
    stubs = 0
    for p in student.glob("*.ipynb"):
        nb = nbformat.read(p, as_version=4)
        for c in nb.cells:
            if c.cell_type == "code":
                assert "# BEGIN SOLUTION" not in c.source, p.name
                assert c.outputs == [] and c.execution_count is None
                stubs += STUB[1] in c.source
    assert stubs >= 10                       # the exercises became stubs
    manifest = json.loads((student / ws.MANIFEST).read_text())
    assert set(manifest["files"]) == set(names)
    assert f"{len(names)} new" in report.summary()
    assert _no_temp_files(student)
    # ordinary file permissions, not a temporary file's 0600
    assert (student / LESSON).stat().st_mode & 0o044 == 0o044 & ~ws._umask()


# ------------------------------------------------------------------ re-runs


def test_rerun_keeps_the_students_edit_and_writes_a_changed_lesson_beside(lessons, tmp_path):
    student = tmp_path / "student"
    ws.prepare(lessons, student)
    _edit(student / LESSON, "my_answer = 42  # the student's work")
    mine = (student / LESSON).read_bytes()

    report = ws.prepare(lessons, student)                 # nothing changed upstream
    assert (student / LESSON).read_bytes() == mine
    assert {c.name: c.action for c in report.changes}[LESSON] == "kept"
    assert not list(student.glob("*.new*.ipynb"))

    _edit(lessons / LESSON, "teacher_fix = 1")             # the teacher changes two lessons:
    _edit(lessons / OTHER, "teacher_fix = 2")              # one edited by the student, one not
    report = ws.prepare(lessons, student)
    actions = {c.name: c.action for c in report.changes}
    assert actions[LESSON] == "beside" and actions[OTHER] == "updated"
    assert (student / LESSON).read_bytes() == mine         # the student's file untouched
    beside = student / LESSON.replace(".ipynb", ".new.ipynb")
    assert beside.is_file() and _has(beside, "teacher_fix = 1")
    assert not _has(beside, "my_answer")
    assert _has(student / OTHER, "teacher_fix = 2")        # untouched copy: simply updated
    assert beside.name in report.summary() and "untouched" in report.summary()

    again = ws.prepare(lessons, student)                   # stable: nothing more to do
    assert {c.action for c in again.changes} <= {"kept", "unchanged"}
    assert sorted(p.name for p in student.glob("*.new*")) == [beside.name]

    _edit(lessons / LESSON, "teacher_fix = 3")             # a newer version replaces our .new
    ws.prepare(lessons, student)
    assert _has(beside, "teacher_fix = 3")
    _edit(beside, "student looked at the new version")     # ...unless the student changed it
    _edit(lessons / LESSON, "teacher_fix = 4")
    ws.prepare(lessons, student)
    assert _has(beside, "student looked at the new version") and not _has(beside, "teacher_fix = 4")
    assert _has(student / LESSON.replace(".ipynb", ".new2.ipynb"), "teacher_fix = 4")
    assert (student / LESSON).read_bytes() == mine
    assert _no_temp_files(student)


def test_a_new_lesson_is_added_and_a_missing_one_written_again(lessons, tmp_path):
    student = tmp_path / "student"
    ws.prepare(lessons, student)
    shutil.copy(lessons / OTHER, lessons / "13_new_topic.ipynb")
    (student / LESSON).unlink()
    report = ws.prepare(lessons, student)
    actions = {c.name: c.action for c in report.changes}
    assert actions["13_new_topic.ipynb"] == "created" and actions[LESSON] == "created"
    assert (student / "13_new_topic.ipynb").is_file() and (student / LESSON).is_file()
    assert "13_new_topic.ipynb: new lesson" in report.summary()


def test_an_old_workspace_without_manifest_is_treated_as_the_students(lessons, tmp_path):
    student = tmp_path / "student"
    ws.prepare(lessons, student)
    _edit(student / LESSON, "my_answer = 1")
    mine = (student / LESSON).read_bytes()
    (student / ws.MANIFEST).write_text("{ not json")       # damaged (or missing) manifest
    report = ws.prepare(lessons, student)
    actions = {c.name: c.action for c in report.changes}
    assert actions[LESSON] == "beside" and actions[OTHER] == "unchanged"
    assert (student / LESSON).read_bytes() == mine
    assert "unreadable" in report.summary()


# ------------------------------------------------------------------ safety


def test_a_symlink_in_the_workspace_is_never_written_through(lessons, tmp_path):
    student = tmp_path / "student"
    ws.prepare(lessons, student)
    outside = tmp_path / "outside.ipynb"
    outside.write_bytes((student / LESSON).read_bytes())
    before = outside.read_bytes()
    (student / LESSON).unlink()
    (student / LESSON).symlink_to(outside)                    # the lesson is a link out
    decoy = tmp_path / "decoy.txt"
    decoy.write_text("not yours")
    (student / LESSON.replace(".ipynb", ".new.ipynb")).symlink_to(decoy)   # and so is .new
    _edit(lessons / LESSON, "teacher_fix = 1")
    report = ws.prepare(lessons, student)
    assert outside.read_bytes() == before and decoy.read_text() == "not yours"
    assert (student / LESSON).is_symlink()
    change = {c.name: c for c in report.changes}[LESSON]
    assert change.action == "beside" and not change.path.is_symlink()
    assert change.path.parent == student and _has(change.path, "teacher_fix = 1")
    # a dangling link is not "missing": it is left alone too
    (student / OTHER).unlink()
    (student / OTHER).symlink_to(tmp_path / "nowhere.ipynb")
    ws.prepare(lessons, student)
    assert (student / OTHER).is_symlink() and not (tmp_path / "nowhere.ipynb").exists()
    # a symlinked manifest is refused
    (student / ws.MANIFEST).unlink()
    (student / ws.MANIFEST).symlink_to(decoy)
    with pytest.raises(ValueError, match="symbolic link"):
        ws.prepare(lessons, student)
    assert decoy.read_text() == "not yours"


def test_a_workspace_in_the_lessons_folder_is_refused(lessons):
    before = sorted(p.name for p in lessons.iterdir())
    for bad in (lessons, lessons / "student", lessons / "." / "x" / ".."):
        with pytest.raises(ValueError, match="lessons folder"):
            ws.prepare(lessons, bad)
        with pytest.raises(ValueError, match="lessons folder"):
            ws.fresh_copy(lessons, bad, "04")
    assert sorted(p.name for p in lessons.iterdir()) == before


def test_plain_student_copies_refuse_to_overwrite_a_workspace(lessons, tmp_path):
    student = tmp_path / "student"
    ws.prepare(lessons, student)
    _edit(student / LESSON, "my_answer = 42")
    mine = (student / LESSON).read_bytes()
    with pytest.raises(ValueError, match="student workspace"):
        write_student_copies(lessons, student)
    assert (student / LESSON).read_bytes() == mine


def test_a_broken_lesson_writes_nothing(lessons, tmp_path):
    nb = nbformat.read(lessons / LESSON, as_version=4)
    nb.cells.append(nbformat.v4.new_code_cell("def f():\n    # BEGIN SOLUTION\n    return 1\n"))
    nbformat.write(nb, lessons / LESSON)
    with pytest.raises(ValueError, match=LESSON):
        ws.prepare(lessons, tmp_path / "student")
    assert not (tmp_path / "student").exists()


def test_an_interrupted_write_leaves_the_old_file_and_no_temporary(lessons, tmp_path, monkeypatch):
    student = tmp_path / "student"
    ws.prepare(lessons, student)
    old = (student / OTHER).read_bytes()
    _edit(lessons / OTHER, "teacher_fix = 1")

    def boom(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(ws.os, "replace", boom)
    with pytest.raises(OSError, match="disk full"):
        ws.prepare(lessons, student)
    assert (student / OTHER).read_bytes() == old and _no_temp_files(student)


# ------------------------------------------------------------------ a fresh copy of one lesson


def test_fresh_copy_keeps_the_old_file_as_a_backup(lessons, tmp_path):
    student = tmp_path / "student"
    ws.prepare(lessons, student)
    _edit(student / LESSON, "my_answer = 42")
    mine = (student / LESSON).read_bytes()
    change = ws.fresh_copy(lessons, student, "04")
    assert change.action == "fresh" and change.backup.read_bytes() == mine
    assert change.backup.name.startswith("04_catmull_rom_kochanek_bartels.backup-")
    assert not _has(student / LESSON, "my_answer")
    second = ws.fresh_copy(lessons, student, "04_catmull_rom_kochanek_bartels")
    assert second.backup != change.backup and change.backup.read_bytes() == mine
    # the fresh copy counts as untouched: a teacher change simply updates it
    _edit(lessons / LESSON, "teacher_fix = 1")
    assert {c.name: c.action for c in ws.prepare(lessons, student).changes}[LESSON] == "updated"
    with pytest.raises(ValueError, match="several lessons.*00_index"):
        ws.fresh_copy(lessons, student, "0")
    with pytest.raises(ValueError, match="no lesson"):
        ws.fresh_copy(lessons, student, "99")


# ------------------------------------------------------------------ the commands


def test_command_line_reports_errors_with_exit_code_2(lessons):
    proc = subprocess.run([sys.executable, "-m", "animlib.lessons.workspace", str(lessons),
                           str(lessons / "inside")], capture_output=True, text=True)
    assert proc.returncode == 2 and "lessons folder" in proc.stderr


def _venv_wrapper(tmp_path: Path) -> Path:
    """A venv folder whose python is this interpreter and whose install stamp is current."""
    venv = tmp_path / "venv"
    (venv / "bin").mkdir(parents=True)
    py = venv / "bin" / "python"
    py.write_text(f'#!/bin/sh\nexec "{sys.executable}" "$@"\n')
    py.chmod(0o755)
    jupyter = venv / "bin" / "jupyter"           # a stand-in that only shows how it was called
    jupyter.write_text('#!/bin/sh\necho "jupyter $*"\n')
    jupyter.chmod(0o755)
    (venv / ".animlib-installed").touch()        # newer than pyproject.toml: no reinstall
    return venv


def test_bash_dev_lessons_prepare_keeps_an_edit_and_fresh_keeps_a_backup(tmp_path):
    student = tmp_path / "student"
    env = dict(os.environ, ANIMLIB_VENV=str(_venv_wrapper(tmp_path)),
               ANIMLIB_WORKSPACE=str(student))

    def dev(*args):
        return subprocess.run(["bash", str(REPO / "dev"), "lessons", *args], env=env,
                              capture_output=True, text=True, timeout=300, check=True)

    out = dev("--prepare")
    names = sorted(p.name for p in NOTEBOOKS.glob("*.ipynb"))
    assert sorted(p.name for p in student.glob("*.ipynb")) == names
    assert "your work is kept in" in out.stderr and "00_index.ipynb: new lesson" in out.stdout
    _edit(student / LESSON, "my_answer = 42")
    mine = (student / LESSON).read_bytes()
    dev("--prepare")
    assert (student / LESSON).read_bytes() == mine
    out = dev("--prepare", "--fresh", "04")
    backups = list(student.glob("04_*.backup-*.ipynb"))
    assert len(backups) == 1 and backups[0].read_bytes() == mine
    assert "fresh copy" in out.stdout and not _has(student / LESSON, "my_answer")


def test_bash_dev_lessons_opens_the_workspace_and_solutions_open_the_teachers(tmp_path):
    student = tmp_path / "student"
    env = dict(os.environ, ANIMLIB_VENV=str(_venv_wrapper(tmp_path)),
               ANIMLIB_WORKSPACE=str(student))

    def dev(*args):
        out = subprocess.run(["bash", str(REPO / "dev"), "lessons", *args], env=env,
                             capture_output=True, text=True, timeout=300, check=True).stdout
        return next(line for line in out.splitlines() if line.startswith("jupyter "))

    line = dev()
    assert f"--ServerApp.root_dir={student}" in line and "/lab/tree/00_index.ipynb" in line
    assert (student / "00_index.ipynb").is_file()
    line = dev("--solutions", "--port=9999")
    assert f"--ServerApp.root_dir={NOTEBOOKS}" in line and line.endswith("--port=9999")
