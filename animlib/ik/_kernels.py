"""Small vector kernels of the IK solvers (unvalidated, broadcast over leading axes).

Only IK-specific helpers live here; the generic rotation kernels (Rodrigues,
SO(3) log, Euler angles) come from :mod:`animlib.rotation`.
"""
from __future__ import annotations

import numpy as np

from animlib.rotation import _from_axis_angle_impl

_EPS = 1e-12
_LEVI_CIVITA = np.zeros((3, 3, 3))                  # ε_ijk: (a × b)_i = ε_ijk a_j b_k
_LEVI_CIVITA[[0, 1, 2], [1, 2, 0], [2, 0, 1]] = 1.0
_LEVI_CIVITA[[0, 2, 1], [2, 1, 0], [1, 0, 2]] = -1.0


def _norm(v):
    return np.sqrt(np.einsum("...i,...i->...", v, v))


def _dot(a, b):
    return np.einsum("...i,...i->...", a, b)


def _unit(v, fallback=None):
    """``v / |v|``; where ``|v|`` is (nearly) zero take ``fallback`` (also normalised)."""
    n = _norm(v)[..., None]
    ok = n > 1e-12
    out = np.where(ok, v / np.where(ok, n, 1.0), 0.0)
    if fallback is not None:
        fb = np.broadcast_to(fallback, out.shape)
        fn = _norm(fb)[..., None]
        fb = np.where(fn > 1e-12, fb / np.where(fn > 1e-12, fn, 1.0), 0.0)
        out = np.where(ok, out, fb)
    return out


def _any_perpendicular(v):
    """A unit vector perpendicular to ``v`` (the least-aligned basis axis crossed with v)."""
    v = np.asarray(v, dtype=float)
    a = np.abs(v)
    basis = np.eye(3)[np.argmin(a, axis=-1)]
    return _unit(np.cross(v, basis), np.broadcast_to([1.0, 0.0, 0.0], v.shape))


def _perp_unit(v, axis, fallback=None):
    """Unit component of ``v`` perpendicular to the unit ``axis`` (with fallbacks)."""
    p = v - _dot(v, axis)[..., None] * axis
    fb = _any_perpendicular(axis) if fallback is None else \
        _unit(fallback - _dot(fallback, axis)[..., None] * axis, _any_perpendicular(axis))
    return _unit(p, fb)


def _cross(a, b):
    """Cross product along the last axis (faster than np.cross on small batches)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def _rotate_about(v, axis, angle):
    """Rotate vectors ``v`` about unit ``axis`` by ``angle`` (Rodrigues, no matrix)."""
    c = np.cos(angle)[..., None]
    s = np.sin(angle)[..., None]
    return v * c + _cross(axis, v) * s + axis * (_dot(axis, v)[..., None] * (1.0 - c))


def _min_rotation(a, b):
    """Smallest rotation matrix taking direction ``a`` to direction ``b`` (..., 3).

    Zero vectors give the identity; antipodal directions a half turn about an
    axis perpendicular to ``a``.
    """
    ua, ub = _unit(a), _unit(b)
    valid = (_norm(ua) > 0.5) & (_norm(ub) > 0.5)
    axis = np.cross(ua, ub)
    s = _norm(axis)
    c = _dot(ua, ub)
    ang = np.arctan2(s, c)
    axis = _unit(axis, _any_perpendicular(np.where(valid[..., None], ua, [1.0, 0.0, 0.0])))
    ang = np.where(valid, ang, 0.0)
    return _from_axis_angle_impl(axis, ang)


def _frame(e1, e2_hint, e2_fallback):
    """Right-handed orthonormal frame (columns) from a first axis and a hint for the second."""
    e1 = _unit(e1, _any_perpendicular(e2_fallback))
    e2 = _perp_unit(e2_hint, e1, e2_fallback)
    e3 = np.cross(e1, e2)
    return np.stack([e1, e2, e3], axis=-1)


def _twist_angle(m, axis):
    """Angle of the twist of rotation ``m`` about unit ``axis`` (swing-twist split)."""
    p = _any_perpendicular(axis)
    q = np.einsum("...ij,...j->...i", m, np.broadcast_to(p, m.shape[:-1]))
    return np.arctan2(_dot(axis, np.cross(p, q)), _dot(p, q))

