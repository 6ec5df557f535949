"""Tests of ``animlib.lessons.student``: student copies of the lessons, solutions as stubs."""
from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import nbformat
import pytest
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook, new_output

from animlib.lessons import student
from animlib.lessons.student import STUB, strip_notebook, strip_source, write_student_copies

REPO = Path(__file__).resolve().parents[1]
LESSONS = REPO / "notebooks"

FN = '''def my_mul(p, q):
    """Hamilton product (w, x, y, z)."""
    p = np.asarray(p, float)
    # BEGIN SOLUTION
    w = p[0] * q[0]
    return hamilton(p, q)
    # END SOLUTION'''


def stub_lines(indent):
    return [indent + s for s in STUB]


def test_strip_source_keeps_signature_docstring_and_indentation():
    src, n = strip_source(FN)
    assert n == 1
    assert src.split("\n") == [
        "def my_mul(p, q):",
        '    """Hamilton product (w, x, y, z)."""',
        "    p = np.asarray(p, float)",
        *stub_lines("    "),
    ]
    compile(src, "cell", "exec")


def test_strip_source_several_blocks_nested_indentation_and_code_after():
    src = "\n".join([
        "class Lerp:",
        "    def __call__(self, p, q, t):",
        "        if t < 0:",
        "            # BEGIN SOLUTION",
        "            return p",
        "            # END SOLUTION",
        "        #   BEGIN SOLUTION   ",
        "        return (1 - t) * p + t * q",
        "        # END SOLUTION",
        "",
        "x = Lerp()  # keep me",
    ])
    out, n = strip_source(src)
    assert n == 2
    assert out.split("\n") == [
        "class Lerp:",
        "    def __call__(self, p, q, t):",
        "        if t < 0:",
        *stub_lines("            "),
        *stub_lines("        "),
        "",
        "x = Lerp()  # keep me",
    ]


def test_strip_source_without_markers_is_unchanged():
    src = 'a = 1\nprint("# BEGIN SOLUTION")  # a marker inside a string is not one\nprint(a)'
    assert strip_source(src) == (src, 0)


def test_nbgrader_style_markers_are_accepted():
    out, n = strip_source("def f():\n    ### BEGIN SOLUTION\n    return 1\n    ### END SOLUTION")
    assert n == 1 and "return 1" not in out


@pytest.mark.parametrize("line", ["# BEGIN SOLUTION here", "# begin solution", "#END SOLUTION.",
                                  "# BEGIN_SOLUTION", "  # End Solution  (teacher)"])
def test_near_markers_are_refused_so_no_solution_leaks(line):
    src = f"def f():\n    {line}\n    return 1\n    # END SOLUTION"
    with pytest.raises(ValueError, match=r"cell X, line 2: malformed solution marker"):
        strip_source(src, "cell X")


@pytest.mark.parametrize("src, match", [
    ("def f():\n    # BEGIN SOLUTION\n    return 1\n",
     r"cell X, line 2: '# BEGIN SOLUTION' without"),
    ("def f():\n    return 1\n    # END SOLUTION", r"cell X, line 3: '# END SOLUTION' without"),
    ("def f():\n    # BEGIN SOLUTION\n    # BEGIN SOLUTION\n    # END SOLUTION",
     r"cell X, line 3: .* inside the solution block opened at line 2"),
    ("# BEGIN SOLUTION\nx = 1\n# END SOLUTION", r"cell X, line 1: .* not indented"),
    ("def f():\n    if 1:\n        # BEGIN SOLUTION\n        pass\n    # END SOLUTION",
     r"cell X, line 5: .* indented differently"),
])
def test_unmatched_markers_name_the_cell_and_line(src, match):
    with pytest.raises(ValueError, match=match):
        strip_source(src, "cell X")


def _synthetic_notebook():
    nb = new_notebook()
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    nb.metadata["widgets"] = {"application/vnd.jupyter.widget-state+json": {"state": {}}}
    nb.cells = [
        new_markdown_cell("[Index](00_index.ipynb)\n\nWrite code between `# BEGIN SOLUTION` "
                          "and\n# END SOLUTION\nmarkers."),
        new_code_cell("import numpy as np\nfrom animlib import check, quaternion as quat",
                      execution_count=1),
        new_code_cell(
            "def my_mul(p, q):\n"
            '    """Hamilton product."""\n'
            "    # BEGIN SOLUTION\n"
            "    (w1, x1, y1, z1), (w2, x2, y2, z2) = p, q\n"
            "    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,\n"
            "                     w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,\n"
            "                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,\n"
            "                     w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])\n"
            "    # END SOLUTION",
            execution_count=2),
        new_code_cell("check.expect(check.mul(my_mul))", execution_count=3,
                      outputs=[new_output("execute_result", {"text/plain": "old"},
                                          execution_count=3)]),
        new_code_cell(
            "%matplotlib inline\n"
            "def my_slerp(p, q, t):\n"
            "    # BEGIN SOLUTION\n"
            "    d = float(np.dot(p, q))\n"
            "    if d < 0:\n"
            "        q, d = -q, -d\n"
            "    if d > 1 - 1e-12:\n"
            "        r = (1 - t) * p + t * q\n"
            "        return r / np.linalg.norm(r)\n"
            "    w = np.arccos(min(d, 1.0))\n"
            "    return (np.sin((1 - t) * w) * p + np.sin(t * w) * q) / np.sin(w)\n"
            "    # END SOLUTION\n"
            "\n"
            "def my_nlerp(p, q, t):\n"
            "    # BEGIN SOLUTION\n"
            "    q = q if np.dot(p, q) >= 0 else -q\n"
            "    r = (1 - t) * p + t * q\n"
            "    return r / np.linalg.norm(r)\n"
            "    # END SOLUTION"),
        new_code_cell("r = check.slerp(my_slerp)\ncheck.expect(r)"),
        new_code_cell("check.expect(check.nlerp(my_nlerp))"),
        new_code_cell("print('the end')"),
    ]
    return nb


def test_strip_notebook_replaces_solutions_clears_outputs_keeps_the_rest():
    nb = _synthetic_notebook()
    before = nbformat.writes(nb)
    out, n = strip_notebook(nb, "synthetic.ipynb")
    assert n == 3
    assert nbformat.writes(nb) == before                 # input untouched
    assert len(out.cells) == len(nb.cells)
    assert out.cells[0] == nb.cells[0]                   # markdown untouched (mentions markers)
    for a, b in zip(out.cells, nb.cells, strict=True):
        assert a.cell_type == b.cell_type
        if a.cell_type == "code":
            assert a.outputs == [] and a.execution_count is None
            if "SOLUTION" not in b.source:
                assert a.source == b.source
    assert "w1 * w2" not in out.cells[2].source
    assert out.cells[2].source.startswith('def my_mul(p, q):\n    """Hamilton product."""\n')
    assert out.cells[4].source.count("raise NotImplementedError") == 2
    assert out.cells[4].source.startswith("%matplotlib inline\n")
    assert "widgets" not in out.metadata
    assert out.metadata.kernelspec.name == "python3"
    nbformat.validate(out)


def test_a_stub_that_is_not_python_is_named():
    nb = new_notebook(cells=[new_code_cell("def f(:\n    # BEGIN SOLUTION\n    pass\n"
                                           "    # END SOLUTION")])
    with pytest.raises(ValueError, match=r"bad.ipynb, cell 0: .* not valid Python"):
        strip_notebook(nb, "bad.ipynb")


def test_write_student_copies_and_errors(tmp_path):
    src = tmp_path / "lessons"
    src.mkdir()
    nbformat.write(_synthetic_notebook(), src / "01_a.ipynb")
    nbformat.write(new_notebook(cells=[new_markdown_cell("# index")]), src / "00_index.ipynb")
    (src / "notes.txt").write_text("not a notebook")
    written = write_student_copies(src, tmp_path / "out" / "student")
    assert [(p.name, n) for p, n in written] == [("00_index.ipynb", 0), ("01_a.ipynb", 3)]
    copy = nbformat.read(tmp_path / "out" / "student" / "01_a.ipynb", as_version=4)
    assert "NotImplementedError" in copy.cells[2].source
    assert (tmp_path / "out" / "student" / "notes.txt").read_text() == "not a notebook"

    with pytest.raises(ValueError, match="dest_dir: .* is the source folder"):
        write_student_copies(src, src)
    with pytest.raises(ValueError, match="src_dir: .* is not a folder"):
        write_student_copies(tmp_path / "missing", tmp_path / "x")

    bad = _synthetic_notebook()
    bad.cells[4].source = bad.cells[4].source.replace("    # END SOLUTION\n\n", "\n", 1)
    nbformat.write(bad, src / "02_bad.ipynb")
    with pytest.raises(ValueError, match=r"02_bad.ipynb, cell 4, line 14: '# BEGIN SOLUTION' "
                                         r"inside the solution block opened at line 3"):
        write_student_copies(src, tmp_path / "never")
    assert not (tmp_path / "never").exists()             # nothing half-written


def test_command_line(tmp_path, capsys):
    src = tmp_path / "lessons"
    src.mkdir()
    nbformat.write(_synthetic_notebook(), src / "01_a.ipynb")
    assert student.main([str(src), str(tmp_path / "s")]) == 0
    assert "wrote 1 student copy" in capsys.readouterr().out
    (src / "02_b.ipynb").write_text(nbformat.writes(new_notebook(cells=[new_code_cell(
        "def f():\n    # END SOLUTION")])))
    assert student.main([str(src), str(tmp_path / "t")]) == 2
    err = capsys.readouterr().err
    assert "02_b.ipynb, cell 0, line 2" in err
    # and as a module, the way the dev script calls it
    proc = subprocess.run([sys.executable, "-m", "animlib.lessons.student", str(src / "nope"),
                           str(tmp_path / "u")], capture_output=True, text=True, cwd=REPO)
    assert proc.returncode == 2 and "is not a folder" in proc.stderr


# -- executing student copies: every checker says "not attempted" ------------------------------

HEADLINE = re.compile(r"check\.(\w+): \S+ (passed|failed|not attempted|error)")


def _execute(nb, cwd: Path):
    from nbclient import NotebookClient

    NotebookClient(nb, timeout=120, kernel_name="python3",
                   resources={"metadata": {"path": str(cwd)}}).execute()
    verdicts = []
    for cell in nb.cells:
        for o in cell.get("outputs", []):
            text = o.get("data", {}).get("text/plain", "") if "data" in o else o.get("text", "")
            verdicts += HEADLINE.findall(text)
    return verdicts


def test_student_copy_of_a_synthetic_lesson_runs_with_every_check_not_attempted(tmp_path):
    teacher = _synthetic_notebook()
    copy, _ = strip_notebook(teacher, "synthetic.ipynb")
    verdicts = _execute(copy, tmp_path)
    assert sorted(verdicts) == [("mul", "not attempted"), ("nlerp", "not attempted"),
                                ("slerp", "not attempted")]
    assert "the end" in copy.cells[-1].outputs[0]["text"]
    # the teacher copy passes every check
    teacher_run = nbformat.from_dict(nbformat.reads(nbformat.writes(teacher), as_version=4))
    assert sorted(_execute(teacher_run, tmp_path)) == [("mul", "passed"), ("nlerp", "passed"),
                                                       ("slerp", "passed")]


def _lesson_with_exercises():
    """One real lesson to execute (the full set runs in CI through nbval)."""
    want = os.environ.get("ANIMLIB_STUDENT_LESSON", "02_interpolating_rotations.ipynb")
    found = [p for p in sorted(LESSONS.glob("[0-9]*.ipynb"))
             if "# BEGIN SOLUTION" in p.read_text(encoding="utf-8")]
    preferred = [p for p in found if p.name == want]
    return (preferred or found or [None])[0]


@pytest.mark.notebooks
def test_student_copy_of_a_real_lesson_runs_to_the_end_not_attempted(tmp_path):
    lesson = _lesson_with_exercises()
    if lesson is None:
        pytest.skip("no lesson with exercises in notebooks/ yet")
    nb = nbformat.read(lesson, as_version=4)
    copy, n = strip_notebook(nb, lesson.name)
    assert n >= 1
    verdicts = _execute(copy, LESSONS)
    assert verdicts, f"{lesson.name}: no checker output found"
    assert {v for _, v in verdicts} == {"not attempted"}, verdicts
