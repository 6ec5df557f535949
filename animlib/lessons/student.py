"""Write student copies of the lessons: every solution replaced by a stub.

Usage::

    python -m animlib.lessons.student SRC_DIR DEST_DIR

or, from Python, :func:`write_student_copies`. Every ``SRC_DIR/*.ipynb`` is
copied to ``DEST_DIR`` with, in each code cell, the lines from
``# BEGIN SOLUTION`` to ``# END SOLUTION`` (markers included) replaced by::

    # YOUR CODE HERE
    raise NotImplementedError("write your solution here")

at the indentation of the ``# BEGIN SOLUTION`` line. The function signature
and docstring, which sit outside the markers, stay. Outputs and execution
counts are cleared; everything else (markdown, metadata, other cells) is kept.
The checkers (:mod:`animlib.check`) report such a stub as "not attempted".

A solution block must sit inside a function body (its markers indented),
markers must pair up and be written exactly (``#`` then ``BEGIN SOLUTION`` or
``END SOLUTION``, alone on the line); otherwise a :class:`ValueError` names the
notebook, the cell and the line, and nothing is written. Markdown cells are
left alone, so prose may mention the markers.
"""
from __future__ import annotations

import argparse
import copy
import re
import sys
from pathlib import Path

import nbformat

from animlib._atomic import check_destination, check_target, write_bytes, write_text

__all__ = ["strip_source", "strip_notebook", "write_student_copies", "main", "STUB"]

# Any white space (tabs, non-breaking spaces, …) between the words counts: a marker typed or
# pasted with another space is still a marker, never a solution left in a student copy.
BEGIN = re.compile(r"^(?P<indent>[ \t]*)#+\s*BEGIN\s+SOLUTION\s*$")
END = re.compile(r"^(?P<indent>[ \t]*)#+\s*END\s+SOLUTION\s*$")
# anything that looks like a marker but is not exactly one: refused, so no solution leaks
NEAR = re.compile(r"^\s*#.*\b(BEGIN|END)[\s_-]*SOLUTION", re.IGNORECASE)
# a cell that runs a checker: the lesson has an exercise, so it must have a solution block
CHECK_CALL = re.compile(r"^\s*check\.expect\(\s*check\.\w+\(", re.MULTILINE)
#: The lines that replace a solution (before indentation).
STUB = ("# YOUR CODE HERE", 'raise NotImplementedError("write your solution here")')


def strip_source(source: str, where: str = "cell") -> tuple[str, int]:
    """Replace each solution block in one cell's source by the stub.

    Parameters
    ----------
    source : str
        The code cell's source.
    where : str
        Describes the cell in error messages, e.g. ``"01_x.ipynb, cell 7"``.

    Returns
    -------
    (str, int)
        The new source and the number of solution blocks replaced.

    Raises
    ------
    ValueError
        On a comment line that looks like a marker but is not exactly one
        (e.g. ``# BEGIN SOLUTION here``, ``# end solution``), so that no
        solution leaks into a student copy; on a ``# BEGIN SOLUTION`` without
        its ``# END SOLUTION`` (or nested in another block), an
        ``# END SOLUTION`` without a ``# BEGIN``, a block
        whose markers are not indented (not inside a function), or an ``END``
        at a different indentation from its ``BEGIN``; the message names
        ``where`` and the line (1-based).
    """
    lines = source.split("\n")
    out: list[str] = []
    open_at: int | None = None
    indent = ""
    count = 0
    for i, line in enumerate(lines, start=1):
        b, e = BEGIN.match(line), END.match(line)
        if not (b or e) and NEAR.match(line):
            raise ValueError(f"{where}, line {i}: malformed solution marker {line.strip()!r}; "
                             "write exactly '# BEGIN SOLUTION' or '# END SOLUTION' on a line "
                             "of its own")
        if b:
            if open_at is not None:
                raise ValueError(f"{where}, line {i}: '# BEGIN SOLUTION' inside the solution "
                                 f"block opened at line {open_at} (missing '# END SOLUTION'?)")
            indent = b.group("indent")
            if not indent:
                raise ValueError(f"{where}, line {i}: '# BEGIN SOLUTION' is not indented; a "
                                 "solution must sit inside a function body so that the stub "
                                 "only raises when the function is called")
            open_at = i
        elif e:
            if open_at is None:
                raise ValueError(f"{where}, line {i}: '# END SOLUTION' without a matching "
                                 "'# BEGIN SOLUTION'")
            if e.group("indent") != indent:
                raise ValueError(f"{where}, line {i}: '# END SOLUTION' is indented differently "
                                 f"from its '# BEGIN SOLUTION' at line {open_at}")
            out.extend(indent + s for s in STUB)
            open_at = None
            count += 1
        elif open_at is None:
            out.append(line)
    if open_at is not None:
        raise ValueError(f"{where}, line {open_at}: '# BEGIN SOLUTION' without a matching "
                         "'# END SOLUTION'")
    return "\n".join(out), count


def _check_compiles(source: str, where: str) -> None:
    try:
        from IPython.core.inputtransformer2 import TransformerManager

        python = TransformerManager().transform_cell(source)  # %magics -> Python
    except Exception:  # IPython missing: compile as is
        python = source
    try:
        compile(python, where, "exec")
    except SyntaxError as exc:
        raise ValueError(f"{where}: the student copy of this cell is not valid Python "
                         f"(line {exc.lineno}: {exc.msg})") from None


def strip_notebook(nb, name: str = "notebook") -> tuple[object, int]:
    """Return a student copy of a notebook (``nbformat`` node) and the number of stubs.

    The input is not modified. Code cells lose their solutions, outputs and
    execution counts; the notebook-level widget state is dropped.
    """
    nb = nbformat.from_dict(copy.deepcopy(dict(nb)))
    total = 0
    for k, cell in enumerate(nb.cells):
        if cell.cell_type != "code":
            continue
        where = f"{name}, cell {k}"
        src, n = strip_source(cell.source, where)
        if n:
            _check_compiles(src, where)
        cell.source = src
        cell.outputs = []
        cell.execution_count = None
        total += n
    nb.metadata.pop("widgets", None)
    if total == 0 and any(c.cell_type == "code" and CHECK_CALL.search(c.source) for c in nb.cells):
        raise ValueError(f"{name}: the lesson runs checkers (check.expect(check.…)) but no "
                         "solution block was found to replace: mark each solution with "
                         "'# BEGIN SOLUTION' / '# END SOLUTION' so it does not reach the students")
    return nb, total


def write_student_copies(src_dir, dest_dir) -> list[tuple[Path, int]]:
    """Write a student copy of every ``src_dir/*.ipynb`` into ``dest_dir``.

    Parameters
    ----------
    src_dir, dest_dir : str or Path
        The lessons' folder and the output folder (created if missing; it must
        not be ``src_dir`` itself, whose teacher copies would be overwritten).

    Returns
    -------
    list of (Path, int)
        Each copy written and how many solutions it had replaced.

    The other plain files at the top of ``src_dir`` (images, helper modules,
    data) are copied unchanged so that the copies run from their new folder;
    sub-folders and hidden files are not.

    Raises
    ------
    ValueError
        If ``src_dir`` is not a folder; ``dest_dir`` is the same folder, inside
        it, or a student workspace (:mod:`animlib.lessons.workspace`); a file
        about to be written is a link (out of ``dest_dir`` or onto a lesson) or a
        hard link of a file in ``src_dir``; a notebook has unmatched markers
        (named with cell and line) or runs checkers without any solution block.
        Nothing is written unless every notebook converts and every target is
        safe. Each file is replaced atomically (temporary file, then rename).
    """
    src, dest = Path(src_dir), Path(dest_dir)
    if not src.is_dir():
        raise ValueError(f"src_dir: {src} is not a folder")
    check_destination(src, dest, what="dest_dir")   # not the lessons folder, not inside it
    if (dest / ".animlib-workspace.json").exists():
        raise ValueError(f"dest_dir: {dest} is a student workspace: its notebooks are the "
                         "student's work; refresh it with animlib.lessons.workspace instead")
    copies = []
    for path in sorted(src.glob("*.ipynb")):
        try:
            nb = nbformat.read(path, as_version=4)
        except Exception as exc:
            raise ValueError(f"{path.name}: cannot read the notebook ({exc})") from None
        student, n = strip_notebook(nb, path.name)
        copies.append((path.name, student, n))
    others = [p for p in sorted(src.iterdir())
              if p.is_file() and p.suffix != ".ipynb" and not p.name.startswith(".")]
    dest.mkdir(parents=True, exist_ok=True)
    # every target checked before anything is written: no link out of dest, no teacher file
    targets = [dest / p.name for p in others] + [dest / fname for fname, _, _ in copies]
    for t in targets:
        check_target(t, dest, src)
    for p in others:
        write_bytes(dest / p.name, p.read_bytes())
    written = []
    for fname, student, n in copies:
        out = dest / fname
        write_text(out, nbformat.writes(student, version=4))
        written.append((out, n))
    return written


def main(argv=None) -> int:
    """Command line: ``python -m animlib.lessons.student SRC_DIR DEST_DIR``."""
    ap = argparse.ArgumentParser(
        prog="python -m animlib.lessons.student",
        description="Write student copies of the lessons: the lines between '# BEGIN SOLUTION' "
                    "and '# END SOLUTION' become a stub raising NotImplementedError; outputs "
                    "are cleared.")
    ap.add_argument("src_dir", help="folder with the lessons (*.ipynb)")
    ap.add_argument("dest_dir", help="folder to write the student copies to")
    args = ap.parse_args(argv)
    try:
        written = write_student_copies(args.src_dir, args.dest_dir)
    except ValueError as exc:
        print(f"animlib.lessons.student: error: {exc}", file=sys.stderr)
        return 2
    stubs = sum(n for _, n in written)
    print(f"wrote {len(written)} student cop{'y' if len(written) == 1 else 'ies'} to "
          f"{args.dest_dir} ({stubs} solution{'' if stubs == 1 else 's'} replaced by stubs)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
