"""Wrong answers a student might write for the skinning checkers of lessons 12–13, and right ones.

Each new checker (``skin_palette``, ``lbs_twist_ring``, ``dqs_twist_turn``, ``dq_transform``)
and the break-and-fix exercise's ``dqs_blend`` must mark every plausible wrong answer failed
*under the sub-test that names the mistake*, and pass right answers written in different ways.
"""
from __future__ import annotations

import numpy as np
import pytest

from animlib import check
from animlib import dualquat as dq
from animlib import quaternion as quat


def _failed(result):
    return {s.name for s in result.subtests if not s.passed}


def _assert_wrong(result, subtest):
    assert result.status == "failed", result
    names = _failed(result)
    assert any(n.startswith(subtest) for n in names), (subtest, names)


# -- skin_palette ---------------------------------------------------------------------------

PALETTE_RIGHT = [
    lambda F, A_inv: F @ A_inv,
    lambda F, A_inv: np.einsum("jab,jbc->jac", F, A_inv),
    lambda F, A_inv: np.stack([np.dot(f, a) for f, a in zip(F, A_inv, strict=True)]),
]

PALETTE_WRONG = {
    "A⁻¹·F (the wrong order)": (lambda F, A_inv: A_inv @ F, "order"),
    "F·A (inverting the inverse again)": (lambda F, A_inv: F @ np.linalg.inv(A_inv), "bind pose"),
    "F alone (blending in model space)": (lambda F, A_inv: F.copy(), "bind pose"),
    "element-wise product": (lambda F, A_inv: F * A_inv, "bind pose"),
    "transposed product (A⁻¹ᵀ Fᵀ)": (lambda F, A_inv: np.swapaxes(F @ A_inv, 1, 2), "order"),
    "F⁻¹·A⁻¹": (lambda F, A_inv: np.linalg.inv(F) @ A_inv, "order"),
}


@pytest.mark.parametrize("fn", PALETTE_RIGHT)
def test_skin_palette_right(fn):
    assert check.skin_palette(fn).status == "passed"


@pytest.mark.parametrize("name", PALETTE_WRONG)
def test_skin_palette_wrong(name):
    fn, subtest = PALETTE_WRONG[name]
    _assert_wrong(check.skin_palette(fn), subtest)


# -- lbs_twist_ring -------------------------------------------------------------------------

RING_RIGHT = [
    lambda theta: abs(np.cos(theta / 2)),
    lambda theta: np.sqrt((1 + np.cos(theta)) / 2),                  # half-angle formula
    lambda theta: abs(0.5 * (np.array([1.0, 0]) + np.array([np.cos(theta), np.sin(theta)]))
                      @ [1.0, 1j]),                                    # |½(p + R p)| on a circle
]

RING_WRONG = {
    "cos(θ/2) without abs": (lambda theta: np.cos(theta / 2), "past 180°"),
    "the determinant cos²(θ/2)": (lambda theta: np.cos(theta / 2) ** 2, "small twists"),
    "cos θ (the whole twist)": (lambda theta: abs(np.cos(theta)), "small twists"),
    "degrees for radians": (lambda theta: abs(np.cos(np.radians(theta) / 2)), "small twists"),
    "linear: 1 − θ/π": (lambda theta: abs(1 - theta / np.pi), "small twists"),
    "the bind radius 0.5 times the factor": (lambda theta: 0.5 * abs(np.cos(theta / 2)),
                                              "small twists"),
}


@pytest.mark.parametrize("fn", RING_RIGHT)
def test_lbs_twist_ring_right(fn):
    assert check.lbs_twist_ring(fn).status == "passed"


@pytest.mark.parametrize("name", RING_WRONG)
def test_lbs_twist_ring_wrong(name):
    fn, subtest = RING_WRONG[name]
    _assert_wrong(check.lbs_twist_ring(fn), subtest)


def test_lbs_twist_ring_halves_at_120_degrees():
    r = check.lbs_twist_ring(lambda theta: 0.5 if np.isclose(theta, 2 * np.pi / 3) else 1.0)
    assert "120°: the ring halves; 180°: it collapses" in _failed(r)


# -- dqs_twist_turn -------------------------------------------------------------------------

TURN_RIGHT = [
    lambda theta: theta / 2 if theta < np.pi else theta / 2 - np.pi,
    lambda theta: np.angle(np.exp(1j * theta / 2)) if theta < np.pi else theta / 2 + np.pi,
    lambda theta: np.arctan2(np.sin(theta), 1 + np.cos(theta)),     # tan(θ/2), wrapped
]

TURN_WRONG = {
    "θ/2 always (no flip)": (lambda theta: theta / 2, "past 180°"),
    "the whole twist θ": (lambda theta: theta, "below 180°"),
    "degrees for radians": (lambda theta: np.degrees(theta) / 2
                            if theta < np.pi else np.degrees(theta) / 2 - 180, "below 180°"),
    "the wrong way: −θ/2": (lambda theta: -theta / 2, "below 180°"),
    "flipped from the start": (lambda theta: theta / 2 - np.pi, "below 180°"),
    "flip at 90° instead of 180°": (lambda theta: theta / 2 if theta < np.pi / 2
                                    else theta / 2 - np.pi, "below 180°"),
}


@pytest.mark.parametrize("fn", TURN_RIGHT)
def test_dqs_twist_turn_right(fn):
    assert check.dqs_twist_turn(fn).status == "passed"


@pytest.mark.parametrize("name", TURN_WRONG)
def test_dqs_twist_turn_wrong(name):
    fn, subtest = TURN_WRONG[name]
    _assert_wrong(check.dqs_twist_turn(fn), subtest)


# -- dq_transform ---------------------------------------------------------------------------

def _dqt_matrix(d, p):
    m = dq.to_matrix(d)
    return p @ m[:3, :3].T + m[:3, 3]


def _dqt_sandwich(d, p):
    r, du = d[:4], d[4:]
    t = 2 * quat.mul(du, quat.conj(r))[1:]
    return np.array([quat.mul(quat.mul(r, np.r_[0.0, x]), quat.conj(r))[1:] for x in p]) + t


DQT_RIGHT = [_dqt_sandwich,  # _dqt_matrix: right, but lesson 13 forbids dq.to_matrix
             lambda d, p: quat.rotate(d[:4], p) + 2 * quat.mul(d[4:], quat.conj(d[:4]))[1:]]


def _rot(d, p):
    return quat.rotate(d[:4], p)


DQT_WRONG = {
    "no translation": (lambda d, p: _rot(d, p), "translation"),
    "t = q_d q_r* (no factor 2)": (lambda d, p: _rot(d, p)
                                   + quat.mul(d[4:], quat.conj(d[:4]))[1:], "translation"),
    "t = 2 q_r* q_d (wrong order)": (lambda d, p: _rot(d, p)
                                     + 2 * quat.mul(quat.conj(d[:4]), d[4:])[1:],
                                     "rotation then translation"),
    "t = 2 × the dual vector": (lambda d, p: _rot(d, p) + 2 * d[5:], "rotation then translation"),
    "rotation by the conjugate (R⁻¹)": (lambda d, p: quat.rotate(quat.conj(d[:4]), p)
                                        + 2 * quat.mul(d[4:], quat.conj(d[:4]))[1:], "rotation"),
    "translate then rotate: R (p + t)": (lambda d, p: quat.rotate(
        d[:4], p + 2 * quat.mul(d[4:], quat.conj(d[:4]))[1:]), "rotation then translation"),
}


@pytest.mark.parametrize("fn", DQT_RIGHT)
def test_dq_transform_right(fn):
    assert check.dq_transform(fn).status == "passed"


@pytest.mark.parametrize("name", DQT_WRONG)
def test_dq_transform_wrong(name):
    fn, subtest = DQT_WRONG[name]
    _assert_wrong(check.dq_transform(fn), subtest)


# -- dqs_blend (lesson 13's break-and-fix exercise) -----------------------------------------

def _blend_right_loop(dqs, weights):
    pivot = dqs[int(np.argmax(weights))]
    b = np.zeros(8)
    for d, w in zip(dqs, weights, strict=True):
        b += w * (d if d[:4] @ pivot[:4] >= 0 else -d)
    return b / np.linalg.norm(b[:4])


def _blend_right_library(dqs, weights):
    return dq.blend(dqs, weights)


def _blend_no_hemisphere(dqs, weights):          # the given, buggy function
    b = weights @ dqs
    return b / np.linalg.norm(b[:4])


def _blend_no_normalise(dqs, weights):
    pivot = dqs[np.argmax(weights), :4]
    return (weights * np.where(dqs[:, :4] @ pivot < 0, -1.0, 1.0)) @ dqs


def _blend_full_norm(dqs, weights):              # divides by the 8-vector's norm
    pivot = dqs[np.argmax(weights), :4]
    b = (weights * np.where(dqs[:, :4] @ pivot < 0, -1.0, 1.0)) @ dqs
    return b / np.linalg.norm(b)


def _blend_flip_real_only(dqs, weights):         # flips q_r but not q_d
    pivot = dqs[np.argmax(weights), :4]
    s = np.where(dqs[:, :4] @ pivot < 0, -1.0, 1.0)
    b = np.r_[(weights * s) @ dqs[:, :4], weights @ dqs[:, 4:]]
    return b / np.linalg.norm(b[:4])


def _blend_rotation_only(dqs, weights):          # forgets the dual (translation) part
    pivot = dqs[np.argmax(weights), :4]
    r = (weights * np.where(dqs[:, :4] @ pivot < 0, -1.0, 1.0)) @ dqs[:, :4]
    return np.r_[r / np.linalg.norm(r), np.zeros(4)]


def _blend_sign_test_on_w(dqs, weights):         # "w < 0 → flip": right only near the identity
    b = (weights * np.where(dqs[:, 0] < 0, -1.0, 1.0)) @ dqs
    return b / np.linalg.norm(b[:4])


BLEND_WRONG = {
    "no hemisphere test (the given bug)": (_blend_no_hemisphere, "hemisphere"),
    "not normalised": (_blend_no_normalise, "normalise"),
    "normalised by the full 8-vector": (_blend_full_norm, "normalise"),
    "flips the real part only": (_blend_flip_real_only, "hemisphere"),
    "forgets the translation part": (_blend_rotation_only, "one influence"),
    "flips by the sign of w": (_blend_sign_test_on_w, "hemisphere"),
}


def _blend_right_vectorised(dqs, weights):      # lesson 13's answer: pivot = strongest
    signs = np.where(dqs[:, :4] @ dqs[np.argmax(weights), :4] < 0, -1.0, 1.0)
    b = (weights * signs) @ dqs
    return b / np.linalg.norm(b[:4])


@pytest.mark.parametrize("fn", [_blend_right_loop, _blend_right_vectorised])
def test_dqs_blend_right(fn):
    assert check.dqs_blend(fn).status == "passed"


def test_dqs_blend_refuses_the_library():  # the exercise asks for the blend itself
    assert "calls animlib.dualquat.blend" in check.dqs_blend(_blend_right_library).message


@pytest.mark.parametrize("name", BLEND_WRONG)
def test_dqs_blend_wrong(name):
    fn, subtest = BLEND_WRONG[name]
    _assert_wrong(check.dqs_blend(fn), subtest)
