"""Cyclic coordinate descent (CCD): one angle per step, with per-DOF limits."""
from __future__ import annotations

import math

import numpy as np

from ._kernels import _cross, _dot, _norm
from ._restart import RESTARTS, WINDOW, _check_restarts, hopeless, slow, start_poses
from ._skeleton import _batch, _check_iter, _positions, _result, _setup
from .chain import project_angle
from .result import IKResult

__all__ = ["ccd", "ccd_step"]

_OMEGAS = (1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0)
_OMEGA_COL = np.array(_OMEGAS)[:, None]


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


def _wrap_clip(x, lo, hi, full, mode):
    """Continuous-step limit (as :func:`~animlib.ik.chain._limit_angles`): wrap the DOFs
    without a limit (``full``), clip the others; ``mode`` "wrap" / "clip" / "mixed" says
    whether all, none or some DOFs are ``full`` (fewer numpy calls, the same values)."""
    if mode == "clip":
        return np.minimum(np.maximum(x, lo), hi)
    w = lo + np.mod(x - lo, 2.0 * np.pi)
    return w if mode == "wrap" else np.where(full, w, np.minimum(np.maximum(x, lo), hi))


def _limit_mode(full):
    return "wrap" if full.all() else "clip" if not full.any() else "mixed"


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


def _ccd_one(chain, th, t, tol, max_iter, damping, max_step, accelerate, limits, restarts,
             far, C):
    """:func:`ccd` for one target on Python floats, from angles ``th`` with frames ``C``:
    the best angles (m,) and their frames, iterations, history, restarts."""
    lo, hi, full = limits
    fa = np.array(full, dtype=bool)
    lim_a = (chain.lower, chain.upper, fa, _limit_mode(fa))
    two_pi, pi = 2.0 * math.pi, math.pi
    m = len(lo)
    H = chain._H_end[:, 3]
    tt = t.tolist()
    th = th.tolist()
    e = chain._effector(C).tolist()
    hist = []
    it = used = 0
    best_err, best_th, best_C = math.inf, th, C
    recent = []                            # this attempt's errors (stall test)
    for sweep in range(max_iter + 1):
        err = math.sqrt((e[0] - tt[0]) ** 2 + (e[1] - tt[1]) ** 2 + (e[2] - tt[2]) ** 2)
        if err < best_err:
            best_err, best_th, best_C = err, th, C
        if (used < restarts and not far and len(recent) >= WINDOW
                and slow(err, recent[-WINDOW], tol)):
            # stalled: no progress over the window; restart from the next start pose
            used += 1
            th = (start_poses(chain.lower, chain.upper, used).tolist()
                  if used < restarts or restarts < 2 else best_th)
            recent = []
            C = chain._frames(np.array(th))
            e = chain._effector(C).tolist()
            err = math.sqrt((e[0] - tt[0]) ** 2 + (e[1] - tt[1]) ** 2 + (e[2] - tt[2]) ** 2)
            if err < best_err:
                best_err, best_th, best_C = err, th, C
        recent.append(err)
        hist.append(err)
        if sweep == max_iter or not err > tol:
            break
        it += 1
        piv, axs = chain._pivots_axes(C)
        new = list(th)
        e = _ccd_sweep(new, e, piv.tolist(), axs.tolist(), tt, lo, hi, full, damping,
                       max_step, _ScalarOps)
        if accelerate:
            # the pattern move of the batch path (a line search along the sweep's change)
            rows = np.empty((len(_OMEGAS) + 1, m))
            rows[0] = new
            delta = np.mod(rows[0] - np.array(th) + pi, two_pi) - pi
            rows[1:] = _wrap_clip(rows[0] + _OMEGA_COL * delta, *lim_a)
            Cc = chain._frames(rows)
            E = Cc[:, -1, :3, :] @ H
            D = E - t
            j = int(np.argmin(np.einsum("ij,ij->i", D, D)))
            th, C, e = rows[j].tolist(), Cc[j], E[j].tolist()
            continue
        th = new
        C = chain._frames(np.array(th))
        e = chain._effector(C).tolist()
    hist[-1] = best_err                    # the returned pose's error
    return np.array(best_th), best_C, it, np.array(hist), used


def ccd(subject, target, *, pose=None, end=None, start=None, joints=None, end_offset=None,
        root_transform=None, theta=None, tol=1e-4, max_iter=200, damping=1.0,
        max_step=None, accelerate=True, restarts=None) -> IKResult:
    """Cyclic coordinate descent with per-DOF joint limits.

    One sweep visits the DOFs from the end effector towards the root and changes
    *one angle per step* (the lecture's "Změnit pouze jeden úhel v jednom kroku"):
    the angle that best turns the effector towards the target about that DOF's
    axis, scaled by ``damping``, capped at ``max_step`` and clamped into
    ``[lower, upper]``; where the effector or the target lies on the DOF's axis
    (as :func:`ccd_step`) the angle is left as it is. Only joints distal to a DOF
    move when it turns, so one forward-kinematics pass per sweep suffices.
    Vectorised over a batch of targets; solves that have converged stop changing.

    CCD can settle in a pose that is no solution (a folded chain: a DOF at 0 with
    its neighbour at π, where every one-angle turn only makes things worse): a
    solve that, at the rate of its last 6 sweeps, would not reach ``tol`` within
    60 more (or did not progress at all) *stalls* and
    restarts from the next of a fixed sequence of start poses spread over the
    joint limits (:mod:`animlib.ik._restart`; TRAC-IK's remedy, Beeson & Ames
    2015), up to ``restarts`` times; the last restart resumes the best pose seen
    and runs to ``max_iter``; the best pose seen is returned. A target
    farther than the chain's reach is not restarted (the stretched pose is the
    answer). Every pose tried lies within the limits, exactly.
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
        After each sweep, a Hooke–Jeeves *pattern move* (R. Hooke, T. A. Jeeves,
        J. ACM 8(2), 1961) as a line search: the poses ω = 1, 2, 4 … 64 times the
        sweep's change beyond the sweep's pose (clamped into the limits) are
        evaluated in one forward-kinematics call and the best of them and the
        sweep's pose is kept, so a sweep never loses what CCD gained. Near full
        extension plain CCD creeps; this cuts its long tail of sweeps
        (on the benchmark chain the worst case from ~2000 to ~100). ``False``
        gives the textbook CCD (and, by default, no restarts).
    restarts : int, optional
        Largest number of restarts per solve after a stall (default 12, or 0 with
        ``accelerate=False``: textbook CCD). ``max_iter`` caps the sweeps of all
        attempts together.

    Returns
    -------
    IKResult
        ``angles`` (..., m), ``positions`` (..., n + 1, 3), ``error``,
        ``iterations`` (sweeps of all attempts), ``restarts`` (...), ``converged``
        (``error <= tol``), ``history`` (iterations + 1, ...: the error before each
        sweep, after a restart that of the new start; the last entry is the
        returned pose's error); with a skeleton also ``pose`` (leading shape
        ``...``) and ``joints``.

    References
    ----------
    - L.-C. T. Wang, C. C. Chen, "A combined optimization method for solving the
      inverse kinematics problem of mechanical manipulators", IEEE Trans. Robotics
      and Automation 7(4), 1991 (CCD).
    - R. Hooke, T. A. Jeeves, "'Direct search' solution of numerical and statistical
      problems", J. ACM 8(2), 1961 (the pattern move).
    - P. Beeson, B. Ames, "TRAC-IK: An open-source library for improved solving of
      generic inverse kinematics", IEEE-RAS Humanoids 2015 (restarts on a stall).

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
    if restarts is None:
        restarts = RESTARTS if accelerate else 0
    restarts = _check_restarts(restarts)
    t, th, lead, C0 = _batch(chain, target, theta, frames=True)
    m = chain.n_dofs
    tf = t.reshape(-1, 3)
    n_solves = tf.shape[0]
    thf = th.reshape(n_solves, m)
    C0 = C0.reshape(n_solves, m + 1, 4, 4)
    far = hopeless(chain, tf, tol)
    lo, hi = chain.lower, chain.upper
    fulla = (hi - lo) >= 2.0 * np.pi - 1e-12
    limits = (lo.tolist(), hi.tolist(), fulla.tolist())
    if n_solves == 1:
        # one solve: the sweeps run on Python floats (numpy's fixed cost per call
        # would dominate a batch of one); the same arithmetic as the batch path
        th1, C1, it, hist, used = _ccd_one(chain, thf[0], tf[0], tol, max_iter, damping,
                                           max_step, accelerate, limits, restarts,
                                           bool(far[0]), C0[0])
        th2 = np.clip(th1, lo, hi)                # (a no-op: every pose tried is within)
        f = None if not np.array_equal(th1, th2) else \
            {k: v.reshape(lead + v.shape[1:]) for k, v in _positions(chain, C1[None]).items()}
        res = _result(chain, th2.reshape(lead + (m,)), t, np.reshape(it, lead),
                      hist.reshape((-1,) + lead), tol, prob, f=f)
        res.restarts = np.reshape(used, lead)
        return res
    err = np.zeros(n_solves)
    iters = np.zeros(n_solves, dtype=np.int64)
    used = np.zeros(n_solves, dtype=np.int64)
    age = np.zeros(n_solves, dtype=np.int64)           # sweeps of the current attempt
    ring = np.zeros((n_solves, WINDOW))                # its last WINDOW errors
    best_err = np.full(n_solves, np.inf)
    best_th = thf.copy()
    hist = []
    idx = np.arange(n_solves)              # the solves still running (compacted batch)
    sub, tt = thf, tf
    C = C0
    for sweep in range(max_iter + 1):
        e = chain._effector(C)
        ea = _norm(e - tt)
        if restarts:
            a = age[idx]
            stall = ((used[idx] < restarts) & ~far[idx] & (a >= WINDOW)
                     & slow(ea, ring[idx, a % WINDOW], tol))
            if stall.any():
                # stalled solves: keep their best pose, restart from the next start
                s = np.flatnonzero(stall)
                g = idx[s]
                better = ea[s] < best_err[g]
                best_err[g[better]] = ea[s][better]
                best_th[g[better]] = sub[s][better]
                sub = sub.copy()
                used[g] += 1
                sub[s] = start_poses(lo, hi, used[g])
                if restarts >= 2:               # the last restart resumes the best pose
                    last = used[g] == restarts
                    sub[s[last]] = best_th[g[last]]
                age[g] = 0
                Cs = chain._frames(sub[s])
                C = C.copy()
                C[s] = Cs
                e[s] = chain._effector(Cs)
                ea[s] = _norm(e[s] - tt[s])
            a = age[idx]
            ring[idx, a % WINDOW] = ea
            age[idx] = a + 1
        better = ea < best_err[idx]
        best_err[idx[better]] = ea[better]
        best_th[idx[better]] = sub[better]
        err[idx] = ea
        hist.append(err.reshape(lead).copy())
        keep = ea > tol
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
            # Hooke–Jeeves pattern move as a line search: near full extension CCD
            # creeps in one direction; try longer steps ω = 1, 2, 4 … 64 along this
            # sweep's change and keep the best pose (the sweep's own included), all
            # candidates' frames in one call
            delta = np.mod(new - sub + np.pi, 2.0 * np.pi) - np.pi
            rows = np.empty((new.shape[0], len(_OMEGAS) + 1, m))       # (nb, 8, m)
            rows[:, 0] = new
            rows[:, 1:] = _wrap_clip(new[:, None, :] + _OMEGA_COL * delta[:, None, :],
                                     lo, hi, fulla, _limit_mode(fulla))
            Cc = chain._frames(rows)
            D = Cc[:, :, -1, :3, :] @ chain._H_end[:, 3] - tt[:, None, :]
            j = np.argmin(np.einsum("...j,...j->...", D, D), axis=1)
            r = np.arange(rows.shape[0])
            sub, C = rows[r, j], Cc[r, j]
        else:
            sub = new
            C = chain._frames(sub)
    hist[-1] = best_err.reshape(lead).copy()          # the returned poses' errors
    th = np.clip(best_th, lo, hi).reshape(lead + (m,))
    res = _result(chain, th, t, iters.reshape(lead), hist, tol, prob)
    res.restarts = used.reshape(lead)
    return res
