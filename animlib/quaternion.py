"""Quaternions for 3D rotation, vectorised over leading axes.

Conventions
-----------
* A quaternion is an array of shape ``(..., 4)`` ordered ``(w, x, y, z)``:
  scalar first, as the lecture writes ``q = (w, x, y, z) = (r, v)``.
  Other orders only through :func:`from_xyzw` / :func:`to_xyzw` (glTF, scipy).
* The product is Hamilton's, ``i² = j² = k² = ijk = -1``, so
  ``mul(p, q)`` is the rotation ``q`` followed by ``p`` (like ``P @ Q``).
* Rotations are active and act on column vectors: ``rotate(q, v) == to_matrix(q) @ v``.
* A unit quaternion and its negative are the same rotation (double cover).
  Every interpolation takes ``shortest=True`` by default, which flips ``q`` to
  ``-q`` when ``dot(p, q) < 0``.
* Angles are in radians.
* Every function broadcasts over the leading axes of its arguments.
* The hot paths (:func:`mul`, :func:`rotate`, :func:`slerp`) evaluate long
  arrays in cache-sized blocks of 8192 elements, each block fully vectorised
  (see ``_blocked``); results are identical to one pass.

Which functions need unit quaternions
-------------------------------------
Functions that read a quaternion *as a rotation* require unit input and raise
``ValueError`` when ``abs(norm(q) - 1) > UNIT_TOLERANCE`` (``1e-6``, from
:mod:`animlib._validate`): :func:`rotate`, :func:`rotate_sandwich`,
:func:`to_matrix`, :func:`to_axis_angle`, :func:`to_euler`,
:func:`to_rotation_vector`, :func:`nlerp`, :func:`slerp`.
The algebra accepts any finite quaternion: :func:`add`, :func:`dot`,
:func:`mul`, :func:`conj`, :func:`norm`, :func:`lerp`, :func:`exp`;
:func:`inv`, :func:`normalize`, :func:`log` and :func:`angle_between` accept
any non-zero quaternion and reject zero. Every function rejects NaN and
infinity and wrong trailing shapes with a ``ValueError`` naming the argument.

References
----------
.. [Shoemake85] K. Shoemake, "Animating rotation with quaternion curves",
   SIGGRAPH 1985, doi:10.1145/325165.325242 (slerp).
.. [Shoemake92] K. Shoemake, "Uniform random rotations", Graphics Gems III,
   1992, pp. 124-132.
.. [Shepperd78] S. W. Shepperd, "Quaternion from rotation matrix", Journal of
   Guidance and Control 1(3), 1978, doi:10.2514/3.55767b.
.. [BV22] E. Bernardes, S. Viollet, "Quaternion to Euler angles conversion: a
   direct, general and computationally efficient method", PLoS ONE 17(11), 2022,
   doi:10.1371/journal.pone.0276302.
"""
from __future__ import annotations

import numpy as np

from ._validate import UNIT_TOLERANCE, as_float_array, check_finite, check_unit

__all__ = [
    "identity", "add", "dot", "mul", "conj", "inv", "norm", "normalize",
    "from_axis_angle", "to_axis_angle", "rotate", "rotate_sandwich",
    "to_matrix", "from_matrix", "from_euler", "to_euler", "EULER_ORDERS",
    "lerp", "nlerp", "slerp", "exp", "log", "from_rotation_vector",
    "to_rotation_vector", "angle_between", "from_xyzw", "to_xyzw", "random",
    "UNIT_TOLERANCE",
]

#: The 12 Euler / Tait-Bryan axis orders accepted by :func:`from_euler` and :func:`to_euler`.
EULER_ORDERS = ("xyz", "xzy", "yxz", "yzx", "zxy", "zyx",
                "xyx", "xzx", "yxy", "yzy", "zxz", "zyz")


# --------------------------------------------------------------------------- validation
# Fast paths: one vectorised test, and the shared helpers only build the message.

def _arr(x, name: str, trailing: tuple | None = (4,), finite: bool = True) -> np.ndarray:
    a = as_float_array(x, name, trailing=trailing, finite=False)
    if finite and not np.isfinite(a).all():
        check_finite(a, name)
    return a


def _check_result(out: np.ndarray, inputs: dict, total=None) -> np.ndarray:
    """Reject non-finite input by looking at the output once.

    For the products used here a NaN or infinity in any input reaches the
    output (``inf * 0`` is NaN), so one ``sum`` of the result (``total``, if
    already known) replaces a per-input scan. Only when it is not finite are
    the inputs scanned, to name the offending element; finite inputs with a
    non-finite result overflowed.
    """
    with np.errstate(over="ignore", invalid="ignore"):
        if np.isfinite(out.sum() if total is None else total):
            return out
    for name, a in inputs.items():
        check_finite(a, name)
    if not np.isfinite(out).all():
        raise ValueError(f"{', '.join(inputs)}: the result overflows float64 "
                         f"(inputs are finite but too large)")
    return out


def _sqnorm(q: np.ndarray) -> np.ndarray:
    return np.einsum("...i,...i->...", q, q)


def _sqnorm_check(q: np.ndarray) -> np.ndarray:
    # for validation only: (q * q) @ ones is about twice as fast as einsum for a
    # last axis of 4, but BLAS may round a batch differently from a single row,
    # so results that are returned use the deterministic _sqnorm.
    with np.errstate(over="ignore", invalid="ignore"):   # huge or NaN input fails below
        return (q * q) @ np.ones(q.shape[-1])


def _require_unit(q: np.ndarray, name: str, n2: np.ndarray | None = None) -> None:
    if n2 is None:
        n2 = _sqnorm_check(q)
    lo, hi = (1.0 - UNIT_TOLERANCE) ** 2, (1.0 + UNIT_TOLERANCE) ** 2
    # min and max propagate NaN, so these two reductions check finiteness as well
    if n2.size and not (n2.min() >= lo and n2.max() <= hi):
        check_finite(q, name)
        with np.errstate(over="ignore"):
            check_unit(q, name)


def _require_nonzero(n2: np.ndarray, name: str) -> None:
    zero = n2 == 0.0
    if np.any(zero):
        idx = tuple(int(i) for i in np.argwhere(np.atleast_1d(zero))[0]) if np.ndim(zero) else ()
        where = "[" + ", ".join(map(str, idx)) + "]" if idx else "(scalar)"
        raise ValueError(f"{name}: zero quaternion at index {where} (|q|² is 0 in floating point, "
                         "so it has no direction)")


# --------------------------------------------------------------------------- cache blocking

#: Elements per block in :func:`_blocked` (temporaries of a block stay in L2 cache).
_BLOCK = 8192


def _blocked(kernel, arrays, cores, out_core, unit=(), names=()):
    """Evaluate ``kernel(*arrays)`` block by block along the flattened leading axes.

    The hot kernels (mul, rotate, slerp) make 10-30 elementwise numpy passes;
    over 10⁶ elements every pass streams its operands from main memory. Cut
    into blocks of ``_BLOCK`` elements, each still fully vectorised, the
    temporaries stay in cache, which is about 3× faster on 10⁶ elements. The
    loop runs over blocks (``n / _BLOCK`` iterations), never over elements.

    Parameters
    ----------
    kernel : callable
        Vectorised function of the (blocked) arrays; broadcasts like numpy.
    arrays : list of ndarray
        Arguments, each with ``cores[i]`` trailing core axes; their leading
        shapes must be equal or ``()`` (else the kernel runs unblocked).
    out_core : tuple
        Trailing shape of the result.
    unit : tuple of int
        Indices of arguments that must be unit quaternions (checked per block,
        and on failure again on the whole argument for the message).
    names : tuple of str
        Argument names for the messages, aligned with ``arrays``.

    Returns
    -------
    out : ndarray
        ``kernel``'s result of shape ``lead + out_core``.
    total : float
        Sum of the result (NaN or infinite iff some element is).
    """
    leads = [a.shape[:a.ndim - c] for a, c in zip(arrays, cores, strict=True)]
    shape = np.broadcast_shapes(*leads)
    n = int(np.prod(shape))
    full = [lead == shape and lead != () for lead in leads]
    if n < 2 * _BLOCK or not all(f or lead == () for f, lead in zip(full, leads, strict=True)):
        for i in unit:
            _require_unit(arrays[i], names[i])
        out = kernel(*arrays)
        return out, out.sum()
    for i in unit:
        if not full[i]:
            _require_unit(arrays[i], names[i])
    flat = [a.reshape((n,) + a.shape[a.ndim - c:]) if f else a
            for a, c, f in zip(arrays, cores, full, strict=True)]
    lo, hi = (1.0 - UNIT_TOLERANCE) ** 2, (1.0 + UNIT_TOLERANCE) ** 2
    out = np.empty((n,) + tuple(out_core))
    total = 0.0
    for start in range(0, n, _BLOCK):          # over blocks of _BLOCK elements
        sl = slice(start, start + _BLOCK)
        blk = [a[sl] if f else a for a, f in zip(flat, full, strict=True)]
        for i in unit:
            if full[i]:
                n2 = _sqnorm_check(blk[i])
                if not (n2.min() >= lo and n2.max() <= hi):
                    _require_unit(arrays[i], names[i])      # raises, naming the global index
        r = kernel(*blk)
        out[sl] = r
        total += r.sum()
    return out.reshape(shape + tuple(out_core)), total


# --------------------------------------------------------------------------- algebra

def identity(shape=()) -> np.ndarray:
    """Identity rotations ``(1, 0, 0, 0)``.

    Parameters
    ----------
    shape : int or tuple of int
        Leading shape; the result has shape ``shape + (4,)``.

    Returns
    -------
    ndarray, shape (..., 4)
    """
    shape = (shape,) if np.isscalar(shape) else tuple(shape)
    q = np.zeros(shape + (4,))
    q[..., 0] = 1.0
    return q


def add(p, q) -> np.ndarray:
    """Component-wise sum ``p + q`` ("součet po složkách").

    Parameters
    ----------
    p, q : array_like, shape (..., 4)
        Any finite quaternions; leading axes broadcast.

    Returns
    -------
    ndarray, shape (..., 4)
    """
    return _arr(p, "p") + _arr(q, "q")


def dot(p, q) -> np.ndarray:
    """Component-wise (4D) dot product ``w1 w2 + x1 x2 + y1 y2 + z1 z2``.

    For unit quaternions ``|dot(p, q)| = cos(θ/2)`` where θ is the angle of the
    rotation taking ``p`` to ``q``; a negative sign says that ``-q`` is nearer
    to ``p`` than ``q`` on the 4D sphere (the shortest-path test).

    Parameters
    ----------
    p, q : array_like, shape (..., 4)
        Any finite quaternions; leading axes broadcast.

    Returns
    -------
    ndarray, shape (...)
    """
    p, q = _arr(p, "p"), _arr(q, "q")
    return np.einsum("...i,...i->...", *np.broadcast_arrays(p, q))


def _mul(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    # Hamilton product through the Cayley-Dickson form q = a + b j with complex
    # a = w + x i, b = y + z i (j c = conj(c) j):
    #   (a + b j)(c + d j) = (a c - b conj(d)) + (a d + b conj(c)) j.
    # Viewing (..., 4) floats as (..., 2) complex halves the number of array passes
    # compared with the 16 real products (same arithmetic, fewer temporaries).
    pc = np.ascontiguousarray(p).view(np.complex128)
    qc = np.ascontiguousarray(q).view(np.complex128)
    a, b = pc[..., 0], pc[..., 1]
    c, d = qc[..., 0], qc[..., 1]
    shape = np.broadcast_shapes(a.shape, c.shape)
    out = np.empty(shape + (2,), dtype=np.complex128)
    tmp = np.empty(shape, dtype=np.complex128)
    o0, o1 = out[..., 0], out[..., 1]
    np.multiply(a, c, out=o0)
    np.conjugate(d, out=tmp)
    tmp *= b
    o0 -= tmp
    np.multiply(a, d, out=o1)
    np.conjugate(c, out=tmp)
    tmp *= b
    o1 += tmp
    return out.view(np.float64)


def mul(p, q) -> np.ndarray:
    """Hamilton product ``p q``.

    ``(r1, v1)(r2, v2) = (r1 r2 - v1·v2, r1 v2 + r2 v1 + v1 × v2)``.
    For unit quaternions, ``mul(p, q)`` rotates by ``q`` first, then by ``p``:
    ``to_matrix(mul(p, q)) == to_matrix(p) @ to_matrix(q)``.
    Associative, not commutative. Any finite quaternions are accepted.

    Parameters
    ----------
    p, q : array_like, shape (..., 4)
        ``(w, x, y, z)``; leading axes broadcast.

    Returns
    -------
    ndarray, shape (..., 4)

    Notes
    -----
    Computed in the Cayley-Dickson form ``(a + b j)(c + d j)`` on complex views
    of the arrays (twice as fast as 16 real products in numpy). numpy's
    vectorised complex multiply may fuse multiply-adds, so an element of a
    batch can differ from the same product computed alone in the last bit.
    """
    p, q = _arr(p, "p", finite=False), _arr(q, "q", finite=False)
    with np.errstate(invalid="ignore", over="ignore"):   # bad input is reported below
        out, total = _blocked(_mul, [p, q], (1, 1), (4,))
    return _check_result(out, {"p": p, "q": q}, total)


def conj(q) -> np.ndarray:
    """Conjugate ``q* = (r, -v)``: for unit ``q`` the inverse (opposite) rotation.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Any finite quaternions.

    Returns
    -------
    ndarray, shape (..., 4)
    """
    q = _arr(q, "q")
    out = -q
    out[..., 0] = q[..., 0]
    return out


def norm(q) -> np.ndarray:
    """Euclidean norm ``|q| = sqrt(w² + x² + y² + z²)``.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Any finite quaternions.

    Returns
    -------
    ndarray, shape (...)
    """
    return np.sqrt(_sqnorm(_arr(q, "q")))


def inv(q) -> np.ndarray:
    """Inverse ``q⁻¹ = q* / |q|²``, so that ``q q⁻¹ = q⁻¹ q = 1``.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Non-zero finite quaternions (for unit ones this is :func:`conj`).

    Returns
    -------
    ndarray, shape (..., 4)

    Raises
    ------
    ValueError
        If some ``q`` is zero (``|q|²`` is 0 in floating point).
    """
    q = _arr(q, "q")
    n2 = _sqnorm(q)
    _require_nonzero(n2, "q")
    out = -q
    out[..., 0] = q[..., 0]
    return out / n2[..., None]


def normalize(q) -> np.ndarray:
    """Scale quaternions to unit length, ``q / |q|``.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Non-zero finite quaternions.

    Returns
    -------
    ndarray, shape (..., 4)
        Unit quaternions (``|norm - 1|`` within a few ulps).

    Raises
    ------
    ValueError
        If some ``q`` is zero: a zero quaternion has no direction to keep.
    """
    q = _arr(q, "q")
    n2 = _sqnorm(q)
    _require_nonzero(n2, "q")
    return q / np.sqrt(n2)[..., None]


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
    """
    m = _arr(m, "m", (3, 3))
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


def from_euler(angles, order: str = "xyz", extrinsic: bool = False) -> np.ndarray:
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


def to_euler(q, order: str = "xyz", extrinsic: bool = False) -> np.ndarray:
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
    """
    i, j, k = _parse_order(order)
    q = _arr(q, "q", finite=False)
    _require_unit(q, "q")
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


# --------------------------------------------------------------------------- interpolation

def _t_array(t) -> np.ndarray:
    return _arr(t, "t", None)


def lerp(p, q, t, shortest: bool = True) -> np.ndarray:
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
    """
    p, q, t = _arr(p, "p"), _arr(q, "q"), _t_array(t)
    if shortest:
        q = np.where((np.einsum("...i,...i->...", *np.broadcast_arrays(p, q)) < 0)[..., None],
                     -q, q)
    t = t[..., None]
    return (1.0 - t) * p + t * q


def nlerp(p, q, t, shortest: bool = True) -> np.ndarray:
    """Normalised linear interpolation of unit quaternions.

    Cheap and torque-free but not constant speed (it is fastest mid-way).
    Same arguments as :func:`lerp`; ``p`` and ``q`` must be unit.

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


def slerp(p, q, t, shortest: bool = True) -> np.ndarray:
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

def exp(q) -> np.ndarray:
    """Quaternion exponential ``e^(w, v) = e^w (cos|v|, v sin|v| / |v|)``.

    For a pure quaternion ``(0, φ/2 · a)`` with unit ``a`` the result is the unit
    quaternion of the rotation by φ about ``a``; ``sin|v| / |v|`` is evaluated
    as ``sinc``, exact at ``v = 0``.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Any finite quaternions.

    Returns
    -------
    ndarray, shape (..., 4)

    See Also
    --------
    log, from_rotation_vector
    """
    q = _arr(q, "q")
    v = q[..., 1:]
    n = np.sqrt(_sqnorm(v))
    ew = np.exp(q[..., 0])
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
    """
    q = _arr(q, "q", finite=False)
    _require_unit(q, "q")
    q = np.where(q[..., :1] < 0, -q, q)
    return 2.0 * log(q)[..., 1:]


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
    """
    p, q = _arr(p, "p"), _arr(q, "q")
    _require_nonzero(_sqnorm(p), "p")
    _require_nonzero(_sqnorm(q), "q")
    pc = p * np.array([1.0, -1.0, -1.0, -1.0])
    r = _mul(pc, q)
    return 2.0 * np.arctan2(np.sqrt(_sqnorm(r[..., 1:])), np.abs(r[..., 0]))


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
    """
    q = _arr(q, "q")
    return np.concatenate([q[..., 1:], q[..., :1]], axis=-1)


def random(n=None, rng=None) -> np.ndarray:
    """Uniformly distributed random unit quaternions (Shoemake's subgroup algorithm [Shoemake92]_).

    Parameters
    ----------
    n : int or tuple of int or None
        Leading shape; ``None`` gives a single quaternion of shape ``(4,)``.
    rng : numpy.random.Generator or int or None
        Generator or seed (``np.random.default_rng(rng)``).

    Returns
    -------
    ndarray, shape (n..., 4)
        Unit quaternions, uniform over rotations (Haar measure), with both signs.
    """
    rng = np.random.default_rng(rng)
    shape = () if n is None else ((n,) if np.isscalar(n) else tuple(n))
    u = rng.random(shape + (3,))
    r1, r2 = np.sqrt(1.0 - u[..., 0]), np.sqrt(u[..., 0])
    a1, a2 = 2.0 * np.pi * u[..., 1], 2.0 * np.pi * u[..., 2]
    out = np.empty(shape + (4,))
    out[..., 0] = r2 * np.cos(a2)
    out[..., 1] = r1 * np.sin(a1)
    out[..., 2] = r1 * np.cos(a1)
    out[..., 3] = r2 * np.sin(a2)
    return out
