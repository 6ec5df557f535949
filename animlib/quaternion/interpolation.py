"""Interpolating quaternions: lerp, nlerp, slerp; exp and log; the angle between
two rotations and sign continuity along a sequence.

Conventions are stated in :mod:`animlib.quaternion`.

References
----------
.. [Shoemake85] K. Shoemake, "Animating rotation with quaternion curves",
   SIGGRAPH 1985, doi:10.1145/325165.325242 (slerp).
"""
from __future__ import annotations

import numpy as np

from .algebra import (_arr, _blocked, _mul, _require_nonzero, _require_unit, _scaled_sqnorm,
                      _sqnorm)

__all__ = ["lerp", "nlerp", "slerp", "exp", "log", "angle_between", "align_signs"]


# --------------------------------------------------------------------------- interpolation

def _t_array(t) -> np.ndarray:
    return _arr(t, "t", None)


def lerp(p, q, t, *, shortest: bool = True) -> np.ndarray:
    """Component-wise linear interpolation ``(1 - t) p + t q`` (not normalised).

    Parameters
    ----------
    p, q : array_like, shape (..., 4)
        Quaternions (any finite values).
    t : array_like, shape (...)
        Parameter; broadcasts with the leading axes of ``p`` and ``q``
        (``p, q`` of shape ``(4,)`` with ``t`` of shape ``(T,)`` give ``(T, 4)``).
    shortest : bool
        If true (default), use ``-q`` where ``dot(p, q) < 0``.

    Returns
    -------
    ndarray, shape (..., 4)
        Exactly ``p`` at ``t = 0`` and ``±q`` at ``t = 1``.

    See Also
    --------
    nlerp, slerp
    """
    p, q, t = _arr(p, "p"), _arr(q, "q"), _t_array(t)
    if shortest:
        q = np.where((np.einsum("...i,...i->...", *np.broadcast_arrays(p, q)) < 0)[..., None],
                     -q, q)
    t = t[..., None]
    return (1.0 - t) * p + t * q


def nlerp(p, q, t, *, shortest: bool = True) -> np.ndarray:
    """Normalised linear interpolation of unit quaternions.

    Cheap and torque-free but not constant speed (it is fastest mid-way).

    Parameters
    ----------
    p, q : array_like, shape (..., 4)
        Unit quaternions (tolerance ``UNIT_TOLERANCE``).
    t : array_like, shape (...)
        Parameter; broadcasts with the leading axes of ``p`` and ``q`` as in
        :func:`lerp`.
    shortest : bool
        If true (default), use ``-q`` where ``dot(p, q) < 0``.

    Returns
    -------
    ndarray, shape (..., 4)
        Unit quaternions on the great arc from ``p`` to ``±q``.

    See Also
    --------
    lerp, slerp

    Raises
    ------
    ValueError
        With ``shortest=False`` if the chord passes through zero (``q = -p`` at
        ``t = 1/2``).
    """
    p, q, t = _arr(p, "p", finite=False), _arr(q, "q", finite=False), _t_array(t)
    _require_unit(p, "p")
    _require_unit(q, "q")
    r = lerp(p, q, t, shortest=shortest)
    n2 = _sqnorm(r)
    if np.any(n2 < 1e-30):
        raise ValueError("p, q: antipodal quaternions with shortest=False: the linear "
                         "interpolant passes through zero and has no direction")
    return r / np.sqrt(n2)[..., None]


def slerp(p, q, t, *, shortest: bool = True) -> np.ndarray:
    """Spherical linear interpolation of unit quaternions [Shoemake85]_.

    ``slerp(p, q, t) = sin((1-t)θ)/sin θ · p + sin(tθ)/sin θ · q`` with
    ``cos θ = dot(p, q)``: constant angular speed along the great arc.

    Parameters
    ----------
    p, q : array_like, shape (..., 4)
        Unit quaternions (tolerance ``UNIT_TOLERANCE``).
    t : array_like, shape (...)
        Parameter; broadcasts with the leading axes of ``p`` and ``q``:
        ``(N,4), (N,4), (N,)`` → ``(N,4)``; ``(4,), (4,), (T,)`` → ``(T,4)``;
        scalar ``t`` → ``p``'s shape. Values outside ``[0, 1]`` extrapolate.
    shortest : bool
        If true (default), interpolate towards ``-q`` where ``dot(p, q) < 0``,
        the shorter way round (rotation angle at most π).

    Returns
    -------
    ndarray, shape (..., 4)
        Exactly ``p`` at ``t = 0`` and exactly ``q`` (``-q`` if it was flipped)
        at ``t = 1``.

    Notes
    -----
    The shortest-path flip is folded into the weight of ``q``. θ is
    ``acos(|dot|)``: its rounding error near θ = 0 is large relative to θ but
    enters the weights only at second order, so the result stays within a few
    ulps; for θ = 0 (also when the dot rounds to 1) the weights are ``1 - t, t``.
    ``sin θ`` is ``sqrt((1 - c)(1 + c))`` with ``c = cos θ`` (one sine fewer), and
    the weights at ``t = 0`` and ``t = 1`` are set to exactly 1 and 0.
    With ``shortest=False`` and near-antipodal inputs (θ within 1e-6 of π), where
    the sine weights would cancel, the arc is built from ``p`` and the unit
    direction of ``q``'s component orthogonal to ``p`` (for exact antipodes any
    orthogonal direction: every such great half-circle is a valid answer).

    Raises
    ------
    ValueError
        If ``p`` or ``q`` is not unit (naming the first offending index), or
        any argument has a wrong trailing shape or a non-finite value.

    See Also
    --------
    lerp, nlerp, angle_between, animlib.curves.SlerpCurve
    """
    p, q, t = _arr(p, "p", finite=False), _arr(q, "q", finite=False), _t_array(t)
    out, _ = _blocked(lambda a, b, c: _slerp(a, b, c, shortest), [p, q, t], (1, 1, 0), (4,),
                      unit=(0, 1), names=("p", "q", "t"))
    return out


def _slerp(p, q, t, shortest):
    pq = p * q
    d = pq[..., 0] + pq[..., 1] + pq[..., 2] + pq[..., 3]
    if shortest:
        sign = np.where(d < 0, -1.0, 1.0)
        d = np.abs(d)
    c = np.clip(d, -1.0, 1.0)
    theta = np.arccos(c)
    s = np.sqrt((1.0 - c) * (1.0 + c))         # sin(theta) without a third sine
    zero = s == 0.0
    inv_s = 1.0 / np.where(zero, 1.0, s)
    wa = np.sin((1.0 - t) * theta) * inv_s
    wb = np.sin(t * theta) * inv_s
    if zero.any():
        wa = np.where(zero, 1.0 - t, wa)
        wb = np.where(zero, t, wb)
    # exact ends (sin(theta) * inv_s may differ from 1 in the last bit)
    wa = np.where(t == 0.0, 1.0, wa)
    wb = np.where(t == 1.0, 1.0, wb)
    if shortest:
        wb *= sign
    # wa p + wb q component by component: broadcasting wa[..., None] against a
    # last axis of 4 runs numpy's inner loop 4 elements at a time, which is slower
    shape = np.broadcast_shapes(wa.shape, p.shape[:-1], q.shape[:-1])
    out = np.empty(shape + (4,))
    tmp = np.empty(shape)
    for k in range(4):                          # the 4 components
        o = out[..., k]
        np.multiply(wa, p[..., k], out=o)
        np.multiply(wb, q[..., k], out=tmp)
        o += tmp
    if not shortest:
        anti = theta > np.pi - 1e-6
        if anti.any():
            out = _slerp_antipodal(p, q, t, anti, out)
    return out


def _slerp_antipodal(p, q, t, anti, out):
    # Near q = -p: slerp = cos(t θ) p + sin(t θ) u with u the unit direction of
    # q - (p.q) p, computed as e - (p.e) p with e = q + p (no cancellation), and
    # θ = 2 atan2(|p - q|, |p + q|), accurate near π.
    shape = out.shape
    m = np.broadcast_to(anti, shape[:-1])
    ps = np.broadcast_to(p, shape)[m]
    qs = np.broadcast_to(q, shape)[m]
    ts = np.broadcast_to(t, shape[:-1])[m]
    e = qs + ps
    ths = 2.0 * np.arctan2(np.sqrt(_sqnorm(qs - ps)), np.sqrt(_sqnorm(e)))
    u = e - np.einsum("...i,...i->...", ps, e)[..., None] * ps
    un = np.sqrt(_sqnorm(u))
    small = un < 1e-300
    perp = np.stack([-ps[:, 1], ps[:, 0], -ps[:, 3], ps[:, 2]], axis=-1)
    u = np.where(small[:, None], perp, u / np.where(small, 1.0, un)[:, None])
    ths = np.where(small, np.pi, ths)
    r = np.cos(ts * ths)[:, None] * ps + np.sin(ts * ths)[:, None] * u
    r = np.where((ts == 1.0)[:, None], qs, r)
    r = np.where((ts == 0.0)[:, None], ps, r)
    out = np.array(np.broadcast_to(out, shape), copy=True)
    out[m] = r
    return out


# --------------------------------------------------------------------------- exp / log

#: Largest scalar part whose exponential is a finite double (ln of the largest double).
_EXP_MAX = float(np.log(np.finfo(float).max))


def exp(q) -> np.ndarray:
    """Quaternion exponential ``e^(w, v) = e^w (cos|v|, v sin|v| / |v|)``.

    For a pure quaternion ``(0, φ/2 · a)`` with unit ``a`` the result is the unit
    quaternion of the rotation by φ about ``a``; ``sin|v| / |v|`` is evaluated
    as ``sinc``, exact at ``v = 0``.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Finite quaternions with scalar part ``w <= ln(max double) ≈ 709.78``.

    Returns
    -------
    ndarray, shape (..., 4)

    Raises
    ------
    ValueError
        If some ``e^w`` overflows (a clear error instead of ``inf``/``nan``).

    See Also
    --------
    log, from_rotation_vector
    """
    q = _arr(q, "q")
    v = q[..., 1:]
    n2, s = _scaled_sqnorm(v)
    n = np.sqrt(n2) if s is None else np.sqrt(n2) * s
    w = q[..., 0]
    if w.size and w.max() > _EXP_MAX:
        i = np.unravel_index(int(np.argmax(w)), w.shape) if w.ndim else ()
        raise ValueError(f"q: scalar part {float(np.max(w))!r} at index {list(i)} makes e^w "
                         f"overflow (e^w is finite only for w <= {_EXP_MAX:.2f})")
    ew = np.exp(w)
    out = np.empty(q.shape)
    out[..., 0] = ew * np.cos(n)
    out[..., 1:] = v * (ew * np.sinc(n / np.pi))[..., None]
    return out


def log(q) -> np.ndarray:
    """Quaternion logarithm ``log q = (ln|q|, v/|v| · atan2(|v|, w))``.

    The inverse of :func:`exp` on the principal branch (vector part of length
    at most π).

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Non-zero finite quaternions; unit ones need not be flagged as such.

    Returns
    -------
    ndarray, shape (..., 4)
        For unit ``q`` the scalar part is 0 and the vector part is ``φ/2 · a``
        (half the rotation angle times the axis), the half-angle in ``[0, π]``:
        ``q`` and ``-q`` have different logarithms (use
        :func:`to_rotation_vector` for one that treats them alike). For a
        negative real ``q = (w < 0, 0, 0, 0)`` the direction is undefined and
        ``(1, 0, 0)`` is used.

    Raises
    ------
    ValueError
        If some ``q`` is zero (its logarithm is -∞).

    See Also
    --------
    exp, to_rotation_vector
    """
    q = _arr(q, "q")
    n2 = _sqnorm(q)
    _require_nonzero(n2, "q")
    v = q[..., 1:]
    vn = np.sqrt(_sqnorm(v))
    w = q[..., 0]
    ang = np.arctan2(vn, w)
    pos = vn > 0
    out = np.empty(q.shape)
    out[..., 0] = 0.5 * np.log(n2)
    # unit direction first, then the angle: no overflow for subnormal |v|
    out[..., 1:] = (v / np.where(pos, vn, 1.0)[..., None]) * ang[..., None]
    neg_real = ~pos & (w < 0)
    if np.any(neg_real):
        out[..., 1:] = np.where(neg_real[..., None], [np.pi, 0.0, 0.0], out[..., 1:])
    return out


# --------------------------------------------------------------------------- angles and signs

def angle_between(p, q) -> np.ndarray:
    """Angle in ``[0, π]`` of the rotation taking ``p`` to ``q``; ``q`` and ``-q`` count alike.

    ``2 atan2(|vec(p* q)|, |scal(p* q)|)``, which is scale-invariant, so any
    non-zero quaternions are accepted (zero raises ``ValueError``). Accurate for
    tiny angles, unlike ``2 acos|dot|``. This is the checker's rotation metric.

    Parameters
    ----------
    p, q : array_like, shape (..., 4)
        Non-zero finite quaternions; leading axes broadcast.

    Returns
    -------
    ndarray, shape (...)
        Angle in radians.

    Raises
    ------
    ValueError
        If some ``p`` or ``q`` is zero.

    See Also
    --------
    dot, align_signs, slerp
    """
    p, q = _arr(p, "p"), _arr(q, "q")
    _require_nonzero(_sqnorm(p), "p")
    _require_nonzero(_sqnorm(q), "q")
    return _angle_between_impl(p, q)


def _angle_between_impl(p, q) -> np.ndarray:
    """Angle in ``[0, π]`` between rotations ``p`` and ``q`` (q ≡ −q), unvalidated.

    ``2 atan2(|vec(p* q)|, |scal(p* q)|)``: scale-invariant, accurate near 0 and
    near π. The one formula for this angle in the library (the kernel of
    :func:`angle_between`); zero quaternions give NaN-free garbage (0), so
    callers that may see them check first.
    """
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    pc = p * np.array([1.0, -1.0, -1.0, -1.0])
    r = _mul(pc, q)
    return 2.0 * np.arctan2(np.sqrt(_sqnorm(r[..., 1:])), np.abs(r[..., 0]))


def _align_signs_impl(q, axis: int = 0) -> np.ndarray:
    """Sign continuity along ``axis``, unvalidated (the kernel of :func:`align_signs`)."""
    q = np.asarray(q, dtype=float)
    if q.ndim < 2:
        return q.copy()
    q = np.moveaxis(q, axis, 0)
    d = np.einsum("...i,...i->...", q[1:], q[:-1])
    flip = np.concatenate([np.zeros((1,) + d.shape[1:], dtype=bool), d < 0])
    parity = np.cumsum(flip, axis=0) % 2 == 1
    out = np.where(parity[..., None], -q, q)
    return np.moveaxis(out, 0, axis)


def align_signs(q, *, axis: int = 0) -> np.ndarray:
    """Flip quaternions along ``axis`` so consecutive ones lie in one hemisphere.

    Each quaternion is replaced by ``±q`` such that its dot product with its
    predecessor is non-negative (``q`` and ``-q`` are the same rotation), so that
    interpolating or filtering neighbours goes the short way. Vectorised: the
    flips are a cumulative parity of the sign changes.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Quaternions (any finite values; the first along ``axis`` keeps its sign).
    axis : int
        The sequence (time) axis; not the last one. A single quaternion
        (shape ``(4,)``) is returned unchanged (as a copy).

    Returns
    -------
    ndarray, same shape as ``q``

    See Also
    --------
    angle_between, slerp
    """
    q = _arr(q, "q")
    if q.ndim >= 2 and not 0 <= (axis + q.ndim if axis < 0 else axis) < q.ndim - 1:
        raise ValueError(f"axis: expected a leading axis of q (shape {q.shape}), got {axis}")
    return _align_signs_impl(q, axis)
