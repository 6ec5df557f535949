"""Wrong answers a student might write for the checkers of lessons 01–02 (composed_angle,
lerp_half, quat_pow): each must fail under the named sub-test; right answers written
differently must pass."""
from __future__ import annotations

import numpy as np
import pytest

from animlib import check
from animlib import quaternion as quat


def _failed(result):
    return {s.name for s in result.subtests if not s.passed}


def _sub(result, start):
    names = [s.name for s in result.subtests if s.name.startswith(start)]
    assert len(names) == 1, (start, [s.name for s in result.subtests])
    return names[0]


def _assert_fails(checker, fn, subtest_start):
    r = checker(fn)
    assert r.status == "failed", (r.status, r.message)
    assert _sub(r, subtest_start) in _failed(r), str(r)


def _assert_passes(checker, fn):
    r = checker(fn)
    assert r.status == "passed", str(r)


# -- composed_angle: θ about x, then θ about y ---------------------------------------------------

def _c(theta):
    return np.cos(theta / 2)


COMPOSED_WRONG = {
    "angles add: 2θ": (lambda th: 2 * th, "interior"),
    "rotation vectors add: √2 θ": (lambda th: np.sqrt(2) * th, "interior"),
    "forgot the factor 2: arccos(cos²(θ/2))": (lambda th: np.arccos(_c(th) ** 2),
                                                "θ = 0 and small"),
    "forgot the half angle: 2 arccos(cos² θ)": (lambda th: 2 * np.arccos(np.cos(th) ** 2),
                                                 "θ = 0 and small"),
    "degrees instead of radians": (lambda th: np.degrees(2 * np.arccos(_c(th) ** 2)),
                                    "θ = 0 and small"),
    "w = cos² − sin² (dot product with the wrong sign)":
        (lambda th: 2 * np.arccos(np.clip(_c(th) ** 2 - np.sin(th / 2) ** 2, -1, 1)), "interior"),
    "forgot the cross product v1 × v2 (vector part (cs, cs, 0))":
        (lambda th: 2 * np.arctan2(np.sqrt(2) * _c(th) * np.sin(th / 2), _c(th) ** 2), "interior"),
}


@pytest.mark.parametrize("name", list(COMPOSED_WRONG))
def test_composed_angle_rejects(name):
    fn, sub = COMPOSED_WRONG[name]
    _assert_fails(check.composed_angle, fn, sub)


def _composed_by_product(theta):
    qx = quat.from_axis_angle([1.0, 0.0, 0.0], theta)
    qy = quat.from_axis_angle([0.0, 1.0, 0.0], theta)
    return float(quat.angle_between(quat.identity(), quat.mul(qy, qx)))


def _composed_by_atan2(theta):
    c, s = np.cos(theta / 2), np.sin(theta / 2)
    w, v = c * c, np.array([c * s, c * s, -s * s])
    return 2 * np.arctan2(np.linalg.norm(v), w)


@pytest.mark.parametrize("fn", [lambda th: 2 * np.arccos(np.cos(th / 2) ** 2),
                                _composed_by_atan2])
def test_composed_angle_accepts(fn):
    _assert_passes(check.composed_angle, fn)


def test_composed_angle_refuses_the_library():  # lesson 01: without quat.mul, ...
    assert check.composed_angle(_composed_by_product).status == "failed"


# -- lerp_half: norm and angle of lerp(q0, q1, 1/2) ----------------------------------------------

LERP_WRONG = {
    "quaternions θ apart (not θ/2): norm cos(θ/2)":
        (lambda th: np.array([np.cos(th / 2), th / 2]), "norm |lerp(½)| for large"),
    "lerp stays on the sphere: norm 1": (lambda th: np.array([1.0, th / 2]),
                                         "norm |lerp(½)| for small"),
    "squared norm": (lambda th: np.array([np.cos(th / 4) ** 2, th / 2]),
                     "norm |lerp(½)| for small"),
    "Taylor shortcut 1 − θ²/32": (lambda th: np.array([1 - th ** 2 / 32, th / 2]),
                                  "norm |lerp(½)| for large"),
    "half of the half angle: θ/4": (lambda th: np.array([np.cos(th / 4), th / 4]), "angle"),
    "angle in degrees": (lambda th: np.array([np.cos(th / 4), np.degrees(th) / 2]), "angle"),
    "angle read from the unnormalised w: 2 arccos(w)":
        (lambda th: np.array([np.cos(th / 4), 2 * np.arccos((1 + np.cos(th / 2)) / 2)]), "angle"),
}


@pytest.mark.parametrize("name", list(LERP_WRONG))
def test_lerp_half_rejects(name):
    fn, sub = LERP_WRONG[name]
    _assert_fails(check.lerp_half, fn, sub)


def _lerp_by_library(theta):
    q0 = quat.from_axis_angle([1.0, 1.0, 0.0], 0.4)
    q1 = quat.mul(quat.from_axis_angle([0.0, 1.0, 2.0], theta), q0)
    r = quat.lerp(q0, q1, 0.5)
    return np.array([quat.norm(r), quat.angle_between(q0, r)])


@pytest.mark.parametrize("fn", [lambda th: np.array([np.cos(th / 4), th / 2]),
                                lambda th: [np.sqrt((1 + np.cos(th / 2)) / 2), 0.5 * th],
                                _lerp_by_library])
def test_lerp_half_accepts(fn):
    _assert_passes(check.lerp_half, fn)


# -- quat_pow: q^t = exp(t log q) ----------------------------------------------------------------

def _parts(q):
    q = np.asarray(q, float)
    vn = np.linalg.norm(q[1:])
    axis = q[1:] / vn if vn > 0 else np.array([1.0, 0.0, 0.0])
    return q[0], vn, axis


def _pow_full_angle(q, t):           # uses the rotation angle 2α where the half angle α belongs
    w, vn, axis = _parts(q)
    a = 2 * np.arctan2(vn, w)
    return np.concatenate([[np.cos(t * a)], axis * np.sin(t * a)])


def _pow_nlerp(q, t):                 # right at t = 0, 1/2, 1 only
    r = (1 - t) * np.array([1.0, 0, 0, 0]) + t * np.asarray(q)
    return r / np.linalg.norm(r)


def _pow_no_guard(q, t):              # 0/0 at q = 1
    q = np.asarray(q, float)
    vn = np.linalg.norm(q[1:])
    a = np.arctan2(vn, q[0])
    return np.concatenate([[np.cos(t * a)], q[1:] / vn * np.sin(t * a)])


def _pow_abs_w(q, t):                 # arccos(|w|): flips to -q, the shortest path
    q = np.asarray(q, float)
    if q[0] < 0:
        q = -q
    w, vn, axis = _parts(q)
    a = np.arccos(np.clip(w, -1, 1))
    return np.concatenate([[np.cos(t * a)], axis * np.sin(t * a)])


def _pow_forgot_sine(q, t):           # exp of t log q taken as (cos tα, t v)
    w, vn, axis = _parts(q)
    a = np.arctan2(vn, w)
    return np.concatenate([[np.cos(t * a)], t * np.asarray(q)[1:]])


def _pow_unnormalised_axis(q, t):     # scales v instead of the unit axis
    w, vn, axis = _parts(q)
    a = np.arctan2(vn, w)
    return np.concatenate([[np.cos(t * a)], np.asarray(q)[1:] * np.sin(t * a)])


POW_WRONG = {
    "rotation angle instead of the half angle": (_pow_full_angle, "fractional"),
    "normalised blend of 1 and q": (_pow_nlerp, "fractional"),
    "no guard for q = 1": (_pow_no_guard, "q = 1"),
    "arccos(|w|) flips w < 0": (_pow_abs_w, "w < 0"),
    "forgot the sine": (_pow_forgot_sine, "fractional"),
    "vector part not normalised": (_pow_unnormalised_axis, "fractional"),
}


@pytest.mark.parametrize("name", list(POW_WRONG))
def test_quat_pow_rejects(name):
    fn, sub = POW_WRONG[name]
    _assert_fails(check.quat_pow, fn, sub)


def _pow_trig(q, t):
    q = np.asarray(q, float)
    vn = np.linalg.norm(q[1:])
    a = np.arctan2(vn, q[0])
    scale = t if vn < 1e-12 else np.sin(t * a) / vn
    return np.concatenate([[np.cos(t * a)], q[1:] * scale])


def _pow_sinc(q, t):
    q = np.asarray(q, float)
    a = np.arccos(np.clip(q[0], -1.0, 1.0))
    s = np.sinc(a / np.pi)                       # sin(a)/a, exact at 0
    return np.concatenate([[np.cos(t * a)], q[1:] / s * t * np.sinc(t * a / np.pi)])


@pytest.mark.parametrize("fn", [_pow_trig, _pow_sinc])
def test_quat_pow_accepts(fn):
    _assert_passes(check.quat_pow, fn)


def test_quat_pow_refuses_exp_and_log():  # lesson 02: without quat.exp, quat.log, quat.slerp
    r = check.quat_pow(lambda q, t: quat.exp(t * quat.log(q)))
    assert r.status == "failed" and "calls animlib.quaternion.log" in r.message


def test_not_attempted():
    def stub(*args):
        raise NotImplementedError("write your solution here")
    for c in (check.composed_angle, check.lerp_half, check.quat_pow):
        assert c(stub).status == "not attempted"


def test_enough_wrong_and_right_answers():
    for wrong, right in ((COMPOSED_WRONG, test_composed_angle_accepts),
                         (LERP_WRONG, test_lerp_half_accepts), (POW_WRONG, test_quat_pow_accepts)):
        n_right = len(right.pytestmark[0].args[1])
        assert len(wrong) >= 5 and n_right >= 2


# -- lesson 02, exercise 3: the SLERP typed from the formula has two bugs, check.slerp names both --

def _slerp_from_the_formula(p, q, t):
    omega = np.arccos(np.dot(p, q))
    return (np.sin((1 - t) * omega) * p + np.sin(t * omega) * q) / np.sin(omega)


def _slerp_only_short(p, q, t):
    return _slerp_from_the_formula(p, -q if np.dot(p, q) < 0 else q, t)


def _slerp_only_guarded(p, q, t):
    omega = np.arccos(np.clip(np.dot(p, q), -1.0, 1.0))
    if omega < 1e-9:
        return (1 - t) * p + t * q
    return (np.sin((1 - t) * omega) * p + np.sin(t * omega) * q) / np.sin(omega)


def test_lesson02_broken_slerp_fails_under_both_names():
    r = check.slerp(_slerp_from_the_formula)
    assert r.status in ("failed", "error")
    failed = _failed(r)
    assert _sub(r, "shortest path") in failed and _sub(r, "equal") in failed, str(r)
    assert _sub(r, "equal") in _failed(check.slerp(_slerp_only_short))
    r = check.slerp(_slerp_only_guarded)
    assert r.status == "failed" and _failed(r) == {_sub(r, "shortest path")}, str(r)
