"""Tests for animlib.curves: Hermite, Catmull-Rom, Kochanek-Bartels, arc length, rotation keys."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.integrate import quad

import _strategies as S
from animlib import curves
from animlib import quaternion as quat
from animlib.testing import assert_same_rotation

RNG = np.random.default_rng(20261213)
EPS = 1e-7


def random_points(n=6, dim=2, seed=0):
    return np.random.default_rng(seed).normal(size=(n, dim))


def one_sided(curve, t, derivative):
    """Derivative just before and just after parameter ``t`` (extrapolated to ``t``)."""
    a = curve.evaluate(t - EPS, derivative)
    b = curve.evaluate(t + EPS, derivative)
    return a, b


def exact_length(curve, a=None, b=None):
    """Arc length by scipy's adaptive quad, segment by segment (independent of the library)."""
    g = curve.grid
    a = g[0] if a is None else a
    b = g[-1] if b is None else b
    knots = np.concatenate([[a], g[(g > a) & (g < b)], [b]])

    def speed(t):
        return float(np.linalg.norm(np.atleast_1d(curve.evaluate(t, 1))))

    return sum(quad(speed, lo, hi, epsabs=1e-14, epsrel=1e-13, limit=200)[0]
               for lo, hi in zip(knots[:-1], knots[1:], strict=True))


# --------------------------------------------------------------------------- Hermite basis

def test_hermite_basis_lecture_polynomials():
    t = np.linspace(0, 1, 11)
    f = curves.hermite_basis(t)
    assert f.shape == (11, 4)
    np.testing.assert_allclose(f[:, 0], 2 * t**3 - 3 * t**2 + 1)
    np.testing.assert_allclose(f[:, 1], -2 * t**3 + 3 * t**2)
    np.testing.assert_allclose(f[:, 2], t**3 - 2 * t**2 + t)
    np.testing.assert_allclose(f[:, 3], t**3 - t**2)
    np.testing.assert_allclose(f[:, 0] + f[:, 1], 1.0)  # partition of unity for the points


def test_hermite_basis_end_conditions():
    # value / slope at 0 and 1 select exactly one of P0, P1, P'0, P'1
    np.testing.assert_array_equal(curves.hermite_basis(0.0), [1, 0, 0, 0])
    np.testing.assert_array_equal(curves.hermite_basis(1.0), [0, 1, 0, 0])
    np.testing.assert_array_equal(curves.hermite_basis(0.0, 1), [0, 0, 1, 0])
    np.testing.assert_array_equal(curves.hermite_basis(1.0, 1), [0, 0, 0, 1])


def test_hermite_matrix_matches_basis():
    t = np.linspace(-0.5, 1.5, 9)
    powers = np.stack([t**3, t**2, t, np.ones_like(t)], axis=-1)
    np.testing.assert_allclose(powers @ curves.HERMITE_MATRIX.T, curves.hermite_basis(t),
                               atol=1e-14)


@given(st.floats(-2, 3), st.integers(0, 2))
def test_hermite_basis_derivatives_by_finite_differences(t, d):
    h = 1e-6
    fd = (curves.hermite_basis(t + h, d) - curves.hermite_basis(t - h, d)) / (2 * h)
    np.testing.assert_allclose(curves.hermite_basis(t, d + 1), fd, atol=1e-6 * (1 + abs(t)) ** 3)


def test_hermite_basis_bad_derivative():
    with pytest.raises(ValueError, match="derivative"):
        curves.hermite_basis(0.5, 4)
    with pytest.raises(ValueError, match="t: non-finite"):
        curves.hermite_basis([0.0, np.nan])


# --------------------------------------------------------------------------- Hermite curve

@pytest.mark.parametrize("grid", [None, [0.0, 0.5, 2.0, 2.25, 4.0]])
def test_hermite_interpolates_points_and_tangents(grid):
    p, m = random_points(5, 3, 1), random_points(5, 3, 2)
    c = curves.Hermite(p, m, grid=grid)
    g = c.grid
    np.testing.assert_allclose(c.evaluate(g), p, atol=1e-13)
    np.testing.assert_allclose(c.evaluate(g, 1), m, atol=1e-12)
    a, b = one_sided(c, g[1:-1], 1)
    np.testing.assert_allclose(a, b, atol=1e-5)           # C¹ at the keys


def test_hermite_single_segment_is_lecture_formula():
    p0, p1, m0, m1 = np.array([[0, 0], [2, 1], [1, 3], [0, -2.0]])
    t = np.linspace(0, 1, 7)
    f = curves.hermite_basis(t)
    expected = f @ np.array([p0, p1, m0, m1])
    c = curves.Hermite([p0, p1], [m0, m1])
    np.testing.assert_allclose(c.evaluate(t), expected, atol=1e-14)


def test_hermite_second_derivative_by_finite_differences():
    c = curves.Hermite(random_points(4, 2, 3), random_points(4, 2, 4), grid=[0, 1, 3, 3.5])
    t = np.array([0.3, 1.7, 3.2])
    h = 1e-5
    fd = (c.evaluate(t + h, 1) - c.evaluate(t - h, 1)) / (2 * h)
    np.testing.assert_allclose(c.evaluate(t, 2), fd, atol=1e-6)


def test_hermite_corner_with_incoming_tangents():
    p = random_points(3, 2, 5)
    out = np.array([[1.0, 0], [0, 1], [1, 1]])
    inc = np.array([[0.0, 0], [1, 0], [1, 1]])
    c = curves.Hermite(p, out, incoming=inc)
    a, b = one_sided(c, 1.0, 1)
    np.testing.assert_allclose(a, inc[1], atol=1e-5)
    np.testing.assert_allclose(b, out[1], atol=1e-5)


def test_scalar_keys_give_scalar_values():
    c = curves.CatmullRom([0.0, 1.0, 4.0, 9.0])
    assert c.evaluate(1.5).shape == ()
    assert c.evaluate(np.zeros((2, 3))).shape == (2, 3)
    np.testing.assert_allclose(c.evaluate(c.grid), [0, 1, 4, 9])


def test_hermite_bad_input():
    with pytest.raises(ValueError, match="at least 2"):
        curves.Hermite([[0, 0]], [[1, 1]])
    with pytest.raises(ValueError, match="tangents: expected shape"):
        curves.Hermite([[0, 0], [1, 1]], [[1, 1, 1], [0, 0, 0]])
    with pytest.raises(ValueError, match="grid: must be strictly increasing; grid\\[1\\]"):
        curves.Hermite([[0, 0], [1, 1], [2, 0]], np.zeros((3, 2)), grid=[0, 1, 1])
    with pytest.raises(ValueError, match="points: non-finite"):
        curves.Hermite([[0, 0], [np.inf, 1]], np.zeros((2, 2)))


def test_t_outside_range_raises_and_tiny_overshoot_clamps():
    c = curves.CatmullRom(random_points(4, 2))
    with pytest.raises(ValueError, match="t: value 3.5 .* outside"):
        c.evaluate([0.0, 3.5])
    with pytest.raises(ValueError, match="outside"):
        c.evaluate(-0.01)
    np.testing.assert_allclose(c.evaluate(3.0 + 1e-14), c.evaluate(3.0))
    with pytest.raises(ValueError, match="derivative"):
        c.evaluate(0.5, 3)


# --------------------------------------------------------------------------- Catmull-Rom

@pytest.mark.parametrize("alpha", [0.0, 0.5, 1.0])
@pytest.mark.parametrize("closed", [False, True])
def test_catmull_rom_interpolates_and_is_c1(alpha, closed):
    p = random_points(7, 3, 6)
    c = curves.CatmullRom(p, closed=closed, alpha=alpha)
    g = c.grid
    assert len(g) == len(p) + closed
    keys = np.concatenate([p, p[:1]]) if closed else p
    np.testing.assert_allclose(c.evaluate(g), keys, atol=1e-12)
    a, b = one_sided(c, g[1:-1], 1)
    np.testing.assert_allclose(a, b, atol=1e-5 * np.abs(a).max())


def test_catmull_rom_tangent_is_half_the_neighbour_chord():
    p = random_points(5, 2, 7)
    c = curves.CatmullRom(p)
    np.testing.assert_allclose(c.evaluate(c.grid[1:-1], 1), (p[2:] - p[:-2]) / 2, atol=1e-12)
    # default ends: reflected extra points, tangent = first / last chord
    np.testing.assert_allclose(c.evaluate(0.0, 1), p[1] - p[0], atol=1e-12)
    np.testing.assert_allclose(c.evaluate(4.0, 1), p[-1] - p[-2], atol=1e-12)


def test_catmull_rom_user_end_points():
    p = random_points(4, 2, 8)
    e = np.array([[5.0, 5.0], [-3.0, 2.0]])
    c = curves.CatmullRom(p, end_points=e)
    np.testing.assert_allclose(c.evaluate(0.0, 1), (p[1] - e[0]) / 2, atol=1e-12)
    np.testing.assert_allclose(c.evaluate(3.0, 1), (e[1] - p[-2]) / 2, atol=1e-12)
    with pytest.raises(ValueError, match="end_points: expected shape \\(2, 2\\)"):
        curves.CatmullRom(p, end_points=[[0, 0, 0], [1, 1, 1]])
    with pytest.raises(ValueError, match="end_points: only for open"):
        curves.CatmullRom(p, closed=True, end_points=e)


def test_closed_curve_closes_smoothly():
    p = random_points(5, 2, 9)
    for c in (curves.CatmullRom(p, closed=True, alpha=0.5),
              curves.KochanekBartels(p, tension=0.2, continuity=0.0, bias=-0.3, closed=True)):
        g0, g1 = c.grid[0], c.grid[-1]
        np.testing.assert_allclose(c.evaluate(g0), c.evaluate(g1), atol=1e-12)
        np.testing.assert_allclose(c.evaluate(g0, 1), c.evaluate(g1, 1), atol=1e-12)


@pytest.mark.parametrize("alpha", [0.0, 0.5, 1.0])
def test_catmull_rom_matches_splines_library(alpha):
    splines = pytest.importorskip("splines")
    p = random_points(6, 2, 10)
    ref = splines.CatmullRom(p, alpha=alpha or None, endconditions="closed")
    ours = curves.CatmullRom(p, closed=True, alpha=alpha)
    np.testing.assert_allclose(np.asarray(ref.grid, float), ours.grid, atol=1e-12)
    t = np.linspace(0, ours.grid[-1], 101)
    np.testing.assert_allclose(ours.evaluate(t), ref.evaluate(t), atol=1e-12)
    np.testing.assert_allclose(ours.evaluate(t, 1), ref.evaluate(t, 1), atol=1e-11)


def test_centripetal_has_no_cusp_where_uniform_does():
    # Two close points between far ones: the uniform segment forms a loop, whose
    # speed dips towards zero; centripetal stays fast and simple [YSK11].
    p = np.array([[0.0, 0.0], [1.0, 3.0], [1.1, 3.0], [2.0, 0.0]])
    uni = curves.CatmullRom(p, alpha=0.0)
    cen = curves.CatmullRom(p, alpha=0.5)

    def self_intersects(c):
        q = c.evaluate(np.linspace(c.grid[1], c.grid[2], 400))
        a, b = q[:-1], q[1:]
        d = b - a
        for i in range(len(a) - 2):  # test helper, not library code
            e = a[i + 2:] - a[i]
            f = b[i + 2:] - a[i]
            s1 = np.sign(d[i, 0] * e[:, 1] - d[i, 1] * e[:, 0])
            s2 = np.sign(d[i, 0] * f[:, 1] - d[i, 1] * f[:, 0])
            g = a[i] - a[i + 2:]
            h = b[i] - a[i + 2:]
            s3 = np.sign(d[i + 2:, 0] * g[:, 1] - d[i + 2:, 1] * g[:, 0])
            s4 = np.sign(d[i + 2:, 0] * h[:, 1] - d[i + 2:, 1] * h[:, 0])
            if np.any((s1 * s2 < 0) & (s3 * s4 < 0)):
                return True
        return False

    assert self_intersects(uni)
    assert not self_intersects(cen)


def test_catmull_rom_bad_input():
    with pytest.raises(ValueError, match="consecutive points 1 and 2 are equal"):
        curves.CatmullRom([[0, 0], [1, 0], [1, 0], [2, 1]], alpha=0.5)
    curves.CatmullRom([[0, 0], [1, 0], [1, 0], [2, 1]], alpha=0.0)  # uniform is fine
    with pytest.raises(ValueError, match="last point equals the first"):
        curves.CatmullRom([[0, 0], [1, 0], [1, 1], [0, 0]], closed=True, alpha=0.5)
    with pytest.raises(ValueError, match="at least 3"):
        curves.CatmullRom([[0, 0], [1, 0]], closed=True)
    with pytest.raises(ValueError, match="alpha"):
        curves.CatmullRom([[0, 0], [1, 0]], alpha=2.0)
    with pytest.raises(ValueError, match="points: expected shape"):
        curves.CatmullRom(np.zeros((3, 2, 2)))


# --------------------------------------------------------------------------- Kochanek-Bartels

@pytest.mark.parametrize("closed", [False, True])
def test_kb_zero_tcb_is_catmull_rom(closed):
    p = random_points(6, 3, 11)
    kb = curves.KochanekBartels(p, tension=0, continuity=0, bias=0, closed=closed)
    cr = curves.CatmullRom(p, closed=closed)
    t = np.linspace(0, cr.grid[-1], 97)
    for d in (0, 1, 2):
        np.testing.assert_allclose(kb.evaluate(t, d), cr.evaluate(t, d), atol=1e-12)


def test_kb_lecture_formulas_per_key():
    p = random_points(5, 2, 12)
    T = np.array([0.1, -0.5, 0.3, 0.9, 0.0])
    C = np.array([0.0, 0.4, -0.7, 0.2, 0.0])
    B = np.array([0.2, 0.0, 0.6, -0.9, 0.0])
    kb = curves.KochanekBartels(p, tension=T, continuity=C, bias=B)
    i = np.arange(1, 4)
    back, fwd = p[i] - p[i - 1], p[i + 1] - p[i]
    t_, c_, b_ = T[i, None], C[i, None], B[i, None]
    d_out = (1 - t_) * (1 + b_) * (1 + c_) / 2 * back + (1 - t_) * (1 - b_) * (1 - c_) / 2 * fwd
    d_in = (1 - t_) * (1 + b_) * (1 - c_) / 2 * back + (1 - t_) * (1 - b_) * (1 + c_) / 2 * fwd
    before, after = one_sided(kb, i.astype(float), 1)
    np.testing.assert_allclose(after, d_out, atol=1e-5)
    np.testing.assert_allclose(before, d_in, atol=1e-5)
    np.testing.assert_allclose(kb.evaluate(kb.grid), p, atol=1e-12)


def test_kb_continuity_breaks_c1_only_where_nonzero():
    p = random_points(5, 2, 13)
    kb = curves.KochanekBartels(p, continuity=[0, 0, 0.8, 0, 0])
    before, after = one_sided(kb, np.array([1.0, 2.0, 3.0]), 1)
    jump = np.linalg.norm(after - before, axis=-1)
    assert jump[0] < 1e-5 and jump[2] < 1e-5
    assert jump[1] > 0.1


@settings(max_examples=30, deadline=None)
@given(S.points(4, 2), st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1))
def test_kb_derivative_jump_is_continuity_times_chord_difference(p, t, c, b):
    # out - in = (1-T)/2 [(1+B)·2C·back - (1-B)·2C·fwd]: zero exactly when C = 0 (or T = 1)
    kb = curves.KochanekBartels(p, tension=t, continuity=c, bias=b)
    back, fwd = p[1:3] - p[0:2], p[2:4] - p[1:3]
    expected = (1 - t) * c * ((1 + b) * back - (1 - b) * fwd)
    before, after = one_sided(kb, np.array([1.0, 2.0]), 1)
    np.testing.assert_allclose(after - before, expected, atol=1e-5)
    smooth = curves.KochanekBartels(p, tension=t, continuity=0.0, bias=b)
    before, after = one_sided(smooth, np.array([1.0, 2.0]), 1)
    np.testing.assert_allclose(after, before, atol=1e-5)
    np.testing.assert_allclose(kb.evaluate(kb.grid), p, atol=1e-12)


def test_kb_tension_one_stops_at_key():
    p = random_points(4, 2, 14)
    kb = curves.KochanekBartels(p, tension=[0, 1, 0, 0])
    np.testing.assert_allclose(kb.evaluate(1.0, 1), 0.0, atol=1e-12)


def test_kb_nonuniform_grid_keeps_speed_continuous():
    p = random_points(5, 2, 15)
    kb = curves.KochanekBartels(p, tension=0.2, continuity=0.0, bias=0.3,
                                grid=[0, 0.5, 2.0, 2.4, 5.0])
    a, b = one_sided(kb, kb.grid[1:-1], 1)
    np.testing.assert_allclose(a, b, atol=1e-5 * np.abs(a).max())
    np.testing.assert_allclose(kb.evaluate(kb.grid), p, atol=1e-12)


def test_kb_matches_splines_library_closed():
    splines = pytest.importorskip("splines")
    p = random_points(6, 2, 16)
    ref = splines.KochanekBartels(p, tcb=(0.3, -0.4, 0.2), endconditions="closed")
    ours = curves.KochanekBartels(p, tension=0.3, continuity=-0.4, bias=0.2, closed=True)
    t = np.linspace(0, ours.grid[-1], 101)
    np.testing.assert_allclose(ours.evaluate(t), ref.evaluate(t), atol=1e-12)


def test_kb_bad_input():
    p = random_points(4, 2)
    with pytest.raises(ValueError, match="tension: must lie in \\[-1, 1\\]; tension\\[2\\]"):
        curves.KochanekBartels(p, tension=[0, 0, 1.5, 0])
    with pytest.raises(ValueError, match="bias: must lie"):
        curves.KochanekBartels(p, bias=-1.01)
    with pytest.raises(ValueError, match="continuity: expected a scalar or one value per key"):
        curves.KochanekBartels(p, continuity=[0, 0])
    with pytest.raises(ValueError, match="grid: expected shape \\(5,\\)"):
        curves.KochanekBartels(p, closed=True, grid=[0, 1, 2, 3])


# --------------------------------------------------------------------------- arc length

TOL = 1e-10


@pytest.fixture(scope="module")
def spiral():
    p = random_points(8, 3, 17)
    c = curves.CatmullRom(p, alpha=0.5)
    return c, curves.by_arc_length(c)


def test_length_matches_adaptive_quadrature(spiral):
    c, arc = spiral
    assert arc.length == pytest.approx(exact_length(c), rel=1e-11)


def test_parameter_inverts_arc_length(spiral):
    c, arc = spiral
    s = RNG.uniform(0, arc.length, 5000)
    t = arc.parameter(s)
    assert np.abs(arc.arc_length(t) - s).max() <= TOL * arc.length
    # and against the independent quadrature on a few samples
    for si, ti in zip(s[:5], t[:5], strict=True):
        assert abs(exact_length(c, c.grid[0], ti) - si) <= 2 * TOL * arc.length
    tt = RNG.uniform(c.grid[0], c.grid[-1], 1000)
    np.testing.assert_allclose(arc.parameter(arc.arc_length(tt)), tt, atol=1e-8)


def test_arc_length_monotone_and_additive(spiral):
    c, arc = spiral
    s = arc.arc_length(np.linspace(c.grid[0], c.grid[-1], 2001))
    assert np.all(np.diff(s) > 0)
    # additive: the sum of the segments' lengths, each reparametrised on its own
    g = c.grid
    parts = []
    for i in range(len(g) - 1):  # a handful of segments, test code
        seg = curves.Hermite(c.evaluate(g[i:i + 2]), c.evaluate(g[i:i + 2], 1), grid=g[i:i + 2])
        parts.append(curves.by_arc_length(seg).length)
    assert sum(parts) == pytest.approx(arc.length, rel=1e-11)
    np.testing.assert_allclose(arc.grid, np.concatenate([[0], np.cumsum(parts)]), rtol=1e-11)


def test_unit_speed_and_curvature(spiral):
    c, arc = spiral
    s = np.linspace(0, arc.length, 301)
    np.testing.assert_allclose(np.linalg.norm(arc.evaluate(s, 1), axis=-1), 1.0, atol=1e-12)
    # second derivative ⟂ tangent, and matches finite differences of the tangent
    t1, t2 = arc.evaluate(s[1:-1], 1), arc.evaluate(s[1:-1], 2)
    np.testing.assert_allclose(np.sum(t1 * t2, axis=-1), 0.0, atol=1e-9)
    h = 1e-5
    fd = (arc.evaluate(s[1:-1] + h, 1) - arc.evaluate(s[1:-1] - h, 1)) / (2 * h)
    np.testing.assert_allclose(t2, fd, atol=1e-4 * (1 + np.abs(fd).max()))


def test_cusp_is_handled_to_the_same_accuracy():
    # Q(u) = ((u-1/2)², (u-1/2)³): semicubical cusp, speed 0 at u = 1/2
    p = np.array([[0.25, -0.125], [0.25, 0.125]])
    m = np.array([[-1.0, 0.75], [1.0, 0.75]])
    c = curves.Hermite(p, m)
    np.testing.assert_allclose(c.evaluate(0.5, 1), 0.0, atol=1e-15)
    arc = curves.by_arc_length(c)

    def speed(u):
        return float(np.hypot(2 * (u - 0.5), 3 * (u - 0.5) ** 2))

    exact = quad(speed, 0, 0.5, epsabs=1e-15)[0] + quad(speed, 0.5, 1, epsabs=1e-15)[0]
    assert abs(arc.length - exact) <= TOL * exact
    s = np.linspace(0, arc.length, 1001)
    t = arc.parameter(s)
    assert np.abs(arc.arc_length(t) - s).max() <= TOL * arc.length
    np.testing.assert_allclose(arc.parameter(arc.length / 2), 0.5, atol=1e-9)
    assert np.all(np.isfinite(arc.evaluate(s, 1))) and np.all(np.isfinite(arc.evaluate(s, 2)))


def test_reversal_on_a_line_keeps_the_table_small():
    # collinear keys with uneven spacing: the uniform curve runs back on itself, the
    # speed is zero at u = 1/6 (not a dyadic point) and at u = 1/2 of the first segment
    c = curves.CatmullRom([[0.0, 0.0], [0.3, 0.1], [3.0, 1.0], [3.2, 1.4], [1.0, 3.0]])
    np.testing.assert_allclose(c.evaluate([1 / 6, 0.5], 1), 0.0, atol=1e-14)
    arc = curves.by_arc_length(c)
    assert arc.table_size < 1000
    assert arc.length == pytest.approx(exact_length(c), rel=1e-11)
    s = np.linspace(0, arc.length, 10001)
    assert np.abs(arc.arc_length(arc.parameter(s)) - s).max() <= TOL * arc.length


@settings(max_examples=25, deadline=None)
@given(st.integers(2, 7).flatmap(lambda n: S.points(n, 2)), st.sampled_from([0.0, 0.5, 1.0]),
       arrays(np.float64, 50, elements=S.unit_t))
def test_reparametrisation_accuracy_property(p, alpha, frac):
    p = p * np.array([1.0, 0.1])                  # flat curves: speed varies a lot
    c = curves.CatmullRom(p, alpha=alpha)
    arc = curves.by_arc_length(c)
    s = np.concatenate([frac * arc.length, [0.0, arc.length]])
    err = np.abs(arc.arc_length(arc.parameter(s)) - s).max()
    assert err <= TOL * arc.length


def test_sample_equal_arc_length():
    c = curves.KochanekBartels(random_points(5, 2, 18), tension=0.5)
    arc = curves.by_arc_length(c)
    pts = arc.sample(21)
    assert pts.shape == (21, 2)
    np.testing.assert_allclose(pts[[0, -1]], c.evaluate(c.grid[[0, -1]]), atol=1e-12)
    t = arc.parameter(np.linspace(0, arc.length, 21))
    np.testing.assert_allclose(c.evaluate(t), pts)
    lengths = [exact_length(c, a, b) for a, b in zip(t[:-1], t[1:], strict=True)]
    np.testing.assert_allclose(lengths, arc.length / 20, rtol=1e-9)
    with pytest.raises(ValueError, match="n: need at least 2"):
        arc.sample(1)


def test_motion_along_with_speed_profiles():
    c = curves.CatmullRom(random_points(4, 2, 19))
    arc = curves.by_arc_length(c)
    times = np.linspace(-1.0, 5.0, 13)
    for ease in (None, curves.ease_in, curves.ease_out, curves.ease_in_out):
        x = arc.along(times, 4.0, ease)
        np.testing.assert_allclose(x[0], c.evaluate(0.0))     # waits at the start
        np.testing.assert_allclose(x[-1], c.evaluate(3.0))    # and at the end
    # constant speed: equal times, equal distances along the curve
    x = arc.along(np.linspace(0, 4, 5), 4.0)
    np.testing.assert_allclose(x, arc.evaluate(np.linspace(0, arc.length, 5)))
    # ease in/out: half the time, half the way; ease in: a quarter of the way
    half = arc.along(2.0, 4.0, curves.ease_in_out)
    np.testing.assert_allclose(half, arc.evaluate(arc.length / 2))
    np.testing.assert_allclose(arc.along(2.0, 4.0, curves.ease_in), arc.evaluate(arc.length / 4))
    u = np.linspace(0, 1, 101)
    for ease in (curves.ease_in, curves.ease_out, curves.ease_in_out):
        assert ease(0.0) == 0 and ease(1.0) == 1 and np.all(np.diff(ease(u)) >= 0)
    with pytest.raises(ValueError, match="duration"):
        arc.along(1.0, 0.0)
    with pytest.raises(ValueError, match="ease: must map"):
        arc.along(1.5, 2.0, lambda u: 2 * u)


def test_arc_length_bad_input():
    with pytest.raises(ValueError, match="zero length"):
        curves.by_arc_length(curves.CatmullRom([[1.0, 1.0], [1.0, 1.0], [1.0, 1.0]]))
    arc = curves.by_arc_length(curves.CatmullRom([[0.0, 0.0], [1.0, 0.0]]))
    assert arc.length == pytest.approx(1.0, rel=1e-14)
    with pytest.raises(ValueError, match="s: value 1.5"):
        arc.parameter([0.5, 1.5])
    with pytest.raises(ValueError, match="t: value"):
        arc.arc_length(-1.0)
    with pytest.raises(ValueError, match="curve: expected an object"):
        curves.by_arc_length(np.zeros(3))
    with pytest.raises(ValueError, match="tol"):
        curves.by_arc_length(curves.CatmullRom([[0.0, 0.0], [1.0, 0.0]]), tol=0.0)


def test_arc_length_on_a_generic_protocol_curve():
    class Circle:
        grid = np.array([0.0, np.pi, 2 * np.pi])

        def evaluate(self, t, derivative=0):
            t = np.asarray(t, float)
            if derivative == 0:
                return np.stack([np.cos(t), np.sin(t)], -1)
            if derivative == 1:
                return np.stack([-np.sin(t), np.cos(t)], -1)
            return np.stack([-np.cos(t), -np.sin(t)], -1)

    arc = curves.by_arc_length(Circle())
    assert arc.length == pytest.approx(2 * np.pi, rel=1e-12)
    np.testing.assert_allclose(arc.parameter([1.0, 4.0]), [1.0, 4.0], atol=1e-10)


# --------------------------------------------------------------------------- rotation keys

def axis_keys(n, step, axis=(0.0, 0.0, 1.0)):
    a = np.broadcast_to(np.asarray(axis, float), (n, 3))
    return quat.from_axis_angle(a, step * np.arange(n))


@settings(max_examples=20, deadline=None)
@given(S.unit_quats(6), st.sampled_from([curves.SlerpCurve, curves.QuaternionKochanekBartels]))
def test_rotation_curves_interpolate_keys_with_unit_norm(q, cls):
    c = cls(q)
    assert_same_rotation(c.evaluate(c.grid), q)
    r = c.evaluate(np.linspace(0, 5, 101))
    np.testing.assert_allclose(np.linalg.norm(r, axis=-1), 1.0, atol=1e-12)


@pytest.mark.parametrize("cls", [curves.SlerpCurve, curves.QuaternionKochanekBartels])
def test_equal_steps_about_one_axis_give_constant_angular_speed(cls):
    q = axis_keys(6, 0.4)
    q[[1, 4]] *= -1                          # the double cover must not matter
    c = cls(q)
    t = np.linspace(0, 5, 51)
    z = np.broadcast_to([0.0, 0, 1], (51, 3))
    assert_same_rotation(c.evaluate(t), quat.from_axis_angle(z, 0.4 * t))


def test_shortest_path_can_be_turned_off():
    q = axis_keys(2, 0.5)
    q[1] *= -1
    long_way = curves.SlerpCurve(q, shortest=False).evaluate(0.5)
    short = curves.SlerpCurve(q).evaluate(0.5)
    assert quat.angle_between(short, q[0]) == pytest.approx(0.25, abs=1e-12)
    assert quat.angle_between(long_way, q[0]) == pytest.approx(np.pi - 0.25, abs=1e-9)


def test_quaternion_kb_is_smooth_and_closed_wraps():
    q = quat.random(shape=5, rng=np.random.default_rng(21))
    c = curves.QuaternionKochanekBartels(q, closed=True)
    assert_same_rotation(c.evaluate(c.grid[-1]), q[0])

    def ang_vel(curve, t, h=1e-7):
        # body angular velocity 2 q⁻¹ dq/dt by central differences
        a, b = curve.evaluate(t - h), curve.evaluate(t + h)
        return quat.to_rotation_vector(quat.mul(quat.conj(a), b)) / (2 * h)

    knots = c.grid[1:-1]
    left, right = ang_vel(c, knots - 1e-5), ang_vel(c, knots + 1e-5)
    np.testing.assert_allclose(left, right, atol=1e-3)     # continuous angular velocity
    s = curves.SlerpCurve(q)
    jump = np.linalg.norm(ang_vel(s, knots[:3] - 1e-5) - ang_vel(s, knots[:3] + 1e-5), axis=-1)
    assert np.all(jump > 0.05)                             # slerp: only C⁰ (a kink)


def test_quaternion_kb_continuity_makes_a_kink():
    q = quat.random(shape=4, rng=np.random.default_rng(22))
    smooth = curves.QuaternionKochanekBartels(q)
    kinked = curves.QuaternionKochanekBartels(q, continuity=[0, 0.9, 0, 0])

    def turn(c, t, h=1e-4):
        a, m, b = c.evaluate(t - h), c.evaluate(t), c.evaluate(t + h)
        w1 = quat.to_rotation_vector(quat.mul(quat.conj(a), m))
        w2 = quat.to_rotation_vector(quat.mul(quat.conj(m), b))
        return np.linalg.norm(w2 - w1) / h

    assert turn(kinked, 1.0) > 100 * turn(smooth, 1.0)


def test_rotation_curve_bad_input():
    with pytest.raises(ValueError, match="quaternions: .*not unit"):
        curves.SlerpCurve([[1.0, 0, 0, 0], [2.0, 0, 0, 0]])
    with pytest.raises(ValueError, match="at least 2"):
        curves.QuaternionKochanekBartels([[1.0, 0, 0, 0]])
    with pytest.raises(ValueError, match="derivative"):
        curves.SlerpCurve(axis_keys(3, 0.1)).evaluate(0.5, 1)
    with pytest.raises(ValueError, match="t: value"):
        curves.SlerpCurve(axis_keys(3, 0.1)).evaluate(2.5)
    with pytest.raises(ValueError, match="tension"):
        curves.QuaternionKochanekBartels(axis_keys(3, 0.1), tension=2)


# --------------------------------------------------------------------------- checkers, figures

def _stub(*args):
    raise NotImplementedError


def test_checker_hermite_basis_verdicts():
    from animlib import check

    def right(t):            # written out: calling curves.hermite_basis is refused
        return np.array([2 * t**3 - 3 * t**2 + 1, -2 * t**3 + 3 * t**2,
                         t**3 - 2 * t**2 + t, t**3 - t**2])

    np.testing.assert_allclose(right(0.3), curves.hermite_basis(0.3), atol=1e-15)
    assert check.hermite_basis(right).passed
    assert check.hermite_basis(lambda t: curves.hermite_basis(t)).status == "failed"

    def swapped(t):          # tangent weights in the wrong order
        return right(t)[[0, 1, 3, 2]]

    r = check.hermite_basis(swapped)
    assert r.status == "failed"
    failed = [s.name for s in r.subtests if not s.passed]
    assert failed == ["F2, F3: the weights of the tangents"]
    assert check.hermite_basis(_stub).status == "not attempted"


def test_checker_kb_tangents_verdicts():
    from animlib import check

    def library(a, p, b, t, c, bias):
        kb = curves.KochanekBartels(np.stack([a, p, b]), tension=t, continuity=c, bias=bias)
        return np.stack([kb.outgoing[1], kb.incoming[1]])

    def right(a, p, b, t, c, bias):    # Kochanek & Bartels 1984, written out
        back, fwd = p - a, b - p
        out = (1 - t) * ((1 + c) * (1 + bias) * back + (1 - c) * (1 - bias) * fwd) / 2
        inc = (1 - t) * ((1 - c) * (1 + bias) * back + (1 + c) * (1 - bias) * fwd) / 2
        return np.stack([out, inc])

    args = (np.array([0.0, 0]), np.array([1.0, 2]), np.array([3.0, 1]), 0.3, -0.4, 0.2)
    np.testing.assert_allclose(right(*args), library(*args), atol=1e-12)
    assert check.kb_tangents(library).status == "failed"        # write it yourself

    def catmull_rom_only(a, p, b, t, c, bias):
        return np.stack([(b - a) / 2, (b - a) / 2])

    assert check.kb_tangents(right).passed
    r = check.kb_tangents(catmull_rom_only)
    assert r.status == "failed"
    assert r.subtests[0].passed and not r.subtests[1].passed
    assert check.kb_tangents(_stub).status == "not attempted"


def test_checker_equal_arc_length_verdicts():
    from animlib import check

    def uniform_t(curve, n):
        g = curve.grid
        return curve.evaluate(np.linspace(g[0], g[-1], n))

    def chord_table(curve, n):         # dense chords, then invert s(t) by interpolation
        g = curve.grid
        t = np.linspace(g[0], g[-1], 200_001)
        p = curve.evaluate(t)
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
        return curve.evaluate(np.interp(np.linspace(0, s[-1], n), s, t))

    assert check.equal_arc_length(chord_table).passed
    r = check.equal_arc_length(lambda curve, n: curves.by_arc_length(curve).sample(n))
    assert r.status == "failed"                                  # write it yourself
    r = check.equal_arc_length(uniform_t)
    assert r.status == "failed"
    assert not r.subtests[1].passed
    assert r.figure is not None
    assert check.equal_arc_length(_stub).status == "not attempted"


def test_slider_figures_redraw():
    pytest.importorskip("ipywidgets")
    import ipywidgets as widgets

    from animlib import viz

    def draw(ax, x):
        ax.plot([0, x], [0, 1])
        ax.set(xlim=(-1, 1), ylim=(0, 1))

    fig = viz.SliderFigure(draw, {"x": widgets.FloatSlider(min=-1, max=1, value=0)})
    a, b = fig.set(x=-0.8), fig.set(x=0.8)
    assert np.abs(a.astype(int) - b).mean() > 0.1
    assert fig.picture.value[:4] == b"\x89PNG"
    with pytest.raises(ValueError, match="unknown slider"):
        fig.set(y=1)

    p = random_points(5, 2, 23)
    e = viz.tcb_explorer(p)
    e.set(key=2, tension=0.5)
    e.set(key=3, bias=-0.5)
    np.testing.assert_allclose(e.tension, [0, 0, 0.5, 0, 0])
    np.testing.assert_allclose(e.bias, [0, 0, 0, -0.5, 0])
    e.set(key=2)
    assert e.sliders["tension"].value == pytest.approx(0.5)
    np.testing.assert_allclose(e.curve.evaluate(2.0, 1),
                               0.5 * curves.CatmullRom(p).evaluate(2.0, 1), atol=1e-12)


# --------------------------------------------------------------------------- easing and the API

@given(st.floats(-3, 4, allow_nan=False), st.floats(-3, 4, allow_nan=False))
def test_smoothstep_clamps_is_monotone_symmetric_and_c1(x, y):
    sx, sy = curves.smoothstep(x), curves.smoothstep(y)
    assert 0.0 <= sx <= 1.0
    if x <= y:
        assert sx <= sy
    assert curves.smoothstep(1.0 - x) == pytest.approx(1.0 - sx, abs=1e-12)
    if 0.0 <= x <= 1.0:
        assert sx == curves.ease_in_out(x)
        assert sx == pytest.approx(curves.hermite_basis(x)[1], abs=1e-15)   # F1
    else:
        assert sx == (0.0 if x < 0 else 1.0)
    h = 1e-6
    slope = (curves.smoothstep(np.array([0.0, 1.0]) + h) - curves.smoothstep([0.0, 1.0])) / h
    np.testing.assert_allclose(slope, 0.0, atol=1e-5)                     # flat ends


def test_smoothstep_validates_and_has_one_kernel():
    from animlib.curves import easing
    with pytest.raises(ValueError, match="x: non-finite"):
        curves.smoothstep([0.5, np.nan])
    x = np.linspace(-1, 2, 31)
    np.testing.assert_array_equal(easing._smoothstep_impl(x), curves.smoothstep(x))


def test_curve_options_are_keyword_only():
    p = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]
    with pytest.raises(TypeError):
        curves.CatmullRom(p, True)
    with pytest.raises(TypeError):
        curves.KochanekBartels(p, 0.5)
    with pytest.raises(TypeError):
        curves.Hermite(p, p, [0.0, 1.0, 2.0])
    with pytest.raises(TypeError):
        curves.SlerpCurve(quat.identity(3), [0.0, 1.0, 2.0])
    with pytest.raises(TypeError):
        curves.QuaternionKochanekBartels(quat.identity(3), 0.5)
    with pytest.raises(TypeError):
        curves.ArcLengthCurve(curves.CatmullRom(p), 1e-8)
