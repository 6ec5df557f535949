"""Checkers for the quaternion exercises (lessons 01 and 02).

Every checker calls the student's function once per case with single
quaternions: numpy arrays of shape ``(4,)`` in ``(w, x, y, z)`` order (scalar
first, Hamilton product), vectors of shape ``(3,)``, ``t`` and angles as Python
floats in radians. Rotations are compared by the angle between them, which
treats ``q`` and ``−q`` alike, so an answer that returns ``−q`` passes.
"""
from __future__ import annotations

import numpy as np

from animlib import quaternion as quat

from . import metrics, pictures
from ._core import Case, SubTest, checker, stack_calls

__all__ = ["mul", "conj", "from_axis_angle", "rotate", "to_matrix", "slerp", "nlerp"]

TOL = 1e-7        # rad, for rotation angles
TOL_ABS = 1e-9    # for components of unit-sized results

X, Y, Z = np.eye(3)


def _qa(axis, deg: float) -> np.ndarray:
    return quat.from_axis_angle(np.asarray(axis, dtype=float), np.radians(deg))


def _describe(q) -> str:
    """A rotation in words: ``"90° about (1, 0, 0)"``; a non-unit one with its norm."""
    q = np.asarray(q, dtype=float)
    n = float(np.linalg.norm(q))
    if n == 0:
        return "0"
    u = q / n
    v = float(np.linalg.norm(u[1:]))
    ang = 2 * np.degrees(np.arctan2(v, u[0]))
    if v < 1e-12:
        body = "identity" if u[0] > 0 else "−identity"
    else:
        ax = u[1:] / v
        body = f"{ang:.4g}° about ({', '.join(f'{a:.2g}' for a in ax)})"
    return body if abs(n - 1) < 1e-9 else f"{n:.3g}×[{body}]"


def _vec(v) -> str:
    return "(" + ", ".join(f"{a:.3g}" for a in np.asarray(v, dtype=float)) + ")"


def _random_pairs(rng, n: int, same_hemisphere: bool = True):
    p, q = quat.random(shape=n, rng=rng), quat.random(shape=n, rng=rng)
    if same_hemisphere:
        q = q * np.where(np.sum(p * q, axis=-1) < 0, -1.0, 1.0)[:, None]
    return p, q


def _close_pm(out, ref, case=None):
    """Largest ``|out − ref|`` or ``|out + ref|``, whichever is smaller (q ≡ −q)."""
    return min(float(np.max(np.abs(out - ref))), float(np.max(np.abs(out + ref))))


_close_pm.unit = ""


def _frame_dirs(q, case=None):
    """Rows: the rotated x, y, z axes of a (normalised) quaternion."""
    q = np.asarray(q, dtype=float)
    n = np.linalg.norm(q)
    if not np.isfinite(n) or n == 0:
        return np.full((3, 3), np.nan)
    return quat.to_matrix(q / n).T


_frames = pictures.frames_3d(_frame_dirs)

# -- mul -------------------------------------------------------------------------


def _mul_identity(rng):
    q = quat.random(rng=rng)
    i = quat.identity()
    return [Case((i, q), f"p = identity, q = {_describe(q)}"),
            Case((q, i), f"p = {_describe(q)}, q = identity"),
            Case((i, i), "p = q = identity")]


def _mul_same_axis(rng):
    pairs = [(Z, 30, 60), (X, 90, 90), ((1, 1, 1), 170, 20), (Y, -45, 200)]
    out = []
    for ax, a, b in pairs:
        p, q = _qa(ax, a), _qa(ax, b)
        out.append(Case((p, q), f"p = {_describe(p)}, q = {_describe(q)}"))
    return out


def _mul_order(rng):
    pairs = [(_qa(X, 90), _qa(Y, 90)), (_qa(Y, 90), _qa(X, 90)), (_qa(X, 180), _qa(Z, 90)),
             (_qa((1, 2, 3), 179.9), _qa((-2, 1, 0.5), 120))]
    p, q = _random_pairs(rng, 6, same_hemisphere=False)
    pairs += list(zip(p, q, strict=True))
    return [Case((a, b), f"p = {_describe(a)}, q = {_describe(b)}") for a, b in pairs]


def _mul_nonunit(rng):
    pairs = [(2.0 * _qa(Z, 30), 0.5 * _qa(Z, 50)), (np.array([3.0, 0, 0, 0]), 1.5 * _qa(X, 70)),
             (0.2 * _qa(Y, 100), 4.0 * _qa(Y, -30))]
    return [Case((a, b), f"p = {_describe(a)}, q = {_describe(b)}") for a, b in pairs]


@checker(
    reference=quat.mul,
    subtests=[
        SubTest("identity: 1·q = q·1 = q", _mul_identity, metrics.rotation_angle, TOL,
                "With p = (1, 0, 0, 0) the product must give q back: check the w row "
                "(w₁w₂ − x₁x₂ − y₁y₂ − z₁z₂) and that each vector part picks up w₁·v₂ + w₂·v₁."),
        SubTest("same axis: angles add", _mul_same_axis, metrics.rotation_angle, TOL,
                "Rotations about one axis commute and their angles add; if this fails the "
                "formula itself is off, not only the order (check the signs of the w row)."),
        SubTest("order: p·q, not q·p", _mul_order, metrics.rotation_angle, TOL,
                "p·q = (w₁w₂ − v₁·v₂, w₁v₂ + w₂v₁ + v₁ × v₂): the cross product is v₁ × v₂ "
                "(p's vector first). Swapping it gives q·p, the rotations applied the other "
                "way round (i·j = k, j·i = −k)."),
        SubTest("non-unit quaternions (do not normalise)", _mul_nonunit, _close_pm, TOL_ABS,
                "The Hamilton product is defined for any quaternions and |p·q| = |p||q|: "
                "do not normalise the inputs or the result."),
    ],
    picture=_frames,
)
def mul(fn):
    """Check the Hamilton product ``fn(p, q) -> p·q``.

    ``fn`` receives two quaternions ``p``, ``q`` as numpy arrays of shape ``(4,)``,
    ``(w, x, y, z)``, and must return ``p·q`` with shape ``(4,)`` (the rotation
    "first q, then p" on column vectors). Returning ``−(p·q)`` counts as right
    for unit inputs. Sub-tests: identity, same-axis products, the order
    (p·q not q·p), non-unit inputs. Reference: :func:`animlib.quaternion.mul`.
    """


# -- conj ------------------------------------------------------------------------------

def _conj_cases(rng):
    qs = [quat.identity(), _qa(X, 90), _qa((1, 2, 2), 180), 2.5 * _qa(Y, 40)]
    qs += list(quat.random(shape=4, rng=rng))
    return [Case((q,), f"q = {_describe(q)}") for q in qs]


def _conj_inverse(out, ref, case):
    q = case.args[0]
    return metrics.angle_error(quat.mul(q / np.linalg.norm(q), out), quat.identity())


_conj_inverse.unit = "rad"


@checker(
    reference=quat.conj,
    forbid=("animlib.quaternion.conj", "animlib.quaternion.inv"),
    subtests=[
        SubTest("q* = (w, −x, −y, −z)", _conj_cases, metrics.close, TOL_ABS,
                "Keep w and negate the vector part x, y, z; do not normalise."),
        SubTest("q·q* is a pure scalar (the inverse rotation)", _conj_cases, _conj_inverse, TOL,
                "For a unit q, q* undoes q: q·q* = (1, 0, 0, 0)."),
    ],
    picture=_frames,
)
def conj(fn):
    """Check the conjugate ``fn(q) -> q*``.

    ``fn`` receives one quaternion ``q`` of shape ``(4,)`` (``(w, x, y, z)``,
    not necessarily unit) and returns ``(w, −x, −y, −z)``, shape ``(4,)``.
    Reference: :func:`animlib.quaternion.conj`.
    """


# -- from_axis_angle ----------------------------------------------------------------------

def _aa_case(axis, rad):
    return Case((np.asarray(axis, dtype=float), float(rad)),
                f"axis = {_vec(axis)}, angle = {np.degrees(rad):.4g}°")


def _aa_zero(rng):
    return [_aa_case(X, 0.0), _aa_case((0.6, 0, 0.8), 0.0)]


def _aa_half(rng):
    return [_aa_case(X, np.pi / 2), _aa_case(Y, np.pi / 3), _aa_case(Z, 2.0)]


def _aa_general(rng):
    cases = [_aa_case(X, np.pi), _aa_case((0, 0.6, 0.8), np.pi - 1e-6),
             _aa_case(Z, -np.pi / 4), _aa_case(Y, 1.5 * np.pi), _aa_case(X, 2 * np.pi)]
    for _ in range(4):
        a = rng.normal(size=3)
        cases.append(_aa_case(a / np.linalg.norm(a), rng.uniform(-np.pi, np.pi)))
    return cases


def _aa_nonunit(rng):
    return [_aa_case((0, 0, 2.0), np.pi / 2), _aa_case((1, 1, 1), 2.0),
            _aa_case((3, -4, 0), -1.0), _aa_case((0, 1e-3, 0), 0.5)]


def _rot_and_norm(out, ref, case=None):
    return max(float(metrics.angle_error(out, ref)), float(metrics.norm_error(out)))


_rot_and_norm.unit = ""


@checker(
    reference=quat.from_axis_angle,
    forbid=("animlib.quaternion.from_axis_angle", "animlib.quaternion.from_rotation_vector"),
    subtests=[
        SubTest("angle 0 gives the identity", _aa_zero, metrics.rotation_angle, TOL,
                "q = (cos(θ/2), sin(θ/2)·a): at θ = 0 that is (1, 0, 0, 0)."),
        SubTest("half angle: w = cos(θ/2)", _aa_half, metrics.rotation_angle, TOL,
                "The quaternion of a rotation by θ uses θ/2: (cos(θ/2), sin(θ/2)·axis). "
                "Using θ itself rotates twice as far."),
        SubTest("any angle (negative, 180°, 360°)", _aa_general, metrics.rotation_angle, TOL,
                "Use the formula for every angle with no special cases; the angle is in "
                "radians, right-hand rule."),
        SubTest("unit norm", _aa_general, metrics.unit_norm, TOL_ABS,
                "cos²(θ/2) + sin²(θ/2)|a|² = 1 only when the axis has length 1."),
        SubTest("non-unit axis (normalise it)", _aa_nonunit, _rot_and_norm, TOL,
                "Divide the axis by its length before using it."),
    ],
    picture=_frames,
)
def from_axis_angle(fn):
    """Check ``fn(axis, angle) -> q``, the unit quaternion of a rotation about an axis.

    ``fn`` receives ``axis`` (shape ``(3,)``, any non-zero length) and ``angle``
    (a float, radians, right-hand rule) and returns ``(cos θ/2, sin θ/2 · â)``,
    shape ``(4,)``; ``−q`` counts as right. Reference:
    :func:`animlib.quaternion.from_axis_angle`.
    """


# -- rotate ----------------------------------------------------------------------------------

def _rot_case(q, v):
    return Case((q, np.asarray(v, dtype=float)), f"q = {_describe(q)}, v = {_vec(v)}")


def _rot_identity(rng):
    return [_rot_case(quat.identity(), rng.normal(size=3)), _rot_case(quat.identity(), X)]


def _rot_axes(rng):
    return [_rot_case(_qa(X, 90), Y), _rot_case(_qa(Y, 90), Z), _rot_case(_qa(Z, 90), X),
            _rot_case(_qa(Z, 90), (1.0, 2.0, 0.0)), _rot_case(_qa(X, 180), (0, 1.0, 1.0))]


def _rot_sign(rng):
    return [_rot_case(-_qa(Y, 60), (1.0, 0, 0)), _rot_case(-_qa((1, 1, 1), 120), (1.0, 0, 0)),
            _rot_case(_qa((1, 2, 3), 179.99), (0.3, -1.0, 2.0))]


def _rot_random(rng):
    qs = quat.random(shape=6, rng=rng)
    vs = rng.normal(size=(6, 3)) * rng.uniform(0.5, 3.0, size=(6, 1))
    cases = [_rot_case(q, v) for q, v in zip(qs, vs, strict=True)]
    cases.append(_rot_case(qs[0], (0.0, 0.0, 0.0)))
    return cases


def _vector_dirs(v, case=None):
    return np.asarray(v, dtype=float).reshape(1, 3)


@checker(
    reference=quat.rotate,
    forbid=("animlib.quaternion.rotate", "animlib.quaternion.rotate_sandwich",
            "animlib.quaternion.mul", "animlib.quaternion.to_matrix",
            "animlib.dualquat.transform_point"),
    subtests=[
        SubTest("identity leaves v alone", _rot_identity, metrics.close, TOL_ABS,
                "With q = (1, 0, 0, 0), q·(0, v)·q* = (0, v)."),
        SubTest("90° about x, y, z: v' = q v q*, not q* v q", _rot_axes, metrics.close, TOL_ABS,
                "Rotating y by 90° about x gives z (right-hand rule). Write v as the pure "
                "quaternion (0, v), compute q·(0, v)·q* and take its vector part; q*·v·q "
                "rotates the other way."),
        SubTest("−q and near 180°", _rot_sign, metrics.close, TOL_ABS,
                "q and −q are the same rotation: the sandwich q v q* is quadratic in q, so "
                "the sign cancels; do not extract an angle with arccos."),
        SubTest("random q and v, zero vector, |v'| = |v|", _rot_random, metrics.close, TOL_ABS,
                "A rotation keeps lengths; do not normalise v (v = 0 must give 0)."),
    ],
    picture=pictures.frames_3d(_vector_dirs),
)
def rotate(fn):
    """Check ``fn(q, v) -> v'``, the vector ``v`` rotated by the unit quaternion ``q``.

    ``fn`` receives ``q`` (shape ``(4,)``, unit, ``(w, x, y, z)``) and ``v``
    (shape ``(3,)``) and returns ``v' = q (0, v) q*`` as shape ``(3,)``.
    Reference: :func:`animlib.quaternion.rotate`.
    """


# -- to_matrix --------------------------------------------------------------------------------

def _m_case(q):
    return Case((q,), f"q = {_describe(q)}")


def _m_identity(rng):
    return [_m_case(quat.identity()), _m_case(-quat.identity())]


def _m_random(rng):
    return [_m_case(q) for q in quat.random(shape=6, rng=rng)]


def _m_columns(rng):
    qs = [_qa(X, 90), _qa(Y, 90), _qa(Z, 90), _qa((1, 2, 3), 40), _qa((0, 1, 1), 179.9)]
    return [_m_case(q) for q in qs] + _m_random(rng)[:4]


def _m_half_turns(rng):
    qs = [_qa(X, 180), _qa((1, 1, 0), 180), _qa((1, -2, 2), 180), -_qa((0, 1, 1), 180)]
    return [_m_case(q) for q in qs]


def _matrix_dirs(m, case=None):
    return np.asarray(m, dtype=float).T


@checker(
    reference=quat.to_matrix,
    forbid=("animlib.quaternion.to_matrix", "animlib.dualquat.to_matrix"),
    subtests=[
        SubTest("identity (and −identity) give I", _m_identity, metrics.close, TOL_ABS,
                "The diagonal is 1 − 2(y² + z²), 1 − 2(x² + z²), 1 − 2(x² + y²)."),
        SubTest("orthonormal, det = +1", _m_random, metrics.orthonormality, TOL_ABS,
                "A rotation matrix has Mᵀ M = I and det M = +1; check the factors 2 and the "
                "signs of the off-diagonal terms."),
        SubTest("M v = q v q* (columns are the rotated axes, not transposed)", _m_columns,
                metrics.close, TOL_ABS,
                "Column j of M is the rotated j-th axis; for column vectors the entry (0, 1) is "
                "2(xy − wz) and (1, 0) is 2(xy + wz). Swapping them gives Mᵀ, the inverse "
                "rotation."),
        SubTest("180° turns and −q", _m_half_turns, metrics.close, TOL_ABS,
                "The matrix is quadratic in q, so −q gives the same matrix; at 180° w = 0 "
                "and the formula needs no special case."),
    ],
    picture=pictures.frames_3d(_matrix_dirs),
)
def to_matrix(fn):
    """Check ``fn(q) -> M``, the 3×3 rotation matrix of a unit quaternion.

    ``fn`` receives ``q`` (shape ``(4,)``, unit, ``(w, x, y, z)``) and returns
    ``M`` of shape ``(3, 3)`` acting on column vectors, ``M v = q v q*``.
    Reference: :func:`animlib.quaternion.to_matrix`.
    """


# -- slerp / nlerp ---------------------------------------------------------------------------

GRID = np.linspace(0.0, 1.0, 11)


def _interp_case(p, q, t, what=""):
    lab = f"p = {_describe(p)}, q = {_describe(q)}, t = {t:g}"
    return Case((p, q, float(t)), lab + (f" ({what})" if what else ""))


def _grid_case(p, q, ts, what=""):
    ts = np.asarray(ts, dtype=float)
    lab = f"p = {_describe(p)}, q = {_describe(q)}, t = {ts[0]:g}…{ts[-1]:g}"
    return Case((p, q), lab + (f" ({what})" if what else ""),
                data={"t": ts, "rows": [f"t = {t:g}" for t in ts]})


def _grid_call(fn, case):
    p, q = case.args
    ts = case.data["t"]
    return stack_calls(fn, [(p, q, float(t)) for t in ts], (4,),
                       what=[f"t = {t:g}" for t in ts])


def _endpoints(rng):
    p, q = _random_pairs(rng, 3)
    pairs = [(quat.identity(), _qa(Z, 120))] + list(zip(p, q, strict=True))
    return [_interp_case(a, b, t) for a, b in pairs for t in (0.0, 1.0)]


def _equal(rng):
    p = quat.random(shape=2, rng=rng)
    near = quat.mul(p[1], _qa(X, np.degrees(1e-9)))
    return [_interp_case(p[0], p[0], 0.3, "p = q"), _interp_case(p[1], p[1], 0.5, "p = q"),
            _interp_case(p[1], near, 0.7, "1e-9 rad apart"),
            _interp_case(quat.identity(), quat.identity(), 0.5, "p = q"),
            # a fallback to nlerp below a generous threshold (0.1 rad, ...) is off here
            _interp_case(p[0], quat.mul(p[0], _qa((1, 2, 3), 4.0)), 0.25, "4° apart")]


def _shortest(rng):
    p, q = _random_pairs(rng, 3)
    cases = [_grid_case(a, -b, [0.0, 0.5, 1.0], "p·q < 0") for a, b in zip(p, q, strict=True)]
    cases.append(_grid_case(_qa(Z, 10), -_qa(Z, 350), [0.0, 0.5, 1.0], "p·q < 0"))
    r = quat.random(rng=rng)
    cases.append(_grid_case(r, -r, [0.0, 0.5, 1.0], "antipodal q = −p"))
    cases.append(_w_positive_case([0.0, 0.5, 1.0]))
    return cases


def _w_positive_case(ts):
    """170° and −170° about one axis: both have w > 0 but p·q < 0, so a "make w ≥ 0"
    shortcut goes the long way (340°) instead of the short one (20°) through 180°."""
    ax = np.array([1.0, -2.0, 2.0]) / 3.0
    return _grid_case(quat.from_axis_angle(ax, np.radians(170.0)),
                      quat.from_axis_angle(ax, np.radians(-170.0)), ts,
                      "±170°: both w > 0, p·q < 0")


def _general(rng):
    p, q = _random_pairs(rng, 6)
    ts = rng.uniform(0.05, 0.95, size=6)
    cases = [_interp_case(a, b, t) for a, b, t in zip(p, q, ts, strict=True)]
    cases.append(_interp_case(_qa(X, 0), _qa((0, 1, 1), 179.9), 0.25, "near 180°"))
    return cases


def _speed_pairs():
    return [(quat.identity(), _qa(Z, 170)), (_qa(X, 30), _qa((1, 1, 0), 150)),
            (_qa(Y, -40), _qa((1, 0, 1), 100))]


def _speed(rng):
    return [_grid_case(p, q, GRID) for p, q in _speed_pairs()]


def _angular_speed(out, ref, case):
    """Deviation of the rotation angle between successive t from the reference's (rad)."""
    steps = metrics.angle_error(out[1:], out[:-1])
    ref_steps = metrics.angle_error(ref[1:], ref[:-1])
    return np.abs(steps - ref_steps)


_angular_speed.unit = "rad"


def _grid_rotation_angle(out, ref, case):
    return metrics.angle_error(out, ref)


_grid_rotation_angle.unit = "rad"


def _angle_from_p(rec):
    p = rec.case.args[0]
    ts = rec.case.data["t"]
    return (ts, np.degrees(metrics.angle_error(rec.ref, p)),
            np.degrees(metrics.angle_error(rec.out, p)))


def _grid_errors(rec):
    return metrics.angle_error(rec.out, rec.ref)


def _has_grid(rec):
    return "t" in rec.case.data


_interp_picture = pictures.series(
    _angle_from_p, xlabel="t", ylabel="rotation angle from p (°)", usable=_has_grid,
    errors=_grid_errors,
    title="grey: reference · dots: yours, coloured by error (red circle: worst)")


@checker(
    reference=quat.slerp,
    forbid=("animlib.quaternion.slerp", "animlib.quaternion.exp", "animlib.quaternion.log",
            "animlib.curves.SlerpCurve", "animlib.dualquat.sclerp"),
    subtests=[
        SubTest("endpoints t = 0 and t = 1", _endpoints, metrics.rotation_angle, TOL,
                "slerp(p, q, 0) = p and slerp(p, q, 1) = q: the weights are "
                "sin((1 − t)θ)/sin θ and sin(tθ)/sin θ."),
        SubTest("equal and nearly equal quaternions", _equal, metrics.rotation_angle, TOL,
                "When p ≈ q, θ ≈ 0 and sin θ ≈ 0: 0/0 gives NaN. Below a tiny θ (say 1e-6), "
                "fall back to (normalised) linear interpolation; a larger threshold already "
                "changes the answer a few degrees apart."),
        SubTest("shortest path (p·q < 0)", _shortest, _grid_rotation_angle, TOL,
                call=_grid_call,
                hint="q and −q are the same rotation; if p·q < 0, use −q so the arc is the "
                "short one (θ ≤ 90° in 4D), otherwise the rotation goes the long way round."),
        SubTest("general cases (random p, q, t)", _general, metrics.rotation_angle, TOL,
                "Compute θ = arccos(p·q) (clip to [−1, 1]) and return "
                "(sin((1 − t)θ) p + sin(tθ) q) / sin θ."),
        SubTest("unit norm", _general, metrics.unit_norm, TOL_ABS,
                "slerp of unit quaternions is a unit quaternion; check the weights."),
        SubTest("constant angular speed", _speed, _angular_speed, 1e-6,
                call=_grid_call,
                hint="Equal steps in t must rotate by equal angles. Normalised linear "
                "interpolation (nlerp) speeds up in the middle; use the sine weights of slerp."),
    ],
    picture=_interp_picture,
)
def slerp(fn):
    """Check spherical linear interpolation ``fn(p, q, t) -> r``.

    ``fn`` receives unit quaternions ``p``, ``q`` (shape ``(4,)``, ``(w, x, y,
    z)``) and ``t`` (a float in [0, 1]) and returns the unit quaternion ``r``
    (shape ``(4,)``) at fraction ``t`` of the shortest arc from ``p`` to ``q``
    (Shoemake 1985), at constant angular speed; ``−r`` counts as right. Grid
    sub-tests call ``fn`` once per ``t``. Reference:
    :func:`animlib.quaternion.slerp` (``shortest=True``).
    """


def _nlerp_norm(rng):
    pairs = [(quat.identity(), _qa(Z, 120)), (_qa(X, 90), _qa(Y, 90)),
             (_qa((1, 1, 1), 20), _qa((1, -1, 0), 160))]
    return [_interp_case(a, b, t) for a, b in pairs for t in (0.3, 0.5)]


def _nlerp_shortest(rng):
    p, q = _random_pairs(rng, 3)
    cases = [_grid_case(a, -b, [0.0, 0.3, 0.5, 1.0], "p·q < 0") for a, b in zip(p, q, strict=True)]
    r = quat.random(rng=rng)
    cases.append(_grid_case(r, -r, [0.0, 0.5, 1.0], "antipodal q = −p"))
    cases.append(_w_positive_case([0.0, 0.3, 0.5, 1.0]))
    return cases


def _nlerp_grid(rng):
    return [_grid_case(p, q, GRID) for p, q in _speed_pairs()]


@checker(
    reference=quat.nlerp,
    subtests=[
        SubTest("endpoints t = 0 and t = 1", _endpoints, metrics.rotation_angle, TOL,
                "nlerp(p, q, 0) = p and nlerp(p, q, 1) = q."),
        SubTest("equal quaternions", _equal, metrics.rotation_angle, TOL,
                "With p = q the blend is p itself."),
        SubTest("unit norm (normalise the result)", _nlerp_norm, metrics.unit_norm, TOL_ABS,
                "(1 − t) p + t q is shorter than 1 between two different rotations: divide it "
                "by its norm."),
        SubTest("shortest path (p·q < 0)", _nlerp_shortest, _grid_rotation_angle, TOL,
                call=_grid_call,
                hint="If p·q < 0, blend towards −q (the same rotation) so the path is the short "
                "one; for q = −p the plain blend passes through 0 and normalising gives NaN."),
        SubTest("matches nlerp on a t grid", _nlerp_grid, _grid_rotation_angle, TOL,
                call=_grid_call,
                hint="nlerp is normalise((1 − t) p + t q): a straight chord in 4D, normalised "
                "— not slerp's sine weights."),
    ],
    picture=_interp_picture,
)
def nlerp(fn):
    """Check normalised linear interpolation ``fn(p, q, t) -> r``.

    ``fn`` receives unit quaternions ``p``, ``q`` (shape ``(4,)``) and ``t`` (a
    float in [0, 1]) and returns ``normalise((1 − t) p + t q')`` with
    ``q' = ±q`` chosen so that ``p·q' ≥ 0`` (the shortest path), shape ``(4,)``;
    ``−r`` counts as right. Reference: :func:`animlib.quaternion.nlerp`
    (``shortest=True``).
    """
