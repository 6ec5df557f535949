"""Find the students' submissions and match their notebooks to the teacher's lessons.

SUBMISSIONS holds one entry per student: a folder ``<student>/`` or a zip ``<student>.zip``
with the student's lesson notebooks (at any depth; ``.ipynb_checkpoints`` and ``__MACOSX`` are
ignored). The student's name is the folder's name or the zip's stem.

A zip is extracted into a temporary folder with every member checked first: no absolute path,
no ``..`` component, no link, no device, at most :data:`MAX_MEMBERS` members and
:data:`MAX_BYTES` bytes once uncompressed (counted again while writing, so lying headers do not
help). A zip that breaks a rule gets a clear problem for that student (``Submission.problem``),
nothing of it is extracted, and the other students go on.

A student's notebook belongs to the teacher's lesson with the same file name
(``03_hermite.ipynb``) or, failing that, the same two-digit prefix (``03_mine.ipynb``,
``03_hermite (1).ipynb``). Two candidates for one lesson with neither named exactly is a
problem noted for that lesson, which is then not graded.
"""
from __future__ import annotations

import os
import re
import shutil
import stat
import zipfile
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath

__all__ = ["Submission", "discover", "extract_zip", "match_notebooks", "teacher_lessons",
           "UnsafeZip", "MAX_MEMBERS", "MAX_BYTES"]

#: most members a submission zip may hold
MAX_MEMBERS = 500
#: most bytes a submission zip may hold once extracted (200 MB)
MAX_BYTES = 200_000_000

_PREFIX = re.compile(r"^(\d{2})_")
_IGNORED = {".ipynb_checkpoints", "__MACOSX"}


class UnsafeZip(ValueError):
    """A submission zip that cannot be extracted safely (names the member and the rule)."""


@dataclass
class Submission:
    """One student's submission.

    Attributes
    ----------
    student : str
        The folder's name or the zip's stem.
    source : Path
        The folder or zip in SUBMISSIONS.
    notebooks : dict[str, Path]
        Teacher's lesson stem (``"03_hermite"``) -> the student's notebook for it.
    problem : str or None
        Why nothing of this submission can be graded (a hostile or broken zip), else ``None``.
    notes : dict[str, str]
        Lesson stem -> why that lesson of this student is not graded (two candidate notebooks).
    """

    student: str
    source: Path
    notebooks: dict[str, Path] = field(default_factory=dict)
    problem: str | None = None
    notes: dict[str, str] = field(default_factory=dict)


def teacher_lessons(lessons_dir) -> dict[str, Path]:
    """The teacher's graded lessons: ``NN_*.ipynb`` in ``lessons_dir`` with ``check.expect`` cells.

    Parameters
    ----------
    lessons_dir : path-like

    Returns
    -------
    dict[str, Path]
        Lesson stem -> notebook, sorted by stem.

    Raises
    ------
    ValueError
        ``lessons_dir`` is not a folder or holds no graded lesson.
    """
    folder = Path(os.fspath(lessons_dir))
    if not folder.is_dir():
        raise ValueError(f"lessons: {folder} is not a folder of lesson notebooks")
    out = {}
    for nb in sorted(folder.glob("[0-9][0-9]_*.ipynb")):
        if "check.expect(" in nb.read_text(encoding="utf-8"):
            out[nb.stem] = nb
    if not out:
        raise ValueError(f"lessons: {folder} holds no lesson with exercises "
                         "(NN_name.ipynb with check.expect cells)")
    return out


def _member_problem(info: zipfile.ZipInfo) -> str | None:
    name = info.filename
    mode = info.external_attr >> 16
    if "\x00" in name:
        return "a NUL character in the name"
    if name.startswith(("/", "\\")) or re.match(r"^[A-Za-z]:", name):
        return "an absolute path"
    parts = PurePosixPath(name.replace("\\", "/")).parts
    if ".." in parts:
        return "a '..' component (it would land outside the folder)"
    if stat.S_ISLNK(mode):
        return "a symbolic link"
    kind = stat.S_IFMT(mode)  # 0 when the archiver stored permission bits only
    if kind and kind not in (stat.S_IFREG, stat.S_IFDIR):
        return "not a regular file (a device or a pipe)"
    if info.flag_bits & 0x1:
        return "encrypted"
    return None


def extract_zip(archive, dest, *, max_members: int = MAX_MEMBERS,
                max_bytes: int = MAX_BYTES) -> Path:
    """Extract a submission zip into the new folder ``dest``, refusing anything unsafe.

    Parameters
    ----------
    archive : path-like
        The zip.
    dest : path-like
        A folder that does not exist yet (created).
    max_members, max_bytes : int
        Caps on the number of members and on the extracted size, bytes.

    Returns
    -------
    Path
        ``dest``.

    Raises
    ------
    UnsafeZip
        Naming the member and the rule it breaks (absolute path, ``..``, link, device,
        encrypted, too many members, too large); ``dest`` is removed again.
    """
    archive = Path(os.fspath(archive))
    dest = Path(os.fspath(dest))
    try:
        zf = zipfile.ZipFile(archive)
    except (zipfile.BadZipFile, OSError) as exc:
        raise UnsafeZip(f"{archive.name}: not a readable zip ({exc})") from None
    with zf:
        infos = zf.infolist()
        if len(infos) > max_members:
            raise UnsafeZip(f"{archive.name}: {len(infos)} members, more than the {max_members} "
                            "allowed")
        declared = 0
        for info in infos:
            why = _member_problem(info)
            if why:
                raise UnsafeZip(f"{archive.name}: member {info.filename!r} is {why}: "
                                "nothing extracted")
            declared += info.file_size
        if declared > max_bytes:
            raise UnsafeZip(f"{archive.name}: {declared} bytes once extracted, more than the "
                            f"{max_bytes} allowed")
        dest.mkdir(parents=True)
        written = 0
        try:
            for info in infos:
                target = dest.joinpath(*PurePosixPath(info.filename.replace("\\", "/")).parts)
                if not target.resolve().is_relative_to(dest.resolve()):
                    raise UnsafeZip(f"{archive.name}: member {info.filename!r} leads out of the "
                                    "folder")
                if info.is_dir():
                    target.mkdir(parents=True, exist_ok=True)
                    continue
                target.parent.mkdir(parents=True, exist_ok=True)
                with zf.open(info) as src, open(target, "xb") as out:
                    while chunk := src.read(1 << 16):
                        written += len(chunk)
                        if written > max_bytes:
                            raise UnsafeZip(f"{archive.name}: more than {max_bytes} bytes once "
                                            "extracted (the sizes in its headers are wrong)")
                        out.write(chunk)
        except UnsafeZip:
            shutil.rmtree(dest, ignore_errors=True)
            raise
        except (zipfile.BadZipFile, OSError, EOFError, RuntimeError) as exc:
            shutil.rmtree(dest, ignore_errors=True)
            raise UnsafeZip(f"{archive.name}: broken zip ({type(exc).__name__}: {exc})") from None
    return dest


def _candidates(folder: Path) -> list[Path]:
    out = []
    for root, dirs, files in os.walk(folder):  # os.walk does not follow links into folders
        dirs[:] = sorted(d for d in dirs if d not in _IGNORED and not d.startswith("."))
        for f in sorted(files):
            p = Path(root) / f
            if f.endswith(".ipynb") and not f.startswith(".") and not p.is_symlink():
                out.append(p)
    return out


def match_notebooks(folder, lessons: dict[str, Path]) -> tuple[dict[str, Path], dict[str, str]]:
    """Match the notebooks found in ``folder`` to the teacher's lessons.

    Parameters
    ----------
    folder : path-like
        One student's folder (searched at any depth; links are not followed).
    lessons : dict[str, Path]
        The teacher's lessons (:func:`teacher_lessons`).

    Returns
    -------
    (dict[str, Path], dict[str, str])
        Lesson stem -> the student's notebook, and lesson stem -> why it is not graded
        (several candidates, none named exactly like the lesson).
    """
    by_prefix: dict[str, list[Path]] = {}
    for nb in _candidates(Path(os.fspath(folder))):
        m = _PREFIX.match(nb.name)
        if m:
            by_prefix.setdefault(m.group(1), []).append(nb)
    found, notes = {}, {}
    for stem in lessons:
        cands = by_prefix.get(stem[:2], [])
        exact = [c for c in cands if c.name == f"{stem}.ipynb"]
        if len(exact) >= 1:
            found[stem] = exact[0]
        elif len(cands) == 1:
            found[stem] = cands[0]
        elif len(cands) > 1:
            names = ", ".join(str(c.relative_to(folder)) for c in cands)
            notes[stem] = (f"several notebooks for {stem} ({names}): name the one to grade "
                           f"{stem}.ipynb")
    return found, notes


def _safe_name(name: str) -> bool:
    return bool(name) and not name.startswith(".") and "/" not in name and "\\" not in name


def discover(submissions_dir, lessons: dict[str, Path], workdir, *,
             max_members: int = MAX_MEMBERS, max_bytes: int = MAX_BYTES) -> list[Submission]:
    """Every student's submission in ``submissions_dir``, zips extracted into ``workdir``.

    Parameters
    ----------
    submissions_dir : path-like
        One folder or one ``.zip`` per student; other files are ignored.
    lessons : dict[str, Path]
        The teacher's lessons (:func:`teacher_lessons`).
    workdir : path-like
        An existing scratch folder (the zips are extracted into ``workdir/<n>/``).
    max_members, max_bytes : int
        The zip caps (see :func:`extract_zip`).

    Returns
    -------
    list[Submission]
        Sorted by student. A student with a folder and a zip of the same name gets a problem.

    Raises
    ------
    ValueError
        ``submissions_dir`` is not a folder.
    """
    root = Path(os.fspath(submissions_dir))
    if not root.is_dir():
        raise ValueError(f"SUBMISSIONS: {root} is not a folder (one folder or zip per student)")
    work = Path(os.fspath(workdir))
    entries: dict[str, list[Path]] = {}
    for p in sorted(root.iterdir()):
        if p.is_symlink():
            continue  # a link could lead anywhere: submissions are real folders and files
        if p.is_dir() and _safe_name(p.name) and p.name not in _IGNORED:
            entries.setdefault(p.name, []).append(p)
        elif p.is_file() and p.suffix.lower() == ".zip" and _safe_name(p.stem):
            entries.setdefault(p.stem, []).append(p)
    subs = []
    for i, (student, paths) in enumerate(sorted(entries.items())):
        sub = Submission(student, paths[0])
        if len(paths) > 1:
            sub.problem = ("two submissions of this name (" + ", ".join(p.name for p in paths)
                           + "): keep one")
            subs.append(sub)
            continue
        folder = paths[0]
        if folder.is_file():
            try:
                folder = extract_zip(folder, work / f"{i:04d}", max_members=max_members,
                                     max_bytes=max_bytes)
            except UnsafeZip as exc:
                sub.problem = str(exc)
                subs.append(sub)
                continue
        sub.notebooks, sub.notes = match_notebooks(folder, lessons)
        if not sub.notebooks and not sub.notes:
            sub.problem = "no lesson notebook found (named like 03_hermite.ipynb)"
        subs.append(sub)
    return subs
