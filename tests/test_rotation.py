"""Tests for animlib.rotation: 2D/3D matrices, Rodrigues both ways, is_rotation, orthonormalize."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.transform import Rotation as SR

import _strategies as S
from animlib import quaternion as quat
from animlib import rotation as rot

finite = st.floats(-10, 10, allow_nan=False)
angles = st.floats(-2 * np.pi, 2 * np.pi, allow_nan=False)
axes = arrays(np.float64, 3, elements=st.floats(-1, 1)).filter(lambda a: np.linalg.norm(a) > 1e-3)


def test_matrix_2d_rotates_counter_clockwise_and_broadcasts():
    m = rot.matrix_2d(np.pi / 2)
    np.testing.assert_allclose(m @ [1.0, 0.0], [0.0, 1.0], atol=1e-15)
    a = np.linspace(-3, 3, 14).reshape(7, 2)
    ms = rot.matrix_2d(a)
    assert ms.shape == (7, 2, 2, 2)
    assert rot.is_rotation(ms).all()
    # composition adds angles
    np.testing.assert_allclose(rot.matrix_2d(0.3) @ rot.matrix_2d(0.4), rot.matrix_2d(0.7),
                               atol=1e-15)


@given(axes, angles)
def test_rodrigues_matches_scipy(axis, angle):
    m = rot.from_axis_angle(axis, angle)
    ref = SR.from_rotvec(axis / np.linalg.norm(axis) * angle).as_matrix()
    np.testing.assert_allclose(m, ref, atol=1e-13)
    assert rot.is_rotation(m)


@given(axes, st.floats(0, np.pi, allow_nan=False))
def test_axis_angle_round_trip(axis, angle):
    a = axis / np.linalg.norm(axis)
    ax2, an2 = rot.to_axis_angle(rot.from_axis_angle(a, angle))
    np.testing.assert_allclose(rot.from_axis_angle(ax2, an2),
                               rot.from_axis_angle(a, angle), atol=1e-13)
    assert abs(an2 - angle) < 1e-7
    if 1e-6 < angle < np.pi - 1e-6:
        np.testing.assert_allclose(ax2, a, atol=1e-7)


def test_to_axis_angle_near_and_at_pi_in_a_batch():
    rng = np.random.default_rng(1)
    a = rng.normal(size=(200, 3))
    a /= np.linalg.norm(a, axis=1, keepdims=True)
    ang = np.concatenate([np.full(50, np.pi), np.full(50, np.pi - 1e-9),
                          np.full(50, 1e-9), rng.uniform(0, np.pi, 50)])
    m = rot.from_axis_angle(a, ang)
    ax2, an2 = rot.to_axis_angle(m)
    np.testing.assert_allclose(rot.from_axis_angle(ax2, an2), m, atol=1e-14)
    np.testing.assert_allclose(an2, ang, atol=1e-12)
    # away from exactly pi the axis sign is determined
    np.testing.assert_allclose(ax2[50:100], a[50:100], atol=1e-6)
    assert np.allclose(np.abs(np.sum(ax2[:50] * a[:50], axis=1)), 1.0, atol=1e-12)


def test_identity_axis_convention():
    axis, angle = rot.to_axis_angle(np.eye(3))
    assert angle == 0.0
    np.testing.assert_array_equal(axis, [1.0, 0.0, 0.0])


def test_broadcast_axis_against_angles():
    m = rot.from_axis_angle([0.0, 0.0, 2.0], np.linspace(0, np.pi, 5))
    assert m.shape == (5, 3, 3)
    np.testing.assert_allclose(m[-1] @ [1.0, 0, 0], [-1.0, 0, 0], atol=1e-15)


def test_is_rotation():
    assert rot.is_rotation(np.eye(3))
    assert not rot.is_rotation(np.diag([1.0, 1.0, -1.0]))   # reflection: det -1
    assert not rot.is_rotation(2 * np.eye(3))
    assert not rot.is_rotation(np.eye(3) + 1e-3)
    assert rot.is_rotation(np.eye(3) + 1e-8, tol=1e-6)
    m = np.stack([np.eye(3), np.full((3, 3), np.nan), np.diag([-1.0, -1.0, 1.0])])
    np.testing.assert_array_equal(rot.is_rotation(m), [True, False, True])
    assert rot.is_rotation(rot.matrix_2d(1.0))


def _drifted(n_products=2000, seed=0):
    rng = np.random.default_rng(seed)
    m = np.eye(3)
    small = rot.from_axis_angle(rng.normal(size=3), 0.01).astype(np.float32)
    for _ in range(n_products):
        m = (m.astype(np.float32) @ small).astype(np.float64)
    return m


@pytest.mark.parametrize("method", ["svd", "gram-schmidt"])
def test_orthonormalize_repairs_drift(method):
    m = _drifted()
    assert not rot.is_rotation(m, tol=1e-6)
    r = rot.orthonormalize(m, method=method)
    assert rot.is_rotation(r, tol=1e-12)
    assert np.abs(r - m).max() < 1e-3


def test_orthonormalize_svd_is_nearest_and_fixes_reflection():
    rng = np.random.default_rng(3)
    r = SR.random(20, random_state=4).as_matrix()
    noisy = r + 1e-4 * rng.normal(size=r.shape)
    out = rot.orthonormalize(noisy)
    assert rot.is_rotation(out, tol=1e-12).all()
    # nearer (Frobenius) than the truth it came from
    d_out = np.linalg.norm(out - noisy, axis=(1, 2))
    assert np.all(d_out <= np.linalg.norm(r - noisy, axis=(1, 2)))
    refl = np.diag([1.0, 1.0, -1.0])
    assert rot.is_rotation(rot.orthonormalize(refl))
    assert rot.is_rotation(rot.orthonormalize(refl, method="gram-schmidt"))


def test_bad_input():
    with pytest.raises(ValueError, match="axis: zero-length axis at index"):
        rot.from_axis_angle([0.0, 0.0, 0.0], 1.0)
    with pytest.raises(ValueError, match=r"axis: zero-length axis at index \[1\]"):
        rot.from_axis_angle([[1.0, 0, 0], [0, 0, 0]], 1.0)
    with pytest.raises(ValueError, match=r"axis: expected shape \(\.\.\., 3\)"):
        rot.from_axis_angle([1.0, 0.0], 1.0)
    with pytest.raises(ValueError, match="angle: non-finite"):
        rot.matrix_2d([0.0, np.nan])
    with pytest.raises(ValueError, match=r"m: expected shape \(\.\.\., 3, 3\)"):
        rot.to_axis_angle(np.eye(4))
    with pytest.raises(ValueError, match=r"m: expected shape \(\.\.\., n, n\)"):
        rot.is_rotation(np.ones((3, 2)))
    with pytest.raises(ValueError, match="method"):
        rot.orthonormalize(np.eye(3), method="qr")
    with pytest.raises(ValueError, match="linearly dependent"):
        rot.orthonormalize(np.ones((3, 3)), method="gram-schmidt")
    with pytest.raises(ValueError, match="m: non-finite"):
        rot.orthonormalize(np.full((3, 3), np.inf))


# --------------------------------------------------------------------------- properties

@given(angles, angles)
def test_2d_is_the_3d_rotation_about_z(a, b):
    m3 = rot.from_axis_angle([0.0, 0.0, 1.0], a)
    np.testing.assert_allclose(m3[:2, :2], rot.matrix_2d(a), atol=1e-15)
    np.testing.assert_allclose(m3[2], [0.0, 0.0, 1.0], atol=1e-15)
    np.testing.assert_allclose(rot.matrix_2d(a) @ rot.matrix_2d(b), rot.matrix_2d(a + b),
                               atol=1e-13)


@given(axes, angles, axes, angles)
def test_products_of_rotations_are_rotations(a1, t1, a2, t2):
    m = rot.from_axis_angle(a1, t1) @ rot.from_axis_angle(a2, t2)
    assert rot.is_rotation(m, tol=1e-12)
    np.testing.assert_allclose(rot.from_axis_angle(a1, t1) @ rot.from_axis_angle(a1, -t1),
                               np.eye(3), atol=1e-14)


@given(axes, angles)
def test_rodrigues_fixes_the_axis_and_turns_the_right_way(axis, angle):
    m = rot.from_axis_angle(axis, angle)
    a = axis / np.linalg.norm(axis)
    np.testing.assert_allclose(m @ a, a, atol=1e-14)
    # right-hand rule: a vector u orthogonal to a goes to cos u + sin (a x u)
    u = np.cross(a, [1.0, 0, 0] if abs(a[0]) < 0.9 else [0, 1.0, 0])
    u /= np.linalg.norm(u)
    np.testing.assert_allclose(m @ u, np.cos(angle) * u + np.sin(angle) * np.cross(a, u),
                               atol=1e-14)


@given(arrays(np.float64, (3, 3), elements=st.floats(-2, 2, allow_nan=False)))
def test_orthonormalize_gives_rotations_and_is_idempotent(m):
    if abs(np.linalg.det(m)) < 1e-3:
        return                                    # rank-deficient: no unique nearest rotation
    r = rot.orthonormalize(m)
    assert rot.is_rotation(r, tol=1e-10)
    np.testing.assert_allclose(rot.orthonormalize(r), r, atol=1e-12)
    g = rot.orthonormalize(m, method="gram-schmidt")
    assert rot.is_rotation(g, tol=1e-9)
    # Gram-Schmidt keeps the direction of the first column
    np.testing.assert_allclose(g[:, 0], m[:, 0] / np.linalg.norm(m[:, 0]), atol=1e-9)


def test_orthonormalize_batches_2d_and_3d():
    rng = np.random.default_rng(5)
    m = rot.from_axis_angle(rng.normal(size=(4, 5, 3)), rng.uniform(-3, 3, (4, 5)))
    noisy = m + 1e-6 * rng.normal(size=m.shape)
    for method in ("svd", "gram-schmidt"):
        r = rot.orthonormalize(noisy, method=method)
        assert r.shape == (4, 5, 3, 3)
        assert rot.is_rotation(r, tol=1e-12).all()
        np.testing.assert_allclose(r, m, atol=1e-5)
    m2 = rot.matrix_2d(rng.uniform(-3, 3, 6)) * 1.01
    assert rot.is_rotation(rot.orthonormalize(m2), tol=1e-12).all()


def test_to_axis_angle_matches_scipy_rotvec():
    r = SR.random(500, random_state=6)
    axis, angle = rot.to_axis_angle(r.as_matrix())
    np.testing.assert_allclose(axis * angle[:, None], r.as_rotvec(), atol=1e-12)
    assert axis.shape == (500, 3) and angle.shape == (500,)


# ----------------------------------------------------------------------- conversions and kernels

ORDERS = ("xyz", "xzy", "yxz", "yzx", "zxy", "zyx", "xyx", "xzx", "yxy", "yzy", "zxz", "zyz")


@settings(max_examples=60, deadline=None)
@given(S.axes(), S.half_turn_angles)
def test_rotation_vector_round_trip_near_zero_and_pi(axis, angle):
    m = rot.from_axis_angle(axis, angle)
    r = rot.to_rotation_vector(m)
    assert abs(np.linalg.norm(r) - angle) < 1e-9
    np.testing.assert_allclose(rot.from_rotation_vector(r), m, atol=1e-12)
    if angle < np.pi - 1e-6:                       # below π the vector is unique
        np.testing.assert_allclose(r, axis * angle, atol=1e-9)
    # against scipy (its vector may be -r exactly at π)
    ref = SR.from_matrix(m).as_rotvec()
    np.testing.assert_allclose(SR.from_rotvec(ref).as_matrix(), rot.from_rotation_vector(r),
                               atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(S.vectors(3, 4.0), st.sampled_from(ORDERS), st.booleans())
def test_matrix_euler_round_trip_and_matches_quaternion_euler(angles, order, extrinsic):
    m = rot.from_euler(angles, order, extrinsic=extrinsic)
    np.testing.assert_allclose(m, quat.to_matrix(quat.from_euler(angles, order,
                                                                 extrinsic=extrinsic)),
                               atol=1e-13)
    back = rot.to_euler(m, order, extrinsic=extrinsic)
    np.testing.assert_allclose(rot.from_euler(back, order, extrinsic=extrinsic), m, atol=1e-12)
    ref = SR.from_euler(order.upper() if not extrinsic else order, angles).as_matrix()
    np.testing.assert_allclose(m, ref, atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(S.axes(5), S.vectors(5, 7.0))
def test_kernels_equal_the_validated_functions(axis, angle):
    m = rot.from_axis_angle(axis, angle)
    np.testing.assert_allclose(rot._from_axis_angle_impl(axis, angle), m, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(rot._to_rotation_vector_impl(m), rot.to_rotation_vector(m))
    np.testing.assert_array_equal(rot._to_euler_impl(m, "zxy", True),
                                  rot.to_euler(m, "ZXY", extrinsic=True))


def test_euler_gimbal_lock_and_bad_input():
    m = rot.from_euler([0.3, np.pi / 2, 0.0], "xyz")
    np.testing.assert_allclose(rot.from_euler(rot.to_euler(m), "xyz"), m, atol=1e-12)
    assert rot.to_euler(m)[2] == 0.0
    with pytest.raises(ValueError, match="order: expected one of"):
        rot.to_euler(np.eye(3), "xyw")
    with pytest.raises(ValueError, match=r"m: expected shape \(\.\.\., 3, 3\)"):
        rot.to_euler(np.eye(4))
    with pytest.raises(ValueError, match=r"angles: expected shape \(\.\.\., 3\)"):
        rot.from_euler([1.0, 2.0])
    with pytest.raises(ValueError, match="r: non-finite"):
        rot.from_rotation_vector([np.nan, 0.0, 0.0])


def test_options_are_keyword_only():
    with pytest.raises(TypeError):
        rot.is_rotation(np.eye(3), 1e-6)
    with pytest.raises(TypeError):
        rot.orthonormalize(np.eye(3), "svd")
    with pytest.raises(TypeError):
        rot.from_euler([0.0, 0, 0], "xyz", True)
    with pytest.raises(TypeError):
        rot.to_euler(np.eye(3), "xyz", True)
