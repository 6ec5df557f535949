"""Tests for animlib.skeleton: validation, SQT ⇄ matrix, forward kinematics, model → local."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from animlib.skeleton import (
    Pose,
    Skeleton,
    _sqt_to_matrix_impl,
    forward_kinematics,
    matrix_to_sqt,
    model_to_local,
    sqt_to_matrix,
)
from animlib.testing import assert_same_rotation
from _pipeline_strategies import points, poses, scales, skeletons, unit_quaternions


def random_unit_quats(rng, shape):
    q = rng.normal(size=tuple(shape) + (4,))
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def random_skeleton(rng, n_joints, scale=False):
    parents = [-1] + [int(rng.integers(0, j)) for j in range(1, n_joints)]
    names = [f"j{j}" for j in range(n_joints)]
    s = rng.uniform(0.5, 2.0, (n_joints, 3)) if scale else np.ones((n_joints, 3))
    bind = Pose(s, random_unit_quats(rng, (n_joints,)), rng.normal(size=(n_joints, 3)))
    return Skeleton(names, parents, bind)


def reference_local(s, q, t):
    """T·R·S from scipy (independent of animlib.quaternion); q is (w, x, y, z)."""
    m = np.eye(4)
    m[:3, :3] = Rotation.from_quat(q[[1, 2, 3, 0]]).as_matrix() @ np.diag(s)
    m[:3, 3] = t
    return m


def reference_fk(skeleton, pose):
    """Per-joint recursion model(j) = model(parent) · local(j), one frame."""
    cache = {}

    def model(j):
        if j not in cache:
            local = reference_local(pose.scale[j], pose.rotation[j], pose.translation[j])
            p = int(skeleton.parents[j])
            cache[j] = local if p < 0 else model(p) @ local
        return cache[j]

    return np.stack([model(j) for j in range(skeleton.n_joints)])


# ---------------------------------------------------------------- SQT ⇄ matrix

def test_sqt_to_matrix_matches_reference():
    rng = np.random.default_rng(0)
    s = rng.uniform(0.2, 3, (50, 3))
    q = random_unit_quats(rng, (50,))
    t = rng.normal(size=(50, 3))
    m = sqt_to_matrix(s, q, t)
    ref = np.stack([reference_local(s[i], q[i], t[i]) for i in range(50)])
    np.testing.assert_allclose(m, ref, atol=1e-12)


def test_sqt_order_is_scale_then_rotate_then_translate():
    q = np.array([np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)])  # 90° about z
    m = sqt_to_matrix([2, 1, 1], q, [0, 0, 5])
    # x axis scaled by 2, rotated onto y, then lifted by 5 in z
    np.testing.assert_allclose(m @ [1, 0, 0, 1], [0, 2, 5, 1], atol=1e-12)


def test_sqt_broadcasts_leading_axes():
    rng = np.random.default_rng(1)
    q = random_unit_quats(rng, (7, 1))
    s = rng.uniform(0.5, 2.0, 3)
    t = rng.normal(size=(3, 3))
    m = sqt_to_matrix(s, q, t)
    assert m.shape == (7, 3, 4, 4)
    # every (i, k) entry is the one-by-one matrix of (s, q[i, 0], t[k]), from scipy
    ref = np.array([[reference_local(s, q[i, 0], t[k]) for k in range(3)] for i in range(7)])
    np.testing.assert_allclose(m, ref, atol=1e-12)


def test_matrix_to_sqt_round_trip_including_180_degrees():
    rng = np.random.default_rng(2)
    q = random_unit_quats(rng, (40,))
    # rotations of exactly 180° about several axes: the branchy case of from_matrix
    axes = rng.normal(size=(10, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    q[:10] = np.concatenate([np.zeros((10, 1)), axes], axis=1)
    q[10] = [0, 1, 0, 0]
    q[11] = [0, 0, 0, 1]
    s = rng.uniform(0.1, 4, (40, 3))
    t = rng.normal(size=(40, 3))
    s2, q2, t2 = matrix_to_sqt(sqt_to_matrix(s, q, t))
    np.testing.assert_allclose(s2, s, atol=1e-10)
    np.testing.assert_allclose(t2, t, atol=1e-12)
    # q and -q are the same rotation
    assert np.all(np.abs(np.abs(np.sum(q2 * q, axis=-1)) - 1) < 1e-9)
    assert np.all(q2[..., 0] >= 0)


def test_matrix_to_sqt_reflection_gives_negative_x_scale():
    m = np.diag([1.0, -1.0, 1.0, 1.0])
    s, q, t = matrix_to_sqt(m)
    assert s[0] < 0
    np.testing.assert_allclose(sqt_to_matrix(s, q, t), m, atol=1e-12)


def test_matrix_to_sqt_rejects_singular_scale():
    m = np.diag([1.0, 0.0, 1.0, 1.0])
    with pytest.raises(ValueError, match="singular scale"):
        matrix_to_sqt(m)


def test_sqt_to_matrix_rejects_bad_input():
    with pytest.raises(ValueError, match="rotation"):
        sqt_to_matrix(np.ones(3), [1, 1, 0, 0], np.zeros(3))
    with pytest.raises(ValueError, match="translation"):
        sqt_to_matrix(np.ones(3), [1, 0, 0, 0], np.zeros(2))
    with pytest.raises(ValueError, match="scale.*non-finite"):
        sqt_to_matrix([1, np.nan, 1], [1, 0, 0, 0], np.zeros(3))


# ---------------------------------------------------------------- Pose

def test_pose_identity_and_indexing():
    p = Pose.identity(5, shape=(10,))
    assert p.shape == (10,) and p.n_joints == 5 and len(p) == 10
    assert p[3].shape == () and p[2:6].shape == (4,)
    assert p.joints([0, 2]).n_joints == 2 and p.joints(1).shape == (10,)
    np.testing.assert_array_equal(p.matrices(), np.broadcast_to(np.eye(4), (10, 5, 4, 4)))


def test_pose_broadcasts_fields():
    p = Pose(np.ones((3, 3)), np.tile([1.0, 0, 0, 0], (8, 3, 1)), np.zeros((1, 3, 3)))
    assert p.scale.shape == (8, 3, 3) and p.translation.shape == (8, 3, 3)
    p.scale[0, 0, 0] = 5  # materialised copies, writable, not shared
    assert p.scale[1, 0, 0] == 1


def test_pose_with_joint_and_stack():
    p = Pose.identity(3, shape=4)
    q = np.array([0.0, 1.0, 0.0, 0.0])
    p2 = p.with_joint(1, rotation=q)
    np.testing.assert_array_equal(p2.rotation[:, 1], np.tile(q, (4, 1)))
    np.testing.assert_array_equal(p.rotation[:, 1], np.tile([1.0, 0, 0, 0], (4, 1)))
    assert Pose.stack([p, p2]).shape == (2, 4)


def test_pose_rejects_bad_shapes():
    with pytest.raises(ValueError, match="rotation"):
        Pose(np.ones((3, 3)), np.ones((3, 3)), np.zeros((3, 3)))
    with pytest.raises(ValueError, match="do not broadcast"):
        Pose(np.ones((3, 3)), np.ones((4, 4)), np.zeros((3, 3)))
    with pytest.raises(IndexError):
        Pose.identity(2)[0]


# ---------------------------------------------------------------- Skeleton validation

def test_skeleton_queries():
    #        0
    #      /   \
    #     1     4
    #    / \
    #   2   3
    sk = Skeleton(["root", "a", "b", "c", "d"], [-1, 0, 1, 1, 0])
    assert sk.n_joints == 5 and sk.index("c") == 3
    np.testing.assert_array_equal(sk.children("a"), [2, 3])
    np.testing.assert_array_equal(sk.depth, [0, 1, 2, 2, 1])
    assert [lv.tolist() for lv in sk.levels] == [[0], [1, 4], [2, 3]]
    np.testing.assert_array_equal(sk.chain("c"), [0, 1, 3])
    np.testing.assert_array_equal(sk.chain("c", start="a"), [1, 3])
    np.testing.assert_array_equal(sk.chain("a", start="a"), [1])
    np.testing.assert_array_equal(sk.descendants("a"), [2, 3])
    np.testing.assert_array_equal(sk.descendants(0), [1, 2, 3, 4])
    with pytest.raises(ValueError, match="not an ancestor"):
        sk.chain("c", start="d")
    with pytest.raises(ValueError, match="no joint named 'zz'"):
        sk.index("zz")


@pytest.mark.parametrize(
    "names, parents, match",
    [
        (["a", "b", "a"], [-1, 0, 1], "duplicate name 'a'"),
        (["a", "b"], [0, 0], "no root"),
        (["a", "b", "c"], [-1, -1, 0], "2 roots"),
        (["a", "b", "c"], [1, -1, 1], "root must be joint 0"),
        (["a", "b", "c"], [-1, 2, 1], "cycle 'b'\\[1\\] -> 'c'\\[2\\] -> 'b'\\[1\\]"),
        (["a", "b", "c"], [-1, 1, 0], "cycle 'b'\\[1\\] -> 'b'\\[1\\]"),
        (["a", "b", "c"], [-1, 2, 0], "stored after it; joints must be in topological order"),
        (["a", "b"], [-1, 5], "out of range"),
        (["a", "b"], [-1, -3], "only the root may be negative"),
        (["a", "b"], [-1], "to match names"),
        (["a", ""], [-1, 0], "non-empty str"),
        (["a", "b"], [-1, 0.5], "integers"),
    ],
)
def test_skeleton_validation_errors(names, parents, match):
    with pytest.raises(ValueError, match=match):
        Skeleton(names, parents)


def test_skeleton_rejects_bad_bind_pose():
    with pytest.raises(ValueError, match="bind_pose: expected 2 joints"):
        Skeleton(["a", "b"], [-1, 0], Pose.identity(3))
    with pytest.raises(ValueError, match="bind_pose: expected 2 joints and no frame axes"):
        Skeleton(["a", "b"], [-1, 0], Pose.identity(2, shape=3))
    bad = Pose(np.ones((2, 3)), np.full((2, 4), 0.9), np.zeros((2, 3)))
    with pytest.raises(ValueError, match="bind_pose.rotation.*not unit"):
        Skeleton(["a", "b"], [-1, 0], bad)


# ---------------------------------------------------------------- forward kinematics

@st.composite
def skeleton_and_poses(draw, frames=3):
    scaled = draw(st.booleans())
    sk = draw(skeletons(max_joints=12, scaled=scaled))
    return sk, draw(poses(sk.n_joints, (frames,), scaled=scaled))


@settings(max_examples=30, deadline=None)
@given(skeleton_and_poses())
def test_fk_matches_per_joint_reference_on_random_skeletons(case):
    sk, pose = case
    n, F = sk.n_joints, pose.shape[0]
    got = forward_kinematics(sk, pose)
    assert got.shape == (F, n, 4, 4)
    for f in range(F):
        np.testing.assert_allclose(got[f], reference_fk(sk, pose[f]), atol=1e-10)
    # model_to_local inverts it (up to q ≡ −q)
    back = model_to_local(sk, got)
    assert_same_rotation(back.rotation, pose.rotation, atol=1e-8)
    np.testing.assert_allclose(back.translation, pose.translation, atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(scales(5, lo=0.1, hi=4.0), unit_quaternions(5), points(5))
def test_sqt_matrix_round_trip_property(s, q, t):
    m = sqt_to_matrix(s, q, t)
    np.testing.assert_allclose(m, np.stack([reference_local(s[i], q[i], t[i]) for i in range(5)]),
                               atol=1e-12)
    s2, q2, t2 = matrix_to_sqt(m)
    np.testing.assert_allclose(s2, s, rtol=1e-9)
    np.testing.assert_allclose(t2, t, atol=1e-12)
    assert_same_rotation(q2, q, atol=1e-9)
    assert np.all(q2[..., 0] >= 0)
    # the unvalidated kernel is the same function
    np.testing.assert_array_equal(_sqt_to_matrix_impl(s, q, t), m)


@settings(max_examples=20, deadline=None)
@given(unit_quaternions(), points(), st.integers(1, 6))
def test_rest_pose_and_identity_take_a_shape(q, t, frames):
    sk = Skeleton(["a", "b"], [-1, 0], Pose(np.ones((2, 3)), np.stack([q, q]), np.stack([t, t])))
    rest = sk.rest_pose(shape=(frames,))
    assert rest.shape == (frames,)
    np.testing.assert_array_equal(rest.rotation, np.broadcast_to(sk.bind.rotation, (frames, 2, 4)))
    ident = Pose.identity(2, shape=frames)
    np.testing.assert_array_equal(forward_kinematics(sk, ident), np.broadcast_to(np.eye(4),
                                                                              (frames, 2, 4, 4)))
    with pytest.raises(TypeError):
        sk.rest_pose((frames,))           # the shape is keyword-only


def test_rotating_one_joint_moves_exactly_its_descendants():
    rng = np.random.default_rng(5)
    sk = random_skeleton(rng, 15)
    j = 3
    q = np.array([np.cos(0.4), np.sin(0.4), 0, 0])
    before = forward_kinematics(sk, sk.bind)[:, :3, 3]
    after = forward_kinematics(sk, sk.bind.with_joint(j, rotation=q))[:, :3, 3]
    moved = np.flatnonzero(np.linalg.norm(after - before, axis=1) > 1e-9)
    desc = sk.descendants(j)
    # each descendant moves unless it sits on the rotation axis through j (not for random data)
    np.testing.assert_array_equal(moved, desc)


def test_fk_accepts_local_matrices_and_root_transform():
    rng = np.random.default_rng(6)
    sk = random_skeleton(rng, 8)
    pose = Pose(np.ones((4, 8, 3)), random_unit_quats(rng, (4, 8)), rng.normal(size=(4, 8, 3)))
    a = forward_kinematics(sk, pose)
    b = forward_kinematics(sk, pose.matrices())
    np.testing.assert_allclose(a, b, atol=1e-14)
    root = sqt_to_matrix(np.ones(3), random_unit_quats(rng, ()), [1.0, 2.0, 3.0])
    c = forward_kinematics(sk, pose, root_transform=root)
    np.testing.assert_allclose(c, root @ a, atol=1e-12)


def test_fk_rejects_wrong_joint_count():
    sk = Skeleton(["a", "b"], [-1, 0])
    with pytest.raises(ValueError, match="expected 2 joints"):
        forward_kinematics(sk, Pose.identity(3))
    with pytest.raises(ValueError, match="skeleton"):
        forward_kinematics("not a skeleton", Pose.identity(2))


def test_bind_and_inverse_bind_matrices():
    rng = np.random.default_rng(7)
    sk = random_skeleton(rng, 12, scale=True)
    b = sk.bind_matrices()
    np.testing.assert_allclose(b, reference_fk(sk, sk.bind), atol=1e-10)
    np.testing.assert_allclose(b @ sk.inverse_bind_matrices(), np.broadcast_to(np.eye(4), b.shape),
                               atol=1e-9)


def test_zero_length_bones_and_single_joint():
    sk = Skeleton(["a", "b", "c"], [-1, 0, 1])  # identity bind: every bone has length 0
    np.testing.assert_array_equal(sk.bone_lengths(), [0, 0, 0])
    np.testing.assert_allclose(sk.bind_matrices(), np.broadcast_to(np.eye(4), (3, 4, 4)))
    one = Skeleton(["only"], [-1])
    assert forward_kinematics(one, Pose.identity(1, shape=5)).shape == (5, 1, 4, 4)


# ---------------------------------------------------------------- model → local

def test_model_to_local_inverts_fk():
    rng = np.random.default_rng(8)
    sk = random_skeleton(rng, 20, scale=True)
    F = 6
    pose = Pose(rng.uniform(0.5, 2, (F, 20, 3)), random_unit_quats(rng, (F, 20)),
                rng.normal(size=(F, 20, 3)))
    back = model_to_local(sk, forward_kinematics(sk, pose))
    # local(j) = model(parent)^-1 model(j) recovers T·R·S exactly, even with non-uniform scale
    np.testing.assert_allclose(back.translation, pose.translation, atol=1e-9)
    np.testing.assert_allclose(back.scale, pose.scale, atol=1e-9)
    dots = np.abs(np.sum(back.rotation * pose.rotation, axis=-1))
    np.testing.assert_allclose(dots, 1, atol=1e-9)


def test_subset_keeps_bind_positions():
    rng = np.random.default_rng(9)
    sk = random_skeleton(rng, 10)
    keep = [0, 2, 5, 9]
    sub = sk.subset([sk.names[k] for k in keep])
    full = sk.bind_positions()
    np.testing.assert_allclose(sub.bind_positions(), full[np.unique(keep)], atol=1e-10)


# ---------------------------------------------------------------- the skeleton view

def test_view_joint_explorer_and_clip_player_change_the_picture():
    from animlib import viz
    from animlib.lessons import models

    sk = models.humanoid()
    v = viz.joint_explorer(sk, ["l_shoulder", "l_elbow"])
    before = v.image.copy()
    after = v.set(l_shoulder=60)
    assert (before != after).any(axis=-1).mean() > 0.002
    np.testing.assert_array_equal(v.state["moved"], sk.descendants("l_shoulder"))
    # the drawn model matrices are FK of the slider pose: the hand moved, the head did not
    bind = sk.bind_positions()
    moved = np.linalg.norm(v.state["model"][:, :3, 3] - bind, axis=1)
    assert moved[sk.index("l_hand")] > 0.1 and moved[sk.index("head")] < 1e-12
    p = viz.clip_player(sk, models.wave(), fps=10)
    first = p.image.copy()
    assert (first != p.set(frame=3)).any()
    assert p.state["frames"].shape == (10, sk.n_joints, 4, 4) and p.times.shape == (10,)
    with pytest.raises(ValueError, match="no joint named"):
        viz.joint_explorer(sk, ["tail"])


# ---------------------------------------------------------------- the exercise checkers

def _chain(angles, lengths, cumulative=True):
    th = np.cumsum(angles) if cumulative else np.asarray(angles)
    p = np.zeros((len(angles) + 1, 2))
    p[1:, 0] = np.cumsum(lengths * np.cos(th))
    p[1:, 1] = np.cumsum(lengths * np.sin(th))
    return p


def _loop_fk(parents, local, mode="right"):
    m = np.empty_like(local)
    for j, p in enumerate(parents):
        if p < 0:
            m[j] = local[j]
        elif mode == "right":
            m[j] = m[p] @ local[j]
        elif mode == "reversed":
            m[j] = local[j] @ m[p]
        else:  # previous joint instead of the parent
            m[j] = m[j - 1] @ local[j]
    return m


def _stub(*args):
    raise NotImplementedError


def test_chain_fk_checker():
    from animlib import check

    assert check.chain_fk(_chain).passed
    bad = check.chain_fk(lambda a, l: _chain(a, l, cumulative=False))
    assert bad.status == "failed"
    failed = {s.name for s in bad.subtests if not s.passed}
    assert "a joint's rotation moves all its descendants" in failed
    assert check.chain_fk(_stub).status == "not attempted"


def test_forward_kinematics_checker():
    from animlib import check

    assert check.forward_kinematics(_loop_fk).passed
    rev = check.forward_kinematics(lambda p, m: _loop_fk(p, m, "reversed"))
    assert not next(s for s in rev.subtests if s.name.startswith("order")).passed
    prev = check.forward_kinematics(lambda p, m: _loop_fk(p, m, "previous"))
    assert [s.passed for s in prev.subtests] == [True, True, False]  # only the tree catches it
    assert check.forward_kinematics(_stub).status == "not attempted"
