"""Skeleton glue of the solvers: cut a chain out of a skeleton pose, and write it back.

A skeleton call solves in the frame of the chain's parent joint. The pose may
carry frame axes ``(*F, J, …)`` (a sampled clip) and the targets leading axes of
their own; they broadcast, and all solves run in one batch on one :class:`Chain`
— so the chain's joint translations and scales must be the same in every frame
(clips animate rotations; a chain whose offsets change between frames is solved
by one call per frame).
"""
from __future__ import annotations

import numpy as np

from animlib._validate import as_float_array
from animlib.rotation import _from_axis_angle_impl, _to_euler_impl

from ._kernels import _cross, _dot, _norm, _twist_angle
from .chain import Ball, Chain, Fixed, Hinge
from .result import IKResult


def _is_skeleton(obj) -> bool:
    return hasattr(obj, "parents") and hasattr(obj, "chain") and hasattr(obj, "bind")


def _constant_over_frames(x, tol=1e-9):
    """``x`` (F, ...) is the same in every frame, to a relative ``tol``."""
    return bool(np.all(np.abs(x - x[0]) <= tol * np.maximum(1.0, np.abs(x[0]))))


class _SkeletonProblem:
    """A chain cut out of a skeleton pose (with any frame axes), and the way back to a pose."""

    def __init__(self, skeleton, pose, end, start, joints, end_offset, root_transform, n=None):
        from animlib import quaternion as quat
        from animlib.skeleton import Pose, forward_kinematics

        self.quat = quat
        if end is None:
            raise ValueError("end: the end joint of the chain is required with a skeleton")
        pose = skeleton.bind if pose is None else pose
        if not isinstance(pose, Pose):
            raise ValueError(f"pose: expected a Pose, got {type(pose).__name__}")
        idx = skeleton.chain(end, start)
        if n is not None:
            if idx.size < n:
                raise ValueError(f"end: the chain to {end!r} has {idx.size} joints, needs {n}")
            idx = idx[-n:]
        self.skeleton, self.pose, self.idx = skeleton, pose, idx
        self.frames = pose.shape
        model = forward_kinematics(skeleton, pose, root_transform)       # (*F, J, 4, 4)
        parent = int(skeleton.parents[idx[0]])
        if parent >= 0:
            base = model[..., parent, :, :]
        elif root_transform is not None:
            base = np.asarray(root_transform, dtype=float)
        else:
            base = np.eye(4)
        self.base = base
        self.base_inv = np.linalg.inv(base)
        nj = idx.size
        scale = pose.scale[..., idx, :].reshape(-1, nj, 3)                # (frames, n, 3)
        bad = np.abs(scale - scale[..., :1]) > 1e-9 * np.maximum(1.0, np.abs(scale))
        if np.any(bad):
            f, b = (int(i) for i in np.argwhere(np.any(bad, axis=-1))[0])
            raise ValueError(f"pose: joint {skeleton.names[idx[b]]!r} in the chain has a "
                             f"non-uniform scale {scale[f, b]}; IK needs uniform scale on "
                             "the chain")
        trans = pose.translation[..., idx, :].reshape(-1, nj, 3)
        if not (_constant_over_frames(trans) and _constant_over_frames(scale)):
            raise ValueError("pose: the chain's joint translations or scales change between "
                             f"frames {pose.shape}; solve those frames one call per frame")
        s = np.cumprod(scale[0, :, 0])
        offsets = trans[0].copy()
        offsets[1:] *= s[:-1, None]
        eo = np.zeros(3) if end_offset is None else as_float_array(end_offset, "end_offset",
                                                                   trailing=(3,)) * s[-1]
        if joints is None:
            joints = {}
        if isinstance(joints, dict):
            names = [skeleton.names[j] for j in idx]
            unknown = [k for k in joints if k not in names]
            if unknown:
                raise ValueError(f"joints: {unknown[0]!r} is not in the chain {names}")
            specs = []
            for k, nm in enumerate(names):
                default = Fixed() if (k == len(names) - 1 and end_offset is None) else Ball()
                specs.append(joints.get(nm, default))
        else:
            specs = list(joints)
        rest_q = skeleton.bind.rotation[idx]
        self.rest_q = rest_q
        self.chain = Chain(offsets, specs, rest=quat.to_matrix(rest_q), end_offset=eo)
        self.local_q = pose.rotation[..., idx, :]                          # (*F, n, 4)
        self.theta0 = self._angles_from_rotations(quat.to_matrix(self.local_q))

    def _angles_from_rotations(self, local_m):
        """DOF angles (*F, m) of local rotation matrices (*F, n, 3, 3), clamped into the limits."""
        ch = self.chain
        rel = np.swapaxes(ch.rest, -1, -2) @ local_m
        th = np.zeros(rel.shape[:-3] + (ch.n_dofs,))
        for i, spec in enumerate(ch.joints):
            k = np.flatnonzero(ch.dof_joint == i)
            if isinstance(spec, Ball):
                th[..., k] = _to_euler_impl(rel[..., i, :, :], "xyz")
            elif isinstance(spec, Hinge):
                th[..., k] = _twist_angle(rel[..., i, :, :], ch.dof_axis[k[0]])[..., None]
        return np.clip(th, ch.lower, ch.upper)

    def _lead(self, shape, name):
        try:
            return np.broadcast_shapes(shape, self.frames)
        except ValueError:
            raise ValueError(f"{name}: leading shape {shape} does not broadcast against the "
                             f"pose's frames {self.frames}") from None

    def target(self, t, name="target"):
        """Targets (..., 3) in the model/world frame → the chain's base frame."""
        t = as_float_array(t, name, trailing=(3,))
        self._lead(t.shape[:-1], name)
        return np.einsum("...ij,...j->...i", self.base_inv[..., :3, :3], t) \
            + self.base_inv[..., :3, 3]

    def target_rotation(self, q):
        """Target quaternions (..., 4) in the model/world frame → matrices in the base frame."""
        q = as_float_array(q, "target_rotation", trailing=(4,))
        self._lead(q.shape[:-1], "target_rotation")
        return self.base_inv[..., :3, :3] @ self.quat.to_matrix(q)

    def finish(self, res: IKResult) -> IKResult:
        """Write the solved angles into the pose (broadcast to the solves' shape)."""
        quat = self.quat
        th = res.angles
        lead = th.shape[:-1]
        ch = self.chain
        local = np.array(np.broadcast_to(ch.rest, lead + ch.rest.shape))
        for k in range(ch.n_dofs):
            i = ch.dof_joint[k]
            local[..., i, :, :] = local[..., i, :, :] @ _from_axis_angle_impl(
                ch.dof_axis[k], th[..., k])
        q = quat.from_matrix(local)
        q = np.where((_dot(q, self.local_q) < 0)[..., None], -q, q)
        moved = np.array([isinstance(s, (Ball, Hinge)) for s in ch.joints])
        rot = np.array(np.broadcast_to(self.pose.rotation,
                                       lead + self.pose.rotation.shape[-2:]))
        rot[..., self.idx[moved], :] = q[..., moved, :]
        res.pose = self.pose.replace(rotation=rot)
        res.joints = self.idx
        # positions back to the skeleton's model (or world) frame
        B = self.base
        res.positions = np.einsum("...ij,...nj->...ni", B[..., :3, :3], res.positions) \
            + B[..., None, :3, 3]
        return res


def _setup(subject, pose, end, start, joints, end_offset, root_transform, theta, n=None):
    """The chain, start angles and (for a skeleton) the :class:`_SkeletonProblem`."""
    if _is_skeleton(subject):
        prob = _SkeletonProblem(subject, pose, end, start, joints, end_offset, root_transform, n)
        th = prob.theta0 if theta is None else prob.chain.check_angles(theta)
        return prob.chain, th, prob
    if not isinstance(subject, Chain):
        raise ValueError(f"chain: expected a Chain or a Skeleton, got {type(subject).__name__}")
    return subject, theta, None


def _batch(chain, target, theta, name="target", frames=False):
    """Targets and start angles broadcast to one leading shape (clamped into the limits);
    with ``frames`` also the start angles' DOF frames (:meth:`Chain._frames`)."""
    t = as_float_array(target, name, trailing=(3,))
    lead = t.shape[:-1]
    if theta is None:
        th = np.broadcast_to(chain.zero(), lead + (chain.n_dofs,)).copy()
    else:
        th = chain.check_angles(theta)
        lead = np.broadcast_shapes(lead, th.shape[:-1])
        th = np.broadcast_to(th, lead + (chain.n_dofs,)).copy()
    t = np.broadcast_to(t, lead + (3,))
    th = np.clip(th, chain.lower, chain.upper)
    th, C = _leave_singular(chain, t, th)
    return (t, th, lead, C) if frames else (t, th, lead)


#: The deterministic bend (radians per DOF) that moves a straight chain off its line.
_UNSTRAIGHTEN = 0.25


def _leave_singular(chain, t, th):
    """Start angles bent out of the singular start: a straight chain (its DOF pivots and
    effector on one line) whose target lies on that line (in front or behind) but is not
    reached. There every joint's axis sees the target along the bones, so CCD's steps,
    the Jacobian's columns along the line and FABRIK's reaching all vanish. Each DOF of
    those solves is turned by :data:`_UNSTRAIGHTEN` (the other way where the upper limit
    forbids it, clamped into the limits), the same for every call: the result is
    deterministic. Returns the angles and their DOF frames."""
    if chain.n_dofs == 0 or th.size == 0:
        return th, chain._frames(th)
    C = chain._frames(th)
    eff = chain._effector(C)
    P0 = C[..., 1, :3, 3]
    d = C[..., 2:, :3, 3] - P0[..., None, :]                 # the other pivots
    last = eff - P0
    ln = _norm(last)
    eps = 1e-9 * max(chain.reach, 1e-300)
    u = last / np.where(ln > 0, ln, 1.0)[..., None]
    straight = ln > eps
    if d.shape[-2]:
        straight &= _norm(_cross(d, u[..., None, :])).max(axis=-1) <= eps
    if not np.any(straight):
        return th, C
    singular = straight & (_norm(_cross(t - P0, u)) <= eps) & (_norm(eff - t) > eps)
    if not np.any(singular):
        return th, C
    up = th + _UNSTRAIGHTEN
    bent = np.clip(np.where(up > chain.upper, th - _UNSTRAIGHTEN, up), chain.lower, chain.upper)
    th = np.where(singular[..., None], bent, th)
    return th, chain._frames(th)


def _check_iter(max_iter, tol):
    if not (isinstance(max_iter, (int, np.integer)) and max_iter >= 0):
        raise ValueError(f"max_iter: expected a non-negative integer, got {max_iter!r}")
    if not (np.isfinite(tol) and tol >= 0):
        raise ValueError(f"tol: expected a finite value >= 0, got {tol!r}")


def _positions(chain, C):
    """Joint origins (..., n, 3) and effector (..., 3) from DOF frames, as a forward dict."""
    return {"positions": np.einsum("...nij,nj->...ni", C[..., chain._H_joint, :3, :],
                                   chain._H[:, :, 3]),
            "effector": chain._effector(C)}


def _result(chain, th, t, iters, hist, tol, prob, rot_err=None, rot_tol=None, f=None,
            swivel=None):
    """The :class:`IKResult` of angles ``th`` (and the skeleton pose for a skeleton call)."""
    if f is None:
        # positions only (as Chain.forward, without the rotations, pivots and axes)
        f = _positions(chain, chain._frames(th))
    err = _norm(f["effector"] - t)
    conv = err <= tol
    if rot_err is not None:
        conv = conv & (rot_err <= rot_tol)
    pos = np.concatenate([f["positions"], f["effector"][..., None, :]], axis=-2)
    res = IKResult(angles=th, positions=pos, error=err, iterations=iters, converged=conv,
                   history=np.stack(hist), chain=chain, rotation_error=rot_err, swivel=swivel)
    return prob.finish(res) if prob is not None else res
