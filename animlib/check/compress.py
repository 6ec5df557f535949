"""Checkers for the compression exercises (lesson 09).

* ``quantize_channel(fn)`` -- ``fn(x, lo, hi, bits) -> (N,)``: quantise the
  samples ``x (N,)`` of one channel to ``bits``-bit integers on the range
  ``[lo, hi]`` (values outside clamped to it; ``0`` is ``lo``, ``2^bits − 1`` is
  ``hi``, rounded to the nearest level) and dequantise them again. Compared with
  the exact dequantised values, in units of the range (what
  :func:`animlib.compress.quantize_range` does, which stores its range as float32).
* ``smallest_three(fn)`` -- ``fn(q, bits) -> (4,)``: quantise a unit quaternion
  ``q (4,)`` as *smallest three* with ``bits`` bits per kept component and
  dequantise it again. Compared with the exact dequantised quaternion (as
  :func:`animlib.compress.quantize_rotations` and ``dequantize_rotations``;
  q ≡ −q; when two components tie for the largest, dropping either is right).
* ``fewest_bits(fn)`` -- ``fn(extent, tolerance) -> int``: the fewest bits per
  component for which range quantisation of a channel spanning ``extent`` has a
  largest error (half a step, ``extent / (2 (2^b − 1))``) within ``tolerance``.
  Compared exactly, close to the boundaries too.

The references are written here in numpy (not looked up through the public
names of :mod:`animlib.compress`, which a lesson could reassign).
"""
from __future__ import annotations

import numpy as np

from animlib import quaternion as quat

from . import pictures
from ._core import Case, SubTest, checker

__all__ = ["quantize_channel", "smallest_three", "fewest_bits"]

_SQRT2 = float(np.sqrt(2.0))
_KEEP = ((1, 2, 3), (0, 2, 3), (0, 1, 3), (0, 1, 2))


# -- quantize_channel -----------------------------------------------------------------------

def reference_quantize_channel(x, lo, hi, bits):
    """Range quantisation of one channel on ``[lo, hi]`` and back (round to the nearest)."""
    x = np.asarray(x, float)
    n = (1 << int(bits)) - 1
    u = np.clip((x - lo) / (hi - lo), 0.0, 1.0)
    return lo + np.round(u * n) / n * (hi - lo)


def _qc_metric(out, ref, case):
    """Distance to the exact dequantised value, in units of the range ``hi − lo``."""
    _, lo, hi, _ = case.args
    return np.abs(np.asarray(out, float) - ref) / (hi - lo)


_qc_metric.unit = "× range"


def _channel(rng, n, bits, lo=None, hi=None, outside=0.0):
    lo = float(rng.uniform(-2, 1)) if lo is None else lo
    hi = lo + float(rng.uniform(0.2, 3)) if hi is None else hi
    ext = hi - lo
    x = rng.uniform(lo - outside * ext, hi + outside * ext, size=n)
    return Case((x, lo, hi, bits), f"{n} samples in [{lo:.3g}, {hi:.3g}], {bits} bits")


def _qc_interior(rng):
    return [_channel(rng, 40, b) for b in (8, 12, 16, 10)]


def _qc_few_bits(rng):
    return [_channel(rng, 40, b) for b in (2, 3, 4)]


def _qc_ends(rng):
    out = []
    for b in (4, 8):
        lo, hi = -0.75, 1.5
        out.append(Case((np.array([lo, hi, lo, hi]), lo, hi, b),
                        f"the ends lo = {lo:g} and hi = {hi:g}, {b} bits"))
    return out


def _qc_outside(rng):
    c = _channel(rng, 40, 8, outside=0.3)
    return [Case(c.args, c.label.replace("samples", "samples, some outside the range,"))]


@checker(
    reference=reference_quantize_channel,
    forbid=("animlib.compress",),
    subtests=[
        SubTest("interior samples: the exact dequantised values", _qc_interior, _qc_metric,
                1e-9, "u = (x − lo) / (hi − lo); code = round(u · (2^bits − 1)); back: "
                "lo + code / (2^bits − 1) · (hi − lo). Round, do not truncate."),
        SubTest("few bits (2–4): the nearest of the levels", _qc_few_bits, _qc_metric, 1e-9,
                "With 2^bits levels from lo to hi inclusive there are 2^bits − 1 steps; every "
                "sample goes to the nearest level."),
        SubTest("the ends of the range come back exactly", _qc_ends, _qc_metric, 1e-9,
                "Code 0 is lo and code 2^bits − 1 is hi: divide by 2^bits − 1, not 2^bits, "
                "and add lo back."),
        SubTest("samples outside the range are clamped", _qc_outside, _qc_metric, 1e-9,
                "Clamp u to [0, 1] before rounding (np.clip): a code outside 0 … 2^bits − 1 "
                "does not fit in the bits."),
    ],
    picture=pictures.series(lambda rec: (np.asarray(rec.case.args[0], float),
                                         np.asarray(rec.ref, float), np.asarray(rec.out, float)),
                            xlabel="sample value x", ylabel="dequantised value"),
)
def quantize_channel(fn):
    """Check ``fn(x (N,), lo, hi, bits) -> (N,)``: quantise to bits on [lo, hi] and back."""


# -- smallest_three -------------------------------------------------------------------------

def _s3_roundtrip(q, bits, i):
    """Smallest three with component ``i`` dropped, quantised to ``bits`` bits and back."""
    q = np.asarray(q, float)
    if q[i] < 0:
        q = -q
    keep = list(_KEEP[i])
    n = (1 << int(bits)) - 1
    codes = np.round((np.clip(q[keep] * _SQRT2, -1.0, 1.0) + 1.0) * 0.5 * n)
    rest = (codes / n * 2.0 - 1.0) / _SQRT2
    out = np.empty(4)
    out[keep] = rest
    out[i] = np.sqrt(max(1.0 - float(rest @ rest), 0.0))
    return out / np.linalg.norm(out)


def _tied(q):
    """The components that may be dropped: those of (nearly) the largest magnitude."""
    a = np.abs(np.asarray(q, float))
    return [k for k in range(4) if a[k] >= a.max() - 1e-12]


def reference_smallest_three(q, bits):
    """Quantise and dequantise one quaternion as smallest three."""
    return _s3_roundtrip(q, bits, _tied(q)[0])


def _s3_metric(out, ref, case):
    """Distance to the exact dequantised quaternion (q ≡ −q; any of tied components dropped)."""
    q, bits = case.args
    out = np.asarray(out, float)
    return min(min(np.abs(out - r).max(), np.abs(out + r).max())
               for r in (_s3_roundtrip(q, bits, k) for k in _tied(q)))


def _unit(q):
    q = np.asarray(q, float)
    return q / np.linalg.norm(q)


def _s3_random(rng):
    return [Case((q, b), f"random rotation, {b} bits") for q, b in
            zip(quat.random(shape=6, rng=rng), (16, 12, 10, 8, 14, 20), strict=True)]


def _s3_largest(rng):
    out = []
    for k in (1, 2, 3):                 # x, y, z the largest (positive)
        q = rng.normal(scale=0.25, size=4)
        q[k] = 0.9
        out.append(Case((_unit(q), 12), f"component {'wxyz'[k]} the largest (positive), 12 bits"))
    return out


def _s3_negative(rng):
    out = []
    for k in (0, 1, 2, 3):              # each component the largest and negative
        q = rng.normal(scale=0.25, size=4)
        q[k] = -0.9
        out.append(Case((_unit(q), 12), f"component {'wxyz'[k]} the largest, negative, 12 bits"))
    return out


def _s3_ties(rng):
    h = 1.0 / _SQRT2
    return [Case((np.array([h, h, 0.0, 0.0]), 10), "w = x = 1/√2 tie (90° about x), 10 bits"),
            Case((np.array([0.0, -h, h, 0.0]), 10), "x = −y tie (180°), 10 bits"),
            Case((np.array([0.5, -0.5, 0.5, 0.5]), 12), "all four ±1/2, 12 bits"),
            Case((_unit([0.3, 0.62, 0.62, -0.1]), 12), "x = y tie, 12 bits")]


def _s3_small_w(rng):
    return [Case((_unit([0.002, 0.6, -0.55, 0.58]), 8), "w ≈ 0 (near 180°), 8 bits"),
            Case((_unit([-0.01, 0.2, 0.3, -0.93]), 10), "w ≈ 0, z the largest negative, 10 bits"),
            Case((np.array([0.0, 0.0, 0.0, 1.0]), 10), "exactly 180° about z, 10 bits")]


_S3_HINT = ("Drop i = argmax |q| (use −q if q[i] < 0); map each kept c in [−1/√2, 1/√2] to "
            "round((c·√2 + 1) / 2 · (2^bits − 1)), back to (code / (2^bits − 1) · 2 − 1) / √2; "
            "rebuild q[i] = sqrt(1 − a² − b² − c²).")


@checker(
    reference=reference_smallest_three,
    forbid=("animlib.compress",),
    subtests=[
        SubTest("random rotations: the exact dequantised value", _s3_random, _s3_metric, 1e-9,
                _S3_HINT),
        SubTest("drop the component of largest magnitude", _s3_largest, _s3_metric, 1e-9,
                "np.argmax(np.abs(q)) — not always w: the kept components must lie in "
                "[−1/√2, 1/√2]."),
        SubTest("largest component negative: use −q", _s3_negative, _s3_metric, 1e-9,
                "The rebuilt component sqrt(…) is positive: if q[i] < 0, quantise −q (the same "
                "rotation)."),
        SubTest("two components tied for the largest", _s3_ties, _s3_metric, 1e-9,
                "Dropping either tied component is right; compare |q[k]| with ≥ or use argmax."),
        SubTest("rotations near 180° (w ≈ 0)", _s3_small_w, _s3_metric, 1e-9,
                "When w is small, always dropping w loses precision: drop the largest."),
    ],
    picture=pictures.series(lambda rec: (np.arange(4), np.asarray(rec.ref, float),
                                         np.asarray(rec.out, float)),
                            xlabel="component (w, x, y, z)", ylabel="value"),
)
def smallest_three(fn):
    """Check ``fn(q (4,), bits) -> (4,)``: a smallest-three quantise + dequantise round trip."""


# -- fewest_bits ----------------------------------------------------------------------------

def reference_fewest_bits(extent, tolerance):
    """The fewest bits b with extent / (2 (2^b − 1)) <= tolerance (counted, not by formula)."""
    b = 1
    while extent / (2.0 * ((1 << b) - 1)) > tolerance:
        b += 1
    return b


def _fb_metric(out, ref, case):
    return np.abs(np.asarray(out, float) - ref)


_fb_metric.unit = "bits"


def _fb_interior(rng):
    out = []
    for _ in range(6):
        ext = float(10 ** rng.uniform(-1, 1))
        tol = float(10 ** rng.uniform(-6, -2))
        out.append(Case((ext, tol), f"extent {ext:.3g}, tolerance {tol:.3g}"))
    out.append(Case((1.7, 1e-4), "extent 1.7 m, tolerance 0.01 cm"))
    return out


def _fb_boundary(rng):
    out = []
    for ext, b in ((2.0, 8), (0.5, 12), (3.0, 5)):
        edge = ext / (2.0 * ((1 << b) - 1))           # the error with exactly b bits
        out.append(Case((ext, edge * (1 + 1e-6)), f"extent {ext:g}, tolerance just above "
                                                    f"the {b}-bit error"))
        out.append(Case((ext, edge * (1 - 1e-6)), f"extent {ext:g}, tolerance just below "
                                                    f"the {b}-bit error"))
    return out


def _fb_coarse(rng):
    return [Case((1.0, 0.4), "tolerance 0.4 of an extent 1 (1 bit: the two ends)"),
            Case((1.0, 0.2), "tolerance 0.2 of an extent 1")]


@checker(
    reference=reference_fewest_bits,
    forbid=("animlib.compress",),
    subtests=[
        SubTest("the fewest bits for a tolerance", _fb_interior, _fb_metric, 0,
                "The largest error is half a step, extent / (2 (2^b − 1)); solve "
                "extent / (2 (2^b − 1)) ≤ tolerance for the smallest integer b."),
        SubTest("tolerances at the boundary between two bit counts", _fb_boundary, _fb_metric,
                0, "Round b up (ceil), and use 2^b − 1 steps, not 2^b: near the boundary "
                "either slip gives one bit too few or too many."),
        SubTest("coarse tolerances (1–2 bits)", _fb_coarse, _fb_metric, 0,
                "One bit stores the two ends lo and hi: its largest error is extent / 2."),
    ],
    picture=pictures.series(lambda rec: (np.arange(1), np.atleast_1d(rec.ref).astype(float),
                                         np.atleast_1d(rec.out).astype(float)),
                            xlabel="case", ylabel="bits"),
)
def fewest_bits(fn):
    """Check ``fn(extent, tolerance) -> int``: the fewest bits of a range within a tolerance."""
