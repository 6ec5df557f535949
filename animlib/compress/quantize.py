"""Quantisation: smallest-three rotations, range-reduced translations and scales.

- Rotations as *smallest three* (:func:`quantize_rotations`): drop the largest
  component, 2 bits say which, the other three in ``b``-bit fixed point
  (J. Blow, "Hacking Quaternions", Game Developer, 2002).
- Translations and scales range reduced (:func:`quantize_range`): fixed point
  inside the minimum and extent over the samples.

The private helpers choose, for the keyframe method, the fewest bits per
channel that keep a channel's error within its tolerance -- either over the
whole clip (:func:`_choose_bits`) or per segment of :data:`_KEY_SEGMENT`
frames with per-segment ranges (:func:`_choose_segment_bits`, the "every frame
a key" option of that method).
"""
from __future__ import annotations

import numpy as np

from animlib import quaternion as quat
from animlib._validate import as_float_array

__all__ = ["quantize_rotations", "dequantize_rotations", "quantize_range", "dequantize_range"]

_BITS = tuple(range(4, 25))
_SQRT2 = np.sqrt(2.0)
_KEEP = np.array([[1, 2, 3], [0, 2, 3], [0, 1, 3], [0, 1, 2]])   # components kept per index
#: frames per segment of the keyframe method's segmented channels (as ACL: 16)
_KEY_SEGMENT = 16
#: bits of a segment's range inside the clip's range (keyframe method)
_RANGE_BITS = 8


def quantize_rotations(q, bits: int):
    """Smallest-three quantisation of unit quaternions.

    The largest-magnitude component is dropped (made positive: q ≡ −q) and
    recovered as ``sqrt(1 − a² − b² − c²)``; the other three lie in
    ``[−1/√2, 1/√2]`` and are stored as unsigned ``bits``-bit integers.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Unit quaternions ``(w, x, y, z)``.
    bits : int
        Bits per stored component, 2..24.

    Returns
    -------
    index : ndarray of uint8, shape (...)
        Which component was dropped (0..3).
    codes : ndarray of uint32, shape (..., 3)
        The other three components, in ``0 … 2^bits − 1``.

    Raises
    ------
    ValueError
        If ``bits`` is outside 2..24.

    See Also
    --------
    dequantize_rotations, quantize_range
    """
    q = as_float_array(q, "q", trailing=(4,))
    bits = int(bits)
    if not 2 <= bits <= 24:
        raise ValueError(f"bits: expected 2..24, got {bits}")
    i = np.argmax(np.abs(q), axis=-1)
    sign = np.where(np.take_along_axis(q, i[..., None], -1) < 0, -1.0, 1.0)
    q = q * sign
    rest = np.take_along_axis(q, _KEEP[i], -1)
    n = (1 << bits) - 1
    codes = np.round((np.clip(rest * _SQRT2, -1, 1) + 1) * 0.5 * n).astype(np.uint32)
    return i.astype(np.uint8), codes


def dequantize_rotations(index, codes, bits: int) -> np.ndarray:
    """Inverse of :func:`quantize_rotations`.

    Parameters
    ----------
    index : array_like of int, shape (...)
        Dropped component per quaternion.
    codes : array_like of int, shape (..., 3)
        The stored components.
    bits : int
        Bits per stored component (as quantised).

    Returns
    -------
    ndarray, shape (..., 4)
        Unit quaternions; the dropped component is non-negative.

    See Also
    --------
    quantize_rotations
    """
    n = (1 << int(bits)) - 1
    rest = (np.asarray(codes, float) / n * 2 - 1) / _SQRT2
    big = np.sqrt(np.maximum(1.0 - (rest * rest).sum(-1), 0.0))
    i = np.asarray(index, int)
    out = np.empty(rest.shape[:-1] + (4,))
    np.put_along_axis(out, _KEEP[i], rest, -1)
    np.put_along_axis(out, i[..., None], big[..., None], -1)
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


#: Bits per component :func:`quantize_range` supports (its codes are uint32).
_BITS_RANGE = (1, 32)


def _range_bits(bits) -> int:
    ok = isinstance(bits, (int, np.integer)) and not isinstance(bits, bool)
    if not ok or not _BITS_RANGE[0] <= int(bits) <= _BITS_RANGE[1]:
        raise ValueError(f"bits: expected an integer in {_BITS_RANGE[0]}..{_BITS_RANGE[1]} "
                         f"(codes are uint32), got {bits!r}")
    return int(bits)


def quantize_range(x, bits: int, *, lo=None, extent=None):
    """Range-reduced fixed-point quantisation along axis ``-2`` (samples).

    ``u = (x − lo) / extent`` in ``[0, 1]`` stored in ``bits`` bits per component.

    Parameters
    ----------
    x : array_like, shape (..., N, D)
        ``N`` samples of ``D`` components (e.g. translations in the skeleton's
        length unit).
    bits : int
        Bits per component, 1..32 (others are a ``ValueError``).
    lo, extent : array_like, shape (..., D), optional
        The range; default the minimum and range over the samples (a zero
        extent is stored as 1).

    Returns
    -------
    codes : ndarray of uint32, shape (..., N, D)
        In ``0 … 2^bits − 1``.
    lo, extent : ndarray of float32, shape (..., D)
        The range the codes refer to (in the unit of ``x``).

    See Also
    --------
    dequantize_range, quantize_rotations
    """
    bits = _range_bits(bits)
    x = as_float_array(x, "x")
    if lo is None:
        lo = x.min(axis=-2)
    if extent is None:
        extent = x.max(axis=-2) - lo
    lo = np.asarray(lo, np.float32)
    extent = np.where(np.asarray(extent) > 0, extent, 1.0).astype(np.float32)
    n = (1 << bits) - 1
    u = (x - lo[..., None, :]) / extent[..., None, :]
    return np.round(np.clip(u, 0, 1) * n).astype(np.uint32), lo, extent


def dequantize_range(codes, bits: int, lo, extent) -> np.ndarray:
    """Inverse of :func:`quantize_range`.

    Parameters
    ----------
    codes : array_like of int, shape (..., N, D)
    bits : int
        Bits per component (as quantised).
    lo, extent : array_like, shape (..., D)
        The range returned by :func:`quantize_range`.

    Returns
    -------
    ndarray, shape (..., N, D)
        ``lo + codes / (2^bits − 1) · extent``, in the unit of ``lo``.

    See Also
    --------
    quantize_range
    """
    n = (1 << _range_bits(bits)) - 1
    return (np.asarray(lo, float)[..., None, :]
            + np.asarray(codes, float) / n * np.asarray(extent, float)[..., None, :])


def _angle(a, b):
    """Rotation angle between unit quaternions (q ≡ −q), stable for small angles."""
    return quat._angle_between_impl(a, b)


def _channel_error(target, x, raw):
    """Error per sample: angle (rotations, ``x`` normalised first) or distance."""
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
    return quat.align_signs(xq, axis=1)


def _quantize_segmented(target, x, bits):
    """Per-segment range reduction, then ``bits``-bit fixed point (dequantised result).

    Rotations are stored *drop W*: flipped to ``w >= 0`` and ``w`` rebuilt from
    the unit norm; the three stored components (translations: all three) get a
    range per segment of :data:`_KEY_SEGMENT` frames, itself quantised to
    :data:`_RANGE_BITS` bits inside the clip's range (as ACL does).
    """
    if target == "rotation":
        v = np.where(x[..., :1] < 0, -x, x)[..., 1:]
    else:
        v = x
    C, F, D = v.shape
    nseg = -(-F // _KEY_SEGMENT)
    pad = np.concatenate([v, np.repeat(v[:, -1:], nseg * _KEY_SEGMENT - F, axis=1)], axis=1)
    seg = pad.reshape(C, nseg, _KEY_SEGMENT, D)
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


def _segmented_nbits(bits, n_frames):
    """Bits of segmented channels: values, segment bit rates and ranges, clip range.

    ``bits`` has shape (C, n_segments); returns (C,).
    """
    bits = np.asarray(bits).reshape(len(bits), -1)
    nseg = bits.shape[1]
    lengths = np.full(nseg, _KEY_SEGMENT)
    lengths[-1] = n_frames - _KEY_SEGMENT * (nseg - 1)
    return (3 * bits * lengths).sum(1) + nseg * (6 * _RANGE_BITS + 5) + 6 * 32 + 8


def _fewest_bits(error_of, tol, shape):
    """Smallest rate of :data:`_BITS` with ``error_of(b) <= tol``, elementwise over ``shape``
    (the top rate where none is enough). A loop over ~20 rates, vectorised inside."""
    bits = np.full(shape, _BITS[-1])
    done = np.zeros(shape, bool)
    for b in _BITS:
        ok = ~done & (error_of(b) <= tol)
        bits[ok] = b
        done |= ok
        if done.all():
            break
    return bits


def _choose_segment_bits(target, x, tol):
    """Smallest bit rate per channel and segment for the segmented channels (C, n_segments)."""
    C, F, _ = x.shape
    nseg = -(-F // _KEY_SEGMENT)
    idx = np.minimum(np.arange(nseg * _KEY_SEGMENT), F - 1)

    def error_of(b):
        err = _channel_error(target, _quantize_segmented(target, x, np.full(C, b)), x)
        return err[:, idx].reshape(C, nseg, _KEY_SEGMENT).max(axis=2)

    return _fewest_bits(error_of, np.asarray(tol, float)[:, None], (C, nseg))


def _choose_bits(target, x, tol):
    """Smallest bit rate per channel keeping the quantisation error <= tol (C,)."""
    C = len(x)

    def error_of(b):
        return _channel_error(target, _quantize(target, x, np.full(C, b)), x).max(axis=1)

    return _fewest_bits(error_of, tol, C)
