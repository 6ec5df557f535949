"""What a lesson asks for, read from the teacher's notebook, and the student's answers' source.

:func:`lesson_exercises` parses the teacher's lesson (trusted) -- it is never executed: each
code cell's ``check.expect(check.<name>(<fn>, ...))`` line is one graded exercise, named by
the nearest ``### Exercise N (...) — ...`` heading above it; ``<fn>`` are the names of the
functions the student writes. :func:`normalised_source` gives the source of those functions
in a student's notebook in one canonical form (``ast.unparse``: layout and comments gone,
docstrings stripped, names kept), for the report of identical solutions.
"""
from __future__ import annotations

import ast
import re
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["Exercise", "lesson_exercises", "cell_python", "top_level_names", "normalised_source"]

HEADING = re.compile(r"^\s*#{2,6}\s*(Exercise\s+\d+[a-z]?)\b", re.MULTILINE)


@dataclass(frozen=True)
class Exercise:
    """One graded exercise of a lesson.

    Attributes
    ----------
    exercise : str
        ``"Exercise 2"`` (from the heading above the check cell).
    checker : str
        The checker's name, ``check.<checker>``.
    functions : tuple of str
        The names of the student's functions the check receives, in order.
    args, kwargs
        Literal arguments the lesson passes after the functions (rare).
    cell : int
        Index of the check cell in the teacher's notebook.
    """

    exercise: str
    checker: str
    functions: tuple[str, ...]
    args: tuple = ()
    kwargs: dict = field(default_factory=dict)
    cell: int = -1


def cell_python(source: str) -> str:
    """A code cell's source as Python (IPython ``%magics`` and ``!shell`` lines translated).

    Parameters
    ----------
    source : str
        The cell's source.

    Returns
    -------
    str
        Python source; ``source`` unchanged when IPython cannot translate it.
    """
    try:
        from IPython.core.inputtransformer2 import TransformerManager

        return TransformerManager().transform_cell(source)
    except Exception:  # noqa: BLE001 - IPython missing or confused: the source as it is
        return source


def _parse(source: str) -> ast.Module | None:
    try:
        return ast.parse(cell_python(source))
    except (SyntaxError, ValueError):
        return None


def _check_calls(tree: ast.Module):
    """``check.expect(check.NAME(args...))`` calls in a cell, anywhere at top level."""
    for node in ast.walk(tree):
        if not (isinstance(node, ast.Call) and _is_attr(node.func, "check", "expect")
                and len(node.args) == 1 and isinstance(node.args[0], ast.Call)):
            continue
        inner = node.args[0]
        f = inner.func
        if isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name) \
                and f.value.id == "check":
            yield f.attr, inner


def _is_attr(node, base: str, attr: str) -> bool:
    return (isinstance(node, ast.Attribute) and node.attr == attr
            and isinstance(node.value, ast.Name) and node.value.id == base)


def lesson_exercises(lesson: str | Path) -> list[Exercise]:
    """The graded exercises of the teacher's lesson, in notebook order.

    Parameters
    ----------
    lesson : path
        The teacher's notebook (``.ipynb``); read, never executed.

    Returns
    -------
    list of Exercise
        One per ``check.expect(check.<name>(...))`` call; an exercise with two check cells
        gets ``"Exercise 2"`` and ``"Exercise 2 (check.<name>)"``.

    Raises
    ------
    ValueError
        If the notebook cannot be read, has no check call, or a check call passes
        something other than function names followed by literals (naming the cell).
    """
    import nbformat

    lesson = Path(lesson)
    try:
        nb = nbformat.read(lesson, as_version=4)
    except Exception as exc:  # noqa: BLE001 - any reader error, in words
        raise ValueError(f"lesson: cannot read {lesson} ({type(exc).__name__}: {exc})") from None
    found: list[Exercise] = []
    heading = None
    for k, cell in enumerate(nb.cells):
        if cell.cell_type == "markdown":
            found_here = HEADING.findall(cell.source)
            if found_here:
                heading = re.sub(r"\s+", " ", found_here[-1])
            continue
        if cell.cell_type != "code":
            continue
        tree = _parse(cell.source)
        if tree is None:
            continue
        for name, call in _check_calls(tree):
            fns, args = [], []
            for a in call.args:
                if isinstance(a, ast.Name) and not args:
                    fns.append(a.id)
                else:
                    try:
                        args.append(ast.literal_eval(a))
                    except ValueError:
                        raise ValueError(
                            f"lesson: {lesson.name}, cell {k}: check.{name}(...) passes "
                            f"{ast.unparse(a)!r}; the grader understands function names "
                            "followed by literal values only") from None
            try:
                kwargs = {kw.arg: ast.literal_eval(kw.value) for kw in call.keywords}
            except ValueError:
                raise ValueError(f"lesson: {lesson.name}, cell {k}: check.{name}(...) has a "
                                 "keyword argument that is not a literal value") from None
            if not fns:
                raise ValueError(f"lesson: {lesson.name}, cell {k}: check.{name}(...) is "
                                 "given no function name")
            label = heading or f"check.{name}"
            if any(e.exercise == label for e in found):
                label = f"{label} (check.{name})"
            found.append(Exercise(label, name, tuple(fns), tuple(args), kwargs, k))
    if not found:
        raise ValueError(f"lesson: {lesson.name} has no check.expect(check.<name>(...)) cell, "
                         "so nothing to grade")
    return found


def top_level_names(source: str) -> set[str] | None:
    """Names a cell binds at its top level (def, class, assignment, import, for, with).

    Parameters
    ----------
    source : str
        A code cell's source (IPython syntax allowed).

    Returns
    -------
    set of str or None
        The bound names; ``None`` when the cell is not parseable Python or calls
        ``globals()``/``exec``/``eval``/``setattr``/``vars`` (it may bind anything).
    """
    tree = _parse(source)
    if tree is None:
        return None
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) \
                and node.func.id in ("exec", "globals", "eval", "setattr", "vars"):
            return None
    for stmt in tree.body:
        for node in ast.walk(stmt):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                names.add(node.name)
            elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
                names.add(node.id)
            elif isinstance(node, (ast.Import, ast.ImportFrom)):
                names.update((a.asname or a.name).split(".")[0] for a in node.names)
    return names


def _strip_docstrings(node: ast.AST) -> ast.AST:
    for n in ast.walk(node):
        if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)) and n.body:
            first = n.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) \
                    and isinstance(first.value.value, str):
                n.body = n.body[1:] or [ast.Pass()]
    return node


def normalised_source(cells: list[str], names: tuple[str, ...]) -> str:
    """The student's definitions of ``names`` and of the notebook's own helper functions they
    use, canonical: ``ast.unparse`` of each last top-level definition, docstrings stripped.

    Parameters
    ----------
    cells : list of str
        The code cells of the student's notebook, in order.
    names : tuple of str
        The exercise's function names.

    Returns
    -------
    str
        The definitions, the exercise's functions first and helpers after (each once);
        ``""`` when none is found.
    """
    defs: dict[str, ast.stmt] = {}
    for src in cells:
        tree = _parse(src)
        if tree is None:
            continue
        for stmt in tree.body:
            if isinstance(stmt, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                defs[stmt.name] = stmt
            elif isinstance(stmt, ast.Assign) and any(
                    isinstance(t, ast.Name) for t in stmt.targets):
                for t in stmt.targets:
                    if isinstance(t, ast.Name):
                        defs[t.id] = stmt
    out: list[str] = []
    seen: set[str] = set()
    todo = list(names)
    while todo:
        name = todo.pop(0)
        if name in seen or name not in defs:
            continue
        seen.add(name)
        stmt = defs[name]
        out.append(ast.unparse(_strip_docstrings(ast.parse(ast.unparse(stmt)).body[0])))
        if isinstance(stmt, (ast.FunctionDef, ast.AsyncFunctionDef)):
            used = {n.id for n in ast.walk(stmt) if isinstance(n, ast.Name)}
            todo += sorted(u for u in used - seen if isinstance(
                defs.get(u), (ast.FunctionDef, ast.AsyncFunctionDef)))
    return "\n\n".join(out)
