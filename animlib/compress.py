"""Channel compression of animation clips (the lecture's "komprese kanálů").

A game holds thousands of clips; stored raw, every joint costs 10 floats per
sample (scale 3, rotation 4, translation 3). This module compresses a densely
sampled clip the way runtimes such as ACL (Animation Compression Library) and
ozz-animation do, and measures the error the way ACL does.

Two methods (:func:`compress` runs both by default and keeps the smaller clip
within the tolerance):

Error metric (both)
-------------------
Not per channel but on *virtual vertices*: three points at a shell distance
(ACL's default 3 cm) along each joint's axes, moved to model space through the
whole hierarchy (:func:`shell_error`). A rotation error near the root moves
every descendant. The tolerance bounds the *largest* error over all joints and
frames of the decompressed clip (measured, not estimated).

``method="keys"`` -- keyframe reduction (smooth clips)
-----------------------------------------------------
1. Each channel gets a tolerance scaled by its *lever* (the farthest
   descendant vertex); constant channels are stored once.
2. Quantisation: rotations as *smallest three* (drop the largest component,
   2 bits say which), translations and scales range reduced; the bits per
   channel are the fewest that keep the error under a third of its tolerance.
3. Keyframe reduction per channel: the frame of worst error in each span
   becomes a key until the cubic through the keys (non-uniform Catmull-Rom)
   stays within the channel's tolerance (Douglas-Peucker-style, vectorised).
4. Verification by the shell metric; channel tolerances are tightened and
   steps 2--4 repeat if it fails.

``method="segments"`` -- every sample kept (noisy motion capture)
-----------------------------------------------------------------
After ACL (uniform sampling, variable bit rates per track and segment):

1. *Default* tracks (equal to the skeleton's bind pose: BVH bone offsets,
   unit scales) cost nothing; *constant* tracks and constant components are
   stored once as float32.
2. The other components -- rotations *drop W* (folded to ``w >= 0``, ``w``
   rebuilt from the norm), translations -- are range reduced over the clip
   (a float16 range) and quantised with a rate of 0 or 1..24 bits chosen per
   component and segment of :data:`SEGMENT_FRAMES` frames.
3. The rates come from a greedy search through the hierarchy
   (:class:`_Allocator`): from the top rate, a round robin lowers each
   component one step wherever the largest shell error of its joint's subtree
   (recomputed by forward kinematics of that subtree only, its parent's
   matrices being exact for the current state) stays within the tolerance;
   then a rebalancing pass raises one component (a root rotation buys budget
   for every descendant) and lowers all the others again while the clip
   shrinks. Leaf joints such as the thumbs, whose vertices sit 3 cm from
   them, end up with few bits; the hips with many.
4. Each segment's integer codes are stored in the cheapest of six formats:
   plain codes, or prediction residuals of order 0, 1 or 2
   (:func:`predict_residuals`) with one fixed width or Golomb-Rice coded
   (:func:`rice_encode`); this is lossless, so the error is that of step 3.
   The sizes are those of the encoded streams, decoded again and checked.

Decompression
-------------
:meth:`CompressedClip.sample` is vectorised over channels and times: one
``searchsorted`` over the keys of all channels, a Hermite segment, a
normalisation. The clip holds its decoded values; decoding the segment
streams is a cumulative sum per prediction order (:func:`integrate_residuals`)
and, for Rice codes, a search of the zeros of the unary stream
(:func:`rice_decode`) -- array operations, no loop over samples.

Sizes are counted in bits (:meth:`CompressedClip.nbytes`); the raw size is
``frames × joints × 10 × 4`` bytes, as ACL counts it.

References: N. Frechette, *Animation Compression Library*,
https://github.com/nfrechette/acl (its error metric; on the CMU database at
24 fps, v2.1.0: 21.77:1 with a 0.01 cm threshold per clip, a max error of
0.0495 cm and a 99th percentile of 0.0089 cm); quaternion smallest-three after
J. Blow, "Hacking Quaternions", Game Developer, 2002; R. F. Rice, "Some
practical universal noiseless coding techniques", JPL Publication 79-22, 1979.
"""
from __future__ import annotations

import sys
from dataclasses import dataclass

import numpy as np

from animlib._validate import as_float_array
from animlib.clip import align_signs
from animlib.skeleton import Pose, Skeleton, forward_kinematics

__all__ = [
    "SHELL_DISTANCE", "shell_points", "shell_error", "quantize_rotations",
    "dequantize_rotations", "quantize_range", "dequantize_range", "reduce_keys",
    "cubic_through_keys", "CompressedClip", "compress", "report", "raw_nbytes",
    "predict_residuals", "integrate_residuals", "zigzag", "unzigzag", "rice_encode",
    "rice_decode", "SEGMENT_FRAMES", "SEGMENT_LEVELS",
]

#: ACL's default virtual-vertex distance, 3 cm, in metres.
SHELL_DISTANCE = 0.03
_TARGETS = ("rotation", "translation", "scale")
_DIM = {"rotation": 4, "translation": 3, "scale": 3}
_BITS = tuple(range(4, 25))
_SQRT2 = np.sqrt(2.0)


def raw_nbytes(n_frames: int, n_joints: int) -> int:
    """Raw size of a clip: 10 float32 per joint per sample (ACL's convention)."""
    return int(n_frames) * int(n_joints) * 10 * 4


# =========================================================================== error metric

def shell_points(distance: float = SHELL_DISTANCE) -> np.ndarray:
    """The three virtual vertices of a joint, ``distance`` along its x, y, z axes: (3, 4)."""
    return np.hstack([np.eye(3) * float(distance), np.ones((3, 1))])


def shell_error(skeleton: Skeleton, raw: Pose, lossy: Pose,
                distance: float = SHELL_DISTANCE) -> np.ndarray:
    """ACL's error: distance of virtual vertices between raw and lossy poses, in model space.

    Each joint carries three vertices at ``distance`` along its local axes
    (ACL's *shell distance*); both poses go through forward kinematics and the
    error of a joint in a frame is its largest vertex displacement.

    Parameters
    ----------
    skeleton : Skeleton
    raw, lossy : Pose, frame shape (...)
    distance : float
        Shell distance in the skeleton's length unit (3 cm = 0.03 m).

    Returns
    -------
    ndarray, shape (..., J)
        In the skeleton's length unit.
    """
    a = forward_kinematics(skeleton, raw)
    b = forward_kinematics(skeleton, lossy)
    v = shell_points(distance).T                       # (4, 3) columns
    d = (a - b)[..., :3, :] @ v                        # (..., J, 3, 3): column k = vertex k
    return np.sqrt((d * d).sum(axis=-2)).max(axis=-1)


def _levers(skeleton: Skeleton, pose: Pose, distance: float) -> np.ndarray:
    """Per joint: the farthest distance from it to a descendant's vertex, over frames (J,)."""
    pos = forward_kinematics(skeleton, pose)[..., :3, 3].reshape(-1, skeleton.n_joints, 3)
    J = skeleton.n_joints
    lever = np.zeros(J)
    # ancestor matrix (J, J): anc[a, k] = a is k or an ancestor of k (one pass per level)
    anc = np.eye(J, dtype=bool)
    par = skeleton.parents
    for idx in skeleton.levels[1:]:
        anc[:, idx] |= anc[:, par[idx]]
    for a in range(J):  # J is small (tens); the work inside is vectorised over frames
        k = np.flatnonzero(anc[a])
        lever[a] = np.linalg.norm(pos[:, k] - pos[:, a:a + 1], axis=-1).max()
    return lever + distance * np.sqrt(3.0)


# =========================================================================== quantisation

def quantize_rotations(q, bits: int):
    """Smallest-three quantisation of unit quaternions.

    The largest-magnitude component is dropped (made positive: q ≡ −q) and
    recovered as ``sqrt(1 − a² − b² − c²)``; the other three lie in
    ``[−1/√2, 1/√2]`` and are stored as unsigned ``bits``-bit integers.

    Returns
    -------
    index : ndarray of uint8, shape (...)
        Which component was dropped.
    codes : ndarray of uint32, shape (..., 3)
    """
    q = as_float_array(q, "q", trailing=(4,))
    bits = int(bits)
    if not 2 <= bits <= 24:
        raise ValueError(f"bits: expected 2..24, got {bits}")
    i = np.argmax(np.abs(q), axis=-1)
    sign = np.where(np.take_along_axis(q, i[..., None], -1) < 0, -1.0, 1.0)
    q = q * sign
    keep = np.array([[1, 2, 3], [0, 2, 3], [0, 1, 3], [0, 1, 2]])[i]
    rest = np.take_along_axis(q, keep, -1)
    n = (1 << bits) - 1
    codes = np.round((np.clip(rest * _SQRT2, -1, 1) + 1) * 0.5 * n).astype(np.uint32)
    return i.astype(np.uint8), codes


def dequantize_rotations(index, codes, bits: int) -> np.ndarray:
    """Inverse of :func:`quantize_rotations`: unit quaternions ``(..., 4)``."""
    n = (1 << int(bits)) - 1
    rest = (np.asarray(codes, float) / n * 2 - 1) / _SQRT2
    big = np.sqrt(np.maximum(1.0 - (rest * rest).sum(-1), 0.0))
    i = np.asarray(index, int)
    out = np.empty(rest.shape[:-1] + (4,))
    keep = np.array([[1, 2, 3], [0, 2, 3], [0, 1, 3], [0, 1, 2]])[i]
    np.put_along_axis(out, keep, rest, -1)
    np.put_along_axis(out, i[..., None], big[..., None], -1)
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


def quantize_range(x, bits: int, lo=None, extent=None):
    """Range-reduced fixed-point quantisation along axis ``-2`` (samples).

    ``u = (x − lo) / extent`` in ``[0, 1]`` stored in ``bits`` bits per component;
    ``lo`` and ``extent`` default to the minimum and range over the samples
    (a zero extent is stored as 1).

    Returns
    -------
    codes : uint32 array like ``x``
    lo, extent : float32 arrays, shape ``x.shape[:-2] + x.shape[-1:]``
    """
    x = as_float_array(x, "x")
    if lo is None:
        lo = x.min(axis=-2)
    if extent is None:
        extent = x.max(axis=-2) - lo
    lo = np.asarray(lo, np.float32)
    extent = np.where(np.asarray(extent) > 0, extent, 1.0).astype(np.float32)
    n = (1 << int(bits)) - 1
    u = (x - lo[..., None, :]) / extent[..., None, :]
    return np.round(np.clip(u, 0, 1) * n).astype(np.uint32), lo, extent


def dequantize_range(codes, bits: int, lo, extent) -> np.ndarray:
    """Inverse of :func:`quantize_range`."""
    n = (1 << int(bits)) - 1
    return (np.asarray(lo, float)[..., None, :]
            + np.asarray(codes, float) / n * np.asarray(extent, float)[..., None, :])


def _angle(a, b):
    """Rotation angle between unit quaternions (q ≡ −q), stable for small angles."""
    sign = np.where(np.einsum("...i,...i->...", a, b) < 0, -1.0, 1.0)
    c = np.linalg.norm(a - sign[..., None] * b, axis=-1)
    return 4.0 * np.arcsin(np.clip(0.5 * c, 0.0, 1.0))


def _channel_error(target, x, raw):
    if target == "rotation":
        return _angle(x / np.linalg.norm(x, axis=-1, keepdims=True), raw)
    return np.linalg.norm(x - raw, axis=-1)


def _quantize(target, x, bits):
    """Quantise then dequantise channels ``x (C, F, D)`` with per-channel ``bits (C,)``."""
    out = np.empty_like(x)
    for b in np.unique(bits):   # a handful of distinct bit rates
        m = bits == b
        if target == "rotation":
            out[m] = dequantize_rotations(*quantize_rotations(x[m], b), b)
        else:
            codes, lo, ext = quantize_range(x[m], b)
            out[m] = dequantize_range(codes, b, lo, ext)
    return out


def _align(target, xq):
    """Rotations of each channel (C, F, 4) flipped onto one hemisphere along time."""
    if target != "rotation":
        return xq
    return np.swapaxes(align_signs(np.swapaxes(xq, 0, 1), axis=0), 0, 1)


#: frames per segment of the segmented (uniformly sampled) streams
SEGMENT = 16
_RANGE_BITS = 8


def _quantize_segmented(target, x, bits):
    """Per-segment range reduction, then ``bits``-bit fixed point (dequantised result).

    Rotations are stored *drop W*: flipped to ``w >= 0`` and ``w`` rebuilt from
    the unit norm; the three stored components (translations: all three) get a
    range per segment of :data:`SEGMENT` frames, itself quantised to 8 bits
    inside the clip's range (as ACL does).
    """
    if target == "rotation":
        v = np.where(x[..., :1] < 0, -x, x)[..., 1:]
    else:
        v = x
    C, F, D = v.shape
    nseg = -(-F // SEGMENT)
    pad = np.concatenate([v, np.repeat(v[:, -1:], nseg * SEGMENT - F, axis=1)], axis=1)
    seg = pad.reshape(C, nseg, SEGMENT, D)
    clo, chi = v.min(axis=1), v.max(axis=1)
    cext = np.where(chi > clo, chi - clo, 1.0)[:, None, :]
    r = (1 << _RANGE_BITS) - 1
    lo = np.floor((seg.min(axis=2) - clo[:, None]) / cext * r) / r * cext + clo[:, None]
    hi = np.ceil((seg.max(axis=2) - clo[:, None]) / cext * r) / r * cext + clo[:, None]
    ext = np.where(hi > lo, hi - lo, 1.0)
    bits = np.broadcast_to(np.asarray(bits, np.int64).reshape(C, -1), (C, nseg))
    n = ((1 << bits) - 1).astype(float)[:, :, None, None]
    u = np.clip((seg - lo[:, :, None]) / ext[:, :, None], 0, 1)
    out = (lo[:, :, None] + np.round(u * n) / n * ext[:, :, None]).reshape(C, -1, D)[:, :F]
    if target == "rotation":
        w = np.sqrt(np.maximum(1.0 - (out * out).sum(-1), 0.0))[..., None]
        out = np.concatenate([w, out], axis=-1)
        out /= np.linalg.norm(out, axis=-1, keepdims=True)
    return out


def _segmented_nbits(target, bits, n_frames):
    """Bits of segmented streams per channel: values, segment bit rates and ranges,
    clip range. ``bits`` has shape (C, n_segments)."""
    bits = np.asarray(bits).reshape(len(bits), -1)
    nseg = bits.shape[1]
    lengths = np.full(nseg, SEGMENT)
    lengths[-1] = n_frames - SEGMENT * (nseg - 1)
    return (3 * bits * lengths).sum(1) + nseg * (6 * _RANGE_BITS + 5) + 6 * 32 + 8


def _choose_segment_bits(target, x, tol):
    """Smallest bit rate per channel and segment for the segmented streams (C, n_segments)."""
    C, F, _ = x.shape
    nseg = -(-F // SEGMENT)
    bits = np.full((C, nseg), _BITS[-1])
    done = np.zeros((C, nseg), bool)
    idx = np.minimum(np.arange(nseg * SEGMENT), F - 1)
    tol = np.asarray(tol, float)[:, None]
    for b in _BITS:                 # a loop over ~20 bit rates, vectorised over channels
        err = _channel_error(target, _quantize_segmented(target, x, np.full(C, b)), x)
        err = err[:, idx].reshape(C, nseg, SEGMENT).max(axis=2)
        ok = ~done & (err <= tol)
        bits[ok] = b
        done |= ok
        if done.all():
            break
    return bits


def _choose_bits(target, x, tol, quantize=None):
    """Smallest bit rate per channel keeping the quantisation error <= tol (C,)."""
    quantize = quantize or _quantize
    bits = np.full(len(x), _BITS[-1])
    done = np.zeros(len(x), bool)
    for b in _BITS:                 # a loop over ~20 bit rates, vectorised over channels
        err = _channel_error(target, quantize(target, x, np.full(len(x), b)), x).max(axis=1)
        ok = ~done & (err <= tol)
        bits[ok] = b
        done |= ok
        if done.all():
            break
    return bits


# =========================================================================== key reduction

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
        Values at every frame ``0 … F−1``; only the key frames are used.
    mask : ndarray of bool, shape (C, F)
        Key frames; the first and last frame must be keys.

    Returns
    -------
    ndarray, shape (C, F, D)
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


def reduce_keys(target: str, values, raw, tol, max_iterations: int | None = None):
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

    Returns
    -------
    mask : ndarray of bool, shape (C, F)
    error : ndarray, shape (C, F)
        The channel error of the final curve at every frame.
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


# =========================================================================== compressed clip

@dataclass
class _Stream:
    """The animated channels of one target: keys of all channels concatenated."""

    target: str
    joints: np.ndarray          # (C,)
    bits: list                  # per channel: an int, or (n_segments,) for segmented ones
    offsets: np.ndarray         # (C + 1,)
    key_frames: np.ndarray      # (K,) int
    values: np.ndarray          # (K, D) dequantised keys (decoded once)
    segmented: np.ndarray = None  # (C,) bool: uniform, per-segment ranges

    def nbits(self, n_frames: int) -> int:
        counts = np.diff(self.offsets)
        seg = np.zeros(len(counts), bool) if self.segmented is None else self.segmented
        total = sum(int(_segmented_nbits(self.target, self.bits[c][None], n_frames)[0])
                    for c in np.flatnonzero(seg))
        counts = counts[~seg]
        bits = np.array([self.bits[c] for c in np.flatnonzero(~seg)], dtype=np.int64)
        per_key = 3 * bits + (2 if self.target == "rotation" else 0)
        time_bits = np.minimum(n_frames, counts * int(np.ceil(np.log2(max(n_frames, 2)))))
        time_bits = np.where(counts == n_frames, 0, time_bits)   # every frame: no times
        header = 8 + 16 + (0 if self.target == "rotation" else 6 * 32)  # bits, count, range
        return total + int((counts * per_key).sum() + time_bits.sum() + len(counts) * header)


class CompressedClip:
    """A compressed clip: constant channels, quantised keys per animated channel.

    Build with :func:`compress`. ``sample(t)`` and ``decompress()`` return
    :class:`~animlib.skeleton.Pose`\\ s.

    Attributes
    ----------
    n_frames, n_joints : int
    fps : float
    max_error, p99_error : float
        Shell error of the decompressed frames (skeleton units).
    """

    def __init__(self, n_frames, n_joints, fps, constant, streams, name=""):
        self.n_frames, self.n_joints, self.fps = int(n_frames), int(n_joints), float(fps)
        self.constant = constant          # target -> (joints (c,), values (c, D))
        self.streams = streams            # target -> _Stream
        self.name = name
        self.max_error = self.p99_error = float("nan")
        self.errors = None
        self.size_bits = None             # set by the segmented method (its own layout)
        self.method = ""

    @property
    def duration(self) -> float:
        return (self.n_frames - 1) / self.fps

    def nbytes(self) -> int:
        """Compressed size in bytes (header, constants as float32, key streams)."""
        if self.size_bits is not None:
            return int(np.ceil(self.size_bits / 8))
        bits = 16 * 8
        for _tgt, (j, v) in self.constant.items():
            bits += len(j) * (8 + 32 * v.shape[-1])
        for s in self.streams.values():
            bits += 8 * 8 + s.nbits(self.n_frames)
        return int(np.ceil(bits / 8))

    def raw_nbytes(self) -> int:
        return raw_nbytes(self.n_frames, self.n_joints)

    @property
    def ratio(self) -> float:
        """Raw size / compressed size."""
        return self.raw_nbytes() / self.nbytes()

    @property
    def n_keys(self) -> int:
        return int(sum(len(s.key_frames) for s in self.streams.values()))

    def __repr__(self):
        return (f"CompressedClip({self.name!r}, {self.n_frames} frames, {self.n_joints} joints, "
                f"{self.nbytes()} bytes, ratio {self.ratio:.1f}:1, max error {self.max_error:.3g})")

    def sample(self, t) -> Pose:
        """Decompressed pose at times ``t`` (s, clamped to the clip), frame shape ``t.shape``."""
        t = as_float_array(t, "t")
        f = np.clip(t * self.fps, 0.0, self.n_frames - 1).ravel()
        T, J = len(f), self.n_joints
        out = {k: np.zeros((T, J, _DIM[k])) for k in _TARGETS}
        out["rotation"][..., 0] = 1.0
        out["scale"][:] = 1.0
        for tgt, (j, v) in self.constant.items():
            out[tgt][:, j] = v
        for tgt, s in self.streams.items():
            out[tgt][:, s.joints] = _sample_stream(s, f, self.n_frames)
        return Pose(*(out[k].reshape(t.shape + (J, _DIM[k])) for k in ("scale", "rotation",
                                                                          "translation")))

    def decompress(self) -> Pose:
        """All frames, frame shape ``(n_frames,)``."""
        return self.sample(np.arange(self.n_frames) / self.fps)


def _sample_stream(s: _Stream, f: np.ndarray, n_frames: int) -> np.ndarray:
    """Hermite sampling of every channel of a stream at fractional frames ``f (T,)``: (T, C, D)."""
    C = len(s.joints)
    off = s.offsets
    stride = n_frames + 1
    ch = np.repeat(np.arange(C), np.diff(off))
    keyed = s.key_frames + ch * stride                       # sorted: channels in order
    q = f[:, None] + np.arange(C)[None] * stride              # (T, C)
    k0 = np.searchsorted(keyed, q, side="right") - 1
    k0 = np.clip(k0, off[:-1], np.maximum(off[1:] - 2, off[:-1]))
    k1 = np.minimum(k0 + 1, off[1:] - 1)
    kp = np.maximum(k0 - 1, off[:-1])
    kn = np.minimum(k1 + 1, off[1:] - 1)
    fr, v = s.key_frames.astype(float), s.values
    h = fr[k1] - fr[k0]
    hs = np.where(h > 0, h, 1.0)
    m0 = (v[k1] - v[kp]) / np.maximum(fr[k1] - fr[kp], 1)[..., None]
    m1 = (v[kn] - v[k0]) / np.maximum(fr[kn] - fr[k0], 1)[..., None]
    u = np.clip((f[:, None] - fr[k0]) / hs, 0.0, 1.0)[..., None]
    u2, u3 = u * u, u * u * u
    hh = hs[..., None]
    out = ((2 * u3 - 3 * u2 + 1) * v[k0] + (-2 * u3 + 3 * u2) * v[k1]
           + (u3 - 2 * u2 + u) * m0 * hh + (u3 - u2) * m1 * hh)
    out = np.where((h == 0)[..., None], v[k0], out)
    if s.target == "rotation":
        out /= np.linalg.norm(out, axis=-1, keepdims=True)
    return out


def _compress_keys(skeleton, pose, fps, tolerance, shell_distance, name, max_rounds):
    """Keyframe reduction per channel with lever-scaled channel tolerances (steps 2--5)."""
    F, J = pose.shape[0], pose.n_joints
    raw = {"rotation": np.swapaxes(align_signs(pose.rotation, axis=0), 0, 1),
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
            cost_b = _segmented_nbits(tgt, bits_b, F)
            use_b = cost_b < cost_a
            bits = [bits_b[c] if use_b[c] else bits[c] for c in range(len(aj))]
            if use_b.any():
                xq[use_b] = _align(tgt, _quantize_segmented(tgt, xa[use_b], bits_b[use_b]))
                mask[use_b] = True
            counts = mask.sum(axis=1)
            streams[tgt] = _Stream(tgt, aj, bits, np.concatenate([[0], np.cumsum(counts)]),
                                   np.nonzero(mask)[1], xq[mask], segmented=use_b)
        cc = CompressedClip(F, J, fps, constant, streams, name)
        err = shell_error(skeleton, pose, cc.decompress(), shell_distance)
        cc.errors = err
        cc.max_error = float(err.max())
        cc.p99_error = float(np.percentile(err, 99))
        if cc.max_error <= tolerance:
            return cc
        best = cc
        beta *= 0.7 * min(1.0, tolerance / cc.max_error) ** 0.5
    return best


# =========================================================================== segmented streams

#: frames per segment of the ``"segments"`` method: the unit of a rate, a value
#: format and a prediction restart. Much longer than ACL's 16 because the
#: segment's heads and headers are paid for less often (the three CMU takes at
#: 120 fps, 0.01 cm: 128 → 22.5:1, 256 → 22.9:1, 512 → 22.1:1).
SEGMENT_FRAMES = 256
#: bit rates of the segmented streams: 0 = the segment's range midpoint, else fixed point
#: quantisation levels ``n`` (codes 0..n) per rate index: ``n = 2^b − 1`` for
#: b = 1..19 bits; index 0 = no values (the segment's range midpoint). (Half-bit
#: steps were tried: 2 % larger on the CMU takes.)
SEGMENT_LEVELS = np.array([0] + [(1 << b) - 1 for b in range(1, 25)])
#: refine the clip range per segment (8 + 8 bits per component and segment, as
#: ACL does); off: with prediction residuals it costs more than it saves (CMU
#: 02_01 at 120 fps, 256-frame segments: 21.3:1 with, 22.5:1 without)
SEGMENT_RANGES = False
_LEVEL_BITS = np.ceil(np.log2(SEGMENT_LEVELS + 1.0)).astype(int)   # bits of a plain code
_RATE_BITS = 5            # a segment's rate index (0..24) per component
_FOLD = np.array([[1, 2, 3]])


def _clip_range(v):
    """Per-component range ``(lo, ext)`` as the decoder holds it: float16 rounded
    outwards (float32 when a value does not fit a float16); and its size in bits."""
    vmin, vmax = v.min(axis=1), v.max(axis=1)
    dtype, nbits = (np.float16, 16) if np.abs(v).max() < 6e4 else (np.float32, 32)
    lo = vmin.astype(dtype)
    lo = np.where(lo > vmin, np.nextafter(lo, dtype(-np.inf)), lo)
    ext = (vmax - lo.astype(float)).astype(dtype)
    ext = np.where(lo.astype(float) + ext.astype(float) < vmax,
                   np.nextafter(ext, dtype(np.inf)), ext)
    lo, ext = lo.astype(float), ext.astype(float)
    return lo, np.where(ext > 0, ext, 1.0), 2 * nbits


def _segment_ranges(v, starts):
    """Per-frame range ``(lo, ext)``, each ``(C, F)``, that the codes refer to.

    With :data:`SEGMENT_RANGES` the clip range is refined per segment to 8 bits
    inside it (ACL's per-segment range reduction); without, the clip range is
    used everywhere (prediction across samples makes a segment range of little
    use, and it costs 16 bits per component and segment).
    """
    lo, ext, _ = _clip_range(v)
    ext, lo = ext[:, None], lo[:, None]
    F = v.shape[1]
    if not SEGMENT_RANGES:
        return np.broadcast_to(lo, v.shape), np.broadcast_to(ext, v.shape)
    r = (1 << _RANGE_BITS) - 1
    smin = np.minimum.reduceat(v, starts, axis=1)
    smax = np.maximum.reduceat(v, starts, axis=1)
    ilo = np.clip(np.floor((smin - lo) / ext * r), 0, r)
    ihi = np.clip(np.ceil((smax - lo) / ext * r), 0, r)
    seg_of = np.searchsorted(starts, np.arange(F), side="right") - 1
    slo = (lo + ilo / r * ext)[:, seg_of]
    sext = ((ihi - ilo) / r * ext)[:, seg_of]
    return slo, sext


def _segment_levels(v, starts):
    """Every rate of :data:`SEGMENT_LEVELS`: decoded values and integer codes,
    both ``(C, B, F)`` (rate 0: the segment's range midpoint, code 0)."""
    slo, sext = _segment_ranges(v, starts)
    u = np.clip((v - slo) / np.where(sext > 0, sext, 1.0), 0.0, 1.0)
    out = np.empty((v.shape[0], len(SEGMENT_LEVELS), v.shape[1]))
    codes = np.zeros(out.shape, np.int64)
    for i, n in enumerate(SEGMENT_LEVELS):      # ~40 rates, vectorised over all values
        if n == 0:
            out[:, i] = slo + 0.5 * sext
        else:
            n = float(n)
            codes[:, i] = np.round(u * n).astype(np.int64)
            out[:, i] = slo + codes[:, i] / n * sext
    return out, codes


def _by_segment(x, starts, segment):
    """``(..., F)`` -> ``(..., S, segment)`` padded with the last value, and the valid mask."""
    F = x.shape[-1]
    idx = starts[:, None] + np.arange(segment)[None]
    valid = idx < F
    return x[..., np.minimum(idx, F - 1)], valid


def predict_residuals(codes, order: int):
    """Residuals of integer codes after a polynomial prediction along the last axis.

    Order 0 returns the codes; order 1 the first code and the first differences
    ``c[i] − c[i−1]``; order 2 the first code, the first difference and then the
    second differences ``c[i] − 2 c[i−1] + c[i−2]`` (the first ``order`` entries
    are the *heads*). The inverse is :func:`integrate_residuals`; both are exact
    on integers.

    Parameters
    ----------
    codes : ndarray of int, shape (..., L)
        One segment per row.
    order : {0, 1, 2}
    """
    r = np.array(codes, np.int64)
    for i in range(int(order)):
        r[..., i + 1:] = np.diff(r[..., i:], axis=-1)
    return r


def integrate_residuals(residuals, order: int):
    """Inverse of :func:`predict_residuals`: a cumulative sum per order (vectorised)."""
    c = np.array(residuals, np.int64)
    for i in reversed(range(int(order))):
        c[..., i:] = np.cumsum(c[..., i:], axis=-1)
    return c


def zigzag(r):
    """Signed integers to non-negative ones: 0, −1, 1, −2, … → 0, 1, 2, 3, …"""
    r = np.asarray(r, np.int64)
    return np.where(r >= 0, 2 * r, -2 * r - 1)


def unzigzag(z):
    """Inverse of :func:`zigzag`."""
    z = np.asarray(z, np.int64)
    return (z >> 1) ^ -(z & 1)


def rice_encode(z, k):
    """Golomb-Rice code of non-negative integers, as two bit streams (vectorised).

    Each value ``z`` is split into a quotient ``z >> k``, written in unary
    (that many ones and a zero) to the first stream, and the ``k`` low bits,
    written to the second stream (least significant first). Keeping the two
    parts apart makes decoding a matter of finding the zeros of the first
    stream (no bit-serial loop).

    Parameters
    ----------
    z : array_like of int, shape (N,)
        Non-negative values (e.g. :func:`zigzag` of prediction residuals).
    k : int or array_like of int, shape (N,)
        Rice parameter per value (0..30).

    Returns
    -------
    unary, low : ndarray of bool
        The two streams; their total length is ``sum((z >> k) + 1 + k)`` bits.

    Reference: R. F. Rice, "Some practical universal noiseless coding
    techniques", JPL Publication 79-22, 1979.
    """
    z = np.asarray(z, np.int64).ravel()
    k = np.broadcast_to(np.asarray(k, np.int64), z.shape)
    if z.size and (z.min() < 0 or k.min() < 0 or k.max() > 30):
        raise ValueError("z: expected non-negative integers; k: expected 0..30")
    q = z >> k
    unary = np.ones(int((q + 1).sum()), bool)
    unary[np.cumsum(q + 1) - 1] = False
    kmax = int(k.max()) if k.size else 0
    bit = np.arange(kmax)[None]
    low = (((z[:, None] >> bit) & 1) == 1)[bit < k[:, None]]
    return unary, low


def rice_decode(unary, low, k, n: int):
    """Inverse of :func:`rice_encode` for ``n`` values with parameters ``k``."""
    k = np.broadcast_to(np.asarray(k, np.int64), (int(n),))
    zeros = np.flatnonzero(~np.asarray(unary, bool))[:n]
    q = np.diff(np.concatenate([[-1], zeros])) - 1
    kmax = int(k.max()) if k.size else 0
    start = np.concatenate([[0], np.cumsum(k)[:-1]])
    bit = np.arange(kmax)[None]
    take = bit < k[:, None]
    idx = np.where(take, start[:, None] + bit, 0)
    low = np.asarray(low, bool)
    bits = np.where(take, low[idx] if low.size else False, False)
    r = (bits.astype(np.int64) << bit).sum(axis=1)
    return (q << k) | r


def _gamma_bits(z):
    """Length of the Elias gamma code of ``z + 1`` (``z >= 0``): ``2 floor(log2(z + 1)) + 1``."""
    return 2 * np.floor(np.log2(np.asarray(z, float) + 1.0)) + 1


_ORDERS = (0, 1, 2)
_WIDTH_BITS = 5            # width of a residual field, or a Rice parameter
_MODE_BITS = 3             # prediction order (0, 1, 2) x (fixed width, Rice)
_RICE_K = np.arange(0, 21)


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


def _local_matrices(rot, trans, scale):
    """Local matrices ``(..., 4, 4)`` from unit quaternions, translations and scales."""
    w, x, y, z = np.moveaxis(rot, -1, 0)
    m = np.zeros(rot.shape[:-1] + (4, 4))
    m[..., 0, 0] = 1 - 2 * (y * y + z * z)
    m[..., 0, 1] = 2 * (x * y - w * z)
    m[..., 0, 2] = 2 * (x * z + w * y)
    m[..., 1, 0] = 2 * (x * y + w * z)
    m[..., 1, 1] = 1 - 2 * (x * x + z * z)
    m[..., 1, 2] = 2 * (y * z - w * x)
    m[..., 2, 0] = 2 * (x * z - w * y)
    m[..., 2, 1] = 2 * (y * z + w * x)
    m[..., 2, 2] = 1 - 2 * (x * x + y * y)
    m[..., :3, :3] *= scale[..., None, :]
    m[..., :3, 3] = trans
    m[..., 3, 3] = 1.0
    return m


def _unfold(xyz):
    """Drop-W rotations back to unit quaternions (``w >= 0`` rebuilt from the norm)."""
    w = np.sqrt(np.maximum(1.0 - (xyz * xyz).sum(-1), 0.0))[..., None]
    q = np.concatenate([w, xyz], axis=-1)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


class _Allocator:
    """Greedy per-segment bit allocation under the shell metric, through the hierarchy.

    State: a bit rate per animated component and segment. A trial lowers one
    component's rate by one step in every segment at once; forward kinematics
    is redone for that joint's subtree only (its parent's model matrices do not
    change), and a segment keeps the lower rate when the largest shell error
    of the subtree's joints over the segment's frames stays within the
    tolerance. All other joints are untouched, so the whole skeleton stays
    within the tolerance after every accepted step.
    """

    def __init__(self, skeleton, model_raw, values, comps, folded, starts, tol, distance):
        self.sk, self.raw, self.values = skeleton, model_raw, values   # values: target -> (J, F, D)
        self.comps, self.folded, self.starts, self.tol = comps, folded, starts, tol
        self.F = model_raw.shape[0]
        self.seg_of = np.searchsorted(starts, np.arange(self.F), side="right") - 1
        self.V = shell_points(distance).T
        J = skeleton.n_joints
        par = skeleton.parents
        depth = skeleton.depth
        self.subtree = []
        for j in range(J):
            d = np.concatenate([[j], skeleton.descendants(j)]).astype(int)
            lv = [d[depth[d] == k] for k in np.unique(depth[d])]
            order = np.concatenate(lv)
            pos = {int(k): i for i, k in enumerate(order)}
            steps = [(np.array([pos[int(par[k])] for k in idx]),
                      np.array([pos[int(k)] for k in idx]), idx) for idx in lv[1:]]
            self.subtree.append((order, steps))
        self.par = par
        self.local = self._local_all()
        self.model = forward_kinematics(skeleton, self.local)

    def _local_all(self):
        v = self.values
        rot = v["rotation"].copy()
        rot[self.folded] = _unfold(rot[self.folded][..., 1:])
        return _local_matrices(rot, v["translation"], v["scale"]).swapaxes(0, 1)

    def _local_joint(self, j, override=None):
        v = {k: self.values[k][j] for k in _TARGETS}
        if override is not None:
            tgt, k, x = override
            v[tgt] = v[tgt].copy()
            v[tgt][:, k] = x
        rot = _unfold(v["rotation"][:, 1:]) if self.folded[j] else v["rotation"]
        return _local_matrices(rot, v["translation"], v["scale"])

    def trial(self, j, local_j):
        """Model matrices and errors of ``j``'s subtree with a new local transform."""
        order, steps = self.subtree[j]
        p = self.par[j]
        sub_model = np.empty((self.F, len(order), 4, 4))
        sub_model[:, 0] = local_j if p < 0 else self.model[:, p] @ local_j
        for pi, ii, idx in steps:          # one step per depth level of the subtree
            sub_model[:, ii] = sub_model[:, pi] @ self.local[:, idx]
        d = (self.raw[:, order] - sub_model)[..., :3, :] @ self.V
        err = np.sqrt((d * d).sum(axis=-2)).max(axis=-1)            # (F, n)
        return order, sub_model, err

    def _step(self, c, delta, bits, levels_of):
        """Move component ``c``'s rate by ``delta`` in every segment where the subtree's
        shell error stays within the tolerance; returns the number of segments moved."""
        tgt, j, k = self.comps[c]
        top = len(SEGMENT_LEVELS) - 1
        cand = bits[c] > 0 if delta < 0 else bits[c] < top
        if not cand.any():
            return 0
        tb = bits[c] + delta * cand
        x = levels_of[c][tb[self.seg_of], np.arange(self.F)]
        order, sub_model, err = self.trial(j, self._local_joint(j, (tgt, k, x)))
        seg_err = np.maximum.reduceat(err.max(axis=1), self.starts)
        ok = cand & (seg_err <= self.tol)
        if ok.any():
            bits[c, ok] += delta
            fm = ok[self.seg_of]
            self.values[tgt][j][fm, k] = x[fm]
            self.local[fm, j] = self._local_joint(j)[fm]
            self.model[np.ix_(fm, order)] = sub_model[fm]
        return int(ok.sum())

    def _lower(self, bits, levels_of, seq, max_rounds):
        for _ in range(max_rounds):   # each round lowers every component by at most one step
            if not sum(self._step(c, -1, bits, levels_of) for c in seq):
                break

    def _snapshot(self):
        return ({k: v.copy() for k, v in self.values.items()}, self.local.copy(),
                self.model.copy())

    def _restore(self, snap):
        vals, self.local, self.model = snap
        for k, v in vals.items():
            self.values[k][:] = v

    def run(self, levels_of, cost, max_rounds=40, rebalance=None):
        """Allocate the bit rates; ``levels_of[c]`` is component c's decoded ``(B, F)``.

        1. Round robin from the top rate: every component is lowered by one step per
           round wherever the tolerance allows, until no step is accepted (this
           shares the error budget out evenly rather than first come, first served).
        2. Rebalance: for each component (the ``rebalance`` first, nearest the
           root first; default all), raise its rate by one step and lower all the
           others again; keep the change when the clip gets smaller (``cost``:
           bits per component, rate and segment). A component near the root
           buys error budget for all its descendants.
        """
        S = len(self.starts)
        bits = np.full((len(self.comps), S), len(SEGMENT_LEVELS) - 1)
        seq = sorted(range(len(self.comps)), key=lambda c: -self.sk.depth[self.comps[c][1]])
        self._lower(bits, levels_of, seq, max_rounds)

        rows = np.arange(len(self.comps))[:, None]
        cols = np.arange(S)[None]

        def size(b):
            return float(cost[rows, b, cols].sum())

        heads = sorted(range(len(self.comps)), key=lambda c: self.sk.depth[self.comps[c][1]])
        for c in heads[:len(heads) if rebalance is None else rebalance]:
            for _ in range(3):
                snap, before, old = self._snapshot(), size(bits), bits.copy()
                if not self._step(c, +1, bits, levels_of):
                    break
                self._lower(bits, levels_of, [s for s in seq if s != c], 4)
                if size(bits) < before:
                    continue
                self._restore(snap)
                bits[:] = old
                break
        return bits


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


def _compress_segments(skeleton, pose, fps, tolerance, shell_distance, name,
                       segment=SEGMENT_FRAMES, rebalance=True):
    """Uniformly sampled streams, per-segment ranges and hierarchical bit allocation."""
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
    levels_of = []
    if comps:
        v = np.stack([raw[t][j][:, k] for t, j, k in comps])
        dec, codes = _segment_levels(v, starts)
        cost, _ = _segment_costs(codes, starts, segment)
        levels_of = list(dec)
        for (t, j, k), lv in zip(comps, levels_of, strict=True):
            values[t][j][:, k] = lv[-1]                                  # start: the top rate
    alloc = _Allocator(skeleton, model_raw, values, comps, folded, starts,
                       tolerance * (1 - 1e-9), shell_distance)
    if len(comps):
        bits = alloc.run(levels_of, cost, rebalance=None if rebalance else 0)
        _, fmt = _segment_costs(codes, starts, segment)
        rows, cols = np.arange(len(comps))[:, None], np.arange(len(starts))[None]
        seg_of = np.searchsorted(starts, np.arange(F), side="right") - 1
        chosen = codes[rows, bits[:, seg_of], np.arange(F)[None]]      # (C, F)
        value_bits, decoded = _encode_segments(chosen, bits, fmt[rows, bits, cols], starts)
        # the decoder's values, from the decoded codes (bit-identical to the allocator's)
        slo, sext = _segment_ranges(v, starts)
        n = SEGMENT_LEVELS[bits[:, seg_of]].astype(float)
        back = np.where(n > 0, slo + decoded / np.maximum(n, 1) * sext, slo + 0.5 * sext)
        for (t, j, k), x in zip(comps, back, strict=True):
            values[t][j][:, k] = x
        stream_bits = value_bits + len(comps) * (
            _clip_range(v)[2] + len(starts) * (2 * _RANGE_BITS * SEGMENT_RANGES + _RATE_BITS
                                               + _MODE_BITS))
    else:
        bits, stream_bits = np.zeros((0, len(starts)), int), 0
    streams = {}
    for tgt in _TARGETS:
        aj = np.array(sorted({j for t, j, _ in comps if t == tgt}), dtype=int)
        if not len(aj):
            continue
        v = values[tgt][aj]
        if tgt == "rotation":
            v = _unfold(v[..., 1:])
            v = np.swapaxes(align_signs(np.swapaxes(v, 0, 1), axis=0), 0, 1)
        streams[tgt] = _Stream(tgt, aj, [None] * len(aj), np.arange(len(aj) + 1) * F,
                               np.tile(np.arange(F), len(aj)), v.reshape(-1, v.shape[-1]),
                               segmented=np.ones(len(aj), bool))
    cc = CompressedClip(F, J, fps, constant, streams, name)
    cc.size_bits = const_bits + stream_bits
    cc.bit_rates = bits
    cc.components = comps
    return cc


def compress(skeleton: Skeleton, pose: Pose, fps: float, *, tolerance: float = 1e-4,
             shell_distance: float = SHELL_DISTANCE, name: str = "",
             method: str = "auto", segment: int = SEGMENT_FRAMES, rebalance: bool = True,
             max_rounds: int = 8) -> CompressedClip:
    """Compress a densely sampled clip within a shell-error tolerance.

    Parameters
    ----------
    skeleton : Skeleton
    pose : Pose, frame shape (F,)
        Local poses at ``fps`` (e.g. ``Motion.pose`` of a BVH take).
    fps : float
        Frames per second.
    tolerance : float
        Largest allowed shell error, in the skeleton's length unit (default
        1e-4 = 0.01 cm for a skeleton in metres, ACL's default precision).
    shell_distance : float
        Virtual-vertex distance in the skeleton's unit (default 3 cm in metres).
    method : {"auto", "keys", "segments"}
        ``"keys"``: keyframe reduction per channel (steps 2--5 of the module
        docstring; best for smooth clips). ``"segments"``: every sample kept,
        per-segment ranges and bit rates allocated through the hierarchy
        (ACL's scheme; best for noisy mocap). ``"auto"`` runs both and keeps the
        smaller clip among those within the tolerance.
    segment : int
        Frames per segment of the ``"segments"`` method (ACL: about 16; here
        :data:`SEGMENT_FRAMES`).
    rebalance : bool
        Second stage of the ``"segments"`` bit allocation (a few percent smaller,
        about three times slower); off for quick sweeps.
    max_rounds : int
        Tightening rounds of step 5 of the ``"keys"`` method.

    Returns
    -------
    CompressedClip
        With ``max_error`` and ``p99_error`` measured on the decompressed frames
        (``errors``: the shell error per frame and joint) and ``method``.

    Raises
    ------
    ValueError
        On a pose that does not match the skeleton, fewer than 2 frames, or a
        non-positive tolerance, shell distance or fps, or an unknown method.
    """
    if not isinstance(skeleton, Skeleton):
        raise ValueError(f"skeleton: expected a Skeleton, got {type(skeleton).__name__}")
    if not isinstance(pose, Pose) or len(pose.shape) != 1 or pose.n_joints != skeleton.n_joints:
        raise ValueError(f"pose: expected a Pose of shape (F, {skeleton.n_joints})")
    F = pose.shape[0]
    if F < 2:
        raise ValueError(f"pose: need at least 2 frames, got {F}")
    for nm, val in (("tolerance", tolerance), ("shell_distance", shell_distance), ("fps", fps)):
        if not (np.isfinite(val) and val > 0):
            raise ValueError(f"{nm}: expected a positive number, got {val!r}")
    if method not in ("auto", "keys", "segments"):
        raise ValueError(f"method: expected 'auto', 'keys' or 'segments', got {method!r}")
    if int(segment) != segment or segment < 2:
        raise ValueError(f"segment: expected an integer >= 2, got {segment!r}")
    out = []
    if method in ("auto", "keys"):
        c = _compress_keys(skeleton, pose, fps, tolerance, shell_distance, name, max_rounds)
        c.method = "keys"
        out.append(c)
    if method in ("auto", "segments"):
        c = _compress_segments(skeleton, pose, fps, tolerance, shell_distance, name, int(segment),
                               bool(rebalance))
        err = shell_error(skeleton, pose, c.decompress(), shell_distance)
        c.errors, c.max_error, c.p99_error = err, float(err.max()), float(np.percentile(err, 99))
        c.method = "segments"
        out.append(c)
    ok = [c for c in out if c.max_error <= tolerance]
    if ok:
        return min(ok, key=lambda c: c.nbytes())
    return min(out, key=lambda c: c.max_error)


# =========================================================================== report

@dataclass
class Report:
    """Result of :func:`report`: one row per clip and the totals."""

    rows: list
    raw_bytes: int
    compressed_bytes: int
    max_error: float
    p99_error: float

    @property
    def ratio(self) -> float:
        return self.raw_bytes / self.compressed_bytes

    def __str__(self):
        lines = [f"{'clip':<16}{'frames':>7}{'raw kB':>9}{'comp kB':>9}{'ratio':>8}"
                 f"{'max err':>10}{'p99 err':>10}  method"]
        for r in self.rows:
            lines.append(f"{r['name']:<16}{r['frames']:>7}{r['raw'] / 1e3:>9.1f}"
                         f"{r['compressed'] / 1e3:>9.2f}{r['ratio']:>8.1f}"
                         f"{r['max_error']:>10.3g}{r['p99_error']:>10.3g}  {r.get('method', '')}")
        lines.append(f"{'total':<16}{'':>7}{self.raw_bytes / 1e3:>9.1f}"
                     f"{self.compressed_bytes / 1e3:>9.2f}{self.ratio:>8.1f}"
                     f"{self.max_error:>10.3g}{self.p99_error:>10.3g}")
        return "\n".join(lines)

    def __repr__(self):
        return str(self)


def _progress(n: int, enabled):
    """A progress callback: an ipywidgets bar in Jupyter, a text line otherwise."""
    if not enabled:
        return lambda i, name: None
    if callable(enabled):
        return enabled
    try:
        from IPython import get_ipython
        if get_ipython() is not None and "IPKernelApp" in get_ipython().config:
            import ipywidgets as widgets
            from IPython.display import display
            bar = widgets.IntProgress(min=0, max=n, description="compress")
            display(bar)

            def update(i, name):
                bar.value = i
                bar.description = f"{i}/{n}"
            return update
    except Exception:  # no widgets: fall back to text
        pass

    def text(i, name):
        print(f"\rcompress {i}/{n} {name}   ", end="" if i < n else "\n", file=sys.stderr)
    return text


def report(items, *, tolerance: float = 1e-4, shell_distance: float = SHELL_DISTANCE,
           progress=True, **options) -> tuple[Report, list]:
    """Compress a set of clips and report sizes and shell errors.

    Parameters
    ----------
    items : iterable of (name, skeleton, pose, fps)
        Dense clips (``pose`` of frame shape ``(F,)``).
    tolerance, shell_distance : float
        As in :func:`compress`, in each skeleton's unit.
    progress : bool or callable
        Show a progress bar (ipywidgets in Jupyter, a text line on stderr), or
        call ``progress(i, name)`` after each clip.
    **options
        Passed to :func:`compress` (``method``, ``segment``, ``rebalance``).

    Returns
    -------
    report : Report
        Rows with name, frames, raw and compressed bytes, ratio, max and 99th
        percentile error; totals over all clips (errors over all frames and joints).
    compressed : list of CompressedClip
    """
    items = list(items)
    tick = _progress(len(items), progress)
    rows, comp, errs = [], [], []
    for i, (name, sk, pose, fps) in enumerate(items):
        c = compress(sk, pose, fps, tolerance=tolerance, shell_distance=shell_distance, name=name,
                     **options)
        comp.append(c)
        errs.append(c.errors.ravel())
        rows.append({"name": name, "frames": c.n_frames, "raw": c.raw_nbytes(),
                     "compressed": c.nbytes(), "ratio": c.ratio, "max_error": c.max_error,
                     "p99_error": c.p99_error, "keys": c.n_keys, "method": c.method})
        tick(i + 1, name)
    e = np.concatenate(errs) if errs else np.zeros(1)
    rep = Report(rows, sum(r["raw"] for r in rows), sum(r["compressed"] for r in rows),
                 float(e.max()), float(np.percentile(e, 99)))
    return rep, comp
