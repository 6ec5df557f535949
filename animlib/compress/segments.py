"""Segmented streams: the ``method="segments"`` of :func:`~animlib.compress.compress`.

Every sample kept (noisy motion capture), after ACL (uniform sampling,
variable bit rates per track and segment):

1. *Default* tracks (equal to the skeleton's bind pose: BVH bone offsets,
   unit scales) cost nothing; *constant* tracks and constant components are
   stored once as float32.
2. The other components -- rotations *drop W* (folded to ``w >= 0``, ``w``
   rebuilt from the norm), translations -- are range reduced over the clip
   (a float16 range) and quantised with a rate of 0 or 1..24 bits
   (:data:`SEGMENT_LEVELS`) chosen per component and segment of
   :data:`SEGMENT_FRAMES` frames.
3. The rates come from a greedy search through the hierarchy
   (:mod:`animlib.compress.allocator`).
4. Each segment's integer codes are stored in the cheapest of six formats:
   plain codes, or prediction residuals of order 0, 1 or 2 with one fixed
   width or Golomb-Rice coded (:mod:`animlib.compress.entropy`); this is
   lossless, so the error is that of step 3. The sizes are those of the
   encoded streams, decoded again and checked.

Reference: N. Frechette, *Animation Compression Library*,
https://github.com/nfrechette/acl.
"""
from __future__ import annotations

import numpy as np

from animlib import quaternion as quat
from animlib.compress.allocator import _Allocator, _unfold
from animlib.compress.compressed import _TARGETS, CompressedClip, _Stream
from animlib.compress.entropy import (_gamma_bits, integrate_residuals, predict_residuals,
                                      rice_decode, rice_encode, unzigzag, zigzag)
from animlib.skeleton import Pose, Skeleton, forward_kinematics

__all__ = ["SEGMENT_FRAMES", "SEGMENT_LEVELS"]

#: frames per segment of the ``"segments"`` method: the unit of a rate, a value
#: format and a prediction restart. Much longer than ACL's 16 because the
#: segment's heads and headers are paid for less often (the three CMU takes at
#: 120 fps, 0.01 cm: 128 → 22.5:1, 256 → 22.9:1, 512 → 22.1:1). One clip range
#: per component serves all segments: with prediction residuals, a range per
#: segment (8 + 8 bits per component and segment, as ACL does) costs more than
#: it saves (CMU 02_01 at 120 fps: 21.3:1 with, 22.5:1 without).
SEGMENT_FRAMES = 256
#: quantisation levels ``n`` (codes 0..n) per rate index: ``n = 2^b − 1`` for
#: b = 1..24 bits; index 0 = no values (the segment's range midpoint). (Half-bit
#: steps were tried: 2 % larger on the CMU takes.)
SEGMENT_LEVELS = np.array([0] + [(1 << b) - 1 for b in range(1, 25)])
_LEVEL_BITS = np.ceil(np.log2(SEGMENT_LEVELS + 1.0)).astype(int)   # bits of a plain code
_RATE_BITS = 5             # a segment's rate index (0..24) per component
_ORDERS = (0, 1, 2)
_WIDTH_BITS = 5            # width of a residual field, or a Rice parameter
_MODE_BITS = 3             # prediction order (0, 1, 2) x (fixed width, Rice)
_RICE_K = np.arange(0, 21)


def _clip_range(v):
    """Per-component range ``(lo, ext)``, each ``(C,)``, as the decoder holds it: float16
    rounded outwards (float32 when a value does not fit a float16); and its size in bits."""
    vmin, vmax = v.min(axis=1), v.max(axis=1)
    dtype, nbits = (np.float16, 16) if np.abs(v).max() < 6e4 else (np.float32, 32)
    lo = vmin.astype(dtype)
    lo = np.where(lo > vmin, np.nextafter(lo, dtype(-np.inf)), lo)
    ext = (vmax - lo.astype(float)).astype(dtype)
    ext = np.where(lo.astype(float) + ext.astype(float) < vmax,
                   np.nextafter(ext, dtype(np.inf)), ext)
    lo, ext = lo.astype(float), ext.astype(float)
    return lo, np.where(ext > 0, ext, 1.0), 2 * nbits


def _segment_levels(v):
    """Every rate of :data:`SEGMENT_LEVELS`: decoded values and integer codes of the
    components ``v (C, F)``, both ``(C, B, F)`` (rate 0: the range midpoint, code 0)."""
    lo, ext, _ = _clip_range(v)
    lo, ext = lo[:, None], ext[:, None]
    u = np.clip((v - lo) / ext, 0.0, 1.0)
    out = np.empty((v.shape[0], len(SEGMENT_LEVELS), v.shape[1]))
    codes = np.zeros(out.shape, np.int64)
    for i, n in enumerate(SEGMENT_LEVELS):      # 25 rates, vectorised over all values
        if n == 0:
            out[:, i] = lo + 0.5 * ext
        else:
            n = float(n)
            codes[:, i] = np.round(u * n).astype(np.int64)
            out[:, i] = lo + codes[:, i] / n * ext
    return out, codes


def _by_segment(x, starts, segment):
    """``(..., F)`` -> ``(..., S, segment)`` padded with the last value, and the valid mask."""
    F = x.shape[-1]
    idx = starts[:, None] + np.arange(segment)[None]
    valid = idx < F
    return x[..., np.minimum(idx, F - 1)], valid


def _segment_costs(codes, starts, segment):
    """Bits of the values of every component, bit rate and segment, and the cheapest
    of the six value formats: both ``(C, B, S)``.

    Formats: prediction order ``k`` in 0, 1, 2 (:func:`predict_residuals`), the
    residuals after the ``k`` heads stored either with one fixed width
    (``ceil(log2(range + 1))`` bits, after the smallest) or Golomb-Rice coded
    (:func:`rice_encode`) after the rounded median, with the best parameter;
    the width or parameter takes 5 bits, the smallest or the median an Elias
    gamma code of its :func:`zigzag`. The first head takes ``b`` bits, the second
    (order 2) a gamma-coded difference. Order 0 fixed width is plain ``b``-bit codes.
    """
    seg, valid = _by_segment(codes, starts, segment)                 # (C, B, S, L)
    L = valid.sum(axis=1)                                            # (S,)
    b = _LEVEL_BITS[None, :, None]
    costs = [b * L]
    big = np.int64(1) << 62
    for k in _ORDERS:
        r = predict_residuals(seg, k)
        body = valid.copy()
        body[:, :k] = False
        n_body = np.maximum(L - k, 0)
        # heads: the first code in b bits, the second (order 2) as a gamma-coded difference
        head = k * b + (_gamma_bits(zigzag(r[..., 1])) - b if k == 2 else 0) + _WIDTH_BITS
        if k:
            hi = np.where(body, r, -big).max(axis=-1)
            lo = np.where(body, r, big).min(axis=-1)
            rng = np.where(hi >= lo, hi - lo, 0)
            width = np.ceil(np.log2(rng + 1.0))
            lo = np.where(hi >= lo, lo, 0)                           # empty bodies
            costs.append(np.where(L > k, head + _gamma_bits(zigzag(lo)) + n_body * width,
                                  b * L + 1e9))
        # Rice after the rounded median of the body (gamma coded)
        rb = np.where(body, r, np.nan)
        rb = np.where(body.any(axis=-1, keepdims=True), rb, 0.0)     # empty bodies: 0
        med = np.round(np.nanmedian(rb, axis=-1)).astype(np.int64)
        z = np.where(body, zigzag(r - med[..., None]), 0)
        rice = np.full(z.shape[:-1], np.inf)
        for kk in _RICE_K:                         # ~20 parameters, vectorised over all
            rice = np.minimum(rice, np.where(body, (z >> kk) + 1 + kk, 0).sum(axis=-1))
        rice = rice + _gamma_bits(zigzag(med))
        costs.append(np.where(L > k, head + rice, b * L + 1e9))
    costs = np.stack(np.broadcast_arrays(*costs)).astype(float)      # (formats, C, B, S)
    costs[:, :, 0] = 0                                               # rate 0: no values
    return costs.min(axis=0), costs.argmin(axis=0)


def _encode_segments(codes, bits, fmt, starts):
    """Encode the chosen codes of every component and segment in its value format
    (see :func:`_segment_costs`), decode them again and count the bits.

    A loop over components and segments (an offline step), vectorised over the
    samples of a segment: the residuals, the Rice streams (:func:`rice_encode`)
    and their decoding are array operations.

    Returns
    -------
    nbits : int
        Bits of all value streams (heads, widths or Rice parameters, offsets, values).
    decoded : ndarray of int, shape (C, F)
        The codes rebuilt from the streams (equal to ``codes``; checked).
    """
    C, F = codes.shape
    ends = np.append(starts[1:], F)
    decoded = np.zeros_like(codes)
    total = 0
    for c in range(C):
        for s, (a, e) in enumerate(zip(starts, ends, strict=True)):
            b, f = int(_LEVEL_BITS[bits[c, s]]), int(fmt[c, s])
            x = codes[c, a:e]
            if bits[c, s] == 0:
                continue                                  # rate 0: no values
            if f == 0:                                    # plain b-bit codes
                total += b * len(x)
                decoded[c, a:e] = x
                continue
            order, rice = {1: (0, True), 2: (1, False), 3: (1, True), 4: (2, False),
                           5: (2, True)}[f]
            r = predict_residuals(x, order)
            head, body = r[:order], r[order:]
            total += order * b + _WIDTH_BITS
            if order == 2:
                total += int(_gamma_bits(zigzag(head[1]))) - b
            if rice:
                med = int(np.round(np.median(body)))
                z = zigzag(body - med)
                k = int(np.argmin([((z >> kk) + 1 + kk).sum() for kk in _RICE_K]))
                unary, low = rice_encode(z, k)
                total += int(_gamma_bits(zigzag(med))) + len(unary) + len(low)
                body_back = unzigzag(rice_decode(unary, low, k, len(z))) + med
            else:
                lo = int(body.min())
                width = int(np.ceil(np.log2(body.max() - lo + 1.0)))
                total += int(_gamma_bits(zigzag(lo))) + width * len(body)
                body_back = (body - lo) + lo              # stored as width-bit offsets
            back = integrate_residuals(np.concatenate([head, body_back]), order)
            if not np.array_equal(back, x):               # pragma: no cover - a bug
                raise RuntimeError("segment codes do not round-trip")
            decoded[c, a:e] = back
    return int(total), decoded


def _compress_segments(skeleton: Skeleton, pose: Pose, fps, tolerance, shell_distance, name,
                       segment=SEGMENT_FRAMES, rebalance=True):
    """Uniformly sampled streams, one range per component, hierarchical bit allocation."""
    F, J = pose.shape[0], pose.n_joints
    starts = np.arange(0, F, segment)
    bind = skeleton.bind
    rot = np.swapaxes(pose.rotation, 0, 1)
    rot = np.where(rot[..., :1] < 0, -rot, rot)                      # w >= 0: drop W
    raw = {"rotation": rot, "translation": np.swapaxes(pose.translation, 0, 1),
           "scale": np.swapaxes(pose.scale, 0, 1)}                  # (J, F, D)
    default = {"rotation": bind.rotation, "translation": bind.translation, "scale": bind.scale}
    values = {k: raw[k].copy() for k in _TARGETS}
    constant, comps, const_bits = {}, [], 128 + 2 * 3 * J           # header, track kinds
    folded = np.zeros(J, bool)
    for tgt in _TARGETS:
        x = raw[tgt]
        d = default[tgt]
        if tgt == "rotation":
            d = np.where(d[..., :1] < 0, -d, d)
        is_def = np.abs(x - d[:, None]).max(axis=(1, 2)) <= 1e-7
        ptp = np.ptp(x, axis=1)                                         # (J, D)
        is_const = ~is_def & (ptp.max(axis=1) <= 1e-7)
        cj = np.flatnonzero(is_def | is_const)
        c = np.where(is_def[:, None], d, x[:, 0])[cj].astype(np.float32).astype(float)
        if tgt == "rotation":
            c /= np.linalg.norm(c, axis=-1, keepdims=True)
        if len(cj):
            constant[tgt] = (cj, c)
            values[tgt][cj] = c[:, None]
        const_bits += int(is_const.sum()) * 32 * x.shape[-1]
        for j in np.flatnonzero(~(is_def | is_const)):
            first = 1 if tgt == "rotation" else 0
            if tgt == "rotation":
                folded[j] = True
            const_bits += x.shape[-1] - first                            # component flags
            for k in range(first, x.shape[-1]):
                if ptp[j, k] <= 1e-7:
                    values[tgt][j, :, k] = np.float32(x[j, 0, k])
                    const_bits += 32
                else:
                    comps.append((tgt, int(j), k))
    model_raw = forward_kinematics(skeleton, pose)
    if comps:
        v = np.stack([raw[t][j][:, k] for t, j, k in comps])
        dec, codes = _segment_levels(v)
        cost, fmt = _segment_costs(codes, starts, segment)
        levels_of = list(dec)
        for (t, j, k), lv in zip(comps, levels_of, strict=True):
            values[t][j][:, k] = lv[-1]                                  # start: the top rate
        alloc = _Allocator(skeleton, model_raw, values, comps, folded, starts,
                           tolerance * (1 - 1e-9), shell_distance, top=len(SEGMENT_LEVELS) - 1)
        bits = alloc.run(levels_of, cost, rebalance=None if rebalance else 0)
        rows, cols = np.arange(len(comps))[:, None], np.arange(len(starts))[None]
        seg_of = np.searchsorted(starts, np.arange(F), side="right") - 1
        chosen = codes[rows, bits[:, seg_of], np.arange(F)[None]]      # (C, F)
        value_bits, decoded = _encode_segments(chosen, bits, fmt[rows, bits, cols], starts)
        # the decoder's values, from the decoded codes (bit-identical to the allocator's)
        lo, ext, range_bits = _clip_range(v)
        lo, ext = lo[:, None], ext[:, None]
        n = SEGMENT_LEVELS[bits[:, seg_of]].astype(float)
        back = np.where(n > 0, lo + decoded / np.maximum(n, 1) * ext, lo + 0.5 * ext)
        for (t, j, k), x in zip(comps, back, strict=True):
            values[t][j][:, k] = x
        stream_bits = value_bits + len(comps) * (range_bits
                                                 + len(starts) * (_RATE_BITS + _MODE_BITS))
    else:
        bits, stream_bits = np.zeros((0, len(starts)), int), 0
    streams = {}
    for tgt in _TARGETS:
        aj = np.array(sorted({j for t, j, _ in comps if t == tgt}), dtype=int)
        if not len(aj):
            continue
        v = values[tgt][aj]
        if tgt == "rotation":
            v = quat.align_signs(_unfold(v[..., 1:]), axis=1)
        streams[tgt] = _Stream(tgt, aj, [None] * len(aj), np.arange(len(aj) + 1) * F,
                               np.tile(np.arange(F), len(aj)), v.reshape(-1, v.shape[-1]),
                               segmented=np.ones(len(aj), bool))
    return CompressedClip(F, J, fps, constant, streams, name=name, method="segments",
                          size_bits=const_bits + stream_bits, components=comps, bit_rates=bits)
