"""Tests for animlib.io.bvh: CMU clips, channel and rotation orders, round trip, malformed files."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from animlib import data, mocap
from animlib.io import bvh
from animlib.motion import Motion
from animlib.skeleton import Pose, Skeleton

SMALL = """HIERARCHY
ROOT hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT spine
  {
    OFFSET 0 1 0
    CHANNELS 3 Xrotation Yrotation Zrotation
    End Site
    {
      OFFSET 0 0.5 0
    }
  }
  JOINT leg
  {
    OFFSET 0.5 -1 0
    CHANNELS 4 Yposition Yrotation Zrotation Xrotation
    JOINT foot
    {
      OFFSET 0 -1 0
    }
  }
}
MOTION
Frames: 3
Frame Time: 0.1
0 1 0 0 0 0 0 0 0 0 0 0 0
1 1 0 90 0 0 0 0 0 0.25 0 0 0
2 1 0 0 0 0 30 40 50 0 10 20 30
"""
# line numbers of SMALL: 'MOTION' is line 25, 'Frames:' 26, 'Frame Time:' 27, data 28..30


def test_parses_hierarchy_channels_and_end_sites():
    m = bvh.loads(SMALL)
    sk = m.skeleton
    assert sk.names == ("hips", "spine", "leg", "foot")
    np.testing.assert_array_equal(sk.parents, [-1, 0, 0, 2])
    assert m.channels[2] == ("Yposition", "Yrotation", "Zrotation", "Xrotation")
    assert m.channels[3] == ()
    assert list(m.end_sites) == [1]
    np.testing.assert_allclose(m.end_sites[1], [0, 0.5, 0])
    assert m.n_frames == 3 and m.frame_time == 0.1
    np.testing.assert_allclose(sk.bind.translation[2], [0.5, -1, 0])


def test_rotation_order_follows_the_channel_list():
    m = bvh.loads(SMALL)
    pose = m.pose
    # frame 2, spine: X 30, Y 40, Z 50 intrinsic in listed order -> R = Rx Ry Rz
    ref = Rotation.from_euler("XYZ", [30, 40, 50], degrees=True).as_quat()  # xyzw, intrinsic
    q = pose.rotation[2, 1]
    assert abs(abs(np.dot(q, ref[[3, 0, 1, 2]])) - 1) < 1e-12
    # leg channels Y Z X -> R = Ry Rz Rx
    ref = Rotation.from_euler("YZX", [10, 20, 30], degrees=True).as_quat()
    assert abs(abs(np.dot(pose.rotation[2, 2], ref[[3, 0, 1, 2]])) - 1) < 1e-12
    # leg's Y position channel adds to its offset
    np.testing.assert_allclose(pose.translation[1, 2], [0.5, -0.75, 0])


def test_world_positions_of_a_hand_made_frame():
    m = bvh.loads(SMALL)
    wp = m.world_positions()
    assert wp.shape == (3, 4, 3)
    # frame 1: root at (1, 1, 0) turned 90° about z: the spine offset (0, 1, 0) maps to (-1, 0, 0)
    np.testing.assert_allclose(wp[1, 1], [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(wp[1, 0], [1, 1, 0], atol=1e-12)
    with_end = m.world_positions(end_sites=True)
    assert with_end.shape == (3, 5, 3)
    np.testing.assert_allclose(with_end[0, 4], [0, 2.5, 0], atol=1e-12)
    assert m.skeleton_with_end_sites().names[-1] == "spine_end"


def test_round_trip_to_the_files_precision(tmp_path):
    m = bvh.loads(SMALL)
    path = tmp_path / "out.bvh"
    bvh.save(m, path, precision=4)
    m2 = bvh.load(path)
    assert m2.skeleton.names == m.skeleton.names and m2.channels == m.channels
    np.testing.assert_allclose(bvh.channel_data(m2), bvh.channel_data(m), atol=0.5e-4)
    np.testing.assert_allclose(m2.world_positions(), m.world_positions(), atol=1e-3)
    np.testing.assert_allclose(m2.end_sites[1], m.end_sites[1])


def test_from_pose_writes_any_rotation_and_reads_it_back(tmp_path):
    rng = np.random.default_rng(0)
    sk = Skeleton(["a", "b", "c"], [-1, 0, 1],
                  Pose(np.ones((3, 3)), np.tile([1.0, 0, 0, 0], (3, 1)),
                       [[0, 0, 0], [0, 1, 0], [0, 1, 0]]))
    F = 20
    q = rng.normal(size=(F, 3, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    t = np.broadcast_to(sk.bind.translation, (F, 3, 3)).copy()
    t[:, 0] = rng.normal(size=(F, 3))
    pose = Pose(np.ones((F, 3, 3)), q, t)
    for order in ("Zrotation Xrotation Yrotation", "Xrotation Yrotation Zrotation"):
        rot = tuple(order.split())
        chans = [("Xposition", "Yposition", "Zposition") + rot, rot, rot]
        m = Motion(sk, pose, 1 / 30, channels=chans)
        bvh.save(m, tmp_path / "p.bvh", precision=8)
        back = bvh.load(tmp_path / "p.bvh").pose
        dots = np.abs(np.sum(back.rotation * q, axis=-1))
        np.testing.assert_allclose(dots, 1, atol=1e-9)
        np.testing.assert_allclose(back.translation, t, atol=1e-7)


def test_clip_of_the_motion_samples_the_frames():
    m = bvh.loads(SMALL)
    p = m.clip.sample(m.times)
    np.testing.assert_allclose(p.translation, m.pose.translation, atol=1e-12)
    dots = np.abs(np.sum(p.rotation * m.pose.rotation, axis=-1))
    np.testing.assert_allclose(dots, 1, atol=1e-12)


def test_length_scale():
    m = bvh.loads(SMALL, length_scale=0.5)
    np.testing.assert_allclose(m.world_positions(), bvh.loads(SMALL).world_positions() * 0.5,
                               atol=1e-12)


# ---------------------------------------------------------------- malformed files

def _break(old, new):
    assert old in SMALL
    return SMALL.replace(old, new, 1)


@pytest.mark.parametrize(
    "text, match",
    [
        (SMALL[: SMALL.index("MOTION")], "line 25: no MOTION section"),
        (SMALL[: SMALL.index("JOINT leg")], "file ends inside the HIERARCHY"),
        (SMALL.rsplit("\n", 2)[0], "Frames: 3 declared but the file has 2 data lines"),
        (SMALL.rsplit("\n", 2)[0] + "\n2 1 0 0",
         "line 30: frame has 4 values, expected 13.*truncated"),
        (_break("0 1 0 0 0 0 0 0 0 0 0 0 0", "0 1 0 0 0 0 0 0 0 0 0 0"),
         "line 28: frame has 12 values, expected 13"),
        (_break("1 1 0 90", "1 1 0 abc"), "line 29: 'abc' is not a number"),
        (_break("1 1 0 90", "1 1 0 nan"), "line 29: non-finite"),
        (_break("Frames: 3", "Frames: 5"), "Frames: 5 declared but the file has 3 data lines"),
        (_break("Frames: 3", "Frames: 2"), "line 26: Frames: 2 declared but the file has 3"),
        (_break("Frames: 3", "Frames: 10000000000000"), "declared but the file has 3"),
        (_break("Frames: 3", "Frames: three"), "line 26: Frames: 'three' is not an integer"),
        (_break("Frame Time: 0.1", "Frame Time: -1"), "line 27: Frame Time: -1.0 is not positive"),
        (_break("CHANNELS 3 Xrotation", "CHANNELS 3 Wrotation"),
         "line 9: CHANNELS: unknown channel 'Wrotation'"),
        (_break("CHANNELS 3 Xrotation Yrotation Zrotation",
                "CHANNELS 2 Xrotation Yrotation Zrotation"),
         "line 9: unexpected 'Zrotation'"),
        (_break("OFFSET 0 1 0", "OFFSET 0 x 0"), "line 8: OFFSET: 'x' is not a number"),
        (_break("JOINT leg", "JOINT spine"), "line 15: duplicate joint name 'spine'"),
        (_break("HIERARCHY", "HIERARCH"), "line 1: expected 'HIERARCHY'"),
        (_break("Frame Time: 0.1", "FrameTime: 0.1"), "line 27: expected 'Frame Time:'"),
    ],
)
def test_malformed_files_name_the_line(text, match):
    with pytest.raises(ValueError, match=match):
        bvh.loads(text)


def test_missing_file_is_a_clear_error(tmp_path):
    with pytest.raises(ValueError, match="no such file"):
        bvh.load(tmp_path / "none.bvh")


# ---------------------------------------------------------------- the CMU clips

def test_cmu_clips_load_and_match_an_independent_fk():
    files = [data.path(f"bvh/{take}.bvh") for take in data.CMU_TAKES]
    assert len(files) == 3
    for f in files:
        m = bvh.load(f)
        assert m.skeleton.n_joints == 31 and m.skeleton.names[0] == "Hips"
        assert abs(m.frame_time - 1 / 120) < 1e-6
        wp = m.world_positions()
        assert wp.shape == (m.n_frames, 31, 3) and np.all(np.isfinite(wp))
        # frame 0 is a T-pose: every joint rotation except the root's is zero in the file
        assert np.count_nonzero(np.round(bvh.channel_data(m)[0, 6:], 9)) < 10
        # independent FK with scipy for a few frames
        sk = m.skeleton
        for fr in (1, m.n_frames // 2):
            pose = m.pose[fr]
            R = Rotation.from_quat(pose.rotation[:, [1, 2, 3, 0]])
            world_R = [None] * sk.n_joints
            world_p = np.zeros((sk.n_joints, 3))
            for j in range(sk.n_joints):
                p = sk.parents[j]
                if p < 0:
                    world_R[j], world_p[j] = R[j], pose.translation[j]
                else:
                    world_R[j] = world_R[p] * R[j]
                    world_p[j] = world_p[p] + world_R[p].apply(pose.translation[j])
            np.testing.assert_allclose(wp[fr], world_p, atol=1e-9)


def test_cmu_round_trip(tmp_path):
    f = data.path("bvh/02_03.bvh")
    m = bvh.load(f)
    bvh.save(m, tmp_path / "copy.bvh", precision=4)
    m2 = bvh.load(tmp_path / "copy.bvh")
    np.testing.assert_allclose(bvh.channel_data(m2), bvh.channel_data(m), atol=0.5e-4)
    np.testing.assert_allclose(m2.world_positions(), m.world_positions(), atol=1e-3)
    assert m2.end_sites.keys() == m.end_sites.keys()


# ---------------------------------------------------------------- motion-capture clean-up

def _noisy_walk(rng, noise=0.02):
    from animlib.lessons import models
    from animlib import quaternion as quat

    sk = models.humanoid()
    clip = models.walk()
    t = np.arange(0, 2.2, 1 / 60)
    pose = clip.sample(t, sk)
    jitter = quat.from_rotation_vector(rng.normal(0, noise, pose.rotation.shape[:-1] + (3,)))
    q = quat.mul(pose.rotation, jitter)
    return sk, t, pose, pose.replace(rotation=q)


def test_make_continuous_removes_sign_flips():
    rng = np.random.default_rng(1)
    _, _, pose, _ = _noisy_walk(rng)
    signs = np.where(rng.random(pose.rotation.shape[:-1] + (1,)) < 0.3, -1, 1)
    flipped = pose.replace(rotation=pose.rotation * signs)
    fixed = mocap.make_continuous(flipped).rotation
    assert np.all(np.sum(fixed[1:] * fixed[:-1], axis=-1) >= 0)
    np.testing.assert_allclose(np.abs(np.sum(fixed * pose.rotation, axis=-1)), 1, atol=1e-12)


def test_smoothing_reduces_jitter():
    rng = np.random.default_rng(2)
    _, _, clean, noisy = _noisy_walk(rng)

    def err(p):
        d = np.abs(np.sum(p.rotation * clean.rotation, axis=-1))
        return np.mean(2 * np.arccos(np.clip(d, 0, 1)))

    smoothed = mocap.smooth(noisy, sigma=2.0)
    assert err(smoothed) < 0.5 * err(noisy)
    np.testing.assert_allclose(np.linalg.norm(smoothed.rotation, axis=-1), 1, atol=1e-12)
    with pytest.raises(ValueError, match="sigma"):
        mocap.smooth(noisy, sigma=-1)


def test_gaussian_filter_keeps_constants_and_wraps():
    x = np.full((20, 3), 2.5)
    np.testing.assert_allclose(mocap.gaussian_filter(x, 3.0), x)
    s = np.sin(np.linspace(0, 2 * np.pi, 40, endpoint=False))
    w = mocap.gaussian_filter(s, 2.0, mode="wrap")
    shifted = mocap.gaussian_filter(np.roll(s, 7), 2.0, mode="wrap")
    np.testing.assert_allclose(w, np.roll(shifted, -7), atol=1e-12)


def test_tpose_detection_and_resampling_on_cmu():
    m = data.cmu("02_01")
    assert mocap.tpose_frames(m) == 1
    clean = mocap.drop_tpose(m)
    assert clean.n_frames == m.n_frames - 1
    assert mocap.tpose_frames(clean) == 0
    fps = 1 / (4 * clean.frame_time)  # the file's 0.0083333 s is not exactly 1/120
    r = mocap.resample(clean, fps)
    assert isinstance(r, Motion) and abs(r.fps - fps) < 1e-9
    assert r.n_frames == int(np.floor(clean.duration * fps + 1e-9)) + 1
    # every 4th frame of the 120 fps take is a frame of the 30 fps one
    np.testing.assert_allclose(r.world_positions(), clean.world_positions()[::4][: r.n_frames],
                               atol=1e-6)


def test_windows_line_endings_tabs_and_trailing_blank_lines():
    text = SMALL.replace("\n", "\r\n").replace("  ", "\t") + "\r\n\r\n"
    a, b = bvh.loads(text), bvh.loads(SMALL)
    np.testing.assert_array_equal(a.pose.rotation, b.pose.rotation)
    np.testing.assert_array_equal(a.pose.translation, b.pose.translation)
    assert a.skeleton.names == b.skeleton.names


def test_position_channels_after_rotation_channels():
    text = SMALL.replace("CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation",
                         "CHANNELS 6 Zrotation Xrotation Yrotation Xposition Yposition Zposition")
    a, b = bvh.loads(text), bvh.loads(SMALL)
    # same numbers in another column order: reorder b's root columns to compare
    bd = bvh.channel_data(b)
    moved = bvh.from_channels(b.skeleton, a.channels,
                              np.concatenate([bd[:, 3:6], bd[:, 0:3], bd[:, 6:]], axis=1),
                              b.frame_time)
    np.testing.assert_allclose(moved.world_positions(), b.world_positions(), atol=1e-12)


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(1, 8), frames=st.integers(1, 6),
       precision=st.integers(3, 8))
def test_round_trip_property_random_hierarchies(seed, n, frames, precision):
    rng = np.random.default_rng(seed)
    parents = [-1] + [int(rng.integers(0, j)) for j in range(1, n)]
    sk = Skeleton([f"j{j}" for j in range(n)], parents,
                  Pose(np.ones((n, 3)), np.tile([1.0, 0, 0, 0], (n, 1)),
                       np.round(rng.normal(size=(n, 3)), 5)))
    axes = ["Xrotation", "Yrotation", "Zrotation"]
    channels = []
    for j in range(n):
        rot = list(rng.permutation(axes))
        pos = list(rng.permutation(["Xposition", "Yposition", "Zposition"])) if j == 0 else []
        channels.append(tuple(pos + rot) if rng.random() < 0.9 or j == 0 else ())
    C = sum(len(c) for c in channels)
    data = rng.uniform(-180, 180, (frames, C))
    ends = {j: rng.normal(size=3) for j in range(n) if rng.random() < 0.4}
    m = bvh.from_channels(sk, tuple(channels), data, 1 / 30, end_sites=ends)
    back = bvh.loads(bvh.dumps(m, precision=precision))
    # the file is depth-first: map the joints back by name
    perm = [back.skeleton.index(name) for name in sk.names]
    assert [back.channels[k] for k in perm] == list(m.channels)
    parent_names = [None if p < 0 else back.skeleton.names[p] for p in back.skeleton.parents]
    assert [parent_names[k] for k in perm] == [None if p < 0 else sk.names[p] for p in parents]
    np.testing.assert_allclose(back.skeleton.bind.translation[perm], sk.bind.translation,
                               atol=0.5 * 10.0**-precision + 1e-12)
    np.testing.assert_allclose(back.world_positions()[:, perm], m.world_positions(),
                               atol=1e-2 * 10.0 ** (3 - precision) * (1 + n))
    assert {back.skeleton.names[k] for k in back.end_sites} == {sk.names[k] for k in ends}
    again = bvh.loads(bvh.dumps(back, precision=precision))  # a depth-first file round-trips
    assert again.channels == back.channels and again.skeleton.names == back.skeleton.names
    np.testing.assert_allclose(again.world_positions(), back.world_positions(),
                               atol=1e-2 * 10.0 ** (3 - precision) * (1 + n))
    dots = np.abs(np.sum(again.pose.rotation * back.pose.rotation, axis=-1))
    np.testing.assert_allclose(dots, 1.0, atol=1e-2 * 10.0 ** (3 - precision))
