"""Tests for animlib.dynamics: the n-link pendulum chain under gravity."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from _pipeline_strategies import angles

from animlib import dynamics
from animlib.skeleton import forward_kinematics


def test_small_swing_period_of_a_simple_pendulum():
    l, g = 0.8, 9.81
    res = dynamics.simulate_chain([0.05], [l], duration=4.0, fps=200)
    x = res.positions()[:, 1, 0]
    # zero crossings from + to -: one per period
    s = np.flatnonzero((x[:-1] > 0) & (x[1:] <= 0))
    t = res.times[s] + (res.times[s + 1] - res.times[s]) * x[s] / (x[s] - x[s + 1])
    period = np.mean(np.diff(t))
    assert period == pytest.approx(2 * np.pi * np.sqrt(l / g), rel=1e-3)


def test_double_pendulum_matches_the_textbook_equations():
    # closed-form accelerations of the double pendulum (point masses, absolute angles)
    m1, m2, l1, l2, g = 1.0, 0.5, 0.7, 0.4, 9.81
    p = np.array([1.2, -0.4])
    w = np.array([0.3, 2.0])
    d = p[0] - p[1]
    den = 2 * m1 + m2 - m2 * np.cos(2 * d)
    a1 = (-g * (2 * m1 + m2) * np.sin(p[0]) - m2 * g * np.sin(p[0] - 2 * p[1])
          - 2 * np.sin(d) * m2 * (w[1] ** 2 * l2 + w[0] ** 2 * l1 * np.cos(d))) / (l1 * den)
    a2 = (2 * np.sin(d) * (w[0] ** 2 * l1 * (m1 + m2) + g * (m1 + m2) * np.cos(p[0])
                           + w[1] ** 2 * l2 * m2 * np.cos(d))) / (l2 * den)
    m = np.array([m1, m2])
    rev = np.cumsum(m[::-1])[::-1]
    mu = rev[np.maximum.outer(np.arange(2), np.arange(2))]
    acc = dynamics._accel(p, w, np.array([l1, l2]), mu, rev, g, 0.0)
    np.testing.assert_allclose(acc, [a1, a2], rtol=1e-12)


def test_energy_drift_is_bounded_for_a_chaotic_chain():
    res = dynamics.simulate_chain(np.full(4, np.pi / 2), [0.3, 0.25, 0.2, 0.15],
                                  [1.0, 0.8, 0.6, 0.4], duration=4.0)
    e = res.energy()
    scale = np.sum(res.masses) * res.g * np.sum(res.lengths)  # the energy range that is in play
    assert np.max(np.abs(e - e[0])) < 1e-3 * scale
    assert np.ptp(res.angles[:, -1]) > 2.0  # it did swing wildly


def test_damping_removes_energy_monotonically():
    res = dynamics.simulate_chain([1.0, 0.5], [0.5, 0.5], duration=3.0, damping=0.2)
    e = res.energy()
    assert np.all(np.diff(e) <= 1e-9) and e[-1] < e[0] - 1.0


def test_pose_drives_the_skeleton_and_keeps_bone_lengths():
    lengths = [0.4, 0.3, 0.2]
    res = dynamics.simulate_chain([np.pi / 2, np.pi / 2, np.pi / 2], lengths, duration=1.5)
    sk = dynamics.chain_skeleton(lengths)
    model = forward_kinematics(sk, res.pose())
    pos = model[..., :3, 3]
    np.testing.assert_allclose(pos, res.positions(), atol=1e-10)
    bones = np.linalg.norm(np.diff(pos, axis=1), axis=-1)
    np.testing.assert_allclose(bones, np.broadcast_to(lengths, bones.shape), atol=1e-12)
    # starts horizontal along +x (the bind pose) and falls (the tip goes down)
    np.testing.assert_allclose(pos[0], sk.bind_positions(), atol=1e-12)
    assert pos[-1, -1, 1] < -0.2 or pos[:, -1, 1].min() < -0.5


def test_batch_of_chains_equals_single_runs():
    starts = np.array([[0.5, 0.1], [1.5, -1.0], [3.0, 3.0]])
    batch = dynamics.simulate_chain(starts, [0.5, 0.4], duration=1.0)
    for i, s in enumerate(starts):
        one = dynamics.simulate_chain(s, [0.5, 0.4], duration=1.0)
        np.testing.assert_allclose(batch.angles[:, i], one.angles, atol=1e-12)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(angles=[0.1, 0.2], lengths=[1.0, 0.0]), "lengths: link \\[1\\] is not positive"),
        (dict(angles=[0.1, 0.2], lengths=[1.0]), "lengths: expected shape"),
        (dict(angles=[0.1], lengths=[1.0], masses=[-1.0]), "masses: mass \\[0\\]"),
        (dict(angles=[np.nan], lengths=[1.0]), "angles: non-finite"),
        (dict(angles=[0.1], lengths=[1.0], dt=0.0), "dt: expected a positive"),
        (dict(angles=[0.1], lengths=[1.0], damping=-1.0), "damping"),
    ],
)
def test_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        dynamics.simulate_chain(**kwargs)


def test_divergence_is_reported_not_nan():
    with pytest.raises(ValueError, match="diverged"):
        dynamics.simulate_chain([3.0, -3.0, 3.0], [0.01, 0.01, 0.01], [1.0, 1e-6, 1.0],
                                duration=2.0, dt=0.05, fps=20)


@settings(max_examples=40, deadline=None)
@given(st.lists(angles(-4.0, 4.0), min_size=1, max_size=5).flatmap(
    lambda phi: st.tuples(st.just(phi), st.lists(st.floats(0.1, 3.0), min_size=len(phi),
                                                  max_size=len(phi)))))
def test_pendulum_positions_keep_the_link_lengths(case):
    phi, lengths = (np.array(x) for x in case)
    p = dynamics.pendulum_positions(phi, lengths)
    assert p.shape == (len(phi) + 1, 3)
    np.testing.assert_array_equal(p[0], 0.0)
    np.testing.assert_allclose(np.linalg.norm(np.diff(p, axis=0), axis=1), lengths, rtol=1e-12)
    # link 1 straight down at φ = 0, along +x at φ = π/2
    np.testing.assert_allclose(p[1, :2], lengths[0] * np.array([np.sin(phi[0]), -np.cos(phi[0])]),
                               atol=1e-12)
