"""Tests for animlib.dualquat: unit dual quaternions as rigid transforms."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings

from _strategies import rigid, unit_t, vectors
from animlib import dualquat as dq
from animlib import quaternion as quat


def _random_rigid(rng, n):
    q = quat.normalize(rng.normal(size=(n, 4)))
    t = rng.normal(scale=2.0, size=(n, 3))
    return q, t


def _matrix(q, t):
    m = np.zeros(q.shape[:-1] + (4, 4))
    m[..., :3, :3] = quat.to_matrix(q)
    m[..., :3, 3] = t
    m[..., 3, 3] = 1.0
    return m


def _same_dq(a, b, atol=1e-10):
    """Equal up to the double cover: a == b or a == -b."""
    return np.minimum(np.abs(a - b).max(axis=-1), np.abs(a + b).max(axis=-1)).max() < atol


@settings(max_examples=25, deadline=None)
@given(rigid(6))
def test_matrix_round_trip_and_translation(qt):
    q, t = qt
    m = _matrix(q, t)
    d = dq.from_matrix(m)
    np.testing.assert_allclose(dq.to_matrix(d), m, atol=1e-12)
    r2, t2 = dq.to_rotation_translation(d)
    np.testing.assert_allclose(t2, t, atol=1e-12)
    assert _same_dq(np.concatenate([r2, 0 * r2], -1), np.concatenate([q, 0 * q], -1))
    # a unit dual quaternion: |q_r| = 1 and q_r · q_d = 0
    np.testing.assert_allclose(np.linalg.norm(d[..., :4], axis=-1), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.einsum("...i,...i", d[..., :4], d[..., 4:]), 0.0, atol=1e-12)


@settings(max_examples=25, deadline=None)
@given(rigid(5), rigid(5), vectors((5, 3)))
def test_product_composes_like_matrices(a_qt, b_qt, p):
    (qa, ta), (qb, tb) = a_qt, b_qt
    a, b = dq.from_rotation_translation(qa, ta), dq.from_rotation_translation(qb, tb)
    np.testing.assert_allclose(dq.to_matrix(dq.mul(a, b)), _matrix(qa, ta) @ _matrix(qb, tb),
                               atol=1e-11)
    mp = np.einsum("nij,nj->ni", _matrix(qa, ta)[:, :3, :3], p) + ta
    np.testing.assert_allclose(dq.transform_point(a, p), mp, atol=1e-11)


@settings(max_examples=25, deadline=None)
@given(rigid(4), vectors((4, 4), 2.0), vectors((4, 3)))
def test_inverse_and_conjugates(qt, extra_dual, p):
    q, t = qt
    d = dq.from_rotation_translation(q, t)
    ident = dq.identity(4)
    assert _same_dq(dq.mul(d, dq.conj(d)), ident)        # unit: conj is the inverse
    np.testing.assert_allclose(dq.mul(d, dq.inv(d)), ident, atol=1e-12)
    # inverse of a non-unit dual quaternion too
    s = 2.5 * d + np.concatenate([np.zeros((4, 4)), extra_dual], -1)
    np.testing.assert_allclose(dq.mul(s, dq.inv(s)), ident, atol=1e-11)
    np.testing.assert_allclose(dq.dual_conj(dq.dual_conj(d)), d)
    np.testing.assert_allclose(dq.full_conj(d), dq.dual_conj(dq.conj(d)))
    # the full conjugate moves points: q̂ (1 + ε p) q̂⁺  →  1 + ε (R p + t)
    pt = np.concatenate([np.ones((4, 1)), np.zeros((4, 3)), np.zeros((4, 1)), p], -1)
    moved = dq.mul(dq.mul(d, pt), dq.full_conj(d))
    np.testing.assert_allclose(moved[..., 5:], dq.transform_point(d, p), atol=1e-11)


def test_normalize_projects_onto_unit_set():
    rng = np.random.default_rng(3)
    x = rng.normal(size=(10, 8))
    n = dq.normalize(x)
    np.testing.assert_allclose(np.linalg.norm(n[:, :4], axis=1), 1.0, atol=1e-13)
    np.testing.assert_allclose(np.einsum("ni,ni->n", n[:, :4], n[:, 4:]), 0.0, atol=1e-13)
    # already-unit input is unchanged
    d = dq.from_rotation_translation(*_random_rigid(rng, 3))
    np.testing.assert_allclose(dq.normalize(d), d, atol=1e-14)
    with pytest.raises(ValueError, match=r"dq: real part is zero at index \[1\]"):
        dq.normalize(np.array([[1.0] + [0] * 7, [0.0] * 4 + [1, 0, 0, 0]]))


def test_blend_sign_invariance_and_single_input():
    rng = np.random.default_rng(4)
    d = dq.from_rotation_translation(*_random_rigid(rng, 4))
    w = np.array([0.1, 0.4, 0.3, 0.2])
    b = dq.blend(d, w)
    flipped = d * np.array([1, -1, 1, -1])[:, None]
    np.testing.assert_allclose(dq.blend(flipped, w) * np.sign(b[0] * dq.blend(flipped, w)[0]),
                               b, atol=1e-12)
    # without hemisphere alignment the flipped blend is a different transform
    assert not np.allclose(dq.to_matrix(dq.blend(flipped, w, shortest=False)),
                           dq.to_matrix(b), atol=1e-3)
    np.testing.assert_allclose(dq.blend(d[1:2], [1.0]), d[1], atol=1e-14)
    np.testing.assert_allclose(dq.blend(np.stack([d[0], d[0]]), [0.3, 0.7]), d[0], atol=1e-14)


@settings(max_examples=25, deadline=None)
@given(rigid(1), rigid(1), unit_t)
def test_sclerp_endpoints_and_screw_property(a_qt, b_qt, t):
    a = dq.from_rotation_translation(*a_qt)[0]
    b = dq.from_rotation_translation(*b_qt)[0]
    assert _same_dq(dq.sclerp(a, b, 0.0), a)
    assert _same_dq(dq.sclerp(a, b, 1.0), b, atol=1e-9)
    # constant speed along a screw: the relative motion to t is (a⁻¹b)^t, and two
    # half steps make the whole: (a⁻¹ m)² = a⁻¹ b with m = sclerp(a, b, ½)
    m = dq.sclerp(a, b, 0.5)
    half = dq.mul(dq.conj(a), m)
    whole = dq.mul(dq.conj(a), b)
    assert _same_dq(dq.mul(half, half), whole, atol=1e-9)
    # the rotation part of ScLERP is slerp
    r = dq.sclerp(a, b, t)[:4]
    assert _same_dq(np.concatenate([r, r]), np.concatenate([quat.slerp(a[:4], b[:4], t)] * 2),
                    atol=1e-9)


def test_sclerp_pure_translation_and_half_turn():
    a = dq.identity()
    b = dq.from_rotation_translation([1.0, 0, 0, 0], [2.0, 0, 0])
    mid = dq.sclerp(a, b, 0.25)
    np.testing.assert_allclose(dq.to_rotation_translation(mid)[1], [0.5, 0, 0], atol=1e-14)
    # a half turn about z through the point (1, 0, 0): the midpoint is a quarter turn there
    half = quat.from_axis_angle([0.0, 0, 1], np.pi)
    c = dq.from_rotation_translation(half, [2.0, 0, 0])       # rotate, then shift (2,0,0)
    mid = dq.sclerp(a, c, 0.5)
    np.testing.assert_allclose(dq.transform_point(mid, [1.0, 0, 0]), [1.0, 0, 0], atol=1e-12)
    np.testing.assert_allclose(dq.transform_point(mid, [0.0, 0, 0]), [1.0, -1.0, 0], atol=1e-12)


def test_sclerp_shortest_flag():
    a = dq.identity()
    q = quat.from_axis_angle([0.0, 0, 1], 1.0)
    b = -dq.from_rotation_translation(q, [0.0, 0, 0])            # same transform, other sign
    short = dq.sclerp(a, b, 0.5)
    long = dq.sclerp(a, b, 0.5, shortest=False)
    _, _, _, _ = dq.to_screw(long)
    ang_short = 2 * np.arccos(min(1.0, abs(short[0])))
    ang_long = 2 * np.arccos(min(1.0, abs(long[0])))
    assert ang_short == pytest.approx(0.5)
    assert ang_long == pytest.approx(np.pi - 0.5)


def test_screw_round_trip():
    rng = np.random.default_rng(7)
    d = dq.from_rotation_translation(*_random_rigid(rng, 8))
    ang, pitch, axis, moment = dq.to_screw(d)
    np.testing.assert_allclose(np.linalg.norm(axis, axis=-1), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.einsum("ni,ni->n", axis, moment), 0.0, atol=1e-10)
    assert _same_dq(dq.from_screw(ang, pitch, axis, moment), d, atol=1e-10)


def test_bad_input_names_argument():
    with pytest.raises(ValueError, match="a: expected shape"):
        dq.mul(np.zeros(7), dq.identity())
    with pytest.raises(ValueError, match="t: expected shape"):
        dq.from_rotation_translation([1.0, 0, 0, 0], [1.0, 2.0])
    with pytest.raises(ValueError, match="q: zero quaternion"):
        dq.from_rotation_translation([0.0, 0, 0, 0], [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="non-finite"):
        dq.to_matrix([np.nan] + [0.0] * 7)
    with pytest.raises(ValueError, match="no inverse"):
        dq.inv([0.0] * 8)
