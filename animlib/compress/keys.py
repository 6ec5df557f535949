"""Keyframe reduction: the ``method="keys"`` of :func:`~animlib.compress.compress`.

For smooth clips:

1. Each channel gets a tolerance scaled by its *lever* (the farthest
   descendant vertex); constant channels are stored once.
2. Quantisation (:mod:`animlib.compress.quantize`): rotations as *smallest
   three*, translations and scales range reduced; the bits per channel are the
   fewest that keep the error under a third of its tolerance.
3. Keyframe reduction per channel (:func:`reduce_keys`): the frame of worst
   error in each span becomes a key until the cubic through the keys
   (non-uniform Catmull-Rom, :func:`cubic_through_keys`) stays within the
   channel's tolerance (Douglas-Peucker-style, vectorised). A channel for
   which keeping every frame in segments with their own ranges and bit rates
   is smaller stores that instead.
4. Verification by the shell metric; channel tolerances are tightened and
   steps 2--4 repeat if it fails.
"""
from __future__ import annotations

import numpy as np

from animlib import quaternion as quat
from animlib.compress.compressed import _TARGETS, CompressedClip, _measured, _Stream
from animlib.compress.metric import _levers
from animlib.compress.quantize import (_align, _channel_error, _choose_bits,
                                       _choose_segment_bits, _quantize, _quantize_segmented,
                                       _segmented_nbits)
from animlib.skeleton import Pose, Skeleton

__all__ = ["cubic_through_keys", "reduce_keys"]


def _neighbour_keys(mask):
    """Previous key (<= f) and next key (> f, or f itself at the last key) per frame."""
    C, F = mask.shape
    ar = np.arange(F)
    prev = np.maximum.accumulate(np.where(mask, ar, -1), axis=1)
    nxt_incl = np.minimum.accumulate(np.where(mask, ar, F)[:, ::-1], axis=1)[:, ::-1]
    nxt = np.concatenate([nxt_incl[:, 1:], np.full((C, 1), F)], axis=1)
    return prev, nxt


def cubic_through_keys(values, mask) -> np.ndarray:
    """Evaluate, at every frame, the cubic curve through the key frames of ``mask``.

    Non-uniform Catmull-Rom: cubic Hermite segments with tangents
    ``(p[k+1] − p[k−1]) / (f[k+1] − f[k−1])`` (one-sided at the end keys).

    Parameters
    ----------
    values : ndarray, shape (C, F, D)
        Values of ``C`` channels at every frame ``0 … F−1``; only the key frames
        are used.
    mask : ndarray of bool, shape (C, F)
        Key frames; the first and last frame must be keys.

    Returns
    -------
    ndarray, shape (C, F, D)
        The curve at every frame (rotations are not normalised).

    See Also
    --------
    reduce_keys
    """
    C, F, D = values.shape
    prev, nxt = _neighbour_keys(mask)
    i0 = prev
    i1 = np.where(nxt >= F, prev, nxt)
    # neighbours of the keys for the tangents
    rows = np.arange(C)[:, None]
    i0p = np.where(i0 > 0, prev[rows, np.maximum(i0 - 1, 0)], i0)
    i1n = np.where(i1 < F - 1, nxt[rows, np.minimum(i1, F - 1)], i1)
    i1n = np.where(i1n >= F, i1, i1n)

    def take(i):
        return values[rows, i]

    p0, p1, pp, pn = take(i0), take(i1), take(i0p), take(i1n)
    h = (i1 - i0).astype(float)
    hs = np.where(h > 0, h, 1.0)
    m0 = (p1 - pp) / np.maximum(i1 - i0p, 1)[..., None]
    m1 = (pn - p0) / np.maximum(i1n - i0, 1)[..., None]
    u = ((np.arange(F)[None] - i0) / hs)[..., None]
    u2, u3 = u * u, u * u * u
    out = ((2 * u3 - 3 * u2 + 1) * p0 + (-2 * u3 + 3 * u2) * p1
           + (u3 - 2 * u2 + u) * m0 * hs[..., None] + (u3 - u2) * m1 * hs[..., None])
    return np.where((h == 0)[..., None], p0, out)


def reduce_keys(target: str, values, raw, tol, *, max_iterations: int | None = None):
    """Choose key frames per channel so the cubic through them stays within ``tol``.

    Parameters
    ----------
    target : {"rotation", "translation", "scale"}
        Rotations are measured by angle (radians), the others by distance.
    values : ndarray, shape (C, F, D)
        The (quantised) values the keys will hold; rotations sign-aligned in time.
    raw : ndarray, shape (C, F, D)
        What the curve must reproduce.
    tol : ndarray, shape (C,)
        Largest error per channel (radians for rotations, else the unit of
        ``raw``).
    max_iterations : int, optional
        Rounds of key insertion (default ``F``: until within the tolerance).

    Returns
    -------
    mask : ndarray of bool, shape (C, F)
        The key frames.
    error : ndarray, shape (C, F)
        The channel error of the final curve at every frame.

    See Also
    --------
    cubic_through_keys
    """
    C, F, _ = values.shape
    mask = np.zeros((C, F), bool)
    mask[:, [0, F - 1]] = True
    tol = np.asarray(tol, float)[:, None]
    for _ in range(max_iterations or F):
        err = _channel_error(target, cubic_through_keys(values, mask), raw)
        bad = (err > tol) & ~mask
        if not bad.any():
            break
        seg = np.cumsum(mask, axis=1)
        gid = (np.arange(C)[:, None] * (F + 1) + seg).ravel()
        e = np.where(mask, -1.0, err).ravel()
        order = np.lexsort((-e, gid))
        first = order[np.r_[True, gid[order][1:] != gid[order][:-1]]]
        first = first[bad.ravel()[first]]
        mask.ravel()[first] = True
    return mask, err


def _compress_keys(skeleton: Skeleton, pose: Pose, fps, tolerance, shell_distance, name,
                   max_rounds):
    """Keyframe reduction per channel with lever-scaled channel tolerances (steps 1--4)."""
    F, J = pose.shape[0], pose.n_joints
    raw = {"rotation": np.swapaxes(quat.align_signs(pose.rotation, axis=0), 0, 1),
           "translation": np.swapaxes(pose.translation, 0, 1),
           "scale": np.swapaxes(pose.scale, 0, 1)}                  # (J, F, D)
    lever = _levers(skeleton, pose, shell_distance)
    beta = 0.7
    best = None
    for _ in range(max_rounds):
        tol = {"rotation": beta * tolerance / lever,
               "translation": np.full(J, beta * tolerance),
               "scale": beta * tolerance / lever}
        constant, streams = {}, {}
        for tgt in _TARGETS:
            x = raw[tgt]
            dev = _channel_error(tgt, x, x[:, :1]).max(axis=1)
            const = dev <= tol[tgt]
            cj = np.flatnonzero(const)
            if len(cj):
                c = x[cj, 0].astype(np.float32).astype(float)
                if tgt == "rotation":
                    c /= np.linalg.norm(c, axis=-1, keepdims=True)
                constant[tgt] = (cj, c)
            aj = np.flatnonzero(~const)
            if not len(aj):
                continue
            xa, ta = x[aj], tol[tgt][aj]
            # option A: coarse keys, a third of the budget for quantisation
            bits = _choose_bits(tgt, xa, ta / 3)
            xq = _align(tgt, _quantize(tgt, xa, bits))
            mask, _ = reduce_keys(tgt, xq, xa, ta)
            # option B: every frame a key, segmented range reduction, the whole
            # budget for quantisation
            bits_b = _choose_segment_bits(tgt, xa, ta)
            cost_a = mask.sum(1) * (3 * bits + (2 if tgt == "rotation" else 0)) + \
                np.minimum(F, mask.sum(1) * int(np.ceil(np.log2(F))))
            cost_b = _segmented_nbits(bits_b, F)
            use_b = cost_b < cost_a
            bits = [bits_b[c] if use_b[c] else bits[c] for c in range(len(aj))]
            if use_b.any():
                xq[use_b] = _align(tgt, _quantize_segmented(tgt, xa[use_b], bits_b[use_b]))
                mask[use_b] = True
            counts = mask.sum(axis=1)
            streams[tgt] = _Stream(tgt, aj, bits, np.concatenate([[0], np.cumsum(counts)]),
                                   np.nonzero(mask)[1], xq[mask], segmented=use_b)
        cc = CompressedClip(F, J, fps, constant, streams, name=name, method="keys")
        cc = _measured(cc, skeleton, pose, shell_distance=shell_distance)
        if cc.max_error <= tolerance:
            return cc
        best = cc
        beta *= 0.7 * min(1.0, tolerance / cc.max_error) ** 0.5
    return best
