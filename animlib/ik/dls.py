"""Jacobian damped least squares (Levenberg–Marquardt steps) with joint limits."""
from __future__ import annotations

import numpy as np

from animlib._validate import as_float_array
from animlib.rotation import _to_rotation_vector_impl

from ._kernels import _LEVI_CIVITA, _dot, _norm
from ._skeleton import _batch, _check_iter, _result, _setup
from .result import IKResult

__all__ = ["dls"]


def dls(subject, target, *, target_rotation=None, pose=None, end=None, start=None, joints=None,
        end_offset=None, root_transform=None, theta=None, tol=1e-4, rot_tol=1e-3,
        max_iter=200, damping=0.1, rest_weight=0.0, rotation_weight=1.0,
        max_error=None) -> IKResult:
    """Jacobian damped least squares (Levenberg–Marquardt steps) with joint limits.

    Each iteration takes the step ``Δθ`` that minimises the lecture's objective,
    the end-effector error plus the change from the previous pose::

        |J Δθ − e|² + λ² |Δθ|²   ⇒   Δθ = Jᵀ (J Jᵀ + λ² I)⁻¹ e

    (Wampler 1986; Buss 2004), plus, with ``rest_weight`` μ > 0, a step in the
    (damped) null space of ``J`` towards the start angles θ₀, so redundant chains
    stay near the previous pose: ``Δθ += μ (I − J⁺J)(θ₀ − θ)``. After each step the
    angles are clamped into their limits.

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

    Returns
    -------
    IKResult
        As :func:`ccd`'s; ``rotation_error`` (...) is set where a
        ``target_rotation`` was given.

    See Also
    --------
    ccd : cyclic coordinate descent (one angle per step).
    fabrik : positions first, with cone limits.
    arm7 : the analytic 7-DOF arm (position and rotation).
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
    t, th, lead = _batch(chain, target, theta)
    th0 = th.copy()
    G = None
    if target_rotation is not None:
        G = as_float_array(target_rotation, "target_rotation", trailing=(3, 3))
        G = np.broadcast_to(G, lead + (3, 3))
    clamp = 0.5 * max(chain.reach, 1e-9) if max_error is None else float(max_error)
    rows = 3 if G is None else 6
    lam = np.full(lead, float(damping))
    kick = 0.05 * np.where(np.arange(chain.n_dofs) % 2 == 0, 1.0, -1.0)
    iters = np.zeros(lead, dtype=np.int64)
    hist = []

    eye = np.eye(rows)
    H_end_rot = chain._H_end[:3, :3]
    lo, hi = chain.lower, chain.upper
    full = (hi - lo) >= 2.0 * np.pi - 1e-12              # as _limit_angles

    def evaluate(angles):
        C = chain._frames(angles)
        eff = chain._effector(C)
        de = t - eff
        w = None if G is None else _to_rotation_vector_impl(
            G @ np.swapaxes(C[..., -1, :3, :3] @ H_end_rot, -1, -2))
        cost = _dot(de, de) + (0.0 if w is None else rotation_weight ** 2 * _dot(w, w))
        return C, eff, de, w, cost

    C, eff, de, w, cost = evaluate(th)
    rot_err = None
    for it in range(max_iter + 1):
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
        # Jᵀ rows: a_k × (effector − pivot_k), (..., 3, m)
        J = np.einsum("...kj,ijl,...kl->...ik", axs, _LEVI_CIVITA, eff[..., None, :] - piv)
        # Buss's clamp of the error vector to length `clamp`
        e = de * np.minimum(clamp / np.maximum(err, 1e-300), 1.0)[..., None]
        if G is not None:
            J = np.concatenate([J, rotation_weight * np.swapaxes(axs, -1, -2)], axis=-2)
            e = np.concatenate([e, rotation_weight * w], axis=-1)
        # J is (..., rows, m)
        A = J @ np.swapaxes(J, -1, -2) + (lam ** 2)[..., None, None] * eye
        y = np.linalg.solve(A, e[..., None])[..., 0]
        step = np.einsum("...ri,...r->...i", J, y)
        if rest_weight > 0:
            # secondary task in the exact null space of J: back towards θ₀
            v = rest_weight * (damping / lam)[..., None] * (th0 - th)
            Jp = np.linalg.pinv(J, rcond=1e-6)
            step = step + v - np.einsum("...ir,...r->...i", Jp,
                                        np.einsum("...ri,...i->...r", J, v))
        # a singular pose with the error along the null direction (e.g. a straight
        # chain and the target behind it): no first-order step exists; try a nudge
        stalled = _norm(step) < 1e-12 * np.maximum(_norm(e), 1e-300)
        step = np.where(stalled[..., None], kick, step)
        x = th + step
        cand = np.where(full, lo + np.mod(x - lo, 2.0 * np.pi), np.clip(x, lo, hi))
        C2, eff2, de2, w2, cost2 = evaluate(cand)
        # Levenberg–Marquardt acceptance: keep a step only if it lowers the error
        accept = active & (cost2 < cost)
        if accept.ndim == 0:                    # one solve: no masking needed
            if accept:
                th, C, eff, de, w, cost = cand, C2, eff2, de2, w2, cost2
                lam = np.maximum(0.5 * lam, damping)
            else:
                lam = np.minimum(4.0 * lam, 1e8)
            continue
        th = np.where(accept[..., None], cand, th)
        C = np.where(accept[..., None, None, None], C2, C)
        eff = np.where(accept[..., None], eff2, eff)
        de = np.where(accept[..., None], de2, de)
        if G is not None:
            w = np.where(accept[..., None], w2, w)
        cost = np.where(accept, cost2, cost)
        lam = np.where(accept, np.maximum(0.5 * lam, damping), np.minimum(4.0 * lam, 1e8))
    return _result(chain, th, t, iters, hist, tol, prob, rot_err, rot_tol)
