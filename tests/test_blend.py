"""Tests of animlib.blend: pose LERP, N-way blends, masks, additive, blend trees, cross-fades."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from animlib import blend
from animlib.lessons import models
from animlib import quaternion as quat
from animlib.skeleton import Pose, forward_kinematics
from animlib.testing import assert_same_rotation
from _pipeline_strategies import poses, unit_quaternions


@pytest.fixture(scope="module")
def sk():
    return models.humanoid()


@pytest.fixture(scope="module")
def clips():
    return models.clips()


def random_pose(rng, J=5, frames=()):
    lead = tuple(frames) + (J,)
    return Pose(rng.uniform(0.5, 1.5, lead + (3,)), quat.random(shape=lead, rng=rng) if lead else
                quat.random(rng=rng), rng.normal(size=lead + (3,)))


# ----------------------------------------------------------------------------- weights

def test_normalize_blend_weights_sums_to_one_and_validates():
    w = blend.normalize_blend_weights([[1.0, 0.0], [3.0, 2.0]])
    np.testing.assert_allclose(w.sum(0), 1.0)
    with pytest.raises(ValueError, match=r"weights: negative weight -1.0 at index \[1\]"):
        blend.normalize_blend_weights([1.0, -1.0])
    with pytest.raises(ValueError, match="non-finite"):
        blend.normalize_blend_weights([1.0, np.nan])
    with pytest.raises(ValueError, match=r"sum to 0 at index \[1\]"):
        blend.normalize_blend_weights([[1.0, 0.0], [1.0, 0.0]])


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(0, 10), min_size=2, max_size=6).filter(lambda w: sum(w) > 1e-3))
def test_blend_weights_sum_to_one(w):
    np.testing.assert_allclose(blend.normalize_blend_weights(w).sum(), 1.0)


# ----------------------------------------------------------------------------- lerp

@settings(max_examples=40, deadline=None)
@given(poses(3, (2,), scaled=True), poses(3, (2,), scaled=True), st.floats(0.0, 1.0),
       st.sampled_from(["nlerp", "slerp"]))
def test_lerp_pose_property_ends_rotations_and_translation(a, b, t, method):
    p = blend.lerp_pose(a, b, t, method=method)
    np.testing.assert_allclose(np.linalg.norm(p.rotation, axis=-1), 1.0, atol=1e-12)
    np.testing.assert_allclose(p.translation, (1 - t) * a.translation + t * b.translation,
                               atol=1e-12)
    # the shortest arc: the blend is no farther from a than b is (q ≡ −q)
    ab = quat.angle_between(a.rotation, b.rotation)
    assert np.all(quat.angle_between(a.rotation, p.rotation) <= ab + 1e-9)
    assert np.all(quat.angle_between(p.rotation, b.rotation) <= ab + 1e-9)
    if method == "slerp":   # constant angular speed: the angle from a is t times the whole
        np.testing.assert_allclose(quat.angle_between(a.rotation, p.rotation), t * ab,
                                   atol=1e-7)
    p0, p1 = blend.lerp_pose(a, b, 0.0, method=method), blend.lerp_pose(a, b, 1.0, method=method)
    assert np.array_equal(p0.rotation, a.rotation) and np.array_equal(p1.scale, b.scale)
    assert_same_rotation(p1.rotation, b.rotation, atol=0)


@settings(max_examples=40, deadline=None)
@given(poses(4, (2,)), st.lists(st.floats(0.0, 5.0), min_size=3, max_size=3)
       .filter(lambda w: sum(w) > 1e-3), unit_quaternions())
def test_blend_poses_property_invariant_under_a_common_rotation(base, w, g):
    """Rotating every input by the same g on the left rotates the blend by g (the blend
    commutes with a change of the parent frame), and the weights are convex."""
    inputs = [base.replace(rotation=quat.mul(quat.from_axis_angle([0, 0, 1], 0.3 * k),
                                             base.rotation)) for k in range(3)]
    out = blend.blend_poses(inputs, w)
    turned = blend.blend_poses([p.replace(rotation=quat.mul(g, p.rotation)) for p in inputs], w)
    assert_same_rotation(turned.rotation, quat.mul(g, out.rotation), atol=1e-9)
    wn = np.asarray(w) / np.sum(w)
    np.testing.assert_allclose(out.translation, sum(wk * p.translation
                                                    for wk, p in zip(wn, inputs, strict=True)),
                               atol=1e-12)


def test_lerp_pose_ends_exact_and_midpoint():
    rng = np.random.default_rng(0)
    a, b = random_pose(rng, frames=(4,)), random_pose(rng, frames=(4,))
    for method in ("nlerp", "slerp"):
        p0 = blend.lerp_pose(a, b, 0.0, method=method)
        p1 = blend.lerp_pose(a, b, 1.0, method=method)
        assert np.array_equal(p0.rotation, a.rotation) and np.array_equal(p0.translation,
                                                                         a.translation)
        assert_same_rotation(p1.rotation, b.rotation)
        assert np.array_equal(p1.scale, b.scale)
    m = blend.lerp_pose(a, b, 0.5)
    np.testing.assert_allclose(m.translation, 0.5 * (a.translation + b.translation))


def test_lerp_pose_shortest_path_at_the_antipode():
    J = 1
    a = Pose(np.ones((J, 3)), np.array([[1.0, 0, 0, 0]]), np.zeros((J, 3)))
    q = quat.from_axis_angle([0, 0, 1], 0.2)
    b = a.replace(rotation=-q[None])                # the same rotation, other hemisphere
    for method in ("nlerp", "slerp"):
        m = blend.lerp_pose(a, b, 0.5, method=method)
        assert np.degrees(quat.angle_between(m.rotation[0], a.rotation[0])) == pytest.approx(
            np.degrees(0.1), abs=1e-9)
    far = blend.lerp_pose(a, b, 0.5, method="slerp", shortest=False)
    assert quat.angle_between(far.rotation[0], a.rotation[0]) > 3.0


def test_lerp_slerp_matches_quaternion_slerp():
    rng = np.random.default_rng(1)
    a, b = random_pose(rng), random_pose(rng)
    m = blend.lerp_pose(a, b, 0.3, method="slerp")
    np.testing.assert_allclose(m.rotation, quat.slerp(a.rotation, b.rotation, 0.3))


def test_lerp_pose_rejects_bad_t():
    rng = np.random.default_rng(2)
    a, b = random_pose(rng), random_pose(rng)
    with pytest.raises(ValueError, match=r"t: blend parameter 1.5"):
        blend.lerp_pose(a, b, 1.5)
    with pytest.raises(ValueError, match="non-finite"):
        blend.lerp_pose(a, b, np.nan)
    with pytest.raises(ValueError, match="method"):
        blend.lerp_pose(a, b, 0.5, method="squad")
    with pytest.raises(ValueError, match="joints"):
        blend.lerp_pose(a, random_pose(rng, J=3), 0.5)


# ----------------------------------------------------------------------------- N-way

def test_blend_poses_two_way_is_nlerp_and_one_hot_is_the_input():
    rng = np.random.default_rng(3)
    a, b, c = (random_pose(rng, frames=(6,)) for _ in range(3))
    two = blend.blend_poses([a, b], [0.25, 0.75])
    ref = blend.lerp_pose(a, b, 0.75)
    assert_same_rotation(two.rotation, ref.rotation)   # the same rotation (q or −q)
    np.testing.assert_allclose(two.translation, ref.translation, atol=1e-12)
    one = blend.blend_poses([a, b, c], [0.0, 0.0, 2.0])
    assert_same_rotation(one.rotation, c.rotation)
    np.testing.assert_allclose(one.translation, c.translation, atol=1e-15)


def test_blend_poses_weights_per_frame_and_per_joint():
    rng = np.random.default_rng(4)
    a, b = random_pose(rng, J=4, frames=(3,)), random_pose(rng, J=4, frames=(3,))
    w_frame = np.array([[1.0, 0.5, 0.0], [0.0, 0.5, 1.0]])
    p = blend.blend_poses([a, b], w_frame)
    np.testing.assert_allclose(p.translation[0], a.translation[0])
    np.testing.assert_allclose(p.translation[2], b.translation[2])
    w_joint = np.zeros((2, 3, 4))
    w_joint[0, :, :2] = 1
    w_joint[1, :, 2:] = 1
    q = blend.blend_poses([a, b], w_joint)
    np.testing.assert_allclose(q.translation[:, :2], a.translation[:, :2])
    np.testing.assert_allclose(q.translation[:, 2:], b.translation[:, 2:])


def test_blend_poses_never_cancels_with_shortest_path():
    J = 1
    q = quat.from_axis_angle([1, 0, 0], 0.3)
    a = Pose(np.ones((J, 3)), q[None], np.zeros((J, 3)))
    b = a.replace(rotation=-q[None])
    p = blend.blend_poses([a, b], [0.5, 0.5])
    assert_same_rotation(p.rotation, a.rotation)
    with pytest.raises(ValueError, match="cancel"):
        blend.blend_poses([a, b], [0.5, 0.5], shortest=False)


def test_blend_poses_validates():
    rng = np.random.default_rng(5)
    a, b = random_pose(rng), random_pose(rng)
    with pytest.raises(ValueError, match="first axis of length 2"):
        blend.blend_poses([a, b], [1.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="sum 0.5"):
        blend.blend_poses([a, b], [0.25, 0.25], normalize=False)
    with pytest.raises(ValueError, match="negative"):
        blend.blend_poses([a, b], [1.0, -0.5])


# ----------------------------------------------------------------------------- masks

def test_mask_weight_zero_returns_the_base_exactly(sk, clips):
    ph = np.linspace(0, 1, 9)
    base, over = clips["walk"].sample_phase(ph, sk), clips["aim_up"].sample_phase(ph, sk)
    upper = blend.joint_mask(sk, "spine")
    p0 = blend.masked(base, over, upper, 0.0)
    for f in ("scale", "rotation", "translation"):
        assert np.array_equal(getattr(p0, f), getattr(base, f))
    p1 = blend.masked(base, over, upper, 1.0)
    legs = upper == 0
    assert np.array_equal(p1.rotation[:, legs], base.rotation[:, legs])
    assert_same_rotation(p1.rotation[:, ~legs], over.rotation[:, ~legs])


def test_joint_mask(sk):
    m = blend.joint_mask(sk, "spine", exclude="head")
    assert m[sk.index("l_hand")] == 1 and m[sk.index("l_knee")] == 0
    assert m[sk.index("head")] == 0 and m[sk.index("neck")] == 1
    with pytest.raises(ValueError, match="weight"):
        blend.joint_mask(sk, "spine", 2.0)
    with pytest.raises(ValueError, match="no joint named"):
        blend.joint_mask(sk, "tail")


# ----------------------------------------------------------------------------- additive

@settings(max_examples=40, deadline=None)
@given(poses(5, (3,), scaled=True), poses(5, scaled=True))
def test_adding_the_difference_to_its_reference_gives_the_pose_back(pose, ref):
    back = blend.add(ref, blend.difference(pose, ref))
    assert_same_rotation(back.rotation, pose.rotation, atol=1e-10)
    np.testing.assert_allclose(back.translation, pose.translation, atol=1e-12)
    np.testing.assert_allclose(back.scale, pose.scale, rtol=1e-12)


def test_additive_weight_zero_and_validation():
    rng = np.random.default_rng(6)
    pose, ref, base = random_pose(rng), random_pose(rng), random_pose(rng)
    d = blend.difference(pose, ref)
    out = blend.add(base, d, 0.0)
    assert np.array_equal(out.rotation, base.rotation)
    with pytest.raises(ValueError, match="weight: negative"):
        blend.add(base, d, -0.5)
    with pytest.raises(ValueError, match="zero scale"):
        blend.difference(pose, ref.replace(scale=np.zeros((5, 3))))


def test_difference_clip_reproduces_the_clip(sk, clips):
    wave = clips["wave"]
    ref = wave.sample(0.0, sk)
    dclip = blend.difference_clip(wave, ref, fps=60, base=sk)
    t = np.linspace(0, wave.duration, 13)
    back = blend.add(ref, dclip.sample(t))
    orig = wave.sample(t, sk)
    # dense linear keys at 60 fps: the clip back within a small angle
    assert np.max(quat.angle_between(back.rotation, orig.rotation)) < 2e-3
    assert dclip.loop and dclip.duration == wave.duration


def mirrored_right_arm(sk, pose):
    """The pose with the right arm hanging like the left one (x mirrored: (w, x, −y, −z))."""
    q = pose.rotation.copy()
    for side in ("shoulder", "elbow", "wrist"):
        q[..., sk.index("r_" + side), :] = q[..., sk.index("l_" + side), :] * [1, 1, -1, -1]
    return pose.replace(rotation=q)


def test_waving_on_walk_keeps_the_legs_of_the_walk(sk, clips):
    walk, wave = clips["walk"], clips["wave"]
    rest = mirrored_right_arm(sk, wave.sample(0.0, sk))
    d = blend.difference_clip(wave, rest, base=sk)
    ph = np.linspace(0, 1, 5, endpoint=False)
    w = walk.sample_phase(ph, sk)
    mask = blend.joint_mask(sk, "r_shoulder")
    out = blend.add(w, d.sample(ph * wave.duration), np.broadcast_to(mask, (5, sk.n_joints)))
    legs = blend.joint_mask(sk, "l_hip") > 0
    assert np.array_equal(out.rotation[:, legs], w.rotation[:, legs])
    assert np.max(quat.angle_between(out.rotation[:, sk.index("r_elbow")],
                                     w.rotation[:, sk.index("r_elbow")])) > 0.5


# ----------------------------------------------------------------------------- blend spaces

def test_1d_blend_space_weights():
    w = blend.blend_space_1d_weights([1.0, 2.0, 4.0], [0.0, 1.0, 1.5, 3.0, 4.0, 9.0])
    np.testing.assert_allclose(w.sum(0), 1)
    np.testing.assert_allclose(w[:, 0], [1, 0, 0])
    np.testing.assert_allclose(w[:, 2], [0.5, 0.5, 0])
    np.testing.assert_allclose(w[:, 3], [0, 0.5, 0.5])
    np.testing.assert_allclose(w[:, 5], [0, 0, 1])
    with pytest.raises(ValueError, match="strictly increasing"):
        blend.blend_space_1d_weights([1.0, 1.0], 0.5)


POINTS = np.array([[0.0, 1.3], [0.0, 3.5], [1.0, 0.0], [-1.0, 0.0], [0.0, -1.0]])


def test_gradient_band_is_one_hot_at_samples_and_convex():
    w = blend.gradient_band_weights(POINTS, POINTS)
    np.testing.assert_array_equal(w, np.eye(len(POINTS)))
    rng = np.random.default_rng(7)
    w = blend.gradient_band_weights(POINTS, rng.uniform(-4, 4, (50, 2)))
    assert w.shape == (5, 50) and np.all(w >= 0)
    np.testing.assert_allclose(w.sum(0), 1)
    with pytest.raises(ValueError, match="same position"):
        blend.gradient_band_weights([[0, 0], [0, 0]], [0.1, 0.1])


@settings(max_examples=30, deadline=None)
@given(st.floats(-3, 3), st.floats(-3, 5))
def test_gradient_band_weights_continuous(x, y):
    p = np.array([x, y])
    w0 = blend.gradient_band_weights(POINTS, p)
    w1 = blend.gradient_band_weights(POINTS, p + 1e-7)
    assert np.max(np.abs(w1 - w0)) < 1e-4


def test_blend_space_returns_each_samples_own_clip_at_its_point(sk, clips):
    names = ["walk", "run", "strafe_left", "strafe_right"]
    pts = POINTS[:4]
    tree = blend.BlendSpace2D([blend.ClipNode(clips[n], sk) for n in names], pts, ("vx", "vz"))
    ph = np.linspace(0, 1, 7, endpoint=False)
    for n, (x, z) in zip(names, pts, strict=True):
        p = tree.pose(ph, {"vx": x, "vz": z})
        ref = clips[n].sample_phase(ph, sk)
        assert_same_rotation(p.rotation, ref.rotation, atol=1e-12)
        np.testing.assert_allclose(p.translation, ref.translation, atol=1e-12)
    one = blend.BlendSpace1D([blend.ClipNode(clips["walk"], sk), blend.ClipNode(clips["run"], sk)],
                             [1.3, 3.5], "speed")
    p = one.pose(ph, {"speed": 3.5})
    assert_same_rotation(p.rotation, clips["run"].sample_phase(ph, sk).rotation, atol=1e-12)


def test_blend_space_many_characters_in_one_call(sk, clips):
    names = ["walk", "run", "strafe_left", "strafe_right"]
    tree = blend.BlendSpace2D([blend.ClipNode(clips[n], sk) for n in names], POINTS[:4],
                              "velocity")
    rng = np.random.default_rng(8)
    vel = rng.uniform(-1, 3, (40, 2))
    ph = rng.random(40)
    p = tree.pose(ph, {"velocity": vel})
    assert p.shape == (40,)
    k = 17
    single = tree.pose(ph[k], {"velocity": vel[k]})
    np.testing.assert_allclose(p.rotation[k], single.rotation, atol=1e-12)


def test_synchronised_duration_and_feet_in_step(sk, clips):
    walk, run = clips["walk"], clips["run"]
    tree = blend.BlendSpace1D([blend.ClipNode(walk, sk), blend.ClipNode(run, sk)], [1.3, 3.5],
                              "speed")
    d = tree.duration({"speed": 2.4})
    assert d == pytest.approx(0.5 * (walk.duration + run.duration))
    # at phase 0 both clips plant the left foot: the blend keeps it on the ground
    p = tree.pose(0.0, {"speed": 2.4})
    m = forward_kinematics(sk, p)
    la, ra = sk.index("l_ankle"), sk.index("r_ankle")
    assert m[la, 1, 3] < m[ra, 1, 3]


def test_tree_parameter_errors(sk, clips):
    tree = blend.Blend([blend.ClipNode(clips["walk"], sk), blend.ClipNode(clips["run"], sk)],
                       "w")
    with pytest.raises(ValueError, match="missing blend parameter 'w'"):
        tree.pose(0.0, {})
    with pytest.raises(ValueError, match="negative"):
        tree.pose(0.0, {"w": [1.0, -1.0]})
    with pytest.raises(ValueError, match="sum to 0"):
        tree.pose(0.0, {"w": [0.0, 0.0]})
    with pytest.raises(ValueError, match="expected a Node"):
        blend.Blend([clips["walk"]], [1.0])


def test_mask_and_additive_nodes(sk, clips):
    walk = blend.ClipNode(clips["walk"], sk)
    aim = blend.ClipNode(clips["aim_straight"], sk, sync=False)
    upper = blend.joint_mask(sk, "spine")
    tree = blend.Mask(walk, aim, upper, "aim")
    t = np.array([0.0, 0.3, 0.8, 1.7])
    p0 = tree.evaluate(t, {"aim": 0.0})
    ref = walk.evaluate(t)
    assert np.array_equal(p0.rotation, ref.rotation)
    wave = blend.difference_clip(clips["wave"], base=sk)
    add = blend.Additive(walk, blend.ClipNode(wave, sync=False), "wave")
    p = add.evaluate(t, {"wave": 0.0})
    assert np.array_equal(p.rotation, ref.rotation)
    p1 = add.evaluate(t, {"wave": 1.0})
    assert not np.allclose(p1.rotation, ref.rotation)


# ----------------------------------------------------------------------------- cross-fades

@pytest.mark.parametrize("curve", blend.CURVES)
def test_crossfade_weight_curves(curve):
    t = np.linspace(-1, 3, 401)
    w = blend.crossfade_weight(t, 0.5, 1.0, curve=curve)
    assert np.all(np.diff(w) >= -1e-15) and w[0] == 0 and w[-1] == 1
    assert blend.crossfade_weight(1.0, 0.5, 1.0, curve=curve) == pytest.approx(0.5)
    if curve != "linear":  # zero slope at both ends
        eps = 1e-4
        assert blend.crossfade_weight(0.5 + eps, 0.5, 1.0, curve=curve) < 1e-6
        assert blend.crossfade_weight(1.5 - eps, 0.5, 1.0, curve=curve) > 1 - 1e-6


def test_crossfade_validation():
    with pytest.raises(ValueError, match="duration"):
        blend.crossfade_weight(0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="curve"):
        blend.crossfade_weight(0.0, 0.0, 1.0, curve="cubic")
    with pytest.raises(ValueError, match="mode"):
        blend.Transition(models.walk(), models.run(), 0.0, 1.0, mode="inertial")


@pytest.mark.parametrize("mode", blend.Transition.MODES)
def test_crossfade_is_continuous_and_exact_at_both_ends(sk, clips, mode):
    walk, run = blend.ClipNode(clips["walk"], sk), blend.ClipNode(clips["run"], sk)
    tr = blend.Transition(walk, run, 0.6, 0.4, mode=mode)
    before = np.linspace(0, 0.6, 7)
    p = tr.sample(before)
    ref = walk.evaluate(before)
    assert_same_rotation(p.rotation, ref.rotation, atol=1e-12)
    # continuity: small time steps give small pose steps everywhere, also at the ends
    t = np.linspace(0.0, 1.6, 1601)
    q = tr.sample(t).rotation
    step = quat.angle_between(q[1:], q[:-1]).max()
    assert step < 0.05, step
    for edge in (0.6, 1.0):
        a, b = tr.sample(edge - 1e-6), tr.sample(edge + 1e-6)
        assert quat.angle_between(a.rotation, b.rotation).max() < 1e-3
    # after the transition the target plays alone
    after = np.array([1.0, 1.3])
    pa = tr.sample(after)
    if mode == "sync":
        refb = run.pose(tr.phase(after))
    else:
        refb = run.evaluate(after - 0.6)
    assert_same_rotation(pa.rotation, refb.rotation, atol=1e-12)


def test_sync_phase_is_monotone_across_the_transition(clips):
    tr = blend.Transition(clips["walk"], clips["run"], 0.5, 0.5)
    t = np.linspace(0, 2, 2001)
    unwrapped = np.unwrap(tr.phase(t) * 2 * np.pi) / (2 * np.pi)
    assert np.all(np.diff(unwrapped) > 0)
    # speeds: 1/walk before, 1/run after
    assert unwrapped[100] - unwrapped[99] == pytest.approx(1e-3 / clips["walk"].duration)
    assert unwrapped[-1] - unwrapped[-2] == pytest.approx(1e-3 / clips["run"].duration)


# ----------------------------------------------------------------------------- checkers

def _lerp_no_normalise(a, b, t):
    return Pose((1 - t) * a.scale + t * b.scale, (1 - t) * a.rotation + t * b.rotation,
                (1 - t) * a.translation + t * b.translation)


def _lerp_long_way(a, b, t):
    q = (1 - t) * a.rotation + t * b.rotation
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return Pose((1 - t) * a.scale + t * b.scale, q, (1 - t) * a.translation + t * b.translation)


def test_checker_lerp_pose_verdicts():
    from animlib import check

    def by_hand(a, b, t):              # LERP, NLERP on the shorter arc (blend.lerp_pose is refused)
        qb = b.rotation * np.where(np.sum(a.rotation * b.rotation, -1) < 0, -1.0, 1.0)[..., None]
        return _lerp_long_way(a, Pose(b.scale, qb, b.translation), t)

    assert check.lerp_pose(by_hand).status == "passed"
    assert check.lerp_pose(lambda a, b, t: blend.lerp_pose(a, b, t)).status == "failed"
    r = check.lerp_pose(_lerp_no_normalise)
    failed = {s.name for s in r.subtests if not s.passed}
    assert r.status == "failed" and "LERP of scale and translation, NLERP of rotations" in failed
    r = check.lerp_pose(_lerp_long_way)
    failed = {s.name for s in r.subtests if not s.passed}
    assert failed and all("LERP of scale" not in n for n in failed)
    assert "shortest path: q and −q are the same rotation" in failed

    def stub(a, b, t):
        raise NotImplementedError

    assert check.lerp_pose(stub).status == "not attempted"
    assert check.lerp_pose(lambda a, b, t: None).status == "failed"


def test_checker_difference_pose_verdicts():
    from animlib import check

    def by_hand(p, r):                 # quat.mul is allowed, blend.difference is not
        return Pose(p.scale / r.scale, quat.mul(quat.conj(r.rotation), p.rotation),
                    p.translation - r.translation)

    assert check.difference_pose(by_hand).status == "passed"
    assert check.difference_pose(blend.difference).status == "failed"

    def right_product(p, r):
        return Pose(p.scale / r.scale, quat.mul(p.rotation, quat.conj(r.rotation)),
                    p.translation - r.translation)

    r = check.difference_pose(right_product)
    failed = {s.name for s in r.subtests if not s.passed}
    assert "rotation: r⁻¹ · q (the reference's inverse on the left)" in failed
    assert "a pose minus itself is the identity" not in failed
    assert r.figure is not None


# ----------------------------------------------------------------------------- views

def test_pose_explorer_follows_its_sliders(sk, clips):
    from animlib import viz

    tree = blend.BlendSpace1D([blend.ClipNode(clips["walk"], sk), blend.ClipNode(clips["run"], sk)],
                              [1.3, 3.5], "speed")
    v = viz.pose_explorer(
        sk, lambda speed, phase: tree.pose(phase, {"speed": speed}),
        {"speed": (1.3, 3.5, 1.3, 0.1), "phase": (0.0, 1.0, 0.25, 0.05)},
        ghost_fn=lambda speed, phase: sk.bind, label=lambda speed, phase: f"{speed:.1f} m/s",
        jupyter_backend="static")
    first = v.image.copy()
    v.set(speed=3.5)
    assert v.image.shape == first.shape and (v.image != first).any()
    assert v.label.value == "3.5 m/s"
    with pytest.raises(ValueError, match="single Pose"):
        viz.pose_explorer(sk, lambda a: sk.rest_pose(shape=2), {"a": (0, 1, 0, 0.1)},
                                 jupyter_backend="static")


def test_error_scene_renders(sk):
    from animlib import viz

    m = sk.bind_matrices()
    m2 = m.copy()
    m2[:, 0, 3] += 1e-3
    p = viz.error_scene(sk, m, m2, np.linspace(0, 2e-3, sk.n_joints), tolerance=1e-3)
    img = viz.screenshot(p)
    assert img.ndim == 3 and img.std() > 0
