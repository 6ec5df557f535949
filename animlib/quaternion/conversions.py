"""Quaternion conversions: axis-angle, rotating vectors, matrices, Euler angles,
rotation vectors and the scalar-last order.

Conventions are stated in :mod:`animlib.quaternion`.

References
----------
.. [Shepperd78] S. W. Shepperd, "Quaternion from rotation matrix", Journal of
   Guidance and Control 1(3), 1978, doi:10.2514/3.55767b.
.. [BV22] E. Bernardes, S. Viollet, "Quaternion to Euler angles conversion: a
   direct, general and computationally efficient method", PLoS ONE 17(11), 2022,
   doi:10.1371/journal.pone.0276302.
"""
from __future__ import annotations

import numpy as np

from .algebra import _arr, _blocked, _check_result, _mul, _require_unit, _sqnorm
from .interpolation import exp, log

__all__ = ["from_axis_angle", "to_axis_angle", "rotate", "rotate_sandwich", "to_matrix",
           "from_matrix", "from_euler", "to_euler", "EULER_ORDERS", "from_rotation_vector",
           "to_rotation_vector", "from_xyzw", "to_xyzw"]

#: The 12 Euler / Tait-Bryan axis orders accepted by :func:`from_euler` and :func:`to_euler`.
EULER_ORDERS = ("xyz", "xzy", "yxz", "yzx", "zxy", "zyx",
                "xyx", "xzx", "yxy", "yzy", "zxz", "zyz")


# --------------------------------------------------------------------------- axis-angle

def from_axis_angle(axis, angle) -> np.ndarray:
    """Quaternion ``(cos φ/2, a sin φ/2)`` of the rotation by ``angle`` about ``axis``.

    Parameters
    ----------
    axis : array_like, shape (..., 3)
        Rotation axis; any non-zero length (it is normalised). Zero raises ``ValueError``.
    angle : array_like, shape (...)
        Angle in radians, right-hand rule. Broadcasts against ``axis[..., 0]``.

    Returns
    -------
    ndarray, shape (..., 4)
        Unit quaternion(s).

    See Also
    --------
    to_axis_angle, from_rotation_vector, animlib.rotation.from_axis_angle
    """
    axis = _arr(axis, "axis", (3,))
    angle = _arr(angle, "angle", None)
    n2 = _sqnorm(axis)
    if np.any(n2 == 0.0):
        zero = np.atleast_1d(n2 == 0.0)
        idx = tuple(int(i) for i in np.argwhere(zero)[0]) if np.ndim(n2) else ()
        raise ValueError(f"axis: zero-length axis at index {list(idx) if idx else '(scalar)'}")
    half = 0.5 * angle
    s = np.sin(half) / np.sqrt(n2)
    shape = np.broadcast_shapes(axis.shape[:-1], np.shape(angle))
    out = np.empty(shape + (4,))
    out[..., 0] = np.cos(half)
    out[..., 1:] = axis * s[..., None]
    return out


def to_axis_angle(q):
    """Axis and angle of unit quaternion(s).

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Unit quaternion(s) (tolerance ``UNIT_TOLERANCE``).

    Returns
    -------
    axis : ndarray, shape (..., 3)
        Unit axis. For the identity (angle 0) it is ``(1, 0, 0)`` by convention.
    angle : ndarray, shape (...)
        Angle in ``[0, π]``: ``q`` and ``-q`` give the same rotation, and the one
        with ``w >= 0`` is reported, so the axis may come out as ``-a`` for an
        input built with an angle above π.

    See Also
    --------
    from_axis_angle, to_rotation_vector, animlib.rotation.to_axis_angle

    Notes
    -----
    The angle is ``2 atan2(|v|, |w|)``, accurate for small and for near-π angles
    (unlike ``2 acos(w)``).
    """
    q = _arr(q, "q", finite=False)
    _require_unit(q, "q")
    v = q[..., 1:] * np.where(q[..., :1] < 0, -1.0, 1.0)
    s = np.sqrt(_sqnorm(v))
    angle = 2.0 * np.arctan2(s, np.abs(q[..., 0]))
    ok = s > 0
    axis = np.where(ok[..., None], v / np.where(ok, s, 1.0)[..., None], [1.0, 0.0, 0.0])
    return axis, angle


# --------------------------------------------------------------------------- rotating vectors

def _rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    # v' = v + 2 (w t + u x t),  t = u x v,  q = (w, u); component arithmetic into
    # preallocated buffers (fewer passes and allocations than np.cross).
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    vx, vy, vz = v[..., 0], v[..., 1], v[..., 2]
    shape = np.broadcast_shapes(w.shape, vx.shape)
    buf = np.empty((4,) + shape)
    tx, ty, tz, tmp = buf[0, ...], buf[1, ...], buf[2, ...], buf[3, ...]
    mul = np.multiply
    mul(y, vz, out=tx)
    mul(z, vy, out=tmp)
    tx -= tmp
    mul(z, vx, out=ty)
    mul(x, vz, out=tmp)
    ty -= tmp
    mul(x, vy, out=tz)
    mul(y, vx, out=tmp)
    tz -= tmp
    out = np.empty(shape + (3,))
    for o, a, b, c, d, e in ((out[..., 0], tx, y, tz, z, ty),
                             (out[..., 1], ty, z, tx, x, tz),
                             (out[..., 2], tz, x, ty, y, tx)):   # the 3 components
        mul(w, a, out=o)
        mul(b, c, out=tmp)
        o += tmp
        mul(d, e, out=tmp)
        o -= tmp
    out *= 2.0
    out += v
    return out


def rotate(q, v) -> np.ndarray:
    """Rotate vector(s) ``v`` by unit quaternion(s) ``q`` (fast form).

    Uses ``t = 2 u × v``, ``v' = v + w t + u × t`` with ``q = (w, u)``, which
    equals the sandwich ``q v q*`` (:func:`rotate_sandwich`) for unit ``q`` with
    about half the arithmetic.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Unit quaternion(s) (tolerance ``UNIT_TOLERANCE``).
    v : array_like, shape (..., 3)
        Vectors; leading axes broadcast with ``q``'s.

    Returns
    -------
    ndarray, shape (..., 3)

    See Also
    --------
    rotate_sandwich, to_matrix
    """
    q = _arr(q, "q", finite=False)
    v = _arr(v, "v", (3,), finite=False)
    with np.errstate(invalid="ignore", over="ignore"):   # bad input is reported below
        out, total = _blocked(_rotate, [q, v], (1, 1), (3,), unit=(0,), names=("q", "v"))
    return _check_result(out, {"v": v}, total)


def rotate_sandwich(q, v) -> np.ndarray:
    """Rotate vector(s) ``v`` literally as ``v' = q (0, v) q*`` (the lecture's formula).

    Two Hamilton products per vector; kept for teaching and as a second
    implementation in the tests. :func:`rotate` gives the same result faster.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Unit quaternion(s) (tolerance ``UNIT_TOLERANCE``).
    v : array_like, shape (..., 3)
        Vectors; leading axes broadcast with ``q``'s.

    Returns
    -------
    ndarray, shape (..., 3)
        The vector part of ``q (0, v) q*`` (its scalar part is 0).

    See Also
    --------
    rotate, mul
    """
    q = _arr(q, "q", finite=False)
    v = _arr(v, "v", (3,))
    _require_unit(q, "q")
    pv = np.zeros(v.shape[:-1] + (4,))
    pv[..., 1:] = v
    qc = q * np.array([1.0, -1.0, -1.0, -1.0])
    return _mul(_mul(q, pv), qc)[..., 1:]


# --------------------------------------------------------------------------- matrices

def to_matrix(q) -> np.ndarray:
    """Rotation matrix of unit quaternion(s), acting on column vectors.

    The lecture's matrix::

        | 1-2y²-2z²   2xy-2wz    2xz+2wy  |
        | 2xy+2wz     1-2x²-2z²  2yz-2wx  |
        | 2xz-2wy     2yz+2wx    1-2x²-2y²|

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Unit quaternion(s) (tolerance ``UNIT_TOLERANCE``).

    Returns
    -------
    ndarray, shape (..., 3, 3)

    See Also
    --------
    from_matrix, rotate
    """
    q = _arr(q, "q", finite=False)
    _require_unit(q, "q")
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    x2, y2, z2 = 2.0 * x, 2.0 * y, 2.0 * z
    xx, yy, zz = x * x2, y * y2, z * z2
    xy, xz, yz = x * y2, x * z2, y * z2
    wx, wy, wz = w * x2, w * y2, w * z2
    m = np.empty(q.shape[:-1] + (3, 3))
    m[..., 0, 0] = 1.0 - yy - zz
    m[..., 0, 1] = xy - wz
    m[..., 0, 2] = xz + wy
    m[..., 1, 0] = xy + wz
    m[..., 1, 1] = 1.0 - xx - zz
    m[..., 1, 2] = yz - wx
    m[..., 2, 0] = xz - wy
    m[..., 2, 1] = yz + wx
    m[..., 2, 2] = 1.0 - xx - yy
    return m


def from_matrix(m) -> np.ndarray:
    """Unit quaternion(s) of rotation matrices, robust on every branch.

    Shepperd's method [Shepperd78]_: the four products ``4 q_i q`` are the rows
    of a symmetric matrix built from ``m``; the row with the largest diagonal
    entry (``1 + tr``, ``1 + m00 - m11 - m22``, ...) is divided by its norm. The
    branch is chosen per matrix with a mask, so a batch may mix all four
    (near 180° the ``w`` branch would lose all precision). The result has
    ``w >= 0``.

    Parameters
    ----------
    m : array_like, shape (..., 3, 3)
        Rotation matrices acting on column vectors. Orthonormality is not
        checked (use :func:`animlib.rotation.is_rotation`); for a slightly
        non-orthonormal matrix the result is still a unit quaternion.

    Returns
    -------
    ndarray, shape (..., 4)

    See Also
    --------
    to_matrix, animlib.rotation.is_rotation
    """
    return _from_matrix_impl(_arr(m, "m", (3, 3)))


def _from_matrix_impl(m: np.ndarray) -> np.ndarray:
    """Shepperd's matrix → quaternion, unvalidated (the kernel of :func:`from_matrix`)."""
    m00, m01, m02 = m[..., 0, 0], m[..., 0, 1], m[..., 0, 2]
    m10, m11, m12 = m[..., 1, 0], m[..., 1, 1], m[..., 1, 2]
    m20, m21, m22 = m[..., 2, 0], m[..., 2, 1], m[..., 2, 2]
    shape = m.shape[:-2]
    # K[i] = 4 q_i q  (rows of the symmetric matrix); only the chosen row is formed.
    diag = np.empty(shape + (4,))
    diag[..., 0] = m00 + m11 + m22
    diag[..., 1] = m00 - m11 - m22
    diag[..., 2] = m11 - m00 - m22
    diag[..., 3] = m22 - m00 - m11
    k = np.argmax(diag, axis=-1)
    a, b, c = m21 - m12, m02 - m20, m10 - m01          # 4 w (x, y, z)
    d, e, f = m01 + m10, m02 + m20, m12 + m21          # 4 (xy, xz, yz)
    out = np.empty(shape + (4,))
    dk = np.take_along_axis(diag, k[..., None], axis=-1)[..., 0] + 1.0
    s0, s1, s2 = (k == 0), (k == 1), (k == 2)
    # Row k of K, selected component-wise with the branch masks.
    out[..., 0] = np.where(s0, dk, np.where(s1, a, np.where(s2, b, c)))
    out[..., 1] = np.where(s0, a, np.where(s1, dk, np.where(s2, d, e)))
    out[..., 2] = np.where(s0, b, np.where(s1, d, np.where(s2, dk, f)))
    out[..., 3] = np.where(s0, c, np.where(s1, e, np.where(s2, f, dk)))
    n = np.sqrt(_sqnorm(out))
    n = np.where(out[..., 0] < 0, -n, n)
    out /= n[..., None]
    return out


# --------------------------------------------------------------------------- Euler angles

def _parse_order(order) -> tuple[int, int, int]:
    if not isinstance(order, str) or order.lower() not in EULER_ORDERS:
        raise ValueError(
            f"order: expected one of {', '.join(EULER_ORDERS)} (any case), got {order!r}")
    return tuple("xyz".index(c) for c in order.lower())


def _elementary(axis: int, angle: np.ndarray) -> np.ndarray:
    half = 0.5 * angle
    out = np.zeros(np.shape(angle) + (4,))
    out[..., 0] = np.cos(half)
    out[..., 1 + axis] = np.sin(half)
    return out


def from_euler(angles, order: str = "xyz", *, extrinsic: bool = False) -> np.ndarray:
    """Quaternion(s) from three Euler angles.

    Parameters
    ----------
    angles : array_like, shape (..., 3)
        Angles ``(a1, a2, a3)`` in radians, about the axes named by ``order``.
    order : str
        One of the 12 orders in :data:`EULER_ORDERS`; letter case is ignored
        (unlike scipy, the case does not select intrinsic/extrinsic).
    extrinsic : bool
        ``False`` (default): intrinsic, each rotation about the axes already
        rotated, ``R = R_a1 R_a2 R_a3`` - e.g. a BVH joint with channels
        ``Zrotation Xrotation Yrotation`` is ``from_euler(angles, "zxy")``.
        ``True``: about the fixed axes, ``R = R_a3 R_a2 R_a1``.

    Returns
    -------
    ndarray, shape (..., 4)
        Unit quaternion(s).

    Raises
    ------
    ValueError
        For an ``order`` that is not one of the 12, or ``angles`` not of shape (..., 3).

    See Also
    --------
    to_euler, animlib.rotation.from_euler
    """
    i, j, k = _parse_order(order)
    a = _arr(angles, "angles", (3,))
    q1, q2, q3 = (_elementary(i, a[..., 0]), _elementary(j, a[..., 1]),
                  _elementary(k, a[..., 2]))
    if extrinsic:
        return _mul(_mul(q3, q2), q1)
    return _mul(_mul(q1, q2), q3)


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def to_euler(q, order: str = "xyz", *, extrinsic: bool = False) -> np.ndarray:
    """Euler angles of unit quaternion(s), the inverse of :func:`from_euler`.

    Uses the direct method of Bernardes & Viollet [BV22]_: for every order the
    middle angle is ``2 atan2(hypot(c, d), hypot(a, b))`` of a signed
    permutation ``(a, b, c, d)`` of ``q``'s components, and the outer angles are
    the sum and difference of two half-angles - no matrix, no ``asin``.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Unit quaternion(s) (tolerance ``UNIT_TOLERANCE``).
    order, extrinsic
        As in :func:`from_euler`.

    Returns
    -------
    ndarray, shape (..., 3)
        Angles in ``[-π, π]``; the middle one in ``[0, π]`` for proper Euler
        orders (``"zxz"`` ...) and in ``[-π/2, π/2]`` for Tait-Bryan orders.
        In gimbal lock (middle angle within 1e-13 of its limits) the third angle
        is set to 0 and the first carries the whole rotation. The rotation is
        reproduced; the angles are not unique there.

    See Also
    --------
    from_euler, animlib.rotation.to_euler
    """
    _parse_order(order)
    q = _arr(q, "q", finite=False)
    _require_unit(q, "q")
    return _to_euler_impl(q, order.lower(), extrinsic)


def _to_euler_impl(q: np.ndarray, order: str = "xyz", extrinsic: bool = False) -> np.ndarray:
    """Euler angles of unit quaternions, unvalidated (the kernel of :func:`to_euler`).

    ``order`` is a lower-case member of :data:`EULER_ORDERS`.
    """
    i, j, k = ("xyz".index(ch) for ch in order)
    if not extrinsic:            # R_i R_j R_k intrinsic == extrinsic sequence k, j, i
        i, k = k, i
    proper = i == k
    if proper:
        k = 3 - i - j
    eps = (i - j) * (j - k) * (k - i) // 2      # Levi-Civita symbol of (i, j, k)
    w, qi, qj, qk = q[..., 0], q[..., 1 + i], q[..., 1 + j], eps * q[..., 1 + k]
    if proper:
        a, b, c, d = w, qi, qj, qk
    else:
        a, b, c, d = w - qj, qi + qk, w + qj, qk - qi
    beta = 2.0 * np.arctan2(np.hypot(c, d), np.hypot(a, b))
    half_sum = np.arctan2(b, a)
    half_diff = np.arctan2(d, c)
    # Extrinsic sequence (first, mid, last) = (alpha, beta, gamma).
    alpha = half_sum - half_diff
    gamma = half_sum + half_diff
    tol = 1e-13                        # dropping the other half-angle costs < tol / 2
    lock0 = beta < tol                 # half_diff undefined
    lockpi = beta > np.pi - tol        # half_sum undefined
    if extrinsic:                      # the user's third angle is gamma: set it to 0
        alpha = np.where(lock0, 2.0 * half_sum, np.where(lockpi, -2.0 * half_diff, alpha))
        gamma = np.where(lock0 | lockpi, 0.0, gamma)
    else:                              # the user's third angle is alpha
        gamma = np.where(lock0, 2.0 * half_sum, np.where(lockpi, 2.0 * half_diff, gamma))
        alpha = np.where(lock0 | lockpi, 0.0, alpha)
    if not proper:
        beta = beta - 0.5 * np.pi
        gamma = eps * gamma
    out = np.empty(q.shape[:-1] + (3,))
    first, last = (alpha, gamma) if extrinsic else (gamma, alpha)
    out[..., 0] = _wrap(first)
    out[..., 1] = beta
    out[..., 2] = _wrap(last)
    return out


# --------------------------------------------------------------------------- rotation vectors

def from_rotation_vector(r) -> np.ndarray:
    """Unit quaternion of rotation vector(s) ``r = φ a`` (angle times unit axis).

    Equal to ``exp((0, r/2))``; the zero vector gives the identity.

    Parameters
    ----------
    r : array_like, shape (..., 3)
        Rotation vectors, length in radians.

    Returns
    -------
    ndarray, shape (..., 4)

    See Also
    --------
    to_rotation_vector, exp, animlib.rotation.from_rotation_vector
    """
    r = _arr(r, "r", (3,))
    pure = np.zeros(r.shape[:-1] + (4,))
    pure[..., 1:] = 0.5 * r
    return exp(pure)


def to_rotation_vector(q) -> np.ndarray:
    """Rotation vector ``φ a`` of unit quaternion(s), with ``φ`` in ``[0, π]``.

    ``q`` and ``-q`` give the same vector (the one with ``w >= 0`` is used).

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Unit quaternion(s) (tolerance ``UNIT_TOLERANCE``).

    Returns
    -------
    ndarray, shape (..., 3)

    See Also
    --------
    from_rotation_vector, log, animlib.rotation.to_rotation_vector
    """
    q = _arr(q, "q", finite=False)
    _require_unit(q, "q")
    q = np.where(q[..., :1] < 0, -q, q)
    return 2.0 * log(q)[..., 1:]


# --------------------------------------------------------------------------- conversions

def from_xyzw(q) -> np.ndarray:
    """Reorder scalar-last ``(x, y, z, w)`` (glTF, scipy's default) to ``(w, x, y, z)``.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Quaternions stored scalar last.

    Returns
    -------
    ndarray, shape (..., 4)
        The same quaternions, scalar first (a new array).

    See Also
    --------
    to_xyzw
    """
    q = _arr(q, "q")
    return np.concatenate([q[..., 3:], q[..., :3]], axis=-1)


def to_xyzw(q) -> np.ndarray:
    """Reorder ``(w, x, y, z)`` to scalar-last ``(x, y, z, w)`` (glTF, scipy's default).

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Quaternions in this library's order.

    Returns
    -------
    ndarray, shape (..., 4)
        The same quaternions, scalar last (a new array).

    See Also
    --------
    from_xyzw
    """
    q = _arr(q, "q")
    return np.concatenate([q[..., 1:], q[..., :1]], axis=-1)
