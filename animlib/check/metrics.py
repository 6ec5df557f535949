"""Metrics for the checker: small functions ``(out, ref, case) -> error``.

Each returns a float or an array (the engine takes its ``max``) and carries a
``unit`` attribute for display. Build your own from the helpers at the bottom
(``angle_error``, ``norm_error``, ``abs_error``); they are plain numpy and
broadcast over leading axes.
"""
from __future__ import annotations

import numpy as np

__all__ = [
    "angle_error",
    "norm_error",
    "abs_error",
    "distance",
    "limit_violation",
    "rotation_angle",
    "unit_norm",
    "close",
    "relative",
    "matrix_rotation_angle",
    "orthonormality",
    "with_unit",
]


def with_unit(unit: str):
    """Decorator that sets a metric's display unit (``"rad"`` also shows degrees)."""

    def wrap(f):
        f.unit = unit
        return f

    return wrap


# -- helpers on arrays -----------------------------------------------------------

def angle_error(q, r) -> np.ndarray:
    """Rotation angle (radians, in [0, π]) between quaternions, treating q and −q alike.

    A zero quaternion gives ``inf``; otherwise the angle is the library's one
    formula, :func:`animlib.quaternion.angle_between` (scale-invariant, accurate
    for tiny and for near-180° differences, unlike ``arccos``).
    Shapes ``(..., 4)`` -> ``(...)``.
    """
    from animlib.quaternion import _angle_between_impl

    q = np.asarray(q, dtype=float)
    r = np.asarray(r, dtype=float)
    nq = np.linalg.norm(q, axis=-1, keepdims=True)
    nr = np.linalg.norm(r, axis=-1, keepdims=True)
    with np.errstate(all="ignore"):
        ang = _angle_between_impl(q / nq, r / nr)        # normalised: no overflow
    bad = (nq[..., 0] == 0) | (nr[..., 0] == 0) | ~np.isfinite(ang)
    return np.where(bad, np.inf, ang)


def norm_error(q) -> np.ndarray:
    """``| |q| − 1 |`` along the last axis."""
    return np.abs(np.linalg.norm(np.asarray(q, dtype=float), axis=-1) - 1.0)


def abs_error(a, b) -> np.ndarray:
    """Element-wise ``|a − b|``."""
    return np.abs(np.asarray(a, dtype=float) - np.asarray(b, dtype=float))


def limit_violation(x, lo, hi) -> np.ndarray:
    """How far ``x`` lies outside ``[lo, hi]`` (0 inside), element-wise; e.g. joint limits."""
    x = np.asarray(x, dtype=float)
    return np.maximum(np.maximum(np.asarray(lo, dtype=float) - x,
                                 x - np.asarray(hi, dtype=float)), 0.0)


# -- metrics (out, ref, case) -> error ------------------------------------------------

@with_unit("rad")
def rotation_angle(out, ref, case=None):
    """Angle between the rotations of quaternions ``out`` and ``ref`` (q ≡ −q)."""
    return angle_error(out, ref)


@with_unit("")
def unit_norm(out, ref=None, case=None):
    """How far the student's quaternions are from unit length: ``| |out| − 1 |``."""
    return norm_error(out)


@with_unit("")
def distance(out, ref, case=None):
    """Euclidean distance between points along the last axis (positions, vertices, IK ends)."""
    return np.linalg.norm(np.asarray(out, dtype=float) - np.asarray(ref, dtype=float), axis=-1)


@with_unit("")
def close(out, ref, case=None):
    """Largest absolute difference ``|out − ref|`` (an "array close" test)."""
    return abs_error(out, ref)


def relative(out, ref, case=None, *, scale: float = 1.0):
    """``|out − ref| / max(|ref|, scale)``: a relative error that tolerates zeros."""
    ref = np.asarray(ref, dtype=float)
    return abs_error(out, ref) / np.maximum(np.abs(ref), scale)


relative.unit = ""


@with_unit("rad")
def matrix_rotation_angle(out, ref, case=None):
    """Angle of the rotation ``ref⁻¹·out`` for 3×3 matrices (``inf`` if not finite).

    Uses ``cos θ = (trace(refᵀ out) − 1) / 2`` clipped to [−1, 1]; pair it with
    an orthonormality sub-test, since a non-rotation can still score well here.
    """
    out = np.asarray(out, dtype=float)
    ref = np.asarray(ref, dtype=float)
    tr = np.einsum("...ji,...ji->...", ref, out)
    return np.arccos(np.clip((tr - 1.0) / 2.0, -1.0, 1.0))


@with_unit("")
def orthonormality(out, ref=None, case=None):
    """How far a square matrix is from a rotation: ``max(|MᵀM − I|, |det M − 1|)``."""
    m = np.asarray(out, dtype=float)
    eye = np.eye(m.shape[-1])
    gram = np.swapaxes(m, -1, -2) @ m
    return np.maximum(np.max(np.abs(gram - eye), axis=(-2, -1)), np.abs(np.linalg.det(m) - 1.0))
