"""Unit dual quaternions: rigid transforms as 8 numbers.

A dual quaternion ``q̂ = q_r + ε q_d`` (``ε² = 0``) is stored as one array of shape
``(..., 8)``: the real part ``q_r = (w, x, y, z)`` in ``[..., :4]`` and the dual part
``q_d`` in ``[..., 4:]``, both scalar first with the Hamilton product (the
quaternion convention of :mod:`animlib.quaternion`). A *unit* dual quaternion has
``|q_r| = 1`` and ``q_r · q_d = 0`` and encodes the rigid transform "rotate by
``q_r``, then translate by ``t``" with

    q_d = ½ (0, t) q_r,        t = 2 q_d q_r*  (vector part).

Composition is the dual-quaternion product: ``mul(a, b)`` applies ``b`` first, then
``a`` -- the same order as the 4×4 matrices ``A @ B`` acting on column vectors.
``q̂`` and ``-q̂`` are the same transform (the double cover); blending and ScLERP
take the shortest path by default.

Every function broadcasts over leading axes.

References
----------
L. Kavan, S. Collins, J. Žára, C. O'Sullivan, "Geometric skinning with approximate
dual quaternion blending", ACM TOG 27(4), 2008. doi:10.1145/1409625.1409627
(normalisation, DLB, ScLERP, screw parameters.)
"""
from __future__ import annotations

import numpy as np

from animlib import quaternion as quat
from animlib._validate import as_float_array

__all__ = [
    "identity",
    "from_rotation_translation",
    "to_rotation_translation",
    "from_matrix",
    "to_matrix",
    "real",
    "dual",
    "mul",
    "conj",
    "dual_conj",
    "full_conj",
    "inv",
    "normalize",
    "transform_point",
    "blend",
    "sclerp",
    "to_screw",
    "from_screw",
]

_EPS = 1e-12


def _dq(x, name="dq"):
    return as_float_array(x, name, trailing=(8,))


def identity(shape=()) -> np.ndarray:
    """Identity dual quaternions ``(1,0,0,0, 0,0,0,0)`` (no rotation, no translation).

    Parameters
    ----------
    shape : int or tuple of int
        Leading shape.

    Returns
    -------
    ndarray, shape (*shape, 8)

    See Also
    --------
    animlib.quaternion.identity
    """
    shape = (shape,) if np.isscalar(shape) else tuple(shape)
    out = np.zeros(shape + (8,))
    out[..., 0] = 1.0
    return out


def real(dq) -> np.ndarray:
    """Real part: the rotation quaternion of a unit dual quaternion.

    Parameters
    ----------
    dq : array_like, shape (..., 8)
        Dual quaternions ``[q_r, q_d]``.

    Returns
    -------
    ndarray, shape (..., 4)
        ``q_r`` (a view of the validated array).

    See Also
    --------
    dual, to_rotation_translation
    """
    return _dq(dq)[..., :4]


def dual(dq) -> np.ndarray:
    """Dual part ``q_d`` (for a unit dual quaternion ``½ (0, t) q_r``).

    Parameters
    ----------
    dq : array_like, shape (..., 8)
        Dual quaternions ``[q_r, q_d]``.

    Returns
    -------
    ndarray, shape (..., 4)

    See Also
    --------
    real, to_rotation_translation
    """
    return _dq(dq)[..., 4:]


def _pure(v):
    v = np.asarray(v, dtype=np.float64)
    return np.concatenate([np.zeros(v.shape[:-1] + (1,)), v], axis=-1)


def from_rotation_translation(q, t) -> np.ndarray:
    """Unit dual quaternion of "rotate by ``q``, then translate by ``t``".

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Rotation quaternions ``(w, x, y, z)``; normalised here.
    t : array_like, shape (..., 3)
        Translations.

    Returns
    -------
    ndarray, shape (..., 8)
        ``[q, ½ (0, t) q]``.

    See Also
    --------
    to_rotation_translation, from_matrix
    """
    q = as_float_array(q, "q", trailing=(4,))
    t = as_float_array(t, "t", trailing=(3,))
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    if np.any(n < _EPS):
        raise ValueError("q: zero quaternion cannot be a rotation")
    q = q / n
    d = 0.5 * quat.mul(_pure(t), q)
    q, d = np.broadcast_arrays(q, d)
    return np.concatenate([q, d], axis=-1)


def to_rotation_translation(dq) -> tuple[np.ndarray, np.ndarray]:
    """Rotation and translation of dual quaternions (inverse of :func:`from_rotation_translation`).

    Parameters
    ----------
    dq : array_like, shape (..., 8)
        Dual quaternions; normalised first (:func:`normalize`), so any non-zero
        real part is accepted.

    Returns
    -------
    q : ndarray, shape (..., 4)
        Unit rotation quaternions.
    t : ndarray, shape (..., 3)
        Translations ``2 vec(q_d q_r*)``.

    See Also
    --------
    from_rotation_translation, to_matrix
    """
    dq = normalize(dq)
    r, d = dq[..., :4], dq[..., 4:]
    t = 2.0 * quat.mul(d, quat.conj(r))[..., 1:]
    return r, t


def from_matrix(m) -> np.ndarray:
    """Dual quaternions of rigid 4×4 transforms (column vectors).

    Parameters
    ----------
    m : array_like, shape (..., 4, 4)
        Rigid transforms; the 3×3 block must be a rotation (use the skinning
        module's two-phase decomposition for matrices that also scale).

    Returns
    -------
    ndarray, shape (..., 8)
        Unit dual quaternions.

    See Also
    --------
    to_matrix, from_rotation_translation
    """
    m = as_float_array(m, "m", trailing=(4, 4))
    q = quat.from_matrix(m[..., :3, :3])
    return from_rotation_translation(q, m[..., :3, 3])


def to_matrix(dq) -> np.ndarray:
    """Rigid 4×4 transforms of dual quaternions (normalised first).

    Parameters
    ----------
    dq : array_like, shape (..., 8)
        Dual quaternions with non-zero real part.

    Returns
    -------
    ndarray, shape (..., 4, 4)
        ``[[R, t], [0, 1]]`` acting on column vectors.

    See Also
    --------
    from_matrix, to_rotation_translation
    """
    r, t = to_rotation_translation(dq)
    out = np.zeros(r.shape[:-1] + (4, 4))
    out[..., :3, :3] = quat.to_matrix(r)
    out[..., :3, 3] = t
    out[..., 3, 3] = 1.0
    return out


def mul(a, b) -> np.ndarray:
    """Dual-quaternion product ``a b = a_r b_r + ε (a_r b_d + a_d b_r)``.

    As a transform, ``b`` is applied first, then ``a``. The quaternion products
    are :func:`animlib.quaternion.mul`.

    Parameters
    ----------
    a, b : array_like, shape (..., 8)
        Dual quaternions; leading axes broadcast.

    Returns
    -------
    ndarray, shape (..., 8)

    See Also
    --------
    inv, animlib.quaternion.mul
    """
    a = _dq(a, "a")
    b = _dq(b, "b")
    ar, ad, br, bd = a[..., :4], a[..., 4:], b[..., :4], b[..., 4:]
    r = quat.mul(ar, br)
    d = quat.mul(ar, bd) + quat.mul(ad, br)
    return np.concatenate([r, d], axis=-1)


def conj(dq) -> np.ndarray:
    """Quaternion conjugate of both parts, ``q_r* + ε q_d*``.

    For a unit dual quaternion this is the inverse transform.

    Parameters
    ----------
    dq : array_like, shape (..., 8)

    Returns
    -------
    ndarray, shape (..., 8)

    See Also
    --------
    dual_conj, full_conj, inv
    """
    dq = _dq(dq)
    out = dq.copy()
    out[..., 1:4] *= -1.0
    out[..., 5:8] *= -1.0
    return out


def dual_conj(dq) -> np.ndarray:
    """Dual-number conjugate ``q_r - ε q_d``.

    Parameters
    ----------
    dq : array_like, shape (..., 8)

    Returns
    -------
    ndarray, shape (..., 8)

    See Also
    --------
    conj, full_conj
    """
    dq = _dq(dq)
    out = dq.copy()
    out[..., 4:] *= -1.0
    return out


def full_conj(dq) -> np.ndarray:
    """Both conjugates, ``q̂⁺ = q_r* - ε q_d*``; ``q̂ (1 + ε v) q̂⁺`` moves a point.

    Parameters
    ----------
    dq : array_like, shape (..., 8)

    Returns
    -------
    ndarray, shape (..., 8)

    See Also
    --------
    conj, dual_conj, transform_point
    """
    return dual_conj(conj(dq))


def inv(dq) -> np.ndarray:
    """Inverse ``q̂⁻¹`` with ``q̂ q̂⁻¹ = 1``.

    Parameters
    ----------
    dq : array_like, shape (..., 8)
        Any dual quaternions with non-zero real part (for unit ones this is
        :func:`conj`).

    Returns
    -------
    ndarray, shape (..., 8)

    Raises
    ------
    ValueError
        If some real part is zero.

    See Also
    --------
    conj, mul
    """
    dq = _dq(dq)
    r, d = dq[..., :4], dq[..., 4:]
    rn2 = np.einsum("...i,...i->...", r, r)[..., None]
    if np.any(rn2 < _EPS**2):
        raise ValueError("dq: real part is zero, no inverse")
    ri = quat.conj(r) / rn2
    di = -quat.mul(quat.mul(ri, d), ri)
    return np.concatenate([ri, di], axis=-1)


def normalize(dq) -> np.ndarray:
    """Project onto the unit dual quaternions.

    Divides by ``|q_r|`` and removes the component of ``q_d`` along ``q_r`` so
    that ``q_r · q_d = 0`` (Kavan et al. 2008, §3, eq. for ``q̂/‖q̂‖``).

    Parameters
    ----------
    dq : array_like, shape (..., 8)
        Dual quaternions with non-zero real part.

    Returns
    -------
    ndarray, shape (..., 8)
        Unit dual quaternions (``|q_r| = 1``, ``q_r · q_d = 0``).

    See Also
    --------
    animlib.quaternion.normalize

    Raises
    ------
    ValueError
        If some real part is zero (no rotation can be recovered).
    """
    dq = _dq(dq)
    r, d = dq[..., :4], dq[..., 4:]
    n = np.linalg.norm(r, axis=-1, keepdims=True)
    if np.any(n < _EPS):
        bad = np.argwhere(n[..., 0] < _EPS)[0]
        raise ValueError(f"dq: real part is zero at index {list(map(int, bad))}")
    r = r / n
    d = d / n
    d = d - np.einsum("...i,...i->...", r, d)[..., None] * r
    return np.concatenate([r, d], axis=-1)


def transform_point(dq, p) -> np.ndarray:
    """Apply unit dual quaternions to points: ``R p + t``.

    Parameters
    ----------
    dq : array_like, shape (..., 8)
        Unit dual quaternions (not normalised here).
    p : array_like, shape (..., 3)
        Points; leading axes broadcast with ``dq``'s.

    Returns
    -------
    ndarray, shape (..., 3)

    See Also
    --------
    to_matrix, animlib.quaternion.rotate
    """
    dq = _dq(dq)
    p = as_float_array(p, "p", trailing=(3,))
    r, d = dq[..., :4], dq[..., 4:]
    t = 2.0 * quat.mul(d, quat.conj(r))[..., 1:]
    w, c = r[..., :1], r[..., 1:]
    # v' = v + 2 c × (c × v + w v)   (unit r)
    return p + 2.0 * np.cross(c, np.cross(c, p) + w * p) + t


def blend(dq, weights, *, shortest: bool = True, axis: int = -2) -> np.ndarray:
    """Dual-quaternion linear blending (DLB): ``normalize(Σ wᵢ q̂ᵢ)``.

    Parameters
    ----------
    dq : array_like, shape (..., N, 8)
        Unit dual quaternions to blend along ``axis`` (default: the one before
        the last).
    weights : array_like, shape (..., N)
        Blend weights (usually convex).
    shortest : bool, keyword-only
        If true (default), every ``q̂ᵢ`` whose real part has a negative dot product
        with that of the largest-weight ``q̂`` is negated first, so the blend is
        the same when any input is replaced by ``-q̂ᵢ`` (the double cover).

    Returns
    -------
    ndarray, shape (..., 8)
        The unit blended dual quaternion (Kavan et al. 2008, DLB).

    See Also
    --------
    sclerp, normalize
    """
    dq = _dq(dq)
    if axis != -2:
        dq = np.moveaxis(dq, axis, -2)
    w = as_float_array(weights, "weights")
    dq, w = np.broadcast_arrays(dq, w[..., None])
    w = w[..., 0]
    if shortest:
        pivot_idx = np.argmax(np.abs(w), axis=-1)[..., None, None]
        pivot = np.take_along_axis(dq[..., :4], pivot_idx, axis=-2)
        s = np.where(np.einsum("...ni,...ni->...n", dq[..., :4], pivot) < 0.0, -1.0, 1.0)
        w = w * s
    acc = np.einsum("...n,...ni->...i", w, dq)
    return normalize(acc)


def to_screw(dq) -> tuple[np.ndarray, ...]:
    """Screw parameters ``(angle, pitch, axis, moment)`` of unit dual quaternions.

    The transform is a rotation by ``angle`` about the line with direction
    ``axis`` and moment ``moment`` (Plücker coordinates) together with a shift of
    ``pitch`` along it: ``q̂ = (cos θ/2, sin θ/2 l) + ε (-d/2 sin θ/2,
    sin θ/2 m + d/2 cos θ/2 l)``. For a pure translation (``angle`` = 0) the
    axis is the translation direction, ``pitch`` its length and the moment zero.

    Parameters
    ----------
    dq : array_like, shape (..., 8)
        Dual quaternions (normalised first).

    Returns
    -------
    angle : ndarray, shape (...)
        Rotation angle θ in ``[0, 2π]``.
    pitch : ndarray, shape (...)
        Shift ``d`` along the axis.
    axis : ndarray, shape (..., 3)
        Unit direction ``l`` of the screw axis.
    moment : ndarray, shape (..., 3)
        Moment ``m = p × l`` of the axis line (``p`` any point on it).

    See Also
    --------
    from_screw, sclerp
    """
    dq = normalize(dq)
    r, d = dq[..., :4], dq[..., 4:]
    w = np.clip(r[..., 0], -1.0, 1.0)
    vr = r[..., 1:]
    s = np.linalg.norm(vr, axis=-1)
    angle = 2.0 * np.arctan2(s, w)
    t = 2.0 * quat.mul(d, quat.conj(r))[..., 1:]
    rot = s > 1e-9
    s_safe = np.where(rot, s, 1.0)[..., None]
    l_rot = vr / s_safe
    tn = np.linalg.norm(t, axis=-1, keepdims=True)
    l_tr = np.where(tn > _EPS, t / np.where(tn > _EPS, tn, 1.0), np.array([1.0, 0.0, 0.0]))
    axis = np.where(rot[..., None], l_rot, l_tr)
    pitch = np.where(rot, np.einsum("...i,...i->...", t, axis), tn[..., 0])
    # moment = ½ (t × l + (t - d l) cot(θ/2) l ... ) written with the dual part:
    # from q_d = (-d/2 s, s m + d/2 w l)  →  m = (q_d.vec - d/2 w l) / s
    m_rot = (d[..., 1:] - 0.5 * pitch[..., None] * w[..., None] * axis) / s_safe
    moment = np.where(rot[..., None], m_rot, 0.0)
    return angle, pitch, axis, moment


def from_screw(angle, pitch, axis, moment) -> np.ndarray:
    """Unit dual quaternions from screw parameters (the inverse of :func:`to_screw`).

    Parameters
    ----------
    angle, pitch : array_like, shape (...)
        Rotation angle θ and shift ``d`` along the axis.
    axis, moment : array_like, shape (..., 3)
        Unit direction ``l`` and moment ``m`` of the axis line (Plücker
        coordinates, ``l · m = 0``); leading axes broadcast with ``angle``.

    Returns
    -------
    ndarray, shape (..., 8)

    See Also
    --------
    to_screw, sclerp
    """
    angle = as_float_array(angle, "angle")
    pitch = as_float_array(pitch, "pitch")
    axis = as_float_array(axis, "axis", trailing=(3,))
    moment = as_float_array(moment, "moment", trailing=(3,))
    c = np.cos(0.5 * angle)[..., None]
    s = np.sin(0.5 * angle)[..., None]
    half_d = 0.5 * pitch[..., None]
    r = np.concatenate([c, s * axis], axis=-1)
    d = np.concatenate([-half_d * s, s * moment + half_d * c * axis], axis=-1)
    r, d = np.broadcast_arrays(r, d)
    return np.concatenate([r, d], axis=-1)


def sclerp(a, b, t, *, shortest: bool = True) -> np.ndarray:
    """Screw linear interpolation ``a (a⁻¹ b)^t`` of unit dual quaternions.

    The path is a constant-speed screw motion (rotation and translation about
    one fixed axis), the rigid analogue of slerp.

    Parameters
    ----------
    a, b : array_like, shape (..., 8)
        End points (unit dual quaternions).
    t : array_like, shape (...)
        Interpolation parameters, broadcast against the leading axes.
    shortest : bool, keyword-only
        If true (default), ``b`` is negated when ``a_r · b_r < 0`` so the path
        rotates by at most 180°.

    Returns
    -------
    ndarray, shape (..., 8)
        Unit dual quaternions; exactly ``a`` (normalised) at ``t = 0``.

    See Also
    --------
    blend, to_screw, animlib.quaternion.slerp
    """
    a = normalize(_dq(a, "a"))
    b = normalize(_dq(b, "b"))
    t = as_float_array(t, "t")
    if shortest:
        s = np.where(np.einsum("...i,...i->...", a[..., :4], b[..., :4]) < 0.0, -1.0, 1.0)
        b = b * s[..., None]
    rel = mul(conj(a), b)
    angle, pitch, axis, moment = to_screw(rel)
    step = from_screw(t * angle, t * pitch, axis, moment)
    return normalize(mul(a, step))
