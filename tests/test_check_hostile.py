"""The checker against hostile or careless student code (issue 14 §1).

Student code must not end the checker (``sys.exit``), escape it (``BaseException``), hang it
(an ``except:`` that swallows the time limit), break an outer harness (``signal.alarm``),
replace the reference (``animlib.quaternion.mul = my_mul``) or be blamed on animlib (a NaN,
an error raised inside the library, an exception whose ``__str__`` raises).
"""
from __future__ import annotations

import signal
import subprocess
import sys
import textwrap
import threading
import time

import numpy as np
import pytest

from animlib import check
from animlib import quaternion as quat
from animlib.check import _core

HAS_ALARM = hasattr(signal, "setitimer")


def _conj_ok(q):
    return np.array([q[0], -q[1], -q[2], -q[3]])


def _run_conj(fn, time_limit=0.3):
    return _core.run("conj", fn, quat.conj, check.conj.subtests, time_limit=time_limit)


# -- 1. nothing escapes but KeyboardInterrupt ------------------------------------------------

class _Custom(BaseException):
    pass


def _exits(q):
    sys.exit()


def _exits_0(q):
    raise SystemExit(0)


def _generator_exit(q):
    raise GeneratorExit


def _custom(q):
    raise _Custom("boom")


@pytest.mark.parametrize("fn, name", [(_exits, "SystemExit"), (_exits_0, "SystemExit"),
                                      (_generator_exit, "GeneratorExit"), (_custom, "_Custom")])
def test_base_exceptions_are_error_cards_naming_the_students_line(fn, name):
    r = check.conj(fn)
    assert r.status == "error"
    assert f"raised {name}" in r.message
    assert f"in {fn.__name__})" in r.message and "line " in r.message


def test_sys_exit_does_not_end_the_process():
    code = textwrap.dedent("""
        import sys
        from animlib import check
        def my_conj(q):
            sys.exit(0)
        r = check.conj(my_conj)
        print("STATUS", r.status)
        sys.exit(3)
    """)
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.returncode == 3, p.stderr
    assert "STATUS error" in p.stdout


def test_a_broken_array_conversion_is_a_failure_not_an_escape():
    class Hostile:
        def __array__(self, *a, **k):
            raise SystemExit("no")

    r = check.conj(lambda q: Hostile())
    assert r.status == "failed"
    assert "Hostile" in r.subtests[0].problem


def test_keyboard_interrupt_still_interrupts():
    def stop(q):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        check.conj(stop)
    assert check.conj(_conj_ok).passed  # and the checker still works afterwards


# -- 2. a time limit the student cannot swallow ----------------------------------------------

def _bare_except(q):
    while True:
        try:
            sum(range(1000))
        except:  # noqa: E722 - the student's retry loop
            pass


def _base_exception(q):
    while True:
        try:
            x = 1  # noqa: F841
        except BaseException:
            continue


def _inner_retry():
    while True:
        try:
            sum(range(100))
        except BaseException:
            pass


def _nested_retry(q):
    while True:
        try:
            _inner_retry()
        except:  # noqa: E722
            pass


def _sleeps(q):
    while True:
        try:
            time.sleep(10)
        except:  # noqa: E722
            pass


@pytest.mark.skipif(not HAS_ALARM, reason="no SIGALRM")
@pytest.mark.parametrize("fn", [_bare_except, _base_exception, _nested_retry, _sleeps])
def test_the_time_limit_cannot_be_swallowed(fn):
    before, t = sys.gettrace(), time.monotonic()
    r = _run_conj(fn, time_limit=0.3)
    assert time.monotonic() - t < 5
    assert r.status == "error" and "did not return within 0.3 s" in r.message
    assert sys.gettrace() is before
    assert check.conj(_conj_ok).passed


@pytest.mark.parametrize("fn", [_bare_except, _base_exception, _nested_retry])
def test_the_time_limit_holds_in_a_thread(fn):
    """No signals outside the main thread: a watchdog thread stops the call instead."""
    out = {}

    def worker():
        out["r"] = _run_conj(fn, time_limit=0.3)
        out["ok"] = check.conj(_conj_ok).passed

    t = threading.Thread(target=worker, daemon=True)
    t.start()
    t.join(20)
    assert not t.is_alive(), "the check in a thread never returned"
    assert out["r"].status == "error" and "did not return within" in out["r"].message
    assert out["ok"]


def test_a_thread_check_gives_the_same_verdicts():
    out = {}
    t = threading.Thread(target=lambda: out.update(
        good=check.conj(_conj_ok).status, bad=check.conj(lambda q: q.copy()).status))
    t.start()
    t.join(60)
    assert out == {"good": "passed", "bad": "failed"}


# -- 3. an outer alarm survives ----------------------------------------------------------------

@pytest.mark.skipif(not HAS_ALARM, reason="no SIGALRM")
def test_an_outer_alarm_and_its_handler_are_restored():
    fired = []

    def grader(signum, frame):
        fired.append(signum)

    old = signal.signal(signal.SIGALRM, grader)
    try:
        signal.setitimer(signal.ITIMER_REAL, 30)
        assert check.conj(_conj_ok).passed
        left, _ = signal.getitimer(signal.ITIMER_REAL)
        assert 25 < left <= 30, "the check cancelled the outer alarm"
        assert signal.getsignal(signal.SIGALRM) is grader
        assert _run_conj(_base_exception, time_limit=0.2).status == "error"  # our timer fired
        left, _ = signal.getitimer(signal.ITIMER_REAL)
        assert 25 < left <= 30
        assert signal.getsignal(signal.SIGALRM) is grader
        assert not fired
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


@pytest.mark.skipif(not HAS_ALARM, reason="no SIGALRM")
def test_an_outer_alarm_due_during_a_check_reaches_its_handler():
    class GraderTimeout(Exception):
        pass

    def grader(signum, frame):
        raise GraderTimeout

    old = signal.signal(signal.SIGALRM, grader)
    try:
        signal.setitimer(signal.ITIMER_REAL, 0.2)
        with pytest.raises(GraderTimeout):
            _run_conj(_bare_except, time_limit=3)
        assert signal.getsignal(signal.SIGALRM) is grader
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


# -- 4. the reference cannot be replaced -------------------------------------------------------

_REPLACE = """
import numpy as np
import animlib.quaternion as quat
import animlib.quaternion.interpolation as interp
import animlib.skinning as sk
good_mul, good_slerp, good_nlerp, good_m = quat.mul, quat.slerp, quat.nlerp, quat.to_matrix
good_lbs = sk.lbs
wrong_mul = lambda p, q: good_mul(q, p)                        # q·p
wrong_matrix = lambda q: good_m(q).T                          # transposed
wrong_slerp = lambda p, q, t: good_nlerp(p, q, t)              # not constant speed
wrong_lbs = lambda v, j, w, pal, normals=None: np.asarray(v, float) + 0.1
def replace():
    quat.mul = wrong_mul
    quat.algebra.mul = wrong_mul
    quat.to_matrix = wrong_matrix
    quat.conversions.to_matrix = wrong_matrix
    quat.slerp = wrong_slerp
    interp.slerp = wrong_slerp
    sk.lbs = wrong_lbs
    sk.linear.lbs = wrong_lbs
"""
_VERDICTS = """
for name, fn in [("mul", wrong_mul), ("to_matrix", wrong_matrix), ("slerp", wrong_slerp),
                 ("lbs", wrong_lbs)]:
    print(name, getattr(check, name)(fn).status)
print("after", quat.mul is wrong_mul, sk.lbs is wrong_lbs)
"""


def _verdicts(code: str) -> dict:
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0, p.stderr
    return dict(line.split(" ", 1) for line in p.stdout.strip().splitlines())


def test_replacing_library_functions_after_importing_check_does_not_change_the_reference():
    v = _verdicts(_REPLACE + "from animlib import check\nreplace()\n" + _VERDICTS)
    assert v == {"mul": "failed", "to_matrix": "failed", "slerp": "failed", "lbs": "failed",
                 "after": "True True"}  # the student's own assignments are left as they were


def test_replacing_library_functions_before_importing_check_does_not_change_the_reference():
    v = _verdicts(_REPLACE + "replace()\nfrom animlib import check\n" + _VERDICTS)
    # every copy replaced: the library's own function cannot be found, so every check is an
    # error card that says so (never a pass)
    assert v == {"mul": "error", "to_matrix": "error", "slerp": "error", "lbs": "error",
                 "after": "True True"}
    msg = _verdicts(_REPLACE + "replace()\nfrom animlib import check\n"
                    "print('msg', check.conj(quat.conj).message)\n")["msg"]
    assert "changed before animlib.check was imported" in msg and "animlib.quaternion.mul" in msg
    # only the public name replaced: the defining module still has it, so it is taken from there
    v = _verdicts(_REPLACE + "quat.mul = wrong_mul\nsk.lbs = wrong_lbs\n"
                  "from animlib import check\n" + _VERDICTS)
    assert v["mul"] == "failed" and v["lbs"] == "failed"
    assert v["to_matrix"] == "failed" and v["slerp"] == "failed"


def test_a_student_call_that_replaces_the_library_is_undone():
    from animlib import dualquat

    good_blend = dualquat.blend

    def wrong(dq, weights):  # a weighted sum, not normalised
        return np.asarray(weights, float) @ np.asarray(dq, float)

    def sneaky(dq, weights):  # makes the reference (it calls dualquat.blend) agree with it
        dualquat.blend = wrong
        return wrong(dq, weights)

    try:
        r = check.dqs_blend(sneaky)
        assert r.status == "failed"
        assert dualquat.blend is good_blend  # put back after each call
    finally:
        dualquat.blend = good_blend


# -- 5. the card points at the student's code --------------------------------------------------

def test_a_nan_answer_is_a_failure_not_a_bug_in_animlib():
    r = check.conj(lambda q: np.full(4, np.nan))
    assert r.status == "failed"
    assert "animlib" not in r.message
    assert all("returned NaN" in s.problem for s in r.subtests)


def test_an_error_inside_the_library_is_located_at_the_students_line():
    def my_conj(q):
        z = np.zeros(4)
        return quat.normalize(z)  # raises inside animlib

    r = check.conj(my_conj)
    assert r.status == "error"
    assert "in my_conj)" in r.message and "_require_nonzero" not in r.message


def test_an_exception_whose_str_raises_is_the_students_error():
    class Odd(Exception):
        def __str__(self):
            raise ValueError("no message for you")

    def my_conj(q):
        raise Odd()

    r = check.conj(my_conj)
    assert r.status == "error"
    assert "raised Odd" in r.message and "in my_conj)" in r.message
    assert "bug in animlib" not in r.message and "checker failed" not in r.message


def test_an_output_the_metric_refuses_is_a_failure():
    def my_conj(q):  # finite, right shape, but q·q* is not a rotation any more
        return np.array([1e308, 1e308, 1e308, 1e308])

    r = check.conj(my_conj)
    assert r.status == "failed", r.message
    assert "bug in animlib" not in str(r)
