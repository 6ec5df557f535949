"""Checkers for the further curve exercises of lessons 03-05 (next to :mod:`.curves`).

* ``hermite_midpoint(fn)`` -- ``fn(p0, p1, m0, m1) -> (D,)``: Q(1/2) of a Hermite segment.
* ``hermite_on_interval(fn)`` -- ``fn(p0, p1, m0, m1, t0, t1, t) -> (D,)``: a segment on
  ``[t0, t1]`` whose tangents are velocities ``dQ/dt``.
* ``cr_tangents(fn)`` -- ``fn(points, closed) -> (N, D)``: uniform Catmull-Rom tangents.
* ``kb_nonuniform(fn)`` -- ``fn(p_prev, p, p_next, h_before, h_after, T, C, B) -> (2, D)``:
  Kochanek-Bartels tangents with the correction for uneven intervals.
* ``ease_in_out_speed(fn)`` -- ``fn(u, length, duration) -> float``: speed of ease in / out.
* ``arc_length_newton(fn)`` -- ``fn(s_of_t, speed, s, t0, t1) -> float``: t(s) by Newton.
"""
from __future__ import annotations

import numpy as np

from animlib import curves

from . import metrics, pictures
from ._core import Case, SubTest, checker, stack_calls
from .curves import _kb_picture

__all__ = ["hermite_midpoint", "hermite_on_interval", "cr_tangents", "kb_nonuniform",
           "ease_in_out_speed", "arc_length_newton"]

TOL = 1e-9


# -- hermite_midpoint (lesson 03, predict then verify) -------------------------


def _mid_reference(p0, p1, m0, m1):
    return curves.Hermite(np.stack([p0, p1]), np.stack([m0, m1])).evaluate(0.5)


def _mid_cases(kind):
    def make(rng):
        out = []
        for _ in range(3):
            p0, p1 = rng.normal(size=(2, 2)) * 2.0
            if kind == "zero":
                m0 = m1 = np.zeros(2)
            elif kind == "equal":
                m0 = rng.normal(size=2) * 3.0
                m1 = m0.copy()
            else:
                m0, m1 = rng.normal(size=(2, 2)) * 3.0
            out.append(Case((p0, p1, m0, m1), f"{kind} tangents, P'0 = ({m0[0]:.2g}, "
                            f"{m0[1]:.2g}), P'1 = ({m1[0]:.2g}, {m1[1]:.2g})"))
        return out
    return make


def _mid_picture_data(rec):
    p0, p1, m0, m1 = (np.asarray(a) for a in rec.case.args)
    return np.stack([p0, rec.ref, p1]), np.stack([p0, rec.out, p1])


@checker(
    reference=_mid_reference,
    forbid=("animlib.curves.Hermite", "animlib.curves.hermite_basis",
            "animlib.curves.HERMITE_MATRIX"),
    subtests=[
        SubTest("zero tangents: the middle of the chord", _mid_cases("zero"), metrics.distance,
                TOL, "With P'0 = P'1 = 0 the segment is straight and symmetric: Q(1/2) is "
                "(P0 + P1) / 2."),
        SubTest("equal tangents cancel: P'0 = P'1", _mid_cases("equal"), metrics.distance, TOL,
                "F2(1/2) = 1/8 and F3(1/2) = −1/8: equal tangents push the middle point by "
                "+1/8 and −1/8 of the same vector, which cancel."),
        SubTest("different tangents: shift (P'0 − P'1) / 8", _mid_cases("any"),
                metrics.distance, TOL,
                "Put t = 1/2 into F0..F3: Q(1/2) = (P0 + P1)/2 + (P'0 − P'1)/8. Mind the "
                "minus sign of F3."),
    ],
    picture=pictures.points_2d(_mid_picture_data, n=3),
)
def hermite_midpoint(fn):
    """Check ``fn(p0, p1, m0, m1) -> (D,)``: the point ``Q(1/2)`` of a Hermite segment.

    ``p0, p1`` are the end points, ``m0, m1`` the end tangents ``P'0, P'1``
    (arrays of shape ``(2,)``), on the unit parameter interval ``[0, 1]``.
    """


# -- hermite_on_interval (lesson 03, break and fix) ----------------------------


def _interval_call(fn, case):
    p0, p1, m0, m1, t0, t1 = case.args
    grid = case.data["t"]
    return stack_calls(fn, [(p0, p1, m0, m1, t0, t1, float(t)) for t in grid], (2,),
                       [f"t = {t:.3g}" for t in grid])


def _interval_reference(p0, p1, m0, m1, t0, t1, t):
    return curves.Hermite(np.stack([p0, p1]), np.stack([m0, m1]), grid=[t0, t1]).evaluate(t)


def _interval_cases(spans, label):
    def make(rng):
        out = []
        for t0, t1 in spans:
            p0, p1 = rng.normal(size=(2, 2)) * 2.0
            m0, m1 = rng.normal(size=(2, 2)) * 2.0
            grid = np.linspace(t0, t1, 9)
            out.append(Case((p0, p1, m0, m1, t0, t1),
                            f"{label}: [t0, t1] = [{t0:g}, {t1:g}]", data={"t": grid}))
        return out
    return make


def _interval_ends(rng):
    p0, p1 = rng.normal(size=(2, 2)) * 2.0
    m0, m1 = rng.normal(size=(2, 2)) * 2.0
    return [Case((p0, p1, m0, m1, 2.0, 5.0), "ends t0 = 2, t1 = 5",
                 data={"t": np.array([2.0, 5.0])})]


def _interval_shape(case):
    return (len(case.data["t"]), 2)


@checker(
    reference=_interval_reference,
    forbid=("animlib.curves.Hermite",),
    subtests=[
        SubTest("ends: Q(t0) = P0, Q(t1) = P1", _interval_ends, metrics.distance, TOL,
                "At t = t0 the local parameter u = (t − t0) / (t1 − t0) is 0, at t = t1 it "
                "is 1.", call=_interval_call, shape=_interval_shape),
        SubTest("unit interval [0, 1]", _interval_cases([(0.0, 1.0)], "unit"),
                metrics.distance, TOL,
                "On [0, 1] this is the lecture's Q(u) = P0 F0 + P1 F1 + P'0 F2 + P'1 F3.",
                call=_interval_call, shape=_interval_shape),
        SubTest("shifted interval: u = (t − t0) / (t1 − t0)",
                _interval_cases([(3.0, 4.0), (-2.0, -1.0)], "shifted"), metrics.distance,
                TOL, "Subtract t0 before you divide by the interval's length.",
                call=_interval_call, shape=_interval_shape),
        SubTest("interval length ≠ 1: tangents × (t1 − t0)",
                _interval_cases([(0.0, 2.5), (1.0, 1.4), (-3.0, 1.0)], "long/short"),
                metrics.distance, TOL,
                "The tangents are dQ/dt, the basis works in u, and dQ/du = dQ/dt · (t1 − t0): "
                "multiply P'0 and P'1 by the interval's length (not divide).",
                call=_interval_call, shape=_interval_shape),
    ],
    picture=pictures.points_2d(lambda r: (r.ref, r.out), n=4),
)
def hermite_on_interval(fn):
    """Check ``fn(p0, p1, m0, m1, t0, t1, t) -> (D,)``: a Hermite segment on ``[t0, t1]``.

    The segment starts at ``p0`` at time ``t0`` and ends at ``p1`` at time ``t1``;
    ``m0, m1`` are its velocities ``dQ/dt`` there. ``t`` is a float in ``[t0, t1]``.
    """


# -- cr_tangents (lesson 04, implement) ----------------------------------------


def _cr_reference(points, closed):
    c = curves.CatmullRom(points, closed=closed)
    return c.evaluate(c.grid[:len(points)], 1)


def _rows(select):
    def metric(out, ref, case=None):
        return np.linalg.norm(out[select] - ref[select], axis=-1)
    return metric


def _cr_cases(closed, label):
    def make(rng):
        out = []
        for n in (4, 6):
            pts = np.cumsum(rng.normal(size=(n, 2)) * [1.5, 1.0], axis=0)
            out.append(Case((pts, closed), f"{label}, {n} keys"))
        return out
    return make


def _cr_picture_data(rec):
    pts = np.asarray(rec.case.args[0])
    return pts + rec.ref / 3, pts + rec.out / 3


@checker(
    reference=_cr_reference,
    forbid=("animlib.curves.CatmullRom", "animlib.curves.KochanekBartels"),
    subtests=[
        SubTest("open: interior keys (P[i+1] − P[i−1]) / 2", _cr_cases(False, "open"),
                _rows(slice(1, -1)), TOL,
                "Each interior tangent is parallel to the chord of the two neighbours and half "
                "as long."),
        SubTest("open: end keys from the reflected extra points", _cr_cases(False, "open"),
                _rows([0, -1]), TOL,
                "The extra point before P0 is 2 P0 − P1, so the first tangent is "
                "(P1 − (2 P0 − P1)) / 2 = P1 − P0 — the whole first chord; likewise at the end."),
        SubTest("closed: the neighbours wrap around", _cr_cases(True, "closed"),
                _rows(slice(None)), TOL,
                "Key 0's neighbours are the last key and key 1 (np.roll is handy; mind its "
                "direction)."),
    ],
    picture=pictures.points_2d(_cr_picture_data, n=4),
)
def cr_tangents(fn):
    """Check ``fn(points, closed) -> (N, D)``: the uniform Catmull-Rom tangent at every key.

    ``points`` has shape ``(N, 2)``; ``closed`` is a bool. Open curves use the
    reflected extra points ``2 P0 − P1`` and ``2 P[N−1] − P[N−2]`` at their ends.
    """


# -- kb_nonuniform (lesson 04, extend) -----------------------------------------


def _kbn_reference(p_prev, p, p_next, h_before, h_after, tension, continuity, bias):
    kb = curves.KochanekBartels(np.stack([p_prev, p, p_next]), tension=tension,
                                continuity=continuity, bias=bias,
                                grid=[0.0, h_before, h_before + h_after])
    return np.stack([kb.outgoing[1] * h_after, kb.incoming[1] * h_before])


def _kbn_cases(spec, label):
    def make(rng):
        out = []
        for hb, ha, tcb in spec:
            pts = rng.normal(size=(3, 2)) * [2.0, 1.0]
            out.append(Case((pts[0], pts[1], pts[2], hb, ha, *(float(x) for x in tcb)),
                            f"{label}: Δ before {hb:g}, after {ha:g}, (T, C, B) = "
                            f"({tcb[0]:g}, {tcb[1]:g}, {tcb[2]:g})"))
        return out
    return make


@checker(
    reference=_kbn_reference,
    forbid=("animlib.curves.KochanekBartels",),
    subtests=[
        SubTest("equal intervals: the uniform tangents", _kbn_cases(
            [(1.0, 1.0, (0, 0, 0)), (2.5, 2.5, (0.3, -0.5, 0.4))], "equal"),
            metrics.close, TOL,
            "When both intervals are equal (whatever their length) the correction factor is "
            "1: the tangents are the uniform Kochanek-Bartels ones."),
        SubTest("uneven intervals, T = C = B = 0", _kbn_cases(
            [(1.0, 3.0, (0, 0, 0)), (2.0, 0.5, (0, 0, 0))], "uneven"), metrics.close, TOL,
            "The outgoing tangent starts the segment after the key: scale it by "
            "2 Δ_after / (Δ_before + Δ_after); the incoming one by 2 Δ_before / (Δ_before + "
            "Δ_after)."),
        SubTest("uneven intervals with T, C, B", _kbn_cases(
            [(1.0, 3.0, (0.4, -0.6, 0.3)), (2.0, 0.5, (-0.3, 0.8, -0.7))], "uneven TCB"),
            metrics.close, TOL,
            "First the uniform TCB tangents (the lecture's formulas), then the same "
            "interval factor on each."),
    ],
    picture=_kb_picture,
)
def kb_nonuniform(fn):
    """Check ``fn(p_prev, p, p_next, h_before, h_after, tension, continuity, bias) -> (2, D)``.

    ``h_before`` / ``h_after`` are the durations of the segments before and after the
    key ``p``. Row 0: the outgoing tangent, row 1: the incoming one, both **per unit
    of the local segment parameter** u ∈ [0, 1] (what the Hermite basis of that
    segment multiplies), with Kochanek and Bartels' correction for uneven intervals.
    """


# -- ease_in_out_speed (lesson 05, predict then verify) ------------------------


def _ease_reference(u, length, duration):
    return 6.0 * u * (1.0 - u) * length / duration


def _ease_call(fn, case):
    length, duration = case.args
    grid = case.data["u"]
    return stack_calls(fn, [(float(u), length, duration) for u in grid], (),
                       [f"u = {u:.3g}" for u in grid])


def _ease_cases(grid, sizes, label):
    def make(rng):
        return [Case((length, duration), f"{label}, L = {length:g}, duration = {duration:g}",
                     data={"u": np.asarray(grid, dtype=float)}) for length, duration in sizes]
    return make


_ease_shape = lambda case: (len(case.data["u"]),)  # noqa: E731


@checker(
    reference=_ease_reference,
    forbid=("animlib.curves.ease_in_out", "animlib.curves.smoothstep"),
    subtests=[
        SubTest("at rest at both ends", _ease_cases([0.0, 1.0], [(1.0, 1.0), (3.0, 2.0)],
                                                    "u = 0 and 1"),
                metrics.close, TOL, "ease_in_out starts and stops with zero speed.",
                call=_ease_call, shape=_ease_shape),
        SubTest("half-way: 1.5 × the mean speed", _ease_cases([0.5], [(1.0, 1.0)], "u = 1/2"),
                metrics.close, TOL,
                "The mean speed is L / duration; at u = 1/2 ease_in_out moves 1.5 times as "
                "fast.", call=_ease_call, shape=_ease_shape),
        SubTest("interior u: the derivative of 3u² − 2u³",
                _ease_cases(np.linspace(0.05, 0.95, 10), [(1.0, 1.0)], "u in (0, 1)"),
                metrics.close, TOL,
                "The speed is d(distance)/d(time): differentiate the fraction 3u² − 2u³ with "
                "respect to u.", call=_ease_call, shape=_ease_shape),
        SubTest("units: × L / duration", _ease_cases(
            np.linspace(0.1, 0.9, 5), [(12.0, 4.0), (2.0, 0.5)], "u in (0, 1)"),
            metrics.relative, 1e-9,
            "distance = L · f(u) with u = time / duration, so the chain rule gives "
            "L · f'(u) / duration.", call=_ease_call, shape=_ease_shape),
    ],
    picture=pictures.series(lambda r: (r.case.data["u"], r.ref, r.out), xlabel="u",
                            ylabel="speed", n=3),
)
def ease_in_out_speed(fn):
    """Check ``fn(u, length, duration) -> float``: the speed of ``ease_in_out`` motion.

    An object covers a path of ``length`` in ``duration`` seconds with the profile
    ``3u² − 2u³`` (``u = time / duration``, a float in [0, 1]); return its speed
    (length units per second) at ``u``.
    """


# -- arc_length_newton (lesson 05, extend) -------------------------------------


class _ArcLengthOf:
    """``s(t)`` of a curve as a plain function (clamped to the curve's range)."""

    def __init__(self, curve):
        self.arc = curves.by_arc_length(curve)
        self.lo, self.hi = float(curve.grid[0]), float(curve.grid[-1])

    def __call__(self, t):
        return self.arc.arc_length(np.clip(t, self.lo, self.hi))


class _SpeedOf:
    """``|Q'(t)|`` of a curve as a plain function (clamped to the curve's range)."""

    def __init__(self, curve):
        self.curve = curve
        self.lo, self.hi = float(curve.grid[0]), float(curve.grid[-1])

    def __call__(self, t):
        return np.linalg.norm(self.curve.evaluate(np.clip(t, self.lo, self.hi), 1), axis=-1)


def _newton_reference(s_of_t, speed, s, t0, t1):
    return s_of_t.arc.parameter(s)


def _newton_call(fn, case):
    s_of_t, speed, t0, t1 = case.args
    grid = case.data["s"]
    return stack_calls(fn, [(s_of_t, speed, float(s), t0, t1) for s in grid], (),
                       [f"s = {s:.4g}" for s in grid])


def _newton_case(curve, label, fractions):
    s_of_t, speed = _ArcLengthOf(curve), _SpeedOf(curve)
    length = s_of_t.arc.length
    return Case((s_of_t, speed, float(curve.grid[0]), float(curve.grid[-1])), label,
                data={"s": np.asarray(fractions) * length, "length": length})


def _newton_straight(rng):
    line = curves.Hermite([[0.0, 0.0], [3.0, 4.0]], [[3.0, 4.0], [3.0, 4.0]])
    return [_newton_case(line, "a straight segment at constant speed", [0.1, 0.5, 0.77])]


def _newton_uneven(rng):
    keys = np.array([[0.0, 0.0], [0.6, 0.3], [4.0, 1.0], [4.5, 3.0], [1.0, 4.0]])
    wave = np.column_stack([np.arange(5.0), (-1.0) ** np.arange(5)])
    return [_newton_case(curves.CatmullRom(keys), "Catmull-Rom, uneven keys",
                         np.sort(rng.random(6))),
            _newton_case(curves.KochanekBartels(wave, tension=0.7), "KB zigzag, T = 0.7",
                         np.sort(rng.random(6)))]


def _newton_ends(rng):
    keys = np.array([[0.0, 0.0], [0.6, 0.3], [4.0, 1.0], [4.5, 3.0]])
    return [_newton_case(curves.CatmullRom(keys), "s = 0 and s = L", [0.0, 1.0])]


def _newton_cusp(rng):
    cusp = curves.CatmullRom(np.array([[0.0, 0.0], [1.0, 3.0], [1.2, 3.0], [2.2, 0.0]]))
    # the middle segment stops dead at its midpoint: s there, and just around it
    mid = cusp.grid[1] + 0.5 * (cusp.grid[2] - cusp.grid[1])
    arc = curves.by_arc_length(cusp)
    f = arc.arc_length(mid) / arc.length
    return [_newton_case(cusp, "through a cusp (speed 0)", np.sort([f - 1e-3, f, f + 1e-3, 0.45]))]


def _newton_metric(out, ref, case):
    s_of_t = case.args[0]
    return np.abs(s_of_t(out) - case.data["s"]) / case.data["length"]


_newton_metric.unit = "× length"
_newton_shape = lambda case: (len(case.data["s"]),)  # noqa: E731


@checker(
    reference=_newton_reference,
    forbid=("animlib.curves.ArcLengthCurve.parameter", "animlib.curves.ArcLengthCurve",
            "animlib.curves.by_arc_length"),
    subtests=[
        SubTest("straight segment at constant speed", _newton_straight, _newton_metric, 1e-9,
                "At constant speed t is proportional to s.", call=_newton_call,
                shape=_newton_shape),
        SubTest("ends: s = 0 and s = L", _newton_ends, _newton_metric, 1e-9,
                "s = 0 is t0 and s = L is t1.", call=_newton_call, shape=_newton_shape),
        SubTest("uneven speed: Newton on s(t) − s = 0", _newton_uneven, _newton_metric, 1e-9,
                "A proportional guess is right only at constant speed. Iterate "
                "t ← t − (s(t) − s) / |Q'(t)| until |s(t) − s| is below 1e-10 of the length.",
                call=_newton_call, shape=_newton_shape),
        SubTest("through a cusp: keep t in a bracket", _newton_cusp, _newton_metric, 1e-9,
                "Where the speed is (nearly) 0 Newton crawls or jumps far: stop on |s(t) − s|, "
                "not after a fixed number of steps, and keep a bracket [lo, hi] with "
                "s(lo) ≤ s ≤ s(hi), bisecting whenever a step leaves it.",
                call=_newton_call, shape=_newton_shape),
    ],
    picture=pictures.series(lambda r: (r.case.data["s"], r.ref, r.out), xlabel="s",
                            ylabel="t(s)", n=4),
)
def arc_length_newton(fn):
    """Check ``fn(s_of_t, speed, s, t0, t1) -> float``: the parameter t with s(t) = s.

    ``s_of_t(t)`` is the arc length from the curve's start ``t0`` to ``t``, ``speed(t)``
    is ``|Q'(t)|`` (its derivative), both for floats or arrays; ``s`` is a float in
    ``[0, L]`` and the answer a float in ``[t0, t1]``. Tolerance: ``|s(t) − s| ≤ 1e-9 L``.
    """
