"""Channel compression of animation clips (the lecture's "komprese kanálů").

A game holds thousands of clips; stored raw, every joint costs 10 floats per
sample (scale 3, rotation 4, translation 3). This module compresses a densely
sampled clip the way runtimes such as ACL (Animation Compression Library) and
ozz-animation do, and measures the error the way ACL does.

Pipeline of :func:`compress`
----------------------------
1. **Error metric** -- not per channel but on *virtual vertices*: three points
   at a shell distance (ACL's default 3 cm) along each joint's axes, moved to
   model space through the whole hierarchy (:func:`shell_error`). A rotation
   error near the root moves every descendant, so each channel gets a
   tolerance scaled by its *lever*: the farthest descendant vertex.
2. **Constant channels** are stored once (the scale of a mocap skeleton, the
   offsets of its bones).
3. **Quantisation** -- rotations as *smallest three* (drop the largest
   component, which is recovered from the unit norm; 2 bits say which),
   translations and scales *range reduced* (per-channel minimum and extent,
   then fixed-point in ``[0, 1]``); the number of bits is chosen per channel,
   the smallest that keeps the quantisation error under a third of its
   tolerance.
4. **Keyframe reduction** per channel: starting from the two end frames, the
   frame of worst error in each segment becomes a key until the cubic curve
   through the keys (non-uniform Catmull-Rom: Hermite with central-difference
   tangents) stays within the channel's tolerance everywhere (a
   Douglas-Peucker-style refinement, vectorised over all channels).
5. **Verification** -- the decompressed clip is compared with the raw one by
   the shell metric; if the largest error exceeds the tolerance, all channel
   tolerances are tightened and steps 3--5 repeat.

Decompression (:meth:`CompressedClip.sample`) is vectorised over channels and
times: one ``searchsorted`` over the keys of all channels, a Hermite segment,
a normalisation.

Sizes are counted in bits of the stored streams (:meth:`CompressedClip.nbytes`);
the raw size is ``frames × joints × 10 × 4`` bytes, as ACL counts it.

Reference: N. Frechette, *Animation Compression Library*,
https://github.com/nfrechette/acl (its error metric and the CMU benchmark:
21.77:1 at 0.01 cm on the CMU database); quaternion smallest-three after
J. Blow, "Hacking Quaternions", Game Developer, 2002.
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

    @property
    def duration(self) -> float:
        return (self.n_frames - 1) / self.fps

    def nbytes(self) -> int:
        """Compressed size in bytes (header, constants as float32, key streams)."""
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


def compress(skeleton: Skeleton, pose: Pose, fps: float, *, tolerance: float = 1e-4,
             shell_distance: float = SHELL_DISTANCE, name: str = "",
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
    max_rounds : int
        Tightening rounds of step 5 (see the module docstring).

    Returns
    -------
    CompressedClip
        With ``max_error`` and ``p99_error`` measured on the decompressed frames.

    Raises
    ------
    ValueError
        On a pose that does not match the skeleton, fewer than 2 frames, or a
        non-positive tolerance, shell distance or fps.
    """
    if not isinstance(skeleton, Skeleton):
        raise ValueError(f"skeleton: expected a Skeleton, got {type(skeleton).__name__}")
    if not isinstance(pose, Pose) or len(pose.shape) != 1 or pose.n_joints != skeleton.n_joints:
        raise ValueError(f"pose: expected a Pose of shape (F, {skeleton.n_joints})")
    F, J = pose.shape[0], pose.n_joints
    if F < 2:
        raise ValueError(f"pose: need at least 2 frames, got {F}")
    for nm, val in (("tolerance", tolerance), ("shell_distance", shell_distance), ("fps", fps)):
        if not (np.isfinite(val) and val > 0):
            raise ValueError(f"{nm}: expected a positive number, got {val!r}")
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
                 f"{'max err':>10}{'p99 err':>10}"]
        for r in self.rows:
            lines.append(f"{r['name']:<16}{r['frames']:>7}{r['raw'] / 1e3:>9.1f}"
                         f"{r['compressed'] / 1e3:>9.2f}{r['ratio']:>8.1f}"
                         f"{r['max_error']:>10.3g}{r['p99_error']:>10.3g}")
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
           progress=True) -> tuple[Report, list]:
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
        c = compress(sk, pose, fps, tolerance=tolerance, shell_distance=shell_distance, name=name)
        comp.append(c)
        errs.append(c.errors.ravel())
        rows.append({"name": name, "frames": c.n_frames, "raw": c.raw_nbytes(),
                     "compressed": c.nbytes(), "ratio": c.ratio, "max_error": c.max_error,
                     "p99_error": c.p99_error, "keys": c.n_keys})
        tick(i + 1, name)
    e = np.concatenate(errs) if errs else np.zeros(1)
    rep = Report(rows, sum(r["raw"] for r in rows), sum(r["compressed"] for r in rows),
                 float(e.max()), float(np.percentile(e, 99)))
    return rep, comp
