"""Checkers for the rotation-matrix exercises (lesson 01) and matrix → quaternion, and the
angle-prediction and quaternion-power exercises of lessons 01–02.

The student's function is called once per case: angles as Python floats in
radians, axes as numpy arrays of shape ``(3,)``, matrices of shape ``(3, 3)``
acting on column vectors (``v' = M v``).
"""
from __future__ import annotations

import numpy as np

from animlib import quaternion as quat
from animlib import rotation

from . import metrics, pictures
from ._core import Case, SubTest, checker, stack_calls
from .quaternion import _frames, _matrix_dirs, _vec

__all__ = ["matrix_2d", "matrix_3d", "from_matrix", "composed_angle", "lerp_half", "quat_pow"]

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
    forbid=("animlib.rotation.from_axis_angle", "animlib.rotation.from_rotation_vector"),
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


def _half_turn(axis):
    """The exact 180° matrix 2aaᵀ − I: symmetric, so its antisymmetric part (the usual
    source of the signs of x, y, z) is exactly zero."""
    a = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    return Case((2.0 * np.outer(a, a) - np.eye(3),), f"M = exactly 180° about {_vec(axis)}")


def _fm_half_turns(rng):
    return [_mq(X, 180.0), _mq(Y, 180.0), _mq(Z, 180.0), _mq((1, 1, 0), 180.0),
            _mq((1, -2, 2), 179.999), _mq((0.3, 0.1, -1.0), 179.9),
            _half_turn((1, -2, 2)), _half_turn((-0.3, 0.5, 1.0))]


@checker(
    reference=quat.from_matrix,
    forbid=("animlib.quaternion.from_matrix", "animlib.dualquat.from_matrix"),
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


# -- predict then verify (lessons 01-02) and q^t -------------------------------------------------
# Functions of an angle θ: the checker calls fn(θ) once per θ of a grid and compares the curve.

def _theta_grid(degrees, what):
    th = np.radians(np.asarray(degrees, dtype=float))
    return Case((), f"θ = {degrees[0]:g}°…{degrees[-1]:g}° ({what})",
                data={"theta": th, "rows": [f"θ = {d:g}°" for d in degrees]})


def _theta_call(shape):
    def call(fn, case):
        th = case.data["theta"]
        return stack_calls(fn, [(float(a),) for a in th], shape,
                           what=case.data["rows"])
    return call


def _abs_curve(out, ref, case=None):
    return np.abs(np.asarray(out, dtype=float) - ref)


_abs_curve.unit = "rad"


def _theta_picture(component=None, ylabel="", names=None):
    def extract(rec):
        x = np.degrees(rec.case.data["theta"])
        ref, out = np.asarray(rec.ref, dtype=float), np.asarray(rec.out, dtype=float)
        k = component(rec) if component else None
        if k is not None:
            ref, out = ref[:, k], out[:, k]
        scale = 1.0 if (names and names[k] == "norm") else np.degrees(1.0)
        return x, scale * ref, scale * out
    return pictures.series(extract, xlabel="θ (°)", ylabel=ylabel,
                           title="grey: the exact curve · dots: yours, coloured by error")


def _composed_angle_ref(theta):
    return 2.0 * np.arccos(np.cos(0.5 * theta) ** 2)


@checker(
    reference=_composed_angle_ref,
    forbid=("animlib.quaternion.mul", "animlib.quaternion.from_axis_angle",
            "animlib.quaternion.angle_between"),
    subtests=[
        SubTest("θ = 0 and small θ (0.01°…1°)",
                [_theta_grid([0.0, 0.01, 0.1, 0.5, 1.0], "small")], _abs_curve, 1e-9,
                call=_theta_call(()),
                hint="At θ = 0 nothing rotates: the answer is 0. For small θ the composed angle "
                "is close to √2·θ (the rotation vectors add), but only close."),
        SubTest("interior θ (30°…150°)",
                [_theta_grid([30.0, 45.0, 60.0, 90.0, 120.0, 150.0], "interior")],
                _abs_curve, 1e-9, call=_theta_call(()),
                hint="Multiply q_y q_x = (cos θ/2, 0, sin θ/2, 0)(cos θ/2, sin θ/2, 0, 0): the "
                "scalar part is w = cos²(θ/2), and a unit quaternion with scalar part w turns "
                "by 2 arccos w. Angles do not simply add (2θ), nor add as vectors (√2 θ)."),
        SubTest("half turns (θ near 180°)",
                [_theta_grid([170.0, 179.0, 180.0], "near 180°")], _abs_curve, 1e-9,
                call=_theta_call(()),
                hint="Two half turns about perpendicular axes make a half turn (about z): at "
                "θ = 180° the answer is π. Return radians, not degrees."),
    ],
    picture=_theta_picture(ylabel="composed angle (°)"),
)
def composed_angle(fn):
    """Check ``fn(theta) -> angle``: the angle of "θ about x, then θ about y".

    ``fn`` receives ``theta`` (a float, radians, in [0, π]) and returns the
    rotation angle (a float, radians, in [0, π]) of the composed rotation
    ``q_y(θ) q_x(θ)``. The checker calls ``fn`` once per θ of a grid.
    Reference: ``2 arccos(cos²(θ/2))``, i.e.
    ``quat.angle_between(quat.identity(), quat.mul(q_y, q_x))``.
    """


def _lerp_half_ref(theta):
    q0 = quat.identity()
    q1 = quat.from_axis_angle(Z, theta)
    r = quat.lerp(q0, q1, 0.5)
    return np.array([float(quat.norm(r)), float(quat.angle_between(q0, r))])


def _lerp_norm(out, ref, case=None):
    return np.abs(np.asarray(out)[:, 0] - ref[:, 0])


def _lerp_angle(out, ref, case=None):
    return np.abs(np.asarray(out)[:, 1] - ref[:, 1])


_lerp_norm.unit = ""
_lerp_angle.unit = "rad"
_LERP_GRIDS = {"small": [1.0, 5.0, 10.0], "interior": [30.0, 60.0, 90.0, 120.0, 150.0],
               "near 180°": [170.0, 179.0, 180.0]}


def _lerp_component(rec):
    return 0 if rec.subtest.startswith("norm") else 1


@checker(
    reference=_lerp_half_ref,
    forbid=(),
    subtests=[
        SubTest("norm |lerp(½)| for small θ (1°…10°)",
                [_theta_grid(_LERP_GRIDS["small"], "small")], _lerp_norm, 1e-9,
                call=_theta_call((2,)),
                hint="Rotations θ apart have quaternions θ/2 apart on the unit sphere; the "
                "midpoint of the chord is cos(θ/4) from the centre — close to 1 for small θ, "
                "but not 1."),
        SubTest("norm |lerp(½)| for large θ (30°…180°)",
                [_theta_grid(_LERP_GRIDS["interior"] + _LERP_GRIDS["near 180°"], "large")],
                _lerp_norm, 1e-9, call=_theta_call((2,)),
                hint="The half-way point of the chord between two unit vectors an angle α apart "
                "is cos(α/2) from the centre, and here α = θ/2 (the half angle): cos(θ/4). "
                "A Taylor shortcut such as 1 − θ²/32 only works for small θ."),
        SubTest("angle of lerp(½) from q₀ (1°…180°)",
                [_theta_grid(sum(_LERP_GRIDS.values(), []), "all")], _lerp_angle, 1e-9,
                call=_theta_call((2,)),
                hint="(q₀ + q₁)/2 points along the bisector of q₀ and q₁, the same direction as "
                "slerp(½): the rotation is exactly half-way, θ/2 — in radians. The norm does "
                "not change the rotation."),
    ],
    picture=_theta_picture(_lerp_component, ylabel="norm, or angle (°)",
                           names=["norm", "angle"]),
)
def lerp_half(fn):
    """Check ``fn(theta) -> (norm, angle)``: the quaternion LERP half-way between two rotations.

    ``fn`` receives ``theta`` (a float, radians, in (0, π]), the angle between
    two rotations q₀ and q₁ (with ``q₀·q₁ ≥ 0``), and returns an array of shape
    ``(2,)``: the norm ``|lerp(q₀, q₁, ½)|`` and the angle (radians) of the
    rotation from q₀ to ``lerp(q₀, q₁, ½)``. Called once per θ of a grid.
    Reference: ``(cos(θ/4), θ/2)``.
    """


def _pow_ref(q, t):
    return quat.exp(t * quat.log(q))


def _pc(q, t, what=""):
    return Case((np.asarray(q, dtype=float), float(t)),
                f"q = {np.degrees(quat.angle_between(quat.identity(), q)):.4g}° rotation"
                f"{' (w < 0)' if q[0] < 0 else ''}, t = {t:g}" + (f" ({what})" if what else ""))


def _qz(deg):
    return quat.from_axis_angle(np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8]),
                                np.radians(deg))


def _pow_ends(rng):
    qs = [_qz(40.0), _qz(150.0)] + list(quat.random(shape=2, rng=rng))
    qs = [q if q[0] >= 0 else -q for q in qs]
    return [_pc(q, t) for q in qs for t in (0.0, 1.0)]


def _pow_integer(rng):
    return [_pc(_qz(40.0), 2.0, "q² = q q"), _pc(_qz(70.0), 3.0, "q³"),
            _pc(_qz(100.0), -1.0, "q⁻¹ = q*")]


def _pow_general(rng):
    qs = quat.random(shape=5, rng=rng)
    qs = qs * np.where(qs[:, :1] < 0, -1.0, 1.0)
    ts = [0.25, 0.5, 0.7, 0.1, 0.9]
    cases = [_pc(q, t) for q, t in zip(qs, ts, strict=True)]
    return cases + [_pc(_qz(170.0), 0.3, "near 180°"), _pc(_qz(120.0), 0.6)]


def _pow_identity(rng):
    return [_pc(quat.identity(), 0.4, "q = 1"),
            _pc(_qz(np.degrees(1e-9)), 0.5, "1e-9 rad"), _pc(_qz(1e-3), 0.25, "tiny angle")]


def _pow_negative(rng):
    return [_pc(-_qz(60.0), 0.5, "w < 0"), _pc(-_qz(170.0), 0.25, "w < 0"),
            _pc(-_qz(10.0), 0.75, "w < 0")]


def _quat_close(out, ref, case=None):
    return np.abs(np.asarray(out, dtype=float) - ref)


_quat_close.unit = ""


@checker(
    reference=_pow_ref,
    forbid=("animlib.quaternion.exp", "animlib.quaternion.log", "animlib.quaternion.slerp",
            "animlib.curves.SlerpCurve", "animlib.dualquat.sclerp"),
    subtests=[
        SubTest("t = 0 gives 1, t = 1 gives q", _pow_ends, _quat_close, 1e-9,
                "q⁰ = (1, 0, 0, 0) and q¹ = q: with q = (cos α, a sin α) the power is "
                "(cos tα, a sin tα)."),
        SubTest("integer t: q² = q q, q⁻¹ = q*", _pow_integer, _quat_close, 1e-9,
                "Powers of a unit quaternion multiply its half-angle α by t, the axis stays."),
        SubTest("fractional t (random q, t in (0, 1))", _pow_general, _quat_close, 1e-9,
                "log q = (0, α a) with α = atan2(|v|, w) the HALF angle (not 2α, the rotation "
                "angle), then exp(t log q) = (cos tα, a sin tα). A normalised blend of 1 and q "
                "is right only at t = 0, ½ and 1."),
        SubTest("q = 1 and tiny angles (no 0/0)", _pow_identity, _quat_close, 1e-9,
                "For q = 1 the axis v/|v| is 0/0: when |v| is tiny return (cos tα, t·v) "
                "(sin(tα)/sin α → t), or use np.sinc."),
        SubTest("w < 0: the principal branch, α in [0, π]", _pow_negative, _quat_close, 1e-9,
                "Take α = atan2(|v|, w) in [0, π], not arccos(|w|): for w < 0 the half-angle is "
                "over 90° and q^t must not be flipped to −q first (that is the shortest-path "
                "choice, a different curve)."),
        SubTest("unit norm", _pow_general, metrics.unit_norm, 1e-9,
                "(cos tα)² + |a|² (sin tα)² = 1 when the axis a is a unit vector."),
    ],
    picture=_frames,
)
def quat_pow(fn):
    """Check ``fn(q, t) -> q^t = exp(t log q)``, the power of a unit quaternion.

    ``fn`` receives ``q`` (shape ``(4,)``, unit, ``(w, x, y, z)``) and ``t`` (a
    float) and returns ``q^t`` with shape ``(4,)``: for ``q = (cos α, a sin α)``
    with ``α = atan2(|v|, w)`` in ``[0, π]`` (the principal branch),
    ``(cos tα, a sin tα)``. The sign matters here (``q^t`` and ``−q^t`` differ).
    Reference: ``quat.exp(t * quat.log(q))``.
    """
