"""Tests for animlib.clip: tracks, interpolation rules, clips, metachannels, dense round trip."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from animlib import quaternion as quat
from animlib.clip import INTERPOLATIONS, Clip, Track
from animlib.skeleton import Pose, Skeleton
from animlib.testing import assert_same_rotation


def unit(rng, shape):
    q = rng.normal(size=tuple(shape) + (4,))
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


@settings(max_examples=25, deadline=None)
@given(k=st.integers(1, 12), seed=st.integers(0, 2**31 - 1),
       interp=st.sampled_from(["step", "linear", "cubic"]))
def test_sampling_at_keys_returns_keys(k, seed, interp):
    rng = np.random.default_rng(seed)
    times = np.cumsum(rng.uniform(0.05, 1.0, k))
    values = rng.normal(size=(k, 5, 3))
    tr = Track(times, values, interp)
    np.testing.assert_allclose(tr.sample(times), values, atol=1e-12)


@pytest.mark.parametrize("interp", ["step", "slerp", "nlerp", "cubic"])
def test_rotation_sampling_at_keys_returns_keys(interp):
    rng = np.random.default_rng(3)
    times = np.array([0.0, 0.3, 1.0, 1.2, 2.0])
    q = unit(rng, (5, 4))
    tr = Track(times, q, interp, rotation=True)
    assert_same_rotation(tr.sample(times), q)


def test_step_holds_previous_key():
    tr = Track([0, 1, 2], [[0.0], [10.0], [20.0]], "step")
    np.testing.assert_array_equal(tr.sample([0, 0.5, 0.999, 1, 1.5, 2, 7, -3]).ravel(),
                                  [0, 0, 0, 10, 10, 20, 20, 0])


def test_linear_midpoints_and_clamping():
    tr = Track([0, 2], [[0.0, 4.0], [2.0, 0.0]])
    np.testing.assert_allclose(tr.sample([1.0, -1.0, 3.0]), [[1, 2], [0, 4], [2, 0]])


def test_slerp_track_is_constant_speed_and_shortest():
    a = quat.from_axis_angle([0, 0, 1], 0.0)
    b = -quat.from_axis_angle([0, 0, 1], 1.0)  # same rotation as +, on the far hemisphere
    tr = Track([0, 1], np.stack([a, b]), "slerp")
    t = np.linspace(0, 1, 11)
    ang = quat.angle_between(tr.sample(t), a[None])
    np.testing.assert_allclose(ang, t * 1.0, atol=1e-9)
    long = Track([0, 1], np.stack([a, b]), "slerp", shortest=False)
    assert quat.angle_between(long.sample(0.5), a) > 1.0  # went the long way


def test_cubic_is_smooth_and_matches_linear_data():
    # keys on a straight line with uniform times: Catmull-Rom reproduces the line
    t = np.arange(6.0)
    v = 2.0 * t[:, None] + 1.0
    tr = Track(t, v, "cubic")
    s = np.linspace(0.0, 5.0, 51)
    np.testing.assert_allclose(tr.sample(s)[:, 0], 2 * s + 1, atol=1e-12)
    # C1 at interior keys: one-sided finite differences agree
    tr2 = Track(t, np.sin(t)[:, None], "cubic")
    eps = 1e-6
    left = (tr2.sample(t[1:-1]) - tr2.sample(t[1:-1] - eps)) / eps
    right = (tr2.sample(t[1:-1] + eps) - tr2.sample(t[1:-1])) / eps
    np.testing.assert_allclose(left, right, atol=1e-4)


def test_cyclic_cubic_is_c1_across_the_seam():
    t = np.linspace(0, 1, 9)
    v = np.stack([np.cos(2 * np.pi * t), np.sin(2 * np.pi * t)], axis=-1)
    tr = Track(t, v, "cubic", cyclic=True)
    eps = 1e-6
    d_end = (tr.sample(1.0) - tr.sample(1.0 - eps)) / eps
    d_start = (tr.sample(eps) - tr.sample(0.0)) / eps
    np.testing.assert_allclose(d_end, d_start, atol=1e-4)
    np.testing.assert_allclose(tr.sample(1.25, loop=True), tr.sample(0.25), atol=1e-12)


def test_hermite_with_given_tangents():
    # p(t) = t^3 on [0, 1]: p' = 3t^2
    tr = Track([0, 1], [[0.0], [1.0]], "hermite", in_tangents=[[0.0], [3.0]],
               out_tangents=[[0.0], [3.0]])
    s = np.linspace(0, 1, 7)
    np.testing.assert_allclose(tr.sample(s)[:, 0], s**3, atol=1e-12)


def test_sampling_is_vectorised_over_time_shape():
    rng = np.random.default_rng(7)
    times = np.array([0.0, 0.7, 2.0])
    values = rng.normal(size=(3, 4, 2))
    t = rng.uniform(-0.5, 2.5, (5, 6))  # also before the first and after the last key
    lin, step = Track(times, values), Track(times, values, "step")
    out = lin.sample(t)
    assert out.shape == (5, 6, 4, 2)
    assert lin.sample(0.5).shape == (4, 2)
    # every channel against numpy's own piecewise-linear interpolation (ends held)
    ref = np.stack([np.stack([np.interp(t, times, values[:, i, j]) for j in range(2)], -1)
                    for i in range(4)], -2)
    np.testing.assert_allclose(out, ref, atol=1e-12)
    np.testing.assert_allclose(lin.sample(0.35), 0.5 * (values[0] + values[1]), atol=1e-12)
    # step: the last key at or before t
    k = np.clip(np.searchsorted(times, t, side="right") - 1, 0, 2)
    np.testing.assert_array_equal(step.sample(t), values[k])


def test_single_key_is_constant():
    tr = Track([1.0], [[3.0, 4.0]], "cubic")
    np.testing.assert_array_equal(tr.sample([0, 1, 5]), [[3, 4]] * 3)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(times=[0, 1, 1], values=np.zeros((3, 1))), "strictly increasing; key \\[2\\]"),
        (dict(times=[0, 1], values=np.zeros((3, 1))), "values: expected shape \\(2"),
        (dict(times=[0, 1], values=np.zeros((2, 1)), interpolation="bezier"), "not one of"),
        (dict(times=[0, 1], values=np.zeros((2, 3)), interpolation="slerp"),
         "shape \\(K, ..., 4\\)"),
        (dict(times=[0, 1], values=np.ones((2, 4)), interpolation="slerp"), "not unit"),
        (dict(times=[0, np.nan], values=np.zeros((2, 1))), "times: non-finite"),
        (dict(times=[0, 1], values=np.zeros((2, 1)), interpolation="hermite"), "tangents"),
        (dict(times=[0, 1], values=np.zeros((2, 3)), interpolation="nlerp", rotation=False),
         "needs rotation keys"),
    ],
)
def test_track_rejects_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Track(**kwargs)


def two_joint_clip(loop=False):
    names = ("root", "arm")
    keys = quat.from_axis_angle([0, 0, 1], np.array([0.0, 1.0, 0.0]))
    rot = Track([0, 1, 2], keys[:, None], "slerp")
    tra = Track([0, 2], [[[0, 0, 0]], [[2, 0, 0]]])
    colour = Track([0, 2], [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    return Clip(names, [("rotation", ["arm"], rot), ("translation", [0], tra)],
                meta={"colour": colour}, loop=loop, name="test")


def test_clip_sample_fills_unanimated_from_base():
    clip = two_joint_clip()
    sk = Skeleton(["root", "arm"], [-1, 0],
                  Pose(np.ones((2, 3)), quat.identity((2,)), [[0, 0, 0], [0, 1, 0]]))
    p = clip.sample(np.array([0.0, 1.0, 2.0]), base=sk)
    assert p.shape == (3,) and p.n_joints == 2
    np.testing.assert_allclose(p.translation[:, 1], [[0, 1, 0]] * 3)  # bind offset kept
    np.testing.assert_allclose(p.translation[:, 0, 0], [0, 1, 2])
    np.testing.assert_allclose(quat.angle_between(p.rotation[:, 1], quat.identity()), [0, 1, 0],
                               atol=1e-12)
    assert clip.duration == 2.0
    np.testing.assert_array_equal(clip.animated("rotation"), [1])


def test_clip_metachannel_colour():
    clip = two_joint_clip()
    np.testing.assert_allclose(clip.sample_meta("colour", 1.0), [0.5, 0, 0.5])
    with pytest.raises(ValueError, match="no metachannel 'size'"):
        clip.sample_meta("size", 0.0)


def test_looping_clip_wraps_time():
    clip = two_joint_clip(loop=True)
    a = clip.sample(np.array([0.5, 1.5]))
    b = clip.sample(np.array([2.5, 5.5]))
    np.testing.assert_allclose(a.rotation, b.rotation, atol=1e-12)
    np.testing.assert_allclose(clip.sample_phase(0.25).rotation, clip.sample(0.5).rotation)


def test_clip_rejects_bad_channels():
    tr = Track([0, 1], np.zeros((2, 1, 3)))
    with pytest.raises(ValueError, match="animated twice"):
        Clip(["a"], [("translation", [0], tr), ("translation", [0], tr)])
    with pytest.raises(ValueError, match="target 'colour'"):
        Clip(["a"], [("colour", [0], tr)])
    with pytest.raises(ValueError, match="do not match"):
        Clip(["a", "b"], [("translation", [0, 1], tr)])
    with pytest.raises(ValueError, match="rotation track"):
        Clip(["a"], [("rotation", [0], Track([0, 1], np.zeros((2, 1, 4))))])
    with pytest.raises(ValueError, match="out of range"):
        Clip(["a"], [("translation", [3], tr)])


def test_dense_round_trip():
    rng = np.random.default_rng(7)
    F, J = 31, 4
    times = np.arange(F) / 30.0
    pose = Pose(rng.uniform(0.5, 2, (F, J, 3)), unit(rng, (F, J)), rng.normal(size=(F, J, 3)))
    clip = Clip.from_dense([f"j{j}" for j in range(J)], times, pose)
    t2, back = clip.to_dense(30.0)
    np.testing.assert_allclose(t2, times, atol=1e-12)
    np.testing.assert_allclose(back.translation, pose.translation, atol=1e-12)
    np.testing.assert_allclose(back.scale, pose.scale, atol=1e-12)
    assert_same_rotation(back.rotation, pose.rotation)
    assert set(INTERPOLATIONS) >= {"step", "linear", "slerp", "cubic"}


# ---------------------------------------------------------------- the exercise checker

def _sample(times, values, t, clamp=True, uniform=False):
    if uniform:  # the classic slip: pretending the keys are evenly spaced
        times = np.linspace(times[0], times[-1], len(times))
    i = np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2)
    u = (t - times[i]) / (times[i + 1] - times[i])
    if clamp:
        u = np.clip(u, 0, 1)
    return values[i] + (values[i + 1] - values[i]) * u


def test_sample_linear_checker():
    from animlib import check

    assert check.sample_linear(_sample).passed
    no_clamp = check.sample_linear(lambda a, b, t: _sample(a, b, t, clamp=False))
    assert [s.passed for s in no_clamp.subtests] == [True, True, False]
    uniform = check.sample_linear(lambda a, b, t: _sample(a, b, t, uniform=True))
    assert not uniform.subtests[1].passed

    def stub(times, values, t):
        raise NotImplementedError

    assert check.sample_linear(stub).status == "not attempted"
