"""The compressed clip: what is stored, its size, and its decoder.

A ``"segments"`` clip is its byte string (:meth:`CompressedClip.to_bytes`, the format of
:mod:`animlib.compress.container`) and the decoder built from it
(:mod:`animlib.compress.decoder`): its size is ``len(to_bytes())``, every pose it gives is
decoded from those bytes. A ``"keys"`` clip (the keyframe method) keeps its dequantised keys
and samples them with one ``searchsorted`` over the keys of all channels, a Hermite segment
and a normalisation; its size is counted from its bit layout.

The raw size is ``frames × joints × 10 × 4`` bytes, as ACL counts it
(:func:`~animlib.compress.raw_nbytes`); :attr:`CompressedClip.ratio7` counts 7 floats.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from animlib._validate import as_float_array
from animlib.compress.metric import SHELL_DISTANCE, raw_nbytes, shell_error
from animlib.compress.quantize import _segmented_nbits
from animlib.skeleton import Pose, Skeleton

__all__ = ["CompressedClip"]

_TARGETS = ("rotation", "translation", "scale")
_DIM = {"rotation": 4, "translation": 3, "scale": 3}


@dataclass
class _Stream:
    """The animated channels of one target: keys of all channels concatenated."""

    target: str
    joints: np.ndarray          # (C,)
    bits: list                  # per channel: an int, or (n_segments,) for segmented ones
    offsets: np.ndarray         # (C + 1,)
    key_frames: np.ndarray      # (K,) int
    values: np.ndarray          # (K, D) dequantised keys (decoded once)
    segmented: np.ndarray       # (C,) bool: uniform, per-segment ranges

    def nbits(self, n_frames: int) -> int:
        """Stored bits of the keyframe method's layout (the segments method counts its own)."""
        counts = np.diff(self.offsets)
        seg = np.asarray(self.segmented, bool)
        total = sum(int(_segmented_nbits(self.bits[c][None], n_frames)[0])
                    for c in np.flatnonzero(seg))
        counts = counts[~seg]
        bits = np.array([self.bits[c] for c in np.flatnonzero(~seg)], dtype=np.int64)
        per_key = 3 * bits + (2 if self.target == "rotation" else 0)
        time_bits = np.minimum(n_frames, counts * int(np.ceil(np.log2(max(n_frames, 2)))))
        time_bits = np.where(counts == n_frames, 0, time_bits)   # every frame: no times
        header = 8 + 16 + (0 if self.target == "rotation" else 6 * 32)  # bits, count, range
        return total + int((counts * per_key).sum() + time_bits.sum() + len(counts) * header)


@dataclass(repr=False, eq=False)
class CompressedClip:
    """A compressed clip: constant channels, quantised keys per animated channel.

    Build with :func:`~animlib.compress.compress`. :meth:`sample` and
    :meth:`decompress` return :class:`~animlib.skeleton.Pose`\\ s.

    Attributes
    ----------
    n_frames, n_joints : int
        Samples and joints of the raw clip.
    fps : float
        Frames per second.
    constant : dict of str to (ndarray of int (c,), ndarray (c, D))
        Per target (``"rotation"``, ``"translation"``, ``"scale"``): the joints
        whose channel is stored once, and its value (float32-rounded).
    streams : dict of str to stream
        Per target: the animated channels (joints, bit rates, key frames and
        their decoded values).
    name : str
        The clip's name (for reports).
    method : {"keys", "segments"}
        The method that built the clip.
    errors : ndarray, shape (n_frames, n_joints), or None
        Shell error of the decompressed frames per frame and joint (skeleton
        units), as measured by :func:`~animlib.compress.shell_error`.
    max_error, p99_error : float
        Largest and 99th-percentile value of ``errors`` (NaN before measuring).
    size_bits : int or None
        Stored bits of the ``"segments"`` layout (None: counted from the
        streams, the ``"keys"`` layout).
    components : list of (str, int, int)
        ``"segments"`` method: the quantised components ``(target, joint,
        component)``; empty for ``"keys"``.
    bit_rates : ndarray of int, shape (len(components), n_segments)
        ``"segments"`` method: the rate index into
        :data:`~animlib.compress.SEGMENT_STEPS` of every component and
        segment of :data:`~animlib.compress.SEGMENT_FRAMES` frames.
    data : bytes or None
        ``"segments"`` method: the clip's byte string (:meth:`to_bytes`; the format of
        :mod:`animlib.compress.container`); None for the ``"keys"`` method, whose size
        is counted from its bit layout.
    decoder : object or None
        The decoder built from ``data`` (:func:`~animlib.compress.decompress`): every
        pose of a ``"segments"`` clip is decoded from its bytes.

    See Also
    --------
    compress, report
    """

    n_frames: int
    n_joints: int
    fps: float
    constant: dict
    streams: dict
    name: str = ""
    method: str = ""
    errors: np.ndarray | None = None
    max_error: float = float("nan")
    p99_error: float = float("nan")
    size_bits: int | None = None
    components: list = field(default_factory=list)
    bit_rates: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), int))
    data: bytes | None = None
    decoder: object = None

    def __post_init__(self):
        self.n_frames, self.n_joints, self.fps = int(self.n_frames), int(self.n_joints), \
            float(self.fps)

    @property
    def duration(self) -> float:
        """Length of the clip in seconds, ``(n_frames − 1) / fps``."""
        return (self.n_frames - 1) / self.fps

    def nbytes(self) -> int:
        """Compressed size in bytes (header, constants as float32, key streams).

        Returns
        -------
        int
            ``len(to_bytes())`` for a ``"segments"`` clip; for a ``"keys"`` clip the
            stored bits of its layout rounded up to whole bytes.

        See Also
        --------
        raw_nbytes, ratio
        """
        if self.data is not None:
            return len(self.data)
        if self.size_bits is not None:
            return int(np.ceil(self.size_bits / 8))
        bits = 16 * 8
        for _tgt, (j, v) in self.constant.items():
            bits += len(j) * (8 + 32 * v.shape[-1])
        for s in self.streams.values():
            bits += 8 * 8 + s.nbits(self.n_frames)
        return int(np.ceil(bits / 8))

    def raw_nbytes(self) -> int:
        """Raw size in bytes: 10 float32 per joint per sample.

        Returns
        -------
        int

        See Also
        --------
        nbytes, animlib.compress.raw_nbytes
        """
        return raw_nbytes(self.n_frames, self.n_joints)

    @property
    def ratio(self) -> float:
        """Raw size / compressed size, raw = 10 float32 per joint per sample (ACL's count)."""
        return self.raw_nbytes() / self.nbytes()

    @property
    def ratio7(self) -> float:
        """Raw size / compressed size with raw = 7 float32 per joint per sample (rotation 4,
        translation 3: no scale)."""
        return 0.7 * self.raw_nbytes() / self.nbytes()

    def to_bytes(self) -> bytes:
        """The clip's byte string, which :func:`~animlib.compress.decompress` reads back.

        Returns
        -------
        bytes
            The format of :mod:`animlib.compress.container`; ``len`` is :meth:`nbytes`.

        Raises
        ------
        ValueError
            For a ``"keys"`` clip (the keyframe method has no byte format).
        """
        if self.data is None:
            raise ValueError(f"method: a {self.method!r} clip has no byte format; compress "
                             "with method='segments'")
        return self.data

    @property
    def n_keys(self) -> int:
        """Stored samples of all animated channels (``"segments"``: of all animated
        components)."""
        if self.decoder is not None:
            return int(len(self.components) * self.n_frames)
        return int(sum(len(s.key_frames) for s in self.streams.values()))

    def __repr__(self):
        return (f"CompressedClip({self.name!r}, {self.n_frames} frames, {self.n_joints} joints, "
                f"{self.nbytes()} bytes, ratio {self.ratio:.1f}:1, max error {self.max_error:.3g})")

    def sample(self, t) -> Pose:
        """Decompressed pose at times ``t``.

        Parameters
        ----------
        t : array_like, shape (...)
            Times in seconds, clamped to ``[0, duration]``.

        Returns
        -------
        Pose, frame shape (...)
            Local poses; rotations are unit quaternions.

        See Also
        --------
        decompress
        """
        if self.decoder is not None:
            return self.decoder.sample(t, self.fps)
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
        """All frames of the clip.

        Returns
        -------
        Pose, frame shape (n_frames,)

        See Also
        --------
        sample
        """
        if self.decoder is not None:
            out = self.decoder.frames(np.arange(self.n_frames))
            return Pose(out[..., :3], out[..., 3:7], out[..., 7:])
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


def _measured(clip: CompressedClip, skeleton: Skeleton, pose: Pose, *,
              shell_distance: float = SHELL_DISTANCE) -> CompressedClip:
    """``clip`` with the shell errors of its decompressed frames against ``pose``."""
    err = shell_error(skeleton, pose, clip.decompress(), shell_distance=shell_distance)
    return dataclasses.replace(clip, errors=err, max_error=float(err.max()),
                               p99_error=float(np.percentile(err, 99)))
