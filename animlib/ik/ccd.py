"""Cyclic coordinate descent (CCD): one angle per step, with per-DOF limits."""
from __future__ import annotations

import math

import numpy as np

from animlib._validate import as_float_array

from ._kernels import _cross, _dot, _norm
from ._restart import HORIZON, RESTARTS, WINDOW, _check_restarts, hopeless, slow, start_poses
from ._skeleton import _batch, _check_iter, _leave_singular, _result, _setup
from .chain import project_angle
from .result import IKResult

__all__ = ["ccd", "ccd_step"]

_OMEGAS = (1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0)
_OMEGA_COL = np.array(_OMEGAS)[:, None]
#: A pose replaces the best one seen only when its error is smaller by more than rounding
#: (or within the tolerance): ties between attempts that reach the same pose (an unreachable
#: target, a DOF that cannot move the effector) go to the first, in a batch and alone alike.
_BETTER = 1.0 - 1e-12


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


#: Anderson's least squares uses a difference column only when it is not (nearly) zero
#: against the sweep's change, two columns only when they are not (nearly) parallel.
_AA_TINY, _AA_PARALLEL = 1e-20, 1e-12


def _anderson_one(new, f, g1, f1, dg2, df2, n):
    """:func:`_anderson` for one solve on Python floats (lists of the m angles): the
    candidate (or ``None`` without a usable column) and this sweep's columns."""
    pi, two_pi = math.pi, 2.0 * math.pi
    dg = [(new[k] - g1[k] + pi) % two_pi - pi for k in range(len(new))]
    df = [f[k] - f1[k] for k in range(len(new))]
    a11 = a12 = a22 = b1 = b2 = ff = 0.0
    for x, y, z in zip(df, df2, f, strict=True):
        a11 += x * x
        a12 += x * y
        a22 += y * y
        b1 += x * z
        b2 += y * z
        ff += z * z
    if n < 1 or not a11 > _AA_TINY * ff:
        return None, dg, df
    det = a11 * a22 - a12 * a12
    if n >= 2 and a22 > _AA_TINY * ff and det > _AA_PARALLEL * a11 * a22:
        g_1, g_2 = (a22 * b1 - a12 * b2) / det, (a11 * b2 - a12 * b1) / det
    else:
        g_1, g_2 = b1 / a11, 0.0
    return [new[k] - g_1 * dg[k] - g_2 * dg2[k] for k in range(len(new))], dg, df


def _anderson(new, f, g1, f1, dg2, df2, n):
    """Anderson acceleration (type II, memory 2) of the sweep as a fixed-point map G, for
    a batch: rows (nb, m) of this sweep's pose ``new = G(x)`` and change ``f = new − x``,
    the previous sweep's ``g1``, ``f1`` and difference columns ``dg2``, ``df2``; ``n``
    (nb,) the columns available (0 after a (re)start). Returns the candidate (nb, m)
    (``new`` where there is no usable column), ``ok`` (nb,) and this sweep's columns.

    With ΔF = [f − f₁, f₁ − f₂] and ΔG = [G(x) − G(x₁), G(x₁) − G(x₂)] (angles wrapped),
    γ = argmin |f − ΔF γ| and the candidate is ``G(x) − ΔG γ`` (D. G. Anderson, J. ACM
    12(4), 1965; H. F. Walker, P. Ni, SIAM J. Numer. Anal. 49(4), 2011): the secant step
    that CCD's zigzag across a narrow valley (a DOF's change alternating in sign) and its
    creep along it call for, where a line search along one sweep's change gains little.
    """
    dg = np.mod(new - g1 + np.pi, 2.0 * np.pi) - np.pi
    df = f - f1
    a11, a12, a22 = _dot(df, df), _dot(df, df2), _dot(df2, df2)
    b1, b2, ff = _dot(df, f), _dot(df2, f), _dot(f, f)
    det = a11 * a22 - a12 * a12
    ok = (n >= 1) & (a11 > _AA_TINY * ff)
    two = ok & (n >= 2) & (a22 > _AA_TINY * ff) & (det > _AA_PARALLEL * a11 * a22)
    d2 = np.where(two, det, 1.0)
    g_1 = np.where(two, (a22 * b1 - a12 * b2) / d2, b1 / np.where(ok, a11, 1.0))
    g_2 = np.where(two, (a11 * b2 - a12 * b1) / d2, 0.0)
    cand = new - np.where(ok, g_1, 0.0)[:, None] * dg - g_2[:, None] * dg2
    return cand, ok, dg, df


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


def _horizon(left):
    """The stall test's horizon (windows) with ``left`` sweeps of the budget to go: a
    slow but steady attempt is not abandoned while, at its rate, it would still reach
    the tolerance within the budget (at least :data:`~animlib.ik._restart.HORIZON`
    windows): CCD near a limit creeps, and a restart costs it its progress."""
    return max(HORIZON, left / WINDOW)


def _straight_singular(P, e, t, eps):
    """:func:`~animlib.ik._skeleton._leave_singular`'s test on Python floats: the DOF
    pivots ``P`` and effector ``e`` on one line, the target ``t`` on it but not reached."""
    p0 = P[0]
    lx, ly, lz = e[0] - p0[0], e[1] - p0[1], e[2] - p0[2]
    ln = math.sqrt(lx * lx + ly * ly + lz * lz)
    if not ln > eps:
        return False
    ux, uy, uz = lx / ln, ly / ln, lz / ln
    for dx, dy, dz in ([p[0] - p0[0], p[1] - p0[1], p[2] - p0[2]] for p in P[1:] + [t]):
        if math.hypot(dy * uz - dz * uy, dz * ux - dx * uz, dx * uy - dy * ux) > eps:
            return False
    return math.dist(e, t) > eps


def _ccd_single(chain, t, th, tol, max_iter, damping, max_step, accelerate, restarts, prob,
                lead=(), C=None):
    """:func:`ccd` for one target ``t`` (3,) from one start ``th`` (m,), both validated: the
    batch path's set-up (unless the start's frames ``C`` are given: set up already), sweeps
    and result on Python floats and the chain's cached constants (numpy's fixed cost per
    call would dominate a batch of one); the result has the leading shape ``lead``."""
    sc = chain._scalars
    tt = t.tolist()
    if C is None:
        th = [min(max(x, a), b) for x, a, b in zip(th.tolist(), sc.lower, sc.upper, strict=True)]
        # the default start (the rest pose) has its frames cached on the chain
        C = sc.zero_frames if th == sc.zero_list else chain._frames(np.array(th))
        e = (C[-1, :3, :] @ sc.end_column).tolist()
        if th and _straight_singular(C[1:, :3, 3].tolist(), e, tt,
                                     1e-9 * max(chain.reach, 1e-300)):
            th, C = _leave_singular(chain, t, np.array(th))
            th = th.tolist()
            e = (C[-1, :3, :] @ sc.end_column).tolist()
    else:
        th = th.tolist()
        e = (C[-1, :3, :] @ sc.end_column).tolist()
    far = math.dist(tt, sc.root) > chain.reach + tol
    th1, C1, it, hist, used = _ccd_one(chain, th, C, e, tt, tol, max_iter, damping, max_step,
                                       accelerate, restarts, far)
    th2 = [min(max(x, a), b) for x, a, b in zip(th1, sc.lower, sc.upper, strict=True)]
    angles = np.array(th2)
    if th2 != th1:                           # (never: every pose tried is within)
        C1 = chain._frames(angles)
    pos = np.empty((chain.n_joints + 1, 3))
    pos[:-1] = np.einsum("nij,nj->ni", C1[chain._H_joint, :3, :], chain._H[:, :, 3])
    pos[-1] = C1[-1, :3, :] @ sc.end_column
    ex, ey, ez = pos[-1].tolist()
    err = np.float64(math.sqrt((ex - tt[0]) ** 2 + (ey - tt[1]) ** 2 + (ez - tt[2]) ** 2))
    it, hist, used = np.array(it), np.array(hist), np.array(used)
    if lead:
        angles, pos, err = angles.reshape(lead + angles.shape), pos.reshape(lead + pos.shape), \
            np.reshape(err, lead)
        it, hist, used = it.reshape(lead), hist.reshape((-1,) + lead), used.reshape(lead)
    res = IKResult(angles=angles, positions=pos, error=err, iterations=it, converged=err <= tol,
                   history=hist, chain=chain, restarts=used)
    return prob.finish(res) if prob is not None else res


def _ccd_one(chain, th, C, e, t, tol, max_iter, damping, max_step, accelerate, restarts, far):
    """The sweeps of :func:`_ccd_single` on Python floats, from angles ``th`` (list) with
    frames ``C`` and effector ``e``: the best angles and their frames, iterations,
    history (lists of floats but the frames), restarts. The same arithmetic as the batch
    path of :func:`ccd`."""
    sc = chain._scalars
    lo, hi, full = sc.lower, sc.upper, sc.full
    lim_a = (chain.lower, chain.upper, sc.full_array, _limit_mode(sc.full_array))
    two_pi, pi = 2.0 * math.pi, math.pi
    m = len(lo)
    H = sc.end_column
    tx, ty, tz = t
    hist = []
    it = used = 0
    best_err, best_th, best_C = math.inf, th, C
    recent = []                            # this attempt's errors (stall test)
    n_aa, g1, f1, dg2, df2 = 0, th, [0.0] * m, [0.0] * m, [0.0] * m   # Anderson's memory
    for sweep in range(max_iter + 1):
        err = math.sqrt((e[0] - tx) ** 2 + (e[1] - ty) ** 2 + (e[2] - tz) ** 2)
        if err < best_err * _BETTER or not err > tol:
            best_err, best_th, best_C = err, th, C
        if (used < restarts and not far and len(recent) >= WINDOW
                and slow(err, recent[-WINDOW], tol, _horizon(max_iter - sweep))):
            # stalled: no progress over the window; restart from the next start pose
            used += 1
            if used < restarts or restarts < 2:
                start = start_poses(chain.lower, chain.upper, used).tolist()
                for k in sc.inert:             # DOFs that cannot move the effector stay
                    start[k] = th[k]
                th = start
            else:
                th = best_th
            recent = []
            n_aa = 0
            C = chain._frames(np.array(th))
            e = (C[-1, :3, :] @ H).tolist()
            err = math.sqrt((e[0] - tx) ** 2 + (e[1] - ty) ** 2 + (e[2] - tz) ** 2)
            if err < best_err * _BETTER or not err > tol:
                best_err, best_th, best_C = err, th, C
        recent.append(err)
        hist.append(err)
        if sweep == max_iter or not err > tol:
            break
        it += 1
        piv, axs = chain._pivots_axes(C)
        new = list(th)
        e = _ccd_sweep(new, e, piv.tolist(), axs.tolist(), t, lo, hi, full, damping,
                       max_step, _ScalarOps)
        if accelerate:
            # the pattern move and the Anderson candidate of the batch path
            f = [(new[k] - th[k] + pi) % two_pi - pi for k in range(m)]
            cand, dg, df = _anderson_one(new, f, g1, f1, dg2, df2, n_aa)
            n_aa, g1, f1, dg2, df2 = min(n_aa + 1, 2), new, f, dg, df
            rows = np.empty((len(_OMEGAS) + (1 if cand is None else 2), m))
            rows[0] = new
            rows[1:len(_OMEGAS) + 1] = rows[0] + _OMEGA_COL * np.array(f)
            if cand is not None:
                rows[-1] = cand
            rows[1:] = _wrap_clip(rows[1:], *lim_a)
            Cc = chain._frames(rows)
            E = (Cc[:, -1, :3, :] @ H).tolist()
            j, best = 0, math.inf                  # the first of the closest (as argmin)
            for i, (x, y, z) in enumerate(E):
                d = (x - tx) ** 2 + (y - ty) ** 2 + (z - tz) ** 2
                if d < best:
                    j, best = i, d
            th, C, e = rows[j].tolist(), Cc[j], E[j]
            continue
        th = new
        C = chain._frames(np.array(th))
        e = (C[-1, :3, :] @ H).tolist()
    hist[-1] = best_err                    # the returned pose's error
    return best_th, best_C, it, hist, used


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
    solve that, at the rate of its last 6 sweeps, would reach ``tol`` neither
    within 60 more nor within the sweeps left of ``max_iter`` (or did not progress
    at all) *stalls* and restarts from the next of a fixed sequence of start poses
    spread over the joint limits (:mod:`animlib.ik._restart`; TRAC-IK's remedy,
    Beeson & Ames 2015), up to ``restarts`` times; the last restart resumes the
    best pose seen and runs to ``max_iter``; the best pose seen is returned (of
    poses whose errors differ only by rounding, the first). DOFs that cannot move
    the effector in any pose (a twist about the last bone) keep their angle in a
    restart. A target farther than the chain's reach is not restarted (the
    stretched pose is the answer). Every pose tried lies within the limits, exactly.
    A single target runs the same arithmetic on Python floats (numpy's fixed cost
    per call would dominate a batch of one; the chain's constants, such as its
    limits and the rest pose's frames, are computed once per chain), so one call
    per target gives the batch's iterations and angles (to rounding).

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
        (on the benchmark chain the worst case from ~2000 to ~100). One more
        candidate joins them from the second sweep of an attempt on: Anderson
        acceleration (memory 2) of the sweep as a fixed-point map (D. G. Anderson,
        J. ACM 12(4), 1965), a secant step from the last three sweeps that cuts the
        zigzag of CCD across a narrow valley (a DOF's change alternating in sign),
        where the line along one sweep's change gains little. ``False``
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
    - D. G. Anderson, "Iterative procedures for nonlinear integral equations", J. ACM
      12(4), 1965; H. F. Walker, P. Ni, "Anderson acceleration for fixed-point
      iterations", SIAM J. Numer. Anal. 49(4), 2011 (the secant candidate).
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
    m = chain.n_dofs
    t = as_float_array(target, "target", trailing=(3,))
    if t.ndim == 1:
        th = chain._scalars.zero if theta is None else chain.check_angles(theta)
        if th.ndim == 1:
            # one solve: the sweeps run on Python floats (numpy's fixed cost per call
            # would dominate a batch of one); the same arithmetic as the batch path
            return _ccd_single(chain, t, th, tol, max_iter, damping, max_step, accelerate,
                               restarts, prob)
    t, th, lead, C0 = _batch(chain, t, theta, frames=True)
    tf = t.reshape(-1, 3)
    n_solves = tf.shape[0]
    thf = th.reshape(n_solves, m)
    C0 = C0.reshape(n_solves, m + 1, 4, 4)
    if n_solves == 1:
        return _ccd_single(chain, tf[0], thf[0], tol, max_iter, damping, max_step, accelerate,
                           restarts, prob, lead, C0[0])
    far = hopeless(chain, tf, tol)
    sc = chain._scalars
    inert = sc.inert
    lo, hi = chain.lower, chain.upper
    fulla, mode = sc.full_array, _limit_mode(sc.full_array)
    limits = (sc.lower, sc.upper, sc.full)
    err = np.zeros(n_solves)
    iters = np.zeros(n_solves, dtype=np.int64)
    used = np.zeros(n_solves, dtype=np.int64)
    age = np.zeros(n_solves, dtype=np.int64)           # sweeps of the current attempt
    ring = np.zeros((n_solves, WINDOW))                # its last WINDOW errors
    best_err = np.full(n_solves, np.inf)
    best_th = thf.copy()
    # Anderson's memory per solve: columns available, the last sweep's pose and change,
    # its difference columns
    n_aa = np.zeros(n_solves, dtype=np.int64)
    g_aa, f_aa, dg_aa, df_aa = (np.zeros((n_solves, m)) for _ in range(4))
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
                     & slow(ea, ring[idx, a % WINDOW], tol, _horizon(max_iter - sweep)))
            if stall.any():
                # stalled solves: keep their best pose, restart from the next start
                s = np.flatnonzero(stall)
                g = idx[s]
                better = ea[s] < best_err[g] * _BETTER      # (ea[s] > tol: stalled)
                best_err[g[better]] = ea[s][better]
                best_th[g[better]] = sub[s][better]
                keep = sub[s][:, inert]
                sub = sub.copy()
                used[g] += 1
                sub[s] = start_poses(lo, hi, used[g])
                sub[s[:, None], inert] = keep   # DOFs that cannot move the effector stay
                if restarts >= 2:               # the last restart resumes the best pose
                    last = used[g] == restarts
                    sub[s[last]] = best_th[g[last]]
                age[g] = 0
                n_aa[g] = 0
                Cs = chain._frames(sub[s])
                C = C.copy()
                C[s] = Cs
                e[s] = chain._effector(Cs)
                ea[s] = _norm(e[s] - tt[s])
            a = age[idx]
            ring[idx, a % WINDOW] = ea
            age[idx] = a + 1
        better = (ea < best_err[idx] * _BETTER) | ~(ea > tol)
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
            # sweep's change, and Anderson's secant candidate (a zigzag across a
            # valley), and keep the best pose (the sweep's own included), all
            # candidates' frames in one call
            delta = np.mod(new - sub + np.pi, 2.0 * np.pi) - np.pi
            na = n_aa[idx]
            cand, ok, dg, df = _anderson(new, delta, g_aa[idx], f_aa[idx], dg_aa[idx],
                                         df_aa[idx], na)
            n_aa[idx] = np.minimum(na + 1, 2)
            g_aa[idx], f_aa[idx], dg_aa[idx], df_aa[idx] = new, delta, dg, df
            rows = np.empty((new.shape[0], len(_OMEGAS) + 2, m))       # (nb, 9, m)
            rows[:, 0] = new
            rows[:, 1:-1] = new[:, None, :] + _OMEGA_COL * delta[:, None, :]
            rows[:, -1] = cand
            rows[:, 1:] = _wrap_clip(rows[:, 1:], lo, hi, fulla, mode)
            rows[~ok, -1] = new[~ok]           # no candidate: a copy (a tie goes to row 0)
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
