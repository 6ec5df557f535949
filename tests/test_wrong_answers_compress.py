"""The compression checkers (lesson 09) reject plausible wrong answers and pass right ones.

Each wrong answer is a slip a student might make; the checker must mark it failed
under the sub-test that names the slip, and right answers written differently pass.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from animlib import check
from animlib import compress as cz

S2 = np.sqrt(2.0)


def _failed(result):
    assert result.status == "failed", result
    return {s.name for s in result.subtests if not s.passed}


# --------------------------------------------------------------------------- quantize_channel

def qc_right_numpy(x, lo, hi, bits):
    n = 2 ** bits - 1
    u = np.clip((np.asarray(x) - lo) / (hi - lo), 0, 1)
    return lo + np.round(u * n) / n * (hi - lo)


def qc_right_loop(x, lo, hi, bits):
    levels = (1 << bits) - 1
    step = (hi - lo) / levels
    out = []
    for v in x:
        v = min(max(v, lo), hi)
        out.append(lo + int(math.floor((v - lo) / step + 0.5)) * step)
    return np.array(out)


def qc_right_codes(x, lo, hi, bits):           # integer codes first, as a file stores them
    n = (1 << bits) - 1
    codes = np.rint(np.clip((np.asarray(x) - lo) * n / (hi - lo), 0, n)).astype(np.uint32)
    return lo + codes * ((hi - lo) / n)


def qc_none(x, lo, hi, bits):                     # no quantisation at all
    return np.clip(x, lo, hi)


def qc_floor(x, lo, hi, bits):                    # truncates instead of rounding
    n = 2 ** bits - 1
    u = np.clip((x - lo) / (hi - lo), 0, 1)
    return lo + np.floor(u * n) / n * (hi - lo)


def qc_power_of_two(x, lo, hi, bits):             # 2^bits steps instead of 2^bits − 1
    n = 2 ** bits
    u = np.clip((x - lo) / (hi - lo), 0, 1)
    return lo + np.round(u * n) / n * (hi - lo)


def qc_bits_minus_one(x, lo, hi, bits):           # off by one in the bits
    return qc_right_numpy(x, lo, hi, bits - 1)


def qc_no_lo(x, lo, hi, bits):                    # forgets the offset lo
    n = 2 ** bits - 1
    u = np.clip(x / (hi - lo), 0, 1)
    return np.round(u * n) / n * (hi - lo)


def qc_no_clamp(x, lo, hi, bits):                 # no clamp: codes outside the bits
    n = 2 ** bits - 1
    return lo + np.round((x - lo) / (hi - lo) * n) / n * (hi - lo)


def qc_codes(x, lo, hi, bits):                    # returns the integers, not the values
    n = 2 ** bits - 1
    return np.round(np.clip((x - lo) / (hi - lo), 0, 1) * n)


def qc_max_levels(x, lo, hi, bits):               # 2^bits levels spread 2^bits steps, ends lost
    n = 2 ** bits
    u = np.clip((x - lo) / (hi - lo), 0, 1)
    return lo + (np.minimum(np.floor(u * n), n - 1) + 0.5) / n * (hi - lo)


@pytest.mark.parametrize("fn", [qc_right_numpy, qc_right_loop, qc_right_codes])
def test_quantize_channel_passes_right_answers(fn):
    r = check.quantize_channel(fn)
    assert r.status == "passed", r


@pytest.mark.parametrize("fn, subtest", [
    (qc_none, "interior samples: the exact dequantised values"),
    (qc_floor, "interior samples: the exact dequantised values"),
    (qc_floor, "few bits (2–4): the nearest of the levels"),
    (qc_power_of_two, "interior samples: the exact dequantised values"),
    (qc_bits_minus_one, "interior samples: the exact dequantised values"),
    (qc_bits_minus_one, "few bits (2–4): the nearest of the levels"),
    (qc_no_lo, "the ends of the range come back exactly"),
    (qc_no_clamp, "samples outside the range are clamped"),
    (qc_codes, "interior samples: the exact dequantised values"),
    (qc_max_levels, "the ends of the range come back exactly"),
])
def test_quantize_channel_rejects_wrong_answers(fn, subtest):
    assert subtest in _failed(check.quantize_channel(fn))


def test_quantize_channel_right_answer_passes_outside_only_with_clamp():
    r = check.quantize_channel(qc_no_clamp)
    passed = {s.name for s in r.subtests if s.passed}
    assert "interior samples: the exact dequantised values" in passed   # only the clamp is wrong


# --------------------------------------------------------------------------- smallest_three

def _s3(q, bits, *, drop=None, rnd=np.round, levels=None, scale=S2, flip=True, normalise=True):
    """A configurable smallest three: each wrong answer changes one thing."""
    q = np.asarray(q, float)
    i = int(np.argmax(np.abs(q))) if drop is None else drop
    if flip and q[i] < 0:
        q = -q
    keep = [k for k in range(4) if k != i]
    n = (1 << bits) - 1 if levels is None else levels(bits)
    codes = rnd((np.clip(q[keep] * scale, -1, 1) + 1) / 2 * n)
    rest = (codes / n * 2 - 1) / scale
    out = np.empty(4)
    out[keep] = rest
    out[i] = np.sqrt(max(0.0, 1.0 - float(np.sum(rest ** 2))))
    return out / np.linalg.norm(out) if normalise else out


def s3_right(q, bits):
    return _s3(q, bits)


def s3_right_library(q, bits):
    return cz.dequantize_rotations(*cz.quantize_rotations(q, bits), bits)


def s3_right_loops(q, bits):                      # written with a loop, ties broken by the last
    big = 0
    for k in range(4):
        if abs(q[k]) >= abs(q[big]):
            big = k
    sign = -1.0 if q[big] < 0 else 1.0
    n = 2 ** bits - 1
    out = [0.0] * 4
    total = 0.0
    for k in range(4):
        if k == big:
            continue
        code = round((sign * q[k] / (1 / math.sqrt(2)) + 1) * n / 2)
        v = (2 * code / n - 1) / math.sqrt(2)
        out[k] = v
        total += v * v
    out[big] = math.sqrt(max(0.0, 1 - total))
    return -np.array(out)                         # −q: the same rotation


def s3_none(q, bits):                             # no quantisation at all
    q = np.asarray(q, float)
    return q if q[np.argmax(np.abs(q))] >= 0 else -q


def s3_floor(q, bits):
    return _s3(q, bits, rnd=np.floor)


def s3_bits_minus_one(q, bits):
    return _s3(q, bits - 1)


def s3_power_of_two(q, bits):
    return _s3(q, bits, levels=lambda b: 1 << b)


def s3_drop_w(q, bits):                           # always drops w
    return _s3(q, bits, drop=0)


def s3_no_flip(q, bits):                          # forgets −q: the rebuilt component is positive
    return _s3(q, bits, flip=False)


def s3_scale_one(q, bits):                        # maps [−1, 1] instead of [−1/√2, 1/√2]
    return _s3(q, bits, scale=1.0)


def s3_scale_half(q, bits):                       # multiplies by 1/√2 instead of √2
    return _s3(q, bits, scale=1 / S2)


@pytest.mark.parametrize("fn", [s3_right, s3_right_loops])
def test_smallest_three_passes_right_answers(fn):
    r = check.smallest_three(fn)
    assert r.status == "passed", r


def test_smallest_three_refuses_animlib_compress():  # lesson 09: "not animlib.compress"
    assert "your function calls animlib.compress" in check.smallest_three(s3_right_library).message


@pytest.mark.parametrize("fn, subtest", [
    (s3_none, "random rotations: the exact dequantised value"),
    (s3_floor, "random rotations: the exact dequantised value"),
    (s3_bits_minus_one, "random rotations: the exact dequantised value"),
    (s3_power_of_two, "random rotations: the exact dequantised value"),
    (s3_drop_w, "drop the component of largest magnitude"),
    (s3_drop_w, "rotations near 180° (w ≈ 0)"),
    (s3_no_flip, "largest component negative: use −q"),
    (s3_scale_one, "random rotations: the exact dequantised value"),
    (s3_scale_half, "random rotations: the exact dequantised value"),
])
def test_smallest_three_rejects_wrong_answers(fn, subtest):
    assert subtest in _failed(check.smallest_three(fn))


def test_smallest_three_no_flip_passes_when_the_largest_is_positive():
    r = check.smallest_three(s3_no_flip)
    passed = {s.name for s in r.subtests if s.passed}
    assert "drop the component of largest magnitude" in passed


def test_smallest_three_not_attempted():
    def stub(q, bits):
        raise NotImplementedError("write your solution here")

    assert check.smallest_three(stub).status == "not attempted"


# --------------------------------------------------------------------------- fewest_bits

def fb_right_formula(extent, tolerance):
    return int(math.ceil(math.log2(extent / (2 * tolerance) + 1)))


def fb_right_loop(extent, tolerance):
    bits = 1
    while extent / (2 ** bits - 1) / 2 > tolerance:
        bits += 1
    return bits


def fb_right_numpy(extent, tolerance):
    b = np.arange(1, 40)
    return int(b[extent / (2 * (2.0 ** b - 1)) <= tolerance][0])


def fb_floor(extent, tolerance):                  # rounds down
    return int(math.floor(math.log2(extent / (2 * tolerance) + 1)))


def fb_round(extent, tolerance):                  # rounds to the nearest
    return int(round(math.log2(extent / (2 * tolerance) + 1)))


def fb_whole_step(extent, tolerance):             # the error taken as a whole step
    return int(math.ceil(math.log2(extent / tolerance + 1)))


def fb_power_of_two(extent, tolerance):           # 2^b steps instead of 2^b − 1
    return max(1, int(math.ceil(math.log2(extent / (2 * tolerance)))))


def fb_log10(extent, tolerance):                  # the wrong logarithm
    return int(math.ceil(math.log10(extent / (2 * tolerance) + 1)))


def fb_no_ceil(extent, tolerance):                # the real-valued bits
    return math.log2(extent / (2 * tolerance) + 1)


@pytest.mark.parametrize("fn", [fb_right_formula, fb_right_loop, fb_right_numpy])
def test_fewest_bits_passes_right_answers(fn):
    r = check.fewest_bits(fn)
    assert r.status == "passed", r


@pytest.mark.parametrize("fn, subtest", [
    (fb_floor, "the fewest bits for a tolerance"),
    (fb_round, "tolerances at the boundary between two bit counts"),
    (fb_whole_step, "the fewest bits for a tolerance"),
    (fb_power_of_two, "tolerances at the boundary between two bit counts"),
    (fb_log10, "the fewest bits for a tolerance"),
    (fb_no_ceil, "the fewest bits for a tolerance"),
])
def test_fewest_bits_rejects_wrong_answers(fn, subtest):
    assert subtest in _failed(check.fewest_bits(fn))
