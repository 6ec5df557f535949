"""The lessons speak to the student, and every lesson has the same teaching frame.

Nothing is executed here: the notebooks are read as JSON.

- no sentence about the development environment (CI, benchmarks, shared machines,
  cores, off-screen/headless rendering, GPUs, "the student copy", "while this lesson
  was written", time budgets) in any markdown cell or code comment;
- every lesson 01–13 starts with its objectives ("After this lesson you can", 3–5
  items), prerequisites, lecture section and estimated time, and ends with
  "Key ideas" (4–6 items), "What we used" and Previous · Index · Next links that
  point to the neighbouring lesson files;
- the index lists every lesson with a one-line summary and its estimated time, and
  describes the student workspace the student actually works in.
"""
from __future__ import annotations

import io
import json
import re
import tokenize
from pathlib import Path

import pytest

NOTEBOOKS = Path(__file__).resolve().parent.parent / "notebooks"
LESSONS = sorted(NOTEBOOKS.glob("[0-9][0-9]_*.ipynb"))
NUMBERED = {int(p.name[:2]): p for p in LESSONS}
TAUGHT = [p for n, p in sorted(NUMBERED.items()) if n >= 1]

# Words and phrases about the development environment, not about the subject.
FORBIDDEN = [
    (r"\bCI\b", "CI"),
    (r"\bbenchmarks?\b", "benchmark"),
    (r"\bbench_\w+", "a benchmark script"),
    (r"\bshared\b", "shared"),
    (r"\bcores\b", "cores"),          # plural only: "core" is an exercise grade
    (r"\b\d+-core\b", "cores"),
    (r"\boff-?screen\b", "off-screen"),
    (r"\bheadless\b", "headless"),
    (r"\bGPUs?\b", "GPU"),
    (r"\bstudent copy\b", "student copy"),
    (r"\bthis lesson was written\b", "this lesson was written"),
    (r"\bbusy machines?\b", "busy machine"),
    (r"\bfor time\b", "time budget"),
    (r"\btime budget\b", "time budget"),
    (r"\bto keep (this|the) lesson (quick|short|fast)\b", "time budget"),
    (r"\bstand-?in\b", "stand-in"),
    (r"\.\./shared\b", "../shared"),
]
FORBIDDEN = [(re.compile(p, re.IGNORECASE if p not in (r"\bCI\b", r"\bGPUs?\b") else 0), what)
             for p, what in FORBIDDEN]

# (notebook name, phrase) pairs that are legitimate; keep this list tiny.
ALLOWED: set[tuple[str, str]] = set()


def _cells(path: Path) -> list[dict]:
    return json.loads(path.read_text(encoding="utf-8"))["cells"]


def _source(cell: dict) -> str:
    return "".join(cell["source"])


def _comments(code: str) -> list[str]:
    """The comments of a code cell (tokenised, so '#' inside strings is not a comment)."""
    try:
        return [tok.string for tok in tokenize.generate_tokens(io.StringIO(code).readline)
                if tok.type == tokenize.COMMENT]
    except (tokenize.TokenError, IndentationError, SyntaxError):
        return [line[line.index("#"):] for line in code.splitlines() if "#" in line]


def _student_text(cell: dict) -> list[str]:
    s = _source(cell)
    if cell["cell_type"] == "markdown":
        return s.splitlines()
    if cell["cell_type"] == "code":
        return _comments(s)
    return []


@pytest.mark.parametrize("path", LESSONS, ids=lambda p: p.name)
def test_no_development_environment_talk(path):
    found = []
    for i, cell in enumerate(_cells(path)):
        for line in _student_text(cell):
            for pattern, what in FORBIDDEN:
                m = pattern.search(line)
                if m and (path.name, m.group(0).lower()) not in ALLOWED:
                    found.append(f"{path.name} cell {i} ({cell['cell_type']}): {what!r} in "
                                 f"{line.strip()[:120]!r}")
    assert not found, "lessons must speak only to the student:\n" + "\n".join(found)


def test_forbidden_words_are_found():
    # the scan itself must be able to fail
    cell = {"cell_type": "code", "source": ["x = 1  # timings on a shared 2-core CI machine\n"]}
    text = " ".join(_student_text(cell))
    hits = {what for pattern, what in FORBIDDEN if pattern.search(text)}
    assert {"shared", "cores", "CI"} <= hits
    md = {"cell_type": "markdown", "source": ["Rendered off-screen, without a GPU, as in CI."]}
    hits = {what for pattern, what in FORBIDDEN
            for line in _student_text(md) if pattern.search(line)}
    assert {"off-screen", "GPU", "CI"} <= hits
    # word boundaries: ordinary words that contain the letters are fine
    ok = {"cell_type": "markdown", "source": ["Circles, specifics and the score of a decision."]}
    assert not [1 for pattern, _ in FORBIDDEN for line in _student_text(ok) if pattern.search(line)]


def _bullets(text: str) -> list[str]:
    return [line for line in text.splitlines() if re.match(r"^\s*[-*] ", line)]


def _markdown(path: Path) -> list[str]:
    return [_source(c) for c in _cells(path) if c["cell_type"] == "markdown"]


@pytest.mark.parametrize("path", TAUGHT, ids=lambda p: p.name)
def test_lesson_top_frame(path):
    md = _markdown(path)
    tops = [s for s in md[:3] if "After this lesson you can" in s]
    assert tops, f"{path.name}: the first cells must say 'After this lesson you can …'"
    top = tops[0]
    n = len(_bullets(top))
    assert 3 <= n <= 5, f"{path.name}: {n} objectives, want 3 to 5"
    for label in ("Prerequisites:", "Lecture section:", "Estimated time:"):
        assert label in top, f"{path.name}: the top frame has no {label!r}"
    assert re.search(r"Estimated time:\*\*\s*about \d+ minutes", top), \
        f"{path.name}: no time in minutes"
    assert re.search(r"Lecture section:\*\*\s*\S*\"", top), \
        f"{path.name}: name the lecture section (Czech, in quotes)"


def _links(text: str) -> list[tuple[str, str]]:
    return re.findall(r"\[([^\]]+)\]\(([^)\s]+)\)", text)


@pytest.mark.parametrize("path", TAUGHT, ids=lambda p: p.name)
def test_lesson_end_frame_and_navigation(path):
    cells = _cells(path)
    md = [(i, _source(c)) for i, c in enumerate(cells) if c["cell_type"] == "markdown"]
    keys = [i for i, s in md if s.startswith("## Key ideas")]
    used = [i for i, s in md if s.startswith("## What we used")]
    assert keys, f"{path.name}: no '## Key ideas' cell"
    assert used, f"{path.name}: no '## What we used' cell"
    assert keys[0] < used[0], f"{path.name}: 'Key ideas' must come before 'What we used'"
    n = len(_bullets(_source(cells[keys[0]])))
    assert 4 <= n <= 6, f"{path.name}: {n} key ideas, want 4 to 6"

    last = _source(cells[-1])
    assert cells[-1]["cell_type"] == "markdown" and used[0] < len(cells) - 1
    num = int(path.name[:2])
    want_prev = NUMBERED.get(num - 1)
    want_next = NUMBERED.get(num + 1, NUMBERED[0])
    found = {}
    for word in ("Previous", "Next"):
        m = re.search(word + r":\s*\[[^\]]+\]\(([^)\s]+)\)", last)
        assert m, f"{path.name}: the last cell has no '{word}: [..](..)' link"
        found[word] = m.group(1)
    index = [target for label, target in _links(last) if label == "Index"]
    assert index == ["00_index.ipynb"], \
        f"{path.name}: the last cell needs one [Index](00_index.ipynb) link"
    assert found["Previous"] == want_prev.name, \
        f"{path.name}: Previous points to {found['Previous']}"
    assert found["Next"] == want_next.name, f"{path.name}: Next points to {found['Next']}"
    for _, target in _links(last):
        assert (NOTEBOOKS / target).is_file(), f"{path.name}: link to a missing file {target}"


def test_every_link_between_lessons_exists():
    broken = []
    for path in LESSONS:
        for s in _markdown(path):
            for _, target in _links(s):
                if target.endswith(".ipynb") and not (NOTEBOOKS / target).is_file():
                    broken.append(f"{path.name}: {target}")
    assert not broken, broken


def test_index_lists_every_lesson_with_time_and_workspace():
    text = "\n".join(_markdown(NUMBERED[0]))
    for num, path in NUMBERED.items():
        if num == 0:
            continue
        rows = [line for line in text.splitlines()
                if f"]({path.name})" in line and line.startswith("|")]
        assert rows, f"the index has no table row for {path.name}"
        cols = [c.strip() for c in rows[0].strip("|").split("|")]
        assert re.fullmatch(r"\d+ min", cols[-1]), f"{path.name}: no estimated time in the index"
        assert len(cols) >= 4 and len(cols[2]) > 20, \
            f"{path.name}: no one-line objectives in the index"
    for phrase in ("student/", "bash dev lessons",
                   'raise NotImplementedError("write your solution here")',
                   "not attempted", "--solutions"):
        assert phrase in text, f"the index does not tell the student about {phrase!r}"
    assert "Next: [01" in _source(_cells(NUMBERED[0])[-1])


def test_no_lesson_reads_outside_the_package():
    # the data ships with animlib: no lesson looks for ../shared or an environment path
    bad = []
    for path in LESSONS:
        for i, cell in enumerate(_cells(path)):
            s = _source(cell)
            if cell["cell_type"] == "code" and re.search(r"shared|ANIMLIB_GLTF|Path\.cwd\(\)", s):
                bad.append(f"{path.name} cell {i}")
    assert not bad, bad


def test_index_times_match_the_lessons_and_add_up():
    """The index's per-lesson times are the lessons' own, and its stated total is their sum."""
    text = "\n".join(_markdown(NUMBERED[0]))
    total = 0
    for num, path in NUMBERED.items():
        if num == 0:
            continue
        row = next(line for line in text.splitlines()
                   if f"]({path.name})" in line and line.startswith("|"))
        minutes = int(re.search(r"\| (\d+) min \|\s*$", row).group(1))
        top = next(s for s in _markdown(path)[:3] if "Estimated time:" in s)
        own = int(re.search(r"Estimated time:\*\*\s*about (\d+) minutes", top).group(1))
        assert minutes == own, f"{path.name}: {own} min in the lesson, {minutes} min in the index"
        total += minutes
    m = re.search(r"about (\d+) hours?\s+(\d+) minutes in all", text)
    assert m, "the index states no total time"
    assert int(m.group(1)) * 60 + int(m.group(2)) == total, \
        f"the index says {m.group(0)!r}, the lessons add up to {total // 60} h {total % 60} min"
