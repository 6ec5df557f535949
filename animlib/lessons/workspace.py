"""The student workspace: your own copies of the lessons, which a re-run never overwrites.

Usage::

    python -m animlib.lessons.workspace LESSONS_DIR WORKSPACE_DIR          # prepare
    python -m animlib.lessons.workspace LESSONS_DIR WORKSPACE_DIR --fresh 04

(``bash dev lessons`` runs the first, then opens JupyterLab in the workspace;
``bash dev lessons --fresh 04`` the second.) From Python: :func:`prepare` and
:func:`fresh_copy`.

:func:`prepare` writes a student copy (:func:`animlib.lessons.student.strip_notebook`:
solutions replaced by stubs, outputs cleared) of every ``LESSONS_DIR/*.ipynb`` into
the workspace, and copies the other plain files beside the lessons. A manifest
(``.animlib-workspace.json`` in the workspace) remembers, per file, the SHA-256 of
the teacher's source it was made from and of the bytes written. On a later run,
per file:

- missing in the workspace: written;
- the teacher's source unchanged: left alone (whatever the student did to it);
- the teacher's source changed and the student's file is still exactly what was
  written: replaced by the new copy;
- the teacher's source changed and the student's file differs from what was
  written (the student edited it, or JupyterLab saved it): **left untouched**; the
  new copy is written beside it as ``NN_name.new.ipynb`` and a message says so.

The student's files are never overwritten, never deleted and never written through
a symbolic link (a symlink in the workspace counts as the student's file: the new
copy goes beside it). Every write is atomic: a temporary file in the same folder,
flushed to disk, then renamed over the target with :func:`os.replace`, so an
interrupted run leaves either the old or the new file, never half of one. A
workspace equal to, or inside, the lessons folder is refused.

:func:`fresh_copy` gives a fresh student copy of one lesson: the current file is
renamed to ``NN_name.backup-YYYYmmdd-HHMMSS.ipynb`` (kept, never deleted) and a new
copy is written in its place.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from animlib._atomic import write_bytes

__all__ = ["MANIFEST", "Change", "Report", "prepare", "fresh_copy", "main"]

#: The manifest's file name inside the workspace.
MANIFEST = ".animlib-workspace.json"
_VERSION = 1


@dataclass(frozen=True)
class Change:
    """What :func:`prepare` or :func:`fresh_copy` did to one file of the workspace.

    Attributes
    ----------
    name : str
        The lesson's (or file's) name, e.g. ``"04_catmull_rom_kochanek_bartels.ipynb"``.
    action : str
        ``"created"`` (was missing), ``"updated"`` (untouched by the student, the
        teacher's version changed), ``"beside"`` (the student's file kept, the new
        version written to ``path``), ``"kept"`` (the student's file kept, the
        teacher's version unchanged), ``"unchanged"`` (nothing to do) or
        ``"fresh"`` (a fresh copy; the old file renamed to ``backup``).
    path : Path
        The file written, or the file left alone.
    backup : Path or None
        For ``"fresh"``: where the previous file was moved.
    """

    name: str
    action: str
    path: Path
    backup: Path | None = None

    @property
    def message(self) -> str:
        """One line for the student."""
        p = self.path.name
        return {
            "created": f"{self.name}: new lesson, written",
            "updated": f"{self.name}: updated to the teacher's new version "
                       "(you had not changed it)",
            "beside": f"{self.name}: the teacher's version changed and you have changed yours; "
                      f"your file is untouched, the new version is in {p}",
            "kept": f"{self.name}: yours (changed by you), kept",
            "unchanged": f"{self.name}: up to date",
            "fresh": f"{self.name}: fresh copy written; your previous file is kept as "
                     f"{self.backup.name if self.backup else '?'}",
        }[self.action]


@dataclass
class Report:
    """The result of :func:`prepare`.

    Attributes
    ----------
    workspace : Path
        The workspace folder.
    changes : list of Change
        One per lesson file (and other file) of the lessons folder, in name order.
    notes : list of str
        Warnings that are not about one file (e.g. an unreadable manifest).
    """

    workspace: Path
    changes: list[Change] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def by_action(self, action: str) -> list[Change]:
        """The changes with that ``action``."""
        return [c for c in self.changes if c.action == action]

    def summary(self) -> str:
        """What happened, for the terminal: one line per file that needs the student's eye."""
        lines = list(self.notes)
        lines += [c.message for c in self.changes if c.action in ("created", "updated", "beside")]
        counts = {a: len(self.by_action(a)) for a in ("created", "updated", "beside")}
        lines.append(f"workspace {self.workspace}: {len(self.changes)} files, "
                     f"{counts['created']} new, {counts['updated']} updated, "
                     f"{counts['beside']} new version(s) written beside your own")
        return "\n".join(lines)


# ------------------------------------------------------------------ small safe file operations


def _sha(b: bytes) -> str:
    return hashlib.sha256(b).hexdigest()


def _atomic_write(target: Path, data: bytes) -> None:
    """Write ``data`` to ``target`` atomically (:func:`animlib._atomic.write_bytes`); never
    through a symlink (the callers refuse symlinked targets, and so does this)."""
    if target.is_symlink():
        raise ValueError(f"{target}: is a symbolic link; not written")
    write_bytes(target, data, mode=0o666 & ~_umask())


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _read_bytes(p: Path) -> bytes | None:
    """The bytes of a regular file (not a symlink), or None."""
    if p.is_symlink() or not p.is_file():
        return None
    return p.read_bytes()


def _check_folders(lessons: Path, workspace: Path) -> tuple[Path, Path]:
    if not lessons.is_dir():
        raise ValueError(f"lessons_dir: {lessons} is not a folder")
    src = lessons.resolve()
    dst = workspace.resolve()
    if dst == src or src in dst.parents:
        raise ValueError(f"workspace_dir: {workspace} is the lessons folder or inside it; "
                         "the teacher's notebooks would be mixed with the student's")
    if workspace.exists() and not workspace.is_dir():
        raise ValueError(f"workspace_dir: {workspace} exists and is not a folder")
    return src, dst


# ------------------------------------------------------------------ the teacher's side


def _student_bytes(path: Path) -> bytes:
    """The student copy of one lesson (or the bytes of another file), as written to disk."""
    raw = path.read_bytes()
    if path.suffix != ".ipynb":
        return raw
    import nbformat

    from animlib.lessons.student import strip_notebook

    try:
        nb = nbformat.reads(raw.decode("utf-8"), as_version=4)
    except Exception as exc:
        raise ValueError(f"{path.name}: cannot read the notebook ({exc})") from None
    student, _ = strip_notebook(nb, path.name)
    text = nbformat.writes(student, version=4)
    if not text.endswith("\n"):
        text += "\n"
    return text.encode("utf-8")


def _sources(src: Path) -> list[Path]:
    """The files of the lessons folder that go into the workspace: lessons and plain files."""
    return sorted(p for p in src.iterdir()
                  if p.is_file() and not p.is_symlink() and not p.name.startswith("."))


# ------------------------------------------------------------------ the manifest


def _load_manifest(dst: Path, notes: list[str]) -> dict:
    m = dst / MANIFEST
    if m.is_symlink():
        raise ValueError(f"{m}: is a symbolic link; refusing to use it")
    if not m.exists():
        return {}
    try:
        doc = json.loads(m.read_text(encoding="utf-8"))
        files = doc["files"]
        if not isinstance(files, dict):
            raise TypeError("files is not a mapping")
        return files
    except Exception as exc:  # noqa: BLE001 - any damage: start over, safely
        notes.append(f"{MANIFEST}: unreadable ({exc}); every existing file is treated as yours")
        return {}


def _save_manifest(dst: Path, files: dict) -> None:
    doc = {"version": _VERSION, "about": "animlib student workspace: what was written here "
           "(do not edit; delete it to treat every file as yours)", "files": files}
    _atomic_write(dst / MANIFEST,
                  (json.dumps(doc, indent=1, sort_keys=True) + "\n").encode("utf-8"))


def _beside_name(name: str, n: int) -> str:
    stem, dot, ext = name.rpartition(".")
    if not dot:
        stem, ext = name, ""
    tag = "new" if n == 1 else f"new{n}"
    return f"{stem}.{tag}.{ext}" if ext else f"{stem}.{tag}"


def _write_beside(dst: Path, name: str, data: bytes, entry: dict) -> Path:
    """Write ``data`` beside the student's ``name`` as ``.new`` (``.new2``… if that is theirs)."""
    ours = entry.get("beside", {})
    n = 1
    while True:
        cand = dst / _beside_name(name, n)
        cur = _read_bytes(cand)
        free = not cand.exists() and not cand.is_symlink()
        if free or (cur is not None and ours.get(cand.name) == _sha(cur)):
            _atomic_write(cand, data)
            entry["beside"] = {cand.name: _sha(data)}
            return cand
        n += 1


# ------------------------------------------------------------------ prepare / fresh


def prepare(lessons_dir, workspace_dir) -> Report:
    """Create or refresh the student workspace, never overwriting the student's work.

    Parameters
    ----------
    lessons_dir : str or Path
        The teacher's lessons (``notebooks/``).
    workspace_dir : str or Path
        The student's folder (``student/``); created if missing. It must not be
        ``lessons_dir`` or inside it.

    Returns
    -------
    Report
        One :class:`Change` per file; :meth:`Report.summary` for the terminal.

    Raises
    ------
    ValueError
        For a missing lessons folder, a workspace in the lessons folder, a lesson
        with broken solution markers (nothing is written then), or a symlinked
        manifest.

    See Also
    --------
    fresh_copy : a fresh copy of one lesson, the old one kept as a backup.
    animlib.lessons.student.write_student_copies : plain copies, no manifest.
    """
    lessons, workspace = Path(lessons_dir), Path(workspace_dir)
    src, dst = _check_folders(lessons, workspace)
    report = Report(workspace=workspace)
    # convert everything first: a broken lesson stops the run before anything is written
    todo = [(p.name, _sha(p.read_bytes()), _student_bytes(p)) for p in _sources(src)]
    dst.mkdir(parents=True, exist_ok=True)
    files = _load_manifest(dst, report.notes)
    for name, teacher_sha, data in todo:
        target = dst / name
        entry = dict(files.get(name, {}))
        current = _read_bytes(target)
        new_sha = _sha(data)
        if current is None and not target.exists() and not target.is_symlink():
            _atomic_write(target, data)
            entry = {"teacher": teacher_sha, "written": new_sha}
            action, path = "created", target
        elif current is not None and _sha(current) == new_sha:
            # already what the teacher's version gives (e.g. a copy from an earlier tool)
            entry.update(teacher=teacher_sha, written=new_sha)
            action, path = "unchanged", target
        elif entry.get("teacher") == teacher_sha:
            action, path = "kept", target          # teacher unchanged: the file is the student's
        elif (current is not None and "written" in entry
              and _sha(current) == entry["written"]):
            _atomic_write(target, data)             # untouched by the student: update it
            entry.update(teacher=teacher_sha, written=new_sha)
            entry.pop("beside", None)
            action, path = "updated", target
        else:
            # changed by the student (or a symlink, or unknown to the manifest): never touched
            path = _write_beside(dst, name, data, entry)
            entry["teacher"] = teacher_sha
            action = "beside"
        files[name] = entry
        report.changes.append(Change(name, action, path))
    _save_manifest(dst, files)
    return report


def _find_lesson(src: Path, lesson: str) -> Path:
    names = [p for p in _sources(src) if p.suffix == ".ipynb"]
    key = lesson.removesuffix(".ipynb")
    hits = [p for p in names if p.stem == key] or [p for p in names if p.stem.startswith(key)]
    if len(hits) != 1:
        have = ", ".join(p.stem for p in names)
        what = "no lesson" if not hits else "several lessons"
        raise ValueError(f"lesson: {what} match {lesson!r}; the lessons are: {have}")
    return hits[0]


def fresh_copy(lessons_dir, workspace_dir, lesson: str) -> Change:
    """Replace one lesson of the workspace by a fresh student copy, keeping the old one.

    Parameters
    ----------
    lessons_dir, workspace_dir : str or Path
        As for :func:`prepare`.
    lesson : str
        The lesson's number or name: ``"04"``, ``"04_catmull_rom_kochanek_bartels"``
        or its file name.

    Returns
    -------
    Change
        ``action == "fresh"``; ``backup`` is where the previous file went
        (``NN_name.backup-YYYYmmdd-HHMMSS.ipynb``, never deleted), or None when there
        was none.

    Raises
    ------
    ValueError
        When no lesson, or several, match ``lesson`` (the message lists them).

    See Also
    --------
    prepare : create or refresh the whole workspace.
    """
    lessons, workspace = Path(lessons_dir), Path(workspace_dir)
    src, dst = _check_folders(lessons, workspace)
    source = _find_lesson(src, str(lesson))
    data = _student_bytes(source)
    dst.mkdir(parents=True, exist_ok=True)
    notes: list[str] = []
    files = _load_manifest(dst, notes)
    target = dst / source.name
    backup = None
    if target.exists() or target.is_symlink():
        stamp = time.strftime("%Y%m%d-%H%M%S")
        n, backup = 1, dst / f"{source.stem}.backup-{stamp}{source.suffix}"
        while backup.exists() or backup.is_symlink():
            n += 1
            backup = dst / f"{source.stem}.backup-{stamp}-{n}{source.suffix}"
        os.rename(target, backup)   # moves the file (or the link itself); nothing is deleted
    _atomic_write(target, data)
    files[source.name] = {"teacher": _sha(source.read_bytes()), "written": _sha(data)}
    _save_manifest(dst, files)
    return Change(source.name, "fresh", target, backup)


# ------------------------------------------------------------------ command line


def main(argv=None) -> int:
    """Command line: ``python -m animlib.lessons.workspace LESSONS WORKSPACE [--fresh N]``."""
    ap = argparse.ArgumentParser(
        prog="python -m animlib.lessons.workspace",
        description="Prepare the student workspace: student copies of the lessons; a re-run "
                    "adds new lessons and never overwrites a notebook you changed.")
    ap.add_argument("lessons_dir", help="the teacher's lessons (notebooks/)")
    ap.add_argument("workspace_dir", help="the student's folder (student/)")
    ap.add_argument("--fresh", metavar="LESSON", action="append", default=[],
                    help="write a fresh copy of this lesson (e.g. 04); the old one is kept "
                         "as NN_name.backup-<time>.ipynb")
    args = ap.parse_args(argv)
    try:
        report = prepare(args.lessons_dir, args.workspace_dir)
        print(report.summary())
        for lesson in args.fresh:
            print(fresh_copy(args.lessons_dir, args.workspace_dir, lesson).message)
    except (ValueError, OSError) as exc:
        print(f"animlib.lessons.workspace: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
