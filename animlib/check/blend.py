"""Checkers for the blending exercises (lesson 08; compression: :mod:`.compress`).

* ``lerp_pose(fn)`` -- ``fn(a, b, t) -> Pose``: the SQT blend of two local poses
  ``a, b`` (:class:`animlib.skeleton.Pose` of ``J`` joints, no frame axis) at a
  float ``t`` in ``[0, 1]``: scale and translation by LERP, rotations by NLERP
  on the shortest path (q ≡ −q). Compared with :func:`animlib.blend.lerp_pose`.
* ``difference_pose(fn)`` -- ``fn(pose, reference) -> Pose``: the additive
  (difference) pose in local space: rotation ``r⁻¹ · q``, translation
  ``t − t_r``, scale ``s / s_r``. Compared with :func:`animlib.blend.difference`.

* ``gradient_band(fn)`` -- ``fn(points, p) -> (N,)``: gradient-band weights of a 2D
  blend space with samples ``points (N, 2)`` at ``p (2,)``, compared with
  :func:`animlib.blend.gradient_band_weights` (at the samples, between, outside the hull).

The output of ``lerp_pose`` and ``difference_pose`` may be a ``Pose`` or a tuple
``(scale, rotation, translation)``.
The metric per joint is the largest of: the rotation angle (q ≡ −q, radians),
the distance of translations and of scales, and ``| |q| − 1 |``.
"""
from __future__ import annotations

import numpy as np

from animlib import blend as _blend
from animlib.lessons import models
from animlib import quaternion as quat
from animlib.skeleton import Pose, forward_kinematics

from . import pictures
from ._core import Case, OutputProblem, SubTest, checker
from .metrics import angle_error

__all__ = ["lerp_pose", "difference_pose", "gradient_band"]

TOL = 1e-9
_SK = None


def _skeleton():
    global _SK
    if _SK is None:
        _SK = models.humanoid()
    return _SK


def _pose_array(out) -> np.ndarray:
    """A Pose or (s, q, t) as one (J, 10) array: scale, rotation, translation."""
    if isinstance(out, Pose):
        parts = (out.scale, out.rotation, out.translation)
    elif isinstance(out, (tuple, list)) and len(out) == 3:
        parts = tuple(np.asarray(p, dtype=float) for p in out)
    else:
        raise OutputProblem(f"returned {type(out).__name__}; expected a Pose "
                            "(or a tuple scale, rotation, translation)")
    s, q, t = (np.asarray(p, dtype=float) for p in parts)
    if s.ndim != 2 or s.shape[-1] != 3 or q.shape != (len(s), 4) or t.shape != (len(s), 3):
        raise OutputProblem(f"returned arrays of shapes {s.shape}, {q.shape}, {t.shape}; "
                            "expected (J, 3), (J, 4), (J, 3)")
    return np.concatenate([s, q, t], axis=-1)


def _sqt_error(out, ref, case=None):
    out, ref = np.asarray(out, float), np.asarray(ref, float)
    qo, qr = out[..., 3:7], ref[..., 3:7]
    n = np.linalg.norm(qo, axis=-1)
    ang = angle_error(qo / np.where(n > 0, n, 1)[..., None], qr)
    return np.maximum.reduce([ang, np.abs(n - 1),
                              np.linalg.norm(out[..., :3] - ref[..., :3], axis=-1),
                              np.linalg.norm(out[..., 7:] - ref[..., 7:], axis=-1)])


_sqt_error.unit = ""


def _poses(arrays):
    return [Pose(a[:, :3].copy(), a[:, 3:7].copy(), a[:, 7:].copy()) for a in arrays]


def _random_pose_array(rng, J, scale=True):
    s = rng.uniform(0.7, 1.4, (J, 3)) if scale else np.ones((J, 3))
    return np.concatenate([s, quat.random(shape=J, rng=rng),
                           rng.normal(scale=0.2, size=(J, 3))], -1)


def _humanoid_pose_array(clip_name, phase):
    sk = _skeleton()
    p = models.clips()[clip_name].sample_phase(phase, sk)
    return np.concatenate([p.scale, p.rotation, p.translation], -1)


# -- lerp_pose ---------------------------------------------------------------------------

def _lerp_call(fn, case):
    a, b = _poses(case.args[:2])
    return _pose_array(fn(a, b, float(case.args[2])))


def reference_lerp_pose(a, b, t):
    """The library's blend (called with Poses by the sub-tests' ``call``)."""
    return _blend.lerp_pose(a, b, float(t))


def _lerp_ends(rng):
    a, b = _random_pose_array(rng, 6), _random_pose_array(rng, 6)
    return [Case((a, b, 0.0), "t = 0 gives a"), Case((b, a, 1.0), "t = 1 gives the second pose")]


def _lerp_humanoid(rng):
    a, b = _humanoid_pose_array("walk", 0.1), _humanoid_pose_array("run", 0.1)
    return [Case((a, b, t), f"walk → run at t = {t:g}") for t in (0.25, 0.5, 0.8)]


def _lerp_random(rng):
    return [Case((_random_pose_array(rng, 8), _random_pose_array(rng, 8), float(t)),
                 f"random poses, t = {t:.2f}") for t in rng.uniform(0.1, 0.9, 3)]


def _lerp_antipodal(rng):
    a = _random_pose_array(rng, 5)
    b = a.copy()
    near = quat.mul(a[:, 3:7], quat.from_axis_angle(np.tile([0, 1.0, 0], (5, 1)),
                                                    np.full(5, 0.6)))
    b[:, 3:7] = -near           # the same rotations as `near`, on the other hemisphere
    # ±170° about one axis per joint: every w > 0 but dot < 0, so "make w ≥ 0" is not enough
    axes = np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0], [1.0, 1.0, 0], [1.0, -2.0, 2.0]])
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    c, d = a.copy(), a.copy()
    c[:, 3:7] = quat.from_axis_angle(axes, np.full(5, np.radians(170.0)))
    d[:, 3:7] = quat.from_axis_angle(axes, np.full(5, np.radians(-170.0)))
    return [Case((a, b, 0.5), "b's quaternions stored as −q (the other hemisphere)"),
            Case((c, d, 0.3), "±170° about one axis: every w > 0, yet dot(q_a, q_b) < 0")]


@checker(
    reference=reference_lerp_pose,
    forbid=("animlib.blend.lerp_pose", "animlib.blend.blend_poses"),
    subtests=[
        SubTest("t = 0 and t = 1 give the poses back", _lerp_ends, _sqt_error, TOL,
                "(1 − t)·a + t·b for each of scale, rotation, translation; at t = 0 that is a.",
                call=_lerp_call),
        SubTest("LERP of scale and translation, NLERP of rotations", _lerp_humanoid,
                _sqt_error, TOL, "After lerping the quaternions, divide by their norm "
                "(NLERP): a blend of unit quaternions is shorter than 1.", call=_lerp_call),
        SubTest("random poses", _lerp_random, _sqt_error, TOL,
                "Work joint by joint along the last axis: arrays (J, 3), (J, 4), (J, 3).",
                call=_lerp_call),
        SubTest("shortest path: q and −q are the same rotation", _lerp_antipodal, _sqt_error,
                TOL, "Where dot(q_a, q_b) < 0 use −q_b before blending, otherwise the blend "
                "goes the long way round.", call=_lerp_call),
    ],
    picture=pictures.points_2d(lambda rec: _joint_xy(rec), title="joint positions (x, y)"),
)
def lerp_pose(fn):
    """Check ``fn(a: Pose, b: Pose, t: float) -> Pose``: SQT blend (LERP, NLERP, shortest path)."""


# -- difference_pose -------------------------------------------------------------------------

def reference_difference_pose(pose, reference):
    """The library's difference pose (called with Poses by the sub-tests' ``call``)."""
    return _blend.difference(pose, reference)


def _diff_call(fn, case):
    p, r = _poses(case.args)
    return _pose_array(fn(p, r))


def _diff_self(rng):
    a = _random_pose_array(rng, 6)
    return [Case((a, a.copy()), "a pose relative to itself: the identity")]


def _diff_order(rng):
    # rotations that do not commute, unit scales
    a, r = _random_pose_array(rng, 6, scale=False), _random_pose_array(rng, 6, scale=False)
    return [Case((a, r), "random rotations (r⁻¹·q, not q·r⁻¹)")]


def _diff_humanoid(rng):
    return [Case((_humanoid_pose_array("wave", ph), _humanoid_pose_array("wave", 0.0)),
                 f"wave at phase {ph:g} relative to its first frame") for ph in (0.25, 0.6)]


def _diff_scale(rng):
    return [Case((_random_pose_array(rng, 6), _random_pose_array(rng, 6)),
                 "scaled joints: scale divides, translation subtracts")]


@checker(
    reference=reference_difference_pose,
    forbid=("animlib.blend.difference", "animlib.blend.difference_clip"),
    subtests=[
        SubTest("a pose minus itself is the identity", _diff_self, _sqt_error, TOL,
                "Identity rotation (1, 0, 0, 0), zero translation, unit scale.",
                call=_diff_call),
        SubTest("rotation: r⁻¹ · q (the reference's inverse on the left)", _diff_order,
                _sqt_error, TOL, "Quaternion products do not commute: "
                "quat.mul(quat.conj(r), q), so that r · d = q.", call=_diff_call),
        SubTest("the wave relative to its first frame", _diff_humanoid, _sqt_error, TOL,
                "Work per joint; every joint of the skeleton gets a difference.",
                call=_diff_call),
        SubTest("scale divides, translation subtracts", _diff_scale, _sqt_error, TOL,
                "d_s = s / s_r and d_t = t − t_r (so that adding gives the pose back).",
                call=_diff_call),
    ],
    picture=pictures.series(lambda rec: (np.arange(len(rec.ref)), _sqt_error(rec.ref, rec.ref),
                                         _sqt_error(rec.out, rec.ref)),
                            xlabel="joint", ylabel="error"),
)
def difference_pose(fn):
    """Check ``fn(pose: Pose, reference: Pose) -> Pose``: the local difference (additive) pose."""


def _joint_xy(rec):
    """Joint positions (x, y) of both outputs: FK on the humanoid when J matches, else a chain."""
    ref, out = np.asarray(rec.ref, float), np.asarray(rec.out, float)
    sk = _skeleton()
    if len(ref) != sk.n_joints:
        from animlib.skeleton import Skeleton
        J = len(ref)
        sk = Skeleton([f"j{k}" for k in range(J)], np.arange(J) - 1)
    res = []
    for a in (ref, out):
        q = a[:, 3:7] / np.linalg.norm(a[:, 3:7], axis=-1, keepdims=True)
        m = forward_kinematics(sk, Pose(np.abs(a[:, :3]) + 1e-9, q, a[:, 7:]))
        res.append(m[:, :2, 3])
    return res[0], res[1]


# -- gradient_band (lesson 08, stretch) -----------------------------------------------------

def _max_abs_weights(out, ref, case=None):
    return np.abs(np.asarray(out, float) - np.asarray(ref, float))


_max_abs_weights.unit = ""


def reference_gradient_band(points, p):
    """Gradient-band weights of the samples ``points (N, 2)`` at ``p (2,)``."""
    return _blend.gradient_band_weights(np.asarray(points, float), np.asarray(p, float))


_PAD = np.array([[0.0, 1.3], [0.0, 3.5], [1.0, 0.0], [-1.0, 0.0]])


def _band_samples(rng):
    return [Case((_PAD, p.copy()), f"at sample {k}: weight 1 there, 0 elsewhere")
            for k, p in enumerate(_PAD)]


def _band_inside(rng):
    ps = [np.array([0.3, 0.9]), np.array([-0.5, 2.0]), np.array([0.1, 2.8])]
    return [Case((_PAD, p), f"between the samples at ({p[0]:g}, {p[1]:g})") for p in ps]


def _band_outside(rng):
    ps = [np.array([2.5, -1.0]), np.array([0.0, 6.0]), np.array([-3.0, 4.0])]
    return [Case((_PAD, p), f"outside the samples' hull at ({p[0]:g}, {p[1]:g})") for p in ps]


def _band_uneven(rng):
    pts = np.array([[0.0, 0.0], [3.0, 0.0], [0.0, 0.5], [2.0, 2.0], [-1.0, 1.5]])
    return [Case((pts, p), f"uneven pad, p = ({p[0]:.2f}, {p[1]:.2f})")
            for p in rng.uniform([-1, 0], [3, 2], (3, 2))]


@checker(
    reference=reference_gradient_band,
    forbid=("animlib.blend.gradient_band_weights", "animlib.blend.BlendSpace2D"),
    subtests=[
        SubTest("one-hot at a sample's own point", _band_samples, _max_abs_weights, 1e-9,
                "At p = p_i the projection onto every p_j − p_i is 0, so h_i = 1; every other "
                "h_j has the term for j → i equal to 1 − 1 = 0."),
        SubTest("between samples: h_i = min over j ≠ i, then normalised", _band_inside,
                _max_abs_weights, 1e-9, "h_i = max(0, min_j (1 − (p − p_i)·(p_j − p_i) / "
                "|p_j − p_i|²)), then w_i = h_i / Σ h_k: the weights must sum to 1."),
        SubTest("outside the hull: clamp h_i at 0", _band_outside, _max_abs_weights, 1e-9,
                "Far from a sample the term goes negative: max(0, …) keeps the weights convex."),
        SubTest("an uneven pad (the squared distance in the denominator)", _band_uneven,
                _max_abs_weights, 1e-9, "Divide by |p_j − p_i|² (the projection's "
                "normalisation), not by |p_j − p_i|."),
    ],
    picture=pictures.series(lambda r: (np.arange(len(r.ref)), r.ref, r.out),
                            xlabel="sample", ylabel="weight"),
)
def gradient_band(fn):
    """Check ``fn(points (N, 2), p (2,)) -> (N,)``: gradient-band weights of a 2D blend space."""
