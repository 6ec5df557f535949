"""The byte format of animlib.compress: round trips, a fresh process, damaged bytes, many clips.
"""
from __future__ import annotations

import struct
import subprocess
import sys
import zlib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from animlib import compress as cz
from animlib.compress import container
from animlib.lessons import models
from animlib.skeleton import Pose


@pytest.fixture(scope="module")
def sk():
    return models.humanoid()


@pytest.fixture(scope="module")
def walk(sk):
    return models.walk().to_dense(60.0, sk)[1]


@pytest.fixture(scope="module")
def small(sk, walk):
    """A short clip compressed coarsely: a few hundred bytes to damage."""
    return cz.compress(sk, walk[:40], 60.0, tolerance=1e-3, rebalance=False, name="walk")


def test_bytes_are_the_size_and_decode_to_the_measured_clip(sk, walk, small):
    data = small.to_bytes()
    assert isinstance(data, bytes) and data[:4] == cz.MAGIC and data[4] == cz.VERSION
    assert small.nbytes() == len(data) and small.ratio == small.raw_nbytes() / len(data)
    assert small.raw_nbytes() == 40 * sk.n_joints * 10 * 4
    assert small.ratio7 == pytest.approx(0.7 * small.ratio)
    back = cz.decompress(data, sk)
    assert (back.n_frames, back.n_joints, back.fps, back.name) == (40, sk.n_joints, 60.0, "walk")
    err = cz.shell_error(sk, walk[:40], back.decompress())
    assert err.max() <= 1e-3 and err.max() == small.max_error
    # bytes -> clip -> bytes: the parsed fields write the same bytes again
    assert container.repack(container.unpack(data)) == data
    assert back.to_bytes() == data and cz.decompress(memoryview(data), sk).nbytes() == len(data)


def test_a_fresh_process_decodes_the_bytes_alone(sk, walk, tmp_path):
    c = cz.compress(sk, walk, 60.0, tolerance=1e-4, rebalance=False)
    f = tmp_path / "walk.alcz"
    f.write_bytes(c.to_bytes())
    out = tmp_path / "poses.npz"
    # no skeleton in the fresh process: the bone offsets are in the bytes
    code = ("import sys, numpy as np\n"
            "from animlib import compress\n"
            "c = compress.decompress(open(sys.argv[1], 'rb').read())\n"
            "p = c.decompress(); s = c.sample(np.array([0.1, 0.55]))\n"
            "np.savez(sys.argv[2], r=p.rotation, t=p.translation, s=p.scale, sr=s.rotation)\n")
    subprocess.run([sys.executable, "-c", code, str(f), str(out)], check=True, timeout=120)
    got = np.load(out)
    mine = c.decompress()
    np.testing.assert_array_equal(got["r"], mine.rotation)
    np.testing.assert_array_equal(got["t"], mine.translation)
    np.testing.assert_array_equal(got["s"], mine.scale)
    assert np.abs(got["t"][:, 1:] - sk.bind.translation[1:]).max() < 1e-5    # the offsets
    np.testing.assert_array_equal(got["sr"], c.sample(np.array([0.1, 0.55])).rotation)
    err = cz.shell_error(sk, walk, Pose(got["s"], got["r"], got["t"]))
    assert err.max() <= 1e-4 and err.max() == c.max_error


@settings(max_examples=60, deadline=None)
@given(st.data())
def test_any_flipped_byte_or_cut_is_a_clear_value_error(small, sk, data):
    b = bytearray(small.to_bytes())
    if data.draw(st.booleans(), label="flip"):
        i = data.draw(st.integers(0, len(b) - 1), label="index")
        b[i] ^= data.draw(st.integers(1, 255), label="xor")
    else:
        b = b[:data.draw(st.integers(0, len(b) - 1), label="cut")]
    with pytest.raises(ValueError, match="data"):
        cz.decompress(bytes(b), sk)


@settings(max_examples=80, deadline=None)
@given(st.data())
def test_a_damaged_body_with_a_valid_checksum_never_crashes(small, sk, data):
    """Past the checksum (a forged one), the parser still checks every field it reads."""
    b = bytearray(small.to_bytes())
    start = container.HEADER_BYTES + len("walk")
    for _ in range(data.draw(st.integers(1, 3), label="flips")):
        i = data.draw(st.integers(start, len(b) - 1), label="index")
        b[i] ^= data.draw(st.integers(1, 255), label="xor")
    forged = _forge(bytes(b))
    try:
        clip = cz.decompress(forged, sk)
    except ValueError as e:
        assert str(e).startswith("data:")
    else:                                   # a flip inside the values decodes to other values
        p = clip.decompress()
        assert all(np.isfinite(x).all() for x in (p.scale, p.rotation, p.translation))
        np.testing.assert_allclose(np.linalg.norm(p.rotation, axis=-1), 1.0, atol=1e-9)


def _forge(data: bytes, **fields) -> bytes:
    """``data`` with header fields replaced and a valid checksum (a crafted header)."""
    names = ("magic", "version", "flags", "joints", "frames", "fps", "segment", "name_len",
             "skeleton_hash", "body_len")
    head = dict(zip(names, container._HEAD.unpack_from(data), strict=True))
    head.update(fields)
    h = container._HEAD.pack(*(head[k] for k in names))
    rest = data[container.HEADER_BYTES:]
    crc = zlib.crc32(rest, zlib.crc32(h)) & 0xFFFFFFFF
    return h + struct.pack("<I", crc) + rest


@pytest.mark.parametrize("fields, message", [
    (dict(frames=2**32 - 1), "cannot be held|truncated|corrupt"),
    (dict(joints=65535), "truncated|corrupt"),
    (dict(segment=1), "corrupt header"),
    (dict(fps=float("nan")), "corrupt header"),
    (dict(body_len=2**32 - 1), "declares"),
    (dict(name_len=60000), "declares"),
    (dict(version=99), "version 99"),
    (dict(magic=b"ZIP!"), "magic"),
])
def test_absurd_header_fields_fail_before_any_large_allocation(small, sk, fields, message):
    import tracemalloc

    forged = _forge(small.to_bytes(), **fields)
    tracemalloc.start()
    with pytest.raises(ValueError, match=message):
        cz.decompress(forged, sk)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 50 * len(forged) * 8 + 2**20          # about the data's size, never 2**32


def test_not_bytes_wrong_skeleton_and_keys_clips(small, sk, walk):
    with pytest.raises(ValueError, match="expected bytes"):
        cz.decompress("ALCZ")
    alone = cz.decompress(small.to_bytes()).decompress()   # no skeleton needed
    with_sk = cz.decompress(small.to_bytes(), sk).decompress()
    np.testing.assert_array_equal(alone.translation, with_sk.translation)
    np.testing.assert_array_equal(alone.rotation, with_sk.rotation)
    with pytest.raises(ValueError, match="Skeleton of 21 joints"):
        cz.decompress(small.to_bytes(), "humanoid")
    other = models.humanoid()
    moved = other.bind.translation.copy()
    moved[3] += 0.01
    from animlib.skeleton import Skeleton
    wrong = Skeleton(other.names, other.parents, other.bind.replace(translation=moved))
    with pytest.raises(ValueError, match="bind pose differs"):
        cz.decompress(small.to_bytes(), wrong)
    keys = cz.compress(sk, walk[:40], 60.0, tolerance=1e-3, method="keys")
    with pytest.raises(ValueError, match="no byte format"):
        keys.to_bytes()


def test_a_clip_of_constant_tracks_only(sk):
    c = cz.compress(sk, sk.rest_pose(shape=(5000,)), 30.0)
    # the bone offsets on the constants' grid: under half their float32 size
    assert c.nbytes() < cz.HEADER_BYTES + sk.n_joints * 3 * 2 and not c.components
    back = cz.decompress(c.to_bytes())
    assert back.decompress().shape == (5000,) and c.max_error < 1e-4 / 8


def test_a_list_of_clips_in_a_pool_equals_one_by_one(sk, capsys):
    clips = models.clips()
    items = [(sk, clips[n].to_dense(30.0, sk)[1][:30], 30.0, n) for n in ("walk", "wave")]
    one = cz.compress(items, tolerance=1e-3, rebalance=False, workers=1)
    two = cz.compress(items, tolerance=1e-3, rebalance=False, workers=2)
    assert [c.to_bytes() for c in one] == [c.to_bytes() for c in two]
    assert [c.name for c in two] == ["walk", "wave"]
    assert capsys.readouterr().err.endswith("compress 2/2 clips\n")
    with pytest.raises(ValueError, match="workers"):
        cz.compress(items, workers=0)
    with pytest.raises(ValueError, match=r"clip\[1\]"):
        cz.compress([items[0], "walk"], workers=1)


def test_cross_prediction_from_related_components_is_exact_and_smaller():
    """Noise shared by two components: predicting one from the other's residuals stores
    fewer bits, and the reader rebuilds the codes exactly (integer arithmetic)."""
    from animlib.compress.bitio import BitReader, BitWriter

    rng = np.random.default_rng(3)
    shared = np.cumsum(rng.integers(-40, 41, 200))
    a = shared + rng.integers(-2, 3, 200)
    b = -2 * shared + 1000 + rng.integers(-2, 3, 200)
    groups = [[(a, None)], [], []]
    fmt, cross = container._best_format(b, None, groups)
    assert cross == 1                                   # the sibling group predicts
    sizes = []
    for c in (0, cross):
        w = BitWriter()
        container._write_payload(w, b, fmt, None, groups, c)
        sizes.append(w.nbits)
        back = container._read_payload(BitReader(w.to_bytes()), len(b), fmt, None, "b", groups)
        np.testing.assert_array_equal(back, b)
    assert sizes[1] < 0.75 * sizes[0]
