"""Rotation matrices in 2D and 3D (lecture: "Rotace v R², R³").

A rotation is an orthonormal matrix with determinant 1. Matrices act on
column vectors, ``v' = M v``; rotations are active (they move the vector, the
frame stays) and follow the right-hand rule; angles are in radians. Every
function broadcasts over leading axes: a stack of matrices is ``(..., 3, 3)``.

Conversions to matrices are ``from_*`` (:func:`from_axis_angle`,
:func:`from_rotation_vector`, :func:`from_euler`), from matrices ``to_*``;
the quaternion ones live in :mod:`animlib.quaternion`. Under each validated
function sits an unvalidated ``_..._impl`` kernel (float arrays in, no checks)
that the other modules of animlib call: ``_from_axis_angle_impl`` (Rodrigues),
``_to_axis_angle_impl``, ``_to_rotation_vector_impl`` (the SO(3) logarithm,
robust near π) and ``_to_euler_impl``.

References
----------
.. [Rodrigues1840] O. Rodrigues, "Des lois géométriques qui régissent les
   déplacements d'un système solide", J. Math. Pures Appl. 5, 1840.
.. [Higham86] N. J. Higham, "Computing the polar decomposition - with
   applications", SIAM J. Sci. Stat. Comput. 7(4), 1986, doi:10.1137/0907079.
"""
from __future__ import annotations

import numpy as np

from ._validate import as_float_array, check_finite
from .quaternion import _from_matrix_impl, _parse_order
from .quaternion import _to_euler_impl as _quat_to_euler_impl

__all__ = [
    "matrix_2d", "from_axis_angle", "to_axis_angle", "from_rotation_vector",
    "to_rotation_vector", "from_euler", "to_euler", "is_rotation", "orthonormalize",
]


def _arr(x, name, trailing=None):
    a = as_float_array(x, name, trailing=trailing, finite=False)
    if not np.isfinite(a).all():
        check_finite(a, name)
    return a


def _index_str(mask: np.ndarray) -> str:
    if np.ndim(mask) == 0:
        return "(scalar)"
    return str([int(i) for i in np.argwhere(mask)[0]])


def matrix_2d(angle) -> np.ndarray:
    """2D rotation matrices ``[[cos a, -sin a], [sin a, cos a]]`` (counter-clockwise).

    Parameters
    ----------
    angle : array_like, shape (...)
        Angle(s) in radians.

    Returns
    -------
    ndarray, shape (..., 2, 2)

    See Also
    --------
    from_axis_angle
    """
    a = _arr(angle, "angle")
    c, s = np.cos(a), np.sin(a)
    m = np.empty(a.shape + (2, 2))
    m[..., 0, 0] = c
    m[..., 0, 1] = -s
    m[..., 1, 0] = s
    m[..., 1, 1] = c
    return m


def _from_axis_angle_impl(axis_unit, angle) -> np.ndarray:
    """Rodrigues' formula on unit axes, unvalidated: ``(..., 3), (...) -> (..., 3, 3)``.

    The kernel under :func:`from_axis_angle`; sibling modules may call it on
    float arrays they know to be unit axes and finite angles.
    """
    a = np.asarray(axis_unit, dtype=float)
    angle = np.asarray(angle, dtype=float)
    shape = np.broadcast_shapes(a.shape[:-1], angle.shape)
    a = np.broadcast_to(a, shape + (3,))
    s, c = np.sin(angle), np.cos(angle)
    s = np.broadcast_to(s, shape)
    c1 = np.broadcast_to(1.0 - c, shape)
    x, y, z = a[..., 0], a[..., 1], a[..., 2]
    m = np.empty(shape + (3, 3))
    # I + s K + (1 - c) K^2, written out (K^2 = a a^T - I)
    m[..., 0, 0] = 1.0 - c1 * (y * y + z * z)
    m[..., 1, 1] = 1.0 - c1 * (x * x + z * z)
    m[..., 2, 2] = 1.0 - c1 * (x * x + y * y)
    m[..., 0, 1] = c1 * x * y - s * z
    m[..., 1, 0] = c1 * x * y + s * z
    m[..., 0, 2] = c1 * x * z + s * y
    m[..., 2, 0] = c1 * x * z - s * y
    m[..., 1, 2] = c1 * y * z - s * x
    m[..., 2, 1] = c1 * y * z + s * x
    return m


def from_axis_angle(axis, angle) -> np.ndarray:
    """Rotation matrix by ``angle`` about ``axis`` (Rodrigues' formula [Rodrigues1840]_).

    ``R = I + sin φ K + (1 - cos φ) K²`` where ``K`` is the cross-product matrix
    of the unit axis (``K v = a × v``).

    Parameters
    ----------
    axis : array_like, shape (..., 3)
        Rotation axis, any non-zero length (normalised here); zero raises ``ValueError``.
    angle : array_like, shape (...)
        Angle(s) in radians, right-hand rule; broadcasts with ``axis[..., 0]``.

    Returns
    -------
    ndarray, shape (..., 3, 3)

    See Also
    --------
    to_axis_angle, from_rotation_vector, animlib.quaternion.from_axis_angle
    """
    axis = _arr(axis, "axis", (3,))
    angle = _arr(angle, "angle")
    n = np.sqrt(np.einsum("...i,...i->...", axis, axis))
    if np.any(n == 0.0):
        raise ValueError(f"axis: zero-length axis at index {_index_str(n == 0.0)}")
    return _from_axis_angle_impl(axis / n[..., None], angle)


def _to_axis_angle_impl(m):
    """Axis and angle of rotation matrices, unvalidated (the kernel of :func:`to_axis_angle`)."""
    m = np.asarray(m, dtype=float)
    vee = np.stack([m[..., 2, 1] - m[..., 1, 2],
                    m[..., 0, 2] - m[..., 2, 0],
                    m[..., 1, 0] - m[..., 0, 1]], axis=-1)
    s2 = np.sqrt(np.einsum("...i,...i->...", vee, vee))       # 2 sin(phi)
    c = 0.5 * (np.trace(m, axis1=-2, axis2=-1) - 1.0)
    angle = np.arctan2(0.5 * s2, c)
    # small/medium angles: the skew part
    ok = s2 > 0
    axis = np.where(ok[..., None], vee / np.where(ok, s2, 1.0)[..., None], [1.0, 0.0, 0.0])
    big = angle >= 0.5 * np.pi
    if np.any(big):
        mb, cb, vb = m[big], c[big], vee[big]
        sym = 0.5 * (mb + np.swapaxes(mb, -1, -2)) - cb[:, None, None] * np.eye(3)
        k = np.argmax(np.diagonal(sym, axis1=-2, axis2=-1), axis=-1)
        col = np.take_along_axis(sym, k[:, None, None], axis=-1)[..., 0]
        col = col / np.sqrt(np.einsum("...i,...i->...", col, col))[:, None]
        sign = np.where(np.einsum("...i,...i->...", col, vb) < 0, -1.0, 1.0)
        axis = np.array(axis, copy=True)
        axis[big] = col * sign[:, None]
    return axis, angle


def to_axis_angle(m):
    """Axis and angle of rotation matrices (inverse of Rodrigues' formula).

    The angle is ``atan2(|s|, (tr M - 1)/2)`` with ``2 s sin φ = vee(M - Mᵀ)``,
    accurate at every angle. Below π/2 the axis is ``s / |s|``; from π/2 up it
    is read from the symmetric part ``(M + Mᵀ)/2 - cos φ I = (1 - cos φ) a aᵀ``
    (column of largest diagonal entry), its sign taken from ``s``, since ``s``
    vanishes at π.

    Parameters
    ----------
    m : array_like, shape (..., 3, 3)
        Rotation matrices (orthonormality is not checked; see :func:`is_rotation`).

    Returns
    -------
    axis : ndarray, shape (..., 3)
        Unit axis; ``(1, 0, 0)`` for the identity. At exactly π both ``a`` and
        ``-a`` are right; one is returned.
    angle : ndarray, shape (...)
        Angle in ``[0, π]``.

    See Also
    --------
    from_axis_angle, to_rotation_vector, animlib.quaternion.to_axis_angle
    """
    return _to_axis_angle_impl(_arr(m, "m", (3, 3)))


def _to_rotation_vector_impl(m) -> np.ndarray:
    """SO(3) logarithm ``φ a`` of rotation matrices, unvalidated: ``(..., 3, 3) -> (..., 3)``.

    Robust near π (the axis comes from the symmetric part there, see
    :func:`to_axis_angle`); the kernel under :func:`to_rotation_vector`.
    """
    axis, angle = _to_axis_angle_impl(m)
    return axis * angle[..., None]


def to_rotation_vector(m) -> np.ndarray:
    """Rotation vector ``φ a`` (the SO(3) logarithm) of rotation matrices, ``φ`` in ``[0, π]``.

    Parameters
    ----------
    m : array_like, shape (..., 3, 3)
        Rotation matrices (orthonormality is not checked).

    Returns
    -------
    ndarray, shape (..., 3)
        Angle times unit axis; zero for the identity.

    See Also
    --------
    from_rotation_vector, to_axis_angle, animlib.quaternion.to_rotation_vector
    """
    return _to_rotation_vector_impl(_arr(m, "m", (3, 3)))


def from_rotation_vector(r) -> np.ndarray:
    """Rotation matrices of rotation vectors ``r = φ a`` (the SO(3) exponential).

    Parameters
    ----------
    r : array_like, shape (..., 3)
        Rotation vectors, length in radians; zero gives the identity.

    Returns
    -------
    ndarray, shape (..., 3, 3)

    See Also
    --------
    to_rotation_vector, from_axis_angle
    """
    r = _arr(r, "r", (3,))
    angle = np.sqrt(np.einsum("...i,...i->...", r, r))
    ok = angle > 0
    axis = np.where(ok[..., None], r / np.where(ok, angle, 1.0)[..., None], [1.0, 0.0, 0.0])
    return _from_axis_angle_impl(axis, angle)


def _to_euler_impl(m, order: str = "xyz", extrinsic: bool = False) -> np.ndarray:
    """Euler angles of rotation matrices, unvalidated: ``(..., 3, 3) -> (..., 3)``.

    Through the quaternion (Shepperd's matrix → quaternion, then the direct
    method of Bernardes & Viollet), so every one of the 12 orders is exact near
    gimbal lock and near π. ``order`` must be a lower-case order of
    :data:`animlib.quaternion.EULER_ORDERS`.
    """
    return _quat_to_euler_impl(_from_matrix_impl(np.asarray(m, dtype=float)), order, extrinsic)


def to_euler(m, order: str = "xyz", *, extrinsic: bool = False) -> np.ndarray:
    """Euler angles of rotation matrices, the inverse of :func:`from_euler`.

    Parameters
    ----------
    m : array_like, shape (..., 3, 3)
        Rotation matrices (orthonormality is not checked).
    order : str
        One of the 12 orders in :data:`animlib.quaternion.EULER_ORDERS` (any case).
    extrinsic : bool
        ``False`` (default): intrinsic, ``M = R_a1 R_a2 R_a3``; ``True``: about
        the fixed axes, ``M = R_a3 R_a2 R_a1``.

    Returns
    -------
    ndarray, shape (..., 3)
        Angles as in :func:`animlib.quaternion.to_euler` (outer ones in ``[-π, π]``;
        at gimbal lock the third is 0).

    See Also
    --------
    from_euler, animlib.quaternion.to_euler
    """
    _parse_order(order)
    return _to_euler_impl(_arr(m, "m", (3, 3)), order.lower(), extrinsic)


def from_euler(angles, order: str = "xyz", *, extrinsic: bool = False) -> np.ndarray:
    """Rotation matrices from three Euler angles.

    Parameters
    ----------
    angles : array_like, shape (..., 3)
        Angles ``(a1, a2, a3)`` in radians, about the axes named by ``order``.
    order : str
        One of the 12 orders in :data:`animlib.quaternion.EULER_ORDERS` (any case).
    extrinsic : bool
        ``False`` (default): intrinsic, ``M = R_a1 R_a2 R_a3``; ``True``:
        ``M = R_a3 R_a2 R_a1``.

    Returns
    -------
    ndarray, shape (..., 3, 3)

    See Also
    --------
    to_euler, animlib.quaternion.from_euler
    """
    i, j, k = _parse_order(order)
    a = _arr(angles, "angles", (3,))
    eye = np.eye(3)
    m1, m2, m3 = (_from_axis_angle_impl(eye[ax], a[..., n]) for n, ax in enumerate((i, j, k)))
    return m3 @ m2 @ m1 if extrinsic else m1 @ m2 @ m3


def is_rotation(m, *, tol: float = 1e-6) -> np.ndarray:
    """Whether matrices are rotations: ``MᵀM = I`` and ``det M = 1`` within ``tol``.

    Parameters
    ----------
    m : array_like, shape (..., n, n)
        Square matrices (2×2 or 3×3, or any n).
    tol : float
        Tolerance on every entry of ``MᵀM - I`` and on ``det M - 1``.

    Returns
    -------
    ndarray of bool, shape (...)
        ``False`` for matrices with NaN or infinite entries.

    Raises
    ------
    ValueError
        If ``m`` is not an array of square matrices.

    See Also
    --------
    orthonormalize
    """
    m = as_float_array(m, "m", finite=False)
    if m.ndim < 2 or m.shape[-1] != m.shape[-2]:
        raise ValueError(f"m: expected shape (..., n, n), got {m.shape}")
    n = m.shape[-1]
    finite = np.isfinite(m).all(axis=(-2, -1))
    m = np.where(finite[..., None, None], m, 0.0)
    g = np.swapaxes(m, -1, -2) @ m - np.eye(n)
    ortho = np.max(np.abs(g), axis=(-2, -1)) <= tol
    unit_det = np.abs(np.linalg.det(m) - 1.0) <= tol
    return finite & ortho & unit_det


def orthonormalize(m, *, method: str = "svd") -> np.ndarray:
    """Nearest rotation to (a drifted) matrix.

    Parameters
    ----------
    m : array_like, shape (..., n, n)
        Square matrices, e.g. a rotation after many rounded products.
    method : {"svd", "gram-schmidt"}
        ``"svd"`` (default): the orthogonal polar factor ``U Vᵀ`` of
        ``M = U Σ Vᵀ`` [Higham86]_, the rotation nearest to ``M`` in the
        Frobenius norm, with the last singular vector flipped if needed so that
        ``det = +1``. It treats all columns alike.
        ``"gram-schmidt"``: orthonormalise the columns in order (the first keeps
        its direction), the last one's sign fixed so that ``det = +1``. Cheaper
        to explain, but biased towards the first column.

    Returns
    -------
    ndarray, shape (..., n, n)
        Rotation matrices.

    Raises
    ------
    ValueError
        Unknown ``method``; non-finite entries; with Gram-Schmidt, linearly
        dependent columns.

    See Also
    --------
    is_rotation
    """
    m = _arr(m, "m")
    if m.ndim < 2 or m.shape[-1] != m.shape[-2]:
        raise ValueError(f"m: expected shape (..., n, n), got {m.shape}")
    if method == "svd":
        u, _, vt = np.linalg.svd(m)
        d = np.sign(np.linalg.det(u @ vt))
        d = np.where(d == 0, 1.0, d)
        u = np.array(u, copy=True)
        u[..., :, -1] *= d[..., None]
        return u @ vt
    if method in ("gram-schmidt", "gram_schmidt", "gs"):
        n = m.shape[-1]
        cols = []
        for j in range(n):                     # loop over the n (= 2 or 3) columns only
            c = m[..., :, j].copy()
            for b in cols:
                c -= np.einsum("...i,...i->...", b, c)[..., None] * b
            ln = np.sqrt(np.einsum("...i,...i->...", c, c))
            ref = np.sqrt(np.einsum("...i,...i->...", m[..., :, j], m[..., :, j]))
            bad = ln <= 1e-12 * np.maximum(ref, 1e-300)
            if np.any(bad):
                raise ValueError(f"m: columns are linearly dependent (column {j}) "
                                 f"at index {_index_str(bad)}")
            cols.append(c / ln[..., None])
        r = np.stack(cols, axis=-1)
        d = np.linalg.det(r)
        r[..., :, -1] *= np.where(d < 0, -1.0, 1.0)[..., None]
        return r
    raise ValueError(f"method: expected 'svd' or 'gram-schmidt', got {method!r}")
