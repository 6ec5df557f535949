"""FABRIK — forward and backward reaching IK on joint positions, with cone limits."""
from __future__ import annotations

import numpy as np

from animlib._validate import as_float_array
from animlib.rotation import _from_axis_angle_impl, _to_euler_impl

from ._kernels import _dot, _min_rotation, _norm, _perp_unit, _unit
from ._skeleton import _batch, _check_iter, _result, _setup
from .chain import Ball, Hinge, chain_positions
from .result import IKResult

__all__ = ["fabrik"]


def _cone_clamp(d, ref, cone):
    """Rotate unit directions ``d`` towards unit ``ref`` until their angle is ≤ ``cone``."""
    c = np.clip(_dot(d, ref), -1.0, 1.0)
    ang = np.arccos(c)
    over = ang > cone
    if not np.any(over):
        return d
    perp = _perp_unit(d, ref, None)
    cc = np.where(np.isfinite(cone), cone, 0.0)
    lim = ref * np.cos(cc)[..., None] + perp * np.sin(cc)[..., None]
    return np.where(over[..., None], lim, d)


def fabrik(subject, target, *, pose=None, end=None, start=None, joints=None, end_offset=None,
           root_transform=None, theta=None, tol=1e-4, max_iter=200, cone=None,
           root_direction=None) -> IKResult:
    """FABRIK — forward and backward reaching IK (Aristidou & Lasenby 2011), with cones.

    Works on joint positions: the *forward* pass puts the effector on the target
    and walks to the root keeping each bone's length; the *backward* pass puts the
    root back and walks out again. Constraint: in the backward pass each bone's
    direction is kept within ``cone[i]`` radians of its parent bone (the first
    bone of ``root_direction``, default its rest direction) — a ball-joint limit.
    An unreachable target gives the chain stretched straight towards it. The
    positions are then turned into joint rotations by the smallest rotation of
    each bone (twist kept); those angles are expressed as the chain's DOFs
    (Ball joints; Hinge limits are not imposed by this solver).

    Parameters
    ----------
    subject, target, pose, end, start, joints, end_offset, root_transform, theta
        As in :func:`ccd` (target (..., 3), theta (..., m)); the joints must be
        Ball or Fixed.
    tol : float
        Convergence threshold on the end-effector distance.
    max_iter : int
        Maximum number of forward–backward passes.
    cone : array_like, shape (n,), optional
        Maximum bend per joint (default ``chain.cone``, unconstrained).
    root_direction : array_like, shape (3,), optional
        Reference direction for the first bone's cone (base frame).

    Returns
    -------
    IKResult
        As :func:`ccd`'s: ``positions`` (..., n + 1, 3) are the solved positions,
        ``angles`` (..., m) their DOF angles.

    See Also
    --------
    ccd : cyclic coordinate descent with per-DOF limits.
    dls : Jacobian damped least squares.
    chain_positions : the positions of DOF angles.
    """
    chain, theta, prob = _setup(subject, pose, end, start, joints, end_offset, root_transform,
                                theta)
    if prob is not None:
        target = prob.target(target)
    _check_iter(max_iter, tol)
    if any(isinstance(j, Hinge) for j in chain.joints):
        raise ValueError("joints: fabrik supports Ball and Fixed joints (cone limits), not Hinge")
    t, th, lead = _batch(chain, target, theta)
    f0 = chain.forward(th)
    P = np.concatenate([f0["positions"], f0["effector"][..., None, :]], axis=-2)  # (..., n+1, 3)
    L = _norm(np.diff(P, axis=-2))                                               # (..., n)
    nb = L.shape[-1]
    cone = chain.cone if cone is None else np.broadcast_to(
        as_float_array(cone, "cone", finite=False), (chain.n_joints,))
    if np.any(np.isnan(cone)) or np.any(cone < 0):
        raise ValueError("cone: angles must be >= 0 (inf for no limit)")
    # rest directions of each bone (used as the fallback for zero-length pulls)
    rest_dir = _unit(np.diff(chain_positions(chain, chain.zero()), axis=-2),
                     np.array([1.0, 0.0, 0.0]))
    rd = rest_dir[0] if root_direction is None else _unit(
        as_float_array(root_direction, "root_direction", trailing=(3,)))
    root = P[..., 0, :].copy()
    total = L.sum(axis=-1)
    dist = _norm(t - root)
    far = dist >= total
    iters = np.zeros(lead, dtype=np.int64)
    hist = [_norm(P[..., -1, :] - t)]
    for _ in range(max_iter):
        err = hist[-1]
        active = (err > tol)
        if not np.any(active):
            break
        iters = iters + active
        Q = P.copy()
        # forward: from the effector to the root
        Q[..., -1, :] = t
        for i in range(nb - 1, -1, -1):
            d = _unit(Q[..., i, :] - Q[..., i + 1, :], -rest_dir[i])
            Q[..., i, :] = Q[..., i + 1, :] + L[..., i, None] * d
        # backward: from the root out, with cone limits
        Q[..., 0, :] = root
        prev = np.broadcast_to(rd, root.shape)
        for i in range(nb):
            d = _unit(Q[..., i + 1, :] - Q[..., i, :], prev)
            if np.isfinite(cone[i]):
                d = _cone_clamp(d, prev, cone[i])
            Q[..., i + 1, :] = Q[..., i, :] + L[..., i, None] * d
            prev = np.where((L[..., i, None] > 1e-12), d, prev)
        # unreachable: straight towards the target (cones are then satisfied)
        if np.any(far):
            u = _unit(t - root, rd)
            along = np.concatenate([np.zeros(lead + (1,)), np.cumsum(L, axis=-1)], axis=-1)
            straight = root[..., None, :] + along[..., None] * u[..., None, :]
            if np.isfinite(cone[0]):
                straight = np.where(
                    (np.arccos(np.clip(_dot(u, rd), -1, 1)) <= cone[0])[..., None, None],
                    straight, Q)
            Q = np.where(far[..., None, None], straight, Q)
        P = np.where(active[..., None, None], Q, P)
        hist.append(_norm(P[..., -1, :] - t))
    th = _angles_from_positions(chain, th, P)
    return _result(chain, th, t, iters, hist, tol, prob)


def _angles_from_positions(chain, th, P):
    """DOF angles that put the chain's joints at positions ``P`` (smallest bone rotations)."""
    n = chain.n_joints
    lead = th.shape[:-1]
    Rp = np.broadcast_to(np.eye(3), lead + (3, 3))
    out = th.copy()
    for i in range(n):
        Wi = Rp @ chain.rest[i]
        k = np.flatnonzero(chain.dof_joint == i)
        # current joint frame after its DOFs (from the old angles), re-parented
        cur = Wi.copy()
        for kk in k:
            cur = cur @ _from_axis_angle_impl(chain.dof_axis[kk], th[..., kk])
        child = chain.offsets[i + 1] if i + 1 < n else chain.end_offset
        if k.size and np.linalg.norm(child) > 1e-12:
            have = np.einsum("...ij,j->...i", cur, child)
            want = P[..., i + 1, :] - P[..., i, :]
            cur = _min_rotation(have, want) @ cur
            rel = np.swapaxes(Wi, -1, -2) @ cur
            spec = chain.joints[i]
            if isinstance(spec, Ball):
                out[..., k] = _to_euler_impl(rel, "xyz")
        Rp = cur
    return np.clip(out, chain.lower, chain.upper)
