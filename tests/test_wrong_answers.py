"""Plausible wrong answers every existing checker must reject, and right answers it must pass.

For each checker of :mod:`animlib.check` (except ``smallest_three``, tested with lesson 09):
at least five answers a student might write — sign slips, transposes, the wrong order,
missing normalisation, a shortcut that is right only in the easy cases, degrees for radians,
off-by-one — each must give ``status == "failed"`` with the named sub-test among the failed
ones; and at least two right answers written differently must pass. Every answer is written
for one case at a time, as a student would (the checkers call once per case). Fast: no
pictures are built.
"""
from __future__ import annotations

import numpy as np
import pytest

from animlib import check
from animlib import quaternion as quat

WRONG: list[tuple[str, str, object, str]] = []   # (checker, id, fn, sub-test expected to fail)
RIGHT: list[tuple[str, str, object]] = []


def wrong(checker: str, subtest: str):
    def deco(fn):
        WRONG.append((checker, fn.__name__, fn, subtest))
        return fn
    return deco


def right(checker: str):
    def deco(fn):
        RIGHT.append((checker, fn.__name__, fn))
        return fn
    return deco


def _unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def _ham(p, q):
    w1, x1, y1, z1 = p
    w2, x2, y2, z2 = q
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
                     w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                     w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def _cj(q):
    return np.array([q[0], -q[1], -q[2], -q[3]])


# -- mul ----------------------------------------------------------------------------------

@right("mul")
def mul_components(p, q):
    return _ham(p, q)


@right("mul")
def mul_vector_form(p, q):
    w1, v1, w2, v2 = p[0], p[1:], q[0], q[1:]
    return np.concatenate([[w1 * w2 - v1 @ v2], w1 * v2 + w2 * v1 + np.cross(v1, v2)])


@right("mul")
def mul_matrix_form(p, q):
    w, x, y, z = p
    left = np.array([[w, -x, -y, -z], [x, w, -z, y], [y, z, w, -x], [z, -y, x, w]])
    return left @ q


@wrong("mul", "order: p·q, not q·p")
def mul_swapped_order(p, q):
    return _ham(q, p)


@wrong("mul", "order: p·q, not q·p")
def mul_no_cross(p, q):
    w1, v1, w2, v2 = p[0], p[1:], q[0], q[1:]
    return np.concatenate([[w1 * w2 - v1 @ v2], w1 * v2 + w2 * v1])


@wrong("mul", "same axis: angles add")
def mul_w_sign_slip(p, q):
    w1, v1, w2, v2 = p[0], p[1:], q[0], q[1:]
    return np.concatenate([[w1 * w2 + v1 @ v2], w1 * v2 + w2 * v1 + np.cross(v1, v2)])


@wrong("mul", "non-unit quaternions (do not normalise)")
def mul_normalised(p, q):
    r = _ham(p, q)
    return r / np.linalg.norm(r)


@wrong("mul", "identity: 1·q = q·1 = q")
def mul_componentwise(p, q):
    return p * q


@wrong("mul", "identity: 1·q = q·1 = q")
def mul_missing_w2v1(p, q):
    w1, v1, w2, v2 = p[0], p[1:], q[0], q[1:]
    return np.concatenate([[w1 * w2 - v1 @ v2], w1 * v2 + np.cross(v1, v2)])


# -- conj -----------------------------------------------------------------------------------

@right("conj")
def conj_components(q):
    return np.array([q[0], -q[1], -q[2], -q[3]])


@right("conj")
def conj_mask(q):
    return np.asarray(q) * np.array([1.0, -1.0, -1.0, -1.0])


@wrong("conj", "q* = (w, −x, −y, −z)")
def conj_negate_all(q):
    return -np.asarray(q)


@wrong("conj", "q* = (w, −x, −y, −z)")
def conj_negate_w_only(q):
    return np.array([-q[0], q[1], q[2], q[3]])


@wrong("conj", "q* = (w, −x, −y, −z)")
def conj_true_inverse(q):           # q*/|q|², right only for unit q
    return _cj(q) / np.dot(q, q)


@wrong("conj", "q* = (w, −x, −y, −z)")
def conj_normalised(q):
    return _cj(q) / np.linalg.norm(q)


@wrong("conj", "q·q* is a pure scalar")
def conj_forgets_z(q):
    return np.array([q[0], -q[1], -q[2], q[3]])


@wrong("conj", "q·q* is a pure scalar")
def conj_identity(q):
    return np.asarray(q).copy()


# -- from_axis_angle -------------------------------------------------------------------------

@right("from_axis_angle")
def faa_formula(axis, angle):
    a = _unit(axis)
    return np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * a])


@right("from_axis_angle")
def faa_exp(axis, angle):           # exp of the pure quaternion (0, θ/2 · a)
    v = _unit(axis) * angle / 2
    n = np.linalg.norm(v)
    s = np.sinc(n / np.pi)          # sin(n)/n, also at n = 0
    return np.concatenate([[np.cos(n)], s * v])


@wrong("from_axis_angle", "half angle: w = cos(θ/2)")
def faa_full_angle(axis, angle):
    a = _unit(axis)
    return np.concatenate([[np.cos(angle)], np.sin(angle) * a])


@wrong("from_axis_angle", "half angle: w = cos(θ/2)")
def faa_degrees(axis, angle):       # treats the radians as degrees
    a, h = _unit(axis), np.radians(angle) / 2
    return np.concatenate([[np.cos(h)], np.sin(h) * a])


@wrong("from_axis_angle", "non-unit axis (normalise it)")
def faa_no_normalise(axis, angle):
    a = np.asarray(axis, float)
    return np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * a])


@wrong("from_axis_angle", "angle 0 gives the identity")
def faa_cos_sin_swapped(axis, angle):
    a = _unit(axis)
    return np.concatenate([[np.sin(angle / 2)], np.cos(angle / 2) * a])


@wrong("from_axis_angle", "angle 0 gives the identity")
def faa_w_last(axis, angle):
    a = _unit(axis)
    return np.concatenate([np.sin(angle / 2) * a, [np.cos(angle / 2)]])


@wrong("from_axis_angle", "any angle (negative, 180°, 360°)")
def faa_abs_angle(axis, angle):     # loses the direction of negative angles
    a, h = _unit(axis), abs(angle) / 2
    return np.concatenate([[np.cos(h)], np.sin(h) * a])


# -- rotate -----------------------------------------------------------------------------------

@right("rotate")
def rotate_sandwich(q, v):
    return _ham(_ham(q, np.concatenate([[0.0], v])), _cj(q))[1:]


@right("rotate")
def rotate_cross_form(q, v):
    w, u = q[0], q[1:]
    t = 2 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


# right, but lesson 01 asks for it without quat.to_matrix: refused (test_check_forbid.py)
def rotate_via_matrix(q, v):
    return quat.to_matrix(q) @ v


@wrong("rotate", "90° about x, y, z: v' = q v q*, not q* v q")
def rotate_inverse_sandwich(q, v):
    return _ham(_ham(_cj(q), np.concatenate([[0.0], v])), q)[1:]


@wrong("rotate", "random q and v, zero vector")
def rotate_normalises_v(q, v):
    n = np.linalg.norm(v)
    r = _ham(_ham(q, np.concatenate([[0.0], v])), _cj(q))[1:]
    return r / n if n > 0 else r


@wrong("rotate", "90° about x, y, z")
def rotate_first_order_only(q, v):  # v + 2w u×v: drops the u×(u×v) term
    return v + 2 * q[0] * np.cross(q[1:], v)


@wrong("rotate", "90° about x, y, z")
def rotate_cross_sign(q, v):
    w, u = q[0], q[1:]
    t = 2 * np.cross(v, u)
    return v + w * t + np.cross(u, t)


@wrong("rotate", "90° about x, y, z")
def rotate_left_only(q, v):         # q·(0, v) without the q* on the right
    return _ham(q, np.concatenate([[0.0], v]))[1:]


# -- to_matrix ----------------------------------------------------------------------------------

def _mat(q):
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


@right("to_matrix")
def matrix_formula(q):
    return _mat(q)


@right("to_matrix")
def matrix_columns_rotated_axes(q):
    return np.column_stack([_ham(_ham(q, np.concatenate([[0.0], e])), _cj(q))[1:]
                            for e in np.eye(3)])


@right("to_matrix")
def matrix_homogeneous_diagonal(q):
    w, x, y, z = q
    m = _mat(q)
    m[0, 0], m[1, 1], m[2, 2] = (w * w + x * x - y * y - z * z, w * w - x * x + y * y - z * z,
                                 w * w - x * x - y * y + z * z)
    return m


@wrong("to_matrix", "M v = q v q*")
def matrix_transposed(q):
    return _mat(q).T


@wrong("to_matrix", "orthonormal, det = +1")
def matrix_missing_factor_2(q):
    w, x, y, z = q
    return np.array([[1 - (y * y + z * z), x * y - w * z, x * z + w * y],
                     [x * y + w * z, 1 - (x * x + z * z), y * z - w * x],
                     [x * z - w * y, y * z + w * x, 1 - (x * x + y * y)]])


@wrong("to_matrix", "identity (and −identity) give I")
def matrix_w_last(q):
    return _mat(np.array([q[3], q[0], q[1], q[2]]))


@wrong("to_matrix", "orthonormal, det = +1")
def matrix_one_sign_slip(q):
    m = _mat(q)
    w, x, y, z = q
    m[1, 2] = 2 * (y * z + w * x)
    return m


@wrong("to_matrix", "orthonormal, det = +1")
def matrix_diagonal_mixed_up(q):
    w, x, y, z = q
    m = _mat(q)
    m[0, 0] = 1 - 2 * (x * x + y * y)
    m[2, 2] = 1 - 2 * (y * y + z * z)
    return m


# -- from_matrix -------------------------------------------------------------------------------

@right("from_matrix")
def fm_shepperd(m):
    tr = np.trace(m)
    cand = [1 + tr, 1 + m[0, 0] - m[1, 1] - m[2, 2], 1 - m[0, 0] + m[1, 1] - m[2, 2],
            1 - m[0, 0] - m[1, 1] + m[2, 2]]
    k = int(np.argmax(cand))
    s = 2 * np.sqrt(cand[k])
    if k == 0:
        q = [s / 4, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    elif k == 1:
        q = [(m[2, 1] - m[1, 2]) / s, s / 4, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s]
    elif k == 2:
        q = [(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, s / 4, (m[1, 2] + m[2, 1]) / s]
    else:
        q = [(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, s / 4]
    return np.array(q)


@right("from_matrix")
def fm_eigenvector(m):              # Bar-Itzhack: the top eigenvector of a symmetric 4×4
    (a, b, c), (d, e, f), (g, h, i) = m
    k = np.array([[a + e + i, h - f, c - g, d - b],
                  [h - f, a - e - i, b + d, c + g],
                  [c - g, b + d, e - a - i, f + h],
                  [d - b, c + g, f + h, i - a - e]]) / 3
    vals, vecs = np.linalg.eigh(k)
    return vecs[:, -1]


@wrong("from_matrix", "180° and near 180°")
def fm_trace_only(m):
    w = np.sqrt(max(1 + np.trace(m), 0.0)) / 2
    return np.array([w, (m[2, 1] - m[1, 2]) / (4 * w), (m[0, 2] - m[2, 0]) / (4 * w),
                     (m[1, 0] - m[0, 1]) / (4 * w)])


@wrong("from_matrix", "180° and near 180°")
def fm_copysign(m):                 # signs from the antisymmetric part: lost at 180°
    w = np.sqrt(max(0.0, 1 + m[0, 0] + m[1, 1] + m[2, 2])) / 2
    x = np.sqrt(max(0.0, 1 + m[0, 0] - m[1, 1] - m[2, 2])) / 2
    y = np.sqrt(max(0.0, 1 - m[0, 0] + m[1, 1] - m[2, 2])) / 2
    z = np.sqrt(max(0.0, 1 - m[0, 0] - m[1, 1] + m[2, 2])) / 2
    return np.array([w, np.copysign(x, m[2, 1] - m[1, 2]), np.copysign(y, m[0, 2] - m[2, 0]),
                     np.copysign(z, m[1, 0] - m[0, 1])])


@wrong("from_matrix", "general rotations")
def fm_transposed_indices(m):
    return fm_shepperd(m.T)


@wrong("from_matrix", "general rotations")
def fm_missing_half(m):
    w = np.sqrt(1 + np.trace(m))
    return np.array([w, (m[2, 1] - m[1, 2]) / (4 * w), (m[0, 2] - m[2, 0]) / (4 * w),
                     (m[1, 0] - m[0, 1]) / (4 * w)])


@wrong("from_matrix", "identity gives (1, 0, 0, 0)")
def fm_w_last(m):
    q = fm_shepperd(m)
    return np.array([q[1], q[2], q[3], q[0]])


# -- slerp --------------------------------------------------------------------------------

def _slerp(p, q, t, shortest=True, guard=True):
    if shortest and np.dot(p, q) < 0:
        q = -q
    th = np.arccos(np.clip(np.dot(p, q), -1.0, 1.0))
    if guard and th < 1e-8:
        r = (1 - t) * p + t * q
        return r / np.linalg.norm(r)
    return (np.sin((1 - t) * th) * p + np.sin(t * th) * q) / np.sin(th)


def _nlerp(p, q, t):
    if np.dot(p, q) < 0:
        q = -q
    r = (1 - t) * p + t * q
    return r / np.linalg.norm(r)


@right("slerp")
def slerp_sines(p, q, t):
    return _slerp(p, q, t)


@right("slerp")
def slerp_exp_log(p, q, t):         # p (p* q)^t
    d = _ham(_cj(p), q)
    if d[0] < 0:
        d = -d
    v = d[1:]
    s = np.linalg.norm(v)
    half = np.arctan2(s, d[0]) * t
    power = np.concatenate([[np.cos(half)], np.sin(half) * v / s]) if s > 1e-12 else \
        np.array([1.0, 0, 0, 0])
    return _ham(p, power)


@right("slerp")
def slerp_geometric(p, q, t):       # rotate p towards q in their plane
    if np.dot(p, q) < 0:
        q = -q
    c = np.clip(np.dot(p, q), -1.0, 1.0)
    perp = q - c * p
    n = np.linalg.norm(perp)
    if n < 1e-12:
        return p.copy()
    th = np.arccos(c)
    return np.cos(t * th) * p + np.sin(t * th) * perp / n


@wrong("slerp", "shortest path (p·q < 0)")
def slerp_no_shortest(p, q, t):
    return _slerp(p, q, t, shortest=False)


@wrong("slerp", "shortest path (p·q < 0)")
def slerp_w_positive(p, q, t):      # a "canonical w ≥ 0" shortcut instead of the p·q test
    p = p if p[0] >= 0 else -p
    q = q if q[0] >= 0 else -q
    return _slerp(p, q, t, shortest=False)


@wrong("slerp", "equal and nearly equal quaternions")
def slerp_no_guard(p, q, t):
    return _slerp(p, q, t, guard=False)


@wrong("slerp", "equal and nearly equal quaternions")
def slerp_generous_guard(p, q, t):  # falls back to nlerp below 0.2 rad, not only near 0
    if np.dot(p, q) < 0:
        q = -q
    th = np.arccos(np.clip(np.dot(p, q), -1.0, 1.0))
    if th < 0.2:
        return _nlerp(p, q, t)
    return (np.sin((1 - t) * th) * p + np.sin(t * th) * q) / np.sin(th)


@wrong("slerp", "constant angular speed")
def slerp_is_nlerp(p, q, t):
    return _nlerp(p, q, t)


@wrong("slerp", "endpoints t = 0 and t = 1")
def slerp_weights_swapped(p, q, t):
    return _slerp(p, q, 1 - t)


@wrong("slerp", "general cases")
def slerp_rotation_angle(p, q, t):  # θ = 2·arccos(p·q), the 3D angle instead of the 4D one
    if np.dot(p, q) < 0:
        q = -q
    th = 2 * np.arccos(np.clip(np.dot(p, q), -1.0, 1.0))
    if th < 1e-8:
        return p.copy()
    r = np.sin((1 - t) * th) * p + np.sin(t * th) * q
    return r / np.linalg.norm(r)


# -- nlerp ---------------------------------------------------------------------------------

@right("nlerp")
def nlerp_flip_q(p, q, t):
    return _nlerp(p, q, t)


@right("nlerp")
def nlerp_flip_p(p, q, t):          # flipping p instead of q is the same rotation
    if np.dot(p, q) < 0:
        p = -p
    r = (1 - t) * p + t * q
    return r / np.linalg.norm(r)


@right("nlerp")
def nlerp_sign_factor(p, q, t):
    r = (1 - t) * p + t * np.sign(np.dot(p, q) + 1e-300) * q
    return r / np.sqrt(r @ r)


@wrong("nlerp", "unit norm")
def nlerp_no_normalise(p, q, t):
    if np.dot(p, q) < 0:
        q = -q
    return (1 - t) * p + t * q


@wrong("nlerp", "shortest path (p·q < 0)")
def nlerp_no_shortest(p, q, t):
    r = (1 - t) * p + t * q
    n = np.linalg.norm(r)
    return r / n if n > 0 else p


@wrong("nlerp", "shortest path (p·q < 0)")
def nlerp_test_inverted(p, q, t):
    if np.dot(p, q) > 0:
        q = -q
    r = (1 - t) * p + t * q
    return r / np.linalg.norm(r)


@wrong("nlerp", "shortest path (p·q < 0)")
def nlerp_w_positive(p, q, t):      # a "canonical w ≥ 0" shortcut instead of the p·q test
    p = p if p[0] >= 0 else -p
    q = q if q[0] >= 0 else -q
    r = (1 - t) * p + t * q
    return r / np.linalg.norm(r)


@wrong("nlerp", "matches nlerp on a t grid")
def nlerp_is_slerp(p, q, t):
    return _slerp(p, q, t)


@wrong("nlerp", "endpoints t = 0 and t = 1")
def nlerp_weights_swapped(p, q, t):
    return _nlerp(p, q, 1 - t)


# -- matrix_2d -------------------------------------------------------------------------------

@right("matrix_2d")
def m2_formula(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s], [s, c]])


@right("matrix_2d")
def m2_complex(a):
    z = np.exp(1j * a)
    return np.array([[z.real, -z.imag], [z.imag, z.real]])


@wrong("matrix_2d", "counter-clockwise")
def m2_transposed(a):
    return m2_formula(a).T


@wrong("matrix_2d", "counter-clockwise")
def m2_degrees(a):
    return m2_formula(np.radians(a))


@wrong("matrix_2d", "orthonormal, det = +1")
def m2_sign_slip(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, s], [s, c]])


@wrong("matrix_2d", "angle 0 (and 360°) gives I")
def m2_cos_sin_swapped(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[s, -c], [c, s]])


@wrong("matrix_2d", "counter-clockwise")
def m2_abs_angle(a):
    return m2_formula(abs(a))


# -- matrix_3d --------------------------------------------------------------------------------

def _k(a):
    x, y, z = a
    return np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])


@right("matrix_3d")
def m3_rodrigues(axis, angle):
    k = _k(_unit(axis))
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


@right("matrix_3d")
def m3_outer(axis, angle):
    a = _unit(axis)
    return (np.cos(angle) * np.eye(3) + np.sin(angle) * _k(a)
            + (1 - np.cos(angle)) * np.outer(a, a))


@right("matrix_3d")
def m3_via_quaternion(axis, angle):
    a = _unit(axis)
    return _mat(np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * a]))


@wrong("matrix_3d", "90° about x, y, z")
def m3_k_transposed(axis, angle):
    k = _k(_unit(axis)).T
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


@wrong("matrix_3d", "non-unit axis")
def m3_no_normalise(axis, angle):
    k = _k(np.asarray(axis, float))
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


@wrong("matrix_3d", "any axis and angle")
def m3_missing_k2(axis, angle):
    k = _k(_unit(axis))
    return np.eye(3) + np.sin(angle) * k


@wrong("matrix_3d", "90° about x, y, z")
def m3_one_plus_cos(axis, angle):
    k = _k(_unit(axis))
    return np.eye(3) + np.sin(angle) * k + (1 + np.cos(angle)) * k @ k


@wrong("matrix_3d", "90° about x, y, z")
def m3_degrees(axis, angle):
    return m3_rodrigues(axis, np.radians(angle))


@wrong("matrix_3d", "any axis and angle")
def m3_half_angle(axis, angle):     # the quaternion's θ/2 carried into the matrix formula
    return m3_rodrigues(axis, angle / 2)


# -- hermite_basis ---------------------------------------------------------------------------

@right("hermite_basis")
def hb_polynomials(t):
    return np.array([2 * t**3 - 3 * t**2 + 1, -2 * t**3 + 3 * t**2, t**3 - 2 * t**2 + t,
                     t**3 - t**2])


@right("hermite_basis")
def hb_matrix(t):
    m = np.array([[2, -2, 1, 1], [-3, 3, -2, -1], [0, 0, 1, 0], [1, 0, 0, 0]], float)
    return np.array([t**3, t**2, t, 1.0]) @ m


@wrong("hermite_basis", "F2, F3")
def hb_f3_sign(t):
    return np.array([2 * t**3 - 3 * t**2 + 1, -2 * t**3 + 3 * t**2, t**3 - 2 * t**2 + t,
                     -(t**3) + t**2])


@wrong("hermite_basis", "F2, F3")
def hb_tangents_swapped(t):
    return np.array([2 * t**3 - 3 * t**2 + 1, -2 * t**3 + 3 * t**2, t**3 - t**2,
                     t**3 - 2 * t**2 + t])


@wrong("hermite_basis", "ends")
def hb_points_swapped(t):
    return np.array([-2 * t**3 + 3 * t**2, 2 * t**3 - 3 * t**2 + 1, t**3 - 2 * t**2 + t,
                     t**3 - t**2])


@wrong("hermite_basis", "F0, F1")
def hb_linear_shortcut(t):          # right at both ends only
    return np.array([1 - t, t, 0.0, 0.0])


@wrong("hermite_basis", "F2, F3")
def hb_f2_typo(t):
    return np.array([2 * t**3 - 3 * t**2 + 1, -2 * t**3 + 3 * t**2, t**3 - t**2 + t,
                     t**3 - t**2])


@wrong("hermite_basis", "F0, F1")
def hb_smoothstep_f0(t):            # F0 = 1 − t², right at the ends only
    return np.array([1 - t**2, -2 * t**3 + 3 * t**2, t**3 - 2 * t**2 + t, t**3 - t**2])


# -- kb_tangents ----------------------------------------------------------------------------

def _kb(a, p, b, T, C, B):
    back, fwd = p - a, b - p
    out = (1 - T) * ((1 + B) * (1 + C) * back + (1 - B) * (1 - C) * fwd) / 2
    inc = (1 - T) * ((1 + B) * (1 - C) * back + (1 - B) * (1 + C) * fwd) / 2
    return np.stack([out, inc])


@right("kb_tangents")
def kb_formula(a, p, b, T, C, B):
    return _kb(a, p, b, T, C, B)


@right("kb_tangents")
def kb_weights(a, p, b, T, C, B):   # the same as weights of the three points
    w = (1 - T) / 2
    out_back, out_fwd = w * (1 + B) * (1 + C), w * (1 - B) * (1 - C)
    in_back, in_fwd = w * (1 + B) * (1 - C), w * (1 - B) * (1 + C)
    return np.array([-out_back * a + (out_back - out_fwd) * p + out_fwd * b,
                     -in_back * a + (in_back - in_fwd) * p + in_fwd * b])


@wrong("kb_tangents", "continuity: incoming ≠ outgoing")
def kb_rows_swapped(a, p, b, T, C, B):
    return _kb(a, p, b, T, C, B)[::-1]


@wrong("kb_tangents", "bias weights the chord before or after")
def kb_bias_sign(a, p, b, T, C, B):
    return _kb(a, p, b, T, C, -B)


@wrong("kb_tangents", "tension scales")
def kb_tension_plus(a, p, b, T, C, B):
    return _kb(a, p, b, T, C, B) * (1 + T) / (1 - T) if T != 1 else _kb(a, p, b, -T, C, B)


@wrong("kb_tangents", "continuity: incoming ≠ outgoing")
def kb_same_both_rows(a, p, b, T, C, B):
    out = _kb(a, p, b, T, C, B)[0]
    return np.stack([out, out])


@wrong("kb_tangents", "tension scales")
def kb_catmull_rom_only(a, p, b, T, C, B):
    d = (b - a) / 2
    return np.stack([d, d])


@wrong("kb_tangents", "T = C = B = 0: Catmull-Rom")
def kb_no_half(a, p, b, T, C, B):
    return 2 * _kb(a, p, b, T, C, B)


@wrong("kb_tangents", "all three together")
def kb_continuity_swapped_in_outgoing(a, p, b, T, C, B):
    back, fwd = p - a, b - p
    out = (1 - T) * ((1 + B) * (1 - C) * back + (1 - B) * (1 + C) * fwd) / 2
    inc = (1 - T) * ((1 + B) * (1 - C) * back + (1 - B) * (1 + C) * fwd) / 2
    return np.stack([out, inc])


# -- equal_arc_length --------------------------------------------------------------------------

def _arc_table(curve, m):
    g = curve.grid
    t = np.linspace(g[0], g[-1], m)
    pts = curve.evaluate(t)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    return t, s


@right("equal_arc_length")
def arc_chord_table(curve, n):
    t, s = _arc_table(curve, 20001)
    return curve.evaluate(np.interp(np.linspace(0, s[-1], n), s, t))


@right("equal_arc_length")
def arc_speed_integral_newton(curve, n):   # s(t) by the trapezoid rule on |Q'|, then Newton
    g = curve.grid
    t = np.linspace(g[0], g[-1], 4001)
    speed = np.linalg.norm(curve.evaluate(t, 1), axis=1)
    s = np.concatenate([[0.0], np.cumsum((speed[1:] + speed[:-1]) / 2 * np.diff(t))])
    out = []
    for target in np.linspace(0, s[-1], n):
        u = float(np.interp(target, s, t))
        for _ in range(3):
            sp = np.linalg.norm(curve.evaluate(np.array([u]), 1)[0])
            u = float(np.clip(u - (np.interp(u, t, s) - target) / max(sp, 1e-12), g[0], g[-1]))
        out.append(curve.evaluate(np.array([u]))[0])
    return np.array(out)


@wrong("equal_arc_length", "equal arc length, not equal t")
def arc_equal_t(curve, n):
    g = curve.grid
    return curve.evaluate(np.linspace(g[0], g[-1], n))


@wrong("equal_arc_length", "ends and a middle point")
def arc_off_by_one(curve, n):       # k·L/n: the last point stops short of the end
    t, s = _arc_table(curve, 20001)
    return curve.evaluate(np.interp(np.arange(n) * s[-1] / n, s, t))


@wrong("equal_arc_length", "equal arc length, not equal t")
def arc_coarse_table(curve, n):
    t, s = _arc_table(curve, 4 * len(curve.grid))
    return curve.evaluate(np.interp(np.linspace(0, s[-1], n), s, t))


@wrong("equal_arc_length", "equal arc length, not equal t")
def arc_along_key_polygon(curve, n):    # equal steps along the key polygon, not the curve
    g = curve.grid
    keys = curve.evaluate(g)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(keys, axis=0), axis=1))])
    return curve.evaluate(np.interp(np.linspace(0, s[-1], n), s, g))


@wrong("equal_arc_length", "ends and a middle point")
def arc_unit_interval(curve, n):    # assumes t runs over [0, 1]
    t = np.linspace(0, 1, 20001)
    pts = curve.evaluate(np.clip(t, curve.grid[0], curve.grid[-1]))
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    return curve.evaluate(np.clip(np.interp(np.linspace(0, s[-1], n), s, t), curve.grid[0],
                                  curve.grid[-1]))


# -- chain_fk ------------------------------------------------------------------------------------

@right("chain_fk")
def chain_cumsum(angles, lengths):
    th = np.cumsum(angles)
    steps = lengths[:, None] * np.column_stack([np.cos(th), np.sin(th)])
    return np.vstack([np.zeros(2), np.cumsum(steps, axis=0)])


@right("chain_fk")
def chain_matrices(angles, lengths):
    m = np.eye(3)
    out = [m[:2, 2].copy()]
    for a, length in zip(angles, lengths, strict=True):
        c, s = np.cos(a), np.sin(a)
        m = m @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ np.array(
            [[1, 0, length], [0, 1, 0], [0, 0, 1]])
        out.append(m[:2, 2].copy())
    return np.array(out)


@wrong("chain_fk", "a joint's rotation moves all its descendants")
def chain_absolute_angles(angles, lengths):
    steps = lengths[:, None] * np.column_stack([np.cos(angles), np.sin(angles)])
    return np.vstack([np.zeros(2), np.cumsum(steps, axis=0)])


@wrong("chain_fk", "a joint's rotation moves all its descendants")
def chain_angles_shifted(angles, lengths):  # θ_k = a_0 + … + a_{k−1}: one joint late
    th = np.concatenate([[0.0], np.cumsum(angles)[:-1]])
    steps = lengths[:, None] * np.column_stack([np.cos(th), np.sin(th)])
    return np.vstack([np.zeros(2), np.cumsum(steps, axis=0)])


@wrong("chain_fk", "a joint's rotation moves all its descendants")
def chain_clockwise(angles, lengths):
    th = np.cumsum(angles)
    steps = lengths[:, None] * np.column_stack([np.cos(th), -np.sin(th)])
    return np.vstack([np.zeros(2), np.cumsum(steps, axis=0)])


@wrong("chain_fk", "a joint's rotation moves all its descendants")
def chain_degrees(angles, lengths):
    return chain_cumsum(np.radians(angles), lengths)


@wrong("chain_fk", "straight chain")
def chain_xy_swapped(angles, lengths):
    return chain_cumsum(angles, lengths)[:, ::-1]


@wrong("chain_fk", "straight chain")
def chain_no_root_row(angles, lengths):
    return chain_cumsum(angles, lengths)[1:]


# -- forward_kinematics ------------------------------------------------------------------------

@right("forward_kinematics")
def fk_loop(parents, local):
    model = np.empty_like(local)
    for j, p in enumerate(parents):
        model[j] = local[j] if p < 0 else model[p] @ local[j]
    return model


@right("forward_kinematics")
def fk_recursive(parents, local):
    def model(j):
        return local[j] if parents[j] < 0 else model(parents[j]) @ local[j]
    return np.array([model(j) for j in range(len(parents))])


@wrong("forward_kinematics", "order: model(parent) @ local")
def fk_wrong_order(parents, local):
    model = np.empty_like(local)
    for j, p in enumerate(parents):
        model[j] = local[j] if p < 0 else local[j] @ model[p]
    return model


@wrong("forward_kinematics", "a branching tree")
def fk_previous_joint(parents, local):      # j − 1 instead of parents[j]
    model = np.empty_like(local)
    for j in range(len(parents)):
        model[j] = local[j] if j == 0 else model[j - 1] @ local[j]
    return model


@wrong("forward_kinematics", "a chain: transforms accumulate")
def fk_local_only(parents, local):
    return local.copy()


@wrong("forward_kinematics", "a chain: transforms accumulate")
def fk_root_times_local(parents, local):    # only one level deep
    return np.array([local[0] if p < 0 else local[0] @ local[j]
                     for j, p in enumerate(parents)])


@wrong("forward_kinematics", "order: model(parent) @ local")
def fk_transposed(parents, local):          # row-vector convention
    return np.array([m.T for m in fk_loop(parents, np.transpose(local, (0, 2, 1)))])


@wrong("forward_kinematics", "a chain: transforms accumulate")
def fk_translations_only(parents, local):   # adds offsets, forgets the parent's rotation
    model = np.empty_like(local)
    for j, p in enumerate(parents):
        model[j] = local[j].copy()
        if p >= 0:
            model[j][:3, 3] += model[p][:3, 3]
    return model


# -- sample_linear ------------------------------------------------------------------------------

@right("sample_linear")
def sample_searchsorted(times, values, t):
    if t <= times[0]:
        return values[0].copy()
    if t >= times[-1]:
        return values[-1].copy()
    i = int(np.searchsorted(times, t, side="right")) - 1
    u = (t - times[i]) / (times[i + 1] - times[i])
    return (1 - u) * values[i] + u * values[i + 1]


@right("sample_linear")
def sample_interp(times, values, t):
    return np.array([np.interp(t, times, values[:, d]) for d in range(values.shape[1])])


@wrong("sample_linear", "between keys")
def sample_even_spacing(times, values, t):     # u from an evenly spaced grid
    k = len(times) - 1
    x = np.clip((t - times[0]) / (times[-1] - times[0]) * k, 0, k)
    i = min(int(x), k - 1)
    u = x - i
    return (1 - u) * values[i] + u * values[i + 1]


@wrong("sample_linear", "outside the keys the end values are held")
def sample_extrapolates(times, values, t):
    i = int(np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2))
    u = (t - times[i]) / (times[i + 1] - times[i])
    return (1 - u) * values[i] + u * values[i + 1]


@wrong("sample_linear", "between keys")
def sample_nearest_key(times, values, t):
    return values[int(np.argmin(np.abs(times - t)))].copy()


@wrong("sample_linear", "between keys")
def sample_previous_key(times, values, t):     # a step, not a line
    i = int(np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 1))
    return values[i].copy()


@wrong("sample_linear", "between keys")
def sample_whole_span(times, values, t):   # divides by the whole span, not the segment's
    if t <= times[0]:
        return values[0].copy()
    if t >= times[-1]:
        return values[-1].copy()
    i = int(np.searchsorted(times, t, side="right")) - 1
    u = (t - times[i]) / (times[-1] - times[0])
    return (1 - u) * values[i] + u * values[i + 1]


@wrong("sample_linear", "between keys")
def sample_u_reversed(times, values, t):
    if t <= times[0]:
        return values[0].copy()
    if t >= times[-1]:
        return values[-1].copy()
    i = int(np.searchsorted(times, t, side="right")) - 1
    u = (t - times[i]) / (times[i + 1] - times[i])
    return u * values[i] + (1 - u) * values[i + 1]


# -- lerp_pose ----------------------------------------------------------------------------------

def _pose_lerp(a, b, t, shortest=True, normalise=True, rot=None):
    from animlib.skeleton import Pose

    qa, qb = a.rotation, b.rotation
    if shortest:
        qb = np.where(np.sum(qa * qb, axis=-1, keepdims=True) < 0, -qb, qb)
    q = (1 - t) * qa + t * qb if rot is None else rot(qa, qb, t)
    if normalise:
        q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return Pose((1 - t) * a.scale + t * b.scale, q,
                (1 - t) * a.translation + t * b.translation)


@right("lerp_pose")
def lerp_pose_vectorised(a, b, t):
    return _pose_lerp(a, b, t)


@right("lerp_pose")
def lerp_pose_per_joint_tuple(a, b, t):
    q = np.array([_nlerp(qa, qb, t) for qa, qb in zip(a.rotation, b.rotation, strict=True)])
    return (a.scale + t * (b.scale - a.scale), q,
            a.translation + t * (b.translation - a.translation))


@wrong("lerp_pose", "LERP of scale and translation, NLERP of rotations")
def lerp_pose_no_normalise(a, b, t):
    return _pose_lerp(a, b, t, normalise=False)


@wrong("lerp_pose", "shortest path")
def lerp_pose_no_shortest(a, b, t):
    return _pose_lerp(a, b, t, shortest=False)


@wrong("lerp_pose", "shortest path")
def lerp_pose_w_positive(a, b, t):      # "canonical w ≥ 0" instead of the dot-product test
    from animlib.skeleton import Pose

    def canon(q):
        return np.where(q[:, :1] < 0, -q, q)
    return _pose_lerp(Pose(a.scale, canon(a.rotation), a.translation),
                      Pose(b.scale, canon(b.rotation), b.translation), t, shortest=False)


@wrong("lerp_pose", "LERP of scale and translation, NLERP of rotations")
def lerp_pose_slerp(a, b, t):
    return _pose_lerp(a, b, t, rot=lambda qa, qb, t: np.array(
        [_slerp(x, y, t) for x, y in zip(qa, qb, strict=True)]))


@wrong("lerp_pose", "t = 0 and t = 1 give the poses back")
def lerp_pose_t_swapped(a, b, t):
    return _pose_lerp(a, b, 1 - t)


@wrong("lerp_pose", "random poses")
def lerp_pose_geometric_scale(a, b, t):
    p = _pose_lerp(a, b, t)
    return (a.scale ** (1 - t) * b.scale ** t, p.rotation, p.translation)


# -- difference_pose --------------------------------------------------------------------------

def _qmul(a, b):
    return quat.mul(np.asarray(a, float), np.asarray(b, float))


@right("difference_pose")
def diff_conj(pose, reference):
    return (pose.scale / reference.scale, _qmul(quat.conj(reference.rotation), pose.rotation),
            pose.translation - reference.translation)


@right("difference_pose")
def diff_per_joint_inverse(pose, reference):
    from animlib.skeleton import Pose

    q = np.array([_ham(_cj(r) / (r @ r), p)
                  for p, r in zip(pose.rotation, reference.rotation, strict=True)])
    return Pose(pose.scale * (1 / reference.scale), q, pose.translation - reference.translation)


@wrong("difference_pose", "rotation: r⁻¹ · q")
def diff_right_inverse(pose, reference):
    return (pose.scale / reference.scale, _qmul(pose.rotation, quat.conj(reference.rotation)),
            pose.translation - reference.translation)


@wrong("difference_pose", "rotation: r⁻¹ · q")
def diff_backwards(pose, reference):        # q⁻¹·r: the difference the other way
    return (pose.scale / reference.scale, _qmul(quat.conj(pose.rotation), reference.rotation),
            pose.translation - reference.translation)


@wrong("difference_pose", "scale divides, translation subtracts")
def diff_scale_subtracts(pose, reference):
    return (pose.scale - reference.scale + 1.0,
            _qmul(quat.conj(reference.rotation), pose.rotation),
            pose.translation - reference.translation)


@wrong("difference_pose", "scale divides, translation subtracts")
def diff_translation_backwards(pose, reference):
    return (pose.scale / reference.scale, _qmul(quat.conj(reference.rotation), pose.rotation),
            reference.translation - pose.translation)


@wrong("difference_pose", "rotation: r⁻¹ · q")
def diff_no_inverse(pose, reference):       # r·q: forgot to invert the reference
    return (pose.scale / reference.scale, _qmul(reference.rotation, pose.rotation),
            pose.translation - reference.translation)


@wrong("difference_pose", "scale divides, translation subtracts")
def diff_keeps_scale(pose, reference):
    return (pose.scale.copy(), _qmul(quat.conj(reference.rotation), pose.rotation),
            pose.translation - reference.translation)


# -- two_bone_2d -------------------------------------------------------------------------------

@right("two_bone_2d")
def tb_law_of_cosines(l1, l2, target):
    d = np.hypot(*target)
    c2 = np.clip((d * d - l1 * l1 - l2 * l2) / (2 * l1 * l2), -1, 1)
    t2 = np.arccos(c2)
    t1 = np.arctan2(target[1], target[0]) - np.arctan2(l2 * np.sin(t2), l1 + l2 * np.cos(t2))
    return np.array([t1, t2])


@right("two_bone_2d")
def tb_triangle_angles(l1, l2, target):     # the interior angles of the triangle
    d = np.hypot(*target)
    d = min(max(d, abs(l1 - l2)), l1 + l2)
    elbow = np.arccos(np.clip((l1 * l1 + l2 * l2 - d * d) / (2 * l1 * l2), -1, 1))
    root = np.arccos(np.clip((l1 * l1 + d * d - l2 * l2) / (2 * l1 * d), -1, 1)) if d > 0 else 0
    return np.array([np.arctan2(target[1], target[0]) - root, np.pi - elbow])


@wrong("two_bone_2d", "reaches reachable targets")
def tb_interior_angle(l1, l2, target):      # the triangle's angle, not the bend
    d = np.hypot(*target)
    t2 = np.arccos(np.clip((l1 * l1 + l2 * l2 - d * d) / (2 * l1 * l2), -1, 1))
    t1 = np.arctan2(target[1], target[0]) - np.arctan2(l2 * np.sin(t2), l1 + l2 * np.cos(t2))
    return np.array([t1, t2])


@wrong("two_bone_2d", "reaches reachable targets")
def tb_aim_only(l1, l2, target):            # the upper arm points at the target
    d = np.hypot(*target)
    t2 = np.arccos(np.clip((d * d - l1 * l1 - l2 * l2) / (2 * l1 * l2), -1, 1))
    return np.array([np.arctan2(target[1], target[0]), t2])


@wrong("two_bone_2d", "reaches reachable targets")
def tb_offset_sign(l1, l2, target):
    d = np.hypot(*target)
    t2 = np.arccos(np.clip((d * d - l1 * l1 - l2 * l2) / (2 * l1 * l2), -1, 1))
    t1 = np.arctan2(target[1], target[0]) + np.arctan2(l2 * np.sin(t2), l1 + l2 * np.cos(t2))
    return np.array([t1, t2])


@wrong("two_bone_2d", "elbow limit 0 ≤ θ2 ≤ π")
def tb_elbow_other_way(l1, l2, target):     # reaches, but bends the elbow backwards
    a = tb_law_of_cosines(l1, l2, target)
    t1 = np.arctan2(target[1], target[0]) + (np.arctan2(target[1], target[0]) - a[0])
    return np.array([t1, -a[1]])


@wrong("two_bone_2d", "out of reach: stretched towards the target")
def tb_no_clip(l1, l2, target):             # NaN past full reach
    d = np.hypot(*target)
    t2 = np.arccos((d * d - l1 * l1 - l2 * l2) / (2 * l1 * l2))
    t1 = np.arctan2(target[1], target[0]) - np.arctan2(l2 * np.sin(t2), l1 + l2 * np.cos(t2))
    return np.array([t1, t2])


@wrong("two_bone_2d", "too close: folded towards the target")
def tb_clip_upper_only(l1, l2, target):
    d = np.hypot(*target)
    c2 = min((d * d - l1 * l1 - l2 * l2) / (2 * l1 * l2), 1.0)
    t2 = np.arccos(c2) if c2 >= -1 else 0.0
    t1 = np.arctan2(target[1], target[0]) - np.arctan2(l2 * np.sin(t2), l1 + l2 * np.cos(t2))
    return np.array([t1, t2])


# -- ccd_update ----------------------------------------------------------------------------------

def _ccd_turn(pivot, axis, effector, target):
    a = _unit(axis)
    u, w = effector - pivot, target - pivot
    u, w = u - (u @ a) * a, w - (w @ a) * a
    return np.arctan2(a @ np.cross(u, w), u @ w)


@right("ccd_update")
def ccd_projected_atan2(pivot, axis, effector, target, angle, lower, upper):
    return float(np.clip(angle + _ccd_turn(pivot, axis, effector, target), lower, upper))


@right("ccd_update")
def ccd_normalised_vectors(pivot, axis, effector, target, angle, lower, upper):
    a = _unit(axis)
    u, w = effector - pivot, target - pivot
    u, w = np.cross(a, np.cross(u, a)), np.cross(a, np.cross(w, a))   # the parts ⊥ a
    nu, nw = np.linalg.norm(u), np.linalg.norm(w)
    if nu < 1e-12 or nw < 1e-12:
        return float(np.clip(angle, lower, upper))
    u, w = u / nu, w / nw
    turn = np.arctan2(np.dot(np.cross(u, w), a), np.dot(u, w))
    return float(min(max(angle + turn, lower), upper))


@wrong("ccd_update", "best angle inside the limits")
def ccd_clamps_the_turn(pivot, axis, effector, target, angle, lower, upper):
    return angle + float(np.clip(_ccd_turn(pivot, axis, effector, target), lower, upper))


@wrong("ccd_update", "stays within the joint limits")
def ccd_no_limits(pivot, axis, effector, target, angle, lower, upper):
    return angle + _ccd_turn(pivot, axis, effector, target)


@wrong("ccd_update", "turns the effector towards the target")
def ccd_turn_sign(pivot, axis, effector, target, angle, lower, upper):
    return float(np.clip(angle - _ccd_turn(pivot, axis, effector, target), lower, upper))


@wrong("ccd_update", "turns the effector towards the target")
def ccd_not_projected(pivot, axis, effector, target, angle, lower, upper):
    a = _unit(axis)
    u, w = effector - pivot, target - pivot
    c = np.clip(u @ w / (np.linalg.norm(u) * np.linalg.norm(w)), -1, 1)
    turn = np.arccos(c) * np.sign(a @ np.cross(u, w))
    return float(np.clip(angle + turn, lower, upper))


@wrong("ccd_update", "turns the effector towards the target")
def ccd_forgets_pivot(pivot, axis, effector, target, angle, lower, upper):
    return float(np.clip(angle + _ccd_turn(np.zeros(3), axis, effector, target), lower, upper))


@wrong("ccd_update", "degenerate: on the axis, aligned, 180°")
def ccd_divides_by_length(pivot, axis, effector, target, angle, lower, upper):
    a = _unit(axis)
    u, w = effector - pivot, target - pivot
    u, w = u - (u @ a) * a, w - (w @ a) * a
    u, w = u / np.linalg.norm(u), w / np.linalg.norm(w)
    turn = np.arccos(np.clip(u @ w, -1, 1)) * np.sign(a @ np.cross(u, w))
    return float(np.clip(angle + turn, lower, upper))


# -- lbs -------------------------------------------------------------------------------------------

@right("lbs")
def lbs_loop(vertices, joints, weights, palette):
    out = np.zeros((len(vertices), 3))
    for v in range(len(vertices)):
        h = np.append(vertices[v], 1.0)
        for k in range(joints.shape[1]):
            out[v] += weights[v, k] * (palette[joints[v, k]] @ h)[:3]
    return out


@right("lbs")
def lbs_blend_matrices(vertices, joints, weights, palette):   # Σ w M, then apply: the same
    m = np.einsum("vk,vkij->vij", weights, palette[joints])
    return np.einsum("vij,vj->vi", m[:, :3, :3], vertices) + m[:, :3, 3]


@wrong("lbs", "one joint: the vertex moves rigidly with it (translation too)")
def lbs_no_translation(vertices, joints, weights, palette):
    m = palette[joints][..., :3, :3]
    return np.einsum("vk,vkij,vj->vi", weights, m, vertices)


@wrong("lbs", "random rigs: joints[v, k] picks the matrix")
def lbs_index_by_k(vertices, joints, weights, palette):
    k = np.arange(joints.shape[1])
    pal = palette[np.broadcast_to(k, joints.shape)]
    return np.einsum("vk,vkij,vj->vi", weights, pal[..., :3, :3], vertices) + \
        np.einsum("vk,vki->vi", weights, pal[..., :3, 3])


@wrong("lbs", "one joint: the vertex moves rigidly with it (translation too)")
def lbs_row_vectors(vertices, joints, weights, palette):      # v @ M instead of M @ v
    h = np.concatenate([vertices, np.ones((len(vertices), 1))], axis=1)
    return np.einsum("vk,vj,vkji->vi", weights, h, palette[joints])[:, :3]


@wrong("lbs", "blend the transformed points with the weights")
def lbs_strongest_only(vertices, joints, weights, palette):
    j = joints[np.arange(len(joints)), np.argmax(weights, axis=1)]
    return np.einsum("vij,vj->vi", palette[j][:, :3, :3], vertices) + palette[j][:, :3, 3]


@wrong("lbs", "random rigs")
def lbs_unweighted_mean(vertices, joints, weights, palette):
    m = palette[joints].mean(axis=1)
    return np.einsum("vij,vj->vi", m[:, :3, :3], vertices) + m[:, :3, 3]


@wrong("lbs", "blend the transformed points with the weights")
def lbs_keeps_radius(vertices, joints, weights, palette):     # "fixes" the candy wrapper
    out = lbs_loop(vertices, joints, weights, palette)
    r_in = np.linalg.norm(vertices[:, 1:], axis=1)
    r_out = np.linalg.norm(out[:, 1:], axis=1)
    scale = np.where(r_out > 1e-9, r_in / np.maximum(r_out, 1e-9), 1.0)
    out[:, 1:] *= scale[:, None]
    return out


# -- dqs_blend ------------------------------------------------------------------------------------

def _dq_blend(dq, w, pivot="strongest", hemisphere=True, normalise="real"):
    dq = np.array(dq, float)
    if hemisphere:
        ref = dq[int(np.argmax(np.abs(w))), :4] if pivot == "strongest" else dq[0, :4]
        dq[dq[:, :4] @ ref < 0] *= -1
    b = np.asarray(w, float) @ dq
    if normalise == "real":
        b = b / np.linalg.norm(b[:4])
    elif normalise == "all":
        b = b / np.linalg.norm(b)
    elif normalise == "real only":
        b = np.concatenate([b[:4] / np.linalg.norm(b[:4]), b[4:]])
    return b


@right("dqs_blend")
def dqs_strongest_pivot(dq, weights):
    return _dq_blend(dq, weights)


@right("dqs_blend")
def dqs_loop(dq, weights):
    k = int(np.argmax(weights))
    acc = np.zeros(8)
    for d, w in zip(dq, weights, strict=True):
        acc += w * (d if d[:4] @ dq[k, :4] >= 0 else -d)
    return acc / np.sqrt(acc[:4] @ acc[:4])


@wrong("dqs_blend", "hemisphere")
def dqs_no_hemisphere(dq, weights):
    return _dq_blend(dq, weights, hemisphere=False)


@wrong("dqs_blend", "hemisphere")
def dqs_w_positive(dq, weights):            # "canonical w ≥ 0" instead of the dot-product test
    dq = np.array(dq, float)
    dq[dq[:, 0] < 0] *= -1
    return _dq_blend(dq, weights, hemisphere=False)


@wrong("dqs_blend", "normalise")
def dqs_no_normalise(dq, weights):
    return _dq_blend(dq, weights, normalise="none")


@wrong("dqs_blend", "normalise")
def dqs_normalise_all_eight(dq, weights):
    return _dq_blend(dq, weights, normalise="all")


@wrong("dqs_blend", "normalise")
def dqs_normalise_real_only(dq, weights):
    return _dq_blend(dq, weights, normalise="real only")


@wrong("dqs_blend", "random blends")
def dqs_unweighted(dq, weights):
    return _dq_blend(dq, np.ones(len(weights)))


# -- the tests ---------------------------------------------------------------------------------

SKIP = {"smallest_three"}    # tested with lesson 09 (tests/test_wrong_answers_compression.py)


def _ids(cases):
    return [f"{c[0]}-{c[1]}" for c in cases]


@pytest.mark.parametrize("name, label, fn, subtest", WRONG, ids=_ids(WRONG))
def test_wrong_answer_fails(name, label, fn, subtest):
    res = getattr(check, name)(fn)
    assert res.status == "failed", f"{label}: {res.status}\n{res}"
    assert any(subtest in s for s in res.failed), (
        f"{label}: expected {subtest!r} among the failed sub-tests {res.failed}")


@pytest.mark.parametrize("name, label, fn", RIGHT, ids=_ids(RIGHT))
def test_right_answer_passes(name, label, fn):
    res = getattr(check, name)(fn)
    assert res.status == "passed", f"{label}: {res.status}\n{res}"


def test_every_existing_checker_has_enough_cases():
    wrong_n: dict[str, int] = {}
    right_n: dict[str, int] = {}
    for name, *_ in WRONG:
        wrong_n[name] = wrong_n.get(name, 0) + 1
    for name, *_ in RIGHT:
        right_n[name] = right_n.get(name, 0) + 1
    existing = ["ccd_update", "chain_fk", "conj", "difference_pose", "dqs_blend",
                "equal_arc_length", "forward_kinematics", "from_axis_angle", "from_matrix",
                "hermite_basis", "kb_tangents", "lbs", "lerp_pose", "matrix_2d", "matrix_3d",
                "mul", "nlerp", "rotate", "sample_linear", "slerp", "to_matrix", "two_bone_2d"]
    assert set(existing) <= set(check.available())
    short = {n: (wrong_n.get(n, 0), right_n.get(n, 0)) for n in existing
             if wrong_n.get(n, 0) < 5 or right_n.get(n, 0) < 2}
    assert not short, f"checkers with < 5 wrong or < 2 right answers: {short}"
