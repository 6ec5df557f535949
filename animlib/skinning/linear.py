"""Rigid skinning and linear blend skinning (LBS).

:func:`rigid`: each vertex follows its strongest joint, ``v' = F(j) A(j)⁻¹ v``.
:func:`lbs`: ``v' = Σ w_k M_k v`` (Magnenat-Thalmann et al. 1988): smooth, but
the blended matrix (:func:`lbs_matrices`) is not a rotation and the mesh loses
volume under large rotations -- the *candy wrapper* under a twist.
"""
from __future__ import annotations

import numpy as np

from animlib.skinning.weights import (
    Influences,
    _apply_affine,
    _blend_matrices,
    _inputs,
    _normal_transform,
    _palette,
    _result,
)

__all__ = ["rigid", "lbs", "lbs_matrices"]


def rigid(vertices, joints, weights, palette, normals=None):
    """Rigid skinning: every vertex follows one joint, ``v' = F(j) A(j)⁻¹ v``.

    The joint of a vertex is its influence with the largest weight (ties go to
    the first). ``joints`` may also be a plain ``(V,)`` array with ``weights=None``.

    Parameters
    ----------
    vertices : array_like, shape (V, 3)
    joints : array_like of int, shape (V, K) or (V,)
    weights : array_like, shape (V, K), or None
    palette : array_like, shape (J, 4, 4)
    normals : array_like, shape (V, 3), optional

    Returns
    -------
    ndarray (V, 3), or the pair (vertices, normals) when normals are given.

    See Also
    --------
    lbs, animlib.skinning.dqs
    """
    if weights is None and not isinstance(joints, Influences):
        j1 = np.asarray(joints)
        weights = np.ones(j1.shape[:1] + (1,))
        joints = j1.reshape(-1, 1)
    p = _palette(palette)
    v, infl, n = _inputs(vertices, joints, weights, p.shape[0], normals)
    m = p[infl.pivots, :3, :]
    vo = _apply_affine(m, v)
    return _result(vo, None if n is None else _normal_transform(m, n))


def lbs_matrices(joints, weights, palette) -> np.ndarray:
    """Per-vertex blended matrices ``Σ_k w_k M_{j_k}`` (top 3×4 rows), shape ``(V, 3, 4)``.

    This is the matrix LBS applies to each vertex; its 3×3 block is in general
    *not* a rotation (the source of the candy wrapper).

    Parameters
    ----------
    joints : array_like of int, shape (V, K), or Influences
    weights : array_like, shape (V, K), or None with an Influences
    palette : array_like, shape (J, 4, 4)

    Returns
    -------
    ndarray, shape (V, 3, 4)

    See Also
    --------
    lbs
    """
    p = _palette(palette)
    infl = joints if isinstance(joints, Influences) else Influences(
        joints, weights, p.shape[0], _copy=False)
    if infl.n_joints != p.shape[0]:
        raise ValueError(f"palette: has {p.shape[0]} joints but the influences were built "
                         f"for {infl.n_joints}")
    return _blend_matrices(infl, p[:, :3, :])



def lbs(vertices, joints, weights, palette, normals=None):
    """Linear blend skinning ``v' = (Σ_k w_k F(j_k) A(j_k)⁻¹) v``.

    Parameters
    ----------
    vertices : array_like, shape (V, 3)
        Bind-pose positions.
    joints : array_like of int, shape (V, K), or Influences
        Joint indices; or an :class:`Influences` (then ``weights`` is None).
    weights : array_like, shape (V, K)
        Convex weights (:func:`validate_weights`).
    palette : array_like, shape (J, 4, 4)
        Skinning matrices (:func:`palette`).
    normals : array_like, shape (V, 3), optional
        Transformed by the cofactor of the blended 3×3 block (the inverse
        transpose up to scale) and renormalised.

    Returns
    -------
    ndarray (V, 3), or the pair (vertices, normals) when normals are given.

    See Also
    --------
    lbs_matrices : the blended matrices themselves.
    rigid, animlib.skinning.dqs, animlib.skinning.log_matrix, animlib.skinning.spherical
    """
    p = _palette(palette)
    v, infl, n = _inputs(vertices, joints, weights, p.shape[0], normals)
    m = _blend_matrices(infl, p[:, :3, :])
    vo = _apply_affine(m, v)
    return _result(vo, None if n is None else _normal_transform(m, n))
