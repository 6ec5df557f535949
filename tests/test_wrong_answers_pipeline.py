"""Wrong answers a student might write for the checkers of lessons 06–08, and right ones.

Each new checker (``model_to_local``, ``sign_continuity``, ``pendulum_period``,
``gradient_band``) must mark every plausible wrong answer failed *under the sub-test that
names the mistake*, and pass right answers written in different ways.
"""
from __future__ import annotations

import numpy as np
import pytest

from animlib import check, dynamics
from animlib import quaternion as quat


def _failed(result):
    return {s.name for s in result.subtests if not s.passed}


# -- model_to_local ------------------------------------------------------------------------

def _m2l_right_loop(parents, model):
    out = np.array(model, float)
    for j, p in enumerate(parents):
        if p >= 0:
            out[j] = np.linalg.solve(model[p], model[j])
    return out


def _m2l_right_sqt(parents, model):
    # invert the parent as (T R S)⁻¹ = S⁻¹ Rᵀ T⁻¹, written out
    model = np.asarray(model, float)
    out = model.copy()
    for j in range(1, len(parents)):
        P = model[parents[j]]
        A = P[:3, :3]
        inv = np.eye(4)
        inv[:3, :3] = np.linalg.inv(A)
        inv[:3, 3] = -inv[:3, :3] @ P[:3, 3]
        out[j] = inv @ model[j]
    return out


def _m2l_wrong_order(parents, model):
    return np.array([m if p < 0 else m @ np.linalg.inv(model[p])
                     for p, m in zip(parents, model, strict=True)])


def _m2l_wrong_root(parents, model):           # model[-1] for the root: the last joint
    return np.array([np.linalg.inv(model[p]) @ m for p, m in zip(parents, model, strict=True)])


def _m2l_wrong_previous(parents, model):       # j − 1 instead of the parent
    return np.array([m if j == 0 else np.linalg.inv(model[j - 1]) @ m
                     for j, m in enumerate(model)])


def _m2l_wrong_transpose(parents, model):      # the transpose "inverse" (rotation only)
    out = np.array(model, float)
    for j, p in enumerate(parents):
        if p >= 0:
            P = model[p]
            inv = np.eye(4)
            inv[:3, :3] = P[:3, :3].T
            inv[:3, 3] = -P[:3, :3].T @ P[:3, 3]
            out[j] = inv @ model[j]
    return out


def _m2l_wrong_translation_only(parents, model):   # subtract positions, keep model rotations
    out = np.array(model, float)
    for j, p in enumerate(parents):
        if p >= 0:
            out[j, :3, 3] = model[j][:3, 3] - model[p][:3, 3]
    return out


def _m2l_wrong_identity(parents, model):        # returns the model matrices unchanged
    return np.array(model, float)


# -- sign_continuity -------------------------------------------------------------------------

def _signs_right_loop(q):
    out = np.array(q, float)
    for f in range(1, len(out)):
        if np.dot(out[f], out[f - 1]) < 0:
            out[f] = -out[f]
    return out


def _signs_right_cumprod(q):
    q = np.asarray(q, float)
    s = np.where(np.sum(q[1:] * q[:-1], axis=-1) < 0, -1.0, 1.0)
    return q * np.concatenate([[1.0], np.cumprod(s)])[:, None]


def _signs_wrong_original(q):                   # compares with the *uncorrected* neighbour
    q = np.asarray(q, float)
    out = q.copy()
    for f in range(1, len(q)):
        if np.dot(q[f], q[f - 1]) < 0:
            out[f] = -q[f]
    return out


def _signs_wrong_w_positive(q):                 # "make w >= 0": a hemisphere by w
    q = np.asarray(q, float)
    return np.where(q[:, :1] < 0, -q, q)


def _signs_wrong_off_by_one(q):                 # flips the frame before the jump
    out = np.array(q, float)
    for f in range(1, len(out)):
        if np.dot(out[f], out[f - 1]) < 0:
            out[f:] *= -1
            out[f - 1] *= -1
    return out


def _signs_wrong_abs(q):                        # |components|: changes the rotation
    return np.abs(np.asarray(q, float))


def _signs_wrong_first_frame(q):                # also forces frame 0 to w >= 0
    out = _signs_right_loop(q)
    return -out if out[0, 0] < 0 else out


def _signs_wrong_nothing(q):
    return np.array(q, float)


# -- pendulum_period ---------------------------------------------------------------------------

def _period_right_formula(length, amplitude, g=9.81):
    a, b = 1.0, np.cos(amplitude / 2)
    while abs(a - b) > 1e-15:
        a, b = (a + b) / 2, np.sqrt(a * b)
    return 2 * np.pi * np.sqrt(length / g) / a


def _period_right_simulated(length, amplitude, g=9.81):
    # released at rest, the link first passes straight down after a quarter period
    quarter_small = 0.5 * np.pi * np.sqrt(length / g)
    fall = dynamics.simulate_chain([amplitude], [length],
                                   duration=quarter_small * (1.1 + 0.3 * amplitude**2),
                                   dt=1 / 1000, fps=1000, g=g)
    phi, t = fall.angles[:, 0], fall.times
    k = np.argmax(phi <= 0)                      # first frame at or past straight down
    return 4 * (t[k - 1] + (t[k] - t[k - 1]) * phi[k - 1] / (phi[k - 1] - phi[k]))


def _period_wrong_small_angle(length, amplitude, g=9.81):
    return 2 * np.pi * np.sqrt(length / g)


def _period_wrong_inverted(length, amplitude, g=9.81):
    return 2 * np.pi * np.sqrt(g / length)


def _period_wrong_no_two_pi(length, amplitude, g=9.81):
    return np.sqrt(length / g) * (1 + amplitude**2 / 16)


def _period_wrong_fixed_g(length, amplitude, g=9.81):
    return _period_right_formula(length, amplitude, 9.81)


def _period_wrong_degrees(length, amplitude, g=9.81):   # amplitude taken as degrees
    return _period_right_formula(length, np.radians(amplitude), g)


def _period_wrong_no_sqrt(length, amplitude, g=9.81):
    return 2 * np.pi * length / g


# -- gradient_band ----------------------------------------------------------------------------

def _band_terms(points, p, squared=True, clamp=True, reduce=np.min):
    points, p = np.asarray(points, float), np.asarray(p, float)
    n = len(points)
    h = np.empty(n)
    for i in range(n):
        terms = []
        for j in range(n):
            if j != i:
                d = points[j] - points[i]
                den = d @ d if squared else np.sqrt(d @ d)
                terms.append(1 - (p - points[i]) @ d / den)
        h[i] = reduce(terms)
    return np.maximum(h, 0) if clamp else h


def _band_right_loop(points, p):
    h = _band_terms(points, p)
    return h / h.sum()


def _band_right_vectorised(points, p):
    points, p = np.asarray(points, float), np.asarray(p, float)
    d = points[None, :, :] - points[:, None, :]                      # d[i, j] = p_j − p_i
    den = np.einsum("ijk,ijk->ij", d, d)
    np.fill_diagonal(den, 1.0)
    t = 1 - np.einsum("ik,ijk->ij", p - points, d) / den
    np.fill_diagonal(t, np.inf)
    h = np.clip(t.min(axis=1), 0, None)
    return h / h.sum()


def _band_wrong_unnormalised(points, p):
    return _band_terms(points, p)


def _band_wrong_no_clamp(points, p):
    h = _band_terms(points, p, clamp=False)
    return h / h.sum()


def _band_wrong_not_squared(points, p):
    h = _band_terms(points, p, squared=False)
    return h / h.sum()


def _band_wrong_max(points, p):
    h = _band_terms(points, p, reduce=np.max)
    return h / h.sum()


def _band_wrong_inverse_distance(points, p):
    d = np.linalg.norm(np.asarray(points, float) - p, axis=1)
    if np.any(d < 1e-12):
        return (d < 1e-12).astype(float)
    w = 1 / d**2
    return w / w.sum()


def _band_wrong_sign(points, p):             # (p_i − p) instead of (p − p_i)
    points, p = np.asarray(points, float), np.asarray(p, float)
    h = np.array([max(0.0, min(1 - (points[i] - p) @ (points[j] - points[i])
                               / ((points[j] - points[i]) @ (points[j] - points[i]))
                               for j in range(len(points)) if j != i))
                  for i in range(len(points))])
    return h / h.sum() if h.sum() > 0 else h


CASES = [
    # (checker, wrong answer, the sub-test it must fail)
    ("model_to_local", _m2l_wrong_order, "order: inv(F_parent) @ F_j, not F_j @ inv(F_parent)"),
    ("model_to_local", _m2l_wrong_root, "the root keeps its model matrix"),
    ("model_to_local", _m2l_wrong_previous,
     "a branching tree: divide by the parent, not the previous joint"),
    ("model_to_local", _m2l_wrong_transpose, "scaled joints: a true inverse, not a transpose"),
    ("model_to_local", _m2l_wrong_translation_only,
     "order: inv(F_parent) @ F_j, not F_j @ inv(F_parent)"),
    ("model_to_local", _m2l_wrong_identity, "the root keeps its model matrix"),
    ("sign_continuity", _signs_wrong_original,
     "consecutive flips: compare with the corrected previous frame"),
    ("sign_continuity", _signs_wrong_w_positive, "continuity, not w >= 0: a turn through 180°"),
    ("sign_continuity", _signs_wrong_off_by_one, "a single flip is undone"),
    ("sign_continuity", _signs_wrong_abs, "a single flip is undone"),
    ("sign_continuity", _signs_wrong_first_frame, "the first frame is kept as it is"),
    ("sign_continuity", _signs_wrong_nothing, "a single flip is undone"),
    ("pendulum_period", _period_wrong_small_angle, "large amplitudes: the period grows"),
    ("pendulum_period", _period_wrong_inverted, "small swings: T ≈ 2π √(l / g)"),
    ("pendulum_period", _period_wrong_no_two_pi, "small swings: T ≈ 2π √(l / g)"),
    ("pendulum_period", _period_wrong_fixed_g, "gravity is an argument"),
    ("pendulum_period", _period_wrong_degrees, "large amplitudes: the period grows"),
    ("pendulum_period", _period_wrong_no_sqrt, "small swings: T ≈ 2π √(l / g)"),
    ("gradient_band", _band_wrong_unnormalised,
     "between samples: h_i = min over j ≠ i, then normalised"),
    ("gradient_band", _band_wrong_no_clamp, "outside the hull: clamp h_i at 0"),
    ("gradient_band", _band_wrong_not_squared,
     "an uneven pad (the squared distance in the denominator)"),
    ("gradient_band", _band_wrong_max, "one-hot at a sample's own point"),
    ("gradient_band", _band_wrong_inverse_distance,
     "between samples: h_i = min over j ≠ i, then normalised"),
    ("gradient_band", _band_wrong_sign, "one-hot at a sample's own point"),
]

RIGHT = [
    ("model_to_local", _m2l_right_loop), ("model_to_local", _m2l_right_sqt),
    ("sign_continuity", _signs_right_loop), ("sign_continuity", _signs_right_cumprod),
    ("pendulum_period", _period_right_formula), ("pendulum_period", _period_right_simulated),
    ("gradient_band", _band_right_loop), ("gradient_band", _band_right_vectorised),
]


@pytest.mark.parametrize("name, fn, subtest", CASES,
                         ids=[f"{c[0]}-{c[1].__name__}" for c in CASES])
def test_wrong_answer_fails_the_named_subtest(name, fn, subtest):
    result = getattr(check, name)(fn)
    assert result.status == "failed", (result.status, str(result))
    assert subtest in {s.name for s in result.subtests}, "no such sub-test: " + subtest
    assert subtest in _failed(result), str(result)


@pytest.mark.parametrize("name, fn", RIGHT, ids=[f"{n}-{f.__name__}" for n, f in RIGHT])
def test_right_answers_pass(name, fn):
    result = getattr(check, name)(fn)
    assert result.status == "passed", str(result)


@pytest.mark.parametrize("name", sorted({c[0] for c in CASES}))
def test_each_checker_has_five_wrong_and_two_right_answers(name):
    assert sum(c[0] == name for c in CASES) >= 5
    assert sum(r[0] == name for r in RIGHT) >= 2


@pytest.mark.parametrize("name", sorted({c[0] for c in CASES}))
def test_stub_is_not_attempted(name):
    def stub(*args):
        raise NotImplementedError
    assert getattr(check, name)(stub).status == "not attempted"


def test_quaternion_helper_used_by_the_lesson_cases():
    # the 180° case really has w crossing 0 without a flip between neighbours
    q = quat.from_axis_angle(np.tile([0.0, 1.0, 0.0], (13, 1)), np.linspace(2.6, 3.8, 13))
    assert q[0, 0] > 0 > q[-1, 0] and np.all(np.sum(q[1:] * q[:-1], -1) > 0)
