"""Analytic two-bone IK (law of cosines) with a pole vector and a soft limit."""
from __future__ import annotations

import numpy as np

from animlib._validate import as_float_array
from animlib.rotation import _from_axis_angle_impl, orthonormalize

from ._kernels import _EPS, _any_perpendicular, _dot, _frame, _norm, _perp_unit, _unit
from ._skeleton import _is_skeleton
from .result import TwoBoneResult

__all__ = ["two_bone"]

#: Limb sizes (largest coordinate difference) solved without rescaling.
_SCALE_LO, _SCALE_HI = 1e-100, 1e100


def _two_bone_core(a, b, c, t, pole, soft, tol):
    ab, bc = b - a, c - b
    l1, l2 = _norm(ab), _norm(bc)
    at = t - a
    d = _norm(at)
    dmax = l1 + l2
    dmin = np.abs(l1 - l2)
    # soft limit (exponential approach to full extension) so the end does not snap
    if np.any(soft > 0):
        ds = np.maximum(dmax - soft, dmin)
        k = np.maximum(dmax - ds, 1e-300)
        soft_d = ds + k * (1.0 - np.exp(-(d - ds) / k))
        d_eff = np.where(d > ds, soft_d, d)
    else:
        d_eff = d
    d_eff = np.clip(d_eff, dmin, dmax)
    # elbow: exterior angle between the bones, law of cosines
    cos_int = np.clip((l1 ** 2 + l2 ** 2 - d_eff ** 2) / np.maximum(2 * l1 * l2, _EPS), -1, 1)
    theta_new = np.pi - np.arccos(cos_int)
    theta_old = np.arctan2(_norm(np.cross(ab, bc)), _dot(ab, bc))
    ac = c - a
    # bend axis: the bones' normal; for straight bones the pole plane's normal; for a
    # fully folded limb (ab + bc = 0) with no pole plane, any axis perpendicular to a bone
    hint = np.where((_norm(ab + bc) > 1e-12)[..., None], ab + bc,
                    np.where((_norm(ab) > 1e-12)[..., None], ab, bc))
    n_bend = _unit(np.cross(ab, bc), _unit(np.cross(ac, pole - a), _any_perpendicular(hint)))
    mid_R = _from_axis_angle_impl(n_bend, theta_new - theta_old)
    c1 = b + np.einsum("...ij,...j->...i", mid_R, bc)
    # root: map the triangle (a, b, c1) onto (a, b', c'), b' in the pole plane
    u = _unit(at, _unit(c1 - a, _any_perpendicular(pole - a)))
    pole_dir = pole - a
    cos_a = np.clip((l1 ** 2 + d_eff ** 2 - l2 ** 2) / np.maximum(2 * l1 * d_eff, _EPS), -1, 1)
    sin_a = np.sqrt(1.0 - cos_a ** 2)
    v = _perp_unit(pole_dir, u, ab)
    b_new = a + l1[..., None] * (cos_a[..., None] * u + sin_a[..., None] * v)
    c_new = a + d_eff[..., None] * u
    old = _frame(c1 - a, ab, pole_dir)
    new = _frame(c_new - a, b_new - a, pole_dir)
    root_R = new @ np.swapaxes(old, -1, -2)
    # positions from the rotations (exactly consistent with what a skeleton will show)
    b_out = a + np.einsum("...ij,...j->...i", root_R, ab)
    c_out = a + np.einsum("...ij,...j->...i", root_R, c1 - a)
    err = _norm(c_out - t)
    return root_R, mid_R, b_out, c_out, err <= tol, err


def two_bone(root, target=None, pole=None, *, mid=None, end=None, pose=None,
             root_transform=None, soft=0.0, tol=1e-6):
    """Analytic two-bone IK (law of cosines) with a pole vector and a soft limit.

    The elbow (knee) angle follows from the three side lengths |root–mid|,
    |mid–end| and |root–target| by the law of cosines; the limb is then turned so
    the end lies on the root→target line and the mid joint lies in the plane
    through root, target and ``pole`` (on the pole's side). Closed form and
    vectorised: a batch of 10⁵ limbs is one call.

    Two call forms:

    ``two_bone(a, target, pole, mid=b, end=c)`` on positions
        ``a``, ``b``, ``c``: root, mid and end joint positions, shape (..., 3).
        Returns a :class:`TwoBoneResult` with world delta rotations.
    ``two_bone(skeleton, target, pole, end="l_wrist", pose=pose)``
        The limb is the end joint, its parent and grand-parent. Returns a
        :class:`TwoBoneResult` with ``.pose`` (the whole pose, two rotations
        changed). The pose may carry frame axes (a sampled clip, ``(F, J, …)``);
        ``target`` and ``pole`` then broadcast against them and all frames are
        solved in one call.

    Parameters
    ----------
    root : array_like, shape (..., 3), or Skeleton
        The root joint's position (shoulder/hip), or the skeleton.
    target : array_like, shape (..., 3)
        Where the end should go (model/world frame for a skeleton).
    pole : array_like, shape (..., 3), optional
        A point on the side the mid joint should point to (e.g. in front of the
        knee). Default: keep the current bend plane.
    mid, end : array_like, shape (..., 3)
        Position form: the mid and end joint positions (required).
    end : str or int
        Skeleton form: the end joint (required); the limb is it, its parent and
        grand-parent.
    pose : Pose, shape (*F,), optional
        Skeleton form: the pose to change (default the bind pose); frame axes and
        the targets' leading axes broadcast, and ``.pose`` has the broadcast shape.
    root_transform : array_like, shape (4, 4), optional
        Skeleton form: the transform above the skeleton's root.
    soft : float, optional
        Length of the soft zone below full extension: the end approaches the
        fully stretched limb smoothly (exponentially) instead of snapping.
        Reached targets inside ``reach − soft`` are unaffected.
    tol : float
        Distance under which the target counts as reached.

    Returns
    -------
    TwoBoneResult
        Unreachable targets give the limb stretched (or folded) towards the
        target and ``reached=False``; zero-length bones and a target at the root
        give finite results. ``root_rotation``, ``mid_rotation`` (..., 3, 3),
        ``mid``, ``end`` (..., 3), ``reached``, ``error``, ``converged``,
        ``iterations`` (...); ``pose`` with a skeleton.

    See Also
    --------
    arm7 : the analytic 7-DOF arm (a wrist rotation and a swivel angle too).
    ccd, dls, fabrik : iterative solvers for longer chains.
    """
    if not (np.isfinite(soft) and soft >= 0):
        raise ValueError(f"soft: expected a finite value >= 0, got {soft!r}")
    if _is_skeleton(root):
        return _two_bone_skeleton(root, target, pole, end, pose, root_transform, soft, tol)
    a = as_float_array(root, "root", trailing=(3,))
    if mid is None or end is None:
        raise ValueError("mid, end: the mid and end joint positions are required")
    b = as_float_array(mid, "mid", trailing=(3,))
    c = as_float_array(end, "end", trailing=(3,))
    t = as_float_array(target, "target", trailing=(3,))
    if pole is None:
        with np.errstate(over="ignore", invalid="ignore"):
            pole = b + (b - 0.5 * (a + c))
        if not np.all(np.isfinite(pole)):
            raise ValueError("root, mid, end: the default pole overflows (coordinates too "
                             "large to subtract); pass a pole")
    p = as_float_array(pole, "pole", trailing=(3,))
    lead = np.broadcast_shapes(a.shape, b.shape, c.shape, t.shape, p.shape)
    a, b, c, t, p = (np.broadcast_to(x, lead) for x in (a, b, c, t, p))
    # the geometry is scale invariant: limbs of size far from 1 (1e200 or 1e-200) are
    # solved relative to the root and divided by a power of two (exact), so the law of
    # cosines' squares neither overflow nor underflow; other limbs take the plain path
    with np.errstate(over="ignore", invalid="ignore"):
        rel = np.stack([b - a, c - a, t - a, p - a])
    if not np.all(np.isfinite(rel)):
        raise ValueError("root, mid, end, target, pole: the differences between the points "
                         "overflow (coordinates too large to subtract)")
    size = np.abs(rel).max(axis=(0, -1))
    if size.size and not (size.min() >= _SCALE_LO and size.max() <= _SCALE_HI):
        sc = np.where(size > 0, np.exp2(np.floor(np.log2(np.where(size > 0, size, 1.0)))), 1.0)
        sc = np.where((size >= _SCALE_LO) & (size <= _SCALE_HI), 1.0, sc)[..., None]
        z = np.zeros(lead)
        root_R, mid_R, b_out, c_out, _, err = _two_bone_core(
            z, rel[0] / sc, rel[1] / sc, rel[2] / sc, rel[3] / sc, soft / sc[..., 0], 0.0)
        b_out, c_out, err = a + b_out * sc, a + c_out * sc, err * sc[..., 0]
        ok = err <= tol
    else:
        root_R, mid_R, b_out, c_out, ok, err = _two_bone_core(a, b, c, t, p, soft, tol)
    return TwoBoneResult(root_rotation=root_R, mid_rotation=mid_R, mid=b_out, end=c_out,
                         reached=ok, error=err, converged=ok,
                         iterations=np.zeros(ok.shape, dtype=np.int64))


def _two_bone_skeleton(skeleton, target, pole, end, pose, root_transform, soft, tol):
    from animlib import quaternion as quat
    from animlib.skeleton import Pose, forward_kinematics

    if end is None:
        raise ValueError("end: the end joint of the limb is required with a skeleton")
    pose = skeleton.bind if pose is None else pose
    if not isinstance(pose, Pose):
        raise ValueError(f"pose: expected a Pose, got {type(pose).__name__}")
    idx = skeleton.chain(end)
    if idx.size < 3:
        raise ValueError(f"end: joint {end!r} needs a parent and a grand-parent for two-bone IK")
    ia, ib, ic = (int(i) for i in idx[-3:])
    # a batch of targets (or poles) against one pose: the pose is broadcast to the batch
    shapes = [pose.shape, as_float_array(target, "target", trailing=(3,)).shape[:-1]]
    if pole is not None:
        shapes.append(as_float_array(pole, "pole", trailing=(3,)).shape[:-1])
    try:
        lead = np.broadcast_shapes(*shapes)
    except ValueError:
        raise ValueError(f"target: shape {np.shape(target)} does not broadcast against the "
                         f"pose's frames {pose.shape}") from None
    if lead != pose.shape:
        pose = pose.replace(rotation=np.broadcast_to(pose.rotation,
                                                     lead + pose.rotation.shape[-2:]))
    model = forward_kinematics(skeleton, pose, root_transform)      # (..., J, 4, 4)
    a, b, c = model[..., ia, :3, 3], model[..., ib, :3, 3], model[..., ic, :3, 3]
    res = two_bone(a, target, pole, mid=b, end=c, soft=soft, tol=tol)
    pa = int(skeleton.parents[ia])
    if pa >= 0:
        Wp = model[..., pa, :3, :3]
    elif root_transform is not None:
        Wp = np.broadcast_to(np.asarray(root_transform, dtype=float)[..., :3, :3], lead + (3, 3))
    else:
        Wp = np.broadcast_to(np.eye(3), lead + (3, 3))
    Wa, Wb = model[..., ia, :3, :3], model[..., ib, :3, :3]
    Wa_new = res.root_rotation @ Wa
    Wb_new = res.root_rotation @ res.mid_rotation @ Wb
    # local = parent⁻¹ · world; the (uniform) scales are divided out by orthonormalising
    la = orthonormalize(np.linalg.solve(Wp, Wa_new), method="svd")
    lb = orthonormalize(np.linalg.solve(Wa_new, Wb_new), method="svd")
    q = quat.from_matrix(np.stack([la, lb], axis=-3))                 # (..., 2, 4)
    old = pose.rotation[..., [ia, ib], :]
    q = np.where((_dot(q, old) < 0)[..., None], -q, q)
    rot = pose.rotation.copy()
    rot[..., ia, :], rot[..., ib, :] = q[..., 0, :], q[..., 1, :]
    res.pose = pose.replace(rotation=rot)
    return res
