"""Tests for animlib.lessons.models: the humanoid, the arm chain and the procedural clips."""
from __future__ import annotations

import numpy as np
import pytest

from animlib.lessons import models
from animlib.clip import Clip
from animlib.skeleton import forward_kinematics


@pytest.fixture(scope="module")
def all_clips():
    return models.clips()


def test_humanoid_is_y_up_metres_and_symmetric():
    sk = models.humanoid()
    assert 18 <= sk.n_joints <= 24 and sk.names[0] == "hips"
    for n in ("spine", "chest", "neck", "head", "l_shoulder", "l_elbow", "l_wrist", "r_knee"):
        sk.index(n)
    p = sk.bind_positions()
    assert 1.5 < p[:, 1].max() < 1.9 and abs(p[:, 1].min()) < 0.05  # toes on the ground
    for j, n in enumerate(sk.names):  # mirror symmetry of l_/r_ joints about x = 0
        if n.startswith("l_"):
            np.testing.assert_allclose(p[sk.index("r_" + n[2:])], p[j] * [-1, 1, 1], atol=1e-12)
    assert sk.bind_positions()[sk.index("l_shoulder"), 0] > 0  # left is +x (facing +z)


def test_arm_chain():
    sk = models.arm((0.3, 0.0, 0.1))
    np.testing.assert_allclose(sk.bone_lengths(), [0, 0.3, 0.0, 0.1])
    np.testing.assert_array_equal(sk.chain("hand"), [0, 1, 2, 3])
    with pytest.raises(ValueError, match="lengths"):
        models.arm((0.3, -1.0))
    with pytest.raises(ValueError, match="names"):
        models.arm((0.3,), names=("a", "b", "c"))


def test_every_clip_is_cyclic_and_unit(all_clips):
    sk = models.humanoid()
    assert set(all_clips) == set(models.CLIP_NAMES)
    for name, c in all_clips.items():
        assert isinstance(c, Clip) and c.loop and c.name == name
        a, b = c.sample(0.0, sk), c.sample(c.duration - 1e-9, sk)
        dots = np.abs(np.sum(a.rotation * b.rotation, axis=-1))
        np.testing.assert_allclose(dots, 1, atol=1e-6, err_msg=name)
        np.testing.assert_allclose(a.translation, b.translation, atol=1e-6, err_msg=name)
        t = np.linspace(0, c.duration, 97)
        q = c.sample(t, sk).rotation
        np.testing.assert_allclose(np.linalg.norm(q, axis=-1), 1, atol=1e-9, err_msg=name)


def test_locomotion_is_phase_aligned(all_clips):
    sk = models.humanoid()
    la, ra = sk.index("l_ankle"), sk.index("r_ankle")
    ground = sk.bind_positions()[la, 1]
    phase = np.linspace(0, 1, 200, endpoint=False)
    for name in models.LOCOMOTION:
        c = all_clips[name]
        y = forward_kinematics(sk, c.sample_phase(phase, sk))[..., 1, 3]
        # the lower ankle is planted at its bind height in every frame
        np.testing.assert_allclose(np.minimum(y[:, la], y[:, ra]), ground, atol=0.01, err_msg=name)
        # left foot planted at phase 0, right at 0.5, and each lifts in between
        assert abs(y[0, la] - ground) < 0.01, name
        assert abs(y[100, ra] - ground) < 0.01, name
        assert y[:, la].max() - ground > 0.03 and y[:, ra].max() - ground > 0.03, name
        lc = c.sample_meta("left_contact", phase * c.duration)[:, 0]
        rc = c.sample_meta("right_contact", phase * c.duration)[:, 0]
        assert lc[0] == 1 and rc[100] == 1 and lc[100] == 0 and rc[0] == 0, name


def test_clips_differ_where_they_should(all_clips):
    sk = models.humanoid()
    hand = sk.index("r_hand")
    pos = {n: forward_kinematics(sk, c.sample_phase(np.linspace(0, 1, 16), sk))[..., :3, 3]
           for n, c in all_clips.items()}
    up, straight, down = (pos[k][:, hand, 1].mean() for k in ("aim_up", "aim_straight", "aim_down"))
    assert up > straight > down
    assert pos["aim_straight"][:, hand, 2].mean() > 0.3  # held forward (+z)
    assert pos["wave"][:, hand, 1].min() > 1.5            # the waving hand is above the head
    assert np.ptp(pos["wave"][:, hand, 0]) > 0.1           # and it moves side to side
    vl = all_clips["strafe_left"].sample_meta("root_velocity", 0.0)
    vr = all_clips["strafe_right"].sample_meta("root_velocity", 0.0)
    assert vl[0] > 0 > vr[0]
    assert all_clips["run"].sample_meta("root_velocity", 0.0)[2] > \
        all_clips["walk"].sample_meta("root_velocity", 0.0)[2] > 0


def test_fast_run_left_and_right():
    # the lecture's "Rychlý běh doprava/doleva": faster than the strafes, a shorter cycle,
    # mirror images of each other, registered among the locomotion clips
    all_clips = models.clips()
    assert {"run_left", "run_right"} <= set(models.LOCOMOTION)
    rl, rr = all_clips["run_left"], all_clips["run_right"]
    vl, vr = rl.sample_meta("root_velocity", 0.0), rr.sample_meta("root_velocity", 0.0)
    sl = all_clips["strafe_left"].sample_meta("root_velocity", 0.0)
    assert vl[0] > sl[0] > 0 > vr[0] and np.isclose(vl[0], -vr[0])
    assert rl.duration < all_clips["strafe_left"].duration
    sk = models.humanoid()
    ph = np.linspace(0, 1, 9)
    pl = forward_kinematics(sk, rl.sample_phase(ph, sk))[..., :3, 3]
    pr = forward_kinematics(sk, rr.sample_phase(ph, sk))[..., :3, 3]
    la, ra = sk.index("l_ankle"), sk.index("r_ankle")
    # a wider stance than the strafe, the left foot out to +x for run_left, right to -x
    ps = forward_kinematics(sk, all_clips["strafe_left"].sample_phase(ph, sk))[..., :3, 3]
    width = lambda p: np.ptp(p[:, la, 0] - p[:, ra, 0])   # noqa: E731
    assert width(pl) > width(ps)
    assert pl[:, la, 0].max() > pr[:, la, 0].max()
