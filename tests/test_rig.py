"""Tests for animlib.rig: twist (helper) joints inserted along a bone."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from animlib import rig
from animlib.lessons import models
from animlib import quaternion as quat
from animlib import skeleton as skel
from animlib import skinning as sk
from animlib.testing import assert_same_rotation
from _pipeline_strategies import angles, points, poses, scales, unit_quaternions

R = 0.5
X = np.array([1.0, 0.0, 0.0])


def _candy():
    return models.candy_cylinder(2, radius=R, length=4.0, rings=41, segments=32)


def _twist_pose(mesh, theta, joint=1):
    return mesh.skeleton.rest_pose().with_joint(joint, rotation=quat.from_axis_angle(X, theta))


def test_structure_and_topological_order():
    s = models.arm()
    r = rig.insert_twist_joints(s, "elbow", "wrist", 3)
    assert r.skeleton.names == ("shoulder", "elbow", "elbow_twist1", "elbow_twist2",
                                "elbow_twist3", "wrist", "hand")
    assert list(r.skeleton.parents) == [-1, 0, 1, 2, 3, 4, 5]
    assert list(r.index_map) == [0, 1, 5, 6]
    assert r.joint == 1 and r.child == 5 and list(r.helpers) == [2, 3, 4]
    old, new = s.bind_matrices(), r.skeleton.bind_matrices()
    np.testing.assert_allclose(new[r.index_map], old, atol=1e-15)
    # helpers evenly along the bone, with the joint's orientation
    a, b = old[1, :3, 3], old[2, :3, 3]
    np.testing.assert_allclose(new[r.helpers, :3, 3], a + np.outer([0.25, 0.5, 0.75], b - a),
                               atol=1e-15)
    np.testing.assert_allclose(new[r.helpers, :3, :3], np.broadcast_to(old[1, :3, :3],
                                                                       (3, 3, 3)), atol=1e-15)
    # the only child is found without naming it; helpers in the middle of a branching tree
    r2 = rig.insert_twist_joints(models.humanoid(), "l_elbow", n=2)
    h = r2.skeleton
    assert np.all(h.parents[1:] < np.arange(1, h.n_joints))
    assert h.names[h.parents[h.index("l_wrist")]] == "l_elbow_twist2"
    assert h.names[h.parents[h.index("l_elbow_twist1")]] == "l_elbow"


def _branching_skeleton(q, t, s):
    parents = [-1, 0, 1, 2, 1, 4, 3]
    return skel.Skeleton([f"j{i}" for i in range(len(parents))], parents, skel.Pose(s, q, t))


@settings(max_examples=25, deadline=None)
@given(unit_quaternions(7), points(7, bound=2.0), scales(7, lo=0.6, hi=1.5), st.integers(1, 5),
       poses(7, (3,), scaled=True))
def test_every_original_joint_keeps_its_model_transform(q, t, s, n, pose):
    sk_ = _branching_skeleton(q, t, s)
    assume(np.linalg.norm(sk_.bind.translation[4]) > 1e-3)   # the bone needs a length
    assume(np.all(np.linalg.norm(pose.translation[:, 4], axis=-1) > 1e-3))
    r = rig.insert_twist_joints(sk_, 1, 4, n)                 # a bone with a subtree below
    old = skel.forward_kinematics(sk_, pose)
    new = skel.forward_kinematics(r.skeleton, r.pose(pose))
    np.testing.assert_allclose(new[:, r.index_map], old, atol=1e-10)
    np.testing.assert_allclose(r.skeleton.bind_matrices()[r.index_map], sk_.bind_matrices(),
                               atol=1e-10)


@settings(max_examples=30, deadline=None)
@given(angles(-3.0, 3.0), angles(-1.5, 1.5), st.integers(1, 4))
def test_helpers_share_a_drawn_twist_equally_and_compose_to_it(theta, swing_angle, n):
    s = models.arm()
    r = rig.insert_twist_joints(s, "elbow", "wrist", n)
    swing = quat.from_axis_angle([0.0, 0.0, 1.0], swing_angle)
    q = quat.mul(swing, quat.from_axis_angle(X, theta))       # swing ⊗ twist about the bone
    p = r.pose(s.rest_pose().with_joint(2, rotation=q))
    step = quat.from_axis_angle(X, theta / (n + 1))
    for h in r.helpers:
        assert_same_rotation(p.rotation[h], step, atol=1e-10)
    chain = p.rotation[r.helpers[0]]
    for h in list(r.helpers[1:]) + [r.child]:
        chain = quat.mul(chain, p.rotation[h])
    assert_same_rotation(chain, q, atol=1e-10)


def test_helpers_carry_only_the_twist_in_equal_shares():
    s = models.arm()
    r = rig.insert_twist_joints(s, "elbow", "wrist", 3)
    theta = np.radians(120.0)
    swing = quat.from_axis_angle([0.0, 0.0, 1.0], np.radians(40.0))
    q = quat.mul(swing, quat.from_axis_angle(X, theta))       # swing ⊗ twist about the bone
    p = r.pose(s.rest_pose().with_joint(2, rotation=q))
    step = quat.from_axis_angle(X, theta / 4)
    for h in r.helpers:
        assert np.isclose(abs(quat.dot(p.rotation[h], step)), 1.0, atol=1e-12)
    # the chain of helpers and the child's new rotation compose to the old rotation
    chain = quat.mul(quat.mul(quat.mul(p.rotation[2], p.rotation[3]), p.rotation[4]),
                     p.rotation[5])
    assert np.isclose(abs(quat.dot(chain, q)), 1.0, atol=1e-12)
    # custom fractions: all of the twist on the helpers, none left at the child
    p1 = r.pose(s.rest_pose().with_joint(2, rotation=quat.from_axis_angle(X, theta)),
                fractions=[1 / 3, 2 / 3, 1.0])
    assert np.isclose(abs(p1.rotation[5, 0]), 1.0, atol=1e-12)


def test_bind_pose_skin_is_unchanged():
    candy = _candy()
    for n in (1, 4):
        r, m = rig.add_twist_joints(candy, "bone0", "bone1", n)
        pal = r.palette(candy.skeleton.rest_pose())
        for method in (sk.lbs, sk.dqs):
            np.testing.assert_allclose(method(m.vertices, m.joints, m.weights, pal),
                                       candy.vertices, atol=1e-12)
        np.testing.assert_allclose(m.bind_world[r.index_map], candy.bind_world, atol=1e-15)
        np.testing.assert_allclose(m.bind_world, r.skeleton.bind_matrices(), atol=1e-12)


def test_weights_are_convex_and_split_only_the_joint():
    candy = _candy()
    r = rig.insert_twist_joints(candy.skeleton, "bone0", "bone1", 4)
    j, w = r.weights(candy.vertices, candy.joints, candy.weights)
    sk.validate_weights(j, w, r.skeleton.n_joints, tol=1e-12)
    assert w.min() >= 0.0 and j.shape[1] == candy.joints.shape[1] + 1
    old = sk.to_dense(candy.joints, candy.weights, 2)
    new = sk.to_dense(j, w, r.skeleton.n_joints)
    nodes = [r.joint, *r.helpers]
    np.testing.assert_allclose(new[:, nodes].sum(axis=1), old[:, 0], atol=1e-12)
    np.testing.assert_allclose(new[:, r.child], old[:, 1], atol=1e-12)
    ring = new[:-2:32]                                       # one vertex per ring
    # at a helper's position its weight is ½ of the joint's share, with the node before
    u = candy.vertices[:-2:32, 0] / 2.0
    at = int(np.argmin(np.abs(u - r.positions[1])))
    np.testing.assert_allclose(ring[at, r.helpers[1]], 0.5 * old[at * 32, 0], atol=1e-12)
    np.testing.assert_allclose(ring[at, r.helpers[0]], 0.5 * old[at * 32, 0], atol=1e-12)


@pytest.mark.parametrize("n", [1, 2, 4])
def test_helpers_fix_the_lbs_candy_wrapper(n):
    candy = _candy()
    theta = np.pi
    mid = 20                                                 # the ring at the middle joint
    plain = sk.lbs(candy.vertices, candy.joints, candy.weights,
                   models.twist_palette(candy, theta))
    r0 = models.ring_radius(candy, plain, mid)
    assert np.isclose(r0, R * abs(np.cos(theta / 2)), atol=1e-12)          # collapsed
    r, m = rig.add_twist_joints(candy, "bone0", "bone1", n)
    v = sk.lbs(m.vertices, m.joints, m.weights, r.palette(_twist_pose(candy, theta)))
    got = models.ring_radius(candy, v, mid)
    # the mid ring blends the last helper (twist nθ/(n+1)) and the child (θ) half and half
    expected = R * np.cos(theta / (2 * (n + 1)))
    assert np.isclose(got, expected, atol=1e-12)
    if n == 4:
        assert got >= 0.9 * R
    # the ends still turn as before: the far cap follows the child
    np.testing.assert_allclose(v[-1], plain[-1], atol=1e-12)


def test_no_twist_means_the_same_lbs_as_before():
    candy = _candy()
    r, m = rig.add_twist_joints(candy, "bone0", "bone1", 3)
    bend = candy.skeleton.rest_pose().with_joint(
        1, rotation=quat.from_axis_angle([0.0, 0.0, 1.0], np.radians(70.0)))
    old = sk.lbs(candy.vertices, candy.joints, candy.weights, models.bend_palette(
        candy, np.radians(70.0)))
    new = sk.lbs(m.vertices, m.joints, m.weights, r.palette(bend))
    np.testing.assert_allclose(new, old, atol=1e-12)


def test_bad_input():
    s = models.arm()
    with pytest.raises(ValueError, match="child: joint 'hand' is not a child of 'elbow'"):
        rig.insert_twist_joints(s, "elbow", "hand", 2)
    with pytest.raises(ValueError, match="n: must be a positive integer"):
        rig.insert_twist_joints(s, "elbow", "wrist", 0)
    with pytest.raises(ValueError, match="n: must be a positive integer"):
        rig.insert_twist_joints(s, "elbow", "wrist", 1.5)
    with pytest.raises(ValueError, match="joint: no joint named 'knee'"):
        rig.insert_twist_joints(s, "knee", None, 1)
    with pytest.raises(ValueError, match="has zero length"):
        rig.insert_twist_joints(models.arm(lengths=(0.3, 0.0, 0.1)), "elbow", "wrist", 1)
    with pytest.raises(ValueError, match="child: joint 'chest' has 3 children"):
        rig.insert_twist_joints(models.humanoid(), "chest", None, 1)
    with pytest.raises(ValueError, match=r"names: element \[0\] 'hand' is already a joint"):
        rig.insert_twist_joints(s, "elbow", "wrist", 1, names=["hand"])
    with pytest.raises(ValueError, match="names: expected 2 helper names"):
        rig.insert_twist_joints(s, "elbow", "wrist", 2, names=["a"])
    with pytest.raises(ValueError, match=r"positions: element \[1\] is 1.0, outside \(0, 1\)"):
        rig.insert_twist_joints(s, "elbow", "wrist", 2, positions=[0.5, 1.0])
    with pytest.raises(ValueError, match=r"positions: element \[1\] \(0.3\) does not increase"):
        rig.insert_twist_joints(s, "elbow", "wrist", 2, positions=[0.5, 0.3])
    with pytest.raises(ValueError, match=r"fractions: expected shape \(2,\)"):
        rig.insert_twist_joints(s, "elbow", "wrist", 2, fractions=[0.5])
    with pytest.raises(ValueError, match="skeleton: expected a Skeleton"):
        rig.insert_twist_joints("arm", 1, 2, 1)
    r = rig.insert_twist_joints(s, "elbow", "wrist", 2)
    with pytest.raises(ValueError, match="pose: has 6 joints, the original skeleton 4"):
        r.pose(r.skeleton.rest_pose())
    with pytest.raises(ValueError, match=r"fractions: element \[0\] is -0.1, outside \[0, 1\]"):
        r.pose(s.rest_pose(), fractions=[-0.1, 0.5])
    zero = s.rest_pose().with_joint(2, translation=[0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="pose: the child joint 'wrist' has a zero translation"):
        r.pose(zero)
    v = np.zeros((3, 3))
    with pytest.raises(ValueError, match="weights: 2 rows but vertices has 3"):
        r.weights(v, [[1], [2]], [[1.0], [1.0]])
    with pytest.raises(ValueError, match="weights: vertex 1 weights sum to"):
        r.weights(v[:2], [[1], [2]], [[1.0], [0.5]])
    with pytest.raises(ValueError, match="blend_width: must be a positive number"):
        r.weights(v[:2], [[1], [2]], [[1.0], [1.0]], blend_width=0.0)
    with pytest.raises(ValueError, match="mesh: expected a SkinnedMesh with a skeleton"):
        rig.add_twist_joints(s, "elbow", "wrist", 1)


def test_weights_are_smooth_along_the_bone():
    s = models.arm()
    r = rig.insert_twist_joints(s, "elbow", "wrist", 4)
    du = 1.0 / 4000
    u = np.arange(-0.1, 1.1 + du / 2, du)
    pts = np.stack([0.3 + 0.25 * u, np.zeros_like(u), np.zeros_like(u)], axis=1)
    j, w = r.weights(pts, np.ones((len(u), 1), int), np.ones((len(u), 1)))
    dense = sk.to_dense(j, w, r.skeleton.n_joints)[:, [r.joint, *r.helpers]]
    width = 0.2                                              # the default: the spacing
    d1, d2 = np.diff(dense, axis=0), np.diff(dense, n=2, axis=0)
    # C¹ smoothstep pieces: |w'| ≤ 1.5 / width and |w''| ≤ 6 / width² (no kinks)
    assert np.abs(d1).max() <= 1.5 / width * du * (1 + 1e-9)
    assert np.abs(d2).max() <= 6.0 / width**2 * du**2 * (1 + 1e-6)
    assert np.abs(d1).max() > 1.4 / width * du               # the bound is not vacuous
    np.testing.assert_allclose(dense.sum(axis=1), 1.0, atol=1e-12)
    # a wider blend overlaps more nodes and stays convex
    j3, w3 = r.weights(pts, np.ones((len(u), 1), int), np.ones((len(u), 1)), blend_width=0.5)
    assert j3.shape[1] > 2 and w3.min() >= 0.0
    np.testing.assert_allclose(w3.sum(axis=1), 1.0, atol=1e-12)
