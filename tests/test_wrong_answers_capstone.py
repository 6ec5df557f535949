"""The capstone's checkers (lesson 14) reject plausible wrong answers and accept right ones.

Each wrong answer is a slip a student might make; the checker must mark it failed under the
sub-test that names the slip. Each checker also passes two right answers written
differently, by hand (the checker refuses answers that call the library's function).
"""
from __future__ import annotations

import math
import statistics

import numpy as np
import pytest

from animlib import check, locomotion
from animlib.locomotion.gait import HEIGHT_BAND, SPEED_BAND

H0, H1 = HEIGHT_BAND
S0, S1 = SPEED_BAND


def _failed(result, subtest):
    assert result.status == "failed", (result.status, str(result))
    names = {s.name for s in result.subtests if not s.passed}
    assert any(subtest in n for n in names), (subtest, names)


def _passed(result):
    assert result.status == "passed", str(result)


# -- stance_weight -------------------------------------------------------------------------

def _fade(x, lo, hi):
    u = np.clip((x - lo) / (hi - lo), 0.0, 1.0)
    return 1.0 - u * u * (3.0 - 2.0 * u)


def stance_right(h, s):
    return _fade(h, H0, H1) * _fade(s, S0, S1)


def stance_right_branches(h, s):
    def down(x, lo, hi):
        if x <= lo:
            return 1.0
        if x >= hi:
            return 0.0
        u = (x - lo) / (hi - lo)
        return (1.0 - u) ** 2 * (1.0 + 2.0 * u)      # = 1 − (3u² − 2u³)
    return down(h, H0, H1) * down(s, S0, S1)


def _linear(x, lo, hi):
    return 1.0 - np.clip((x - lo) / (hi - lo), 0.0, 1.0)


STANCE_WRONG = {
    "height only": (lambda h, s: _fade(h, H0, H1), "sliding"),
    "linear fade": (lambda h, s: _linear(h, H0, H1) * _linear(s, S0, S1),
                    "the height fade"),
    "the smaller of the two": (lambda h, s: min(_fade(h, H0, H1), _fade(s, S0, S1)),
                               "the product"),
    "smoothstep not clipped": (
        lambda h, s: (1 - (u := (h - H0) / (H1 - H0)) ** 2 * (3 - 2 * u))
        * (1 - (v := (s - S0) / (S1 - S0)) ** 2 * (3 - 2 * v)), "planted"),
    "reversed (weight up when swinging)": (
        lambda h, s: (1 - _fade(h, H0, H1)) * _fade(s, S0, S1), "planted"),
    "bands swapped": (lambda h, s: _fade(h, S0, S1) * _fade(s, H0, H1), "the height fade"),
    "absolute height": (lambda h, s: _fade(abs(h), H0, H1) * _fade(s, S0, S1),
                        "below the lowest point"),
}


@pytest.mark.parametrize("fn", [stance_right, stance_right_branches])
def test_stance_weight_right(fn):
    _passed(check.stance_weight(fn))


@pytest.mark.parametrize("name", STANCE_WRONG)
def test_stance_weight_wrong(name):
    fn, subtest = STANCE_WRONG[name]
    _failed(check.stance_weight(fn), subtest)


def test_stance_weight_refuses_the_library():
    r = check.stance_weight(lambda h, s: locomotion.stance_weight(h, s))
    assert r.status == "failed" and "write it yourself" in str(r), str(r)


def test_stance_weight_picture():
    r = check.stance_weight(STANCE_WRONG["linear fade"][0])
    assert r.image is not None and r.image.std() > 5


# -- pelvis_offset -------------------------------------------------------------------------

def pelvis_right(hips, targets, leg_lengths):
    d = hips - targets
    best = 0.0
    for (dx, a, dz), r in zip(d, leg_lengths, strict=True):
        q = dx * dx + dz * dz
        drop = a - math.sqrt(r * r - q) if q <= r * r else a
        best = max(best, drop)
    return best


def pelvis_right_vectorised(hips, targets, leg_lengths):
    d = np.asarray(hips) - np.asarray(targets)
    room = np.asarray(leg_lengths) ** 2 - d[:, 0] ** 2 - d[:, 2] ** 2
    vertical = np.sqrt(np.clip(room, 0.0, None))
    drops = np.where(room >= 0, d[:, 1] - vertical, d[:, 1])
    return float(np.clip(drops, 0.0, None).max())


def _pelvis_wrong(**kw):
    def fn(hips, targets, leg_lengths):
        d = hips - targets
        q = d[:, 0] ** 2 + d[:, 2] ** 2
        r = leg_lengths
        if kw.get("vertical"):
            drops = d[:, 1] - r
        elif kw.get("nan"):
            drops = d[:, 1] - np.sqrt(r * r - q)
        else:
            drops = np.where(q <= r * r, d[:, 1] - np.sqrt(np.maximum(r * r - q, 0)), d[:, 1])
        if kw.get("absolute"):
            drops = hips[:, 1] - np.sqrt(np.maximum(r * r - q, 0))
        if kw.get("mean"):
            return float(max(0.0, drops.mean()))
        if kw.get("min"):
            return float(max(0.0, drops.min()))
        if kw.get("no_clamp"):
            return float(drops.max())
        return float(max(0.0, drops.max()))
    return fn


PELVIS_WRONG = {
    "raises the pelvis too (no max with 0)": (_pelvis_wrong(no_clamp=True), "every foot reaches"),
    "vertical reach only": (_pelvis_wrong(vertical=True), "to the side"),
    "mean over the legs": (_pelvis_wrong(mean=True), "the largest drop decides"),
    "smallest drop": (_pelvis_wrong(min=True), "the largest drop decides"),
    "square root of a negative": (_pelvis_wrong(nan=True), "farther than the leg"),
    "the hip's own height": (_pelvis_wrong(absolute=True), "anywhere in the world"),
}


@pytest.mark.parametrize("fn", [pelvis_right, pelvis_right_vectorised])
def test_pelvis_offset_right(fn):
    _passed(check.pelvis_offset(fn))


@pytest.mark.parametrize("name", PELVIS_WRONG)
def test_pelvis_offset_wrong(name):
    fn, subtest = PELVIS_WRONG[name]
    _failed(check.pelvis_offset(fn), subtest)


def test_pelvis_offset_refuses_the_library():
    r = check.pelvis_offset(lambda h, t, r: locomotion.pelvis_offset(h, t, r))
    assert r.status == "failed" and "write it yourself" in str(r), str(r)


def test_pelvis_offset_picture():
    r = check.pelvis_offset(PELVIS_WRONG["mean over the legs"][0])
    assert r.image is not None and r.image.std() > 5


# -- costliest_stage -----------------------------------------------------------------------

def stage_right(frames):
    names = list(frames[0])
    medians = [np.median([f[k] for f in frames]) for k in names]
    return names[int(np.argmax(medians))]


def stage_right_statistics(frames):
    best, best_ms = None, -1.0
    for name in frames[0]:
        ms = statistics.median(f[name] for f in frames)
        if ms > best_ms:
            best, best_ms = name, ms
    return best


def _mean(frames):
    return max(frames[0], key=lambda k: sum(f[k] for f in frames))


STAGE_WRONG = {
    "the mean": (_mean, "a slow first frame"),
    "the largest single time": (
        lambda frames: max(frames[0], key=lambda k: max(f[k] for f in frames)), "one long pause"),
    "the first frame only": (lambda frames: max(frames[0], key=frames[0].get),
                             "a slow first frame"),
    "the mean without the first frame": (lambda frames: _mean(frames[1:]) if len(frames) > 1
                                         else _mean(frames), "one long pause"),
    "the cheapest stage": (lambda frames: min(frames[0], key=lambda k: np.median(
        [f[k] for f in frames])), "steady frames"),
    "always skinning": (lambda frames: "skin", "steady frames"),
    "by position in the pipeline": (
        lambda frames: locomotion.STAGES[int(np.argmax(np.median(
            [list(f.values()) for f in frames], axis=0)))], "another order"),
    "the index, not the name": (lambda frames: int(np.argmax(np.median(
        [list(f.values()) for f in frames], axis=0))), "steady frames"),
}


@pytest.mark.parametrize("fn", [stage_right, stage_right_statistics])
def test_costliest_stage_right(fn):
    _passed(check.costliest_stage(fn))


@pytest.mark.parametrize("name", STAGE_WRONG)
def test_costliest_stage_wrong(name):
    fn, subtest = STAGE_WRONG[name]
    _failed(check.costliest_stage(fn), subtest)


def test_costliest_stage_picture():
    r = check.costliest_stage(STAGE_WRONG["the mean"][0])
    assert r.image is not None and r.image.std() > 5
