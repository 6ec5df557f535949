"""Wrong answers a student might write for the new curve checkers (lessons 03-05).

Each checker must fail every wrong answer under the sub-test named here and pass
at least two right answers written differently.
"""
import numpy as np
import pytest

from animlib import check, curves


def _fails(result, name):
    assert not result.passed, result
    assert any(name in f for f in result.failed), (name, result.failed)


def _passes(result):
    assert result.passed, result


# -- hermite_midpoint ----------------------------------------------------------

MID_WRONG = {
    "ignores the tangents": (lambda p0, p1, m0, m1: (p0 + p1) / 2,
                             "different tangents"),
    "F3 sign slip: + (P'0 + P'1) / 8": (lambda p0, p1, m0, m1: (p0 + p1) / 2 + (m0 + m1) / 8,
                                        "equal tangents cancel"),
    "F2(1/2) taken as 1/4": (lambda p0, p1, m0, m1: (p0 + p1) / 2 + (m0 - m1) / 4,
                             "different tangents"),
    "swapped tangents": (lambda p0, p1, m0, m1: (p0 + p1) / 2 + (m1 - m0) / 8,
                         "different tangents"),
    "forgets P'1": (lambda p0, p1, m0, m1: (p0 + p1) / 2 + m0 / 8, "equal tangents cancel"),
    "divides by 6": (lambda p0, p1, m0, m1: (p0 + p1) / 2 + (m0 - m1) / 6,
                     "different tangents"),
}


@pytest.mark.parametrize("name", MID_WRONG)
def test_hermite_midpoint_wrong(name):
    fn, subtest = MID_WRONG[name]
    _fails(check.hermite_midpoint(fn), subtest)


def test_hermite_midpoint_right():
    _passes(check.hermite_midpoint(lambda p0, p1, m0, m1: (p0 + p1) / 2 + (m0 - m1) / 8))
    assert "calls animlib.curves.hermite_basis" in check.hermite_midpoint(  # lesson 03: without
        lambda p0, p1, m0, m1: curves.hermite_basis(0.5) @ np.stack([p0, p1, m0, m1])).message
    _passes(check.hermite_midpoint(
        lambda p0, p1, m0, m1: 0.5 * p0 + 0.5 * p1 + 0.125 * m0 - 0.125 * m1))


# -- hermite_on_interval -------------------------------------------------------

def _seg(p0, p1, m0, m1, u, k0=1.0, k1=1.0):
    F = curves.hermite_basis(u)
    return F[0] * p0 + F[1] * p1 + F[2] * k0 * m0 + F[3] * k1 * m1


INTERVAL_WRONG = {
    "the given bug: tangents not scaled": (
        lambda p0, p1, m0, m1, t0, t1, t: _seg(p0, p1, m0, m1, (t - t0) / (t1 - t0)),
        "interval length ≠ 1"),
    "divides the tangents by the length": (
        lambda p0, p1, m0, m1, t0, t1, t: _seg(p0, p1, m0, m1, (t - t0) / (t1 - t0),
                                               1 / (t1 - t0), 1 / (t1 - t0)),
        "interval length ≠ 1"),
    "u = t - t0, not normalised": (
        lambda p0, p1, m0, m1, t0, t1, t: _seg(p0, p1, m0, m1, t - t0, t1 - t0, t1 - t0),
        "ends"),
    "u = t / (t1 - t0), no offset": (
        lambda p0, p1, m0, m1, t0, t1, t: _seg(p0, p1, m0, m1, t / (t1 - t0), t1 - t0, t1 - t0),
        "shifted interval"),
    "scales only P'0": (
        lambda p0, p1, m0, m1, t0, t1, t: _seg(p0, p1, m0, m1, (t - t0) / (t1 - t0), t1 - t0),
        "interval length ≠ 1"),
    "scales by the length squared": (
        lambda p0, p1, m0, m1, t0, t1, t: _seg(p0, p1, m0, m1, (t - t0) / (t1 - t0),
                                               (t1 - t0) ** 2, (t1 - t0) ** 2),
        "interval length ≠ 1"),
}


@pytest.mark.parametrize("name", INTERVAL_WRONG)
def test_hermite_on_interval_wrong(name):
    fn, subtest = INTERVAL_WRONG[name]
    _fails(check.hermite_on_interval(fn), subtest)


def test_hermite_on_interval_right():
    def by_basis(p0, p1, m0, m1, t0, t1, t):
        h = t1 - t0
        return _seg(p0, p1, m0, m1, (t - t0) / h, h, h)

    def by_powers(p0, p1, m0, m1, t0, t1, t):
        h, u = t1 - t0, (t - t0) / (t1 - t0)
        a = 2 * p0 - 2 * p1 + h * (m0 + m1)
        b = -3 * p0 + 3 * p1 - h * (2 * m0 + m1)
        return ((a * u + b) * u + h * m0) * u + p0

    _passes(check.hermite_on_interval(by_basis))
    _passes(check.hermite_on_interval(by_powers))


# -- cr_tangents ---------------------------------------------------------------

def _cr_right(points, closed):
    p = np.asarray(points)
    if closed:
        return (np.roll(p, -1, axis=0) - np.roll(p, 1, axis=0)) / 2
    ext = np.concatenate([[2 * p[0] - p[1]], p, [2 * p[-1] - p[-2]]])
    return (ext[2:] - ext[:-2]) / 2


def _cr_loop(points, closed):
    p = np.asarray(points)
    n = len(p)
    out = np.empty_like(p)
    for i in range(n):
        if closed:
            out[i] = 0.5 * (p[(i + 1) % n] - p[i - 1])
        elif i == 0:
            out[i] = p[1] - p[0]
        elif i == n - 1:
            out[i] = p[-1] - p[-2]
        else:
            out[i] = 0.5 * (p[i + 1] - p[i - 1])
    return out


def _cr_ends(points, end_rule):
    p = np.asarray(points)
    v = _cr_right(p, False)
    v[0], v[-1] = end_rule(p)
    return v


CR_WRONG = {
    "no 1/2: the whole neighbours' chord": (lambda p, closed: 2 * _cr_right(p, closed),
                                            "open: interior keys"),
    "zero tangents at the ends": (
        lambda p, closed: _cr_right(p, True) if closed else _cr_ends(p, lambda q: (0 * q[0],
                                                                                   0 * q[0])),
        "open: end keys"),
    "half chord at the ends": (
        lambda p, closed: _cr_right(p, True) if closed else _cr_ends(
            p, lambda q: ((q[1] - q[0]) / 2, (q[-1] - q[-2]) / 2)),
        "open: end keys"),
    "closed treated as open": (lambda p, closed: _cr_right(p, False), "closed: the neighbours"),
    "np.roll the wrong way (sign slip)": (lambda p, closed: -_cr_right(p, closed),
                                          "open: interior keys"),
    "wraps an open curve too": (lambda p, closed: _cr_right(p, True), "open: end keys"),
}


@pytest.mark.parametrize("name", CR_WRONG)
def test_cr_tangents_wrong(name):
    fn, subtest = CR_WRONG[name]
    _fails(check.cr_tangents(fn), subtest)


def test_cr_tangents_right():
    _passes(check.cr_tangents(_cr_right))
    _passes(check.cr_tangents(_cr_loop))


# -- kb_nonuniform -------------------------------------------------------------

def _kb_uniform(p_prev, p, p_next, t, c, b):
    back, fwd = p - p_prev, p_next - p
    out = (1 - t) * ((1 + b) * (1 + c) * back + (1 - b) * (1 - c) * fwd) / 2
    inc = (1 - t) * ((1 + b) * (1 - c) * back + (1 - b) * (1 + c) * fwd) / 2
    return out, inc


def _kbn(scale_out, scale_in):
    def fn(p_prev, p, p_next, hb, ha, t, c, b):
        out, inc = _kb_uniform(p_prev, p, p_next, t, c, b)
        return np.array([out * scale_out(hb, ha), inc * scale_in(hb, ha)])
    return fn


KBN_WRONG = {
    "no correction (uniform tangents)": (_kbn(lambda hb, ha: 1, lambda hb, ha: 1),
                                         "uneven intervals, T = C = B = 0"),
    "factors swapped between in and out": (
        _kbn(lambda hb, ha: 2 * hb / (hb + ha), lambda hb, ha: 2 * ha / (hb + ha)),
        "uneven intervals, T = C = B = 0"),
    "missing the factor 2": (
        _kbn(lambda hb, ha: ha / (hb + ha), lambda hb, ha: hb / (hb + ha)),
        "equal intervals"),
    "per unit of time (divided by the interval)": (
        _kbn(lambda hb, ha: 2 / (hb + ha), lambda hb, ha: 2 / (hb + ha)), "equal intervals"),
    "ratio of the intervals": (_kbn(lambda hb, ha: ha / hb, lambda hb, ha: hb / ha),
                               "uneven intervals, T = C = B = 0"),
    "same factor on both tangents": (
        _kbn(lambda hb, ha: 2 * ha / (hb + ha), lambda hb, ha: 2 * ha / (hb + ha)),
        "uneven intervals, T = C = B = 0"),
}


@pytest.mark.parametrize("name", KBN_WRONG)
def test_kb_nonuniform_wrong(name):
    fn, subtest = KBN_WRONG[name]
    _fails(check.kb_nonuniform(fn), subtest)


def test_kb_nonuniform_wrong_bias_sign():
    def bias_flipped(p_prev, p, p_next, hb, ha, t, c, b):
        return _kbn(lambda hb, ha: 2 * ha / (hb + ha),
                    lambda hb, ha: 2 * hb / (hb + ha))(p_prev, p, p_next, hb, ha, t, c, -b)
    _fails(check.kb_nonuniform(bias_flipped), "uneven intervals with T, C, B")


def test_kb_nonuniform_right():
    _passes(check.kb_nonuniform(_kbn(lambda hb, ha: 2 * ha / (hb + ha),
                                     lambda hb, ha: 2 * hb / (hb + ha))))

    def per_time_then_back(p_prev, p, p_next, hb, ha, t, c, b):
        out, inc = _kb_uniform(p_prev, p, p_next, t, c, b)
        mean = (hb + ha) / 2            # velocity per unit time, times each interval
        return np.array([out / mean * ha, inc / mean * hb])

    _passes(check.kb_nonuniform(per_time_then_back))


# -- ease_in_out_speed ---------------------------------------------------------

EASE_WRONG = {
    "no units: 6u(1 - u)": (lambda u, L, d: 6 * u * (1 - u), "units"),
    "the position, not the speed": (lambda u, L, d: (3 * u**2 - 2 * u**3) * L / d, "at rest"),
    "forgets / duration": (lambda u, L, d: 6 * u * (1 - u) * L, "units"),
    "multiplies by the duration": (lambda u, L, d: 6 * u * (1 - u) * L * d, "units"),
    "3u(1 - u): a lost factor 2": (lambda u, L, d: 3 * u * (1 - u) * L / d, "half-way"),
    "ease_in's speed 2u": (lambda u, L, d: 2 * u * L / d, "at rest"),
    "sign slip: 6u(1 + u)": (lambda u, L, d: 6 * u * (1 + u) * L / d, "at rest"),
}


@pytest.mark.parametrize("name", EASE_WRONG)
def test_ease_in_out_speed_wrong(name):
    fn, subtest = EASE_WRONG[name]
    _fails(check.ease_in_out_speed(fn), subtest)


def test_ease_in_out_speed_right():
    _passes(check.ease_in_out_speed(lambda u, L, d: 6 * u * (1 - u) * L / d))
    _passes(check.ease_in_out_speed(lambda u, L, d: (6 * u - 6 * u**2) / d * L))
    _passes(check.ease_in_out_speed(
        lambda u, L, d: L / d * curves.hermite_basis(u, 1)[1]))


# -- arc_length_newton ---------------------------------------------------------

def _newton(s_of_t, speed, s, t0, t1, *, sign=1.0, divide=True, steps=60, bracket=True):
    L = s_of_t(t1)
    t = t0 + (t1 - t0) * s / L
    lo, hi = t0, t1
    for _ in range(steps):
        f = s_of_t(t) - s
        if abs(f) <= 1e-13 * L:
            break
        if bracket:
            lo, hi = (t, hi) if f < 0 else (lo, t)
        v = speed(t)
        step = f / v if divide else f
        t_new = t - sign * step
        if bracket and not lo < t_new < hi:
            t_new = (lo + hi) / 2
        t = t_new
    return float(t)


NEWTON_WRONG = {
    "proportional guess t = t0 + s/L (t1 - t0)": (
        lambda s_of_t, speed, s, t0, t1: t0 + (t1 - t0) * s / s_of_t(t1), "uneven speed"),
    "Newton with the sign slipped": (
        lambda *a: _newton(*a, sign=-1.0, bracket=False), "uneven speed"),
    "one Newton step only": (lambda *a: _newton(*a, steps=1, bracket=False), "uneven speed"),
    "no division by the speed": (lambda *a: _newton(*a, divide=False, steps=8, bracket=False),
                                 "uneven speed"),
    "multiplies by the speed": (
        lambda s_of_t, speed, s, t0, t1: _newton(
            s_of_t, lambda t: 1 / speed(t), s, t0, t1, bracket=False, steps=8),
        "uneven speed"),
    "plain Newton, no bracket, 5 steps": (lambda *a: _newton(*a, steps=5, bracket=False),
                                          "through a cusp"),
}


@pytest.mark.parametrize("name", NEWTON_WRONG)
def test_arc_length_newton_wrong(name):
    fn, subtest = NEWTON_WRONG[name]
    _fails(check.arc_length_newton(fn), subtest)


def test_arc_length_newton_right():
    _passes(check.arc_length_newton(_newton))

    def bisection(s_of_t, speed, s, t0, t1):
        lo, hi = t0, t1
        for _ in range(80):
            mid = (lo + hi) / 2
            lo, hi = (mid, hi) if s_of_t(mid) < s else (lo, mid)
        return (lo + hi) / 2

    _passes(check.arc_length_newton(bisection))
