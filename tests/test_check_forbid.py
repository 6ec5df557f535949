"""The checker refuses an answer that is, or calls, the library function the exercise asks the
student to write (``checker(forbid=...)``, ``animlib/check/_guard.py``: ``Traps``)."""
from __future__ import annotations

import functools
import threading

import numpy as np
import pytest

from animlib import blend, check, curves, dualquat
from animlib import quaternion as quat
from animlib import skinning as sk
from animlib.check import _core, _guard
from animlib.clip import Track
from animlib.quaternion import mul as imported_mul  # imported before the check, as a lesson does
from animlib.skeleton import Pose


def hamilton(p, q):
    w1, x1, y1, z1 = p
    w2, x2, y2, z2 = q
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
                     w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                     w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def slerp_with_helpers(p, q, t):  # quat.dot and quat.normalize are allowed in my_slerp
    if quat.dot(p, q) < 0:
        q = -q
    omega = 2 * np.arctan2(np.linalg.norm(p - q), np.linalg.norm(p + q))
    if omega < 1e-12:
        return quat.normalize((1 - t) * p + t * q)
    return quat.normalize(np.sin((1 - t) * omega) * p + np.sin(t * omega) * q)


def difference_with_helpers(pose, reference):  # lesson 08: "use quat.mul, quat.conj"
    q = quat.mul(quat.conj(reference.rotation), pose.rotation)
    return Pose(pose.scale / reference.scale, q, pose.translation - reference.translation)


def dq_transform_with_helpers(d, points):  # lesson 13: quat.mul, quat.conj, quat.rotate allowed
    q_r, q_d = d[:4], d[4:]
    t = 2.0 * quat.mul(q_d, quat.conj(q_r))[1:]
    return quat.rotate(q_r, points) + t


def segment_with_basis(p0, p1, m0, m1, t0, t1, t):  # lesson 03: the basis is given
    F = curves.hermite_basis((t - t0) / (t1 - t0))
    return F[0] * p0 + F[1] * p1 + (t1 - t0) * (F[2] * m0 + F[3] * m1)


def lbs_by_hand(vertices, joints, weights, palette):
    blended = np.einsum("vk,vkij->vij", weights, np.asarray(palette)[joints])
    return np.einsum("vij,vj->vi", blended[:, :3, :3], vertices) + blended[:, :3, 3]


# -- 1. an answer that only calls the library fails, naming the function ----------------------

CALLS_THE_LIBRARY = [
    ("mul", lambda p, q: quat.mul(p, q), "animlib.quaternion.mul"),
    ("mul", lambda p, q: imported_mul(p, q), "animlib.quaternion.mul"),
    ("mul", lambda p, q: functools.reduce(quat.mul, [p, q]), "animlib.quaternion.mul"),
    ("mul", lambda p, q: np.vectorize(quat.mul, signature="(4),(4)->(4)")(p, q),
     "animlib.quaternion.mul"),
    ("slerp", lambda p, q, t: quat.slerp(p, q, t), "animlib.quaternion.slerp"),
    ("slerp", lambda p, q, t: quat.exp(t * quat.log(quat.mul(quat.conj(p), q))),
     "animlib.quaternion.log"),
    ("rotate", lambda q, v: quat.rotate_sandwich(q, v), "animlib.quaternion.rotate_sandwich"),
    ("kb_tangents", lambda a, p, b, t, c, bias: np.stack([
        (k := curves.KochanekBartels(np.stack([a, p, b]), tension=t, continuity=c,
                                     bias=bias)).outgoing[1], k.incoming[1]]),
     "animlib.curves.KochanekBartels"),
    ("arc_length_newton", lambda s_of_t, speed, s, t0, t1: s_of_t.arc.parameter(s),
     "animlib.curves.ArcLengthCurve.parameter"),
    ("sample_linear", lambda times, values, t: Track(times, values, "linear").sample(t),
     "animlib.clip.Track"),
    ("sign_continuity", lambda q: quat.align_signs(q, axis=0), "animlib.quaternion.align_signs"),
    ("lerp_pose", lambda a, b, t: blend.lerp_pose(a, b, t), "animlib.blend.lerp_pose"),
    ("lbs", lambda v, j, w, m: sk.lbs(v, j, w, m), "animlib.skinning.lbs"),
    ("dqs_blend", lambda dq, w: dualquat.blend(dq, w), "animlib.dualquat.blend"),
    ("dq_transform", lambda d, p: dualquat.transform_point(d, p),
     "animlib.dualquat.transform_point"),
]


@pytest.mark.parametrize("name, fn, called", CALLS_THE_LIBRARY)
def test_an_answer_that_calls_the_library_fails_naming_it(name, fn, called):
    r = getattr(check, name)(fn)
    assert r.status == "failed", str(r)
    assert r.message == ("this exercise asks you to write it yourself: your function calls "
                         + called), r.message
    assert f"calls {called}" in str(r) and "write it yourself" in r._repr_html_()
    assert all(not s.passed for s in r.subtests)


def test_a_whole_forbidden_module():
    from animlib import compress

    def my_quantize_channel(x, lo, hi, bits):
        codes = compress.quantize_range(np.asarray(x, float)[:, None], bits, lo=lo,
                                        extent=hi - lo)
        return compress.dequantize_range(codes, bits, lo, hi - lo)[:, 0]

    r = check.quantize_channel(my_quantize_channel)
    assert r.status == "failed"
    assert "your function calls animlib.compress.quantize_range" in r.message


def test_a_forbidden_constant_is_found_in_the_students_code():
    def my_basis(t):
        return curves.HERMITE_MATRIX.T @ np.array([t**3, t**2, t, 1.0])

    r = check.hermite_basis(my_basis)
    assert r.status == "failed"
    assert r.message.endswith("your function uses animlib.curves.HERMITE_MATRIX")


# -- 2. the student's function IS the library function -----------------------------------------

@pytest.mark.parametrize("fn", [quat.mul, imported_mul, functools.partial(quat.mul),
                                quat.algebra.mul])
def test_the_library_function_itself_fails(fn):
    r = check.mul(fn)
    assert r.status == "failed"
    assert r.message == ("this exercise asks you to write it yourself: your function is "
                         "animlib.quaternion.mul")
    assert [s.name for s in r.subtests] == [s.name for s in check.mul.subtests]


def test_my_fn_equals_the_library():
    my_lbs = sk.lbs
    assert "your function is animlib.skinning.lbs" in check.lbs(my_lbs).message
    my_slerp = quat.slerp
    assert check.slerp(my_slerp).status == "failed"


# -- 3. right answers pass, also with the library's helpers the exercise allows ---------------

@pytest.mark.parametrize("name, fn", [
    ("mul", hamilton), ("slerp", slerp_with_helpers), ("lbs", lbs_by_hand),
    ("difference_pose", difference_with_helpers), ("dq_transform", dq_transform_with_helpers),
    ("hermite_on_interval", segment_with_basis),
])
def test_right_answers_pass_also_with_allowed_helpers(name, fn):
    r = getattr(check, name)(fn)
    assert r.status == "passed", str(r)


def test_the_library_calling_a_forbidden_function_internally_is_let_through():
    # dualquat.from_rotation_translation calls quat.mul itself: forbidding quat.mul does not
    # forbid the student to use it
    def my_rotate(q, v):
        d = dualquat.from_rotation_translation(q, np.zeros(3))
        return dualquat.transform_point(d, v)

    r = _core.run("rotate", my_rotate, quat.rotate, check.rotate.subtests,
                  forbid=("animlib.quaternion.mul",))
    assert r.status == "passed", str(r)
    r = _core.run("rotate", lambda q, v: quat.mul(quat.mul(q, np.r_[0.0, v]), quat.conj(q))[1:],
                  quat.rotate, check.rotate.subtests, forbid=("animlib.quaternion.mul",))
    assert r.status == "failed" and "calls animlib.quaternion.mul" in r.message


def test_forbid_nothing_lets_the_library_pass():
    r = _core.run("mul", quat.mul, quat.mul, check.mul.subtests, forbid=())
    assert r.status == "passed"


def test_catching_the_trap_does_not_help():
    def sneaky(p, q):
        try:
            return quat.mul(p, q)
        except Exception:  # noqa: BLE001 - the student swallows the trap's error
            return hamilton(p, q)

    r = check.mul(sneaky)
    assert r.status == "failed" and "calls animlib.quaternion.mul" in r.message


# -- 4. after the check the library is as it was ------------------------------------------------

def _library_intact():
    assert not _guard._live
    p, q = quat.from_axis_angle([0, 0, 1], 0.3), quat.from_axis_angle([1, 0, 0], 0.5)
    np.testing.assert_allclose(quat.mul(p, q), hamilton(p, q), atol=1e-12)
    assert quat.mul.__code__.co_name == "mul" and "args" not in quat.mul.__code__.co_varnames


def test_the_trap_is_gone_after_the_check():
    check.mul(lambda p, q: quat.mul(p, q))
    _library_intact()
    check.kb_tangents(lambda *a: curves.KochanekBartels(np.stack(a[:3])).outgoing[1])
    curves.KochanekBartels(np.eye(3)[:, :2])  # the constructor works again
    assert check.mul(hamilton).passed
    _library_intact()


def test_the_students_own_monkeypatch_is_untouched():
    good = quat.mul

    def wrong(p, q):
        return hamilton(q, p)

    try:
        quat.mul = wrong
        r = check.mul(lambda p, q: quat.mul(p, q))  # the library's mul, trapped, during it
        assert r.status == "failed" and "calls animlib.quaternion.mul" in r.message
        assert quat.mul is wrong                    # the student's assignment is left alone
        assert good.__code__.co_name == "mul"
    finally:
        quat.mul = good
    _library_intact()


# -- 5. KeyboardInterrupt, the time limit and threads still work --------------------------------

def test_keyboard_interrupt_goes_through_and_removes_the_traps():
    def interrupted(p, q):
        quat.normalize(p)
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        check.mul(interrupted)
    _library_intact()


def test_the_time_limit_with_traps_in_place():
    def spins(p, q):
        while True:
            pass

    r = _core.run("mul", spins, quat.mul, check.mul.subtests, time_limit=0.3)
    assert r.status == "error" and "did not return within 0.3 s" in r.message
    _library_intact()

    def spins_on_the_trap(p, q):
        while True:
            try:
                quat.mul(p, q)
            except Exception:  # noqa: BLE001, S110
                pass

    r = _core.run("mul", spins_on_the_trap, quat.mul, check.mul.subtests, time_limit=0.3)
    assert r.status == "failed" and "calls animlib.quaternion.mul" in r.message
    _library_intact()


def test_a_check_in_a_thread_traps_only_that_thread():
    out = {}

    def run():
        out["r"] = check.mul(lambda p, q: quat.mul(p, q))
        out["ok"] = check.mul(hamilton)

    t = threading.Thread(target=run)
    t.start()
    t.join(120)
    assert out["r"].status == "failed" and out["ok"].passed
    _library_intact()


# -- 6. every checker has decided what it forbids, and every name exists ------------------------

def test_every_checker_forbids_something_that_exists():
    with _guard.pristine():
        for name in check.available():
            c = check.registry[name]
            traps = _guard.Traps(c.forbid, c.reference)  # raises if a name does not exist
            if c.forbid is None:  # the default: the reference must be a library function
                assert _guard.public_name(c.reference), (
                    f"check.{name}: its reference is not a library function, so give "
                    "@checker(forbid=...) the functions the exercise asks to write (or ())")
                assert traps.names == [_guard.public_name(c.reference)]


def test_the_default_is_the_public_name_of_the_reference():
    assert _guard.public_name(quat.mul) == "animlib.quaternion.mul"
    assert _guard.public_name(curves.hermite_basis) == "animlib.curves.hermite_basis"
    assert _guard.public_name(lambda: 0) is None
    assert check.mul.forbid is None and check.pendulum_period.forbid == ()


def test_a_forbid_name_that_does_not_exist_is_an_error_card_not_a_crash():
    r = _core.run("mul", hamilton, quat.mul, check.mul.subtests, forbid=("animlib.no_such",))
    assert r.status == "error" and "cannot find animlib.no_such" in r.message
