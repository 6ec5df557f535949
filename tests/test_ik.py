"""Tests for animlib.ik: analytic two-bone and 7-DOF arm, CCD, DLS, FABRIK."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from animlib import ik
from animlib import quaternion as quat
from animlib.skeleton import Pose, Skeleton, forward_kinematics

AX = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}


def bench_chain(limit=np.pi):
    """The benchmark's 6-joint chain: axes z, y, y, z, y, z; unit links along z."""
    joints = [ik.Hinge(AX[a], -limit, limit) for a in "zyyzyz"] + [ik.Fixed()]
    offsets = np.array([[0.0, 0.0, 0.0]] + [[0.0, 0.0, 1.0]] * 6)
    return ik.Chain(offsets, joints)


def reachable_targets(chain, n, seed):
    rng = np.random.default_rng(seed)
    th = rng.uniform(chain.lower, chain.upper, (n, chain.n_dofs))
    return chain.forward(th)["effector"]


def arm_skeleton():
    names = ["root", "shoulder", "elbow", "wrist", "hand"]
    t = np.array([[0, 1.4, 0], [0.2, 0, 0], [0.3, 0, 0], [0.25, 0, 0], [0.08, 0, 0]], float)
    bind = Pose(np.ones((5, 3)), quat.identity((5,)), t)
    return Skeleton(names, [-1, 0, 1, 2, 3], bind)


# ----------------------------------------------------------------- two-bone

def random_limbs(n, seed, reach_frac=(0.05, 0.95)):
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(n, 3))
    b = a + rng.normal(size=(n, 3))
    c = b + rng.normal(size=(n, 3))
    l1 = np.linalg.norm(b - a, axis=-1)
    l2 = np.linalg.norm(c - b, axis=-1)
    lo, hi = np.abs(l1 - l2), l1 + l2
    d = lo + rng.uniform(*reach_frac, n) * (hi - lo)
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=-1, keepdims=True)
    t = a + d[:, None] * u
    pole = a + 3 * rng.normal(size=(n, 3))
    return a, b, c, t, pole, l1, l2


def test_two_bone_reaches_with_elbow_in_pole_plane():
    a, b, c, t, pole, l1, l2 = random_limbs(5000, 0)
    r = ik.two_bone(a, t, pole, mid=b, end=c)
    assert r.reached.all()
    assert r.error.max() <= 1e-9
    assert np.allclose(np.linalg.norm(r.mid - a, axis=-1), l1, atol=1e-12)
    assert np.allclose(np.linalg.norm(r.end - r.mid, axis=-1), l2, atol=1e-12)
    n = np.cross(t - a, pole - a)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    assert np.abs(np.einsum("ij,ij->i", r.mid - a, n)).max() <= 1e-9
    # on the pole's side of the root→target line
    u = (t - a) / np.linalg.norm(t - a, axis=-1, keepdims=True)
    off = (r.mid - a) - np.einsum("ij,ij->i", r.mid - a, u)[:, None] * u
    assert (np.einsum("ij,ij->i", off, pole - a) >= -1e-9).all()
    # the returned rotations move the limb to the returned positions
    c2 = a + np.einsum("nij,nj->ni", r.root_rotation,
                       (b - a) + np.einsum("nij,nj->ni", r.mid_rotation, c - b))
    assert np.allclose(c2, r.end, atol=1e-12)
    for R in (r.root_rotation, r.mid_rotation):
        assert np.allclose(R @ np.swapaxes(R, -1, -2), np.eye(3), atol=1e-12)
        assert np.allclose(np.linalg.det(R), 1.0)


def test_two_bone_two_answers_from_the_pole():
    a, b, c = np.zeros(3), np.array([1.0, 0, 0]), np.array([2.0, 0, 0])
    t = np.array([1.2, 0.0, 0.0])
    up = ik.two_bone(a, t, [0, 5, 0], mid=b, end=c)
    down = ik.two_bone(a, t, [0, -5, 0], mid=b, end=c)
    assert up.reached and down.reached
    assert up.mid[1] > 0.5 and down.mid[1] < -0.5
    assert np.allclose(up.mid * [1, -1, 1], down.mid, atol=1e-12)


def test_two_bone_vectorised_1e5():
    a, b, c, t, pole, *_ = random_limbs(100_000, 1)
    r = ik.two_bone(a, t, pole, mid=b, end=c)
    assert r.end.shape == (100_000, 3) and r.root_rotation.shape == (100_000, 3, 3)
    assert r.error.max() <= 1e-9


def test_two_bone_unreachable_stretches_without_nan():
    a, b, c = np.zeros(3), np.array([0.0, 1, 0]), np.array([0.0, 2, 0])
    r = ik.two_bone(a, [10.0, 0, 0], [0, 0, 1], mid=b, end=c)
    assert not r.reached
    assert np.allclose(r.end, [2, 0, 0]) and np.allclose(r.mid, [1, 0, 0])
    assert np.isclose(r.error, 8.0)
    # too close for unequal bones: folded as far as possible, on the target's line
    r = ik.two_bone(a, [0.1, 0, 0], [0, 0, 1], mid=[0, 2, 0], end=[0, 3, 0])
    assert not r.reached and np.allclose(r.end, [1, 0, 0])


def test_two_bone_soft_limit_is_continuous_and_keeps_reached_targets():
    a, b, c = np.zeros(3), np.array([0.0, 1, 0]), np.array([0.0, 2, 0])
    d = np.linspace(0.5, 3.0, 501)
    t = d[:, None] * np.array([1.0, 0, 0])
    hard = ik.two_bone(a, t, [0, 0, 1], mid=b, end=c)
    soft = ik.two_bone(a, t, [0, 0, 1], mid=b, end=c, soft=0.3)
    x = soft.end[:, 0]
    assert np.all(np.diff(x) > 0)                     # still moving towards the target
    assert np.all(x < 2.0)                            # never snaps onto full extension
    assert np.abs(np.diff(x)).max() < 2 * (d[1] - d[0])
    inner = d <= 1.7 - 1e-9
    assert np.allclose(soft.end[inner], hard.end[inner])
    assert np.abs(np.diff(hard.end[:, 0])).max() < 2 * (d[1] - d[0])


@pytest.mark.parametrize("mid,end,target", [
    ([0, 0, 0], [0, 2, 0], [0.5, 0, 0]),       # zero-length first bone
    ([0, 1, 0], [0, 1, 0], [0.5, 0, 0]),       # zero-length second bone
    ([0, 0, 0], [0, 0, 0], [0.5, 0, 0]),       # both zero
    ([0, 1, 0], [0, 2, 0], [0, 0, 0]),         # target at the root
    ([0, 1, 0], [0, 2, 0], [0, 2, 0]),         # already there, straight
    ([0, 1, 0], [0, 2, 0], [0, -2, 0]),        # straight, target behind
])
def test_two_bone_degenerate_cases_are_finite(mid, end, target):
    r = ik.two_bone(np.zeros(3), target, [1, 0, 0], mid=mid, end=end)
    for x in (r.mid, r.end, r.root_rotation, r.mid_rotation, r.error):
        assert np.all(np.isfinite(x))
    l1 = np.linalg.norm(mid)
    l2 = np.linalg.norm(np.subtract(end, mid))
    assert np.isclose(np.linalg.norm(r.mid), l1)
    assert np.isclose(np.linalg.norm(r.end - r.mid), l2)
    d = np.linalg.norm(target)
    if abs(l1 - l2) <= d <= l1 + l2:
        assert r.reached


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-3, 3), min_size=15, max_size=15))
def test_two_bone_property_lengths_and_best_distance(v):
    a, b, c, t, p = np.array(v).reshape(5, 3)
    r = ik.two_bone(a, t, p, mid=b, end=c)
    l1, l2 = np.linalg.norm(b - a), np.linalg.norm(c - b)
    assert np.isclose(np.linalg.norm(r.mid - a), l1, atol=1e-9)
    assert np.isclose(np.linalg.norm(r.end - r.mid), l2, atol=1e-9)
    d = np.linalg.norm(t - a)
    best = max(d - (l1 + l2), abs(l1 - l2) - d, 0.0)    # no limb does better than this
    assert r.error <= best + 1e-7


def test_two_bone_on_a_skeleton():
    sk = arm_skeleton()
    target = np.array([0.4, 1.2, 0.3])
    r = ik.two_bone(sk, target, [0.3, 1.4, -1.0], end="wrist")
    m = forward_kinematics(sk, r.pose)
    assert np.linalg.norm(m[3, :3, 3] - target) <= 1e-9
    assert r.converged
    assert np.allclose(m[2, :3, 3], r.mid)
    assert np.allclose(np.linalg.norm(r.pose.rotation, axis=-1), 1.0)
    untouched = [0, 3, 4]
    assert np.allclose(r.pose.rotation[untouched], sk.bind.rotation[untouched])


# ----------------------------------------------------------- iterative solvers

@pytest.mark.parametrize("solver", [ik.ccd, ik.dls])
def test_iterative_solvers_reach_the_benchmark_targets(solver):
    ch = bench_chain()
    t = reachable_targets(ch, 100, 7)
    r = solver(ch, t, tol=1e-4, max_iter=500)
    assert r.converged.mean() >= 0.99
    assert np.all(r.error[r.converged] <= 1e-4)
    assert np.allclose(ch.forward(r.angles)["effector"], r.positions[:, -1])
    assert r.history.shape[1] == 100 and np.all(np.isfinite(r.history))


def limited_ball_chain():
    """Ball, Hinge and Ball joints with limits, rest rotations and an end offset."""
    rest = np.stack([quat.to_matrix(quat.from_axis_angle(a, ang)) for a, ang in
                     [((0, 0, 1), 0.3), ((1, 0, 0), -0.2), ((0, 1, 0), 1.0), ((0.6, 0.8, 0), 0.5)]])
    return ik.Chain(np.array([[0.0, 0, 0], [0.3, 0.1, 0], [0.5, 0, 0.2], [0.4, 0, 0]]),
                    [ik.Ball((-1, -0.5, -2), (1, 0.5, 2)), ik.Hinge((0, 1, 1), -0.3, 2.0),
                     ik.Ball(), ik.Fixed()], rest=rest, end_offset=[0.1, 0.2, 0.0])


def reference_forward(chain, theta):
    """Joint by joint, DOF by DOF, with scipy-free Rodrigues matrices (one pose)."""
    R, p = np.eye(3), np.zeros(3)
    pos, piv, axes = [], [], []
    for i in range(chain.n_joints):
        p = p + R @ chain.offsets[i]
        R = R @ chain.rest[i]
        for k in np.flatnonzero(chain.dof_joint == i):
            a = R @ chain.dof_axis[k]
            piv.append(p)
            axes.append(a)
            R = quat.to_matrix(quat.from_axis_angle(a, theta[k])) @ R
        pos.append(p)
    return np.array(pos), np.array(piv), np.array(axes), p + R @ chain.end_offset, R


def test_forward_matches_a_joint_by_joint_reference():
    rng = np.random.default_rng(3)
    for ch in (bench_chain(), limited_ball_chain()):
        th = rng.uniform(-3, 3, (4, ch.n_dofs))
        f = ch.forward(th)
        for b in range(4):
            pos, piv, axes, eff, R = reference_forward(ch, th[b])
            assert np.allclose(f["positions"][b], pos, atol=1e-12)
            assert np.allclose(f["pivots"][b], piv, atol=1e-12)
            assert np.allclose(f["axes"][b], axes, atol=1e-12)
            assert np.allclose(f["effector"][b], eff, atol=1e-12)
            assert np.allclose(f["effector_rotation"][b], R, atol=1e-12)
        one = ch.forward(th[1])                     # the 2-d path for one pose
        assert all(np.allclose(one[k], f[k][1], atol=1e-14) for k in f)


@pytest.mark.parametrize("kw", [dict(), dict(accelerate=False), dict(damping=0.6, max_step=0.2)])
def test_ccd_one_call_per_target_equals_the_batch(kw):
    # one target runs on Python floats, a batch on arrays: the same arithmetic
    for ch, t in ((bench_chain(), reachable_targets(bench_chain(), 12, 5)),
                  (bench_chain(1.0), reachable_targets(bench_chain(), 12, 4)),   # limits bite
                  (limited_ball_chain(), np.random.default_rng(6).normal(size=(12, 3)))):
        batch = ik.ccd(ch, t, tol=1e-4, max_iter=300, **kw)
        for j in range(t.shape[0]):
            one = ik.ccd(ch, t[j], tol=1e-4, max_iter=300, **kw)
            assert one.iterations == batch.iterations[j]
            assert one.history.shape == (batch.iterations[j] + 1,)
            assert np.allclose(one.history, batch.history[: one.history.shape[0], j], atol=1e-9)
            assert np.allclose(one.angles, batch.angles[j], atol=1e-7)
            assert one.converged == batch.converged[j]


def test_dls_one_call_per_target_equals_the_batch():
    ch = limited_ball_chain()
    f = ch.forward(np.random.default_rng(8).uniform(-0.5, 0.5, (6, ch.n_dofs)))
    for G in (None, f["effector_rotation"]):
        batch = ik.dls(ch, f["effector"], target_rotation=G, max_iter=300)
        for j in range(6):
            one = ik.dls(ch, f["effector"][j], max_iter=300,
                         target_rotation=None if G is None else G[j])
            assert one.iterations == batch.iterations[j]
            assert np.allclose(one.angles, batch.angles[j], atol=1e-7)
            assert one.converged == batch.converged[j]


def test_ccd_leaves_a_dof_alone_when_the_effector_is_on_its_axis():
    # the benchmark chain's last DOF turns about the last bone: it cannot move the
    # effector, so CCD must not turn it by the angle of rounding noise
    ch = bench_chain()
    t = reachable_targets(ch, 20, 9)
    start = np.full(ch.n_dofs, 0.25)
    for r in (ik.ccd(ch, t, theta=start), ik.ccd(ch, t[3], theta=start)):
        assert np.all(r.angles[..., -1] == 0.25)
        assert np.all(r.converged)


def test_fabrik_reaches_random_targets():
    offsets = np.array([[0, 0, 0]] + [[0, 0, 1.0]] * 4)
    ch = ik.Chain(offsets)
    rng = np.random.default_rng(3)
    t = rng.normal(size=(200, 3))
    t *= (rng.uniform(0.1, 3.9, 200) / np.linalg.norm(t, axis=-1))[:, None]
    r = ik.fabrik(ch, t, tol=1e-4, max_iter=300)
    assert r.converged.mean() >= 0.99
    # the returned angles really produce the returned positions
    assert np.allclose(ik.chain_positions(ch, r.angles), r.positions, atol=1e-9)


def textbook_ccd(*args, **kw):
    return ik.ccd(*args, accelerate=False, **kw)


@pytest.mark.parametrize("solver", [ik.ccd, textbook_ccd, ik.dls])
def test_joint_limits_are_never_violated(solver):
    lo = np.array([-0.5, -0.2, 0.0, -1.0, -0.3, -2.0])
    hi = np.array([0.5, 0.9, 1.2, 1.0, 0.3, 2.0])
    joints = [ik.Hinge(AX[a], lw, up) for a, lw, up in zip("zyyzyz", lo, hi, strict=True)]
    ch = ik.Chain(np.array([[0, 0, 0]] + [[0, 0, 1.0]] * 6), joints + [ik.Fixed()])
    rng = np.random.default_rng(11)
    t = rng.normal(size=(300, 3)) * 4          # many unreachable under these limits
    r = solver(ch, t, max_iter=100)
    assert np.all(ik.limit_violation(ch, r.angles) == 0.0)
    assert np.all(np.isfinite(r.error))
    # and a ball joint with per-axis ranges
    ball = ik.Ball(lower=(-0.3, -0.4, -0.1), upper=(0.2, 0.6, 0.1))
    ch2 = ik.Chain(np.array([[0, 0, 0], [0, 0, 1.0], [0, 0, 1.0]]), [ball, ball, ik.Fixed()])
    r2 = solver(ch2, t[:50], max_iter=100)
    assert np.all(ik.limit_violation(ch2, r2.angles) == 0.0)


def test_fabrik_cones_are_never_violated():
    ch = ik.Chain(np.array([[0, 0, 0]] + [[0, 0, 1.0]] * 4), cone=[0.3, 0.4, 0.4, 0.4, 0.4])
    rng = np.random.default_rng(5)
    t = rng.normal(size=(300, 3)) * 3
    r = ik.fabrik(ch, t, max_iter=100)
    joints = r.positions[:, :5]                      # the last point is the (zero) end offset
    bones = np.diff(joints, axis=-2)
    bones /= np.linalg.norm(bones, axis=-1, keepdims=True)
    ref = np.concatenate([np.broadcast_to([0, 0, 1.0], (300, 1, 3)), bones[:, :-1]], axis=1)
    ang = np.arccos(np.clip(np.einsum("...i,...i->...", bones, ref), -1, 1))
    assert np.all(ang <= ch.cone[:4] + 1e-9)
    assert np.allclose(np.linalg.norm(np.diff(joints, axis=-2), axis=-1), 1.0)


@pytest.mark.parametrize("solver", [ik.ccd, ik.dls, ik.fabrik])
def test_unreachable_target_stretches_the_chain_towards_it(solver):
    ch = ik.Chain(np.array([[0, 0, 0]] + [[0, 0, 1.0]] * 3))
    target = np.array([5.0, 4.0, 0.0])
    r = solver(ch, target, max_iter=300)
    assert not r.converged
    assert np.all(np.isfinite(r.angles)) and np.all(np.isfinite(r.positions))
    eff = r.positions[-1]
    assert np.isclose(np.linalg.norm(eff), 3.0, atol=1e-3)
    u = target / np.linalg.norm(target)
    assert np.isclose(eff @ u, 3.0, atol=1e-3)
    assert np.isclose(r.error, np.linalg.norm(target) - 3.0, atol=1e-3)


@pytest.mark.parametrize("solver", [ik.ccd, ik.dls, ik.fabrik])
def test_zero_length_bones_and_target_at_the_root(solver):
    ch = ik.Chain(np.array([[0, 0, 0], [0, 0, 1.0], [0, 0, 0], [0, 0, 1.0]]))
    for target in ([0.5, 0.5, 0.5], [0.0, 0.0, 0.0], [0.0, 0.0, 2.0]):
        r = solver(ch, target, max_iter=200)
        assert np.all(np.isfinite(r.angles)) and np.all(np.isfinite(r.error))
        assert r.converged, (target, r)


@pytest.mark.parametrize("solver", [ik.ccd, ik.dls, ik.fabrik])
def test_solvers_on_a_skeleton_return_a_matching_pose(solver):
    sk = arm_skeleton()
    target = np.array([0.4, 1.2, 0.3])
    r = solver(sk, target, end="wrist", start="shoulder")
    m = forward_kinematics(sk, r.pose)
    assert r.converged
    assert np.linalg.norm(m[3, :3, 3] - target) <= 1e-4
    assert np.allclose(m[r.joints, :3, 3], r.positions[:-1], atol=1e-9)
    assert np.allclose(r.pose.rotation[0], sk.bind.rotation[0])


def test_skeleton_root_transform_with_scale():
    sk = arm_skeleton()
    rt = np.diag([2.0, 2.0, 2.0, 1.0])
    rt[:3, 3] = [1.0, 0.0, 0.0]
    target = np.array([1.8, 2.6, 0.6])
    r = ik.ccd(sk, target, end="wrist", root_transform=rt, tol=1e-6)
    m = forward_kinematics(sk, r.pose, rt)
    assert np.linalg.norm(m[3, :3, 3] - target) <= 2e-6 + 1e-12


def test_dls_rest_weight_keeps_the_pose_closer():
    ch = bench_chain()
    rng = np.random.default_rng(2)
    th0 = rng.uniform(-1, 1, (50, 6))
    t = ch.forward(th0 + rng.normal(scale=0.3, size=(50, 6)))["effector"]
    plain = ik.dls(ch, t, theta=th0, max_iter=300)
    kept = ik.dls(ch, t, theta=th0, max_iter=300, rest_weight=0.5)
    both = plain.converged & kept.converged
    assert both.mean() > 0.9
    dp = np.linalg.norm(plain.angles - th0, axis=-1)[both]
    dk = np.linalg.norm(kept.angles - th0, axis=-1)[both]
    assert dk.mean() < dp.mean()


def test_dls_reaches_a_rotation_too():
    ch = ik.Chain(np.array([[0, 0, 0]] + [[0, 0, 0.5]] * 3), [ik.Ball()] * 4)
    rng = np.random.default_rng(4)
    th = rng.uniform(-0.8, 0.8, (20, 12))
    f = ch.forward(th)
    r = ik.dls(ch, f["effector"], target_rotation=f["effector_rotation"], max_iter=300,
               rot_tol=1e-5)
    assert r.converged.mean() >= 0.95
    assert np.all(r.rotation_error[r.converged] <= 1e-5)


def test_ccd_step_aligns_the_projections():
    rng = np.random.default_rng(9)
    p, e, t = rng.normal(size=(3, 100, 3))
    a = rng.normal(size=(100, 3))
    a /= np.linalg.norm(a, axis=-1, keepdims=True)
    ang = ik.ccd_step(p, a, e, t)
    e2 = p + np.einsum("nij,nj->ni", quat.to_matrix(quat.from_axis_angle(a, ang)), e - p)
    def proj(v):
        return v - np.einsum("ij,ij->i", v, a)[:, None] * a
    u, w = proj(e2 - p), proj(t - p)
    cos = np.einsum("ij,ij->i", u, w) / np.linalg.norm(u, axis=-1) / np.linalg.norm(w, axis=-1)
    assert np.allclose(cos, 1.0)
    assert ik.ccd_step(np.zeros(3), [0, 0, 1.0], [0, 0, 2.0], [1.0, 0, 0]) == 0.0


@settings(max_examples=100, deadline=None)
@given(st.floats(-20, 20), st.floats(-3, 3), st.floats(0, 6.5))
def test_project_angle_stays_in_range_and_is_nearest(x, lo, width):
    hi = lo + width
    y = float(ik.project_angle(np.float64(x), lo, hi))
    assert lo - 1e-12 <= y <= hi + 1e-12
    grid = np.linspace(lo, hi, 2001)
    dist = np.abs(np.angle(np.exp(1j * (grid - x))))
    assert np.abs(np.angle(np.exp(1j * (y - x)))) <= dist.min() + 1e-2


# ---------------------------------------------------------------- 7-DOF arm

def arm7_chain(limits=False):
    if limits:
        sh = ik.Ball((-1.5, -1.5, -1.5), (1.5, 1.5, 1.5))
        el = ik.Hinge((0, 0, 1), 0.0, 2.6)
        wr = ik.Ball((-1.2, -1.2, -1.2), (1.2, 1.2, 1.2))
    else:
        sh, el, wr = ik.Ball(), ik.Hinge((0, 0, 1)), ik.Ball()
    return ik.Chain(np.array([[0, 0, 0], [0.3, 0, 0], [0.25, 0, 0]]), [sh, el, wr])


def test_arm7_reaches_position_and_rotation_for_any_swivel():
    ch = arm7_chain()
    rng = np.random.default_rng(0)
    th = rng.uniform(-1.2, 1.2, (200, 7))
    th[:, 3] = rng.uniform(0.2, 2.5, 200)
    f = ch.forward(th)
    for swivel in (0.0, 1.0, -2.5):
        r = ik.arm7(ch, f["effector"], target_rotation=f["effector_rotation"], swivel=swivel)
        assert r.error.max() <= 1e-9
        assert r.rotation_error.max() <= 1e-8
        assert r.converged.all()
    # the swivel moves the elbow on a circle about the shoulder–wrist axis
    phis = np.linspace(-np.pi, np.pi, 13)
    r = ik.arm7(ch, np.broadcast_to(f["effector"][0], (13, 3)),
                target_rotation=np.broadcast_to(f["effector_rotation"][0], (13, 3, 3)),
                swivel=phis)
    elbow = r.positions[:, 1]
    axis = f["effector"][0] / np.linalg.norm(f["effector"][0])
    along = elbow @ axis
    radial = np.linalg.norm(elbow - along[:, None] * axis, axis=-1)
    assert np.allclose(along, along[0]) and np.allclose(radial, radial[0])
    assert np.ptp(elbow[:, 0]) + np.ptp(elbow[:, 1]) + np.ptp(elbow[:, 2]) > 0.1
    assert np.allclose(r.error, 0.0, atol=1e-9)


def test_arm7_swivel_zero_points_the_elbow_at_the_pole():
    ch = arm7_chain()
    target = np.array([0.3, 0.0, 0.3])
    for pole in ([0, -1.0, 0], [0, 1.0, 0]):
        r = ik.arm7(ch, target, swivel=0.0, pole=pole)
        elbow = r.positions[1]
        u = target / np.linalg.norm(target)
        off = elbow - (elbow @ u) * u
        assert off @ np.array(pole) > 0.9 * np.linalg.norm(off)


def test_arm7_limits_and_min_change():
    ch = arm7_chain(limits=True)
    rng = np.random.default_rng(1)
    th = rng.uniform(-0.8, 0.8, (100, 7))
    th[:, 3] = rng.uniform(0.3, 2.2, 100)
    f = ch.forward(th)
    r = ik.arm7(ch, f["effector"], target_rotation=f["effector_rotation"], swivel="limits")
    assert np.all(ik.limit_violation(ch, r.angles) == 0.0)
    assert r.converged.mean() >= 0.95
    r2 = ik.arm7(ch, f["effector"], target_rotation=f["effector_rotation"], swivel="min_change",
                 theta=th)
    assert np.all(ik.limit_violation(ch, r2.angles) == 0.0)
    change = np.abs(np.angle(np.exp(1j * (r2.angles - th)))).sum(-1)
    assert np.median(change) < 0.05          # the original angles are found again (1° grid)


def test_arm7_unreachable_stretches():
    ch = arm7_chain()
    r = ik.arm7(ch, [2.0, 0.0, 0.0])
    assert not r.converged and np.all(np.isfinite(r.angles))
    assert np.isclose(r.error, 2.0 - 0.55, atol=1e-9)


def test_arm7_on_a_skeleton():
    sk = arm_skeleton()
    target = np.array([0.4, 1.2, 0.3])
    g = quat.from_axis_angle([0, 1.0, 0], 0.7)
    r = ik.arm7(sk, target, target_rotation=g, end="wrist", swivel=0.5)
    m = forward_kinematics(sk, r.pose)
    assert np.linalg.norm(m[3, :3, 3] - target) <= 1e-9
    assert quat.angle_between(quat.from_matrix(m[3, :3, :3]), g) <= 1e-7


# ---------------------------------------------------------------- bad input

def test_bad_input_raises_value_error():
    ch = bench_chain()
    with pytest.raises(ValueError, match="target"):
        ik.ccd(ch, [1.0, 2.0])
    with pytest.raises(ValueError, match="target: non-finite"):
        ik.dls(ch, [1.0, np.nan, 0.0])
    with pytest.raises(ValueError, match="damping"):
        ik.ccd(ch, [1.0, 0, 0], damping=0.0)
    with pytest.raises(ValueError, match="max_iter"):
        ik.fabrik(ik.Chain(np.zeros((3, 3))), [1.0, 0, 0], max_iter=-1)
    with pytest.raises(ValueError, match="theta"):
        ik.ccd(ch, [1.0, 0, 0], theta=np.zeros(5))
    with pytest.raises(ValueError, match="Hinge.axis"):
        ik.Chain(np.zeros((2, 3)), [ik.Hinge((0, 0, 0)), ik.Fixed()])
    with pytest.raises(ValueError, match=r"Ball: lower\[1\]"):
        ik.Chain(np.zeros((2, 3)), [ik.Ball((0, 1, 0), (1, 0, 1)), ik.Fixed()])
    with pytest.raises(ValueError, match="joints"):
        ik.Chain(np.zeros((3, 3)), [ik.Ball()])
    with pytest.raises(ValueError, match="chain: arm7"):
        ik.arm7(ch, [1.0, 0, 0])
    with pytest.raises(ValueError, match="swivel"):
        ik.arm7(arm7_chain(), [0.3, 0, 0], swivel="best")
    with pytest.raises(ValueError, match="soft"):
        ik.two_bone(np.zeros(3), [1.0, 0, 0], mid=[1.0, 0, 0], end=[2.0, 0, 0], soft=-1.0)
    with pytest.raises(ValueError, match="mid, end"):
        ik.two_bone(np.zeros(3), [1.0, 0, 0])
    sk = arm_skeleton()
    with pytest.raises(ValueError, match="joints: 'knee'"):
        ik.ccd(sk, [0.4, 1.2, 0.3], end="wrist", joints={"knee": ik.Ball()})
    with pytest.raises(ValueError, match="end"):
        ik.ccd(sk, [0.4, 1.2, 0.3])
    with pytest.raises(ValueError, match="chain: expected"):
        ik.ccd("arm", [0.4, 1.2, 0.3])


# ---------------------------------------------------------------- checkers

def good_ccd(pivot, axis, effector, target, angle, lower, upper):
    u, w = effector - pivot, target - pivot
    u = u - (u @ axis) * axis
    w = w - (w @ axis) * axis
    return float(np.clip(angle + np.arctan2(axis @ np.cross(u, w), u @ w), lower, upper))


def ccd_unclamped(pivot, axis, effector, target, angle, lower, upper):
    u, w = effector - pivot, target - pivot
    u = u - (u @ axis) * axis
    w = w - (w @ axis) * axis
    return float(angle + np.arctan2(axis @ np.cross(u, w), u @ w))


def ccd_unsigned(pivot, axis, effector, target, angle, lower, upper):
    u, w = effector - pivot, target - pivot
    c = (u @ w) / np.linalg.norm(u) / np.linalg.norm(w)
    return float(np.clip(angle + np.arccos(np.clip(c, -1, 1)), lower, upper))


def good_two_bone(l1, l2, target):
    d = np.hypot(*target)
    c2 = np.clip((d * d - l1 * l1 - l2 * l2) / (2 * l1 * l2), -1, 1)
    t2 = np.arccos(c2)
    t1 = np.arctan2(target[1], target[0]) - np.arctan2(l2 * np.sin(t2), l1 + l2 * np.cos(t2))
    return np.array([t1, t2])


def two_bone_no_clip(l1, l2, target):
    d = np.hypot(*target)
    t2 = np.arccos((d * d - l1 * l1 - l2 * l2) / (2 * l1 * l2))
    t1 = np.arctan2(target[1], target[0]) - np.arctan2(l2 * np.sin(t2), l1 + l2 * np.cos(t2))
    return np.array([t1, t2])


def two_bone_elbow_other_way(l1, l2, target):
    t1, t2 = good_two_bone(l1, l2, target)
    t1 = 2 * np.arctan2(target[1], target[0]) - t1
    return np.array([t1, -t2])


def test_checkers_pass_right_answers_and_name_the_wrong_ones():
    from animlib import check

    r = check.ccd_update(good_ccd)
    assert r.passed, str(r)
    r = check.ccd_update(ccd_unclamped)
    assert not r.passed and "stays within the joint limits" in r.failed
    assert "turns the effector towards the target" not in r.failed
    r = check.ccd_update(ccd_unsigned)
    assert not r.passed and "turns the effector towards the target" in r.failed

    r = check.two_bone_2d(good_two_bone)
    assert r.passed, str(r)
    r = check.two_bone_2d(two_bone_no_clip)
    assert not r.passed and "out of reach: stretched towards the target" in r.failed
    assert "reaches reachable targets" not in r.failed
    r = check.two_bone_2d(two_bone_elbow_other_way)
    assert r.failed == ["elbow limit 0 ≤ θ2 ≤ π"], str(r)

    def stub(*args):
        raise NotImplementedError
    assert check.ccd_update(stub).status == "not attempted"
    assert check.two_bone_2d(stub).status == "not attempted"
    assert check.two_bone_2d(good_two_bone).figure is not None


def test_two_bone_on_a_clip_solves_all_frames_at_once():
    from animlib.lessons import models

    sk = models.humanoid()
    clip = models.walk()
    frames = clip.sample(np.linspace(0.0, clip.duration, 12), sk)
    handle = np.array([0.35, 1.1, 0.3])
    r = ik.two_bone(sk, handle, handle + [0.0, -1.0, -0.5], end="l_wrist", pose=frames)
    m = forward_kinematics(sk, r.pose)
    assert m.shape[0] == 12 and r.reached.all()
    assert np.abs(m[:, sk.index("l_wrist"), :3, 3] - handle).max() <= 1e-9
    other = [j for j in range(sk.n_joints) if j not in (sk.index("l_shoulder"),
                                                        sk.index("l_elbow"))]
    assert np.allclose(r.pose.rotation[:, other], frames.rotation[:, other])


def test_ik_figures_draw_what_they_are_given():
    from animlib import viz as aplot

    ch = ik.Chain(np.array([[0, 0, 0]] + [[1.0, 0, 0]] * 3))
    r = ik.ccd(ch, [[1.0, 1.5, 0.0], [0.5, -1.0, 0.0]])
    fig = aplot.ik_chain(r.positions[0], target=[1.0, 1.5, 0.0], reach=3.0, label="ccd")
    line = fig.axes[0].lines[0]
    assert np.allclose(line.get_xydata(), r.positions[0][:, :2])
    fig = aplot.ik_convergence({"ccd": r.history}, tol=1e-4)
    assert np.allclose(fig.axes[0].lines[0].get_ydata(), np.median(np.maximum(r.history, 1e-17),
                                                                   axis=1))
    with pytest.raises(ValueError, match="positions"):
        aplot.ik_chain(np.zeros((3, 4)))


@pytest.mark.parametrize("solver", [ik.ccd, ik.dls, ik.fabrik])
def test_skeleton_with_a_zero_length_bone_and_a_target_at_the_root(solver):
    from animlib.lessons import models

    sk = models.arm(lengths=(0.3, 0.0, 0.25))
    for target in ([0.0, 0.0, 0.0], [0.2, 0.3, 0.1], [5.0, 0.0, 0.0]):
        r = solver(sk, target, end="hand")
        assert np.all(np.isfinite(r.pose.rotation))
        assert np.allclose(np.linalg.norm(r.pose.rotation, axis=-1), 1.0)
        m = forward_kinematics(sk, r.pose)
        err = np.linalg.norm(m[-1, :3, 3] - target)
        assert np.isclose(err, r.error, atol=1e-9)
        assert bool(r.converged) == (0.05 <= np.linalg.norm(target) <= 0.55)


def test_chain_without_dofs_and_fixed_export():
    ch = ik.Chain(np.array([[0, 0, 0], [1.0, 0, 0]]), [ik.Fixed(), ik.Fixed()])
    for solver in (ik.ccd, ik.dls, ik.fabrik):
        r = solver(ch, [0.0, 1.0, 0.0], max_iter=5)
        assert not r.converged and np.isclose(r.error, np.sqrt(2.0))
    assert "Fixed" in ik.__all__


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-2, 2), min_size=12, max_size=12),
       st.lists(st.floats(-5, 5), min_size=3, max_size=3),
       st.lists(st.floats(0, 3), min_size=4, max_size=4),
       st.sampled_from(["ccd", "ccd_textbook", "dls", "fabrik"]))
def test_property_any_chain_any_target_finite_and_within_limits(offs, target, widths, name):
    offsets = np.concatenate([[[0.0, 0, 0]], np.reshape(offs, (4, 3))])
    if name == "fabrik":
        chain = ik.Chain(offsets, cone=np.concatenate([[np.inf], widths]))
    else:
        axes = ["x", "y", "z", "y"]
        chain = ik.Chain(offsets, [ik.Hinge(AX[a], -w, w) for a, w in zip(axes, widths,
                                                                            strict=True)]
                         + [ik.Fixed()])
    solver = {"ccd": ik.ccd, "ccd_textbook": textbook_ccd, "dls": ik.dls,
              "fabrik": ik.fabrik}[name]
    r = solver(chain, target, max_iter=30)
    assert np.all(np.isfinite(r.angles)) and np.all(np.isfinite(r.positions))
    assert np.isfinite(r.error) and r.history.shape[0] >= 1
    assert np.all(ik.limit_violation(chain, r.angles) == 0.0)
    assert np.isclose(r.error, np.linalg.norm(r.positions[-1] - target))
    assert bool(r.converged) == bool(r.error <= 1e-4)


def test_dls_position_and_rotation_on_a_skeleton():
    sk = arm_skeleton()
    rng = np.random.default_rng(8)
    rot = sk.bind.rotation.copy()
    rot[1:3] = quat.normalize(rot[1:3] + 0.3 * rng.normal(size=(2, 4)) * [0, 1, 1, 1])
    pose = sk.bind.replace(rotation=rot)                 # shoulder and elbow turned
    goal = forward_kinematics(sk, pose)[3]
    g = quat.from_matrix(goal[:3, :3])
    r = ik.dls(sk, goal[:3, 3], target_rotation=g, end="wrist", start="shoulder",
               joints={"shoulder": ik.Ball(), "elbow": ik.Ball()}, max_iter=300, rot_tol=1e-6)
    m = forward_kinematics(sk, r.pose)[3]
    assert r.converged
    assert np.linalg.norm(m[:3, 3] - goal[:3, 3]) <= 1e-4
    assert quat.angle_between(quat.from_matrix(m[:3, :3]), g) <= 1e-5


def swaying_arm_frames(n_frames=6, seed=0):
    """The arm skeleton in frames whose root turns, a target per frame (in reach), and the
    same targets for the bind pose."""
    sk = arm_skeleton()
    rng = np.random.default_rng(seed)
    rot = np.broadcast_to(sk.bind.rotation, (n_frames, 5, 4)).copy()
    rot[:, 0] = quat.from_axis_angle([0, 1.0, 0], rng.uniform(-1, 1, n_frames))
    frames = sk.bind.replace(rotation=rot)
    local = np.array([0.4, -0.2, 0.3]) + 0.05 * rng.normal(size=(n_frames, 3))
    targets = np.einsum("fij,fj->fi", quat.to_matrix(rot[:, 0]), local) + [0, 1.4, 0]
    return sk, frames, targets, local + [0, 1.4, 0]


@pytest.mark.parametrize("solver", [ik.ccd, ik.dls, ik.fabrik])
def test_skeleton_calls_solve_a_pose_with_a_frame_axis_as_one_call_per_frame(solver):
    sk, frames, targets, at_bind = swaying_arm_frames()
    r = solver(sk, targets, pose=frames, end="wrist", start="shoulder")
    assert r.pose.shape == (6,) and r.angles.shape[0] == 6 and r.converged.all()
    m = forward_kinematics(sk, r.pose)
    assert np.abs(m[:, 3, :3, 3] - targets).max() <= 1e-4
    assert np.allclose(m[:, r.joints][..., :3, 3], r.positions[:, :-1], atol=1e-9)
    for f in range(6):
        one = solver(sk, targets[f], pose=frames[f], end="wrist", start="shoulder")
        assert np.allclose(one.angles, r.angles[f], atol=1e-7)
        assert np.allclose(one.pose.rotation, r.pose.rotation[f], atol=1e-7)
    # a batch of targets against one pose: the pose is broadcast to the batch
    r = solver(sk, at_bind, end="wrist", start="shoulder")
    assert r.pose.shape == (6,) and r.converged.all()


def test_arm7_on_a_pose_with_a_frame_axis():
    sk, frames, targets, _ = swaying_arm_frames()
    g = quat.from_axis_angle([0, 1.0, 0], np.linspace(0.2, 0.7, 6))
    r = ik.arm7(sk, targets, target_rotation=g, pose=frames, end="wrist", swivel=0.5)
    m = forward_kinematics(sk, r.pose)
    assert np.abs(m[:, 3, :3, 3] - targets).max() <= 1e-9
    assert np.all(quat.angle_between(quat.from_matrix(m[:, 3, :3, :3]), g) <= 1e-7)
    assert r.swivel.shape == (6,) and np.allclose(r.swivel, 0.5)
    for f in range(6):
        one = ik.arm7(sk, targets[f], target_rotation=g[f], pose=frames[f], end="wrist",
                      swivel=0.5)
        assert np.allclose(one.angles, r.angles[f], atol=1e-9)


def test_results_share_one_base_and_declare_their_fields():
    import dataclasses

    names = {f.name for f in dataclasses.fields(ik.BaseResult)}
    assert names == {"error", "converged", "iterations", "pose"}
    for cls in (ik.IKResult, ik.TwoBoneResult):
        assert issubclass(cls, ik.BaseResult)
    assert "swivel" in {f.name for f in dataclasses.fields(ik.IKResult)}
    r = ik.two_bone(np.zeros(3), [1.0, 1.0, 0.0], mid=[1.0, 0, 0], end=[2.0, 0, 0])
    assert r.converged == r.reached and r.iterations == 0
    assert ik.ccd(bench_chain(), [1.0, 1.0, 1.0]).swivel is None
    assert ik.Chain(np.zeros((3, 3))).zero(shape=(4, 2)).shape == (4, 2, 6)
