"""Jacobian damped least squares (Levenberg–Marquardt steps) with joint limits."""
from __future__ import annotations

import math

import numpy as np

from animlib._validate import as_float_array
from animlib.rotation import _to_rotation_vector_impl

from ._kernels import _cross, _dot, _norm
from ._restart import RESTARTS, WINDOW, _check_restarts, hopeless, slow, start_poses
from ._skeleton import _batch, _check_iter, _positions, _result, _setup
from .result import IKResult

__all__ = ["dls"]


def dls(subject, target, *, target_rotation=None, pose=None, end=None, start=None, joints=None,
        end_offset=None, root_transform=None, theta=None, tol=1e-4, rot_tol=1e-3,
        max_iter=200, damping=0.1, rest_weight=0.0, rotation_weight=1.0,
        max_error=None, restarts=RESTARTS) -> IKResult:
    """Jacobian damped least squares (Levenberg–Marquardt steps) with joint limits.

    Each iteration takes the step ``Δθ`` that minimises the lecture's objective,
    the end-effector error plus the change from the previous pose::

        |J Δθ − e|² + λ² |Δθ|²   ⇒   Δθ = Jᵀ (J Jᵀ + λ² I)⁻¹ e

    (Wampler 1986; Buss 2004), plus, with ``rest_weight`` μ > 0, a step in the
    (damped) null space of ``J`` towards the start angles θ₀, so redundant chains
    stay near the previous pose: ``Δθ += μ (I − J⁺J)(θ₀ − θ)``. λ adapts as in
    Levenberg–Marquardt: a step is kept only if it lowers the error (then λ halves,
    down to ``damping``), otherwise λ grows fourfold and the step is retried.

    Joint limits: a step that drives a DOF through a limit stops that DOF at the
    limit and solves again without its column, the other DOFs taking up its part
    of the error (the *clamping loop* of Baerlocher & Boulic 2004); the angles are
    then clamped into their limits, so every pose lies within them, exactly.

    Stalls: a solve that, at the rate of its last 6 steps, would not reach ``tol``
    within 60 more (or whose λ has grown to 10⁸: no step lowers the error) sits in
    a local minimum — a folded chain is the typical one — and restarts from the
    next of a fixed sequence of start poses spread over the limits, up to
    ``restarts`` times; the last restart resumes the best pose seen and runs to
    ``max_iter``; the best pose seen is returned (:mod:`animlib.ik._restart`). A
    target farther than the chain's reach is not restarted.

    Parameters
    ----------
    subject, target, pose, end, start, joints, end_offset, root_transform, theta
        As in :func:`ccd`.
    target_rotation : array_like, shape (..., 4) or (..., 3, 3), optional
        Also reach this rotation of the end joint: a quaternion ``(..., 4)`` with a
        skeleton (model/world frame), a matrix ``(..., 3, 3)`` with a Chain (base frame).
    tol, rot_tol : float
        Convergence thresholds on the position error and the rotation angle error.
    max_iter : int
        Maximum number of steps.
    damping : float
        λ, in length units (larger = steadier but slower).
    rest_weight : float in [0, 1]
        μ, the pull towards the start angles in the null space.
    rotation_weight : float
        Length that one radian of rotation error counts as.
    max_error : float, optional
        Clamp the error vector to this length per step (Buss's clamping); default
        half the chain's reach.
    restarts : int
        Largest number of restarts per solve after a stall (default 12; 0: none).
        ``max_iter`` caps the steps of all attempts together.

    Returns
    -------
    IKResult
        As :func:`ccd`'s (``iterations`` counts the steps of all attempts,
        ``restarts`` the restarts per solve, ``converged`` is ``error <= tol`` and,
        with a rotation, ``rotation_error <= rot_tol``); ``rotation_error`` (...) is
        set where a ``target_rotation`` was given. A single position target (no
        ``rest_weight``) runs the same arithmetic on Python floats.

    See Also
    --------
    ccd : cyclic coordinate descent (one angle per step).
    fabrik : positions first, with cone limits.
    arm7 : the analytic 7-DOF arm (position and rotation).

    References
    ----------
    - C. W. Wampler, "Manipulator inverse kinematic solutions based on vector
      formulations and damped least-squares methods", IEEE Trans. Systems, Man and
      Cybernetics 16(1), 1986.
    - S. R. Buss, "Introduction to inverse kinematics with Jacobian transpose,
      pseudoinverse and damped least squares methods", UCSD notes, 2004; S. R. Buss,
      J.-S. Kim, "Selectively damped least squares for inverse kinematics", Journal
      of Graphics Tools 10(3), 2005 (the error clamping).
    - P. Baerlocher, R. Boulic, "An inverse kinematics architecture enforcing an
      arbitrary number of strict priority levels", The Visual Computer 20(6), 2004
      (the clamping loop for joint limits).
    - P. Beeson, B. Ames, "TRAC-IK", IEEE-RAS Humanoids 2015 (restarts on a stall).
    """
    chain, theta, prob = _setup(subject, pose, end, start, joints, end_offset, root_transform,
                                theta)
    if prob is not None:
        target = prob.target(target)
        if target_rotation is not None:
            target_rotation = prob.target_rotation(target_rotation)
    _check_iter(max_iter, tol)
    if not damping > 0:
        raise ValueError(f"damping: expected a positive value, got {damping!r}")
    if not 0 <= rest_weight <= 1:
        raise ValueError(f"rest_weight: expected a value in [0, 1], got {rest_weight!r}")
    restarts = _check_restarts(restarts)
    t, th, lead, C0 = _batch(chain, target, theta, frames=True)
    m = chain.n_dofs
    tf = t.reshape(-1, 3)
    n = tf.shape[0]
    th = th.reshape(n, m)
    th0 = th.copy()
    G = None
    if target_rotation is not None:
        G = as_float_array(target_rotation, "target_rotation", trailing=(3, 3))
        G = np.broadcast_to(G, lead + (3, 3)).reshape(n, 3, 3)
    clamp = 0.5 * max(chain.reach, 1e-9) if max_error is None else float(max_error)
    rows = 3 if G is None else 6
    kick = 0.05 * np.where(np.arange(m) % 2 == 0, 1.0, -1.0)
    far = hopeless(chain, tf, tol)
    if n == 1 and G is None and rest_weight == 0:
        # one position target: the steps run on Python floats (numpy's fixed cost per
        # call would dominate a batch of one); the same arithmetic as the batch path
        th1, C1, it1, hist1, used1 = _dls_one(chain, th[0], tf[0], tol, max_iter, damping,
                                              clamp, restarts, bool(far[0]), kick.tolist(),
                                              C0.reshape(m + 1, 4, 4))
        th2 = np.clip(th1, chain.lower, chain.upper)    # (a no-op: every pose is within)
        f = None if not np.array_equal(th1, th2) else \
            {k: v.reshape(lead + v.shape[1:]) for k, v in _positions(chain, C1[None]).items()}
        res = _result(chain, th2.reshape(lead + (m,)), t, np.reshape(it1, lead),
                      hist1.reshape((-1,) + lead), tol, prob, f=f)
        res.restarts = np.reshape(used1, lead)
        return res
    lam = np.full(n, float(damping))
    iters = np.zeros(n, dtype=np.int64)
    used = np.zeros(n, dtype=np.int64)
    age = np.zeros(n, dtype=np.int64)
    ring = np.zeros((n, WINDOW))
    hist = []

    eye = np.eye(rows)
    H_end_rot = chain._H_end[:3, :3]
    lo, hi = chain.lower, chain.upper
    full = (hi - lo) >= 2.0 * np.pi - 1e-12              # as _limit_angles
    rw2 = rotation_weight ** 2

    def evaluate(angles, tt, GG):
        C = chain._frames(angles)
        eff = chain._effector(C)
        de = tt - eff
        w = None if GG is None else _to_rotation_vector_impl(
            GG @ np.swapaxes(C[..., -1, :3, :3] @ H_end_rot, -1, -2))
        cost = _dot(de, de) + (0.0 if w is None else rw2 * _dot(w, w))
        return C, eff, de, w, cost

    def solve(Jt, e, lam2):
        # Δθ = Jᵀ (J Jᵀ + λ² I)⁻¹ e, with Jᵀ as (n, m, rows)
        A = np.swapaxes(Jt, -1, -2) @ Jt + lam2[:, None, None] * eye
        y = np.linalg.solve(A, e[..., None])
        return (Jt @ y)[..., 0]

    C, eff, de, w, cost = evaluate(th, tf, G)
    best_cost, best_th = cost.copy(), th.copy()
    rot_err = None
    for it in range(max_iter + 1):
        if restarts:
            meas = np.sqrt(cost)
            act = _norm(de) > tol
            if G is not None:
                act = act | (_norm(w) > rot_tol)
            stall = (act & (used < restarts) & ~far
                     & (((age >= WINDOW) & slow(meas, ring[np.arange(n), age % WINDOW], tol))
                        | (lam >= 1e8)))
            if stall.any():
                # stalled solves restart from the next start pose (the best is kept)
                s = np.flatnonzero(stall)
                th = th.copy()
                used[s] += 1
                th[s] = start_poses(lo, hi, used[s])
                if restarts >= 2:               # the last restart resumes the best pose
                    last = s[used[s] == restarts]
                    th[last] = best_th[last]
                age[s] = 0
                lam[s] = damping
                Cs, effs, des, ws, costs = evaluate(th[s], tf[s], None if G is None else G[s])
                C, eff, de, cost = C.copy(), eff.copy(), de.copy(), cost.copy()
                C[s], eff[s], de[s], cost[s] = Cs, effs, des, costs
                if G is not None:
                    w = w.copy()
                    w[s] = ws
                meas = np.sqrt(cost)
            ring[np.arange(n), age % WINDOW] = meas
            age += 1
        better = cost < best_cost
        if better.any():
            best_cost = np.where(better, cost, best_cost)
            best_th = np.where(better[:, None], th, best_th)
        err = _norm(de)
        hist.append(err)
        active = err > tol
        if G is not None:
            rot_err = _norm(w)
            active = active | (rot_err > rot_tol)
        if it == max_iter or not active.any():
            break
        iters = iters + active
        piv, axs = chain._pivots_axes(C)
        # Jᵀ: row k is a_k × (effector − pivot_k), (n, m, 3)
        Jt = _cross(axs, eff[:, None, :] - piv)
        # Buss's clamp of the error vector to length `clamp`
        e = de * np.minimum(clamp / np.maximum(err, 1e-300), 1.0)[:, None]
        if G is not None:
            Jt = np.concatenate([Jt, rotation_weight * axs], axis=-1)
            e = np.concatenate([e, rotation_weight * w], axis=-1)
        lam2 = lam ** 2
        step = solve(Jt, e, lam2)
        # clamping loop (Baerlocher & Boulic 2004): a DOF the step drives through a
        # limit stops at it and leaves the Jacobian; the others take up its error
        x = th + step
        over = ~full & ((x < lo) | (x > hi))
        if over.any():
            d = np.where(over, np.clip(x, lo, hi) - th, 0.0)
            e = e - np.einsum("nmr,nm->nr", Jt, d)
            step = np.where(over, d, solve(Jt * ~over[..., None], e, lam2))
        if rest_weight > 0:
            # secondary task in the exact null space of J: back towards θ₀
            J = np.swapaxes(Jt, -1, -2)
            v = rest_weight * (damping / lam)[:, None] * (th0 - th)
            Jp = np.linalg.pinv(J, rcond=1e-6)
            step = step + v - np.einsum("nir,nr->ni", Jp, np.einsum("nri,ni->nr", J, v))
        # a singular pose with the error along the null direction (e.g. a straight
        # chain and the target behind it): no first-order step exists; try a nudge
        stalled = _norm(step) < 1e-12 * np.maximum(_norm(e), 1e-300)
        step = np.where(stalled[:, None], kick, step)
        x = th + step
        cand = np.where(full, lo + np.mod(x - lo, 2.0 * np.pi), np.clip(x, lo, hi))
        C2, eff2, de2, w2, cost2 = evaluate(cand, tf, G)
        # Levenberg–Marquardt acceptance: keep a step only if it lowers the error
        accept = active & (cost2 < cost)
        th = np.where(accept[:, None], cand, th)
        C = np.where(accept[:, None, None, None], C2, C)
        eff = np.where(accept[:, None], eff2, eff)
        de = np.where(accept[:, None], de2, de)
        if G is not None:
            w = np.where(accept[:, None], w2, w)
        cost = np.where(accept, cost2, cost)
        lam = np.where(accept, np.maximum(0.5 * lam, damping), np.minimum(4.0 * lam, 1e8))
    # the returned pose is the best seen; its errors end the history
    th = np.clip(best_th, lo, hi)
    f = chain.forward(th)
    err = _norm(f["effector"] - tf)
    hist[-1] = err
    rot_err = None
    if G is not None:
        R = f["effector_rotation"]
        rot_err = _norm(_to_rotation_vector_impl(G @ np.swapaxes(R, -1, -2))).reshape(lead)
    hist = [h.reshape(lead) for h in hist]
    res = _result(chain, th.reshape(lead + (m,)), t, iters.reshape(lead), hist, tol, prob,
                  rot_err, rot_tol, f={k: v.reshape(lead + v.shape[1:]) for k, v in f.items()})
    res.restarts = used.reshape(lead)
    return res


def _solve3(a00, a01, a02, a11, a12, a22, b0, b1, b2):
    """Solve the symmetric 3 × 3 system ``A y = b`` on Python floats (adjugate / det)."""
    c00 = a11 * a22 - a12 * a12
    c01 = a02 * a12 - a01 * a22
    c02 = a01 * a12 - a02 * a11
    c11 = a00 * a22 - a02 * a02
    c12 = a01 * a02 - a00 * a12
    c22 = a00 * a11 - a01 * a01
    det = a00 * c00 + a01 * c01 + a02 * c02
    return ((c00 * b0 + c01 * b1 + c02 * b2) / det, (c01 * b0 + c11 * b1 + c12 * b2) / det,
            (c02 * b0 + c12 * b1 + c22 * b2) / det)


def _dls_step(J, e, lam2, free):
    """``Δθ = Jᵀ (J Jᵀ + λ² I)⁻¹ e`` over the DOFs with ``free[k]``; J as m rows (x, y, z)."""
    a00 = a01 = a02 = a11 = a12 = a22 = 0.0
    for (jx, jy, jz), f in zip(J, free, strict=True):
        if f:
            a00 += jx * jx
            a01 += jx * jy
            a02 += jx * jz
            a11 += jy * jy
            a12 += jy * jz
            a22 += jz * jz
    y0, y1, y2 = _solve3(a00 + lam2, a01, a02, a11 + lam2, a12, a22 + lam2, *e)
    return [jx * y0 + jy * y1 + jz * y2 if f else 0.0 for (jx, jy, jz), f in
            zip(J, free, strict=True)]


def _dls_one(chain, th, t, tol, max_iter, damping, clamp, restarts, far, kick, C0):
    """:func:`dls` for one position target on Python floats (numpy only for the FK):
    the batch path's arithmetic, from angles ``th`` with frames ``C0``. Returns the best
    angles (m,) and their frames, iterations, history, restarts."""
    sc = chain._scalars
    lo, hi, full = sc.lower, sc.upper, sc.full
    two_pi = 2.0 * np.pi
    m = len(lo)
    tx, ty, tz = t.tolist()
    H = chain._H_end[:, 3]

    def evaluate(angles, C=None):
        if C is None:
            C = chain._frames(np.array(angles))
        ex, ey, ez = (C[-1, :3, :] @ H).tolist()
        dx, dy, dz = tx - ex, ty - ey, tz - ez
        return C, (ex, ey, ez), (dx, dy, dz), dx * dx + dy * dy + dz * dz

    th = th.tolist()
    C, eff, de, cost = evaluate(th, C0)
    best_cost, best_th, best_C = cost, th, C
    lam = float(damping)
    it = used = 0
    recent, hist = [], []
    for k_it in range(max_iter + 1):
        err = math.sqrt(cost)
        if restarts:
            if (err > tol and used < restarts and not far
                    and ((len(recent) >= WINDOW and slow(err, recent[-WINDOW], tol))
                         or lam >= 1e8)):
                used += 1
                th = (start_poses(chain.lower, chain.upper, used).tolist()
                      if used < restarts or restarts < 2 else best_th)
                lam, recent = float(damping), []
                C, eff, de, cost = evaluate(th)
                err = math.sqrt(cost)
            recent.append(err)
        if cost < best_cost:
            best_cost, best_th, best_C = cost, th, C
        hist.append(err)
        if k_it == max_iter or not err > tol:
            break
        it += 1
        piv, axs = chain._pivots_axes(C)
        ex, ey, ez = eff
        J = [(ay * (ez - pz) - az * (ey - py), az * (ex - px) - ax * (ez - pz),
              ax * (ey - py) - ay * (ex - px))
             for (px, py, pz), (ax, ay, az) in zip(piv.tolist(), axs.tolist(), strict=True)]
        sc = min(clamp / max(err, 1e-300), 1.0)
        e = [de[0] * sc, de[1] * sc, de[2] * sc]
        lam2 = lam * lam
        step = _dls_step(J, e, lam2, [True] * m)
        x = [a + b for a, b in zip(th, step, strict=True)]
        over = [not full[k] and (x[k] < lo[k] or x[k] > hi[k]) for k in range(m)]
        if any(over):
            # the clamping loop of the batch path
            d = [min(max(x[k], lo[k]), hi[k]) - th[k] if over[k] else 0.0 for k in range(m)]
            for k in range(m):
                if over[k]:
                    e = [e[0] - J[k][0] * d[k], e[1] - J[k][1] * d[k], e[2] - J[k][2] * d[k]]
            free = [not o for o in over]
            s2 = _dls_step(J, e, lam2, free)
            step = [d[k] if over[k] else s2[k] for k in range(m)]
        if (math.sqrt(sum(v * v for v in step))
                < 1e-12 * max(math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]), 1e-300)):
            step = kick
        cand = []
        for k in range(m):
            v = th[k] + step[k]
            cand.append(lo[k] + (v - lo[k]) % two_pi if full[k] else min(max(v, lo[k]), hi[k]))
        C2, eff2, de2, cost2 = evaluate(cand)
        if cost2 < cost:                  # Levenberg–Marquardt acceptance
            th, C, eff, de, cost = cand, C2, eff2, de2, cost2
            lam = max(0.5 * lam, damping)
        else:
            lam = min(4.0 * lam, 1e8)
    hist[-1] = math.sqrt(best_cost)
    return np.array(best_th), best_C, it, np.array(hist), used
