"""Analytic 7-DOF arm (3 shoulder, 1 elbow, 3 wrist) with a swivel angle."""
from __future__ import annotations

import numpy as np

from animlib._validate import as_float_array
from animlib.rotation import _from_axis_angle_impl, _to_axis_angle_impl, _to_euler_impl

from ._kernels import _EPS, _dot, _frame, _norm, _perp_unit, _rotate_about, _unit
from ._skeleton import _SkeletonProblem, _is_skeleton, _result
from .chain import Ball, Chain, Hinge
from .result import IKResult

__all__ = ["arm7"]


def _arm7_candidates(chain, t, G, phi, pole, theta_prev):
    """Analytic arm for each swivel angle ``phi`` (..., K): angles (..., K, 7)."""
    o1, o2 = chain.offsets[1], chain.offsets[2]
    R0, R1, R2 = chain.rest
    h = chain.dof_axis[3]
    S = chain.offsets[0]
    D = _norm(t - S)                                              # (...)
    # elbow: |o1 + R1 Rh(θ) o2| = D  →  A cos θ + B sin θ = K
    o2p = o2 - _dot(o2, h) * h
    o2a = o2 - o2p
    A = _dot(o1, R1 @ o2p)
    B = _dot(o1, R1 @ np.cross(h, o2))
    C = _dot(o1, R1 @ o2a)
    K = 0.5 * (D ** 2 - _dot(o1, o1) - _dot(o2, o2)) - C
    r = np.hypot(A, B)
    base = np.arctan2(B, A)
    acos = np.arccos(np.clip(K / max(r, _EPS), -1.0, 1.0))
    lo, hi = chain.lower[3], chain.upper[3]
    cands = np.stack([base + acos, base - acos], axis=-1)
    cands = (cands + np.pi) % (2 * np.pi) - np.pi
    inside = (cands >= lo) & (cands <= hi)
    prev = theta_prev[..., 3]
    cost = np.abs(cands - prev[..., None]) + 10.0 * ~inside
    elbow = np.take_along_axis(cands, np.argmin(cost, axis=-1)[..., None], axis=-1)[..., 0]
    elbow = np.clip(elbow, lo, hi)
    # shoulder-frame vectors: upper arm v1, shoulder→wrist v2
    Rh = _from_axis_angle_impl(h, elbow)                           # (..., 3, 3)
    v1 = np.broadcast_to(o1, elbow.shape + (3,))
    v2 = o1 + np.einsum("ij,...jk,k->...i", R1, Rh, o2)
    a_loc = _unit(v2, o1)
    s_loc = _perp_unit(np.broadcast_to(R1 @ h, a_loc.shape), a_loc, None)
    e_loc = v1 - _dot(v1, a_loc)[..., None] * a_loc
    psi = np.arctan2(_dot(a_loc, np.cross(s_loc, e_loc)), _dot(s_loc, e_loc))
    psi = np.where(_norm(e_loc) > 1e-9, psi, 0.5 * np.pi)
    # world (base-frame) axis and the swivel reference from the pole
    d_w = _unit(t - S, np.einsum("ij,...j->...i", R0, a_loc))
    u_ref = _perp_unit(np.broadcast_to(pole, d_w.shape), d_w, None)
    d_k = d_w[..., None, :]
    ang = phi - psi[..., None]
    s_w = _rotate_about(np.broadcast_to(u_ref[..., None, :], phi.shape + (3,)), d_k, ang)
    F_loc = _frame(a_loc, s_loc, s_loc)[..., None, :, :]
    F_w = np.stack([np.broadcast_to(d_k, s_w.shape), s_w, np.cross(d_k, s_w)], axis=-1)
    Ws = F_w @ np.swapaxes(F_loc, -1, -2)                           # R0 Rs, (..., K, 3, 3)
    Rs = R0.T @ Ws
    sh = _to_euler_impl(Rs, "xyz")
    Ww_pre = Ws @ (R1 @ Rh)[..., None, :, :] @ R2
    if G is None:
        wr = np.broadcast_to(theta_prev[..., None, 4:7], phi.shape + (3,))
    else:
        wr = _to_euler_impl(np.swapaxes(Ww_pre, -1, -2) @ G[..., None, :, :], "xyz")
    el = np.broadcast_to(elbow[..., None, None], phi.shape + (1,))
    return np.concatenate([sh, el, wr], axis=-1)


def arm7(subject, target, *, target_rotation=None, swivel=0.0, pole=None, pose=None, end=None,
         root_transform=None, theta=None, joints=None, samples=360, tol=1e-6,
         rot_tol=1e-6) -> IKResult:
    """Analytic 7-DOF arm (3 shoulder, 1 elbow, 3 wrist) with a swivel angle.

    In the spirit of Tolani, Goswami & Badler (2000), "HAL": the elbow angle
    follows from the shoulder–wrist distance in closed form (two roots, the one in
    the elbow's range and nearest the previous pose is used); the elbow is then
    free to swing on a circle about the shoulder→wrist axis — the *swivel angle*
    φ, measured from the ``pole`` direction; the shoulder rotation follows from φ
    and the wrist rotation from the target rotation, both in closed form. The one
    remaining freedom is chosen:

    - ``swivel=<angle>``: by the user (radians; arrays broadcast);
    - ``swivel="limits"``: the feasible φ (all seven angles in range) nearest the
      pole; if none, the least violating;
    - ``swivel="min_change"``: the feasible φ with the smallest change of the seven
      angles from ``theta`` / the pose (the lecture's minimal change).

    The last two sample φ on ``samples`` angles — the numerical part of the
    lecture's "kombinace analytických a numerických metod". Angles outside the
    limits are finally clamped (the target may then be missed: ``converged`` says).

    Parameters
    ----------
    subject : Chain or Skeleton
        A 3-joint chain with joints ``(Ball, Hinge, Ball)`` (shoulder, elbow,
        wrist); the end effector is the wrist's origin plus ``end_offset``
        (a Chain's end_offset must be zero). With a skeleton: ``end`` is the wrist;
        ``joints`` may give the three specs by name (default: Ball, Hinge about
        the elbow's rest z axis, Ball).
    target : array_like, shape (..., 3)
        Wrist position (model/world frame for a skeleton, base frame for a Chain).
    target_rotation : array_like, shape (..., 4) or (..., 3, 3), optional
        Wrist rotation: quaternion (..., 4) with a skeleton, matrix (..., 3, 3)
        with a Chain. Default: keep the wrist's angles.
    swivel : float, array_like (...), "limits" or "min_change"
        The swivel angle φ (radians), or how to choose it (above).
    pole : array_like, shape (3,), optional
        Direction (base frame) the elbow points to at φ = 0; default −y (down).
    pose, end, root_transform, joints
        Skeleton only, as in :func:`ccd`; ``pose`` may carry frame axes (all
        frames in one call).
    theta : array_like, shape (..., 7), optional
        The previous angles (elbow root choice, ``"min_change"``, wrist without a
        target rotation); default from ``pose``, or zero.
    samples : int
        Number of swivel angles sampled by ``"limits"`` and ``"min_change"``.
    tol, rot_tol : float
        Thresholds of ``converged`` on the position and rotation errors.

    Returns
    -------
    IKResult
        ``angles`` (..., 7) ordered shoulder x, y, z, elbow, wrist x, y, z,
        ``positions`` (..., 4, 3), ``error``, ``rotation_error`` (where a target
        rotation was given), ``swivel`` (...) the φ used, ``iterations`` 0 and
        ``history`` (2, ...) the error before and after.

    See Also
    --------
    two_bone : the analytic limb without a wrist rotation.
    dls : the numerical solver for position and rotation targets.
    """
    prob = None
    if _is_skeleton(subject):
        if joints is None:
            names = [subject.names[j] for j in subject.chain(end)[-3:]]
            joints = {names[0]: Ball(), names[1]: Hinge((0, 0, 1)), names[2]: Ball()}
        prob = _SkeletonProblem(subject, pose, end, None, joints, None, root_transform, n=3)
        chain = prob.chain
        t = prob.target(target)
        G = None if target_rotation is None else prob.target_rotation(target_rotation)
        theta = prob.theta0 if theta is None else chain.check_angles(theta)
    elif isinstance(subject, Chain):
        chain = subject
        t = as_float_array(target, "target", trailing=(3,))
        G = None if target_rotation is None else as_float_array(
            target_rotation, "target_rotation", trailing=(3, 3))
    else:
        raise ValueError(f"chain: expected a Chain or a Skeleton, got {type(subject).__name__}")
    kinds = [type(j) for j in chain.joints]
    if kinds != [Ball, Hinge, Ball] or np.any(chain.end_offset != 0):
        raise ValueError("chain: arm7 needs joints (Ball, Hinge, Ball) and no end_offset, "
                         f"got {[k.__name__ for k in kinds]}")
    pole = np.array([0.0, -1.0, 0.0]) if pole is None else as_float_array(pole, "pole",
                                                                          trailing=(3,))
    lead = t.shape[:-1] if G is None else np.broadcast_shapes(t.shape[:-1], G.shape[:-2])
    if not isinstance(swivel, str):
        swivel = as_float_array(swivel, "swivel")
        lead = np.broadcast_shapes(lead, swivel.shape)
    th0 = chain.zero() if theta is None else chain.check_angles(theta)
    lead = np.broadcast_shapes(lead, th0.shape[:-1])
    t = np.broadcast_to(t, lead + (3,))
    if G is not None:
        G = np.broadcast_to(G, lead + (3, 3))
    th_prev = np.broadcast_to(th0, lead + (7,))
    if isinstance(swivel, str):
        if swivel not in ("limits", "min_change"):
            raise ValueError(f"swivel: expected an angle, 'limits' or 'min_change', got {swivel!r}")
        if not (isinstance(samples, (int, np.integer)) and samples >= 4):
            raise ValueError(f"samples: expected an integer >= 4, got {samples!r}")
        phis = np.linspace(-np.pi, np.pi, samples, endpoint=False)
        phi = np.broadcast_to(phis, lead + (samples,))
        cand = _arm7_candidates(chain, t, G, phi, pole, th_prev)
        viol = (np.maximum(chain.lower - cand, 0) + np.maximum(cand - chain.upper, 0)).sum(-1)
        if swivel == "limits":
            pref = np.abs((phi + np.pi) % (2 * np.pi) - np.pi)
        else:
            dth = (cand - th_prev[..., None, :] + np.pi) % (2 * np.pi) - np.pi
            pref = np.abs(dth).sum(-1)
        cost = np.where(viol > 1e-12, 1e6 + viol, pref)
        best = np.argmin(cost, axis=-1)
        phi_sel = np.take_along_axis(phi, best[..., None], axis=-1)[..., 0]
    else:
        phi_sel = np.broadcast_to(swivel, lead)
    th = _arm7_candidates(chain, t, G, phi_sel[..., None], pole, th_prev)[..., 0, :]
    th = np.clip(th, chain.lower, chain.upper)
    rot_err = None
    f = chain.forward(th)
    if G is not None:
        rot_err = _to_axis_angle_impl(np.swapaxes(f["effector_rotation"], -1, -2) @ G)[1]
    hist = [_norm(chain._effector(chain._frames(th_prev)) - t), _norm(f["effector"] - t)]
    return _result(chain, th, t, np.zeros(lead, dtype=np.int64), hist, tol, prob, rot_err,
                   rot_tol, f, swivel=np.array(phi_sel))
