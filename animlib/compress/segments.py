"""Segmented streams: the ``method="segments"`` of :func:`~animlib.compress.compress`.

Every sample kept (noisy motion capture), after ACL (uniform sampling,
variable bit rates per track and segment):

1. *Identity* tracks (no rotation, zero translation, unit scale) cost 2 bits;
   *constant* tracks (the BVH bone offsets, joints that never rotate) and the
   constant components of animated tracks are stored once, as integer codes on
   one fine grid (:func:`~animlib.compress.container.const_rate`: a step of at
   most 1/64 of the tolerance; a constant rotation as its three smaller
   components and the index of its largest), so the bytes need no skeleton.
   The allocator of step 3 starts from these rounded values: their error is
   inside the measured one.
2. The other components -- rotations *drop W* (folded to ``w >= 0``, ``w``
   rebuilt from the norm), translations -- are quantised as integer codes
   ``round(value / step)`` with a step of :data:`SEGMENT_STEPS` (half a bit
   apart) chosen per component and segment of :data:`SEGMENT_FRAMES` frames;
   no range is stored (a value is ``code · step``).
3. The steps come from a greedy search through the hierarchy
   (:mod:`animlib.compress.allocator`) against the measured shell error; where a few
   frames stop a coarser step, their codes may move one step from the nearest
   (the *rounding search*).
4. Each segment's integer codes are stored in the cheapest of six formats:
   prediction residuals of order 0, 1 or 2 (continued across segments) with one
   fixed width or Golomb-Rice coded (:mod:`animlib.compress.entropy`), less a
   weighted sum of the same residuals of related components already decoded --
   the other components of the joint, its nearest rotating ancestor, its
   neighbour under that ancestor -- where that is smaller (motion-capture noise is
   shared between them; see *cross prediction* in
   :mod:`animlib.compress.container`); this is lossless, so the error is that of
   step 3.
5. Everything is written as the clip's byte string
   (:mod:`animlib.compress.container`), which :func:`~animlib.compress.compress`
   decodes again to measure the error.

Reference: N. Frechette, *Animation Compression Library*,
https://github.com/nfrechette/acl.
"""
from __future__ import annotations

import numpy as np

from animlib.compress.allocator import _Allocator
from animlib.compress.compressed import _TARGETS
from animlib.compress.container import STEPS, bind_hash, const_rate, encode, rebuild_largest
from animlib.compress.entropy import _gamma_bits, predict_residuals, zigzag
from animlib.skeleton import Pose, Skeleton, forward_kinematics

__all__ = ["SEGMENT_FRAMES", "SEGMENT_STEPS"]

#: frames per segment of the ``"segments"`` method: the unit of a step and a value
#: format. Much longer than ACL's 16 because a segment's step, format and coding
#: parameters are paid for less often: the three CMU takes at 0.01 cm, 24 fps: 16 frames
#: → 17.8:1, 32 → 19.2:1, 64 → 20.3:1, 256 → 20.8:1; 120 fps: 64 → 30.7:1, 128 → 31.5:1,
#: 256 → 31.8:1, 512 → 31.4:1 (the steps adapt less over time, but the headers cost more
#: than that buys).
SEGMENT_FRAMES = 256
#: quantisation step per rate index (:data:`animlib.compress.container.STEPS`): codes are
#: ``round(value / step)``, values ``code · step``; the finest rate is the allocator's start.
SEGMENT_STEPS = STEPS
_ORDERS = (0, 1, 2)
_WIDTH_BITS = 5            # width of a residual field, or a Rice parameter
_MODE_BITS = 3             # prediction order (0, 1, 2) x (fixed width, Rice)
_RICE_K = np.arange(0, 21)


def _segment_levels(v):
    """Every rate of :data:`SEGMENT_STEPS`: decoded values and integer codes of the
    components ``v (C, F)``, both ``(C, B, F)``."""
    codes = np.round(v[:, None, :] / SEGMENT_STEPS[None, :, None]).astype(np.int64)
    return codes * SEGMENT_STEPS[None, :, None], codes


def _by_segment(x, starts, segment):
    """``(..., F)`` -> ``(..., S, segment)`` padded with the last value, and the valid mask."""
    F = x.shape[-1]
    idx = starts[:, None] + np.arange(segment)[None]
    valid = idx < F
    return x[..., np.minimum(idx, F - 1)], valid


def _sized_bits(z):
    """Bits of :meth:`~animlib.compress.bitio.BitWriter.write_sized`: 6 + bit length."""
    return 6 + np.ceil(np.log2(np.asarray(z, float) + 1.0))


def _segment_costs(codes, starts, segment):
    """Bits of the values of every component, rate and segment, and the cheapest of the six
    value formats: both ``(C, B, S)`` (an estimate for the allocator; the writer chooses
    the format again from the exact residuals, :func:`~animlib.compress.container.encode`).

    Formats ``2 k + rice``: prediction order ``k`` in 0, 1, 2 (:func:`predict_residuals`),
    continued across segments (the previous segment's last codes, in this segment's step,
    predict its first ones), so only the first segment has heads (the first code, and for
    order 2 the first difference, after :func:`zigzag` as a 6-bit length and their bits);
    the residuals either at one fixed width after their smallest value
    (``ceil(log2(range + 1))`` bits each) or Golomb-Rice coded (:func:`rice_encode`) after
    their rounded median, with the best parameter; the width or parameter takes 5 bits, the
    smallest like a head, the median an Elias gamma code of its :func:`zigzag`.
    """
    idx = starts[:, None] + np.arange(segment)[None]                 # (S, L) frames
    costs = []
    big = np.int64(1) << 62
    for k in _ORDERS:
        r_full = predict_residuals(codes, k)                         # (C, B, F)
        r, valid = _by_segment(r_full, starts, segment)              # (C, B, S, L)
        is_head = valid & (idx < k)
        body = valid & ~is_head
        n_body = body.sum(axis=-1)
        head = _WIDTH_BITS + np.where(is_head, _sized_bits(zigzag(r)), 0).sum(axis=-1)
        ok = (idx[:, 0] > 0) | (valid.sum(axis=-1) > k)              # segment 0 needs L > k
        hi = np.where(body, r, -big).max(axis=-1)
        lo = np.where(body, r, big).min(axis=-1)
        rng = np.where(hi >= lo, hi - lo, 0)
        width = np.ceil(np.log2(rng + 1.0))
        lo = np.where(hi >= lo, lo, 0)                               # empty bodies
        costs.append(np.where(ok, head + _sized_bits(zigzag(lo)) + n_body * width, 1e18))
        rb = np.where(body, r, np.nan)
        rb = np.where(body.any(axis=-1, keepdims=True), rb, 0.0)     # empty bodies: 0
        med = np.round(np.nanmedian(rb, axis=-1)).astype(np.int64)
        z = np.where(body, zigzag(r - med[..., None]), 0)
        rice = np.full(z.shape[:-1], np.inf)
        for kk in _RICE_K:                         # ~20 parameters, vectorised over all
            rice = np.minimum(rice, np.where(body, (z >> kk) + 1 + kk, 0).sum(axis=-1))
        costs.append(np.where(ok, head + rice + _gamma_bits(zigzag(med)), 1e18))
    costs = np.stack(np.broadcast_arrays(*costs)).astype(float)      # (formats, C, B, S)
    costs += _MODE_BITS
    return costs.min(axis=0), costs.argmin(axis=0)


def _compress_segments(skeleton: Skeleton, pose: Pose, fps, tolerance, shell_distance, name,
                       segment=SEGMENT_FRAMES, rebalance=False, rounding="search") -> bytes:
    """Uniformly sampled streams, one range per component, hierarchical bit allocation;
    returns the clip's byte string (:mod:`animlib.compress.container`)."""
    F, J = pose.shape[0], pose.n_joints
    starts = np.arange(0, F, segment)
    rot = np.swapaxes(pose.rotation, 0, 1)
    rot = np.where(rot[..., :1] < 0, -rot, rot)                      # w >= 0: drop W
    raw = {"rotation": rot, "translation": np.swapaxes(pose.translation, 0, 1),
           "scale": np.swapaxes(pose.scale, 0, 1)}                  # (J, F, D)
    identity = {"rotation": [1.0, 0, 0, 0], "translation": [0.0] * 3, "scale": [1.0] * 3}
    c_rate = const_rate(tolerance)
    c_step = STEPS[c_rate]
    values = {k: raw[k].copy() for k in _TARGETS}
    kinds = np.zeros((3, J), int)
    const_codes, const_index, flags, comp_codes, comps = {}, None, {}, {}, []
    folded = np.zeros(J, bool)
    for ti, tgt in enumerate(_TARGETS):
        x = raw[tgt]
        d = np.asarray(identity[tgt])
        is_def = np.abs(x - d).max(axis=(1, 2)) <= 1e-7
        ptp = np.ptp(x, axis=1)                                         # (J, D)
        is_const = ~is_def & (ptp.max(axis=1) <= 1e-7)
        kinds[ti] = np.where(is_def, 0, np.where(is_const, 1, 2))
        values[tgt][is_def] = d
        cj = np.flatnonzero(is_const)
        c = x[cj, 0]
        if tgt == "rotation":                    # the three smaller components
            c = c / np.linalg.norm(c, axis=-1, keepdims=True)
            big = np.abs(c).argmax(axis=-1)
            c = np.where(c[np.arange(len(c)), big][:, None] < 0, -c, c)
            keep = np.arange(4)[None] != big[:, None]
            const_index = big
            codes = np.round(c[keep].reshape(-1, 3) / c_step).astype(np.int64)
            c = rebuild_largest(codes * c_step, big)
        else:
            codes = np.round(c / c_step).astype(np.int64)
            c = codes * c_step
        const_codes[tgt] = codes.reshape(-1, 3)
        values[tgt][cj] = c[:, None]
        aj = np.flatnonzero(~(is_def | is_const))
        first = 1 if tgt == "rotation" else 0
        flags[tgt] = ptp[aj, first:first + 3] > 1e-7
        comp_codes[tgt] = np.round(x[aj, 0, first:first + 3] / c_step).astype(np.int64)
        comp_constants = comp_codes[tgt] * c_step
        for i, j in enumerate(aj):
            if tgt == "rotation":
                folded[j] = True
            for k in range(first, first + 3):
                if not flags[tgt][i, k - first]:
                    values[tgt][j, :, k] = comp_constants[i, k - first]
                else:
                    comps.append((tgt, int(j), k))
    model_raw = forward_kinematics(skeleton, pose)
    seg_of = np.searchsorted(starts, np.arange(F), side="right") - 1
    base = {k: v.copy() for k, v in values.items()}

    def allocate(v):
        dec, codes = _segment_levels(v)
        cost, _ = _segment_costs(codes, starts, segment)
        levels_of = list(dec)
        vals = {k: x.copy() for k, x in base.items()}
        for (t, j, k), lv in zip(comps, levels_of, strict=True):
            vals[t][j][:, k] = lv[-1]                                    # start: the top rate
        alloc = _Allocator(skeleton, model_raw, vals, comps, folded, starts,
                           tolerance * (1 - 1e-9), shell_distance, top=len(SEGMENT_STEPS) - 1,
                           search=rounding == "search")
        bits = alloc.run(levels_of, cost, rebalance=None if rebalance else 0)
        chosen = np.stack([np.round(alloc.values[t][j][:, k] / SEGMENT_STEPS[bits[c, seg_of]])
                           for c, (t, j, k) in enumerate(comps)]).astype(np.int64)
        return bits, chosen

    def write(bits, chosen):
        return encode(n_frames=F, n_joints=J, fps=fps, segment=segment, name=name,
                      skeleton_hash=bind_hash(skeleton), parents=skeleton.parents,
                      kinds=kinds, const_rate=c_rate,
                      const_index=const_index, const_codes=const_codes, flags=flags,
                      comp_codes=comp_codes, rates=bits, codes=chosen)

    if not comps:
        return write(np.zeros((0, len(starts)), int), np.zeros((0, F), int))
    v = np.stack([raw[t][j][:, k] for t, j, k in comps])
    return write(*allocate(v))
