"""Rotation-based skinning: dual quaternions, log-matrix blending, spherical blending.

:func:`dqs` (Kavan et al. 2008) blends unit dual quaternions, :func:`log_matrix`
(Alexa 2002) the twists of the rigid transforms, :func:`spherical` (Kavan &
Žára 2005) quaternions about a per-influence-set centre of rotation. Each
vertex moves rigidly. Scale and shear in the palette are handled by the
two-phase scheme: every matrix is split ``M₃ = R S`` (polar decomposition), the
stretches are blended linearly in bind space first, then the rigid parts by the
method.
"""
from __future__ import annotations

import numpy as np

from animlib import quaternion as quat
from animlib._validate import as_float_array
from animlib.rotation import _from_axis_angle_impl, _to_rotation_vector_impl
from animlib.skinning.weights import (
    _apply_affine,
    _blend_matrices,
    _cross,
    _inputs,
    _normal_transform,
    _palette,
    _result,
    _unit,
)

__all__ = ["dqs", "log_matrix", "spherical"]


def _split_rigid(p):
    """Polar split of each palette matrix: rotations (J,3,3), translations (J,3), stretches."""
    a = p[:, :3, :3]
    t = p[:, :3, 3]
    det = np.linalg.det(a)
    if np.any(det <= 0.0):
        jb = int(np.flatnonzero(det <= 0.0)[0])
        raise ValueError(
            f"palette: matrix {jb} has determinant {det[jb]:.6g} <= 0 "
            "(a reflection or degenerate), it has no rotation part"
        )
    eye = np.eye(3)
    if np.allclose(np.einsum("jki,jkl->jil", a, a), eye, atol=1e-9):
        return a, t, None
    u, _, vt = np.linalg.svd(a)
    r = u @ vt
    s = np.swapaxes(r, -1, -2) @ a
    return r, t, s


def _prephase(v, n, infl, stretch):
    """First phase of two-phase skinning: blend the stretches in bind space."""
    if stretch is None:
        return v, n
    s34 = np.concatenate([stretch, np.zeros(stretch.shape[:-1] + (1,))], axis=-1)
    m = _blend_matrices(infl, s34)
    vs = _apply_affine(m, v)
    ns = None if n is None else _normal_transform(m, n)
    return vs, ns


def dqs(vertices, joints, weights, palette, normals=None, *, shortest: bool = True):
    """Dual-quaternion skinning (Kavan, Collins, Žára & O'Sullivan 2008).

    Each palette matrix becomes a unit dual quaternion ``q̂_j``; each vertex is
    moved by the normalised blend ``b̂ = Σ w_k s_k q̂_{j_k} / ‖Σ w_k s_k q̂_{j_k}‖``,
    a rigid transform, so a twist never collapses the mesh. The signs
    ``s_k = ±1`` put every influence in the hemisphere of the vertex's strongest
    influence (``shortest=True``, the default), which makes the result
    independent of the sign chosen for any joint's quaternion. Scale and shear
    in the palette are handled by the two-phase scheme (module docstring).

    Parameters
    ----------
    vertices, joints, weights, normals
        As :func:`lbs`; normals are rotated by ``b̂``.
    palette : array_like, shape (J, 4, 4) or (J, 8)
        Skinning matrices, or directly the joints' unit dual quaternions
        (:mod:`animlib.dualquat` layout, normalised here).
    shortest : bool, keyword-only
        Hemisphere alignment (default true).

    Returns
    -------
    ndarray (V, 3), or the pair (vertices, normals) when normals are given.

    Raises
    ------
    ValueError
        For invalid influences, a palette matrix with ``det ≤ 0``, or (with
        ``shortest=False``) a blend whose real part vanishes.

    See Also
    --------
    spherical, log_matrix, animlib.skinning.lbs, animlib.dualquat
    """
    pal = np.asarray(palette)
    if pal.ndim == 2 and pal.shape[-1] == 8:
        from animlib import dualquat

        dqp = dualquat.normalize(as_float_array(pal, "palette", trailing=(8,)))
        v, infl, n = _inputs(vertices, joints, weights, len(dqp), normals)
        qr, qd = dqp[:, :4], dqp[:, 4:]
    else:
        p = _palette(pal)
        v, infl, n = _inputs(vertices, joints, weights, p.shape[0], normals)
        rmat, t, stretch = _split_rigid(p)
        v, n = _prephase(v, n, infl, stretch)
        qr = quat.from_matrix(rmat)                                  # (J, 4)
        qd = 0.5 * quat.mul(np.concatenate([np.zeros((len(t), 1)), t], axis=1), qr)
    table = np.concatenate([qr, qd], axis=1)                          # (J, 8)
    b = infl.blend_aligned(qr, table) if shortest else infl.blend(table)   # (V, 8)
    vo = _dq_move(b, v, translate=True, what="dual-quaternion")
    if n is None:
        return vo
    return vo, _dq_move(b, n, translate=False, what="dual-quaternion")


#: Vertices per block in :func:`_dq_move`: the block's temporaries stay in the L2 cache.
_BLOCK = 8192


def _dq_move(b, x, translate, what="dual-quaternion"):
    """Move points ``x`` (V, 3) by the blended, *unnormalised* dual quaternions ``b`` (V, 8).

    ``x' = x + s2 [c0×(c0×x + a0 x) + (a0 ce − ae c0 + c0×ce)]`` with
    ``s2 = 2 / |b0|²`` (Kavan et al. 2008, Alg. 1, with the normalisation folded
    in: every term is quadratic in ``(b0, be)``). With ``translate=False`` only
    the real part ``b[:, :4]`` is used (a rotation by the normalised quaternion).

    Written on contiguous per-component rows (structure of arrays), in blocks of
    :data:`_BLOCK` vertices with in-place arithmetic on one scratch block, so the
    temporaries stay in cache (a loop over ~V/8192 blocks, each vectorised).

    Raises
    ------
    ValueError
        If the real part of a vertex's blend vanishes (naming the vertex).
    """
    nv = len(x)
    out = np.empty((nv, 3))
    mul = np.multiply
    cols = 8 if translate else 4
    size = max(1, min(_BLOCK, nv))
    scratch = np.empty((8, size))
    for s0 in range(0, nv, size):
        s1 = min(s0 + size, nv)
        parts = b[s0:s1, :cols].T.copy()
        w, cx, cy, cz = parts[:4]
        vx, vy, vz = x[s0:s1].T.copy()
        tx, ty, tz, ox, oy, oz, tmp, s2 = scratch[:, :s1 - s0]
        mul(w, w, out=s2)                               # |b0|², then 2 / |b0|²
        s2 += mul(cx, cx, out=tmp)
        s2 += mul(cy, cy, out=tmp)
        s2 += mul(cz, cz, out=tmp)
        if s2.min() < 1e-24:
            bad = s0 + int(np.flatnonzero(s2 < 1e-24)[0])
            raise ValueError(f"weights: the {what} blend of vertex {bad} vanishes "
                             "(opposite influences with shortest=False)")
        np.divide(2.0, s2, out=s2)
        # t = c0 × x + a0 x, one component row at a time
        for t, (p1, q1, p2, q2), xk in ((tx, (cy, vz, cz, vy), vx), (ty, (cz, vx, cx, vz), vy),
                                        (tz, (cx, vy, cy, vx), vz)):
            mul(p1, q1, out=t)
            t -= mul(p2, q2, out=tmp)
            t += mul(w, xk, out=tmp)
        # o = c0 × t
        for o, (p1, q1, p2, q2) in ((ox, (cy, tz, cz, ty)), (oy, (cz, tx, cx, tz)),
                                    (oz, (cx, ty, cy, tx))):
            mul(p1, q1, out=o)
            o -= mul(p2, q2, out=tmp)
        if translate:
            # + a0 ce − ae c0 + c0 × ce
            e0, ex, ey, ez = parts[4:]
            for o, ec, c, (p1, q1, p2, q2) in ((ox, ex, cx, (cy, ez, cz, ey)),
                                               (oy, ey, cy, (cz, ex, cx, ez)),
                                               (oz, ez, cz, (cx, ey, cy, ex))):
                o += mul(w, ec, out=tmp)
                o -= mul(e0, c, out=tmp)
                o += mul(p1, q1, out=tmp)
                o -= mul(p2, q2, out=tmp)
        block = out[s0:s1]
        for k, (o, v) in enumerate(((ox, vx), (oy, vy), (oz, vz))):
            o *= s2
            o += v
            block[:, k] = o
    return out


def _coeffs(theta):
    """``A = sin θ/θ``, ``B = (1-cos θ)/θ²``, ``C = (θ - sin θ)/θ³`` with series near 0."""
    small = theta < 1e-4
    th = np.where(small, 1.0, theta)
    t2 = theta * theta
    a = np.where(small, 1.0 - t2 / 6.0, np.sin(th) / th)
    b = np.where(small, 0.5 - t2 / 24.0, (1.0 - np.cos(th)) / th**2)
    c = np.where(small, 1.0 / 6.0 - t2 / 120.0, (th - np.sin(th)) / th**3)
    return a, b, c


def _se3_log(rmat, t):
    """Twist coordinates ``(ω, u)`` of rigid transforms, with ``t = V(ω) u``."""
    omega = _to_rotation_vector_impl(rmat)              # principal log, angle in [0, π]
    theta = np.linalg.norm(omega, axis=-1)
    a, b, _ = _coeffs(theta)
    small = theta < 1e-4
    th = np.where(small, 1.0, theta)
    # V⁻¹ = I - ½[ω]× + γ [ω]×²,  γ = (1 - A/(2B)) / θ²  (series 1/12 near 0)
    gamma = np.where(small, 1.0 / 12.0 + theta**2 / 720.0,
                     (1.0 - a / (2.0 * np.where(small, 1.0, b))) / th**2)
    wxt = _cross(omega, t)
    u = t - 0.5 * wxt + gamma[:, None] * _cross(omega, wxt)
    return omega, u


def log_matrix(vertices, joints, weights, palette, normals=None):
    """Log-matrix blending (Alexa 2002): ``v' = exp(Σ_k w_k log M_{j_k}) v``.

    The logarithm of a rigid transform is a twist ``(ω, u)`` in se(3); the blend
    of twists is exponentiated in closed form (Rodrigues for the rotation,
    ``t = V(ω) u`` for the translation), so each vertex moves rigidly. The
    principal logarithm (rotation angle in ``[0, π]``) is used, so the blend of
    a joint rotated by more than 180° jumps; and, unlike :func:`dqs`, the
    result depends on where the origin of the model frame is. Scale and shear:
    two-phase, as in the module docstring.

    Parameters and returns as :func:`lbs`; normals are rotated by the blended
    rotation.

    Returns
    -------
    ndarray (V, 3), or the pair (vertices, normals) when normals are given.

    See Also
    --------
    dqs, spherical, animlib.rotation.to_rotation_vector
    """
    p = _palette(palette)
    v, infl, n = _inputs(vertices, joints, weights, p.shape[0], normals)
    rmat, t, stretch = _split_rigid(p)
    v, n = _prephase(v, n, infl, stretch)
    omega, u = _se3_log(rmat, t)
    ou = infl.blend(np.concatenate([omega, u], axis=1))
    om, uu = ou[:, :3], ou[:, 3:]
    theta = np.linalg.norm(om, axis=1)
    _, b, c = _coeffs(theta)
    ok = theta > 0.0
    axis = np.where(ok[:, None], om / np.where(ok, theta, 1.0)[:, None], [1.0, 0.0, 0.0])
    rmv = _from_axis_angle_impl(axis, theta)                       # (V, 3, 3), Rodrigues

    def rot(x):
        return np.einsum("vij,vj->vi", rmv, x)

    wu = _cross(om, uu)
    tv = uu + b[:, None] * wu + c[:, None] * _cross(om, wu)   # t = V(ω) u
    vo = rot(v) + tv
    return _result(vo, None if n is None else _unit(rot(n)))


def spherical(vertices, joints, weights, palette, normals=None, *, shortest: bool = True):
    """Spherical blend skinning (Kavan & Žára 2005).

    For every distinct set of influencing joints a centre of rotation ``r_c`` is
    found by least squares, as the point the joints' rigid transforms move most
    alike: ``min Σ_{a<b} ‖(R_a r + t_a) − (R_b r + t_b)‖²`` (minimum-norm
    solution when the rotations share an axis, the origin when they are all
    equal). The vertex is rotated by the normalised quaternion blend about
    ``r_c`` and ``r_c`` itself is moved by the linear blend:
    ``v' = R_b (v − r_c) + Σ_k w_k (R_k r_c + t_k)``.
    Quaternions are put in the hemisphere of the strongest influence when
    ``shortest`` (default). Scale and shear: two-phase (module docstring).

    Parameters and returns as :func:`lbs`; normals are rotated by ``R_b``.

    Returns
    -------
    ndarray (V, 3), or the pair (vertices, normals) when normals are given.

    See Also
    --------
    dqs, log_matrix
    """
    p = _palette(palette)
    v, infl, n = _inputs(vertices, joints, weights, p.shape[0], normals)
    rmat, t, stretch = _split_rigid(p)
    v, n = _prephase(v, n, infl, stretch)
    j, w = infl.joints, infl.weights
    used = np.sort(np.where(w > 0.0, j, -1), axis=1)
    # one integer key per influence set, so np.unique runs on a flat array
    base = p.shape[0] + 1
    keys = (used + 1) @ (base ** np.arange(used.shape[1], dtype=np.int64))
    _, first, inverse = np.unique(keys, return_index=True, return_inverse=True)
    sets = used[first]
    inverse = inverse.reshape(-1)
    kk = sets.shape[1]
    ia, ib = np.triu_indices(kk, 1)
    if len(ia):
        ja, jb = sets[:, ia], sets[:, ib]                              # (U, P)
        valid = ((ja >= 0) & (jb >= 0))[..., None, None]
        d = np.where(valid, rmat[np.maximum(ja, 0)] - rmat[np.maximum(jb, 0)], 0.0)
        e = np.where(valid[..., 0], t[np.maximum(ja, 0)] - t[np.maximum(jb, 0)], 0.0)
        amat = np.einsum("upki,upkl->uil", d, d)
        bvec = -np.einsum("upki,upk->ui", d, e)
        scale = np.maximum(np.abs(amat).max(axis=(1, 2)), 1e-300)
        centres = np.einsum("uij,uj->ui",
                            np.linalg.pinv(amat / scale[:, None, None], rcond=1e-9),
                            bvec / scale[:, None])
    else:
        centres = np.zeros((len(sets), 3))
    rc = centres[inverse]                                              # (V, 3)
    qtab = quat.from_matrix(rmat)                                      # (J, 4)
    qb = infl.blend_aligned(qtab, qtab) if shortest else infl.blend(qtab)
    # the centre moves by the linear blend of the joints' transforms
    moved_c = _apply_affine(_blend_matrices(infl, p[:, :3, :] if stretch is None else
                                            np.concatenate([rmat, t[:, :, None]], axis=2)), rc)
    # rotation by the normalised blend (the normalisation folded into _dq_move)
    vo = _dq_move(qb, v - rc, translate=False, what="quaternion") + moved_c
    return _result(vo, None if n is None else _dq_move(qb, n, translate=False,
                                                        what="quaternion"))
