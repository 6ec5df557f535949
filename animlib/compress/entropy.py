"""Lossless coding of integer codes: prediction residuals, zigzag, Golomb-Rice.

The ``"segments"`` method stores each segment's quantised integer codes in the
cheapest of six formats: plain codes, or prediction residuals of order 0, 1 or
2 (:func:`predict_residuals`) with one fixed width or Golomb-Rice coded
(:func:`rice_encode`) after a :func:`zigzag` map to non-negative integers.
Decoding is a cumulative sum per prediction order
(:func:`integrate_residuals`) and, for Rice codes, a search of the zeros of
the unary stream (:func:`rice_decode`) -- array operations, no loop over
samples.

Reference: R. F. Rice, "Some practical universal noiseless coding techniques",
JPL Publication 79-22, 1979.
"""
from __future__ import annotations

import numpy as np

__all__ = ["predict_residuals", "integrate_residuals", "zigzag", "unzigzag", "rice_encode",
           "rice_decode"]


def predict_residuals(codes, order: int) -> np.ndarray:
    """Residuals of integer codes after a polynomial prediction along the last axis.

    Order 0 returns the codes; order 1 the first code and the first differences
    ``c[i] − c[i−1]``; order 2 the first code, the first difference and then the
    second differences ``c[i] − 2 c[i−1] + c[i−2]`` (the first ``order`` entries
    are the *heads*). Exact on integers.

    Parameters
    ----------
    codes : array_like of int, shape (..., L)
        One segment per row.
    order : {0, 1, 2}
        Degree of the prediction.

    Returns
    -------
    ndarray of int64, shape (..., L)
        The heads followed by the residuals.

    See Also
    --------
    integrate_residuals : the inverse.
    zigzag : residuals to non-negative integers.
    """
    r = np.array(codes, np.int64)
    for i in range(int(order)):
        r[..., i + 1:] = np.diff(r[..., i:], axis=-1)
    return r


def integrate_residuals(residuals, order: int) -> np.ndarray:
    """Inverse of :func:`predict_residuals`: a cumulative sum per order (vectorised).

    Parameters
    ----------
    residuals : array_like of int, shape (..., L)
        Heads and residuals, as returned by :func:`predict_residuals`.
    order : {0, 1, 2}
        The order they were predicted with.

    Returns
    -------
    ndarray of int64, shape (..., L)
        The codes.

    See Also
    --------
    predict_residuals
    """
    c = np.array(residuals, np.int64)
    for i in reversed(range(int(order))):
        c[..., i:] = np.cumsum(c[..., i:], axis=-1)
    return c


def zigzag(r) -> np.ndarray:
    """Signed integers to non-negative ones: 0, −1, 1, −2, … → 0, 1, 2, 3, …

    Parameters
    ----------
    r : array_like of int, shape (...)

    Returns
    -------
    ndarray of int64, shape (...)
        ``2 r`` for ``r >= 0``, ``−2 r − 1`` otherwise.

    See Also
    --------
    unzigzag : the inverse.
    rice_encode
    """
    r = np.asarray(r, np.int64)
    return np.where(r >= 0, 2 * r, -2 * r - 1)


def unzigzag(z) -> np.ndarray:
    """Inverse of :func:`zigzag`.

    Parameters
    ----------
    z : array_like of int, shape (...)
        Non-negative integers.

    Returns
    -------
    ndarray of int64, shape (...)

    See Also
    --------
    zigzag
    """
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

    Raises
    ------
    ValueError
        On a negative value or a parameter outside 0..30.

    See Also
    --------
    rice_decode : the inverse.

    References
    ----------
    R. F. Rice, "Some practical universal noiseless coding techniques", JPL
    Publication 79-22, 1979.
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


def rice_decode(unary, low, k, n: int) -> np.ndarray:
    """Inverse of :func:`rice_encode` for ``n`` values with parameters ``k``.

    Parameters
    ----------
    unary, low : array_like of bool
        The two streams of :func:`rice_encode`.
    k : int or array_like of int, shape (n,)
        Rice parameter per value (as encoded).
    n : int
        Number of values.

    Returns
    -------
    ndarray of int64, shape (n,)
        The non-negative values.

    See Also
    --------
    rice_encode
    """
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
