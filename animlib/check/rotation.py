"""Checkers for the rotation-matrix exercises (lesson 01) and matrix → quaternion.

The student's function is called once per case: angles as Python floats in
radians, axes as numpy arrays of shape ``(3,)``, matrices of shape ``(3, 3)``
acting on column vectors (``v' = M v``).
"""
from __future__ import annotations

import numpy as np

from animlib import quaternion as quat
from animlib import rotation

from . import metrics, pictures
from ._core import Case, SubTest, checker
from .quaternion import _frames, _matrix_dirs, _vec

__all__ = ["matrix_2d", "matrix_3d", "from_matrix"]

TOL = 1e-7
TOL_ABS = 1e-9
X, Y, Z = np.eye(3)


# -- matrix_2d -------------------------------------------------------------------------------

def _a2(deg):
    return Case((float(np.radians(deg)),), f"angle = {deg:g}°")


def _m2_zero(rng):
    return [_a2(0.0), _a2(360.0)]


def _m2_ccw(rng):
    return [_a2(90.0), _a2(30.0), _a2(-45.0)]


def _m2_any(rng):
    return [_a2(180.0), _a2(270.0), _a2(1e-7)] + [_a2(float(d)) for d in rng.uniform(-720, 720, 4)]


def _square_2d(rec):
    # the images of e1, the origin and e2: an "L" that shows the rotation and its handedness
    corners = np.array([[1.0, 0.0], [0.0, 0.0], [0.0, 1.0]])
    return corners @ np.asarray(rec.ref).T, corners @ np.asarray(rec.out).T


@checker(
    reference=rotation.matrix_2d,
    subtests=[
        SubTest("angle 0 (and 360°) gives I", _m2_zero, metrics.close, TOL_ABS,
                "R(0) = [[cos 0, −sin 0], [sin 0, cos 0]] = I; angles are in radians."),
        SubTest("counter-clockwise: R(90°) maps x to y", _m2_ccw, metrics.close, TOL_ABS,
                "The first column is the image of x: (cos a, sin a); the second is the image "
                "of y: (−sin a, cos a). A transposed matrix turns clockwise."),
        SubTest("orthonormal, det = +1", _m2_any, metrics.orthonormality, TOL_ABS,
                "Columns of unit length, perpendicular, det = cos² + sin² = 1."),
        SubTest("any angle (180°, negative, tiny)", _m2_any, metrics.close, TOL_ABS,
                "Use the same formula for every angle (no special cases)."),
    ],
    picture=pictures.points_2d(_square_2d, title="grey: reference · dots: yours (x tip, "
                                                 "origin, y tip)"),
)
def matrix_2d(fn):
    """Check ``fn(angle) -> R``, the 2×2 matrix of a counter-clockwise rotation.

    ``fn`` receives ``angle`` (a float, radians) and returns ``R`` of shape
    ``(2, 2)`` acting on column vectors. Reference:
    :func:`animlib.rotation.matrix_2d`.
    """


# -- matrix_3d (Rodrigues) ----------------------------------------------------------------------

def _aa(axis, deg):
    return Case((np.asarray(axis, dtype=float), float(np.radians(deg))),
                f"axis = {_vec(axis)}, angle = {deg:.4g}°")


def _m3_zero(rng):
    return [_aa(X, 0.0), _aa((0.6, 0.8, 0.0), 0.0)]


def _m3_axes(rng):
    return [_aa(X, 90.0), _aa(Y, 90.0), _aa(Z, 90.0), _aa(Z, -30.0)]


def _m3_any(rng):
    cases = [_aa(X, 180.0), _aa((0, 0.6, 0.8), 179.999), _aa((1, 1, 1) / np.sqrt(3), 120.0),
             _aa(Y, 1e-6)]
    for _ in range(4):
        a = rng.normal(size=3)
        cases.append(_aa(a / np.linalg.norm(a), float(rng.uniform(-360, 360))))
    return cases


def _m3_nonunit(rng):
    return [_aa((0, 0, 2.0), 90.0), _aa((1, 1, 1), 60.0), _aa((3, -4, 0), -100.0)]


@checker(
    reference=rotation.from_axis_angle,
    subtests=[
        SubTest("angle 0 gives I", _m3_zero, metrics.close, TOL_ABS,
                "R = I + sin φ K + (1 − cos φ) K²: at φ = 0 only I is left."),
        SubTest("90° about x, y, z (right-hand rule)", _m3_axes, metrics.close, TOL_ABS,
                "K is the cross-product matrix of the axis, K v = a × v: "
                "[[0, −z, y], [z, 0, −x], [−y, x, 0]]. With the signs swapped (Kᵀ) the "
                "rotation turns the other way."),
        SubTest("any axis and angle (180°, tiny, negative)", _m3_any, metrics.close, TOL_ABS,
                "Rodrigues' formula holds for every angle; the (1 − cos φ) K² term matters "
                "most near 180°."),
        SubTest("orthonormal, det = +1", _m3_any, metrics.orthonormality, TOL_ABS,
                "A rotation matrix has Mᵀ M = I and det M = +1."),
        SubTest("non-unit axis (normalise it)", _m3_nonunit, metrics.close, TOL_ABS,
                "Divide the axis by its length first: the formula needs a unit axis."),
    ],
    picture=pictures.frames_3d(_matrix_dirs),
)
def matrix_3d(fn):
    """Check Rodrigues' rotation formula ``fn(axis, angle) -> R``.

    ``fn`` receives ``axis`` (shape ``(3,)``, any non-zero length) and ``angle``
    (a float, radians, right-hand rule) and returns the 3×3 rotation matrix
    acting on column vectors. Reference: :func:`animlib.rotation.from_axis_angle`.
    """


# -- from_matrix ---------------------------------------------------------------------------------

def _mq(axis, deg, label=""):
    q = quat.from_axis_angle(np.asarray(axis, dtype=float), np.radians(deg))
    return Case((quat.to_matrix(q),), label or f"M = {deg:.6g}° about {_vec(axis)}")


def _fm_identity(rng):
    return [_mq(X, 0.0, "M = I")]


def _fm_general(rng):
    cases = [_mq(X, 90.0), _mq((1, 2, 3), 40.0), _mq(Z, -120.0)]
    for q in quat.random(shape=4, rng=rng):
        a, ang = quat.to_axis_angle(q)
        cases.append(_mq(a, np.degrees(ang)))
    return cases


def _fm_half_turns(rng):
    return [_mq(X, 180.0), _mq(Y, 180.0), _mq(Z, 180.0), _mq((1, 1, 0), 180.0),
            _mq((1, -2, 2), 179.999), _mq((0.3, 0.1, -1.0), 179.9)]


@checker(
    reference=quat.from_matrix,
    subtests=[
        SubTest("identity gives (1, 0, 0, 0)", _fm_identity, metrics.rotation_angle, TOL,
                "w = √(1 + trace) / 2 = 1 and the vector part is 0."),
        SubTest("general rotations", _fm_general, metrics.rotation_angle, TOL,
                "With w = √(1 + tr M)/2: x = (M₂₁ − M₁₂)/(4w), y = (M₀₂ − M₂₀)/(4w), "
                "z = (M₁₀ − M₀₁)/(4w). Check the index order (column vectors)."),
        SubTest("180° and near 180° (w ≈ 0): pick the largest component", _fm_half_turns,
                metrics.rotation_angle, TOL,
                "Near 180° w → 0 and dividing by 4w blows up. Find the largest of "
                "1 + tr, 1 + M₀₀ − M₁₁ − M₂₂, 1 − M₀₀ + M₁₁ − M₂₂, 1 − M₀₀ − M₁₁ + M₂₂ "
                "and start from that component (Shepperd's method)."),
        SubTest("unit norm", _fm_general, metrics.unit_norm, TOL_ABS,
                "The quaternion of a rotation matrix is a unit quaternion."),
    ],
    picture=_frames,
)
def from_matrix(fn):
    """Check ``fn(M) -> q``, the unit quaternion of a 3×3 rotation matrix.

    ``fn`` receives ``M`` (shape ``(3, 3)``, a rotation acting on column
    vectors) and returns ``q`` (shape ``(4,)``, ``(w, x, y, z)``); ``−q``
    counts as right. Reference: :func:`animlib.quaternion.from_matrix`.
    """
