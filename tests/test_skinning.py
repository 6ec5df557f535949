"""Tests for animlib.skinning: rigid, LBS, DQS, log-matrix and spherical blending."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from _pipeline_strategies import angles, points, unit_quaternions, unit_vectors

from animlib import dualquat as dq
from animlib import quaternion as quat
from animlib import skinning as sk
from animlib.skeleton import _sqt_to_matrix_impl

ROTATION_METHODS = [sk.dqs, sk.log_matrix, sk.spherical]
ALL_METHODS = [sk.rigid, sk.lbs, *ROTATION_METHODS]


def _rigid(q, t):
    return _sqt_to_matrix_impl(np.ones(3), q, t)


def _random_case(rng, v=200, j=5, k=3, angle=np.pi):
    verts = rng.normal(size=(v, 3))
    joints = np.stack([rng.choice(j, size=k, replace=False) for _ in range(v)])
    w = rng.random((v, k)) + 0.05
    w /= w.sum(axis=1, keepdims=True)
    axes = rng.normal(size=(j, 3))
    q = quat.from_axis_angle(axes / np.linalg.norm(axes, axis=1, keepdims=True),
                             rng.uniform(-angle, angle, j))
    pal = _rigid(q, rng.normal(size=(j, 3)))
    return verts, joints, w, pal


def _ring(n=32, radius=1.0, x=0.0):
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.stack([np.full(n, x), radius * np.cos(a), radius * np.sin(a)], axis=1)


def _twist_palette(theta):
    pal = np.tile(np.eye(4), (2, 1, 1))
    pal[1, :3, :3] = quat.to_matrix(quat.from_axis_angle([1.0, 0, 0], theta))
    return pal


# ----------------------------------------------------------------- identities


@pytest.mark.parametrize("method", ALL_METHODS)
def test_bind_pose_returns_the_mesh(method):
    rng = np.random.default_rng(0)
    v, j, w, _ = _random_case(rng)
    n = rng.normal(size=v.shape)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    out, nout = method(v, j, w, np.tile(np.eye(4), (5, 1, 1)), n)
    np.testing.assert_allclose(out, v, atol=1e-13)
    np.testing.assert_allclose(nout, n, atol=1e-13)
    # a palette built from bind matrices: F(j) = A(j)
    bind = _random_case(rng)[3]
    pal = sk.palette(bind, np.linalg.inv(bind))
    np.testing.assert_allclose(method(v, j, w, pal), v, atol=1e-10)


@st.composite
def skin_cases(draw, max_vertices=12, n_joints=4, k=2):
    """Drawn vertices, influences (k distinct joints, positive convex weights) and a rigid
    palette of drawn rotations and translations."""
    nv = draw(st.integers(1, max_vertices))
    v = draw(points(nv))
    joints = np.array([draw(st.permutations(range(n_joints)))[:k] for _ in range(nv)])
    w = draw(hnp.arrays(np.float64, (nv, k), elements=st.floats(0.05, 1.0, width=64)))
    w /= w.sum(axis=1, keepdims=True)
    pal = _rigid(draw(unit_quaternions(n_joints)), draw(points(n_joints)))
    return v, joints, w, pal


@settings(max_examples=25, deadline=None)
@given(skin_cases(), st.integers(0, 3))
def test_one_joint_is_rigid(case, joint):
    v, j, w, pal = case
    j1 = np.full_like(j, joint)       # every influence on one joint
    expect = v @ pal[joint, :3, :3].T + pal[joint, :3, 3]
    for method in ALL_METHODS:
        np.testing.assert_allclose(method(v, j1, w, pal), expect, atol=1e-9,
                                   err_msg=method.__name__)


@settings(max_examples=25, deadline=None)
@given(skin_cases(), st.lists(st.booleans(), min_size=4, max_size=4))
def test_dqs_sign_invariance(case, flip):
    v, j, w, pal = case
    d = dq.from_matrix(pal)
    ref = sk.dqs(v, j, w, pal)
    np.testing.assert_allclose(sk.dqs(v, j, w, d), ref, atol=1e-9)
    flips = np.where(flip, -1.0, 1.0)
    np.testing.assert_allclose(sk.dqs(v, j, w, d * flips[:, None]), ref, atol=1e-9)


@settings(max_examples=30, deadline=None)
@given(angles(-3.0, 3.0), unit_vectors(), st.floats(0.2, 3.0))
def test_half_twisted_ring_dqs_keeps_the_radius_lbs_loses_cos_half(theta, axis, radius):
    """A ring around a bone axis, half on each of two joints, the second twisted by θ about
    the axis: DQS keeps every vertex at ``radius``, LBS pulls it to ``radius |cos(θ/2)|``."""
    a = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    helper = np.array([1.0, 0, 0]) if abs(axis[0]) < 0.9 else np.array([0, 1.0, 0])
    u = np.cross(axis, helper)
    u /= np.linalg.norm(u)
    w_ = np.cross(axis, u)
    ring = radius * (np.cos(a)[:, None] * u + np.sin(a)[:, None] * w_)
    pal = np.stack([np.eye(4), _rigid(quat.from_axis_angle(axis, theta), np.zeros(3))])
    j = np.tile([0, 1], (len(ring), 1))
    w = np.full((len(ring), 2), 0.5)
    r_dqs = np.linalg.norm(sk.dqs(ring, j, w, pal), axis=1)
    r_lbs = np.linalg.norm(sk.lbs(ring, j, w, pal), axis=1)
    np.testing.assert_allclose(r_dqs, radius, rtol=1e-9)
    np.testing.assert_allclose(r_lbs, radius * abs(np.cos(theta / 2)), rtol=1e-9, atol=1e-12)


def test_dqs_without_alignment_depends_on_the_signs():
    rng = np.random.default_rng(4)
    v, j, w, pal = _random_case(rng, v=60)
    d = dq.from_matrix(pal)
    ref = sk.dqs(v, j, w, pal)
    flips = np.where(rng.random(len(d)) < 0.5, -1.0, 1.0)
    flips[0], flips[1] = -1.0, 1.0
    # joints 0 and 1 changed their relative sign, so at most one of the two sign choices can
    # give the aligned result
    plain = sk.dqs(v, j, w, d, shortest=False)
    flipped = sk.dqs(v, j, w, d * flips[:, None], shortest=False)
    assert not (np.allclose(plain, ref, atol=1e-6) and np.allclose(flipped, ref, atol=1e-6))


@pytest.mark.parametrize("method", ROTATION_METHODS)
def test_small_rotations_agree_with_lbs(method):
    # the blends differ from LBS only at second order in the rotation angle
    rng = np.random.default_rng(1)
    errs = []
    for eps in (1e-2, 1e-3):
        v, j, w, pal = _random_case(np.random.default_rng(2), angle=eps)
        pal[:, :3, 3] *= eps
        errs.append(np.abs(method(v, j, w, pal) - sk.lbs(v, j, w, pal)).max())
    assert errs[1] < 1e-5
    assert errs[1] < errs[0] / 50          # quadratic: ×100 smaller for ×10 smaller angle
    del rng


def test_rotation_methods_move_vertices_rigidly():
    # DQS, log-matrix and spherical give each vertex a rigid motion: a vertex's
    # own blended transform preserves the distance of its neighbours
    rng = np.random.default_rng(5)
    v, j, w, pal = _random_case(rng, v=100)
    for method in ROTATION_METHODS:
        dv = 1e-6 * rng.normal(size=v.shape)
        moved = method(v + dv, j, w, pal) - method(v, j, w, pal)
        np.testing.assert_allclose(np.linalg.norm(moved, axis=1), np.linalg.norm(dv, axis=1),
                                   rtol=1e-4, err_msg=method.__name__)


# --------------------------------------------------------------- candy wrapper


@pytest.mark.parametrize("theta", [0.3, np.pi / 2, 2.0, np.pi, 4.0, 1.9 * np.pi])
def test_candy_wrapper_mid_ring(theta):
    v = _ring(48, radius=1.5)
    j = np.tile([0, 1], (len(v), 1))
    w = np.full((len(v), 2), 0.5)
    pal = _twist_palette(theta)
    r_lbs = np.linalg.norm(sk.lbs(v, j, w, pal)[:, 1:], axis=1)
    np.testing.assert_allclose(r_lbs, 1.5 * abs(np.cos(theta / 2)), atol=1e-12)
    for method in ROTATION_METHODS:
        r = np.linalg.norm(method(v, j, w, pal)[:, 1:], axis=1)
        np.testing.assert_allclose(r, 1.5, atol=1e-12, err_msg=method.__name__)


def test_twist_spreading_reduces_lbs_loss():
    theta = 0.9 * np.pi
    q = quat.from_axis_angle([1.0, 0, 0], theta)
    step = sk.twist_fraction(q, [1.0, 0, 0], 1 / 3)          # three helpers share it
    v = _ring(40)
    j = np.tile([0, 1], (len(v), 1))
    w = np.full((len(v), 2), 0.5)
    pal = np.tile(np.eye(4), (2, 1, 1))
    pal[1, :3, :3] = quat.to_matrix(step)
    r = np.linalg.norm(sk.lbs(v, j, w, pal)[:, 1:], axis=1)
    np.testing.assert_allclose(r, abs(np.cos(theta / 6)), atol=1e-12)
    # three steps compose to the whole twist
    total = quat.mul(quat.mul(step, step), step)
    assert min(np.abs(total - q).max(), np.abs(total + q).max()) < 1e-12


def test_swing_twist_decomposition():
    rng = np.random.default_rng(8)
    q = quat.normalize(rng.normal(size=(50, 4)))
    axis = np.array([0.0, 1.0, 0.0])
    swing, twist = sk.swing_twist(q, axis)
    np.testing.assert_allclose(quat.mul(swing, twist), q, atol=1e-12)
    np.testing.assert_allclose(twist[:, [1, 3]], 0.0, atol=1e-12)      # about the axis only
    np.testing.assert_allclose(swing[:, 2], 0.0, atol=1e-12)           # no component along it
    np.testing.assert_allclose(sk.twist_fraction(q, axis, 1.0), twist * np.sign(twist[:, :1]),
                               atol=1e-12)
    # a 180° swing: the twist is undefined and the identity is returned
    s, t = sk.swing_twist(quat.from_axis_angle([1.0, 0, 0], np.pi), axis)
    np.testing.assert_allclose(t, [1, 0, 0, 0], atol=1e-12)


def test_dqs_keeps_volume_under_twist_lbs_loses_it():
    # a closed tube: two rings plus caps is enough for the volume trend
    from animlib.lessons import models

    mesh = models.candy_cylinder(n_bones=2)
    pal = models.twist_palette(mesh, np.pi * 0.9)
    v0 = sk.mesh_volume(mesh.vertices, mesh.faces)
    v_lbs = sk.mesh_volume(sk.lbs(mesh.vertices, mesh.joints, mesh.weights, pal), mesh.faces)
    v_dqs = sk.mesh_volume(sk.dqs(mesh.vertices, mesh.joints, mesh.weights, pal), mesh.faces)
    assert v_lbs < 0.85 * v0
    assert abs(v_dqs - v0) < 0.02 * v0


def test_mesh_volume_of_a_cube():
    v = np.array([[x, y, z] for x in (0, 2) for y in (0, 2) for z in (0, 2)], float)
    f = np.array([[0, 2, 3], [0, 3, 1], [4, 5, 7], [4, 7, 6], [0, 1, 5], [0, 5, 4],
                  [2, 6, 7], [2, 7, 3], [0, 4, 6], [0, 6, 2], [1, 3, 7], [1, 7, 5]])[:, ::-1]
    assert sk.mesh_volume(v, f) == pytest.approx(8.0)


# ------------------------------------------------------------- scale, normals


@pytest.mark.parametrize("method", ROTATION_METHODS)
def test_two_phase_scale(method):
    # one scaled joint: the answer is the matrix itself, M v
    rng = np.random.default_rng(9)
    v, j, w, pal = _random_case(rng, v=30)
    pal[:, :3, :3] = pal[:, :3, :3] @ np.diag([1.5, 0.5, 2.0])
    one = np.zeros_like(j)
    np.testing.assert_allclose(method(v, one, w, pal), v @ pal[0, :3, :3].T + pal[0, :3, 3],
                               atol=1e-10)


def test_normals_follow_rotation_and_stay_unit():
    rng = np.random.default_rng(10)
    v, j, w, pal = _random_case(rng, v=40)
    n = rng.normal(size=v.shape)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    one = np.full_like(j, 1)
    for method in ALL_METHODS:
        _, nout = method(v, one, w, pal, n)
        np.testing.assert_allclose(nout, n @ pal[1, :3, :3].T, atol=1e-10)
        _, nout = method(v, j, w, pal, n)
        np.testing.assert_allclose(np.linalg.norm(nout, axis=1), 1.0, atol=1e-12)
    # a non-uniform scale: normals use the inverse transpose
    s = np.tile(np.eye(4), (2, 1, 1))
    s[:, 0, 0] = 3.0
    _, nout = sk.lbs(np.zeros((1, 3)), [[0]], [[1.0]], s, [[1.0, 1.0, 0.0]])
    np.testing.assert_allclose(nout, [[1 / np.sqrt(10), 3 / np.sqrt(10), 0.0]], atol=1e-12)


def test_rigid_takes_the_strongest_joint():
    v = np.array([[1.0, 0, 0], [0, 1.0, 0]])
    pal = np.tile(np.eye(4), (3, 1, 1))
    pal[1, :3, 3] = [10.0, 0, 0]
    pal[2, :3, 3] = [0, 10.0, 0]
    out = sk.rigid(v, [[1, 2], [1, 2]], [[0.6, 0.4], [0.3, 0.7]], pal)
    np.testing.assert_allclose(out, [[11.0, 0, 0], [0, 11.0, 0]])
    np.testing.assert_allclose(sk.rigid(v, [2, 1], None, pal), [[1.0, 10, 0], [10.0, 1, 0]])


def test_lbs_matrices_match_lbs():
    rng = np.random.default_rng(11)
    v, j, w, pal = _random_case(rng, v=20)
    m = sk.lbs_matrices(j, w, pal)
    np.testing.assert_allclose(np.einsum("vij,vj->vi", m[:, :, :3], v) + m[:, :, 3],
                               sk.lbs(v, j, w, pal), atol=1e-12)
    # the candy wrapper's blended matrix is singular at 180°
    m = sk.lbs_matrices([[0, 1]], [[0.5, 0.5]], _twist_palette(np.pi))
    assert abs(np.linalg.det(m[0, :, :3])) < 1e-12


# -------------------------------------------------------------------- weights


def test_weight_validation_names_the_vertex():
    j = np.array([[0, 1], [1, 2], [0, 2]])
    with pytest.raises(ValueError, match=r"weights: vertex 1 weights sum to 0\.9"):
        sk.validate_weights(j, [[0.5, 0.5], [0.5, 0.4], [1.0, 0.0]])
    with pytest.raises(ValueError, match="weights: vertex 2 has a negative weight"):
        sk.validate_weights(j, [[0.5, 0.5], [0.5, 0.5], [1.2, -0.2]])
    with pytest.raises(ValueError, match="joints: vertex 1 influence 1 refers to joint 2"):
        sk.validate_weights(j, [[0.5, 0.5], [0.5, 0.5], [1.0, 0.0]], n_joints=2)
    with pytest.raises(ValueError, match="joints: shape"):
        sk.validate_weights(j[:, :1], np.full((3, 2), 0.5))
    with pytest.raises(ValueError, match="weights: non-finite"):
        sk.lbs(np.zeros((3, 3)), j, [[0.5, 0.5], [np.nan, 0.5], [1.0, 0.0]],
               np.tile(np.eye(4), (3, 1, 1)))
    with pytest.raises(ValueError, match="vertices: expected shape"):
        sk.lbs(np.zeros((3, 2)), j, np.full((3, 2), 0.5), np.tile(np.eye(4), (3, 1, 1)))
    with pytest.raises(ValueError, match="palette: expected shape"):
        sk.lbs(np.zeros((3, 3)), j, np.full((3, 2), 0.5), np.eye(4))
    with pytest.raises(ValueError, match="weights: 3 rows but vertices has 2"):
        sk.lbs(np.zeros((2, 3)), j, np.full((3, 2), 0.5), np.tile(np.eye(4), (3, 1, 1)))
    # a zero-weight influence may carry any index (glTF pads with joint 0)
    sk.validate_weights([[0, 7]], [[1.0, 0.0]], n_joints=2)


def test_reflection_palette_is_rejected():
    pal = np.tile(np.eye(4), (2, 1, 1))
    pal[1, 0, 0] = -1.0
    for method in ROTATION_METHODS:
        with pytest.raises(ValueError, match="palette: matrix 1 has determinant"):
            method(np.zeros((1, 3)), [[0, 1]], [[0.5, 0.5]], pal)


def test_prune_and_dense_round_trip():
    rng = np.random.default_rng(12)
    dense = rng.random((30, 6)) * (rng.random((30, 6)) < 0.6)
    dense[:, 0] += 0.01
    dense /= dense.sum(axis=1, keepdims=True)
    j, w = sk.from_dense(dense)
    np.testing.assert_allclose(sk.to_dense(j, w, 6), dense, atol=1e-14)
    j2, w2 = sk.prune_weights(j, w, 2)
    assert j2.shape == (30, 2)
    np.testing.assert_allclose(w2.sum(axis=1), 1.0)
    assert np.all(w2[:, 0] >= w2[:, 1])
    top = np.sort(dense, axis=1)[:, ::-1][:, :2]
    np.testing.assert_allclose(w2, top / top.sum(axis=1, keepdims=True), atol=1e-14)
    sk.validate_weights(j2, w2, 6)
    with pytest.raises(ValueError, match="weights: vertex 0 has no positive weight"):
        sk.normalize_weights([[0.0, 0.0]])
    with pytest.raises(ValueError, match="k: must be a positive integer"):
        sk.prune_weights(j, w, 0)


def test_skin_dispatch():
    from animlib.lessons import models

    mesh = models.candy_cylinder()
    pal = models.twist_palette(mesh, 1.0)
    np.testing.assert_allclose(sk.skin(mesh, pal, "dqs"),
                               sk.dqs(mesh.vertices, mesh.joints, mesh.weights, pal))
    with pytest.raises(ValueError, match="method: unknown skinning method 'dq'"):
        sk.skin(mesh, pal, "dq")


# ------------------------------------------------------------------- checkers


def test_lbs_checker_verdicts():
    from animlib import check

    def no_translation(v, j, w, pal):
        m = np.einsum("vk,vkij->vij", w, pal[j])
        return np.einsum("vij,vj->vi", m[:, :3, :3], v)

    def stub(*args):
        raise NotImplementedError

    def by_hand(v, j, w, pal):           # Σ_k w_k M_jk v, written out (sk.lbs itself is refused)
        m = np.einsum("vk,vkij->vij", w, pal[j])
        return np.einsum("vij,vj->vi", m[:, :3, :3], v) + m[:, :3, 3]

    assert check.lbs(by_hand).passed
    assert check.lbs(sk.lbs).status == "failed"           # the exercise: write it yourself
    r = check.lbs(no_translation)
    failed = {s.name for s in r.subtests if not s.passed}
    assert r.status == "failed"
    assert any("translation" in name for name in failed)
    r = check.lbs(lambda v, j, w, pal: sk.dqs(v, j, w, pal))
    assert any("candy wrapper" in s.name and not s.passed for s in r.subtests)
    assert check.lbs(stub).status == "not attempted"


def test_dqs_blend_checker_verdicts():
    from animlib import check

    def kavan(d, w):         # divide by |real| only: the same transform as the reference
        s = np.where(d[:, :4] @ d[np.argmax(w), :4] < 0, -1.0, 1.0)
        b = (w * s) @ d
        return b / np.linalg.norm(b[:4])

    def no_alignment(d, w):
        b = w @ d
        return b / np.linalg.norm(b[:4])

    def no_normalise(d, w):
        s = np.where(d[:, :4] @ d[np.argmax(w), :4] < 0, -1.0, 1.0)
        return (w * s) @ d

    assert check.dqs_blend(lambda d, w: dq.blend(d, w)).status == "failed"   # write it yourself
    assert check.dqs_blend(kavan).passed
    bad = {s.name for s in check.dqs_blend(no_alignment).subtests if not s.passed}
    assert any("hemisphere" in n for n in bad)
    bad = {s.name for s in check.dqs_blend(no_normalise).subtests if not s.passed}
    assert any("normalise" in n for n in bad)


# ---------------------------------------------------------------------- views


def test_views_render_and_slider_changes_the_picture():
    from animlib.lessons import models
    from animlib import viz
    from animlib.viz import screenshot

    mesh = models.candy_cylinder(2, rings=21, segments=16)
    sv = viz.skinning_comparison(mesh, lambda a: models.twist_palette(mesh, a),
                                  methods=("lbs", "dqs"),
                                  measure=lambda m, v: f"{models.ring_radius(mesh, v, 10):.2f}")
    before = sv.image.copy()
    after = sv.set(angle=180.0)
    assert after.shape == before.shape and np.abs(after.astype(int) - before).mean() > 0.5
    assert "lbs: 0.00" in sv.label.value and "dqs: 0.50" in sv.label.value
    img = screenshot(viz.weights_view(mesh, 1))
    assert img.ndim == 3 and img.std() > 5


def test_skinning_views_choose_the_backend_and_paint_stripes(monkeypatch):
    from animlib.lessons import models
    from animlib import viz

    mesh = models.candy_cylinder(2, rings=21, segments=16)
    stripes = models.angle_stripes(mesh, 8)
    assert stripes.shape == (len(mesh.faces),) and set(np.unique(stripes)) == {0.0, 1.0}
    with pytest.raises(ValueError, match="stripes: an even integer"):
        models.angle_stripes(mesh, 3)
    fn = lambda a: models.twist_palette(mesh, a)                       # noqa: E731
    sv = viz.skinning_comparison(mesh, fn, methods=("dqs",), texture=stripes, value=0.0)
    assert sv.backend == "static"                                     # the tests' environment
    plain = viz.skinning_comparison(mesh, fn, methods=("dqs",), value=0.0)
    assert np.abs(sv.image.astype(int) - plain.image).mean() > 1.0     # the stripes show
    # the flip past 180° is invisible in the radius and visible in the stripes
    a, b = sv.set(angle=179.0), sv.set(angle=181.0)
    assert np.abs(a.astype(int) - b).mean() > 0.5
    with pytest.raises(ValueError, match="texture: expected shape"):
        viz.skinning_comparison(mesh, fn, texture=stripes[:-1])
    # in a live JupyterLab (trame) the scene is a notebook plotter, ready for the mouse
    live = viz.skinning_comparison(mesh, fn, methods=("lbs", "dqs"), jupyter_backend="trame")
    assert live.backend == "trame" and live.plotter.notebook
    assert live.set(angle=90.0).std() > 5                              # still a picture too


# ---------------------------------------------------------------- Influences


@pytest.mark.parametrize("method", ALL_METHODS)
def test_influences_give_the_same_result_bit_for_bit(method):
    rng = np.random.default_rng(21)
    v, j, w, pal = _random_case(rng, v=300, j=6, k=3)          # angles up to π: flips
    j[5, 2], w[5] = -1, [0.6, 0.4, 0.0]                          # an unused, invalid index
    nrm = rng.normal(size=v.shape)
    infl = sk.Influences(j, w, len(pal))
    ref = method(v, j, w, pal, nrm)
    got = method(v, infl, None, pal, nrm)
    for a, b in zip(ref, got, strict=True):
        assert np.array_equal(a, b)
    j[:] = 0                                                    # the cache holds a copy
    assert np.array_equal(method(v, infl, None, pal, nrm)[0], got[0])
    assert not infl.joints.flags.writeable and not infl.weights.flags.writeable


def test_dqs_with_influences_matches_a_per_vertex_reference():
    rng = np.random.default_rng(22)
    v, j, w, pal = _random_case(rng, v=60, j=5, k=3)
    d = dq.from_matrix(pal)
    d[1] *= -1.0                                                # a joint's other sign
    infl = sk.Influences(j, w, 5)
    got = sk.dqs(v, infl, None, d)
    for i in range(len(v)):                                     # slow, obvious reference
        piv = d[j[i, np.argmax(w[i])], :4]
        s = np.where(d[j[i], :4] @ piv < 0.0, -1.0, 1.0)
        b = (w[i, :, None] * s[:, None] * d[j[i]]).sum(axis=0)
        b /= np.linalg.norm(b[:4])
        np.testing.assert_allclose(got[i], dq.transform_point(b, v[i]), atol=1e-12)


def test_influences_bad_input():
    j = np.array([[0, 1], [1, 2]])
    with pytest.raises(ValueError, match="weights: vertex 1 weights sum to"):
        sk.Influences(j, [[0.5, 0.5], [0.5, 0.4]], 3)
    with pytest.raises(ValueError, match="joints: vertex 1 influence 1 refers to joint 2"):
        sk.Influences(j, np.full((2, 2), 0.5), 2)
    with pytest.raises(ValueError, match="n_joints: must be a positive integer"):
        sk.Influences(j, np.full((2, 2), 0.5), 0)
    infl = sk.Influences(j, np.full((2, 2), 0.5), 3)
    pal = np.tile(np.eye(4), (3, 1, 1))
    with pytest.raises(ValueError, match="weights: must be None when joints is an Influences"):
        sk.dqs(np.zeros((2, 3)), infl, np.full((2, 2), 0.5), pal)
    with pytest.raises(ValueError, match="palette: has 4 joints but the influences were built "
                                         "for 3"):
        sk.lbs(np.zeros((2, 3)), infl, None, np.tile(np.eye(4), (4, 1, 1)))
    with pytest.raises(ValueError, match="weights: 2 rows but vertices has 5"):
        sk.lbs(np.zeros((5, 3)), infl, None, pal)


def test_dqs_vanishing_blend_names_the_vertex_in_a_later_block(monkeypatch):
    from animlib.skinning import rotational

    monkeypatch.setattr(rotational, "_BLOCK", 4)                # several blocks
    q = quat.from_axis_angle([0.0, 0.0, 1.0], np.pi / 2)
    d = np.stack([dq.from_rotation_translation(q, np.zeros(3)),
                  -dq.from_rotation_translation(q, np.zeros(3))])
    j = np.zeros((10, 2), np.int64)
    j[:, 1] = 1
    w = np.tile([1.0, 0.0], (10, 1))
    w[6] = [0.5, 0.5]
    v = np.random.default_rng(3).normal(size=(10, 3))
    with pytest.raises(ValueError, match="blend of vertex 6 vanishes"):
        sk.dqs(v, j, w, d, shortest=False)
    got = sk.dqs(v, j, w, d)                                    # aligned: a rotation
    np.testing.assert_allclose(got, quat.rotate(q, v), atol=1e-12)
