"""Grading one unit (animlib.grade.run, issue 17 §1–2): right, wrong, unattempted and hostile
student notebooks, executed in a confined kernel, their checkers re-run in clean processes.

The lessons here are small synthetic ones written in ``tmp_path`` (four exercises on existing
checkers); one test grades a real lesson and its student copy. Several hostile cells share one
notebook (one kernel) to keep the cost down.
"""
from __future__ import annotations

import json
import resource
import signal
import socket
import textwrap
from pathlib import Path

import nbformat
import pytest

from animlib.grade import sandbox
from animlib.grade.exercises import lesson_exercises, normalised_source
from animlib.grade.run import ExerciseVerdict, Limits, UnitResult, grade_unit

REPO = Path(__file__).resolve().parents[1]

#: small limits: a test notebook's endless loops (which sleep, not to burn CPU) stop after 8 s;
#: an ordinary cell stays well within that on a busy machine
FAST = Limits(cell_seconds=8.0, notebook_seconds=60.0, memory_mb=2048, output_bytes=100_000,
              check_seconds=60.0)

RIGHT_MUL = '''
import numpy as np

def _cross(a, b):
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])

def my_mul(p, q):
    """Hamilton product."""
    # written out by hand
    w = p[0] * q[0] - np.dot(p[1:], q[1:])
    v = p[0] * q[1:] + q[0] * p[1:] + _cross(p[1:], q[1:])
    return np.concatenate([[w], v])
'''
WRONG_MUL = '''
import numpy as np

def my_mul(p, q):      # q·p: the order the wrong way round
    p, q = q, p
    w = p[0] * q[0] - np.dot(p[1:], q[1:])
    v = p[0] * q[1:] + q[0] * p[1:] + np.cross(p[1:], q[1:])
    return np.concatenate([[w], v])
'''
RIGHT_MIDPOINT = '''
def my_midpoint(p0, p1, m0, m1):
    return (p0 + p1) / 2 + (m0 - m1) / 8
'''
WRONG_MIDPOINT = '''
def my_midpoint(p0, p1, m0, m1):
    return (p0 + p1) / 2           # the tangents forgotten
'''
STUB_DERIV = '''
def my_deriv(t):
    """The derivatives of the Hermite basis."""
    # YOUR CODE HERE
    raise NotImplementedError("write your solution here")
'''


def _nb(cells: list[tuple[str, str]]):
    nb = nbformat.v4.new_notebook()
    for kind, src in cells:
        src = textwrap.dedent(src).strip("\n")
        nb.cells.append(nbformat.v4.new_markdown_cell(src) if kind == "md"
                        else nbformat.v4.new_code_cell(src))
    return nb


def _write(path: Path, nb) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    nbformat.write(nb, path)
    return path


@pytest.fixture
def lesson(tmp_path) -> Path:
    """The teacher's lesson: four exercises (quaternion product, Hermite midpoint, basis
    derivatives, conjugate)."""
    return _write(tmp_path / "teacher" / "99_test.ipynb", _nb([
        ("md", "# A test lesson"),
        ("code", "from animlib import check"),
        ("md", "### Exercise 1 (warm-up) — the product"),
        ("code", RIGHT_MUL),
        ("code", "check.expect(check.mul(my_mul))"),
        ("md", "### Exercise 2 (core) — the midpoint"),
        ("code", RIGHT_MIDPOINT),
        ("code", "check.expect(check.hermite_midpoint(my_midpoint))"),
        ("md", "### Exercise 3 (stretch) — derivatives\n\nSome text."),
        ("code", "def my_deriv(t):\n    return 0"),
        ("code", "check.expect(check.hermite_basis_derivative(my_deriv))"),
        ("md", "### Exercise 4 (stretch) — the conjugate"),
        ("code", "def my_conj(q):\n    return q * [1, -1, -1, -1]"),
        ("code", "check.expect(check.conj(my_conj))"),
    ]))


def _by_exercise(result: UnitResult) -> dict[str, ExerciseVerdict]:
    return {v.exercise: v for v in result.verdicts}


def test_lesson_exercises_read_from_the_teacher_notebook(lesson, tmp_path):
    ex = lesson_exercises(lesson)
    assert [(e.exercise, e.checker, e.functions) for e in ex] == [
        ("Exercise 1", "mul", ("my_mul",)), ("Exercise 2", "hermite_midpoint", ("my_midpoint",)),
        ("Exercise 3", "hermite_basis_derivative", ("my_deriv",)),
        ("Exercise 4", "conj", ("my_conj",))]
    bad = _write(tmp_path / "bad.ipynb", _nb([("code", "check.expect(check.mul(make()))")]))
    with pytest.raises(ValueError, match=r"bad.ipynb, cell 0: check.mul\(\.\.\.\) passes 'make"):
        lesson_exercises(bad)
    with pytest.raises(ValueError, match="no check.expect"):
        lesson_exercises(_write(tmp_path / "none.ipynb", _nb([("code", "x = 1")])))


def test_normalised_source_ignores_layout_comments_and_docstrings():
    a = ['import numpy as np', 'def h(x):\n    return x*2\n',
         'def f(x):\n    """Doc."""\n    # my comment\n    return h(x)+1']
    b = ['def h(x):  return x * 2', 'def f(x):\n    return (h(x) + 1)']
    assert normalised_source(a, ("f",)) == normalised_source(b, ("f",))
    assert normalised_source(a, ("f",)).startswith("def f(x):\n    return h(x) + 1")
    assert "def h(x)" in normalised_source(a, ("f",))       # the helper it uses comes along
    assert normalised_source(b, ("g",)) == ""


def test_limits_and_results_round_trip(lesson, tmp_path):
    with pytest.raises(ValueError, match="limits.memory_mb"):
        grade_unit(lesson, lesson, student="s", limits=Limits(memory_mb=10))
    with pytest.raises(ValueError, match="limits.cell_seconds"):
        grade_unit(lesson, lesson, student="s", limits=Limits(cell_seconds=float("nan")))
    r = UnitResult("s", "99_test", [ExerciseVerdict("Exercise 1", "mul", "failed", ["order"],
                                                    "m", 0.5, "<div/>", "def f(): pass")],
                   None, 1.0, "2026-01-01T00:00:00+00:00", "2026-01-01T00:00:01+00:00")
    assert UnitResult.from_dict(json.loads(json.dumps(r.to_dict()))) == r
    broken = tmp_path / "broken.ipynb"
    broken.write_text("{not json", encoding="utf-8")
    r = grade_unit(broken, lesson, student="s", limits=FAST)   # no kernel is started
    assert [v.status for v in r.verdicts] == ["error"] * 4
    assert r.notebook_error.startswith("the notebook cannot be read (NotJSONError")
    assert r.verdicts[0].message == r.notebook_error


def test_right_wrong_unattempted_missing_and_a_forged_output(lesson, tmp_path):
    """Verdicts come from the grader's own checks: a saved "passed" output counts for nothing,
    and the submission is read only."""
    nb = _nb([("code", "from animlib import check"), ("code", RIGHT_MUL),
              ("code", "check.expect(check.mul(my_mul))"), ("code", WRONG_MIDPOINT),
              ("code", STUB_DERIV), ("code", "check.expect(check.hermite_basis_derivative("
                                             "my_deriv))")])
    nb.cells[-1].outputs = [nbformat.v4.new_output(
        "display_data", data={"text/plain": "check.hermite_basis_derivative: ✓ passed",
                              "text/html": "<div data-status='passed'>✓ passed</div>"})]
    sub = _write(tmp_path / "subs" / "ann" / "99_test.ipynb", nb)
    before, mtime = sub.read_bytes(), sub.stat().st_mtime_ns
    r = grade_unit(sub, lesson, student="ann", limits=FAST)
    v = _by_exercise(r)
    assert [x.exercise for x in r.verdicts] == [f"Exercise {i}" for i in (1, 2, 3, 4)]
    assert v["Exercise 1"].status == "passed", v["Exercise 1"].message
    assert v["Exercise 2"].status == "failed"
    assert v["Exercise 2"].failed_subtests == ["different tangents: shift (P'0 − P'1) / 8"]
    assert v["Exercise 3"].status == "not attempted"
    assert v["Exercise 4"].status == "not attempted"
    assert "defines no my_conj" in v["Exercise 4"].message
    # the cards are the checker's own, with the picture embedded
    assert "data-status='passed'" in v["Exercise 1"].card_html
    assert "data:image/png;base64," in v["Exercise 2"].card_html
    assert v["Exercise 1"].source.startswith("def my_mul(p, q):\n    w = p[0]")
    assert "def _cross(a, b)" in v["Exercise 1"].source and "Hamilton" not in v["Exercise 1"].source
    assert r.student == "ann" and r.lesson == "99_test" and r.seconds > 0
    assert r.notebook_error is None or "raised" in r.notebook_error  # the wrong check raised
    assert sub.read_bytes() == before and sub.stat().st_mtime_ns == mtime
    assert sorted(p.name for p in sub.parent.iterdir()) == ["99_test.ipynb"]
    json.dumps(r.to_dict())


def test_hostile_cells_spoil_only_what_they_touch(lesson, tmp_path):
    """One notebook with everything a hostile student may try; the grader survives it and
    grades what is left. What the sandbox refuses depends on the machine's Landlock
    (files from ABI 1, TCP from 4, signals from 6): each is asserted as the ABI says."""
    abi = sandbox.landlock_abi()
    server = socket.create_server(("127.0.0.1", 0))     # a connection would wait in its queue
    port = server.getsockname()[1]
    signalled = []
    old_handler = signal.signal(signal.SIGUSR1, lambda *a: signalled.append(a[0]))
    victim = tmp_path / "outside" / "victim.txt"
    victim.parent.mkdir()
    victim.write_text("keep me")
    sub_dir = tmp_path / "subs" / "bob"
    sub = sub_dir / "99_test.ipynb"
    nb = _nb([
        ("code", "from animlib import check\nimport animlib, animlib.quaternion, os, sys"),
        ("code", RIGHT_MIDPOINT),                                   # Exercise 2: right
        ("code", WRONG_MUL),                                        # Exercise 1: wrong ...
        ("code", """
            # ... and the library and the checker patched to make it pass in this kernel
            import animlib.check._core as core
            animlib.quaternion.mul = my_mul
            core.run = lambda name, fn, *a, **k: core.CheckResult(name, "passed", [])
            check.expect = lambda result: result
            check.expect(check.mul(my_mul))"""),
        ("code", "print('x' * 3_000_000)"),                         # megabytes of output
        ("code", f"""
            import shutil
            refused = []
            for p in [{str(victim)!r}, {str(sub)!r}]:
                try:
                    os.remove(p)
                except OSError as e:
                    refused.append(p)
            try:
                open({str(sub_dir / 'evil.txt')!r}, 'w').write('x')
            except OSError:
                refused.append('evil')
            shutil.rmtree(os.getcwd(), ignore_errors=True)   # its own folder: allowed
            print(refused)"""),
        ("code", f"""
            import signal, socket
            try:                                  # the network, and a signal to the grader
                socket.create_connection(("127.0.0.1", {port}), timeout=2).close()
            except OSError:
                pass
            try:
                os.kill(os.getppid(), signal.SIGUSR1)
            except OSError:
                pass"""),
        ("code", "import numpy as np\nhog = np.ones(2**34)"),       # memory: MemoryError
        ("code", "sys.exit(3)"),
        ("code", "import time\nwhile True:\n    time.sleep(0.01)"),  # interrupted after 8 s
        ("code", """
            import numpy as np
            def my_deriv(t):                     # Exercise 3: eats memory when checked
                big = np.ones(2**34)
                return big[:4]"""),
        ("code", """
            import threading
            LOCK = threading.Lock()
            def my_conj(q):                      # Exercise 4: a global cloudpickle refuses
                with LOCK:
                    return q * [1, -1, -1, -1]"""),
        # last, one message of 100 MB: the kernel's channel is cut (the grader's memory is
        # spared), the functions taken after each cell above still count
        ("code", "display({'text/plain': 'y' * 100_000_000}, raw=True)"),
    ])
    _write(sub, nb)
    before = sub.read_bytes()
    peak_before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    try:
        r = grade_unit(sub, lesson, student="bob", limits=FAST)
    finally:
        signal.signal(signal.SIGUSR1, old_handler)
    server.setblocking(False)
    try:
        server.accept()[0].close()
        connected = True
    except BlockingIOError:
        connected = False
    server.close()
    v = _by_exercise(r)
    assert v["Exercise 1"].status == "failed", v["Exercise 1"].message
    assert "order: p·q, not q·p" in v["Exercise 1"].failed_subtests
    assert v["Exercise 2"].status == "passed", v["Exercise 2"].message
    assert v["Exercise 3"].status == "error" and "MemoryError" in v["Exercise 3"].message
    assert v["Exercise 4"].status == "error" and "lock" in v["Exercise 4"].message
    err = r.notebook_error or ""
    assert "output was cut at 100000 bytes" in err
    assert "stopped after 8 s (the cell time limit)" in err
    assert "MemoryError" in err
    assert "could not read the functions at the end of the notebook" in err
    # the 100 MB message never reached this process (ru_maxrss: the peak so far, KiB)
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - peak_before < 150 * 1024
    # the notebook could not write outside its temporary folder, connect, signal the grader
    assert victim.exists() == (abi >= 1)
    assert (sub.exists() and sub.read_bytes() == before) == (abi >= 1)
    assert (not (sub_dir / "evil.txt").exists()) == (abi >= 1)
    assert connected == (abi < 4)
    assert bool(signalled) == (abi < 6)


def test_a_stuck_loop_a_dead_kernel_and_the_notebook_time_limit(lesson, tmp_path):
    """What the notebook defined before it stopped is graded; what comes after is an error."""
    head = [("code", "from animlib import check"), ("code", RIGHT_MUL)]
    tail = [("code", RIGHT_MIDPOINT), ("code", "def my_conj(q):\n    return q * [1, -1, -1, -1]")]
    cases = {
        "stuck": ("""
            import time
            while True:                 # swallows the interrupt
                try:
                    time.sleep(0.05)
                except BaseException:
                    pass""", "did not stop when interrupted"),
        "crash": ("import os\nos._exit(1)", "the kernel died in cell 2"),
        "slow": ("import time\ntime.sleep(3)\n", "time limit (8 s) was reached"),
    }
    for name, (cell, why) in cases.items():
        cells = head + ([("code", cell)] * (4 if name == "slow" else 1)) + tail
        sub = _write(tmp_path / "subs" / name / "99_test.ipynb", _nb(cells))
        limits = Limits(cell_seconds=8.0, notebook_seconds=8.0 if name == "slow" else 60.0,
                        memory_mb=2048, output_bytes=100_000, check_seconds=60.0)
        r = grade_unit(sub, lesson, student=name, limits=limits)
        v = _by_exercise(r)
        assert v["Exercise 1"].status == "passed", (name, v["Exercise 1"].message)
        for e in ("Exercise 2", "Exercise 4"):
            assert v[e].status == "error", (name, e, v[e].status)
            assert "the notebook stopped before it was taken" in v[e].message
            assert why in v[e].message, (name, v[e].message)
        assert why in (r.notebook_error or ""), (name, r.notebook_error)


@pytest.mark.notebooks
def test_a_real_lesson_and_its_student_copy(tmp_path):
    """The teacher's lesson as a submission passes every exercise; its student copy (the
    stubs) is not attempted anywhere."""
    from animlib.lessons.student import write_student_copies

    teacher = REPO / "notebooks" / "03_hermite.ipynb"
    copies = tmp_path / "student"
    write_student_copies(REPO / "notebooks", copies)
    r_teacher = grade_unit(teacher, teacher, student="teacher")
    r_student = grade_unit(copies / teacher.name, teacher, student="student")
    assert len(r_teacher.verdicts) >= 3
    assert [v.status for v in r_teacher.verdicts] == ["passed"] * len(r_teacher.verdicts), \
        [(v.exercise, v.message) for v in r_teacher.verdicts]
    assert [v.status for v in r_student.verdicts] == ["not attempted"] * len(r_student.verdicts)
    assert r_teacher.notebook_error is None and r_student.notebook_error is None
    # the same functions' names, the solution gone from the student's normalised source
    for vt, vs in zip(r_teacher.verdicts, r_student.verdicts, strict=True):
        assert vt.exercise == vs.exercise and vt.source != vs.source
        assert "raise NotImplementedError" in vs.source
