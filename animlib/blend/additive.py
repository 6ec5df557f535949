"""Additive blending: difference poses and clips, and applying them with a weight.

The difference (additive) rotation is ``d = r⁻¹ · q`` (local, on the right of
the reference) and applying it with weight ``w`` gives
``q' = b · slerp(1, d, w)``; translations add ``w (t − t_r)``, scales multiply
by ``(s / s_r)^w``. Adding a clip's difference to its own reference gives the
clip back.

Reference: ozz-animation's additive blending.
"""
from __future__ import annotations

import numpy as np

from animlib import quaternion as quat
from animlib._validate import as_float_array, first_bad_index
from animlib.blend.poses import _as_pose, _check_weights, _is_per_joint
from animlib.clip import Clip
from animlib.skeleton import Pose

__all__ = ["difference", "add", "difference_clip"]


def difference(pose: Pose, reference: Pose) -> Pose:
    """The additive (difference) pose of ``pose`` relative to ``reference``, in local space.

    ``d_q = r_q⁻¹ · q``, ``d_t = t − r_t``, ``d_s = s / r_s``; so
    ``add(reference, difference(pose, reference))`` is ``pose`` (up to q ≡ −q).

    Parameters
    ----------
    pose : Pose, frame shape (...)
    reference : Pose
        Broadcasts against ``pose`` (typically a single pose).

    Returns
    -------
    Pose
        The difference pose, leading shape of ``pose`` broadcast with ``reference``;
        rotations with ``w >= 0``.

    Raises
    ------
    ValueError
        If a reference scale component is 0.

    See Also
    --------
    add : the inverse.
    difference_clip : every frame of a clip.
    """
    pose, reference = _as_pose(pose, "pose"), _as_pose(reference, "reference")
    if pose.n_joints != reference.n_joints:
        raise ValueError(f"reference: {reference.n_joints} joints, but pose has {pose.n_joints}")
    if np.any(reference.scale == 0):
        idx = first_bad_index(reference.scale == 0)
        raise ValueError(f"reference: zero scale at index {list(idx)} has no inverse")
    dq = quat.mul(quat.conj(reference.rotation), pose.rotation)
    dq = np.where(dq[..., :1] < 0, -dq, dq)   # the short way: w >= 0
    return Pose(pose.scale / reference.scale, dq, pose.translation - reference.translation)


def add(base: Pose, delta: Pose, weight=1.0) -> Pose:
    """Apply an additive (difference) pose to ``base`` with ``weight``.

    ``q' = b_q · slerp(1, d_q, w)``, ``t' = b_t + w d_t``, ``s' = b_s · d_s^w``.
    Weight 0 returns ``base`` exactly.

    Parameters
    ----------
    base : Pose
    delta : Pose
        From :func:`difference` or a :func:`difference_clip`.
    weight : float or array_like, shape (...) or (..., J)
        Finite and non-negative (values above 1 exaggerate the motion); a
        trailing joint axis makes it per joint.

    Returns
    -------
    Pose
        Leading shape of ``base``, ``delta`` and ``weight`` broadcast.

    Raises
    ------
    ValueError
        On a negative or non-finite weight, or a negative delta scale with a
        non-integer weight.

    See Also
    --------
    difference, difference_clip, animlib.blend.Additive
    """
    base, delta = _as_pose(base, "base"), _as_pose(delta, "delta")
    if base.n_joints != delta.n_joints:
        raise ValueError(f"delta: {delta.n_joints} joints, but base has {base.n_joints}")
    w = as_float_array(weight, "weight", finite=False)
    _check_weights(w, "weight")
    J = base.n_joints
    wj = w if _is_per_joint(w, J, np.broadcast_shapes(base.shape, delta.shape)) else w[..., None]
    lead = np.broadcast_shapes(base.shape + (J,), delta.shape + (J,), wj.shape)
    wj = np.broadcast_to(wj, lead)
    dq = np.broadcast_to(delta.rotation, lead + (4,))
    part = quat.slerp(np.broadcast_to(quat.identity(), dq.shape), dq, wj)
    q = quat.mul(base.rotation, part)
    w1 = wj[..., None]
    t = base.translation + w1 * delta.translation
    if np.any(delta.scale <= 0) and np.any(w != np.round(w)):
        raise ValueError("delta: a non-positive scale cannot be raised to a fractional weight")
    s = base.scale * np.power(delta.scale, w1)
    zero = w1 == 0
    return Pose(np.where(zero, base.scale, s), np.where(zero, base.rotation, q),
                np.where(zero, base.translation, t))


def difference_clip(clip: Clip, reference=None, *, fps: float = 30.0, base=None,
                    name: str | None = None) -> Clip:
    """A difference clip: every frame of ``clip`` relative to a reference pose.

    Parameters
    ----------
    clip : Clip
    reference : Pose, float or None
        A single pose, a time in seconds (the clip's own pose then), or
        ``None`` for the clip's first frame (time 0).
    fps : float
        Sampling rate of the dense difference clip (keys every ``1/fps`` s and
        at the end; a looping clip stays a closed cycle).
    base : Pose or Skeleton, optional
        Values for joints the clip does not animate (see :meth:`Clip.sample`).

    Returns
    -------
    Clip
        Keys hold difference poses (:func:`difference`); sample it with no
        ``base`` (identity is the neutral difference) and apply with :func:`add`.

    See Also
    --------
    difference, add, animlib.blend.Additive
    """
    if not isinstance(clip, Clip):
        raise ValueError(f"clip: expected a Clip, got {type(clip).__name__}")
    fps = float(fps)
    if not (np.isfinite(fps) and fps > 0):
        raise ValueError(f"fps: expected a positive frame rate, got {fps!r}")
    if reference is None or np.isscalar(reference):
        ref = clip.sample(0.0 if reference is None else float(reference), base)
    else:
        ref = _as_pose(reference, "reference")
    n = max(int(np.ceil(clip.duration * fps - 1e-9)), 1)
    times = np.linspace(0.0, clip.duration, n + 1)
    pose = clip.sample(times, base)   # a looping clip wraps: its last key repeats the first
    d = difference(pose, ref)
    return Clip.from_dense(clip.joint_names, times, d, interpolation="linear", loop=clip.loop,
                           name=name if name is not None else f"{clip.name}_additive",
                           duration=clip.duration)
