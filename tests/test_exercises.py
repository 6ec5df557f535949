"""The course-wide exercise rules (issue 13 §1), checked on the notebooks' JSON (fast, no kernel).

An exercise is a code cell with ``# BEGIN SOLUTION`` … ``# END SOLUTION``. For every lesson
01–14:

- **graded**: at least three exercises, each introduced by a markdown cell graded
  "warm-up", "core" or "stretch", and all three grades present;
- **checker cell**: the next code cell after a solution cell is its own checker cell
  (``check.expect(check.<name>(...))`` and nothing else but comments), and no solution cell
  calls the checker itself;
- **think about it**: a markdown cell with a "Think about it" ``<details>`` block after each
  exercise's checker cell, before the next exercise;
- **copy test**: no other code cell of the lesson (as the student sees it: other solutions
  replaced by stubs) has a function whose body is ≥ 0.8 similar (``difflib``) to a solution's
  body, after normalising names, whitespace, comments and docstrings;
- **checkers exist**: every ``check.<name>`` the lesson uses is a checker
  (``check.available()``) or part of the checker's API.

Each rule has a self-test on a small synthetic notebook that shows it can fail.
"""
from __future__ import annotations

import ast
import difflib
import io
import json
import keyword
import re
import textwrap
import tokenize
from pathlib import Path

import pytest

from animlib import check

ROOT = Path(__file__).resolve().parents[1]
LESSONS = sorted(p for p in (ROOT / "notebooks").glob("[0-9][0-9]_*.ipynb")
                 if 1 <= int(p.name[:2]) <= 14)
SIMILAR = 0.8                 # difflib ratio at which a function counts as a copy
MIN_TOKENS = 8                # solutions shorter than this (normalised) are not compared

_SP = r"[ \t\u00a0]"
BEGIN = re.compile(rf"^({_SP}*)#{_SP}*BEGIN{_SP}+SOLUTION\b.*$", re.M)
END = re.compile(rf"^{_SP}*#{_SP}*END{_SP}+SOLUTION\b.*$", re.M)
GRADE = re.compile(r"\b(warm[- ]?up|core|stretch)\b", re.I)
CHECK_LINE = re.compile(r"^check\.expect\(\s*check\.(\w+)\(.*\)\s*\)\s*;?$", re.S)
CHECK_CALL = re.compile(r"\bcheck\.\w+\s*\(")
CHECK_NAME = re.compile(r"(?<![\w.])check\.(\w+)")


# -- reading a notebook -----------------------------------------------------------------------

def _src(cell) -> str:
    s = cell.get("source", "")
    return "".join(s) if isinstance(s, list) else s


def _is_solution(cell) -> bool:
    return cell["cell_type"] == "code" and bool(BEGIN.search(_src(cell)))


def _grade(text: str) -> str | None:
    """The grade of an exercise's markdown: in a heading, or written as "(core)"/"grade: core"."""
    for line in text.splitlines():
        s = line.strip()
        m = GRADE.search(s)
        if m and (s.startswith("#") or re.search(r"\(\s*" + m.group(1) + r"\s*\)", s, re.I)
                  or re.search(r"grade\W+" + m.group(1), s, re.I)):
            return m.group(1).lower().replace(" ", "-").replace("warmup", "warm-up")
    return None


def solution_blocks(src: str) -> list[str]:
    """The dedented code between each ``BEGIN SOLUTION`` and its ``END SOLUTION``."""
    blocks, pos = [], 0
    while (b := BEGIN.search(src, pos)) is not None:
        e = END.search(src, b.end())
        if e is None:
            blocks.append(textwrap.dedent(src[b.end():]).strip("\n"))
            break
        blocks.append(textwrap.dedent(src[b.end():e.start()]).strip("\n"))
        pos = e.end()
    return blocks


def student_view(src: str) -> str:
    """The cell as a student copy shows it: every solution block replaced by a stub."""
    out, pos = [], 0
    while (b := BEGIN.search(src, pos)) is not None:
        e = END.search(src, b.end())
        out.append(src[pos:b.start()])
        out.append(f"{b.group(1)}raise NotImplementedError\n")
        if e is None:
            return "".join(out)
        pos = e.end() + 1
    out.append(src[pos:])
    return "".join(out)


def _strip_magics(src: str) -> str:
    return "\n".join("" if line.lstrip().startswith(("%", "!")) else line
                     for line in src.splitlines())


def normalise(code: str) -> list[str]:
    """Tokens of ``code`` with comments, docstrings and layout dropped and every identifier
    (except keywords and attribute names after a dot) replaced by ``ID``, strings by ``STR``,
    numbers by ``NUM``."""
    code = textwrap.dedent(code)
    try:
        tree = ast.parse(code)
        body = tree.body
        if body and isinstance(body[0], ast.Expr) and isinstance(
                getattr(body[0], "value", None), ast.Constant) and isinstance(
                body[0].value.value, str):                       # a leading docstring
            code = "\n".join(code.splitlines()[body[0].end_lineno:])
    except SyntaxError:
        pass
    skip = {tokenize.COMMENT, tokenize.NL, tokenize.NEWLINE, tokenize.INDENT,
            tokenize.DEDENT, tokenize.ENCODING, tokenize.ENDMARKER}
    out: list[str] = []
    try:
        toks = list(tokenize.generate_tokens(io.StringIO(code).readline))
    except (tokenize.TokenError, IndentationError, SyntaxError):
        toks = [tokenize.TokenInfo(tokenize.NAME if re.match(r"[A-Za-z_]\w*$", t) else
                                   tokenize.OP, t, (0, 0), (0, 0), "")
                for t in re.findall(r"[A-Za-z_]\w*|\d+\.?\d*|\S", code)]
    for tok in toks:
        if tok.type in skip:
            continue
        if tok.type == tokenize.NAME and not keyword.iskeyword(tok.string) and \
                not (out and out[-1] == "."):
            out.append("ID")
        elif tok.type == tokenize.STRING:
            out.append("STR")
        elif tok.type == tokenize.NUMBER:
            out.append("NUM")
        else:
            out.append(tok.string)
    return out


def functions(src: str) -> list[tuple[str, str]]:
    """``(name, body source)`` of every function defined in ``src`` (nested ones too)."""
    try:
        tree = ast.parse(_strip_magics(src))
    except SyntaxError:
        return []
    lines = _strip_magics(src).splitlines()
    out = []
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(
                    getattr(body[0], "value", None), ast.Constant) and isinstance(
                    body[0].value.value, str):
                body = body[1:]
            if not body:
                continue
            text = "\n".join(lines[body[0].lineno - 1:body[-1].end_lineno])
            out.append((node.name, textwrap.dedent(text)))
    return out


def similarity(a: list[str], b: list[str]) -> float:
    return difflib.SequenceMatcher(None, a, b, autojunk=False).ratio()


# -- the rules ---------------------------------------------------------------------------------

def _exercises(cells):
    """Index of each solution cell with the index of its intro markdown (or None): the
    nearest graded markdown cell since the previous solution (a task may go on in more
    cells, e.g. a given buggy function and then "Fix it: ..."), else the nearest markdown."""
    sols = [i for i, c in enumerate(cells) if _is_solution(c)]
    out = []
    for n, i in enumerate(sols):
        lo = sols[n - 1] + 1 if n else 0
        mds = [j for j in range(i - 1, lo - 1, -1) if cells[j]["cell_type"] == "markdown"]
        intro = next((j for j in mds if _grade(_src(cells[j]))), mds[0] if mds else None)
        out.append((i, intro))
    return out


def _before_grade(text: str) -> str:
    """The part of a markdown cell before its graded heading (a cell may end one exercise
    with its "Think about it" and start the next)."""
    lines = text.splitlines()
    for n, line in enumerate(lines):
        if line.strip().startswith("#") and GRADE.search(line):
            return "\n".join(lines[:n])
    return text


def _checker_cell(cells, i):
    return next((j for j in range(i + 1, len(cells)) if cells[j]["cell_type"] == "code"), None)


def _code_only(src: str) -> str:
    """The code of a cell without comments (trailing ones too) and blank lines."""
    try:
        cuts = {tok.start[0]: tok.start[1]
                for tok in tokenize.generate_tokens(io.StringIO(src).readline)
                if tok.type == tokenize.COMMENT}
    except (tokenize.TokenError, IndentationError, SyntaxError):
        cuts = {}
    lines = [line[:cuts[n]] if n in cuts else line
             for n, line in enumerate(src.splitlines(), start=1)]
    return "\n".join(line.rstrip() for line in lines if line.strip()).strip()


def _label(cells, i) -> str:
    names = [n for n, _ in functions(_src(cells[i]))]
    return f"cell {i}" + (f" ({names[0]})" if names else "")


def rule_graded(cells) -> list[str]:
    ex = _exercises(cells)
    problems = []
    if len(ex) < 3:
        problems.append(f"{len(ex)} exercise(s), at least 3 needed")
    grades = set()
    for i, intro in ex:
        g = _grade(_src(cells[intro])) if intro is not None else None
        if g is None:
            problems.append(f"exercise {_label(cells, i)}: no markdown cell before it graded "
                            "warm-up / core / stretch")
        else:
            grades.add(g)
    missing = {"warm-up", "core", "stretch"} - grades
    if ex and missing:
        problems.append(f"no exercise graded {', '.join(sorted(missing))}")
    return problems


def rule_checker_cell(cells) -> list[str]:
    problems = []
    for i, _ in _exercises(cells):
        src = _src(cells[i])
        if CHECK_CALL.search(src):
            problems.append(f"solution {_label(cells, i)} calls the checker itself "
                            "(put check.expect(...) in its own cell)")
        j = _checker_cell(cells, i)
        if j is None:
            problems.append(f"solution {_label(cells, i)}: no code cell after it")
            continue
        body = _code_only(_src(cells[j]))
        if _is_solution(cells[j]) or not CHECK_LINE.match(body) or "\n" in body:
            problems.append(f"solution {_label(cells, i)}: the next code cell (cell {j}) is not "
                            f"only check.expect(check.<name>(...)): {body[:60]!r}")
    return problems


def rule_think(cells) -> list[str]:
    problems = []
    ex = _exercises(cells)
    for n, (i, _) in enumerate(ex):
        start = (_checker_cell(cells, i) or i) + 1
        stop, texts = len(cells), {}
        if n + 1 < len(ex):
            nxt, intro = ex[n + 1]
            stop = intro + 1 if intro is not None and intro >= start else nxt
            if intro is not None and intro >= start:
                texts[intro] = _before_grade(_src(cells[intro]))
        ok = any(cells[k]["cell_type"] == "markdown"
                 and re.search(r"<details", texts.get(k, _src(cells[k])), re.I)
                 and re.search(r"think about it", texts.get(k, _src(cells[k])), re.I)
                 for k in range(start, stop))
        if not ok:
            problems.append(f"exercise {_label(cells, i)}: no 'Think about it' <details> "
                            "after its checker cell")
    return problems


def rule_copy(cells) -> list[str]:
    problems = []
    views = {k: student_view(_src(c)) for k, c in enumerate(cells) if c["cell_type"] == "code"}
    for i, _ in _exercises(cells):
        sol = normalise("\n".join(solution_blocks(_src(cells[i]))))
        if len(sol) < MIN_TOKENS:
            continue
        for k, view in views.items():
            if k == i:
                continue
            for name, body in functions(view):
                r = similarity(sol, normalise(body))
                if r >= SIMILAR:
                    problems.append(f"cell {k}, function {name}() copies the solution of "
                                    f"exercise {_label(cells, i)} (similarity {r:.2f})")
    return problems


def rule_checkers_exist(cells) -> list[str]:
    known = set(check.available()) | set(check.__all__)
    used = set()
    for c in cells:
        if c["cell_type"] == "code":
            used |= set(CHECK_NAME.findall(_src(c)))
    return [f"check.{n} is not a checker (check.available())" for n in sorted(used - known)]


RULES = {"graded": rule_graded, "checker_cell": rule_checker_cell, "think": rule_think,
         "copy": rule_copy, "checkers_exist": rule_checkers_exist}


def _cells(path: Path):
    return json.loads(path.read_text(encoding="utf-8"))["cells"]


# -- the lessons -------------------------------------------------------------------------------

def test_all_lessons_present():
    assert [p.name[:2] for p in LESSONS] == [f"{n:02d}" for n in range(1, 15)]


@pytest.mark.parametrize("rule", list(RULES))
@pytest.mark.parametrize("path", LESSONS, ids=[p.stem for p in LESSONS])
def test_lesson_rule(path, rule):
    problems = RULES[rule](_cells(path))
    assert not problems, f"{path.name}: " + "; ".join(problems)


# -- self-tests on synthetic notebooks ---------------------------------------------------------

def _md(text):
    return {"cell_type": "markdown", "metadata": {}, "source": text}


def _code(text):
    return {"cell_type": "code", "metadata": {}, "source": text, "outputs": [],
            "execution_count": None}


THINK = "<details><summary>Think about it: why?</summary>Because.</details>"


def _exercise(grade, name, body, checker="mul"):
    return [_md(f"### Exercise ({grade}) — {name}"),
            _code(f"def {name}(p, q):\n    \"\"\"Doc.\"\"\"\n    # BEGIN SOLUTION\n"
                  f"{textwrap.indent(body, '    ')}\n    # END SOLUTION\n"),
            _code(f"check.expect(check.{checker}({name}))"), _md(THINK)]


BODIES = ["a = p * 2 + q\nb = a - p\nreturn a * b + np.sum(p)",
          "r = []\nfor x in p:\n    r.append(x * x - q[0])\nreturn np.array(r)",
          "if p.dot(q) < 0:\n    q = -q\nreturn (p + q) / np.linalg.norm(p + q)"]


def _good():
    cells = [_md("# A lesson"), _code("import numpy as np\nfrom animlib import check")]
    for g, n, b in zip(["warm-up", "core", "stretch"], ["e1", "e2", "e3"], BODIES, strict=True):
        cells += _exercise(g, n, b)
    return cells


def test_self_good_notebook_passes():
    cells = _good()
    for name, rule in RULES.items():
        assert rule(cells) == [], name


def test_self_graded_can_fail():
    cells = _good()
    assert rule_graded(cells[:-8])                     # only one exercise
    cells[2] = _md("### Exercise — no grade")
    assert any("graded" in p for p in rule_graded(cells))
    cells = _good()
    cells[6] = _md("### Exercise (warm-up) — e2")       # two warm-ups, no core
    assert any("no exercise graded core" in p for p in rule_graded(cells))


def test_self_checker_cell_can_fail():
    cells = _good()
    cells[4] = _code("check.expect(check.mul(e1))\nprint('more')")
    assert rule_checker_cell(cells)
    cells = _good()
    cells[4]["source"] += "  # a comment is fine\n# and another"
    assert rule_checker_cell(cells) == []
    cells = _good()
    cells[3]["source"] += "check.expect(check.mul(e1))\n"
    assert any("calls the checker itself" in p for p in rule_checker_cell(cells))


def test_self_think_can_fail():
    cells = _good()
    cells[9] = _md("No question here.")
    problems = rule_think(cells)
    assert len(problems) == 1 and "e2" in problems[0]
    # the question may share a cell with the next exercise's heading, but must come first
    cells = _good()
    cells[9] = _md(THINK + "\n\n### Exercise (stretch) — e3")
    del cells[10]
    assert rule_think(cells) == [] and rule_graded(cells) == []
    cells[9] = _md("### Exercise (stretch) — e3\n\n" + THINK)
    assert rule_think(cells)


def test_self_graded_task_over_several_cells():
    cells = _good()
    # exercise 2 is "break and fix": graded heading, the given function, then "Fix it"
    cells[6:7] = [_md("### Exercise (core) — fix it"), _code("def buggy(p):\n    return p"),
                  _md("Fix it: write e2.")]
    assert rule_graded(cells) == [] and rule_think(cells) == []


def test_self_copy_can_fail_and_names_the_cells():
    cells = _good()
    # a teaching cell above exercise 3 shows the same algorithm with other names
    cells.insert(10, _code("def shortest(a, b):\n    \"\"\"Shown for teaching.\"\"\"\n"
                          "    # flip when needed\n    if a.dot(b) < 0:\n        b = -b\n"
                          "    return (a + b) / np.linalg.norm(a + b)\n"))
    problems = rule_copy(cells)
    assert len(problems) == 1
    assert "cell 10" in problems[0] and "shortest()" in problems[0] and "e3" in problems[0]
    # an unrelated helper does not count
    cells[10] = _code("def helper(a):\n    return np.cross(a, [0, 0, 1]) * 3 + a.sum()\n")
    assert rule_copy(cells) == []


def test_self_copy_ignores_other_solutions_and_comments():
    norm = normalise('x = foo(a)  # c\n"""doc"""\nreturn x.bar + 1')
    assert norm == ["ID", "=", "ID", "(", "ID", ")", "STR", "return", "ID", ".", "bar", "+", "NUM"]
    cells = _good()
    # a copy of e1's solution inside e2's solution block is hidden from the student: fine
    cells[7] = _code("def e2(p, q):\n    # BEGIN SOLUTION\n    def inner(p, q):\n"
                     + textwrap.indent(BODIES[0], "        ") + "\n    return inner(p, q)\n"
                     "    # END SOLUTION\n")
    assert rule_copy(cells) == []
    view = student_view(_src(cells[7]))
    assert "raise NotImplementedError" in view and "BEGIN" not in view
    # the same function outside the markers is visible, and counts
    cells[7] = _code(_src(cells[7]).replace("    # BEGIN SOLUTION\n", "").replace(
        "    # END SOLUTION\n", "") + "# BEGIN SOLUTION\nx = 1\n# END SOLUTION\n")
    assert any("inner()" in p for p in rule_copy(cells))


def test_self_checkers_exist_can_fail():
    cells = _good()
    cells[4] = _code("check.expect(check.no_such_checker(e1))")
    assert rule_checkers_exist(cells) == ["check.no_such_checker is not a checker "
                                          "(check.available())"]


def test_self_marker_variants():
    src = "def f():\n    #\u00a0BEGIN SOLUTION\n    return 1\n    #\tEND SOLUTION\n"
    assert solution_blocks(src) == ["return 1"]
    assert _is_solution(_code(src))


def test_self_copy_catches_lesson_01_before_issue_13():
    """The issue's own example: lesson 01's ``my_mul`` was ``product_from_lecture``, shown a
    few cells above it, written slightly differently."""
    shown = _code(
        "def product_from_lecture(p, q):\n"
        "    r1, v1 = p[..., :1], p[..., 1:]\n"
        "    r2, v2 = q[..., :1], q[..., 1:]\n"
        "    return np.concatenate([r1 * r2 - np.sum(v1 * v2, axis=-1, keepdims=True),\n"
        "                           r1 * v2 + r2 * v1 + np.cross(v1, v2)], axis=-1)\n")
    exercise = _code(
        "def my_mul(p, q):\n    p, q = np.asarray(p, float), np.asarray(q, float)\n"
        "    # BEGIN SOLUTION\n"
        "    r1, v1 = p[..., 0], p[..., 1:]\n    r2, v2 = q[..., 0], q[..., 1:]\n"
        "    w = r1 * r2 - np.sum(v1 * v2, axis=-1)\n"
        "    v = r1[..., None] * v2 + r2[..., None] * v1 + np.cross(v1, v2)\n"
        "    return np.concatenate([w[..., None], v], axis=-1)\n    # END SOLUTION\n")
    problems = rule_copy([shown, _md("### Exercise (core)"), exercise])
    assert len(problems) == 1 and "product_from_lecture()" in problems[0]
    assert "my_mul" in problems[0]
