"""Tests for animlib.quaternion: algebra, rotations, conversions, interpolation, bad input.

scipy.spatial.transform serves as the second implementation throughout.
"""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.transform import Rotation as SR
from scipy.spatial.transform import Slerp

import _strategies as S
from animlib import quaternion as quat
from animlib import rotation as rot
from animlib.testing import assert_same_rotation

ORDERS = quat.EULER_ORDERS

comp = st.floats(-1, 1, allow_nan=False)
any_quat = arrays(np.float64, 4, elements=st.floats(-5, 5, allow_nan=False))
nonzero_quat = any_quat.filter(lambda q: np.linalg.norm(q) > 1e-3)
unit_quat = arrays(np.float64, 4, elements=comp).filter(
    lambda q: np.linalg.norm(q) > 1e-2).map(lambda q: q / np.linalg.norm(q))
vec3 = arrays(np.float64, 3, elements=st.floats(-10, 10, allow_nan=False))
unit_t = st.floats(0, 1, allow_nan=False)


def sp(q):
    """scipy Rotation of (w, x, y, z) quaternions."""
    return SR.from_quat(quat.to_xyzw(q))


# --------------------------------------------------------------------------- algebra

def test_identity_and_units_i_j_k():
    assert quat.identity().shape == (4,)
    assert quat.identity((2, 3)).shape == (2, 3, 4)
    i, j, k = np.eye(4)[1], np.eye(4)[2], np.eye(4)[3]
    minus_one = [-1.0, 0, 0, 0]
    for u in (i, j, k):
        np.testing.assert_array_equal(quat.mul(u, u), minus_one)
    np.testing.assert_array_equal(quat.mul(quat.mul(i, j), k), minus_one)
    np.testing.assert_array_equal(quat.mul(i, j), k)
    np.testing.assert_array_equal(quat.mul(j, i), -k)
    np.testing.assert_array_equal(quat.mul(j, k), i)
    np.testing.assert_array_equal(quat.mul(k, i), j)


@given(any_quat, any_quat)
def test_mul_is_lecture_formula(p, q):
    r1, v1, r2, v2 = p[0], p[1:], q[0], q[1:]
    expect = np.concatenate([[r1 * r2 - v1 @ v2], r1 * v2 + r2 * v1 + np.cross(v1, v2)])
    np.testing.assert_allclose(quat.mul(p, q), expect, atol=1e-12)


@given(any_quat, any_quat, any_quat)
def test_mul_associative(p, q, r):
    np.testing.assert_allclose(quat.mul(quat.mul(p, q), r), quat.mul(p, quat.mul(q, r)),
                               atol=1e-9 * (1 + np.abs(p).max() * np.abs(q).max()
                                            * np.abs(r).max()))


@given(nonzero_quat)
def test_q_times_inverse_is_identity(q):
    np.testing.assert_allclose(quat.mul(q, quat.inv(q)), quat.identity(), atol=1e-13)
    np.testing.assert_allclose(quat.mul(quat.inv(q), q), quat.identity(), atol=1e-13)


@given(any_quat, any_quat)
def test_norm_multiplicative_and_conj(p, q):
    np.testing.assert_allclose(quat.norm(quat.mul(p, q)), quat.norm(p) * quat.norm(q),
                               rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(quat.conj(quat.mul(p, q)), quat.mul(quat.conj(q), quat.conj(p)),
                               atol=1e-12)
    np.testing.assert_allclose(quat.dot(p, q), p @ q)
    np.testing.assert_allclose(quat.add(p, q), p + q)


@given(unit_quat, unit_quat)
def test_product_agrees_with_matrix_product(p, q):
    np.testing.assert_allclose(quat.to_matrix(quat.mul(p, q)),
                               quat.to_matrix(p) @ quat.to_matrix(q), atol=1e-13)


def test_mul_broadcasts_and_matches_scipy():
    rng = np.random.default_rng(0)
    p, q = quat.random(shape=(5, 1), rng=rng), quat.random(shape=(1, 7), rng=rng)
    r = quat.mul(p, q)
    assert r.shape == (5, 7, 4)
    assert_same_rotation(r[2, 3], quat.from_xyzw((sp(p[2, 0]) * sp(q[0, 3])).as_quat()), atol=1e-14)
    np.testing.assert_allclose(quat.normalize(3 * p), p, atol=1e-15)


# --------------------------------------------------------------------------- rotating vectors

@given(unit_quat, vec3)
def test_rotate_keeps_length_and_equals_sandwich_and_matrix(q, v):
    r = quat.rotate(q, v)
    np.testing.assert_allclose(np.linalg.norm(r), np.linalg.norm(v), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(quat.rotate_sandwich(q, v), r, atol=1e-12)
    np.testing.assert_allclose(quat.to_matrix(q) @ v, r, atol=1e-12)
    np.testing.assert_allclose(quat.rotate(-q, v), r, atol=1e-12)


def test_rotate_against_scipy_and_axis_angle():
    rng = np.random.default_rng(1)
    q = quat.random(shape=500, rng=rng)
    v = rng.normal(size=(500, 3))
    np.testing.assert_allclose(quat.rotate(q, v), sp(q).apply(v), atol=1e-13)
    # a quarter turn about z sends x to y
    qz = quat.from_axis_angle([0, 0, 1], np.pi / 2)
    np.testing.assert_allclose(quat.rotate(qz, [1.0, 0, 0]), [0, 1.0, 0], atol=1e-15)
    # one rotation, many vectors
    assert quat.rotate(q[0], v).shape == (500, 3)


@given(vec3.filter(lambda a: np.linalg.norm(a) > 1e-3), st.floats(-10, 10))
def test_axis_angle_round_trip_and_rodrigues(axis, angle):
    q = quat.from_axis_angle(axis, angle)
    np.testing.assert_allclose(quat.norm(q), 1.0, atol=1e-15)
    np.testing.assert_allclose(quat.to_matrix(q), rot.from_axis_angle(axis, angle), atol=1e-13)
    a2, ang2 = quat.to_axis_angle(q)
    assert 0 <= ang2 <= np.pi
    assert_same_rotation(quat.from_axis_angle(a2, ang2), q, atol=1e-13)


def test_axis_angle_lecture_form_and_identity():
    q = quat.from_axis_angle([0, 2.0, 0], 1.0)
    np.testing.assert_allclose(q, [np.cos(0.5), 0, np.sin(0.5), 0], atol=1e-16)
    axis, angle = quat.to_axis_angle(quat.identity())
    assert angle == 0 and np.array_equal(axis, [1.0, 0, 0])
    assert quat.from_axis_angle(np.eye(3), [0.1, 0.2, 0.3]).shape == (3, 4)
    assert quat.from_axis_angle([1.0, 0, 0], np.zeros((2, 5))).shape == (2, 5, 4)


# --------------------------------------------------------------------------- matrices

@given(unit_quat)
def test_from_matrix_inverts_to_matrix(q):
    assert_same_rotation(quat.from_matrix(quat.to_matrix(q)), q, atol=1e-14)


def test_to_matrix_is_lecture_matrix_and_scipy():
    rng = np.random.default_rng(2)
    q = quat.random(shape=300, rng=rng)
    w, x, y, z = q.T
    lecture = np.array([[1 - 2 * y**2 - 2 * z**2, 2 * x * y - 2 * w * z, 2 * x * z + 2 * w * y],
                        [2 * x * y + 2 * w * z, 1 - 2 * x**2 - 2 * z**2, 2 * y * z - 2 * w * x],
                        [2 * x * z - 2 * w * y, 2 * y * z + 2 * w * x, 1 - 2 * x**2 - 2 * y**2]])
    np.testing.assert_allclose(quat.to_matrix(q), np.moveaxis(lecture, -1, 0), atol=1e-15)
    np.testing.assert_allclose(quat.to_matrix(q), sp(q).as_matrix(), atol=1e-14)
    assert rot.is_rotation(quat.to_matrix(q), tol=1e-13).all()


def _near_pi_batch(rng, n_per_branch=25, gap=1e-9):
    """Exact unit quaternions 'gap' short of 180 deg about each principal axis and random ones.

    Built directly as (cos(phi/2), a sin(phi/2)) so the truth is known to the last bit.
    Branches of Shepperd's method: w (small angles), x, y, z (near 180 deg about x/y/z).
    """
    qs = []
    for k in range(3):                         # dominated by x, y, z
        a = rng.normal(scale=0.05, size=(n_per_branch, 3))
        a[:, k] = 1.0
        qs.append(quat.from_axis_angle(a, np.pi - gap))
        qs.append(quat.from_axis_angle(a, np.pi))            # exactly 180 deg
    qs.append(quat.from_axis_angle(rng.normal(size=(n_per_branch, 3)),
                                   rng.uniform(0, 1, n_per_branch)))
    qs.append(quat.from_axis_angle(rng.normal(size=(n_per_branch, 3)), np.pi - gap))
    q = np.concatenate(qs)
    return q[rng.permutation(len(q))]          # mix the branches inside one batch


def test_from_matrix_every_branch_near_180_in_mixed_batches():
    rng = np.random.default_rng(3)
    q = _near_pi_batch(rng)
    m = quat.to_matrix(q)
    # drive all four branches: which diagonal entry of Shepperd's matrix is largest
    tr = np.trace(m, axis1=1, axis2=2)
    diag = np.stack([tr, 2 * m[:, 0, 0] - tr, 2 * m[:, 1, 1] - tr, 2 * m[:, 2, 2] - tr], axis=1)
    assert set(np.argmax(diag, axis=1)) == {0, 1, 2, 3}
    got = quat.from_matrix(m)
    assert np.all(got[:, 0] >= 0)
    assert_same_rotation(got, q, atol=1e-15)
    # a stacked (2, N/2) batch gives the same answer element by element
    np.testing.assert_array_equal(quat.from_matrix(m.reshape(2, -1, 3, 3)).reshape(-1, 4), got)
    # and each branch alone matches the batch (no cross-talk between masks)
    for i in range(0, len(m), 17):
        np.testing.assert_array_equal(quat.from_matrix(m[i]), got[i])


def test_from_matrix_against_scipy():
    r = SR.random(1000, random_state=5)
    assert_same_rotation(quat.from_matrix(r.as_matrix()), quat.from_xyzw(r.as_quat()), atol=1e-14)


# --------------------------------------------------------------------------- Euler angles

@pytest.mark.parametrize("extrinsic", [False, True])
@pytest.mark.parametrize("order", ORDERS)
def test_euler_matches_scipy_and_round_trips(order, extrinsic):
    rng = np.random.default_rng(6)
    ang = rng.uniform(-np.pi, np.pi, size=(200, 3))
    ang[:, 1] = rng.uniform(0, np.pi, 200) if order[0] == order[2] else rng.uniform(
        -np.pi / 2, np.pi / 2, 200)
    scipy_seq = order.lower() if extrinsic else order.upper()
    q = quat.from_euler(ang, order, extrinsic=extrinsic)
    np.testing.assert_allclose(quat.to_matrix(q), SR.from_euler(scipy_seq, ang).as_matrix(),
                               atol=1e-14)
    back = quat.to_euler(q, order, extrinsic=extrinsic)
    np.testing.assert_allclose(back, ang, atol=1e-11)          # unique away from gimbal lock
    np.testing.assert_allclose(quat.to_matrix(quat.from_euler(back, order, extrinsic=extrinsic)),
                               quat.to_matrix(q), atol=1e-14)


@pytest.mark.parametrize("extrinsic", [False, True])
@pytest.mark.parametrize("order", ORDERS)
def test_euler_near_gimbal_lock_reproduces_the_matrix(order, extrinsic):
    rng = np.random.default_rng(7)
    n = 60
    ang = rng.uniform(-np.pi, np.pi, size=(n, 3))
    if order[0] == order[2]:
        lock = np.array([0.0, np.pi])
    else:
        lock = np.array([-np.pi / 2, np.pi / 2])
    offs = np.array([0.0, 1e-12, -1e-12, 1e-9, -1e-9, 1e-7, -1e-7, 1e-5])
    ang[:, 1] = lock[rng.integers(0, 2, n)] + offs[rng.integers(0, len(offs), n)]
    q = quat.from_euler(ang, order, extrinsic=extrinsic)
    back = quat.to_euler(q, order, extrinsic=extrinsic)
    assert np.all(np.abs(back) <= np.pi + 1e-15)
    np.testing.assert_allclose(quat.to_matrix(quat.from_euler(back, order, extrinsic=extrinsic)),
                               quat.to_matrix(q), atol=1e-12)
    # random rotations too (check the matrix, not the angles)
    qr = quat.random(shape=300, rng=8)
    np.testing.assert_allclose(
        quat.to_matrix(quat.from_euler(quat.to_euler(qr, order, extrinsic=extrinsic), order,
                                       extrinsic=extrinsic)),
        quat.to_matrix(qr), atol=1e-13)


def test_euler_exact_gimbal_lock_sets_third_angle_to_zero():
    q = quat.from_euler([0.3, np.pi / 2, 0.2], "xyz")
    e = quat.to_euler(q, "xyz")
    assert e[2] == 0.0
    np.testing.assert_allclose(e[:2], [0.5, np.pi / 2], atol=1e-7)


def test_bvh_channel_order_is_intrinsic_product():
    # BVH "Zrotation Xrotation Yrotation": M = Rz(a) Rx(b) Ry(c)
    a, b, c = 0.4, -0.7, 1.9
    m = (rot.from_axis_angle([0, 0, 1], a) @ rot.from_axis_angle([1, 0, 0], b)
         @ rot.from_axis_angle([0, 1, 0], c))
    np.testing.assert_allclose(quat.to_matrix(quat.from_euler([a, b, c], "ZXY")), m, atol=1e-15)
    np.testing.assert_allclose(quat.to_matrix(quat.from_euler([c, b, a], "yxz", extrinsic=True)),
                               m, atol=1e-15)


# --------------------------------------------------------------------------- interpolation

@given(unit_quat, unit_quat)
def test_interpolation_ends_are_exact(p, q):
    qq = -q if p @ q < 0 else q
    for f in (quat.lerp, quat.nlerp, quat.slerp):
        np.testing.assert_array_equal(f(p, q, 0.0), p) if f is not quat.nlerp else None
        if f is not quat.nlerp:
            np.testing.assert_array_equal(f(p, q, 1.0), qq)
            np.testing.assert_array_equal(f(p, q, 1.0, shortest=False), q)
    np.testing.assert_array_equal(quat.slerp(p, q, 0.0, shortest=False), p)


@settings(max_examples=200)
@given(unit_quat, unit_quat, unit_t, unit_t)
def test_slerp_constant_angular_speed(p, q, t1, t2):
    total = quat.angle_between(p, q)
    r1, r2 = quat.slerp(p, q, t1), quat.slerp(p, q, t2)
    np.testing.assert_allclose(quat.norm(r1), 1.0, atol=1e-14)
    np.testing.assert_allclose(quat.angle_between(r1, r2), abs(t2 - t1) * total, atol=1e-9)


def test_slerp_against_scipy_slerp():
    rng = np.random.default_rng(9)
    keys = quat.random(shape=2, rng=rng)
    t = np.linspace(0, 1, 101)
    ours = quat.slerp(keys[0], keys[1], t)
    assert ours.shape == (101, 4)
    ref = Slerp([0, 1], sp(keys))(t).as_quat()
    assert_same_rotation(ours, quat.from_xyzw(ref), atol=1e-14)


def test_slerp_broadcasts_batches_of_pairs():
    rng = np.random.default_rng(10)
    p, q, t = quat.random(shape=50, rng=rng), quat.random(shape=50, rng=rng), rng.random(50)
    batch = quat.slerp(p, q, t)
    assert batch.shape == (50, 4)
    for i in range(0, 50, 7):
        np.testing.assert_allclose(batch[i], quat.slerp(p[i], q[i], t[i]), atol=1e-15)
    assert quat.slerp(p, q, 0.5).shape == (50, 4)
    assert quat.nlerp(p[0], q[0], t).shape == (50, 4)
    assert quat.lerp(p, q, t).shape == (50, 4)


def test_slerp_nearly_equal_and_equal_inputs():
    p = quat.from_axis_angle([1.0, 2, 3], 0.7)
    for gap in (0.0, 1e-300, 1e-15, 1e-9):
        q = quat.mul(p, quat.from_axis_angle([0, 0, 1.0], gap))
        t = np.linspace(0, 1, 11)
        r = quat.slerp(p, q, t)
        assert np.isfinite(r).all()
        np.testing.assert_allclose(quat.norm(r), 1.0, atol=1e-15)
        np.testing.assert_allclose(quat.angle_between(p, r), t * gap, atol=1e-15)


def test_slerp_antipodal():
    p = quat.from_axis_angle([1.0, 2, 3], 0.7)
    t = np.linspace(0, 1, 11)
    # shortest: -p is the same rotation, the path stays put
    np.testing.assert_allclose(quat.slerp(p, -p, t), np.broadcast_to(p, (11, 4)), atol=1e-15)
    # the long way: a full turn; still unit, finite, constant speed, exact ends
    r = quat.slerp(p, -p, t, shortest=False)
    assert np.isfinite(r).all()
    np.testing.assert_allclose(quat.norm(r), 1.0, atol=1e-15)
    np.testing.assert_allclose(np.arccos(np.clip(r @ p, -1, 1)), t * np.pi, atol=1e-7)
    np.testing.assert_array_equal(r[0], p)
    np.testing.assert_array_equal(r[-1], -p)
    # nearly antipodal, the long way: follows the true arc
    q = -quat.mul(p, quat.from_axis_angle([0, 1.0, 0], 1e-8))
    r = quat.slerp(p, q, t, shortest=False)
    np.testing.assert_allclose(quat.norm(r), 1.0, atol=1e-15)
    np.testing.assert_allclose(r[-1], q)
    nl = quat.nlerp(p, -p, t)
    np.testing.assert_allclose(nl, np.broadcast_to(p, (11, 4)), atol=1e-15)


def test_shortest_path_flag():
    p = quat.identity()
    q = -quat.from_axis_angle([0, 0, 1.0], 0.5)          # same as +0.5 rad, far side in 4D
    mid = quat.slerp(p, q, 0.5)
    np.testing.assert_allclose(quat.angle_between(p, mid), 0.25, atol=1e-15)
    mid_long = quat.slerp(p, q, 0.5, shortest=False)
    np.testing.assert_allclose(quat.angle_between(p, mid_long), np.pi - 0.25, atol=1e-12)
    assert_same_rotation(quat.nlerp(p, q, 0.5), mid, atol=1e-15)


# --------------------------------------------------------------------------- exp, log, angles

@given(nonzero_quat)
def test_exp_log_inverse(q):
    np.testing.assert_allclose(quat.exp(quat.log(q)), q, atol=1e-12 * (1 + np.abs(q).max()))


@given(vec3)
def test_rotation_vector_round_trip_matches_scipy(r):
    q = quat.from_rotation_vector(r)
    np.testing.assert_allclose(quat.to_matrix(q), SR.from_rotvec(r).as_matrix(), atol=1e-12)
    back = quat.to_rotation_vector(q)
    assert np.linalg.norm(back) <= np.pi + 1e-12
    np.testing.assert_allclose(quat.to_matrix(quat.from_rotation_vector(back)), quat.to_matrix(q),
                               atol=1e-12)


def test_log_special_values():
    np.testing.assert_array_equal(quat.log(quat.identity()), [0, 0, 0, 0])
    np.testing.assert_allclose(quat.log([-1.0, 0, 0, 0]), [0, np.pi, 0, 0])
    np.testing.assert_allclose(quat.log([2.0, 0, 0, 0]), [np.log(2), 0, 0, 0])
    np.testing.assert_allclose(quat.exp([0, np.pi / 2, 0, 0]), [0, 1.0, 0, 0], atol=1e-16)


@given(unit_quat, unit_quat)
def test_angle_between_double_cover_and_scipy(p, q):
    a = quat.angle_between(p, q)
    assert 0 <= a <= np.pi
    np.testing.assert_allclose(quat.angle_between(p, -q), a)
    np.testing.assert_allclose(quat.angle_between(3 * p, q), a, atol=1e-15)
    np.testing.assert_allclose(a, (sp(p).inv() * sp(q)).magnitude(), atol=1e-7)


def test_angle_between_tiny_angles():
    p = quat.from_axis_angle([1.0, 1, 0], 0.3)
    q = quat.mul(p, quat.from_axis_angle([0, 0, 1.0], 1e-10))
    np.testing.assert_allclose(quat.angle_between(p, q), 1e-10, rtol=1e-6)


def test_xyzw_round_trip():
    q = np.array([1.0, 2.0, 3.0, 4.0])
    np.testing.assert_array_equal(quat.to_xyzw(q), [2.0, 3.0, 4.0, 1.0])
    np.testing.assert_array_equal(quat.from_xyzw(quat.to_xyzw(q)), q)


def test_random_is_unit_and_uniform():
    q = quat.random(shape=200_000, rng=11)
    np.testing.assert_allclose(quat.norm(q), 1.0, atol=1e-15)
    # Haar measure: the rotation angle phi has density (1 - cos phi) / pi on [0, pi]
    phi = quat.to_axis_angle(q)[1]
    hist, edges = np.histogram(phi, bins=10, range=(0, np.pi))
    expect = (edges[1:] - np.sin(edges[1:]) - edges[:-1] + np.sin(edges[:-1])) / np.pi
    np.testing.assert_allclose(hist / len(q), expect, atol=4e-3)
    # rotated axes are uniform on the sphere: mean ~ 0
    np.testing.assert_allclose(quat.rotate(q, [0, 0, 1.0]).mean(axis=0), 0, atol=1e-2)
    assert quat.random(rng=0).shape == (4,)
    assert quat.random(shape=(2, 3), rng=np.random.default_rng(0)).shape == (2, 3, 4)
    np.testing.assert_array_equal(quat.random(shape=5, rng=1), quat.random(shape=5, rng=1))


# --------------------------------------------------------------------------- bad input

def test_bad_input_messages():
    nonunit = [1.0, 1.0, 0.0, 0.0]
    with pytest.raises(ValueError, match=r"q: expected shape \(\.\.\., 4\)"):
        quat.mul([1.0, 0, 0, 0], [1.0, 0, 0])
    with pytest.raises(ValueError, match=r"p: non-finite value .*nan.* at index \[1, 2\]"):
        quat.mul([[1.0, 0, 0, 0], [1.0, 0, np.nan, 0]], [1.0, 0, 0, 0])
    with pytest.raises(ValueError, match="q: non-finite"):
        quat.conj([np.inf, 0, 0, 0])
    with pytest.raises(ValueError, match="axis: zero-length axis"):
        quat.from_axis_angle([0.0, 0, 0], 1.0)
    with pytest.raises(ValueError, match="angle: non-finite"):
        quat.from_axis_angle([1.0, 0, 0], np.nan)
    for f in (quat.rotate, quat.rotate_sandwich):
        with pytest.raises(ValueError, match=r"q: quaternion at index \(scalar\) is not unit"):
            f(nonunit, [1.0, 0, 0])
    with pytest.raises(ValueError,
                       match=r"q: quaternion at index \[1\] is not unit .*tolerance 1e-06"):
        quat.to_matrix([[1.0, 0, 0, 0], nonunit])
    for f in (quat.to_axis_angle, quat.to_rotation_vector, lambda q: quat.to_euler(q, "zyx")):
        with pytest.raises(ValueError, match="q: .* not unit"):
            f(nonunit)
    for f in (quat.slerp, quat.nlerp):
        with pytest.raises(ValueError, match="p: .* not unit"):
            f(nonunit, [1.0, 0, 0, 0], 0.5)
        with pytest.raises(ValueError, match="q: .* not unit"):
            f([1.0, 0, 0, 0], nonunit, 0.5)
        with pytest.raises(ValueError, match="t: non-finite"):
            f([1.0, 0, 0, 0], [1.0, 0, 0, 0], np.nan)
    for f in (quat.inv, quat.normalize, quat.log):
        with pytest.raises(ValueError, match=r"q: zero quaternion at index \[1\]"):
            f([[1.0, 0, 0, 0], [0.0, 0, 0, 0]])
    with pytest.raises(ValueError, match="q: zero quaternion"):
        quat.angle_between([1.0, 0, 0, 0], [0.0, 0, 0, 0])
    with pytest.raises(ValueError, match=r"m: expected shape \(\.\.\., 3, 3\)"):
        quat.from_matrix(np.eye(4))
    with pytest.raises(ValueError, match="m: non-finite"):
        quat.from_matrix(np.full((3, 3), np.nan))
    with pytest.raises(ValueError, match="order: expected one of"):
        quat.from_euler([0.0, 0, 0], "xxy")
    with pytest.raises(ValueError, match="order"):
        quat.to_euler([1.0, 0, 0, 0], "abc")
    with pytest.raises(ValueError, match=r"angles: expected shape \(\.\.\., 3\)"):
        quat.from_euler([0.0, 0], "xyz")
    with pytest.raises(ValueError, match="antipodal"):
        quat.nlerp([1.0, 0, 0, 0], [-1.0, 0, 0, 0], 0.5, shortest=False)
    with pytest.raises(ValueError, match="cannot convert"):
        quat.norm("abcd")


def test_unit_tolerance_is_the_documented_one():
    from animlib._validate import UNIT_TOLERANCE
    ok = np.array([1.0 + 0.5 * UNIT_TOLERANCE, 0, 0, 0])
    bad = np.array([1.0 + 3 * UNIT_TOLERANCE, 0, 0, 0])
    quat.to_matrix(ok)
    with pytest.raises(ValueError, match="not unit"):
        quat.to_matrix(bad)
    assert "UNIT_TOLERANCE" in quat.to_matrix.__doc__


# --------------------------------------------------------------------------- hardening

def test_validation_through_the_result_names_the_input():
    # mul and rotate look at their result once and only then scan the inputs
    with pytest.raises(ValueError, match=r"q: non-finite value .*inf.* at index \[0\]"):
        quat.mul([1.0, 0, 0, 0], [np.inf, 0, 0, 0])
    with pytest.raises(ValueError, match=r"v: non-finite value .*nan.* at index \[2, 1\]"):
        quat.rotate(quat.identity(), [[0.0, 0, 0], [1, 2, 3], [0, np.nan, 0]])
    with pytest.raises(ValueError, match="q: non-finite"):
        quat.rotate([np.nan, 0, 0, 0], [1.0, 0, 0])
    with pytest.raises(ValueError, match="q: non-finite"):
        quat.slerp([1.0, 0, 0, 0], [np.nan, 0, 0, 0], 0.5)
    with pytest.raises(ValueError, match="p, q: the result overflows"):
        quat.mul([1e200, 0, 0, 0], [1e200, 0, 0, 0])
    # finite results whose sum overflows are not an error
    big = np.array([[1e308, 0, 0, 0], [1e308, 0, 0, 0]])
    np.testing.assert_array_equal(quat.mul(big, quat.identity()), big)


def test_mul_accepts_any_memory_layout_and_lists():
    rng = np.random.default_rng(12)
    p, q = quat.random(shape=20, rng=rng), quat.random(shape=20, rng=rng)
    expect = quat.mul(p, q)
    pf = np.asfortranarray(p)
    wide = np.zeros((20, 8))
    wide[:, ::2] = q                               # strided view
    np.testing.assert_array_equal(quat.mul(pf, wide[:, ::2]), expect)
    np.testing.assert_array_equal(quat.mul(p.tolist(), q.tolist()), expect)
    np.testing.assert_allclose(quat.mul(p[3], q), np.stack([quat.mul(p[3], x) for x in q]),
                               atol=1e-15)
    assert quat.mul([1, 0, 0, 0], [0, 1, 0, 0]).dtype == np.float64
    assert quat.mul(p[:0], q[:0]).shape == (0, 4)


def test_interpolation_shapes():
    rng = np.random.default_rng(13)
    p, q = quat.random(shape=6, rng=rng), quat.random(shape=6, rng=rng)
    t = np.linspace(0, 1, 5)
    for f in (quat.lerp, quat.nlerp, quat.slerp):
        assert f(p, q, rng.random(6)).shape == (6, 4)
        assert f(p[0], q[0], t).shape == (5, 4)
        assert f(p, q, 0.3).shape == (6, 4)
        assert f(p[:, None], q[:, None], t).shape == (6, 5, 4)
        assert f(p[0], q[0], 0.3).shape == (4,)
    grid = quat.slerp(p[:, None], q[:, None], t)
    np.testing.assert_allclose(grid[4], quat.slerp(p[4], q[4], t), atol=1e-15)


def test_slerp_exact_ends_inside_an_array_of_t():
    rng = np.random.default_rng(14)
    p, q = quat.random(shape=100, rng=rng), quat.random(shape=100, rng=rng)
    t = np.where(np.arange(100) % 2 == 0, 0.0, 1.0)
    r = quat.slerp(p, q, t)
    flip = np.where(np.sum(p * q, axis=1) < 0, -1.0, 1.0)[:, None]
    np.testing.assert_array_equal(r[::2], p[::2])
    np.testing.assert_array_equal(r[1::2], (flip * q)[1::2])
    np.testing.assert_array_equal(quat.slerp(p, q, t, shortest=False)[1::2], q[1::2])


@given(unit_quat, unit_quat)
def test_nlerp_and_slerp_agree_at_the_middle(p, q):
    assert_same_rotation(quat.nlerp(p, q, 0.5), quat.slerp(p, q, 0.5), atol=1e-12)


@given(unit_quat, unit_quat, st.floats(-1, 2, allow_nan=False))
def test_slerp_is_the_geodesic_p_times_power(p, q, t):
    # second formula: p (p* q)^t = p exp(t log(p* q)), shortest branch
    r = quat.mul(quat.conj(p), q)
    r = np.where(r[0] < 0, -r, r)
    ref = quat.mul(p, quat.exp(t * quat.log(r)))
    assert_same_rotation(quat.slerp(p, q, t), ref, atol=1e-9)


def test_lerp_is_componentwise_and_not_normalised():
    p, q = quat.identity(), quat.from_axis_angle([0, 0, 1.0], 2.0)
    m = quat.lerp(p, q, 0.5)
    np.testing.assert_allclose(m, 0.5 * (p + q))
    assert quat.norm(m) < 1
    np.testing.assert_allclose(quat.lerp(p, -q, 0.5), m)                 # shortest flips
    np.testing.assert_allclose(quat.lerp(p, -q, 0.5, shortest=False), 0.5 * (p - q))


@given(arrays(np.float64, 3, elements=st.floats(-4, 4, allow_nan=False)),
       st.sampled_from(ORDERS))
def test_extrinsic_is_intrinsic_reversed(angles, order):
    assert_same_rotation(quat.from_euler(angles, order, extrinsic=True),
                  quat.from_euler(angles[::-1], order[::-1]), atol=1e-15)
    assert_same_rotation(quat.from_euler(angles, order.upper()), quat.from_euler(angles, order),
                  atol=0)


@given(unit_quat, st.sampled_from(ORDERS), st.booleans())
def test_to_euler_ranges(q, order, extrinsic):
    e = quat.to_euler(q, order, extrinsic=extrinsic)
    assert np.all(np.abs(e) <= np.pi)
    if order[0] == order[2]:
        assert 0 <= e[1] <= np.pi
    else:
        assert -np.pi / 2 <= e[1] <= np.pi / 2
    np.testing.assert_allclose(quat.to_matrix(quat.from_euler(e, order, extrinsic=extrinsic)),
                               quat.to_matrix(q), atol=1e-12)


def test_from_matrix_of_slightly_drifted_matrices_is_unit():
    rng = np.random.default_rng(15)
    m = quat.to_matrix(quat.random(shape=200, rng=rng)) + 1e-7 * rng.normal(size=(200, 3, 3))
    q = quat.from_matrix(m)
    np.testing.assert_allclose(quat.norm(q), 1.0, atol=1e-15)
    np.testing.assert_allclose(quat.to_matrix(q), m, atol=1e-6)


@given(unit_quat)
def test_log_of_unit_is_pure_and_half_angle(q):
    lq = quat.log(q)
    assert abs(lq[0]) < 1e-15
    axis, angle = quat.to_axis_angle(q)
    half = angle / 2 if q[0] >= 0 else np.pi - angle / 2
    np.testing.assert_allclose(np.linalg.norm(lq[1:]), half, atol=1e-9)


@given(unit_quat, unit_quat)
def test_angle_between_is_angle_of_relative_rotation(p, q):
    _, angle = quat.to_axis_angle(quat.mul(quat.conj(p), q))
    np.testing.assert_allclose(quat.angle_between(p, q), angle, atol=1e-12)
    np.testing.assert_allclose(quat.angle_between(p, q), quat.angle_between(q, p), atol=1e-12)


# --------------------------------------------------------------------------- cache blocking

@pytest.fixture
def small_blocks(monkeypatch):
    """Make the blocked code path run on small arrays (blocks of 64 elements)."""
    monkeypatch.setattr(quat.algebra, "_BLOCK", 64)
    return 64


def test_blocked_results_equal_unblocked(small_blocks):
    rng = np.random.default_rng(16)
    n = 5 * small_blocks + 17                        # several blocks and a ragged last one
    p, q = quat.random(shape=n, rng=rng), quat.random(shape=n, rng=rng)
    v, t = rng.normal(size=(n, 3)), rng.random(n)
    ulp = dict(rtol=0, atol=3e-16)    # mul's complex SIMD path: see its Notes
    np.testing.assert_allclose(quat.mul(p, q), quat._mul(p, q), **ulp)
    np.testing.assert_array_equal(quat.rotate(q, v), quat._rotate(q, v))
    np.testing.assert_array_equal(quat.slerp(p, q, t), quat._slerp(p, q, t, True))
    np.testing.assert_array_equal(quat.slerp(p, q, t, shortest=False),
                                  quat._slerp(p, q, t, False))
    # leading shape (a, b), broadcast single arguments, and mixed shapes that are not blocked
    p2, q2 = p[:-1].reshape(6, -1, 4), q[:-1].reshape(6, -1, 4)
    np.testing.assert_allclose(quat.mul(p2, q2), quat._mul(p2, q2), **ulp)
    np.testing.assert_allclose(quat.mul(p[0], q), quat._mul(p[0], q), **ulp)
    np.testing.assert_array_equal(quat.rotate(q, v[0]), quat._rotate(q, v[0]))
    np.testing.assert_array_equal(quat.slerp(p[0], q[0], t), quat._slerp(p[0], q[0], t, True))
    np.testing.assert_array_equal(quat.slerp(p, q, 0.25), quat._slerp(p, q, 0.25, True))
    outer = quat.mul(p[:40, None], q[None, :40])
    assert outer.shape == (40, 40, 4)
    np.testing.assert_allclose(outer[3, 7], quat._mul(p[3], q[7]), **ulp)


def test_blocked_errors_name_the_global_index(small_blocks):
    n = 4 * small_blocks
    q = quat.identity(n)
    q[3 * small_blocks + 5] = [2.0, 0, 0, 0]
    with pytest.raises(ValueError, match=rf"q: quaternion at index \[{3 * small_blocks + 5}\]"):
        quat.rotate(q, np.ones((n, 3)))
    with pytest.raises(ValueError, match=rf"q: quaternion at index \[{3 * small_blocks + 5}\]"):
        quat.slerp(quat.identity(n), q, 0.5)
    v = np.ones((n, 3))
    v[2 * small_blocks + 1, 2] = np.nan
    bad = 2 * small_blocks + 1
    with pytest.raises(ValueError, match=rf"v: non-finite .* at index \[{bad}, 2\]"):
        quat.rotate(quat.identity(n), v)
    p = quat.identity(n)
    p[n - 1, 0] = np.inf
    with pytest.raises(ValueError, match=rf"p: non-finite .* at index \[{n - 1}, 0\]"):
        quat.mul(p, quat.identity(n))
    with pytest.raises(ValueError, match="p: non-finite"):
        quat.slerp(p, quat.identity(n), 0.5)


def test_blocked_path_at_full_size_against_scipy():
    rng = np.random.default_rng(17)
    n = 2 * quat.algebra._BLOCK + 1001
    p, q, v = quat.random(shape=n, rng=rng), quat.random(shape=n, rng=rng), rng.normal(size=(n, 3))
    assert_same_rotation(quat.mul(p, q), quat.from_xyzw((sp(p) * sp(q)).as_quat()), atol=1e-14)
    np.testing.assert_allclose(quat.rotate(q, v), sp(q).apply(v), atol=1e-13)
    t = rng.random(n)
    r = quat.slerp(p, q, t)
    np.testing.assert_allclose(quat.angle_between(p, r), t * quat.angle_between(p, q), atol=1e-9)


def test_batches_give_bit_identical_results_to_single_calls():
    rng = np.random.default_rng(18)
    n = 2 * quat.algebra._BLOCK + 5
    p, q = quat.random(shape=n, rng=rng), quat.random(shape=n, rng=rng)
    v, t = rng.normal(size=(n, 3)), rng.random(n)
    batch = (quat.mul(p, q), quat.rotate(q, v), quat.slerp(p, q, t), quat.to_matrix(q),
             quat.from_matrix(quat.to_matrix(q)))
    for i in (0, 7, quat.algebra._BLOCK - 1, quat.algebra._BLOCK, n - 1):
        # mul's complex SIMD path may fuse multiply-adds: equal to the last bit or so
        np.testing.assert_allclose(batch[0][i], quat.mul(p[i], q[i]), rtol=0, atol=3e-16)
        np.testing.assert_array_equal(batch[1][i], quat.rotate(q[i], v[i]))
        np.testing.assert_array_equal(batch[2][i], quat.slerp(p[i], q[i], t[i]))
        np.testing.assert_array_equal(batch[3][i], quat.to_matrix(q[i]))
        np.testing.assert_array_equal(batch[4][i], quat.from_matrix(quat.to_matrix(q[i])))


def test_huge_inputs_fail_cleanly_without_warnings():
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ValueError, match=r"q: .* not unit \(norm inf"):
            quat.rotate([1e200, 0, 0, 0], [1.0, 0, 0])
        with pytest.raises(ValueError, match="p: .* not unit"):
            quat.slerp([1e300, 1e300, 0, 0], quat.identity(), 0.5)
        with pytest.raises(ValueError, match="overflows"):
            quat.mul([1e300, 0, 0, 0], [1e300, 0, 0, 0])


# --------------------------------------------------------------------------- signs, angles, kernels

@settings(max_examples=50, deadline=None)
@given(S.unit_quats(12), st.lists(st.booleans(), min_size=12, max_size=12))
def test_align_signs_makes_neighbours_positive(q, flips):
    flipped = np.where(np.array(flips)[:, None], -q, q)
    a = quat.align_signs(flipped, axis=0)
    assert np.all(np.sum(a[1:] * a[:-1], axis=-1) >= 0)
    assert_same_rotation(a, q, atol=0.0)            # only signs change, exactly
    np.testing.assert_array_equal(a[0], flipped[0])  # the first keeps its sign
    # the same along another axis of a batch
    b = quat.align_signs(np.stack([flipped, -flipped], axis=1), axis=0)
    np.testing.assert_array_equal(b[:, 0], a)
    np.testing.assert_array_equal(quat.align_signs(flipped[None], axis=1)[0], a)
    np.testing.assert_array_equal(quat._align_signs_impl(flipped, 0), a)


def test_align_signs_edge_cases_and_errors():
    q = quat.from_axis_angle([0.0, 0, 1], 2.0)
    np.testing.assert_array_equal(quat.align_signs(-q), -q)           # a single quaternion
    with pytest.raises(ValueError, match="axis: expected a leading axis"):
        quat.align_signs(np.ones((3, 4)), axis=1)
    with pytest.raises(ValueError, match="q: non-finite"):
        quat.align_signs([[1.0, 0, 0, 0], [np.nan, 0, 0, 0]])
    with pytest.raises(TypeError):
        quat.align_signs(np.ones((3, 4)), 0)


@settings(max_examples=60, deadline=None)
@given(S.unit_quats(), S.axes(), S.half_turn_angles, st.floats(0.1, 10))
def test_angle_between_is_the_relative_angle_at_any_scale(p, axis, angle, scale):
    q = quat.mul(p, quat.from_axis_angle(axis, angle))
    got = quat.angle_between(p, scale * q)
    assert abs(got - angle) < 1e-9
    assert quat.angle_between(-p, q) == pytest.approx(got, abs=1e-15)
    assert quat._angle_between_impl(p, q) == pytest.approx(got, abs=1e-12)
    from animlib.check.metrics import angle_error
    assert angle_error(p, scale * q) == pytest.approx(got, abs=1e-12)


def test_random_takes_shape_and_keyword_rng():
    np.testing.assert_array_equal(quat.random(shape=(2, 3), rng=5), quat.random((2, 3), rng=5))
    assert quat.random().shape == (4,)
    with pytest.raises(TypeError):
        quat.random(5, 1)


def test_options_are_keyword_only():
    p, q = quat.identity(), quat.from_axis_angle([1.0, 0, 0], 1.0)
    for f in (quat.lerp, quat.nlerp, quat.slerp):
        with pytest.raises(TypeError):
            f(p, q, 0.5, False)
    with pytest.raises(TypeError):
        quat.from_euler([0.0, 0, 0], "xyz", True)
    with pytest.raises(TypeError):
        quat.to_euler(p, "xyz", True)


def test_assert_same_rotation_accepts_minus_q_and_rejects_others():
    q = quat.from_axis_angle([0.0, 1, 0], [0.5, 3.0])
    assert_same_rotation(q, -q)
    assert_same_rotation(q, q * np.array([[1.0], [-1.0]]))
    with pytest.raises(AssertionError, match="compared up to sign"):
        assert_same_rotation(q, quat.from_axis_angle([0.0, 1, 0], [0.5, 3.0 + 1e-6]))
    with pytest.raises(AssertionError, match=r"shape \(\.\.\., 4\)"):
        assert_same_rotation(q[:, :3], q[:, :3])
