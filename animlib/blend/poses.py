"""Pose blending: blend weights, two- and N-way pose blends, joint masks.

Everything works on local SQT poses (:class:`animlib.skeleton.Pose`),
vectorised over leading (frame or character) axes: :func:`lerp_pose` (two
poses, LERP on scale and translation, NLERP or SLERP on rotations, optionally
per joint), :func:`blend_poses` (N poses with weights, the rotations by a
normalised weighted sum on one hemisphere), :func:`joint_mask` and
:func:`masked` (partial blending: upper body from one clip, legs from another),
and :func:`normalize_blend_weights` (convex weights over the blended inputs).

Quaternions are ``(w, x, y, z)``, Hamilton product. Blends take the shortest
path (q ≡ −q) unless ``shortest=False``. Weights are validated: finite,
non-negative, and (where the function says so) normalised to sum to 1; a set
of weights summing to 0 is a ``ValueError``.
"""
from __future__ import annotations

import numpy as np

from animlib import quaternion as quat
from animlib._validate import as_float_array, check_finite, first_bad_index
from animlib.skeleton import Pose, Skeleton

__all__ = ["normalize_blend_weights", "lerp_pose", "blend_poses", "joint_mask", "masked"]

ROTATION_METHODS = ("nlerp", "slerp")


def _check_weights(w: np.ndarray, name: str) -> None:
    check_finite(w, name)
    if np.any(w < 0):
        idx = first_bad_index(w < 0)
        raise ValueError(f"{name}: negative weight {float(w[idx])!r} at index {list(idx)}; "
                         "blend weights must be >= 0")


def normalize_blend_weights(weights, *, name: str = "weights", axis: int = 0) -> np.ndarray:
    """Check blend weights and scale them to sum to 1 along ``axis``.

    Parameters
    ----------
    weights : array_like
        Finite, non-negative weights.
    name : str
        Argument name for error messages.
    axis : int
        The axis over which they are normalised (the inputs being blended).

    Returns
    -------
    ndarray
        Float weights summing to 1 along ``axis``.

    Raises
    ------
    ValueError
        On a non-finite or negative weight, or a set of weights summing to 0
        (the message names the first such set by its index).

    See Also
    --------
    blend_poses : uses it on its weights.
    animlib.skinning.normalize_weights : per-vertex skinning weights (a different normalisation).
    """
    w = as_float_array(weights, name, finite=False)
    if w.ndim == 0:
        raise ValueError(f"{name}: expected at least one axis of weights, got a scalar")
    _check_weights(w, name)
    s = w.sum(axis=axis, keepdims=True)
    if np.any(s <= 0):
        bad = np.squeeze(s <= 0, axis=axis)
        where = list(first_bad_index(np.atleast_1d(bad))) if bad.ndim else []
        raise ValueError(f"{name}: weights sum to 0 at index {where}; at least one input "
                         "needs a positive weight")
    return w / s


def _is_per_joint(w: np.ndarray, n_joints: int, lead: tuple) -> bool:
    """A weight array is per joint when it has one more axis than the poses'
    leading shape and that last axis has length J."""
    return w.ndim >= 1 and w.shape[-1] == n_joints and w.ndim == len(lead) + 1


def _as_pose(p, name: str) -> Pose:
    if not isinstance(p, Pose):
        raise ValueError(f"{name}: expected a Pose, got {type(p).__name__}")
    return p


# =========================================================================== 1. pose blending

def _exact_ends(out, a, b, t):
    """Return ``a`` exactly where t == 0 and ``b`` exactly where t == 1."""
    out = np.where(t == 0.0, a, out)
    return np.where(t == 1.0, b, out)


def lerp_pose(a: Pose, b: Pose, t, *, method: str = "nlerp", shortest: bool = True) -> Pose:
    """LERP of two local SQT poses: ``(1 − t) a + t b`` per joint.

    Scale and translation are interpolated linearly; rotations by NLERP
    (default, cheap; what game runtimes do) or SLERP (constant angular speed),
    on one hemisphere when ``shortest``.

    Parameters
    ----------
    a, b : Pose
        Poses with the same number of joints ``J``; leading axes broadcast.
    t : array_like, shape (...) or (..., J)
        Blend parameter, ``0`` gives ``a`` and ``1`` gives ``b`` exactly. A
        trailing joint axis makes it per joint (a mask times a weight). Values
        outside ``[0, 1]`` are rejected.
    method : {"nlerp", "slerp"}
    shortest : bool
        Use ``−q_b`` where ``dot(q_a, q_b) < 0`` (default).

    Returns
    -------
    Pose
        With the broadcast leading shape.

    Raises
    ------
    ValueError
        On a non-finite ``t`` or one outside ``[0, 1]``, different joint
        counts, or an unknown ``method``.

    See Also
    --------
    blend_poses : N inputs with weights.
    masked : per-joint weights from a mask.
    animlib.quaternion.slerp, animlib.quaternion.nlerp
    """
    a, b = _as_pose(a, "a"), _as_pose(b, "b")
    if a.n_joints != b.n_joints:
        raise ValueError(f"b: {b.n_joints} joints, but a has {a.n_joints}")
    if method not in ROTATION_METHODS:
        raise ValueError(f"method: {method!r} is not one of {ROTATION_METHODS}")
    t = as_float_array(t, "t")
    if np.any((t < 0) | (t > 1)):
        idx = first_bad_index(np.atleast_1d((t < 0) | (t > 1)))
        bad = float(np.atleast_1d(t)[idx])
        raise ValueError(f"t: blend parameter {bad!r} at index {list(idx)} is outside [0, 1]")
    lead_ab = np.broadcast_shapes(a.shape, b.shape)
    tj = t if _is_per_joint(t, a.n_joints, lead_ab) else t[..., None]
    t1 = tj[..., None]
    s = _exact_ends(a.scale + t1 * (b.scale - a.scale), a.scale, b.scale, t1)
    tr = _exact_ends(a.translation + t1 * (b.translation - a.translation), a.translation,
                     b.translation, t1)
    fn = quat.nlerp if method == "nlerp" else quat.slerp
    qa, qb = np.broadcast_arrays(a.rotation, b.rotation)
    lead = np.broadcast_shapes(qa.shape[:-1], tj.shape)
    qa, qb = np.broadcast_to(qa, lead + (4,)), np.broadcast_to(qb, lead + (4,))
    q = fn(qa, qb, np.broadcast_to(tj, lead), shortest=shortest)
    if shortest:
        qb = np.where((np.einsum("...i,...i->...", qa, qb) < 0)[..., None], -qb, qb)
    q = _exact_ends(q, qa, qb, t1)
    return Pose(s, q, tr)


def _stack(poses, name: str) -> Pose:
    if isinstance(poses, Pose):
        if not poses.shape:
            raise ValueError(f"{name}: a stacked Pose needs a leading axis of inputs")
        return poses
    poses = list(poses)
    if not poses:
        raise ValueError(f"{name}: need at least one pose")
    for i, p in enumerate(poses):
        _as_pose(p, f"{name}[{i}]")
        if p.n_joints != poses[0].n_joints:
            raise ValueError(f"{name}[{i}]: {p.n_joints} joints, but {name}[0] has "
                             f"{poses[0].n_joints}")
    lead = np.broadcast_shapes(*[p.shape for p in poses])
    J = poses[0].n_joints
    return Pose(np.stack([np.broadcast_to(p.scale, lead + (J, 3)) for p in poses]),
                np.stack([np.broadcast_to(p.rotation, lead + (J, 4)) for p in poses]),
                np.stack([np.broadcast_to(p.translation, lead + (J, 3)) for p in poses]))


def blend_poses(poses, weights, *, shortest: bool = True, normalize: bool = True) -> Pose:
    """N-way weighted blend of local SQT poses.

    ``s = Σ wᵢ sᵢ``, ``t = Σ wᵢ tᵢ`` and ``q = normalize(Σ wᵢ ±qᵢ)``, each
    ``qᵢ`` sign-flipped onto the hemisphere of the input with the largest
    weight (per joint), so the sum never cancels. For two inputs this is
    :func:`lerp_pose` with ``method="nlerp"``. This is the blend of
    ozz-animation's BlendingJob; SLERP has no simple N-way form.

    Parameters
    ----------
    poses : sequence of Pose, or a Pose with a leading input axis (N, ..., J)
    weights : array_like, shape (N,), (N, ...) or (N, ..., J)
        Finite and non-negative; a trailing joint axis gives per-joint weights
        (masks). Normalised to sum to 1 over the N inputs when ``normalize``.
    shortest : bool
        Align the rotations' signs before summing (default).
    normalize : bool
        Scale the weights to sum to 1 (default); with ``False`` they must
        already sum to 1 (within 1e-9) or a ``ValueError`` is raised.

    Returns
    -------
    Pose
        Leading shape of the inputs (without N) broadcast with the weights.

    See Also
    --------
    lerp_pose : two inputs, NLERP or SLERP.
    normalize_blend_weights
    """
    P = _stack(poses, "poses")
    N, J = P.shape[0], P.n_joints
    w = as_float_array(weights, "weights", finite=False)
    if w.ndim == 0 or w.shape[0] != N:
        raise ValueError(f"weights: expected a first axis of length {N} (one per pose), "
                         f"got shape {w.shape}")
    if normalize:
        w = normalize_blend_weights(w, name="weights")
    else:
        _check_weights(w, "weights")
        s = w.sum(axis=0)
        if np.any(np.abs(s - 1) > 1e-9):
            idx = first_bad_index(np.atleast_1d(np.abs(s - 1) > 1e-9))
            raise ValueError(f"weights: sum {float(np.atleast_1d(s)[idx])!r} at index {list(idx)} "
                             "is not 1 (pass normalize=True to scale them)")
    per_joint = _is_per_joint(w[0], J, P.shape[1:])
    if not per_joint:
        w = w[..., None]                      # (N, ..., 1): the same for every joint
    lead = np.broadcast_shapes(P.shape[1:] + (J,), w.shape[1:])
    w = w.reshape((N,) + (1,) * (len(lead) + 1 - w.ndim) + w.shape[1:])
    w = np.broadcast_to(w, (N,) + lead)
    w1 = w[..., None]
    def pad(a):
        return a.reshape((N,) + (1,) * (len(lead) - len(P.shape)) + a.shape[1:])

    scale = (w1 * pad(P.scale)).sum(0)
    trans = (w1 * pad(P.translation)).sum(0)
    q = np.broadcast_to(P.rotation.reshape((N,) + (1,) * (len(lead) - len(P.shape))
                                           + P.rotation.shape[1:]), (N,) + lead + (4,))
    if shortest:
        ref_i = np.argmax(w, axis=0)           # per (..., J)
        ref = np.take_along_axis(q, ref_i[None, ..., None], axis=0)[0]
        sign = np.where(np.einsum("n...i,...i->n...", q, ref) < 0, -1.0, 1.0)
        acc = ((w * sign)[..., None] * q).sum(0)
    else:
        acc = (w1 * q).sum(0)
    n = np.linalg.norm(acc, axis=-1, keepdims=True)
    if np.any(n < 1e-12):
        idx = first_bad_index(n[..., 0] < 1e-12)
        raise ValueError(f"poses: the weighted rotations cancel at index {list(idx)} "
                         "(opposite quaternions with shortest=False)")
    return Pose(scale, acc / n, trans)


def joint_mask(skeleton: Skeleton, roots, weight: float = 1.0, *, exclude=()) -> np.ndarray:
    """Per-joint weights: ``weight`` on ``roots`` and all their descendants, 0 elsewhere.

    Parameters
    ----------
    skeleton : Skeleton
    roots : str, int or sequence of them
        E.g. ``"spine"`` for the upper body of :func:`animlib.lessons.models.humanoid`.
    weight : float
        In ``[0, 1]``.
    exclude : str, int or sequence
        Sub-trees set back to 0 (e.g. ``"head"``).

    Returns
    -------
    ndarray, shape (J,)

    See Also
    --------
    masked, animlib.blend.Mask
    """
    weight = float(weight)
    if not (np.isfinite(weight) and 0 <= weight <= 1):
        raise ValueError(f"weight: expected a value in [0, 1], got {weight!r}")
    roots = [roots] if isinstance(roots, (str, int, np.integer)) else list(roots)
    exclude = [exclude] if isinstance(exclude, (str, int, np.integer)) else list(exclude)
    m = np.zeros(skeleton.n_joints)
    for r in roots:
        m[skeleton.descendants(r, include_self=True)] = weight
    for e in exclude:
        m[skeleton.descendants(e, include_self=True)] = 0.0
    return m


def masked(base: Pose, overlay: Pose, mask, weight=1.0, *, method: str = "nlerp",
           shortest: bool = True) -> Pose:
    """Partial blend: per joint ``lerp(base, overlay, weight · mask[j])``.

    Where ``weight · mask`` is 0 the base pose comes back exactly, where it is
    1 the overlay does.

    Parameters
    ----------
    base, overlay : Pose
    mask : array_like, shape (J,)
        Per-joint weights in ``[0, 1]`` (see :func:`joint_mask`).
    weight : float or array_like (...)
        Overall weight in ``[0, 1]``; broadcasts over the leading axes.
    method : {"nlerp", "slerp"}, keyword-only
    shortest : bool, keyword-only
        As :func:`lerp_pose`.

    Returns
    -------
    Pose
        Leading shape of the inputs broadcast with ``weight``.

    See Also
    --------
    joint_mask, lerp_pose, animlib.blend.Mask
    """
    base, overlay = _as_pose(base, "base"), _as_pose(overlay, "overlay")
    m = as_float_array(mask, "mask")
    if m.shape != (base.n_joints,):
        raise ValueError(f"mask: expected shape ({base.n_joints},), got {m.shape}")
    if np.any((m < 0) | (m > 1)):
        idx = first_bad_index((m < 0) | (m > 1))
        raise ValueError(f"mask: weight {float(m[idx])!r} of joint {idx[0]} is outside [0, 1]")
    w = as_float_array(weight, "weight")
    lead = np.broadcast_shapes(base.shape, overlay.shape, w.shape)
    t = np.broadcast_to(w[..., None] * m, lead + (base.n_joints,))
    return lerp_pose(base, overlay, t, method=method, shortest=shortest)
