"""Checkers for the curve exercises (lessons 03-05).

* ``hermite_basis(fn)`` -- ``fn(t) -> (4,)``: F0..F3 at a float ``t``.
* ``hermite_basis_derivative(fn)`` -- ``fn(t) -> (4,)``: F0'..F3' at a float ``t``.
* ``kb_tangents(fn)`` -- ``fn(p_prev, p, p_next, tension, continuity, bias) -> (2, D)``:
  the Kochanek-Bartels outgoing (row 0) and incoming (row 1) tangents at ``p``.
* ``equal_arc_length(fn)`` -- ``fn(curve, n) -> (n, D)``: ``n`` points at equal
  arc length along a curve (an :mod:`animlib.curves` object), both ends included.

Positions are compared by distance; the pictures draw the reference as a grey
ghost and the student's answer coloured by error.
"""
from __future__ import annotations

import numpy as np

from animlib import curves

from . import metrics, pictures
from ._core import Case, SubTest, checker, stack_calls

__all__ = ["hermite_basis", "hermite_basis_derivative", "kb_tangents", "equal_arc_length"]

TOL = 1e-9

# -- hermite_basis -------------------------------------------------------------


def _basis_call(fn, case):
    grid = case.data["t"]
    return stack_calls(fn, [(float(t),) for t in grid], (4,), [f"t = {t:.3g}" for t in grid])


def _basis_ends(rng):
    return [Case((), "t = 0 and t = 1", data={"t": np.array([0.0, 1.0])})]


def _basis_grid(rng):
    return [Case((), "t = 0, 0.05, ..., 1", data={"t": np.linspace(0, 1, 21)}),
            Case((), "random t in [0, 1]", data={"t": np.sort(rng.random(7))})]


def _cols(a, b):
    def metric(out, ref, case=None):
        return np.abs(out[:, a:b] - ref[:, a:b])
    return metric


def _basis_picture(result, derivative=0):
    recs = pictures.pick(result, 2, usable=lambda r: len(r.case.data["t"]) > 2)
    if not recs:
        return None
    fig = pictures._new_figure(3.4 * len(recs) + 0.4, 2.9)
    axs = fig.subplots(1, len(recs), squeeze=False)[0]
    for ax, rec in zip(axs, recs, strict=True):
        t = rec.case.data["t"]
        fine = np.linspace(0, 1, 101)
        ghost = curves.hermite_basis(fine, derivative)
        for k in range(4):
            ax.plot(fine, ghost[:, k], color=pictures.GHOST, lw=4, alpha=0.6,
                    label="reference" if k == 0 else None)
            err = np.abs(rec.out[:, k] - rec.ref[:, k])
            cols = [pictures.error_colour(float(e), TOL) for e in err]
            ax.scatter(t, rec.out[:, k], c=cols, s=18, edgecolors="k", linewidths=0.4,
                       label="yours" if k == 0 else None, zorder=2)
            ax.annotate(f"F{k}" + "'" * derivative, (fine[60], ghost[60, k]), fontsize=8,
                        color="0.3")
        ax.set_title(f"{'✓' if rec.ok else '✗'} {rec.case.label}", fontsize=8,
                     color="#1a7f37" if rec.ok else "#cf222e")
        ax.set_xlabel("t", fontsize=8)
        ax.tick_params(labelsize=7)
    axs[0].legend(fontsize=7)
    return fig


@checker(
    reference=curves.hermite_basis,
    forbid=("animlib.curves.hermite_basis", "animlib.curves.HERMITE_MATRIX",
            "animlib.curves.Hermite"),
    subtests=[
        SubTest("ends: F(0) = (1,0,0,0), F(1) = (0,1,0,0)", _basis_ends, metrics.close, TOL,
                "The curve must start at P0 and end at P1: at t = 0 only F0 is 1, at t = 1 "
                "only F1 is 1, and the tangent weights F2, F3 vanish at both ends.",
                call=_basis_call, shape=lambda c: (len(c.data["t"]), 4)),
        SubTest("F0, F1: the weights of the points", _basis_grid, _cols(0, 2), TOL,
                "F0 = 2t³ − 3t² + 1 and F1 = −2t³ + 3t²; they add up to 1 for every t.",
                call=_basis_call, shape=lambda c: (len(c.data["t"]), 4)),
        SubTest("F2, F3: the weights of the tangents", _basis_grid, _cols(2, 4), TOL,
                "F2 = t³ − 2t² + t (weight of P'0), F3 = t³ − t² (weight of P'1, note the "
                "minus sign: F3 is ≤ 0 on [0, 1]). Order: P0, P1, P'0, P'1.",
                call=_basis_call, shape=lambda c: (len(c.data["t"]), 4)),
    ],
    picture=_basis_picture,
)
def hermite_basis(fn):
    """Check ``fn(t) -> array (4,)``: the Hermite basis ``F0, F1, F2, F3`` at a float ``t``.

    The order is the lecture's: the weights of ``P0, P1, P'0, P'1`` in
    ``Q(t) = P0 F0 + P1 F1 + P'0 F2 + P'1 F3``.
    """


# -- hermite_basis_derivative ----------------------------------------------------


def _basis_derivative(t):
    return curves.hermite_basis(t, 1)


@checker(
    reference=_basis_derivative,
    forbid=("animlib.curves.hermite_basis", "animlib.curves.HERMITE_MATRIX",
            "animlib.curves.Hermite"),
    subtests=[
        SubTest("ends: F'(0) = (0,0,1,0), F'(1) = (0,0,0,1)", _basis_ends, metrics.close, TOL,
                "The curve must leave P0 with the velocity P'0 and arrive at P1 with P'1: at "
                "t = 0 only F2' is 1, at t = 1 only F3' is 1; F0' and F1' vanish at both ends.",
                call=_basis_call, shape=lambda c: (len(c.data["t"]), 4)),
        SubTest("F0', F1': the derivatives of the point weights", _basis_grid, _cols(0, 2), TOL,
                "F0' = 6t² − 6t and F1' = −6t² + 6t: since F0 + F1 = 1, F0' = −F1'.",
                call=_basis_call, shape=lambda c: (len(c.data["t"]), 4)),
        SubTest("F2', F3': the derivatives of the tangent weights", _basis_grid, _cols(2, 4), TOL,
                "F2' = 3t² − 4t + 1 (of F2 = t³ − 2t² + t), F3' = 3t² − 2t (of F3 = t³ − t²). "
                "Order: P0, P1, P'0, P'1.",
                call=_basis_call, shape=lambda c: (len(c.data["t"]), 4)),
    ],
    picture=lambda result: _basis_picture(result, 1),
)
def hermite_basis_derivative(fn):
    """Check ``fn(t) -> array (4,)``: the derivatives ``F0', F1', F2', F3'`` at a float ``t``.

    The order is the lecture's: the weights of ``P0, P1, P'0, P'1`` in
    ``Q'(t) = P0 F0' + P1 F1' + P'0 F2' + P'1 F3'``.
    """


# -- kb_tangents ---------------------------------------------------------------


def _kb_reference(p_prev, p, p_next, tension, continuity, bias):
    kb = curves.KochanekBartels(np.stack([p_prev, p, p_next]), tension=tension,
                                continuity=continuity, bias=bias)
    return np.stack([kb.outgoing[1], kb.incoming[1]])


def _kb_cases(tcbs, label):
    def make(rng):
        out = []
        for tcb in tcbs:
            pts = rng.normal(size=(3, 2)) * [2.0, 1.0]
            out.append(Case((pts[0], pts[1], pts[2], *(float(x) for x in tcb)),
                            f"{label} (T, C, B) = ({tcb[0]:g}, {tcb[1]:g}, {tcb[2]:g})"))
        return out
    return make


def _kb_picture(result):
    recs = pictures.pick(result, 4)
    if not recs:
        return None
    fig = pictures._new_figure(3.0 * len(recs) + 0.4, 3.0)
    axs = fig.subplots(1, len(recs), squeeze=False)[0]
    for ax, rec in zip(axs, recs, strict=True):
        a, p, b = (np.asarray(x) for x in rec.case.args[:3])
        ax.plot(*np.stack([a, p, b]).T, "o--", color="0.75", ms=5, zorder=1)
        for row, style in ((0, "-"), (1, ":")):
            ref, out = rec.ref[row], rec.out[row]
            name = "outgoing" if row == 0 else "incoming"
            ax.plot(*np.stack([p - ref / 2, p + ref / 2]).T, style, color=pictures.GHOST,
                    lw=6, alpha=0.6, label=f"reference {name}")
            err = float(np.linalg.norm(out - ref))
            ax.plot(*np.stack([p - out / 2, p + out / 2]).T, style,
                    color=pictures.error_colour(err, TOL), lw=2, label=f"yours {name}")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(f"{'✓' if rec.ok else '✗'} {pictures._short(rec.case.label, 34)}",
                     fontsize=8, color="#1a7f37" if rec.ok else "#cf222e")
        ax.tick_params(labelsize=7)
    axs[0].legend(fontsize=6)
    return fig


@checker(
    reference=_kb_reference,
    forbid=("animlib.curves.KochanekBartels",),
    subtests=[
        SubTest("T = C = B = 0: Catmull-Rom", _kb_cases([(0, 0, 0)] * 3, "CR"),
                metrics.close, TOL,
                "With all three zero both tangents are (p_next − p_prev) / 2: parallel to the "
                "chord of the neighbours and half its length."),
        SubTest("tension scales both tangents by (1 − T)", _kb_cases(
            [(0.5, 0, 0), (1, 0, 0), (-0.7, 0, 0)], "tension"), metrics.close, TOL,
            "Tension multiplies everything by (1 − T): T = 1 gives zero tangents."),
        SubTest("continuity: incoming ≠ outgoing", _kb_cases(
            [(0, 0.5, 0), (0, -0.8, 0), (0, 1, 0)], "continuity"), metrics.close, TOL,
            "The outgoing tangent uses (1 + C) on the chord before p and (1 − C) on the one "
            "after; the incoming one swaps them. Row 0 is outgoing, row 1 incoming."),
        SubTest("bias weights the chord before or after", _kb_cases(
            [(0, 0, 0.6), (0, 0, -0.6), (0, 0, 1)], "bias"), metrics.close, TOL,
            "(1 + B) multiplies the chord before p (p − p_prev), (1 − B) the one after."),
        SubTest("all three together", _kb_cases(
            [(0.3, -0.4, 0.2), (-0.5, 0.7, -0.9), (0.9, 0.9, 0.9)], "TCB"), metrics.close, TOL,
            "Each term is a product (1 − T)(1 ± B)(1 ± C)/2 times one chord."),
    ],
    picture=_kb_picture,
)
def kb_tangents(fn):
    """Check ``fn(p_prev, p, p_next, tension, continuity, bias) -> array (2, D)``.

    Points are arrays of shape ``(D,)`` (here ``D = 2``), the TCB parameters
    floats in ``[-1, 1]``. Row 0 of the result is the **outgoing** tangent at
    ``p`` (the start of the segment after ``p``), row 1 the **incoming** one (the
    end of the segment before ``p``), on the uniform grid (one unit of ``t``
    per segment) -- the lecture's ``d_i`` and ``d_{i+1}`` formulas.
    """


# -- equal_arc_length ----------------------------------------------------------


def _arc_reference(curve, n):
    return curves.by_arc_length(curve).sample(n)


def _arc_cases(rng):
    uneven = np.array([[0.0, 0.0], [0.3, 0.1], [3.0, 1.0], [3.2, 1.4], [1.0, 3.0]])
    wave = np.column_stack([np.arange(6.0), (-1.0) ** np.arange(6)])
    ring = np.column_stack([np.cos(np.arange(5) * 2 * np.pi / 5),
                            np.sin(np.arange(5) * 2 * np.pi / 5)]) * [2.0, 1.0]
    return [
        Case((curves.CatmullRom(uneven), 9), "Catmull-Rom, uneven key spacing, n = 9",
             data={"curve": curves.CatmullRom(uneven)}),
        Case((curves.KochanekBartels(wave, tension=0.6), 15), "KB zigzag, T = 0.6, n = 15",
             data={"curve": curves.KochanekBartels(wave, tension=0.6)}),
        Case((curves.CatmullRom(ring, closed=True, alpha=0.5), 12),
             "closed centripetal ring, n = 12",
             data={"curve": curves.CatmullRom(ring, closed=True, alpha=0.5)}),
    ]


def _arc_ends(rng):
    c = curves.CatmullRom(np.array([[0.0, 0.0], [1.0, 2.0], [3.0, 2.0]]))
    return [Case((c, 2), "n = 2: just the two ends", data={"curve": c}),
            Case((c, 3), "n = 3: ends and the middle", data={"curve": c})]


def _rel_distance(out, ref, case):
    length = curves.by_arc_length(case.data["curve"]).length
    return np.linalg.norm(out - ref, axis=-1) / length


_rel_distance.unit = "× length"


@checker(
    reference=_arc_reference,
    forbid=("animlib.curves.by_arc_length", "animlib.curves.ArcLengthCurve"),
    subtests=[
        SubTest("ends and a middle point", _arc_ends, _rel_distance, 1e-4,
                "Start at the first key, end at the last one; the points split the length "
                "(not the parameter t) into n − 1 equal parts.",
                shape=lambda c: (c.args[1], 2)),
        SubTest("equal arc length, not equal t", _arc_cases, _rel_distance, 1e-4,
                "Equal steps in t crowd points where the curve is slow. Tabulate s(t) (sum "
                "of short chords, or integrate |Q'(t)|), then invert it by interpolation for "
                "s = k·L/(n − 1). Use a fine table: the error must be below 1e-4 of the length.",
                shape=lambda c: (c.args[1], 2)),
    ],
    picture=pictures.points_2d(lambda r: (r.ref, r.out), n=4),
)
def equal_arc_length(fn):
    """Check ``fn(curve, n) -> array (n, D)``: ``n`` points at equal arc length.

    ``curve`` is an :mod:`animlib.curves` object (use ``curve.grid`` and
    ``curve.evaluate(t)`` / ``curve.evaluate(t, 1)``); the first point is the
    curve's start, the last its end, and consecutive points are the same
    distance apart **along the curve**. Tolerance: ``1e-4`` of the curve's length.
    """
