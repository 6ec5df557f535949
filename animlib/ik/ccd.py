"""Cyclic coordinate descent (CCD): one angle per step, with per-DOF limits."""
from __future__ import annotations

import math

import numpy as np

from ._kernels import _cross, _dot, _norm
from ._skeleton import _batch, _check_iter, _result, _setup
from .chain import _limit_angles, project_angle
from .result import IKResult

__all__ = ["ccd", "ccd_step"]


def ccd_step(pivot, axis, effector, target):
    """The one-angle CCD update: rotation about ``axis`` through ``pivot`` that
    brings ``effector`` closest to ``target``.

    Both points are projected onto the plane perpendicular to the axis and the
    angle between the projections is returned (Wang & Chen 1991). Degenerate
    cases (the effector or the target on the axis) give 0.

    Parameters
    ----------
    pivot, axis, effector, target : array_like, shape (..., 3)
        ``axis`` must be unit length.

    Returns
    -------
    ndarray, shape (...)
        The signed angle in radians, in (−π, π].

    See Also
    --------
    ccd : the solver built on this step.
    project_angle : the clamp of the new angle into a joint's range.
    """
    axis = np.asarray(axis, dtype=float)
    u = np.asarray(effector, dtype=float) - pivot
    w = np.asarray(target, dtype=float) - pivot
    # the axis components drop out of both the triple product and the dot product
    # of the projections:  a·(u⊥ × w⊥) = a·(u × w),  u⊥·w⊥ = u·w − (a·u)(a·w)
    y = _dot(axis, _cross(u, w))
    x = _dot(u, w) - _dot(axis, u) * _dot(axis, w)
    scale = _dot(u, u) * _dot(w, w)
    # projections of zero length (effector or target on the axis): no turn
    return np.where(x * x + y * y > 1e-24 * scale + 1e-300, np.arctan2(y, x), 0.0)


class _ArrayOps:
    """The few functions a CCD sweep calls, on arrays of a batch of solves."""

    cos = staticmethod(np.cos)
    sin = staticmethod(np.sin)
    mod = staticmethod(np.mod)
    project = staticmethod(project_angle)

    @staticmethod
    def clip(x, lo, hi):
        return np.clip(x, lo, hi)

    @staticmethod
    def turn(y, x, scale):
        return np.where(x * x + y * y > 1e-24 * scale + 1e-300, np.arctan2(y, x), 0.0)


class _ScalarOps:
    """The same functions on Python floats: one solve, no numpy per-call cost."""

    cos = staticmethod(math.cos)
    sin = staticmethod(math.sin)

    @staticmethod
    def mod(x, y):
        return x % y                       # floor modulo, as np.mod

    @staticmethod
    def clip(x, lo, hi):
        return min(max(x, lo), hi)

    @staticmethod
    def project(x, lo, hi):
        two_pi = 2.0 * math.pi
        y = lo + (x - lo) % two_pi
        if (hi - lo) >= two_pi - 1e-12 or y <= hi:
            return y
        return hi if y - hi <= lo + two_pi - y else lo

    @staticmethod
    def turn(y, x, scale):
        return math.atan2(y, x) if x * x + y * y > 1e-24 * scale + 1e-300 else 0.0


def _ccd_sweep(th, e, pivots, axes, target, lo, hi, full, damping, max_step, ops):
    """One CCD sweep, from the last DOF to the first; updates ``th`` in place.

    ``th`` is a list of the m angles, ``e`` and ``target`` the effector and target
    as (x, y, z), ``pivots`` and ``axes`` (m, 3) of the sweep's start pose — a DOF
    only moves what is distal to it, so the pivots and axes of the DOFs still to
    be visited do not change. The entries are Python floats (one solve, ``ops =
    _ScalarOps``) or arrays over a batch (``_ArrayOps``): the same arithmetic.
    Returns the effector after the sweep.
    """
    ex, ey, ez = e
    tx, ty, tz = target
    two_pi = 2.0 * math.pi
    for k in range(len(th) - 1, -1, -1):
        px, py, pz = pivots[k]
        ax, ay, az = axes[k]
        ux, uy, uz = ex - px, ey - py, ez - pz
        wx, wy, wz = tx - px, ty - py, tz - pz
        vx, vy, vz = ay * uz - az * uy, az * ux - ax * uz, ax * uy - ay * ux    # a × u
        au = ax * ux + ay * uy + az * uz
        # ccd_step: a·(u × w) = (a × u)·w and u⊥·w⊥ = u·w − (a·u)(a·w)
        y = vx * wx + vy * wy + vz * wz
        x = ux * wx + uy * wy + uz * wz - au * (ax * wx + ay * wy + az * wz)
        d = ops.turn(y, x, (ux * ux + uy * uy + uz * uz) * (wx * wx + wy * wy + wz * wz))
        if damping != 1.0:
            d = damping * d
        if max_step is not None:
            d = ops.clip(d, -max_step, max_step)
        old = th[k]
        if full[k]:
            new = lo[k] + ops.mod(old + d - lo[k], two_pi)
        else:
            new = ops.project(old + d, lo[k], hi[k])
        th[k] = new
        d = new - old
        # Rodrigues: e' = p + u cos d + (a × u) sin d + a (a·u)(1 − cos d)
        c, s = ops.cos(d), ops.sin(d)
        g = au * (1.0 - c)
        ex = px + ux * c + vx * s + ax * g
        ey = py + uy * c + vy * s + ay * g
        ez = pz + uz * c + vz * s + az * g
    return ex, ey, ez


def _ccd_one(chain, th, t, tol, max_iter, damping, max_step, accelerate, limits):
    """:func:`ccd` for one target on Python floats: angles (m,), iterations, history."""
    lo, hi, full = limits
    two_pi, pi = 2.0 * math.pi, math.pi
    tt = t.tolist()
    th = th.tolist()
    C = chain._frames(np.array(th))
    hist = []
    omega = 1.0
    it = 0
    for sweep in range(max_iter + 1):
        e = chain._effector(C).tolist()
        err = math.sqrt((e[0] - tt[0]) ** 2 + (e[1] - tt[1]) ** 2 + (e[2] - tt[2]) ** 2)
        hist.append(err)
        if sweep == max_iter or not err > tol:
            break
        it += 1
        piv, axs = chain._pivots_axes(C)
        new = list(th)
        e = _ccd_sweep(new, e, piv.tolist(), axs.tolist(), tt, lo, hi, full, damping,
                       max_step, _ScalarOps)
        if accelerate:
            # the pattern move of the batch path, one DOF at a time
            cand = []
            for k in range(len(new)):
                x = new[k] + omega * ((new[k] - th[k] + pi) % two_pi - pi)
                cand.append(lo[k] + (x - lo[k]) % two_pi if full[k] else min(max(x, lo[k]), hi[k]))
            Cc = chain._frames(np.array(cand))
            ec = chain._effector(Cc).tolist()
            dc = [a - b for a, b in zip(ec, tt, strict=True)]
            ds = [a - b for a, b in zip(e, tt, strict=True)]
            if (dc[0] * dc[0] + dc[1] * dc[1] + dc[2] * dc[2]
                    < ds[0] * ds[0] + ds[1] * ds[1] + ds[2] * ds[2]):
                th, C, omega = cand, Cc, min(2.0 * omega, 64.0)
                continue
            omega = 1.0
        th = new
        C = chain._frames(np.array(th))
    return np.array(th), it, np.array(hist)


def ccd(subject, target, *, pose=None, end=None, start=None, joints=None, end_offset=None,
        root_transform=None, theta=None, tol=1e-4, max_iter=200, damping=1.0,
        max_step=None, accelerate=True) -> IKResult:
    """Cyclic coordinate descent with per-DOF joint limits.

    One sweep visits the DOFs from the end effector towards the root and changes
    *one angle per step* (the lecture's "Změnit pouze jeden úhel v jednom kroku"):
    the angle that best turns the effector towards the target about that DOF's
    axis, scaled by ``damping``, capped at ``max_step`` and clamped into
    ``[lower, upper]``; where the effector or the target lies on the DOF's axis
    (as :func:`ccd_step`) the angle is left as it is. Only joints distal to a DOF
    move when it turns, so one forward-kinematics pass per sweep suffices.
    Vectorised over a batch of targets; solves that have converged stop changing.
    A single target runs the same arithmetic on Python floats (numpy's fixed cost
    per call would dominate a batch of one), so one call per target gives the
    batch's iterations and angles (to rounding).

    Parameters
    ----------
    subject : Chain or Skeleton
        The chain to solve, or a skeleton with an ``end`` joint: the chain is
        ``skeleton.chain(end, start)``.
    target : array_like, shape (..., 3)
        Target position(s) for the end effector (model/world frame for a
        skeleton, the chain's base frame for a Chain). Leading axes are a batch
        of solves; with a skeleton they broadcast against the pose's frames.
    pose : Pose, shape (*F,) (fields (*F, J, …)), optional
        Skeleton only: the pose to start from and to change (default the bind
        pose). It may carry frame axes (a sampled clip): every frame is solved
        in the same call. The chain's joint translations and scales must be the
        same in every frame (and uniform per joint).
    end : str or int
        Skeleton only (required): the end joint of the chain.
    start : str or int, optional
        Skeleton only: the first joint that moves (default the root).
    joints : dict or sequence, optional
        Skeleton only: :class:`Hinge` / :class:`Ball` / :class:`Fixed` by joint
        name (or one per chain joint); default Ball for all but the end joint
        (Fixed, unless ``end_offset`` is given).
    end_offset : array_like, shape (3,), optional
        Skeleton only: the effector in the end joint's frame (default its origin).
    root_transform : array_like, shape (4, 4), optional
        Skeleton only: the transform above the skeleton's root.
    theta : array_like, shape (..., m), optional
        Start angles (default: from ``pose``, or the chain's rest).
    tol : float
        Convergence threshold on the end-effector distance.
    max_iter : int
        Maximum number of sweeps.
    damping : float in (0, 1]
        Fraction of the optimal angle applied per step.
    max_step : float, optional
        Largest change of one angle per step (radians).
    accelerate : bool
        After each sweep, try a Hooke–Jeeves *pattern move* (R. Hooke, T. A.
        Jeeves, J. ACM 8(2), 1961): a step of ω times the sweep's change (ω
        doubling while it helps, up to 64), kept only where it lowers the error.
        Near full extension plain CCD creeps; this cuts its long tail of sweeps
        (on the benchmark chain the worst case from ~2000 to ~150). ``False``
        gives the textbook CCD.

    Returns
    -------
    IKResult
        ``angles`` (..., m), ``positions`` (..., n + 1, 3), ``error``,
        ``iterations``, ``converged`` (...), ``history`` (iterations + 1, ...);
        with a skeleton also ``pose`` (leading shape ``...``) and ``joints``.

    See Also
    --------
    ccd_step : the one-angle update of a sweep.
    dls : Jacobian damped least squares (position and rotation targets).
    fabrik : positions first, with cone limits.
    two_bone, arm7 : the analytic solvers.
    """
    chain, theta, prob = _setup(subject, pose, end, start, joints, end_offset, root_transform,
                                theta)
    if prob is not None:
        target = prob.target(target)
    _check_iter(max_iter, tol)
    if not 0 < damping <= 1:
        raise ValueError(f"damping: expected a value in (0, 1], got {damping!r}")
    if max_step is not None and not max_step > 0:
        raise ValueError(f"max_step: expected a positive angle, got {max_step!r}")
    t, th, lead = _batch(chain, target, theta)
    m = chain.n_dofs
    tf = t.reshape(-1, 3)
    n_solves = tf.shape[0]
    thf = th.reshape(n_solves, m)
    err = np.zeros(n_solves)
    iters = np.zeros(n_solves, dtype=np.int64)
    hist = []
    idx = np.arange(n_solves)              # the solves still running (compacted batch)
    omega = np.ones(n_solves)
    lo, hi = chain.lower, chain.upper
    full = (hi - lo) >= 2.0 * np.pi - 1e-12
    limits = (lo.tolist(), hi.tolist(), full.tolist())
    if n_solves == 1:
        # one solve: the sweeps run on Python floats (numpy's fixed cost per call
        # would dominate a batch of one); the same arithmetic as the batch path
        th1, it, hist = _ccd_one(chain, thf[0], tf[0], tol, max_iter, damping, max_step,
                                 accelerate, limits)
        return _result(chain, th1.reshape(lead + (m,)), t, np.reshape(it, lead),
                       hist.reshape((-1,) + lead), tol, prob)
    sub, tt = thf, tf
    C = chain._frames(sub)
    for sweep in range(max_iter + 1):
        e = chain._effector(C)
        err[idx] = _norm(e - tt)
        hist.append(err.reshape(lead).copy())
        keep = err[idx] > tol
        if sweep == max_iter or not keep.any():
            break
        if not keep.all():
            idx, sub, e, tt, C = idx[keep], sub[keep], e[keep], tt[keep], C[keep]
        iters[idx] += 1
        piv, axs = chain._pivots_axes(C)
        th_new = list(sub.T)
        e = _ccd_sweep(th_new, e.T, piv.transpose(1, 2, 0), axs.transpose(1, 2, 0), tt.T,
                       *limits, damping, max_step, _ArrayOps)
        new = np.stack(th_new, axis=-1)
        e = np.stack(e, axis=-1)
        if accelerate:
            # Hooke–Jeeves pattern move: near full extension CCD creeps in one
            # direction; try a longer step along this sweep's change and keep it
            # only where it lowers the error. Both poses' frames in one call.
            delta = np.mod(new - sub + np.pi, 2.0 * np.pi) - np.pi
            w = omega[idx][:, None]
            cand = _limit_angles(new + w * delta, lo, hi)
            nb = new.shape[0]
            both = chain._frames(np.concatenate([new, cand]))
            ec = chain._effector(both[nb:])
            better = _dot(ec - tt, ec - tt) < _dot(e - tt, e - tt)
            sub = np.where(better[:, None], cand, new)
            C = np.where(better[:, None, None, None], both[nb:], both[:nb])
            omega[idx] = np.where(better, np.minimum(2.0 * omega[idx], 64.0), 1.0)
        else:
            sub = new
            C = chain._frames(sub)
        thf[idx] = sub
    th = thf.reshape(lead + (m,))
    iters = iters.reshape(lead)
    return _result(chain, th, t, iters, hist, tol, prob)
