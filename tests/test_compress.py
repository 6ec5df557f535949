"""Tests of animlib.compress: shell metric, quantisation, key reduction, compress/sample, report.

The package re-exports its public API, so the tests use ``cz.<name>`` only."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from animlib import compress as cz
from animlib.lessons import models
from animlib import quaternion as quat
from animlib.skeleton import Pose

CMU_TO_METRES = 0.056444


@pytest.fixture(scope="module")
def sk():
    return models.humanoid()


@pytest.fixture(scope="module")
def walk_dense(sk):
    t, pose = models.walk().to_dense(60.0, sk)
    return pose


def test_shell_error_zero_for_equal_poses_and_rotation_lever(sk):
    p = sk.rest_pose(shape=(3,))
    assert np.all(cz.shell_error(sk, p, p) == 0)
    # turning the root by a small angle moves a vertex at distance r by about angle · r
    a = 1e-4
    q = p.rotation.copy()
    q[:, 0] = quat.from_axis_angle([0, 1, 0], a)
    e = cz.shell_error(sk, p, p.replace(rotation=q))
    pos = sk.bind_positions()
    hand = sk.index("l_hand")   # on the +x axis: its farthest vertex is 3 cm further out
    assert e[0, hand] == pytest.approx(a * (pos[hand, 0] + 0.03), rel=1e-3)
    assert e[0, 0] == pytest.approx(a * 0.03, rel=1e-3)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(6, 20))
def test_smallest_three_round_trip_error_bound(seed, bits):
    q = quat.random(shape=200, rng=np.random.default_rng(seed))
    back = cz.dequantize_rotations(*cz.quantize_rotations(q, bits), bits)
    step = np.sqrt(2) / ((1 << bits) - 1)
    # each stored component is off by at most step/2; the angle by ~ 2·√3·step/2 (+ the
    # rebuilt component)
    assert np.max(quat.angle_between(q, back)) <= 4 * step
    np.testing.assert_allclose(np.linalg.norm(back, axis=-1), 1.0, atol=1e-12)


def test_smallest_three_at_the_edges():
    q = np.array([[1.0, 0, 0, 0], [0, 0, 0, -1.0], [0.5, 0.5, -0.5, 0.5],
                  [np.sqrt(0.5), -np.sqrt(0.5), 0, 0]])
    back = cz.dequantize_rotations(*cz.quantize_rotations(q, 12), 12)
    assert np.max(quat.angle_between(q, back)) < 1e-3
    with pytest.raises(ValueError, match="bits"):
        cz.quantize_rotations(q, 40)


def test_range_quantisation_round_trip():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(4, 50, 3)) * [1, 10, 0]     # one constant component
    codes, lo, ext = cz.quantize_range(x, 10)
    back = cz.dequantize_range(codes, 10, lo, ext)
    assert np.all(np.abs(back - x) <= 0.5 * ext[:, None] / 1023 + 1e-6 * np.abs(x).max())


def test_reduce_keys_within_tolerance_and_few_keys_for_smooth_data():
    F = 200
    t = np.linspace(0, 2 * np.pi, F)
    x = np.stack([np.sin(t), np.cos(2 * t), 0.1 * t], axis=-1)[None]   # (1, F, 3)
    counts = []
    for tol in (1e-2, 1e-3, 1e-4):
        mask, err = cz.reduce_keys("translation", x, x, np.array([tol]))
        assert err.max() <= tol
        assert mask[0, 0] and mask[0, -1]
        counts.append(mask.sum())
    assert counts[0] < F / 4 and counts[0] < counts[1] <= counts[2]
    # noise cannot be reduced: nearly every frame stays a key
    noisy = x + np.random.default_rng(1).normal(scale=1e-3, size=x.shape)
    mask, err = cz.reduce_keys("translation", noisy, noisy, np.array([1e-5]))
    assert err.max() <= 1e-5 and mask.sum() > 0.8 * F


def test_cubic_through_all_keys_is_the_data():
    x = np.random.default_rng(2).normal(size=(3, 30, 4))
    np.testing.assert_allclose(cz.cubic_through_keys(x, np.ones((3, 30), bool)), x)


@pytest.mark.parametrize("tol", [1e-3, 1e-4])
def test_compress_procedural_walk_within_tolerance(sk, walk_dense, tol):
    c = cz.compress(sk, walk_dense, 60.0, tolerance=tol)
    assert c.max_error <= tol
    back = c.decompress()
    err = cz.shell_error(sk, walk_dense, back)
    assert err.max() <= tol and err.max() == pytest.approx(c.max_error)
    assert c.ratio > 10            # smooth procedural data compresses well
    assert c.nbytes() < c.raw_nbytes()


def test_coarser_tolerance_gives_a_smaller_clip(sk, walk_dense):
    sizes = [cz.compress(sk, walk_dense, 60.0, tolerance=t).nbytes() for t in (1e-2, 1e-3, 1e-4)]
    assert sizes[0] < sizes[1] < sizes[2]


def test_sample_between_frames_and_clamped(sk, walk_dense):
    c = cz.compress(sk, walk_dense, 60.0, tolerance=1e-4)
    p = c.sample(np.array([[0.0, 0.5 / 60], [-1.0, 99.0]]))
    assert p.shape == (2, 2)
    first, last = c.sample(0.0), c.sample(c.duration)
    np.testing.assert_allclose(p.rotation[1, 0], first.rotation, atol=1e-12)
    np.testing.assert_allclose(p.rotation[1, 1], last.rotation, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(p.rotation, axis=-1), 1.0)


def test_constant_channels_cost_nothing_per_frame(sk):
    pose = sk.rest_pose(shape=(100,))
    c = cz.compress(sk, pose, 30.0)
    # the constant tracks (the bone offsets) sit on a grid of at most 1/64 of the tolerance
    assert not c.streams and 0 < c.max_error < 1e-4 / 8
    assert c.nbytes() < 21 * 3 * 4            # fewer bytes than the bone offsets as float32
    c2 = cz.compress(sk, sk.rest_pose(shape=(1000,)), 30.0)
    assert c2.nbytes() == c.nbytes()


def test_compress_validates(sk, walk_dense):
    with pytest.raises(ValueError, match="tolerance"):
        cz.compress(sk, walk_dense, 60.0, tolerance=0.0)
    with pytest.raises(ValueError, match="fps"):
        cz.compress(sk, walk_dense, np.nan)
    with pytest.raises(ValueError, match="at least 2 frames"):
        cz.compress(sk, walk_dense[:1], 60.0)
    with pytest.raises(ValueError, match="pose"):
        cz.compress(sk, Pose.identity(3, shape=(5,)), 60.0)


def test_report_totals_and_progress(sk, capsys):
    calls = []
    items = [(n, sk, models.clips()[n].to_dense(30.0, sk)[1], 30.0) for n in ("walk", "wave")]
    rep, comp = cz.report(items, tolerance=1e-3,
                          progress=lambda done, total: calls.append((done, total)))
    assert calls == [(1, 2), (2, 2)]                  # progress(done, total) after each clip
    assert rep.raw_bytes == sum(c.raw_nbytes() for c in comp)
    assert rep.compressed_bytes == sum(c.nbytes() for c in comp)
    assert rep.max_error <= 1e-3 and rep.p99_error <= rep.max_error
    assert "total" in str(rep) and len(rep.rows) == 2
    row = rep.rows[1]
    assert isinstance(row, cz.ReportRow) and row.name == "wave" and row.method == comp[1].method
    assert (row.compressed_bytes, row.n_frames) == (comp[1].nbytes(), comp[1].n_frames)
    # no callback, no output: presentation is the caller's (animlib.viz.progress_bar)
    cz.report(items[:1], tolerance=1e-2)
    assert capsys.readouterr() == ("", "")


def test_progress_bar_outside_jupyter_writes_one_line(capsys):
    from animlib.viz.progress import progress_bar

    bar = progress_bar(description="clips")
    for i in range(4):
        bar(i, 3)
    err = capsys.readouterr().err
    assert err.endswith("clips 3/3   \n") and err.count("\n") == 1


def test_compressed_clip_and_report_declare_every_field(sk, walk_dense):
    import dataclasses

    for method in ("keys", "segments"):
        c = cz.compress(sk, walk_dense[:40], 60.0, tolerance=1e-3, method=method,
                        rebalance=False)
        assert set(vars(c)) == {f.name for f in dataclasses.fields(cz.CompressedClip)}
        assert c.method == method and c.errors.shape == (40, sk.n_joints)
    assert c.bit_rates.shape == (len(c.components), 1)          # one segment of 256 frames
    assert dataclasses.is_dataclass(cz.Report) and dataclasses.is_dataclass(cz.ReportRow)


def test_options_are_keyword_only(sk):
    p = sk.rest_pose(shape=(2,))
    with pytest.raises(TypeError):
        cz.shell_error(sk, p, p, 0.03)
    with pytest.raises(TypeError):
        cz.compress(sk, p, 30.0, 1e-4)
    with pytest.raises(TypeError):
        cz.quantize_range(np.zeros((2, 3)), 8, 0.0)
    assert cz.shell_error(sk, p, p, shell_distance=0.1).shape == (2, sk.n_joints)


def test_checker_smallest_three_verdicts():
    from animlib import check

    def right(q, b):                   # written out: calling animlib.compress is refused
        i = int(np.argmax(np.abs(q)))
        q = q if q[i] >= 0 else -q
        rest = np.delete(q, i)
        n = (1 << b) - 1
        c = np.round((np.clip(rest * np.sqrt(2), -1, 1) + 1) / 2 * n) / n * 2 - 1
        c /= np.sqrt(2)
        out = np.insert(c, i, np.sqrt(max(0.0, 1 - (c * c).sum())))
        return out / np.linalg.norm(out)

    def library(q, b):
        return cz.dequantize_rotations(*cz.quantize_rotations(q, b), b)

    def drop_w(q, b):                  # the classic shortcut: always drop w
        q = q if q[0] >= 0 else -q
        n = (1 << b) - 1
        c = (np.round((np.clip(q[1:] * np.sqrt(2), -1, 1) + 1) / 2 * n) / n * 2 - 1) / np.sqrt(2)
        return np.concatenate([[np.sqrt(max(0.0, 1 - (c * c).sum()))], c])

    assert check.smallest_three(right).status == "passed"
    assert check.smallest_three(library).status == "failed"      # write it yourself
    r = check.smallest_three(drop_w)
    failed = {s.name for s in r.subtests if not s.passed}
    assert "rotations near 180° (w ≈ 0)" in failed and r.status == "failed"

    def stub(q, b):
        raise NotImplementedError

    assert check.smallest_three(stub).status == "not attempted"


# --------------------------------------------------------------------------- segments method

@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(0, 2), st.integers(1, 40))
def test_prediction_residuals_round_trip(seed, order, n):
    x = np.random.default_rng(seed).integers(-(1 << 20), 1 << 20, size=(3, n))
    r = cz.predict_residuals(x, order)
    np.testing.assert_array_equal(cz.integrate_residuals(r, order), x)
    np.testing.assert_array_equal(r[:, 0], x[:, 0])          # the first head is the code
    if order == 1 and n > 1:
        np.testing.assert_array_equal(r[:, 1:], np.diff(x, axis=1))


@settings(max_examples=40, deadline=None)
@given(st.lists(st.integers(-5000, 5000), min_size=0, max_size=60), st.integers(0, 12))
def test_rice_code_round_trip_and_length(values, k):
    r = np.array(values, np.int64)
    z = cz.zigzag(r)
    assert np.all(z >= 0)
    np.testing.assert_array_equal(cz.unzigzag(z), r)
    unary, low = cz.rice_encode(z, k)
    assert len(unary) + len(low) == int(((z >> k) + 1 + k).sum())
    np.testing.assert_array_equal(cz.rice_decode(unary, low, k, len(z)), z)


def test_rice_code_per_value_parameters_and_bad_input():
    z = np.array([0, 1, 900, 3, 70000])
    k = np.array([0, 3, 5, 0, 12])
    unary, low = cz.rice_encode(z, k)
    np.testing.assert_array_equal(cz.rice_decode(unary, low, k, len(z)), z)
    with pytest.raises(ValueError, match="non-negative"):
        cz.rice_encode([-1, 2], 2)


def test_segments_method_on_the_procedural_walk(sk, walk_dense):
    c = cz.compress(sk, walk_dense, 60.0, tolerance=1e-4, method="segments", rebalance=False)
    assert c.method == "segments" and c.max_error <= 1e-4
    err = cz.shell_error(sk, walk_dense, c.decompress())
    assert err.max() <= 1e-4 and err.max() == pytest.approx(c.max_error)
    p = c.sample(np.array([0.5, 10.5]) / 60.0)             # between frames: unit rotations
    np.testing.assert_allclose(np.linalg.norm(p.rotation, axis=-1), 1.0, atol=1e-12)
    coarse = cz.compress(sk, walk_dense, 60.0, tolerance=1e-3, method="segments",
                         rebalance=False)
    assert coarse.nbytes() < c.nbytes() and coarse.max_error <= 1e-3


def test_compress_rejects_unknown_method(sk, walk_dense):
    with pytest.raises(ValueError, match="method"):
        cz.compress(sk, walk_dense, 60.0, method="zip")
    with pytest.raises(ValueError, match="segment"):
        cz.compress(sk, walk_dense, 60.0, method="segments", segment=1)


def _independent_shell_error(skel, raw, lossy, distance=0.03):
    """The shell metric recomputed here without animlib.compress (model-space vertices)."""
    from animlib.skeleton import forward_kinematics

    a, b = forward_kinematics(skel, raw), forward_kinematics(skel, lossy)
    verts = np.concatenate([np.eye(3) * distance, np.ones((1, 3))])        # (4, 3) columns
    return np.linalg.norm(np.einsum("...ij,jk->...ik", (a - b)[..., :3, :], verts), axis=-2)


def _cmu(name, fps=None):
    from animlib import data, mocap

    m = mocap.drop_tpose(data.cmu(name, length_scale=CMU_TO_METRES))
    return m if fps is None else mocap.resample(m, fps)


def test_cmu_take_at_24fps_from_real_bytes_within_the_max_error():
    """ACL's setting: a CMU take at 24 fps, the ratio and the error measured on the bytes."""
    m = _cmu("02_01", fps=24.0)
    c = cz.compress(m, tolerance=1e-4)
    data = c.to_bytes()
    back = cz.decompress(data)                              # the bytes alone, no skeleton
    err = _independent_shell_error(m.skeleton, m.pose, back.decompress())
    assert err.max() <= 1e-4                 # fails if any vertex of any frame is off by more
    ratio = m.pose.shape[0] * m.skeleton.n_joints * 40 / len(data)
    assert ratio >= 21.0                     # 21.7:1 (20.8:1 over the three takes)
    # the error budget goes where the lever is: the hips get finer steps than a thumb
    sk = m.skeleton
    steps = {(j, k): np.log2(cz.SEGMENT_STEPS[b]).mean() for (t, j, k), b in
             zip(c.components, c.bit_rates, strict=True) if t == "rotation"}
    hips = np.mean([v for (j, _), v in steps.items() if j == sk.index("Hips")])
    thumb = np.mean([v for (j, _), v in steps.items() if j == sk.index("LThumb")])
    assert thumb > hips + 3                  # a step 8 times coarser at the thumb


def _code_offsets(m, c):
    """Per stored code, (decoded value − raw value) / step: within ±0.5 for nearest rounding."""
    from animlib.compress import container

    p = container.unpack(c.to_bytes())
    seg_of = np.arange(p["n_frames"]) // p["segment"]
    rot = np.swapaxes(m.pose.rotation, 0, 1)
    raw = {"rotation": np.where(rot[..., :1] < 0, -rot, rot),          # drop W: w >= 0
           "translation": np.swapaxes(m.pose.translation, 0, 1)}
    out = [(codes * container.STEPS[rates[seg_of]] - raw[t][j][:, k])
           / container.STEPS[rates[seg_of]]
           for (t, j, k), codes, rates in zip(p["comps"], p["codes"], p["rates"], strict=True)]
    return np.abs(np.concatenate(out))


def test_rounding_search_moves_codes_off_the_nearest_and_shrinks_the_clip():
    """The rounding search: some codes leave the nearest rounding, the bound still holds on
    the bytes, and the clip is clearly smaller than with nearest rounding."""
    m = _cmu("02_03", fps=24.0)
    near = cz.compress(m, rounding="nearest")
    found = cz.compress(m)                                   # rounding="search"
    for c in (near, found):
        err = _independent_shell_error(m.skeleton, m.pose, cz.decompress(c.to_bytes())
                                       .decompress())
        assert err.max() <= 1e-4
    assert len(found.to_bytes()) < 0.95 * len(near.to_bytes())       # 2 450 against 2 663
    off_near, off_found = _code_offsets(m, near), _code_offsets(m, found)
    assert off_near.max() <= 0.5 + 1e-6                      # every code is the nearest one
    moved = np.mean(off_found > 0.5 + 1e-6)
    assert 0.01 < moved < 0.5                                # 12 % of the codes moved
    with pytest.raises(ValueError, match="rounding"):
        cz.compress(m, rounding="floor")


def test_cmu_take_segments_beat_keyframes_and_keep_the_bound_between_samples():
    m = _cmu("02_03", fps=24.0)
    c = cz.compress(m, tolerance=1e-4, rebalance=False)
    keys = cz.compress(m, tolerance=1e-4, method="keys")
    assert c.max_error <= 1e-4 and keys.max_error <= 1e-4
    assert c.ratio > 1.5 * keys.ratio        # ACL's scheme beats keyframes on noisy mocap
    err = _independent_shell_error(m.skeleton, m.pose, c.decompress())
    assert err.max() <= 1e-4 and np.percentile(err.max(axis=-1), 99) <= 1e-4


def test_segments_method_short_clips_and_a_spinning_joint_without_warnings(sk, walk_dense):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")                      # no RuntimeWarning on empty bodies
        for F in (2, 3, 17):
            c = cz.compress(sk, walk_dense[:F], 60.0, method="segments", rebalance=False)
            assert c.max_error <= 1e-4 and c.nbytes() > 0
        # a joint turning three times: w changes sign, the drop-W fold jumps
        F = walk_dense.shape[0]
        q = walk_dense.rotation.copy()
        q[:, 0] = quat.from_axis_angle(np.array([0, 1.0, 0]), np.linspace(0, 6 * np.pi, F))
        spin = walk_dense.replace(rotation=q)
        c = cz.compress(sk, spin, 60.0, method="segments", rebalance=False)
    assert cz.shell_error(sk, spin, c.decompress()).max() <= 1e-4
    half = c.sample((np.arange(F - 1) + 0.5) / 60.0)     # between frames: no flips, unit norm
    np.testing.assert_allclose(np.linalg.norm(half.rotation, axis=-1), 1.0, atol=1e-12)
    assert quat.angle_between(half.rotation[:, 0], spin.rotation[1:, 0]).max() < 0.2
