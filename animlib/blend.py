"""Clip blending (the lecture's "Míchání klipů").

Everything here works on local SQT poses (:class:`animlib.skeleton.Pose`) and
is vectorised over leading (frame or character) axes:

1. **Pose blending** -- :func:`lerp_pose` (two poses, LERP on scale and
   translation, NLERP or SLERP on rotations, optionally per joint),
   :func:`blend_poses` (N poses with weights, the rotations by a normalised
   weighted sum on one hemisphere), :func:`joint_mask` and :func:`masked`
   (partial blending: upper body from one clip, legs from another).
2. **Additive blending** -- :func:`difference` / :func:`difference_clip` (a
   pose or clip relative to a reference) and :func:`add` (apply it with a
   weight). Adding a clip's difference to its own reference gives the clip back.
3. **Blend trees** -- small nodes evaluated at a normalised time (phase):
   :class:`ClipNode`, :class:`Blend`, :class:`BlendSpace1D`,
   :class:`BlendSpace2D` (gradient-band interpolation), :class:`Additive`,
   :class:`Mask`; weights come from named parameters.
4. **Transitions** -- :func:`crossfade_weight` (smooth weight curves) and
   :class:`Transition` (cross-fade between two clips or trees, synchronised,
   frozen or independent).

Conventions
-----------
Quaternions are ``(w, x, y, z)``, Hamilton product. Blends take the shortest
path (q ≡ −q) unless ``shortest=False``. Weights are validated: finite,
non-negative, and (where the function says so) normalised to sum to 1; a set
of weights summing to 0 is a ``ValueError``. Times are seconds; a *phase* is a
normalised time in ``[0, 1)`` (time / cycle duration), the way blend trees keep
the feet of phase-aligned clips (walk, run, strafes) in step.

The difference (additive) rotation is ``d = r⁻¹ · q`` (local, on the right of
the reference) and applying it with weight ``w`` gives
``q' = b · slerp(1, d, w)``; translations add ``w (t − t_r)``, scales multiply
by ``(s / s_r)^w``.

References: ozz-animation's BlendingJob and additive blending; Unity Mecanim
blend trees; gradient-band interpolation from R. S. Johansen, *Automated
Semi-Procedural Animation for Character Locomotion*, MSc thesis, Aarhus
University, 2009 (section 6.3), which Mecanim's "2D Freeform Cartesian" uses.
"""
from __future__ import annotations

from typing import Mapping

import numpy as np

from animlib import quaternion as quat
from animlib._validate import as_float_array, check_finite, first_bad_index
from animlib.clip import Clip
from animlib.skeleton import Pose, Skeleton

__all__ = [
    "normalize_weights", "lerp_pose", "blend_poses", "joint_mask", "masked",
    "difference", "difference_clip", "add",
    "Node", "ClipNode", "Blend", "BlendSpace1D", "BlendSpace2D", "Additive", "Mask",
    "blend_space_1d_weights", "gradient_band_weights",
    "crossfade_weight", "Transition", "CURVES",
]

ROTATION_METHODS = ("nlerp", "slerp")
CURVES = ("linear", "smoothstep", "smootherstep")


# =========================================================================== weights

def _check_weights(w: np.ndarray, name: str) -> None:
    check_finite(w, name)
    if np.any(w < 0):
        idx = first_bad_index(w < 0)
        raise ValueError(f"{name}: negative weight {float(w[idx])!r} at index {list(idx)}; "
                         "blend weights must be >= 0")


def normalize_weights(weights, name: str = "weights", axis: int = 0) -> np.ndarray:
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
    """
    P = _stack(poses, "poses")
    N, J = P.shape[0], P.n_joints
    w = as_float_array(weights, "weights", finite=False)
    if w.ndim == 0 or w.shape[0] != N:
        raise ValueError(f"weights: expected a first axis of length {N} (one per pose), "
                         f"got shape {w.shape}")
    if normalize:
        w = normalize_weights(w, "weights")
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
        E.g. ``"spine"`` for the upper body of :func:`animlib.models.humanoid`.
    weight : float
        In ``[0, 1]``.
    exclude : str, int or sequence
        Sub-trees set back to 0 (e.g. ``"head"``).

    Returns
    -------
    ndarray, shape (J,)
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


# =========================================================================== 2. additive

def difference(pose: Pose, reference: Pose) -> Pose:
    """The additive (difference) pose of ``pose`` relative to ``reference``, in local space.

    ``d_q = r_q⁻¹ · q``, ``d_t = t − r_t``, ``d_s = s / r_s``; so
    ``add(reference, difference(pose, reference))`` is ``pose`` (up to q ≡ −q).

    Parameters
    ----------
    pose : Pose, frame shape (...)
    reference : Pose
        Broadcasts against ``pose`` (typically a single pose).

    Raises
    ------
    ValueError
        If a reference scale component is 0.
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

    Raises
    ------
    ValueError
        On a negative or non-finite weight, or a negative delta scale with a
        non-integer weight.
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


# =========================================================================== 3. blend trees

def _param(params: Mapping | None, name: str) -> np.ndarray:
    if params is None or name not in params:
        raise ValueError(f"params: missing blend parameter {name!r}")
    return as_float_array(params[name], f"params[{name!r}]")


class Node:
    """A blend-tree node: ``pose(phase, params, time)`` and ``duration(params)``.

    ``phase`` is the normalised time shared by all synchronised nodes, ``time``
    the absolute time in seconds (used by nodes with ``sync=False``);
    ``params`` maps parameter names to values (scalars, or arrays with one
    value per character: every node broadcasts over their shape).
    """

    sync = True

    def duration(self, params=None):
        raise NotImplementedError

    def pose(self, phase, params=None, time=None) -> Pose:
        raise NotImplementedError

    def evaluate(self, time, params=None) -> Pose:
        """The pose at ``time`` seconds with constant ``params``: phase = time / duration."""
        time = as_float_array(time, "time")
        d = as_float_array(self.duration(params), "duration")
        phase = np.mod(time / d, 1.0)
        return self.pose(phase, params, time)

    def weights(self, params=None) -> np.ndarray:
        """Child weights (for nodes with children)."""
        raise NotImplementedError


class ClipNode(Node):
    """A clip leaf: samples its clip at ``phase · duration`` (or at ``time`` if ``sync=False``).

    Parameters
    ----------
    clip : Clip
    base : Pose or Skeleton, optional
        For joints the clip does not animate; default the identity pose.
    sync : bool
        Follow the tree's phase (default) or play at its own speed from ``time``.
    """

    def __init__(self, clip: Clip, base=None, *, sync: bool = True):
        if not isinstance(clip, Clip):
            raise ValueError(f"clip: expected a Clip, got {type(clip).__name__}")
        if clip.duration <= 0:
            raise ValueError(f"clip: {clip.name!r} has zero duration")
        self.clip, self.base, self.sync = clip, base, bool(sync)

    def __repr__(self):
        return f"ClipNode({self.clip.name!r})"

    def duration(self, params=None):
        return self.clip.duration

    def pose(self, phase, params=None, time=None) -> Pose:
        if not self.sync:
            if time is None:
                raise ValueError(f"time: the unsynchronised clip {self.clip.name!r} needs a time")
            t = np.mod(time, self.clip.duration) if self.clip.loop else time
            return self.clip.sample(t, self.base)
        return self.clip.sample_phase(phase, self.base)


def _children(children, name="children") -> list:
    children = list(children)
    if not children:
        raise ValueError(f"{name}: need at least one child node")
    for i, c in enumerate(children):
        if not isinstance(c, Node):
            raise ValueError(f"{name}[{i}]: expected a Node, got {type(c).__name__}")
    return children


class _Weighted(Node):
    """A node blending its children with weights from :meth:`weights`."""

    children: list

    def duration(self, params=None):
        """Weighted cycle length of the synchronised children (Mecanim's synchronisation)."""
        w = self.weights(params)                            # (N, ...)
        d = np.array([np.broadcast_to(c.duration(params), w.shape[1:]) if c.sync
                      else np.full(w.shape[1:], np.nan) for c in self.children])
        ws = np.where(np.isnan(d), 0.0, w)
        tot = ws.sum(0)
        out = np.where(tot > 0, (ws * np.nan_to_num(d)).sum(0) / np.where(tot > 0, tot, 1), 1.0)
        return out

    def pose(self, phase, params=None, time=None) -> Pose:
        w = self.weights(params)
        poses = [c.pose(phase, params, time) for c in self.children]
        return blend_poses(poses, w)


class Blend(_Weighted):
    """Blend of N children with weights from a parameter (or fixed).

    Parameters
    ----------
    children : sequence of Node
    weights : str or array_like (N,)
        The name of a parameter holding ``(N, ...)`` weights, or fixed weights.
        Normalised; validated (finite, non-negative, not all zero).
    """

    def __init__(self, children, weights):
        self.children = _children(children)
        if isinstance(weights, str):
            self._name, self._fixed = weights, None
        else:
            self._name = None
            self._fixed = normalize_weights(weights, "weights")
            if self._fixed.shape != (len(self.children),):
                raise ValueError(f"weights: expected shape ({len(self.children)},), "
                                 f"got {self._fixed.shape}")

    def weights(self, params=None) -> np.ndarray:
        if self._fixed is not None:
            return self._fixed
        w = _param(params, self._name)
        if w.ndim == 0 or w.shape[0] != len(self.children):
            raise ValueError(f"params[{self._name!r}]: expected a first axis of length "
                             f"{len(self.children)}, got shape {w.shape}")
        return normalize_weights(w, f"params[{self._name!r}]")


def blend_space_1d_weights(positions, x) -> np.ndarray:
    """Weights of a 1D blend space: linear between the two neighbouring samples.

    Parameters
    ----------
    positions : array_like, shape (N,)
        Strictly increasing sample positions (e.g. speeds in m/s).
    x : array_like, shape (...)
        Parameter values; clamped to ``[positions[0], positions[-1]]``.

    Returns
    -------
    ndarray, shape (N, ...)
        Non-negative, summing to 1, at most two non-zero; one-hot at a sample.
    """
    p = as_float_array(positions, "positions")
    if p.ndim != 1 or len(p) < 1:
        raise ValueError(f"positions: expected shape (N,), got {p.shape}")
    if np.any(np.diff(p) <= 0):
        i = int(np.flatnonzero(np.diff(p) <= 0)[0]) + 1
        raise ValueError(f"positions: must be strictly increasing; [{i}] is {float(p[i])!r} "
                         f"after {float(p[i - 1])!r}")
    x = as_float_array(x, "x")
    N = len(p)
    w = np.zeros((N,) + x.shape)
    if N == 1:
        w[0] = 1.0
        return w
    xc = np.clip(x, p[0], p[-1])
    i = np.clip(np.searchsorted(p, xc, side="right") - 1, 0, N - 2)
    u = (xc - p[i]) / (p[i + 1] - p[i])
    np.put_along_axis(w, i[None], (1 - u)[None], axis=0)
    np.put_along_axis(w, (i + 1)[None], u[None], axis=0)
    return w


def gradient_band_weights(points, p) -> np.ndarray:
    """Gradient-band interpolation weights of a 2D blend space (Johansen 2009).

    For sample *i*, ``hᵢ(p) = max(0, min_{j≠i} (1 − (p − pᵢ)·(pⱼ − pᵢ) / |pⱼ − pᵢ|²))``
    and the weights are ``hᵢ / Σ h``: each sample's influence falls to 0 along
    the direction of every other sample. It is Unity Mecanim's "2D Freeform
    Cartesian" blend. At a sample point exactly that sample has weight 1.

    Parameters
    ----------
    points : array_like, shape (N, 2)
        Distinct sample positions (e.g. velocity (x, z) of each clip).
    p : array_like, shape (..., 2)
        Parameter points.

    Returns
    -------
    ndarray, shape (N, ...)
        Non-negative weights summing to 1.
    """
    P = as_float_array(points, "points", trailing=(2,))
    if P.ndim != 2 or len(P) < 1:
        raise ValueError(f"points: expected shape (N, 2), got {P.shape}")
    d = P[None, :, :] - P[:, None, :]                     # (N, N, 2): p_j − p_i
    d2 = np.einsum("ijk,ijk->ij", d, d)
    N = len(P)
    off = ~np.eye(N, dtype=bool)
    if np.any(d2[off] == 0):
        i, j = np.argwhere((d2 == 0) & off)[0]
        raise ValueError(f"points: samples [{i}] and [{j}] are at the same position {P[i]}")
    p = as_float_array(p, "p", trailing=(2,))
    if N == 1:
        return np.ones((1,) + p.shape[:-1])
    rel = p[None, ...] - P.reshape((N,) + (1,) * (p.ndim - 1) + (2,))    # (N, ..., 2)
    # proj[i, ..., j] = (p − p_i)·(p_j − p_i) / |p_j − p_i|²
    shape = (N,) + (1,) * (p.ndim - 1) + (N,)
    proj = np.einsum("i...k,ijk->i...j", rel, d) / np.where(off, d2, 1.0).reshape(shape)
    h = np.where(off.reshape(shape), 1.0 - proj, np.inf)
    h = np.maximum(h.min(axis=-1), 0.0)
    s = h.sum(0)
    if np.any(s <= 0):  # cannot happen for distinct points; guard anyway
        raise ValueError("p: no sample has a positive weight here")
    return h / s


class BlendSpace1D(_Weighted):
    """A 1D blend space: children placed on a line, e.g. walk at 1.3 m/s, run at 3.5 m/s.

    Parameters
    ----------
    children : sequence of Node
    positions : array_like (N,)
        Strictly increasing.
    parameter : str
        The parameter's name (e.g. ``"speed"``).
    """

    def __init__(self, children, positions, parameter: str):
        self.children = _children(children)
        self.positions = as_float_array(positions, "positions")
        if self.positions.shape != (len(self.children),):
            raise ValueError(f"positions: expected shape ({len(self.children)},), "
                             f"got {self.positions.shape}")
        blend_space_1d_weights(self.positions, 0.0)  # validates
        self.parameter = parameter

    def weights(self, params=None) -> np.ndarray:
        return blend_space_1d_weights(self.positions, _param(params, self.parameter))


class BlendSpace2D(_Weighted):
    """A 2D blend space for directional motion, by gradient-band interpolation.

    Parameters
    ----------
    children : sequence of Node
    points : array_like (N, 2)
        Each child's position, e.g. its velocity ``(x, z)``: walk (0, 1.3),
        strafe_left (1, 0), strafe_right (−1, 0), …
    parameters : (str, str)
        Names of the two parameters (default ``("x", "y")``); or one name whose
        value has a trailing axis of 2.
    """

    def __init__(self, children, points, parameters=("x", "y")):
        self.children = _children(children)
        self.points = as_float_array(points, "points", trailing=(2,))
        if self.points.shape != (len(self.children), 2):
            raise ValueError(f"points: expected shape ({len(self.children)}, 2), "
                             f"got {self.points.shape}")
        gradient_band_weights(self.points, np.zeros(2))  # validates
        self.parameters = (parameters,) if isinstance(parameters, str) else tuple(parameters)

    def weights(self, params=None) -> np.ndarray:
        if len(self.parameters) == 1:
            p = _param(params, self.parameters[0])
        else:
            x, y = (_param(params, n) for n in self.parameters)
            x, y = np.broadcast_arrays(x, y)
            p = np.stack([x, y], axis=-1)
        return gradient_band_weights(self.points, p)


class Additive(Node):
    """``add(base, additive, weight)``: a difference clip on top of a base node.

    Parameters
    ----------
    base : Node
    additive : Node
        Evaluates to difference poses (e.g. a :class:`ClipNode` of a
        :func:`difference_clip`; use ``sync=False`` for it to keep its own speed).
    weight : str or float
        Parameter name or a fixed weight (>= 0).
    mask : array_like (J,), optional
        Per-joint factor on the weight.
    """

    def __init__(self, base: Node, additive: Node, weight="additive", mask=None):
        self.base, self.additive = _children([base, additive], "base/additive")
        self.weight = weight
        if not isinstance(weight, str):
            _check_weights(as_float_array(weight, "weight", finite=False), "weight")
        self.mask = None if mask is None else as_float_array(mask, "mask")
        self.sync = self.base.sync

    def duration(self, params=None):
        return self.base.duration(params)

    def _weight(self, params):
        w = _param(params, self.weight) if isinstance(self.weight, str) else \
            as_float_array(self.weight, "weight")
        _check_weights(w, "weight")
        return w if self.mask is None else w[..., None] * self.mask

    def pose(self, phase, params=None, time=None) -> Pose:
        b, d = self.base.pose(phase, params, time), self.additive.pose(phase, params, time)
        w = self._weight(params)
        if self.mask is not None:
            lead = np.broadcast_shapes(b.shape, d.shape, w.shape[:-1])
            w = np.broadcast_to(w, lead + (b.n_joints,))
        return add(b, d, w)


class Mask(Node):
    """Partial blend: ``overlay`` on the joints of ``mask``, ``base`` elsewhere.

    Parameters
    ----------
    base, overlay : Node
    mask : array_like (J,)
        Per-joint weights in ``[0, 1]`` (see :func:`joint_mask`).
    weight : str or float
        Parameter name or fixed overall weight in ``[0, 1]``.
    """

    def __init__(self, base: Node, overlay: Node, mask, weight=1.0):
        self.base, self.overlay = _children([base, overlay], "base/overlay")
        self.mask = as_float_array(mask, "mask")
        self.weight = weight
        self.sync = self.base.sync

    def duration(self, params=None):
        return self.base.duration(params)

    def pose(self, phase, params=None, time=None) -> Pose:
        w = _param(params, self.weight) if isinstance(self.weight, str) else self.weight
        return masked(self.base.pose(phase, params, time), self.overlay.pose(phase, params, time),
                      self.mask, w)


# =========================================================================== 4. transitions

def crossfade_weight(t, start: float, duration: float, curve: str = "smoothstep") -> np.ndarray:
    """The target's weight during a cross-fade: 0 before ``start``, 1 after ``start + duration``.

    Curves of ``u = (t − start) / duration`` clipped to ``[0, 1]``:
    ``"linear"`` (u; C⁰ at the ends), ``"smoothstep"`` (3u² − 2u³; C¹: the weight
    starts and ends with zero slope), ``"smootherstep"`` (6u⁵ − 15u⁴ + 10u³; C²).

    Raises
    ------
    ValueError
        On a non-positive or non-finite ``duration`` or an unknown curve.
    """
    t = as_float_array(t, "t")
    start, duration = float(start), float(duration)
    if not np.isfinite(start):
        raise ValueError(f"start: expected a finite time, got {start!r}")
    if not (np.isfinite(duration) and duration > 0):
        raise ValueError(f"duration: expected a positive time, got {duration!r}")
    if curve not in CURVES:
        raise ValueError(f"curve: {curve!r} is not one of {CURVES}")
    u = np.clip((t - start) / duration, 0.0, 1.0)
    if curve == "linear":
        return u
    if curve == "smoothstep":
        return u * u * (3.0 - 2.0 * u)
    return u ** 3 * (u * (6.0 * u - 15.0) + 10.0)


def _as_node(x, name) -> Node:
    if isinstance(x, Clip):
        return ClipNode(x)
    if not isinstance(x, Node):
        raise ValueError(f"{name}: expected a Clip or a Node, got {type(x).__name__}")
    return x


class Transition:
    """A cross-fade from ``source`` to ``target`` over ``[start, start + duration]``.

    Parameters
    ----------
    source, target : Clip or Node
    start, duration : float
        Seconds.
    curve : str
        Weight curve, see :func:`crossfade_weight`.
    mode : {"sync", "frozen", "independent"}
        ``"sync"``: both play at one shared phase whose speed is blended from
        their cycle lengths (feet stay in step; both must be phase aligned);
        ``"frozen"``: the source is held at its pose at ``start`` while the
        target plays from its beginning; ``"independent"``: the source keeps
        playing at its own speed and the target plays from its beginning at
        ``start``.
    params : mapping, optional
        Blend-tree parameters passed to both.
    base : Pose or Skeleton, optional
        For joints a clip does not animate.

    The pose is the source's exactly up to ``start`` and the target's exactly
    from ``start + duration``; it is continuous in between because the weight
    is.
    """

    MODES = ("sync", "frozen", "independent")

    def __init__(self, source, target, start: float, duration: float, *,
                 curve: str = "smoothstep", mode: str = "sync", params=None):
        self.source, self.target = _as_node(source, "source"), _as_node(target, "target")
        crossfade_weight(0.0, start, duration, curve)  # validates
        if mode not in self.MODES:
            raise ValueError(f"mode: {mode!r} is not one of {self.MODES}")
        self.start, self.length, self.curve, self.mode = float(start), float(duration), curve, mode
        self.params = params

    def weight(self, t) -> np.ndarray:
        """The target's weight at times ``t``."""
        return crossfade_weight(t, self.start, self.length, self.curve)

    def phase(self, t) -> np.ndarray:
        """The shared phase of ``"sync"`` mode: ``∫ dt / D(t)``, D the blended cycle length.

        Before the transition it is ``t / D_source``; during it the cycle length
        blends with the weight (integrated exactly by a fine trapezoid table).
        """
        t = as_float_array(t, "t")
        ds = float(np.asarray(self.source.duration(self.params)).ravel()[0])
        dt = float(np.asarray(self.target.duration(self.params)).ravel()[0])
        grid = np.linspace(self.start, self.start + self.length, 257)
        rate = 1.0 / ((1 - self.weight(grid)) * ds + self.weight(grid) * dt)
        cum = np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(grid))])
        p0 = self.start / ds
        during = p0 + np.interp(t, grid, cum)
        after = p0 + cum[-1] + (t - self.start - self.length) / dt
        ph = np.where(t < self.start, t / ds, np.where(t > self.start + self.length, after, during))
        return np.mod(ph, 1.0)

    def sample(self, t) -> Pose:
        """The pose at times ``t`` (seconds), frame shape ``t.shape``."""
        t = as_float_array(t, "t")
        w = self.weight(t)
        P = self.params
        if self.mode == "sync":
            ph = self.phase(t)
            a, b = self.source.pose(ph, P, t), self.target.pose(ph, P, t - self.start)
        else:
            local = np.maximum(t - self.start, 0.0)
            if self.mode == "frozen":
                ts = np.where(t < self.start, t, self.start)
            else:
                ts = t
            a = self.source.evaluate(ts, P)
            b = self.target.evaluate(local, P)
        return lerp_pose(a, b, w)
