"""CCD and DLS on chains they were not tuned on (issue 15 §1).

Random geometries (:func:`animlib.ik.random_chain`: random hinge axes, link directions
and lengths, some with ±60° limits) with reachable targets (forward kinematics of random
angles within the limits), every solve from the zero pose; the issue's reproduction
cases (stalls in folded poses); the straight chain with its target on its own line; the
limits to the last bit; and the result's counters of restarts and iterations.
"""
from __future__ import annotations

import importlib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from animlib import ik
from animlib.ik._restart import HORIZON, WINDOW, start_poses

TOL = 1e-4
Z, Y = (0.0, 0.0, 1.0), (0.0, 1.0, 0.0)

#: (seed, DOF, limited): a few geometries per solver call (more in benchmarks/bench_ik.py)
GEOMETRIES = [(101, 4, False), (102, 5, True), (103, 6, False), (104, 7, True), (105, 8, False)]


def issue_chain():
    """Issue 15's held-out chain: hinges z, y, y, z, y, z, unit links along x, limits ±π."""
    return ik.Chain(np.array([[0.0, 0, 0]] + [[1.0, 0, 0]] * 6),
                    [ik.Hinge(a, -np.pi, np.pi) for a in (Z, Y, Y, Z, Y, Z)] + [ik.Fixed()])


def geometry(seed, n_dof, limited, n=100):
    rng = np.random.default_rng(seed)
    ch = ik.random_chain(rng, n_dof, limited=limited)
    return ch, ch.forward(rng.uniform(ch.lower, ch.upper, (n, n_dof)))["effector"]


def check_honest(ch, r, t, tol=TOL):
    """The report says what happened: error recomputed, converged within tol, limits."""
    err = np.linalg.norm(ch.forward(r.angles)["effector"] - t, axis=-1)
    assert np.allclose(r.error, err, rtol=0, atol=1e-12)
    assert np.array_equal(r.converged, r.error <= tol)
    assert np.all(r.angles >= ch.lower) and np.all(r.angles <= ch.upper)
    assert np.all(ik.limit_violation(ch, r.angles) == 0.0)
    assert np.all(r.restarts >= 0) and np.all(r.iterations >= 0)
    assert np.allclose(r.history[-1], r.error, rtol=0, atol=1e-12)


# ----------------------------------------------------------------- random chains

def test_random_chain_is_seeded_and_what_it_says():
    a = ik.random_chain(np.random.default_rng(3), 6, limited=True)
    b = ik.random_chain(np.random.default_rng(3), 6, limited=True)
    assert np.array_equal(a.offsets, b.offsets) and np.array_equal(a.dof_axis, b.dof_axis)
    assert a.n_dofs == 6 and a.n_joints == 7 and isinstance(a.joints[-1], ik.Fixed)
    assert np.allclose(a.upper, np.pi / 3) and np.allclose(a.lower, -np.pi / 3)
    assert np.allclose(np.linalg.norm(a.dof_axis, axis=1), 1.0)
    lengths = np.linalg.norm(a.offsets[1:], axis=1)
    assert np.all((lengths >= 0.3) & (lengths <= 1.5)) and np.all(a.offsets[0] == 0)
    c = ik.random_chain(np.random.default_rng(4), 6)
    assert not np.allclose(a.dof_axis, c.dof_axis)
    assert np.all(c.upper == np.pi) and np.all(c.lower == -np.pi)
    with pytest.raises(TypeError, match="rng"):
        ik.random_chain(3, 6)
    with pytest.raises(ValueError, match="n_dof"):
        ik.random_chain(np.random.default_rng(0), 0)
    with pytest.raises(ValueError, match="limit"):
        ik.random_chain(np.random.default_rng(0), 4, limited=True, limit=4.0)
    with pytest.raises(ValueError, match="lengths"):
        ik.random_chain(np.random.default_rng(0), 4, lengths=(1.0, 0.5))


@pytest.mark.parametrize("solver", [ik.ccd, ik.dls])
def test_one_call_per_target_reaches_995_percent_of_random_geometries(solver):
    ok, per_geometry = [], []
    for seed, n_dof, limited in GEOMETRIES:
        ch, targets = geometry(seed, n_dof, limited)
        zero = ch.zero()
        res = [solver(ch, t, theta=zero) for t in targets]
        for r, t in zip(res, targets, strict=True):
            check_honest(ch, r, t)
            assert r.history.shape == (r.iterations + 1,)
        per_geometry.append(np.mean([r.converged for r in res]))
        ok += [r.converged for r in res]
    assert np.mean(ok) >= 0.995, per_geometry
    assert min(per_geometry) >= 0.98, per_geometry


@pytest.mark.parametrize("solver", [ik.ccd, ik.dls])
def test_the_batch_restarts_too(solver):
    """All targets of a geometry in one call: the vectorised path restarts per solve."""
    ok, used = [], []
    for seed, n_dof, limited in GEOMETRIES[:3]:
        ch, targets = geometry(seed, n_dof, limited)
        r = solver(ch, targets)
        check_honest(ch, r, targets)
        ok.append(r.converged)
        used.append(r.restarts)
    assert np.mean(ok) >= 0.995
    assert np.concatenate(used).sum() > 0          # some solves did stall and restart


@pytest.mark.parametrize("solver", [ik.ccd, ik.dls])
def test_one_call_per_target_equals_the_batch_with_restarts(solver):
    ch, targets = geometry(0, 6, False)
    t = targets[[8, 20, 49, 87, 89]]               # solves that stall from zero (see below)
    batch = solver(ch, t)
    assert batch.restarts.sum() > 0
    for j in range(t.shape[0]):
        one = solver(ch, t[j])
        assert one.iterations == batch.iterations[j] and one.restarts == batch.restarts[j]
        assert np.allclose(one.angles, batch.angles[j], atol=1e-7)
        assert one.converged == batch.converged[j]


# ----------------------------------------------------------------- the issue's cases

def test_issue_reproduction_ccd_folded_pose():
    ch = issue_chain()
    t = np.array([-0.5083651423045464, 0.09125817244411549, 1.2664821363998822])
    for kw in ({}, {"max_iter": 5000}):
        r = ik.ccd(ch, t, **kw)
        check_honest(ch, r, t)
        assert r.converged and r.error <= TOL, (r.error, r.restarts)


def test_issue_reproduction_dls_stall():
    ch = issue_chain()
    t = np.array([-0.6325055929512446, 1.0379829066268667, 3.1093750989450597])
    r = ik.dls(ch, t)
    check_honest(ch, r, t)
    assert r.converged and r.restarts >= 1
    stuck = ik.dls(ch, t, restarts=0)               # the report of issue 15: 0.117
    assert not stuck.converged and stuck.error > 0.1 and stuck.restarts == 0


@pytest.mark.parametrize("solver", [ik.ccd, ik.dls])
def test_a_stall_is_detected_and_the_restart_solves_it(solver):
    """From zero the first attempt settles in a pose that is no solution (the error stops
    changing: more iterations do not help); the restart from another start solves it."""
    ch, targets = geometry(0, 6, False)
    t = targets[8]
    stuck = solver(ch, t, restarts=0, max_iter=2000)
    assert not stuck.converged and stuck.error > 0.1
    tail = stuck.history[-WINDOW * 10:]
    assert np.ptp(tail) < 1e-9 * tail[-1]           # stalled, not slow
    r = solver(ch, t)
    check_honest(ch, r, t)
    assert r.converged and r.restarts >= 1
    # the first attempt is counted: the history starts as the stalled attempt's did,
    # until the restart (WINDOW iterations without enough progress at least)
    assert r.history.shape == (r.iterations + 1,)
    n = min(r.history.shape[0], stuck.history.shape[0])
    k = np.flatnonzero(~np.isclose(r.history[:n], stuck.history[:n], rtol=1e-9, atol=0))[0]
    assert k > WINDOW and r.iterations > k
    # the pose abandoned at k (stuck.history[k]) had made too little progress over the
    # window to reach TOL within HORIZON more windows at that rate
    e, e_w = stuck.history[k], stuck.history[k - WINDOW]
    assert np.log(e / TOL) > HORIZON * np.log(e_w / e)


def test_restarts_zero_and_hopeless_targets_do_not_restart():
    ch, targets = geometry(0, 6, False)
    for solver in (ik.ccd, ik.dls):
        r = solver(ch, targets[:20], restarts=0)
        assert np.all(r.restarts == 0)
        far = np.array([2.0 * ch.reach, 0.0, 0.0])  # out of reach: the stretched pose
        r = solver(ch, far)
        assert r.restarts == 0 and not r.converged
        assert r.error >= np.linalg.norm(far) - ch.reach
    assert np.all(ik.ccd(ch, targets[:20], accelerate=False).restarts == 0)   # textbook
    with pytest.raises(ValueError, match="restarts"):
        ik.ccd(ch, targets[0], restarts=-1)
    with pytest.raises(ValueError, match="restarts"):
        ik.dls(ch, targets[0], restarts=1.5)
    # any number of restarts allocates nothing up front; max_iter still caps the work
    r = ik.ccd(ch, targets[:3], restarts=10**12, max_iter=50)
    assert np.all(r.iterations <= 50)


def test_start_poses_are_deterministic_spread_and_within_the_limits():
    lo = np.array([-np.pi, -1.0, 0.0, -np.pi / 3])
    hi = np.array([np.pi, 1.0, 0.0, np.pi / 3])
    s = start_poses(lo, hi, np.arange(1, 65))
    assert np.array_equal(s, start_poses(lo, hi, np.arange(1, 65)))
    assert np.array_equal(s[9], start_poses(lo, hi, 10))           # on demand, one by one
    assert np.all(s >= lo) and np.all(s <= hi) and np.all(s[:, 2] == 0.0)
    # evenly spread: every half of every (non-empty) range is visited about equally
    mid = (lo + hi) / 2
    share = np.mean(s > mid, axis=0)[[0, 1, 3]]
    assert np.all(np.abs(share - 0.5) < 0.1), share


# ----------------------------------------------------------------- singular start

@pytest.mark.parametrize("solver", [ik.ccd, ik.dls])
@pytest.mark.parametrize("x", [3.0, 5.5, -2.0, 0.5])
def test_a_target_on_the_line_of_a_straight_chain_is_reached(solver, x):
    """The zero pose of the issue's chain is straight along x: every axis sees the target
    along the bones (no CCD turn, Jacobian columns orthogonal to the error)."""
    ch = issue_chain()
    t = np.array([x, 0.0, 0.0])
    r = solver(ch, t)
    check_honest(ch, r, t)
    assert r.converged, (x, r.error)
    rb = solver(ch, np.stack([t, t]))               # and in a batch
    assert rb.converged.all()


# ----------------------------------------------------------------- limits, exactly

@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(4, 8), st.floats(0.05, np.pi),
       st.lists(st.floats(-6, 6), min_size=3, max_size=3), st.booleans(),
       st.sampled_from(["ccd", "dls"]))
def test_property_limits_hold_to_the_last_bit(seed, n_dof, limit, target, batch, name):
    ch = ik.random_chain(np.random.default_rng(seed), n_dof, limited=True, limit=limit)
    solver = {"ccd": ik.ccd, "dls": ik.dls}[name]
    t = np.array(target)
    if batch:
        t = np.stack([t, 0.5 * t, ch.forward(ch.upper)["effector"]])
    r = solver(ch, t, max_iter=60)
    check_honest(ch, r, t)
    assert np.all(r.restarts <= 12) and np.all(r.iterations <= 60)


# ----------------------------------------------------------------- CCD near the limits

#: limited 4-DOF chains (±60°, one redundant DOF) on which CCD crept along a valley near the
#: limits and zigzagged across it (93–99 % of targets within 200 sweeps before the Anderson
#: candidate and the budget-aware stall test)
CREEPING = (203, 208, 218, 226)


def test_ccd_reaches_limited_4dof_geometries_one_by_one():
    per_geometry = []
    for seed in CREEPING:
        ch, targets = geometry(seed, 4, True)
        zero = ch.zero()
        res = [ik.ccd(ch, t, theta=zero) for t in targets]
        for r, t in zip(res, targets, strict=True):
            check_honest(ch, r, t)
        per_geometry.append(np.mean([r.converged for r in res]))
    assert min(per_geometry) >= 0.99 and np.mean(per_geometry) >= 0.995, per_geometry


def test_anderson_candidate_is_the_fixed_point_of_a_linear_zigzag():
    """On a linear sweep map G(x) = x* + M (x − x*) in two dimensions, with one mode that
    zigzags (eigenvalue −0.9) and one that creeps (0.95), three sweeps determine x*:
    Anderson's candidate (memory 2) is x*, where a line along one sweep's change is not."""
    ccd_mod = importlib.import_module("animlib.ik.ccd")
    V = np.array([[1.0, 0.3], [0.2, 1.0]])
    M = V @ np.diag([-0.9, 0.95]) @ np.linalg.inv(V)
    star = np.array([0.4, -0.2])
    x = [np.array([1.0, 0.5])]
    for _ in range(3):
        x.append(star + M @ (x[-1] - star))
    g = x[1:]                                   # G(x0), G(x1), G(x2)
    f = [g[k] - x[k] for k in range(3)]
    dg2, df2 = g[1] - g[0], f[1] - f[0]
    cand, ok, _, _ = ccd_mod._anderson(g[2][None], f[2][None], g[1][None], f[1][None],
                                       dg2[None], df2[None], np.array([2]))
    assert ok[0] and np.allclose(cand[0], star, atol=1e-12)
    one, _, _ = ccd_mod._anderson_one(g[2].tolist(), f[2].tolist(), g[1].tolist(),
                                      f[1].tolist(), dg2.tolist(), df2.tolist(), 2)
    assert np.allclose(one, cand[0], atol=1e-14)
    line = g[2] + np.array(ccd_mod._OMEGAS)[:, None] * f[2]
    assert np.min(np.linalg.norm(line - star, axis=1)) > 1e-3
    # no usable column (a first sweep): no candidate
    none, _, _ = ccd_mod._anderson_one(g[2].tolist(), f[2].tolist(), g[1].tolist(),
                                       f[1].tolist(), dg2.tolist(), df2.tolist(), 0)
    assert none is None


def test_a_restart_keeps_the_dofs_that_cannot_move_the_effector():
    """The last hinge turns about the last bone (the effector on its axis in every pose):
    a restart's start pose does not twist it either."""
    ch = ik.Chain(np.array([[0.0, 0, 0]] + [[0.0, 0, 1.0]] * 6),
                  [ik.Hinge(a) for a in (Z, Y, Y, Z, Y, Z)] + [ik.Fixed()])
    assert ch._scalars.inert == [5] and issue_chain()._scalars.inert == []
    rng = np.random.default_rng(21)
    t = ch.forward(rng.uniform(-np.pi, np.pi, (40, 6)))["effector"]
    start = np.full(6, 0.25)
    batch = ik.ccd(ch, t, theta=start)
    one = ik.ccd(ch, t[8], theta=start)
    assert batch.restarts[8] >= 1 and one.restarts == batch.restarts[8]
    assert np.all(batch.angles[:, -1] == 0.25) and one.angles[-1] == 0.25
    assert batch.converged.all() and one.converged


def test_chain_constants_are_computed_once_and_read_only():
    ch, targets = geometry(7, 5, True, n=4)
    sc = ch._scalars
    assert ch._scalars is sc
    assert np.array_equal(sc.zero, ch.zero()) and sc.zero_list == ch.zero().tolist()
    assert np.array_equal(sc.zero_frames, ch._frames(ch.zero()))
    for a in (sc.zero, sc.zero_frames, sc.full_array, sc.end_column):
        with pytest.raises(ValueError):
            a[...] = 0.0
    # the default start (cached frames) and an explicit rest pose give the same solve
    for t in targets:
        a, b = ik.ccd(ch, t), ik.ccd(ch, t, theta=np.zeros(5))
        assert a.iterations == b.iterations and np.array_equal(a.angles, b.angles)
        check_honest(ch, a, t)
    # a one-target call in a batch of one (shape (1, 3)) keeps the leading axis
    r = ik.ccd(ch, targets[:1])
    assert r.angles.shape == (1, 5) and r.positions.shape == (1, 7, 3)
    assert r.history.shape == (int(r.iterations[0]) + 1, 1) and r.error.shape == (1,)
