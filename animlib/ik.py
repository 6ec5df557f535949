"""Inverse kinematics: analytic two-bone and 7-DOF arm, CCD, damped least squares, FABRIK.

The lecture's "Inverzní kinematika": a target position (and rotation) is given for
an *end effector* — a hand on a door handle — and IK finds the rotations of its
ancestors that reach it, minimising the end-effector error and the change from
the previous pose. A solution may not exist (the target is out of reach) or may
not be unique (elbow up / elbow down); short chains have analytic solutions
("Analytické řešení"), longer ones are solved numerically ("Numerické řešení",
cyclic coordinate descent: one angle per step), and every degree of freedom may
carry a range-of-motion limit ("Rozsah pohybu kloubů").

Two layers
----------
*Cores on plain arrays.* :func:`two_bone` takes the three joint positions of a
limb (any leading batch shape, 10⁵ solves in one call); a :class:`Chain` holds a
serial chain as offsets, rest rotations and a list of one-angle degrees of
freedom (:class:`Hinge`, :class:`Ball` = three hinges x, y, z) and :func:`ccd`,
:func:`dls`, :func:`fabrik` and :func:`arm7` solve it for a batch of targets.

*Skeletons.* Every solver also accepts an :class:`animlib.skeleton.Skeleton`
with a ``pose`` and an ``end`` joint (the chain is ``skeleton.chain(end, start)``)
and then returns the whole pose with the chain's local rotations replaced. The
DOF angles are measured from the *bind* rotations; the pose's rotations are first
expressed in them (Ball: intrinsic x-y-z angles; Hinge: the twist about its axis —
any other part of that joint's rotation is dropped) and clamped into the limits.
The chain's joints must have uniform scale.

Conventions
-----------
- Quaternions ``(w, x, y, z)``, Hamilton product; matrices act on column
  vectors ``v' = M v``; radians; lengths in the skeleton's units.
- The local rotation of a chain joint is ``rest · R(a₁, θ₁) · R(a₂, θ₂) …`` —
  the rest rotation (a skeleton's bind rotation) followed by its DOF rotations,
  in order, about axes given in the joint's rest frame. Limits ``lower ≤ θ ≤ upper``
  are per DOF; a :class:`Ball` is intrinsic x-y-z angles.
- The end effector is the origin of the chain's last joint plus an optional
  ``end_offset`` in that joint's frame. Solvers work in the frame of the chain's
  parent joint, so any transform above the chain (including scale) is honoured.
- Every solver returns an :class:`IKResult` with the angles (and pose),
  the final error, the iterations, ``converged`` and the error history. An
  unreachable target gives the chain stretched towards it and
  ``converged=False``; never NaN.

References
----------
- A. Aristidou, J. Lasenby, "FABRIK: A fast, iterative solver for the Inverse
  Kinematics problem", Graphical Models 73(5), 2011, doi:10.1016/j.gmod.2011.05.003.
- D. Tolani, A. Goswami, N. Badler, "Real-time inverse kinematics techniques for
  anthropomorphic limbs", Graphical Models 62(5), 2000, doi:10.1006/gmod.2000.0528.
- S. R. Buss, "Introduction to inverse kinematics with Jacobian transpose,
  pseudoinverse and damped least squares methods", 2004 (UCSD notes).
- C. Wampler, "Manipulator inverse kinematic solutions based on vector
  formulations and damped least-squares methods", IEEE SMC 16(1), 1986.
- L.-C. T. Wang, C. C. Chen, "A combined optimization method for solving the
  inverse kinematics problem of mechanical manipulators" (CCD), IEEE TRA 7(4), 1991.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from animlib._validate import as_float_array

__all__ = [
    "Hinge",
    "Ball",
    "Fixed",
    "Chain",
    "IKResult",
    "TwoBoneResult",
    "two_bone",
    "ccd",
    "ccd_step",
    "dls",
    "fabrik",
    "arm7",
    "chain_positions",
    "limit_violation",
]

_EPS = 1e-12
_LEVI_CIVITA = np.zeros((3, 3, 3))                  # ε_ijk: (a × b)_i = ε_ijk a_j b_k
_LEVI_CIVITA[[0, 1, 2], [1, 2, 0], [2, 0, 1]] = 1.0
_LEVI_CIVITA[[0, 2, 1], [2, 1, 0], [1, 0, 2]] = -1.0


# ------------------------------------------------------------------ small kernels

def _norm(v):
    return np.sqrt(np.einsum("...i,...i->...", v, v))


def _dot(a, b):
    return np.einsum("...i,...i->...", a, b)


def _unit(v, fallback=None):
    """``v / |v|``; where ``|v|`` is (nearly) zero take ``fallback`` (also normalised)."""
    n = _norm(v)[..., None]
    ok = n > 1e-12
    out = np.where(ok, v / np.where(ok, n, 1.0), 0.0)
    if fallback is not None:
        fb = np.broadcast_to(fallback, out.shape)
        fn = _norm(fb)[..., None]
        fb = np.where(fn > 1e-12, fb / np.where(fn > 1e-12, fn, 1.0), 0.0)
        out = np.where(ok, out, fb)
    return out


def _any_perpendicular(v):
    """A unit vector perpendicular to ``v`` (the least-aligned basis axis crossed with v)."""
    v = np.asarray(v, dtype=float)
    a = np.abs(v)
    basis = np.eye(3)[np.argmin(a, axis=-1)]
    return _unit(np.cross(v, basis), np.broadcast_to([1.0, 0.0, 0.0], v.shape))


def _perp_unit(v, axis, fallback=None):
    """Unit component of ``v`` perpendicular to the unit ``axis`` (with fallbacks)."""
    p = v - _dot(v, axis)[..., None] * axis
    fb = _any_perpendicular(axis) if fallback is None else \
        _unit(fallback - _dot(fallback, axis)[..., None] * axis, _any_perpendicular(axis))
    return _unit(p, fb)


def _axis_angle_matrix(axis, angle):
    """Rodrigues' rotation matrix about the unit ``axis`` (..., 3) by ``angle`` (...)."""
    axis = np.asarray(axis, dtype=float)
    angle = np.asarray(angle, dtype=float)
    x, y, z = axis[..., 0], axis[..., 1], axis[..., 2]
    c, s = np.cos(angle), np.sin(angle)
    C = 1.0 - c
    shape = np.broadcast_shapes(x.shape, c.shape)
    m = np.empty(shape + (3, 3))
    m[..., 0, 0] = c + x * x * C
    m[..., 0, 1] = x * y * C - z * s
    m[..., 0, 2] = x * z * C + y * s
    m[..., 1, 0] = y * x * C + z * s
    m[..., 1, 1] = c + y * y * C
    m[..., 1, 2] = y * z * C - x * s
    m[..., 2, 0] = z * x * C - y * s
    m[..., 2, 1] = z * y * C + x * s
    m[..., 2, 2] = c + z * z * C
    return m


def _cross(a, b):
    """Cross product along the last axis (faster than np.cross on small batches)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def _rotate_about(v, axis, angle):
    """Rotate vectors ``v`` about unit ``axis`` by ``angle`` (Rodrigues, no matrix)."""
    c = np.cos(angle)[..., None]
    s = np.sin(angle)[..., None]
    return v * c + _cross(axis, v) * s + axis * (_dot(axis, v)[..., None] * (1.0 - c))


def _min_rotation(a, b):
    """Smallest rotation matrix taking direction ``a`` to direction ``b`` (..., 3).

    Zero vectors give the identity; antipodal directions a half turn about an
    axis perpendicular to ``a``.
    """
    ua, ub = _unit(a), _unit(b)
    valid = (_norm(ua) > 0.5) & (_norm(ub) > 0.5)
    axis = np.cross(ua, ub)
    s = _norm(axis)
    c = _dot(ua, ub)
    ang = np.arctan2(s, c)
    axis = _unit(axis, _any_perpendicular(np.where(valid[..., None], ua, [1.0, 0.0, 0.0])))
    ang = np.where(valid, ang, 0.0)
    return _axis_angle_matrix(axis, ang)


def _frame(e1, e2_hint, e2_fallback):
    """Right-handed orthonormal frame (columns) from a first axis and a hint for the second."""
    e1 = _unit(e1, _any_perpendicular(e2_fallback))
    e2 = _perp_unit(e2_hint, e1, e2_fallback)
    e3 = np.cross(e1, e2)
    return np.stack([e1, e2, e3], axis=-1)


def _rotation_angle(m):
    """Rotation angle of rotation matrices (..., 3, 3), robust near 0 and π."""
    tr = np.trace(m, axis1=-2, axis2=-1)
    skew = np.stack([m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0],
                     m[..., 1, 0] - m[..., 0, 1]], axis=-1)
    return np.arctan2(0.5 * _norm(skew), 0.5 * (tr - 1.0))


def _rotation_log(m):
    """Rotation vector (axis·angle) of rotation matrices (..., 3, 3)."""
    ang = _rotation_angle(m)
    skew = np.stack([m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0],
                     m[..., 1, 0] - m[..., 0, 1]], axis=-1)
    s = _norm(skew)
    axis = np.where((s > 1e-9)[..., None], skew / np.where(s > 1e-9, s, 1.0)[..., None], 0.0)
    near_pi = (s <= 1e-9) & (ang > 1.0)
    if np.any(near_pi):
        # half turn: axis from the largest column of (M + I) / 2 = a aᵀ
        b = 0.5 * (m + np.eye(3))
        col = np.argmax(np.diagonal(b, axis1=-2, axis2=-1), axis=-1)
        a = np.take_along_axis(b, col[..., None, None], axis=-1)[..., 0]
        axis = np.where(near_pi[..., None], _unit(a), axis)
    return axis * ang[..., None]


def _euler_xyz_from_matrix(m):
    """Intrinsic x-y-z angles (a, b, c) with ``m = Rx(a) Ry(b) Rz(c)``, shape (..., 3)."""
    sb = np.clip(m[..., 0, 2], -1.0, 1.0)
    b = np.arcsin(sb)
    cb = np.sqrt(m[..., 0, 0] ** 2 + m[..., 0, 1] ** 2)
    gimbal = cb < 1e-9
    a = np.where(gimbal, np.arctan2(m[..., 2, 1], m[..., 1, 1]), np.arctan2(-m[..., 1, 2],
                                                                             m[..., 2, 2]))
    c = np.where(gimbal, 0.0, np.arctan2(-m[..., 0, 1], m[..., 0, 0]))
    return np.stack([a, b, c], axis=-1)


def _twist_angle(m, axis):
    """Angle of the twist of rotation ``m`` about unit ``axis`` (swing-twist split)."""
    p = _any_perpendicular(axis)
    q = np.einsum("...ij,...j->...i", m, np.broadcast_to(p, m.shape[:-1]))
    return np.arctan2(_dot(axis, np.cross(p, q)), _dot(p, q))


# -------------------------------------------------------------------- joint specs

@dataclass(frozen=True)
class Hinge:
    """One rotational DOF about ``axis`` (in the joint's rest frame), ``lower ≤ θ ≤ upper``.

    Parameters
    ----------
    axis : array_like, shape (3,)
        Rotation axis, normalised here.
    lower, upper : float
        Range of motion in radians (default unlimited, ±π).
    """

    axis: tuple = (0.0, 0.0, 1.0)
    lower: float = -np.pi
    upper: float = np.pi

    def dofs(self):
        a = as_float_array(self.axis, "Hinge.axis", trailing=(3,))
        n = float(np.linalg.norm(a))
        if a.shape != (3,) or n < 1e-12:
            raise ValueError(f"Hinge.axis: expected a non-zero 3-vector, got {self.axis!r}")
        if not self.lower <= self.upper:
            raise ValueError(f"Hinge: lower {self.lower} > upper {self.upper}")
        return [(a / n, float(self.lower), float(self.upper))]


@dataclass(frozen=True)
class Ball:
    """A ball joint as three hinges about the rest frame's x, y, z (intrinsic order).

    ``lower`` and ``upper`` give the range of each of the three angles (radians),
    the per-DOF limits of the lecture ("omezení jednotlivých stupňů volnosti").
    The default is unlimited.
    """

    lower: tuple = (-np.pi, -np.pi, -np.pi)
    upper: tuple = (np.pi, np.pi, np.pi)

    def dofs(self):
        lo = as_float_array(self.lower, "Ball.lower", trailing=(3,))
        hi = as_float_array(self.upper, "Ball.upper", trailing=(3,))
        bad = np.flatnonzero(lo > hi)
        if bad.size:
            i = int(bad[0])
            raise ValueError(f"Ball: lower[{i}] = {lo[i]} > upper[{i}] = {hi[i]}")
        return [(np.eye(3)[k], float(lo[k]), float(hi[k])) for k in range(3)]


@dataclass(frozen=True)
class Fixed:
    """A joint that does not rotate (zero DOF)."""

    def dofs(self):
        return []


# ------------------------------------------------------------------------- chain

@dataclass(frozen=True, eq=False)
class Chain:
    """A serial chain of joints for the solvers, on plain arrays.

    Parameters
    ----------
    offsets : array_like, shape (n, 3)
        Position of joint *i* in the frame of joint *i − 1*; joint 0's in the
        chain's base frame.
    joints : sequence of Hinge / Ball / Fixed, length n
        The degrees of freedom of each joint (default: a :class:`Ball` for every
        joint but the last, which is :class:`Fixed`).
    rest : array_like, shape (n, 3, 3), optional
        Rest rotation matrices (DOF angles are measured from them); default identity.
    end_offset : array_like, shape (3,), optional
        The end effector in the frame of the last joint; default its origin.
    cone : array_like, shape (n,), optional
        Maximum bend angle (radians) between bone *i* and its parent bone, used
        by :func:`fabrik` (``inf`` = unconstrained, the default).

    Attributes
    ----------
    dof_joint : ndarray of int, shape (m,)
        The joint each DOF belongs to (non-decreasing).
    dof_axis : ndarray, shape (m, 3)
    lower, upper : ndarray, shape (m,)
    """

    offsets: np.ndarray
    joints: tuple = None
    rest: np.ndarray = None
    end_offset: np.ndarray = None
    cone: np.ndarray = None
    dof_joint: np.ndarray = field(init=False)
    dof_axis: np.ndarray = field(init=False)
    lower: np.ndarray = field(init=False)
    upper: np.ndarray = field(init=False)

    def __post_init__(self):
        off = as_float_array(self.offsets, "offsets", trailing=(3,))
        if off.ndim != 2 or off.shape[0] < 1:
            raise ValueError(f"offsets: expected shape (n, 3) with n >= 1, got {off.shape}")
        n = off.shape[0]
        joints = self.joints
        if joints is None:
            joints = tuple([Ball()] * (n - 1) + [Fixed()])
        joints = tuple(joints)
        if len(joints) != n:
            raise ValueError(f"joints: expected {n} joint specs, got {len(joints)}")
        rest = np.broadcast_to(np.eye(3), (n, 3, 3)) if self.rest is None else \
            as_float_array(self.rest, "rest", trailing=(3, 3))
        if rest.shape != (n, 3, 3):
            raise ValueError(f"rest: expected shape ({n}, 3, 3), got {rest.shape}")
        eo = np.zeros(3) if self.end_offset is None else \
            as_float_array(self.end_offset, "end_offset", trailing=(3,))
        cone = np.full(n, np.inf) if self.cone is None else \
            np.broadcast_to(as_float_array(self.cone, "cone", finite=False), (n,)).copy()
        if np.any(np.isnan(cone)) or np.any(cone < 0):
            raise ValueError("cone: angles must be >= 0 (inf for no limit)")
        dj, ax, lo, hi = [], [], [], []
        for i, spec in enumerate(joints):
            if not hasattr(spec, "dofs"):
                raise ValueError(f"joints[{i}]: expected Hinge, Ball or Fixed, got {spec!r}")
            for a, lw, up in spec.dofs():
                dj.append(i)
                ax.append(a)
                lo.append(lw)
                hi.append(up)
        s = object.__setattr__
        s(self, "offsets", off.copy())
        s(self, "joints", joints)
        s(self, "rest", np.array(rest))
        s(self, "end_offset", eo.copy())
        s(self, "cone", cone)
        s(self, "dof_joint", np.array(dj, dtype=np.int64))
        s(self, "dof_axis", np.array(ax, dtype=float).reshape(-1, 3))
        s(self, "lower", np.array(lo, dtype=float))
        s(self, "upper", np.array(hi, dtype=float))
        # Forward kinematics as a product of 4×4 transforms, one per DOF:
        # C₀ = I, C_{k+1} = C_k · G_k · R(a_k, θ_k), where G_k is the constant
        # transform (offsets, rest rotations) between DOF k − 1's frame and DOF k's,
        # and R(a, θ) = I + sin θ K + (1 − cos θ) K² (K the cross-product matrix of
        # a). G_k R(a_k, θ_k) = G_k + sin θ (G_k K) + (1 − cos θ)(G_k K²) is built
        # for all DOFs in a few array operations; joint i's frame is
        # C_{J_i} · H_i, the effector C_m · H_end.
        m = len(dj)
        G = np.zeros((m, 4, 4))
        H = np.zeros((n, 4, 4))
        J = np.zeros(n, dtype=np.int64)
        T = np.eye(4)
        k = 0
        for i in range(n):
            step = np.eye(4)
            step[:3, :3] = rest[i]
            step[:3, 3] = off[i]
            T = T @ step
            while k < m and dj[k] == i:
                G[k] = T
                T = np.eye(4)
                k += 1
            H[i] = T
            J[i] = k
        end = np.eye(4)
        end[:3, 3] = eo
        T = T @ end
        K = np.zeros((m, 4, 4))
        for k, a in enumerate(ax):
            K[k, :3, :3] = [[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]]
        s(self, "_G", G)
        s(self, "_GK", G @ K)
        s(self, "_GK2", G @ K @ K)
        s(self, "_H", H)
        s(self, "_H_joint", J)
        s(self, "_H_end", T)
        s(self, "_axis_col", self.dof_axis[:, :, None])
        # joints without DOFs after the last DOF may carry rest rotations
        s(self, "_H_rot_identity", bool(np.all(H[:, :3, :3] == np.eye(3))
                                        and np.all(T[:3, :3] == np.eye(3))))

    @property
    def n_joints(self) -> int:
        return self.offsets.shape[0]

    @property
    def n_dofs(self) -> int:
        return self.dof_joint.shape[0]

    @property
    def lengths(self) -> np.ndarray:
        """Bone lengths: ``|offsets[1:]|`` and the end offset, shape (n,)."""
        return np.concatenate([_norm(self.offsets[1:]), [_norm(self.end_offset)]])

    @property
    def reach(self) -> float:
        """The largest distance from joint 0 to the end effector."""
        return float(self.lengths.sum())

    def zero(self, batch=()) -> np.ndarray:
        """DOF angles of the rest pose (clipped into the limits), shape (*batch, m)."""
        batch = (batch,) if np.isscalar(batch) else tuple(batch)
        z = np.clip(np.zeros(self.n_dofs), self.lower, self.upper)
        return np.broadcast_to(z, batch + (self.n_dofs,)).copy()

    def check_angles(self, theta, name="theta") -> np.ndarray:
        th = as_float_array(theta, name)
        if th.ndim == 0 or th.shape[-1] != self.n_dofs:
            raise ValueError(f"{name}: expected shape (..., {self.n_dofs}), got {th.shape}")
        return th

    def _frames(self, theta):
        """The DOF frames ``C`` (..., m + 1, 4, 4) of angles ``theta`` (..., m), ``C[..., 0] = I``.

        No validation: the solvers' inner loops call this with checked angles.
        """
        m = self.n_dofs
        if theta.ndim == 1:
            # one pose: 2-d products (np.dot has the smallest fixed cost)
            C = np.empty((m + 1, 4, 4))
            C[0] = np.eye(4)
            if m:
                L = np.sin(theta)[:, None, None] * self._GK
                L += self._G
                L += (1.0 - np.cos(theta))[:, None, None] * self._GK2
                for k in range(m):
                    np.dot(C[k], L[k], out=C[k + 1])
            return C
        lead = theta.shape[:-1]
        C = np.empty(lead + (m + 1, 4, 4))
        C[..., 0, :, :] = np.eye(4)
        if m:
            L = np.sin(theta)[..., None, None] * self._GK          # in place: large batches
            L += self._G
            L += (1.0 - np.cos(theta))[..., None, None] * self._GK2
            for k in range(m):
                np.matmul(C[..., k, :, :], L[..., k, :, :], out=C[..., k + 1, :, :])
        return C

    def _effector(self, C):
        """Effector position (..., 3) from the DOF frames of :meth:`_frames`."""
        return C[..., -1, :3, :] @ self._H_end[:, 3]

    def _pivots_axes(self, C):
        """DOF pivots and axes (..., m, 3) in the base frame from the DOF frames."""
        return C[..., 1:, :3, 3], (C[..., 1:, :3, :3] @ self._axis_col)[..., 0]

    def forward(self, theta):
        """Forward kinematics of the chain.

        Parameters
        ----------
        theta : ndarray, shape (..., m)

        Returns
        -------
        dict with
            ``positions`` (..., n, 3) joint origins, ``rotations`` (..., n, 3, 3)
            joint frames (after their DOFs), ``pivots`` (..., m, 3) and ``axes``
            (..., m, 3) of the DOFs in the base frame, ``effector`` (..., 3) and
            ``effector_rotation`` (..., 3, 3).
        """
        theta = np.asarray(theta, dtype=float)
        C = self._frames(theta)
        CJ = C[..., self._H_joint, :3, :]                       # (..., n, 3, 4)
        pos = np.einsum("...nij,nj->...ni", CJ, self._H[:, :, 3])
        rots = CJ[..., :3] if self._H_rot_identity else CJ[..., :3] @ self._H[:, :3, :3]
        E = C[..., -1, :3, :]
        eff_rot = E[..., :3] if self._H_rot_identity else E[..., :3] @ self._H_end[:3, :3]
        piv, axes = self._pivots_axes(C)
        return {"positions": pos, "rotations": rots, "pivots": piv, "axes": axes,
                "effector": E @ self._H_end[:, 3], "effector_rotation": eff_rot}


def chain_positions(chain: Chain, theta) -> np.ndarray:
    """Joint origins and the end effector, shape (..., n + 1, 3), in the base frame."""
    f = chain.forward(chain.check_angles(theta))
    return np.concatenate([f["positions"], f["effector"][..., None, :]], axis=-2)


def _project_angle(x, lo, hi):
    """Closest angle to ``x`` (modulo 2π) inside ``[lo, hi]``.

    A range of 2π or more is a joint without a limit: the angle is only wrapped
    into ``[lo, lo + 2π)``. Otherwise an angle in the forbidden arc goes to the
    nearer end of the range, measured around the circle — the right clamp for
    a one-angle step, whose objective is periodic.
    """
    two_pi = 2.0 * np.pi
    y = lo + np.mod(x - lo, two_pi)
    full = (hi - lo) >= two_pi - 1e-12
    to_hi = y - hi
    to_lo = lo + two_pi - y
    clamped = np.where(y <= hi, y, np.where(to_hi <= to_lo, hi, lo))
    return np.where(full, y, clamped)


def _limit_angles(x, lo, hi):
    """Continuous-step limit: wrap joints without a limit, clip the others."""
    full = (hi - lo) >= 2.0 * np.pi - 1e-12
    return np.where(full, lo + np.mod(x - lo, 2.0 * np.pi), np.clip(x, lo, hi))


def limit_violation(chain: Chain, theta) -> np.ndarray:
    """How far each DOF angle lies outside its range (0 inside), shape (..., m), radians."""
    th = chain.check_angles(theta)
    return np.maximum(chain.lower - th, 0.0) + np.maximum(th - chain.upper, 0.0)


# ------------------------------------------------------------------------ results

@dataclass
class IKResult:
    """What every solver returns.

    Attributes
    ----------
    angles : ndarray, shape (..., m)
        DOF angles of the chain (radians).
    positions : ndarray, shape (..., n + 1, 3)
        Joint origins and end effector in the chain's base frame.
    error : ndarray, shape (...)
        Final end-effector distance to the target (base-frame units).
    iterations : ndarray of int, shape (...)
        Iterations (sweeps) used per solve.
    converged : ndarray of bool, shape (...)
        ``error <= tol`` (and the rotation error within ``rot_tol`` where asked).
    history : ndarray, shape (iterations + 1, ...)
        The end-effector error before each iteration (the convergence curve).
    pose : Pose or None
        The skeleton's whole pose with the chain's rotations replaced (skeleton calls).
    chain : Chain
    rotation_error : ndarray or None
        Final angle (radians) between effector and target rotation, where one was given.
    """

    angles: np.ndarray
    positions: np.ndarray
    error: np.ndarray
    iterations: np.ndarray
    converged: np.ndarray
    history: np.ndarray
    chain: Chain
    pose: object = None
    rotation_error: np.ndarray = None
    joints: np.ndarray = None

    def __repr__(self) -> str:
        e = np.asarray(self.error)
        return (f"IKResult(solves={e.size}, converged={int(np.sum(self.converged))}/{e.size}, "
                f"max error={float(np.max(e)) if e.size else 0.0:.3g}, "
                f"max iterations={int(np.max(self.iterations)) if e.size else 0})")


# ---------------------------------------------------------------- skeleton glue

def _is_skeleton(obj) -> bool:
    return hasattr(obj, "parents") and hasattr(obj, "chain") and hasattr(obj, "bind")


class _SkeletonProblem:
    """A chain cut out of a skeleton pose, and the way back to a pose."""

    def __init__(self, skeleton, pose, end, start, joints, end_offset, root_transform, n=None):
        from animlib import quaternion as quat
        from animlib.skeleton import Pose, forward_kinematics

        self.quat = quat
        if end is None:
            raise ValueError("end: the end joint of the chain is required with a skeleton")
        pose = skeleton.bind if pose is None else pose
        if not isinstance(pose, Pose):
            raise ValueError(f"pose: expected a Pose, got {type(pose).__name__}")
        if pose.shape != ():
            raise ValueError(f"pose: expected a single pose (no frame axes), got frames "
                             f"{pose.shape}")
        idx = skeleton.chain(end, start)
        if n is not None:
            if idx.size < n:
                raise ValueError(f"end: the chain to {end!r} has {idx.size} joints, needs {n}")
            idx = idx[-n:]
        self.skeleton, self.pose, self.idx = skeleton, pose, idx
        model = forward_kinematics(skeleton, pose, root_transform)
        parent = int(skeleton.parents[idx[0]])
        if parent >= 0:
            base = model[parent]
        elif root_transform is not None:
            base = np.asarray(root_transform, dtype=float)
        else:
            base = np.eye(4)
        self.base = base
        self.base_inv = np.linalg.inv(base)
        scale = pose.scale[idx]
        if np.any(np.abs(scale - scale[:, :1]) > 1e-9 * np.maximum(1.0, np.abs(scale))):
            bad = int(np.flatnonzero(np.any(np.abs(scale - scale[:, :1]) > 1e-9, axis=1))[0])
            raise ValueError(f"pose: joint {skeleton.names[idx[bad]]!r} in the chain has a "
                             f"non-uniform scale {scale[bad]}; IK needs uniform scale on the chain")
        s = np.cumprod(scale[:, 0])
        offsets = pose.translation[idx].copy()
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
        self.chain = Chain(offsets, specs, quat.to_matrix(rest_q), eo)
        self.local_q = pose.rotation[idx]
        self.theta0 = self._angles_from_rotations(quat.to_matrix(self.local_q))

    def _angles_from_rotations(self, local_m):
        ch = self.chain
        rel = np.swapaxes(ch.rest, -1, -2) @ local_m
        th = np.zeros(ch.n_dofs)
        for i, spec in enumerate(ch.joints):
            k = np.flatnonzero(ch.dof_joint == i)
            if isinstance(spec, Ball):
                th[k] = _euler_xyz_from_matrix(rel[i])
            elif isinstance(spec, Hinge):
                th[k] = _twist_angle(rel[i], ch.dof_axis[k[0]])
        return np.clip(th, ch.lower, ch.upper)

    def target(self, t, name="target"):
        t = as_float_array(t, name, trailing=(3,))
        return np.einsum("ij,...j->...i", self.base_inv[:3, :3], t) + self.base_inv[:3, 3]

    def target_rotation(self, q):
        m = self.quat.to_matrix(as_float_array(q, "target_rotation", trailing=(4,)))
        return self.base_inv[:3, :3] @ m

    def finish(self, res: IKResult) -> IKResult:
        quat = self.quat
        th = res.angles
        if th.ndim != 1:
            raise ValueError("target: a skeleton call solves one target (shape (3,))")
        ch = self.chain
        local = np.array(ch.rest)
        for k in range(ch.n_dofs):
            i = ch.dof_joint[k]
            local[i] = local[i] @ _axis_angle_matrix(ch.dof_axis[k], th[k])
        q = quat.from_matrix(local)
        q = np.where((_dot(q, self.local_q) < 0)[..., None], -q, q)
        moved = np.array([isinstance(s, (Ball, Hinge)) for s in ch.joints])
        rot = self.pose.rotation.copy()
        rot[self.idx[moved]] = q[moved]
        res.pose = self.pose.replace(rotation=rot)
        res.joints = self.idx
        # positions back to the skeleton's model (or world) frame
        p = res.positions
        res.positions = np.einsum("ij,...j->...i", self.base[:3, :3], p) + self.base[:3, 3]
        return res


def _setup(subject, pose, end, start, joints, end_offset, root_transform, theta, n=None):
    if _is_skeleton(subject):
        prob = _SkeletonProblem(subject, pose, end, start, joints, end_offset, root_transform, n)
        th = prob.theta0 if theta is None else prob.chain.check_angles(theta)
        return prob.chain, th, prob
    if not isinstance(subject, Chain):
        raise ValueError(f"chain: expected a Chain or a Skeleton, got {type(subject).__name__}")
    return subject, theta, None


def _batch(chain, target, theta, name="target"):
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
    return t, th, lead


def _check_iter(max_iter, tol):
    if not (isinstance(max_iter, (int, np.integer)) and max_iter >= 0):
        raise ValueError(f"max_iter: expected a non-negative integer, got {max_iter!r}")
    if not (np.isfinite(tol) and tol >= 0):
        raise ValueError(f"tol: expected a finite value >= 0, got {tol!r}")


def _result(chain, th, t, iters, hist, tol, prob, rot_err=None, rot_tol=None, f=None):
    if f is None:
        f = chain.forward(th)
    err = _norm(f["effector"] - t)
    conv = err <= tol
    if rot_err is not None:
        conv = conv & (rot_err <= rot_tol)
    pos = np.concatenate([f["positions"], f["effector"][..., None, :]], axis=-2)
    res = IKResult(th, pos, err, iters, conv, np.stack(hist), chain, rotation_error=rot_err)
    return prob.finish(res) if prob is not None else res


# ------------------------------------------------------------------------- CCD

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


class _ArrayOps:
    """The few functions a CCD sweep calls, on arrays of a batch of solves."""

    cos = staticmethod(np.cos)
    sin = staticmethod(np.sin)
    mod = staticmethod(np.mod)
    project = staticmethod(_project_angle)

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


def _ccd_one(chain, th, t, tol, max_iter, damping, max_step, accelerate, limits):
    """:func:`ccd` for one target on Python floats: angles (m,), iterations, history."""
    lo, hi, full = limits
    two_pi, pi = 2.0 * math.pi, math.pi
    tt = t.tolist()
    th = th.tolist()
    C = chain._frames(np.array(th))
    hist = []
    omega = 1.0
    it = 0
    for sweep in range(max_iter + 1):
        e = chain._effector(C).tolist()
        err = math.sqrt((e[0] - tt[0]) ** 2 + (e[1] - tt[1]) ** 2 + (e[2] - tt[2]) ** 2)
        hist.append(err)
        if sweep == max_iter or not err > tol:
            break
        it += 1
        piv, axs = chain._pivots_axes(C)
        new = list(th)
        e = _ccd_sweep(new, e, piv.tolist(), axs.tolist(), tt, lo, hi, full, damping,
                       max_step, _ScalarOps)
        if accelerate:
            # the pattern move of the batch path, one DOF at a time
            cand = []
            for k in range(len(new)):
                x = new[k] + omega * ((new[k] - th[k] + pi) % two_pi - pi)
                cand.append(lo[k] + (x - lo[k]) % two_pi if full[k] else min(max(x, lo[k]), hi[k]))
            Cc = chain._frames(np.array(cand))
            ec = chain._effector(Cc).tolist()
            dc = [a - b for a, b in zip(ec, tt, strict=True)]
            ds = [a - b for a, b in zip(e, tt, strict=True)]
            if (dc[0] * dc[0] + dc[1] * dc[1] + dc[2] * dc[2]
                    < ds[0] * ds[0] + ds[1] * ds[1] + ds[2] * ds[2]):
                th, C, omega = cand, Cc, min(2.0 * omega, 64.0)
                continue
            omega = 1.0
        th = new
        C = chain._frames(np.array(th))
    return np.array(th), it, np.array(hist)


def ccd(subject, target, *, pose=None, end=None, start=None, joints=None, end_offset=None,
        root_transform=None, theta=None, tol=1e-4, max_iter=200, damping=1.0,
        max_step=None, accelerate=True) -> IKResult:
    """Cyclic coordinate descent with per-DOF joint limits.

    One sweep visits the DOFs from the end effector towards the root and changes
    *one angle per step* (the lecture's "Změnit pouze jeden úhel v jednom kroku"):
    the angle that best turns the effector towards the target about that DOF's
    axis, scaled by ``damping``, capped at ``max_step`` and clamped into
    ``[lower, upper]``; where the effector or the target lies on the DOF's axis
    (as :func:`ccd_step`) the angle is left as it is. Only joints distal to a DOF
    move when it turns, so one forward-kinematics pass per sweep suffices.
    Vectorised over a batch of targets; solves that have converged stop changing.
    A single target runs the same arithmetic on Python floats (numpy's fixed cost
    per call would dominate a batch of one), so one call per target gives the
    batch's iterations and angles (to rounding).

    Parameters
    ----------
    subject : Chain or Skeleton
        With a skeleton, also give ``pose`` (default its bind pose) and ``end``
        (name or index); ``start`` (default the root) is the first joint that moves;
        ``joints`` maps joint names to :class:`Hinge` / :class:`Ball` / :class:`Fixed`
        (default Ball for all but the end joint).
    target : array_like, shape (..., 3)
        Target position(s) for the end effector (model/world frame for a
        skeleton, the chain's base frame for a Chain).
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
        After each sweep, try a Hooke–Jeeves *pattern move* (R. Hooke, T. A.
        Jeeves, J. ACM 8(2), 1961): a step of ω times the sweep's change (ω
        doubling while it helps, up to 64), kept only where it lowers the error.
        Near full extension plain CCD creeps; this cuts its long tail of sweeps
        (on the benchmark chain the worst case from ~2000 to ~150). ``False``
        gives the textbook CCD.

    Returns
    -------
    IKResult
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
    t, th, lead = _batch(chain, target, theta)
    m = chain.n_dofs
    tf = t.reshape(-1, 3)
    n_solves = tf.shape[0]
    thf = th.reshape(n_solves, m)
    err = np.zeros(n_solves)
    iters = np.zeros(n_solves, dtype=np.int64)
    hist = []
    idx = np.arange(n_solves)              # the solves still running (compacted batch)
    omega = np.ones(n_solves)
    lo, hi = chain.lower, chain.upper
    full = (hi - lo) >= 2.0 * np.pi - 1e-12
    limits = (lo.tolist(), hi.tolist(), full.tolist())
    if n_solves == 1:
        # one solve: the sweeps run on Python floats (numpy's fixed cost per call
        # would dominate a batch of one); the same arithmetic as the batch path
        th1, it, hist = _ccd_one(chain, thf[0], tf[0], tol, max_iter, damping, max_step,
                                 accelerate, limits)
        return _result(chain, th1.reshape(lead + (m,)), t, np.reshape(it, lead),
                       hist.reshape((-1,) + lead), tol, prob)
    sub, tt = thf, tf
    C = chain._frames(sub)
    for sweep in range(max_iter + 1):
        e = chain._effector(C)
        err[idx] = _norm(e - tt)
        hist.append(err.reshape(lead).copy())
        keep = err[idx] > tol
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
            # Hooke–Jeeves pattern move: near full extension CCD creeps in one
            # direction; try a longer step along this sweep's change and keep it
            # only where it lowers the error. Both poses' frames in one call.
            delta = np.mod(new - sub + np.pi, 2.0 * np.pi) - np.pi
            w = omega[idx][:, None]
            cand = _limit_angles(new + w * delta, lo, hi)
            nb = new.shape[0]
            both = chain._frames(np.concatenate([new, cand]))
            ec = chain._effector(both[nb:])
            better = _dot(ec - tt, ec - tt) < _dot(e - tt, e - tt)
            sub = np.where(better[:, None], cand, new)
            C = np.where(better[:, None, None, None], both[nb:], both[:nb])
            omega[idx] = np.where(better, np.minimum(2.0 * omega[idx], 64.0), 1.0)
        else:
            sub = new
            C = chain._frames(sub)
        thf[idx] = sub
    th = thf.reshape(lead + (m,))
    iters = iters.reshape(lead)
    return _result(chain, th, t, iters, hist, tol, prob)


# ------------------------------------------------------------------------- DLS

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
    target_rotation : array_like, optional
        Also reach this rotation of the end joint: a quaternion ``(..., 4)`` with a
        skeleton (model/world frame), a matrix ``(..., 3, 3)`` with a Chain (base frame).
    tol, rot_tol : float
        Convergence thresholds on the position error and the rotation angle error.
    max_iter : int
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
        w = None if G is None else _rotation_log(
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


# ---------------------------------------------------------------------- FABRIK

def _cone_clamp(d, ref, cone):
    """Rotate unit directions ``d`` towards unit ``ref`` until their angle is ≤ ``cone``."""
    c = np.clip(_dot(d, ref), -1.0, 1.0)
    ang = np.arccos(c)
    over = ang > cone
    if not np.any(over):
        return d
    perp = _perp_unit(d, ref, None)
    cc = np.where(np.isfinite(cone), cone, 0.0)
    lim = ref * np.cos(cc)[..., None] + perp * np.sin(cc)[..., None]
    return np.where(over[..., None], lim, d)


def fabrik(subject, target, *, pose=None, end=None, start=None, joints=None, end_offset=None,
           root_transform=None, theta=None, tol=1e-4, max_iter=200, cone=None,
           root_direction=None) -> IKResult:
    """FABRIK — forward and backward reaching IK (Aristidou & Lasenby 2011), with cones.

    Works on joint positions: the *forward* pass puts the effector on the target
    and walks to the root keeping each bone's length; the *backward* pass puts the
    root back and walks out again. Constraint: in the backward pass each bone's
    direction is kept within ``cone[i]`` radians of its parent bone (the first
    bone of ``root_direction``, default its rest direction) — a ball-joint limit.
    An unreachable target gives the chain stretched straight towards it. The
    positions are then turned into joint rotations by the smallest rotation of
    each bone (twist kept); those angles are expressed as the chain's DOFs
    (Ball joints; Hinge limits are not imposed by this solver).

    Parameters
    ----------
    subject, target, pose, end, start, joints, end_offset, root_transform, theta
        As in :func:`ccd`.
    cone : array_like, shape (n,), optional
        Maximum bend per joint (default ``chain.cone``, unconstrained).
    root_direction : array_like, shape (3,), optional
        Reference direction for the first bone's cone (base frame).

    Returns
    -------
    IKResult
        ``positions`` are the solved positions; ``angles`` their DOF angles.
    """
    chain, theta, prob = _setup(subject, pose, end, start, joints, end_offset, root_transform,
                                theta)
    if prob is not None:
        target = prob.target(target)
    _check_iter(max_iter, tol)
    if any(isinstance(j, Hinge) for j in chain.joints):
        raise ValueError("joints: fabrik supports Ball and Fixed joints (cone limits), not Hinge")
    t, th, lead = _batch(chain, target, theta)
    f0 = chain.forward(th)
    P = np.concatenate([f0["positions"], f0["effector"][..., None, :]], axis=-2)  # (..., n+1, 3)
    L = _norm(np.diff(P, axis=-2))                                               # (..., n)
    nb = L.shape[-1]
    cone = chain.cone if cone is None else np.broadcast_to(
        as_float_array(cone, "cone", finite=False), (chain.n_joints,))
    if np.any(np.isnan(cone)) or np.any(cone < 0):
        raise ValueError("cone: angles must be >= 0 (inf for no limit)")
    # rest directions of each bone (used as the fallback for zero-length pulls)
    rest_dir = _unit(np.diff(chain_positions(chain, chain.zero()), axis=-2),
                     np.array([1.0, 0.0, 0.0]))
    rd = rest_dir[0] if root_direction is None else _unit(
        as_float_array(root_direction, "root_direction", trailing=(3,)))
    root = P[..., 0, :].copy()
    total = L.sum(axis=-1)
    dist = _norm(t - root)
    far = dist >= total
    iters = np.zeros(lead, dtype=np.int64)
    hist = [_norm(P[..., -1, :] - t)]
    for _ in range(max_iter):
        err = hist[-1]
        active = (err > tol)
        if not np.any(active):
            break
        iters = iters + active
        Q = P.copy()
        # forward: from the effector to the root
        Q[..., -1, :] = t
        for i in range(nb - 1, -1, -1):
            d = _unit(Q[..., i, :] - Q[..., i + 1, :], -rest_dir[i])
            Q[..., i, :] = Q[..., i + 1, :] + L[..., i, None] * d
        # backward: from the root out, with cone limits
        Q[..., 0, :] = root
        prev = np.broadcast_to(rd, root.shape)
        for i in range(nb):
            d = _unit(Q[..., i + 1, :] - Q[..., i, :], prev)
            if np.isfinite(cone[i]):
                d = _cone_clamp(d, prev, cone[i])
            Q[..., i + 1, :] = Q[..., i, :] + L[..., i, None] * d
            prev = np.where((L[..., i, None] > 1e-12), d, prev)
        # unreachable: straight towards the target (cones are then satisfied)
        if np.any(far):
            u = _unit(t - root, rd)
            along = np.concatenate([np.zeros(lead + (1,)), np.cumsum(L, axis=-1)], axis=-1)
            straight = root[..., None, :] + along[..., None] * u[..., None, :]
            if np.isfinite(cone[0]):
                straight = np.where(
                    (np.arccos(np.clip(_dot(u, rd), -1, 1)) <= cone[0])[..., None, None],
                    straight, Q)
            Q = np.where(far[..., None, None], straight, Q)
        P = np.where(active[..., None, None], Q, P)
        hist.append(_norm(P[..., -1, :] - t))
    th = _angles_from_positions(chain, th, P)
    res = _result(chain, th, t, iters, hist, tol, prob)
    return res


def _angles_from_positions(chain, th, P):
    """DOF angles that put the chain's joints at positions ``P`` (smallest bone rotations)."""
    f = chain.forward(th)
    n = chain.n_joints
    lead = th.shape[:-1]
    Rp = np.broadcast_to(np.eye(3), lead + (3, 3))
    out = th.copy()
    for i in range(n):
        Wi = Rp @ chain.rest[i]
        k = np.flatnonzero(chain.dof_joint == i)
        # current joint frame after its DOFs (from the old angles), re-parented
        cur = Wi.copy()
        for kk in k:
            cur = cur @ _axis_angle_matrix(chain.dof_axis[kk], th[..., kk])
        child = chain.offsets[i + 1] if i + 1 < n else chain.end_offset
        if k.size and np.linalg.norm(child) > 1e-12:
            have = np.einsum("...ij,j->...i", cur, child)
            want = P[..., i + 1, :] - P[..., i, :]
            cur = _min_rotation(have, want) @ cur
            rel = np.swapaxes(Wi, -1, -2) @ cur
            spec = chain.joints[i]
            if isinstance(spec, Ball):
                out[..., k] = _euler_xyz_from_matrix(rel)
        Rp = cur
    del f
    return np.clip(out, chain.lower, chain.upper)


# -------------------------------------------------------------------- two-bone

@dataclass
class TwoBoneResult:
    """The analytic two-bone solution, for a batch of limbs.

    Attributes
    ----------
    root_rotation, mid_rotation : ndarray, shape (..., 3, 3)
        World-space *delta* rotations: the root joint's frame becomes
        ``root_rotation @ W_root`` and the mid joint's ``root_rotation @
        mid_rotation @ W_mid`` (``mid_rotation`` acts about the old mid position).
    mid, end : ndarray, shape (..., 3)
        New positions of the mid joint (elbow/knee) and of the end (wrist/ankle).
    reached : ndarray of bool, shape (...)
        ``|end − target| ≤ tol``.
    error : ndarray, shape (...)
        ``|end − target|``.
    pose, converged, iterations
        Set by the skeleton form (``converged`` equals ``reached``; 0 iterations).
    """

    root_rotation: np.ndarray
    mid_rotation: np.ndarray
    mid: np.ndarray
    end: np.ndarray
    reached: np.ndarray
    error: np.ndarray
    pose: object = None
    converged: np.ndarray = None
    iterations: np.ndarray = None


def _two_bone_core(a, b, c, t, pole, soft, tol):
    ab, bc = b - a, c - b
    l1, l2 = _norm(ab), _norm(bc)
    at = t - a
    d = _norm(at)
    dmax = l1 + l2
    dmin = np.abs(l1 - l2)
    # soft limit (exponential approach to full extension) so the end does not snap
    if soft > 0:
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
    n_bend = _unit(np.cross(ab, bc), _unit(np.cross(ac, pole - a), _any_perpendicular(ab + bc)))
    mid_R = _axis_angle_matrix(n_bend, theta_new - theta_old)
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
    target : array_like, shape (..., 3)
    pole : array_like, shape (..., 3)
        A point on the side the mid joint should point to (e.g. in front of the
        knee). Default: keep the current bend plane.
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
        give finite results.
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
        pole = b + (b - 0.5 * (a + c))
    p = as_float_array(pole, "pole", trailing=(3,))
    lead = np.broadcast_shapes(a.shape, b.shape, c.shape, t.shape, p.shape)
    a, b, c, t, p = (np.broadcast_to(x, lead) for x in (a, b, c, t, p))
    root_R, mid_R, b_out, c_out, ok, err = _two_bone_core(a, b, c, t, p, soft, tol)
    return TwoBoneResult(root_R, mid_R, b_out, c_out, ok, err)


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
    model = forward_kinematics(skeleton, pose, root_transform)      # (..., J, 4, 4)
    a, b, c = model[..., ia, :3, 3], model[..., ib, :3, 3], model[..., ic, :3, 3]
    res = two_bone(a, target, pole, mid=b, end=c, soft=soft, tol=tol)
    lead = res.mid.shape[:-1]
    if lead != pose.shape:
        raise ValueError(f"target: shape {np.shape(target)} does not match the pose's frames "
                         f"{pose.shape}")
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
    la = _orthonormal(np.linalg.solve(Wp, Wa_new))
    lb = _orthonormal(np.linalg.solve(Wa_new, Wb_new))
    q = quat.from_matrix(np.stack([la, lb], axis=-3))                 # (..., 2, 4)
    old = pose.rotation[..., [ia, ib], :]
    q = np.where((_dot(q, old) < 0)[..., None], -q, q)
    rot = pose.rotation.copy()
    rot[..., ia, :], rot[..., ib, :] = q[..., 0, :], q[..., 1, :]
    res.pose = pose.replace(rotation=rot)
    res.converged = res.reached
    res.iterations = np.zeros(lead, dtype=np.int64)
    return res


def _orthonormal(m):
    u, _, vt = np.linalg.svd(m)
    return u @ vt


# ------------------------------------------------------------------ 7-DOF arm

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
    Rh = _axis_angle_matrix(h, elbow)                              # (..., 3, 3)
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
    sh = _euler_xyz_from_matrix(Rs)
    Ww_pre = Ws @ (R1 @ Rh)[..., None, :, :] @ R2
    if G is None:
        wr = np.broadcast_to(theta_prev[..., None, 4:7], phi.shape + (3,))
    else:
        wr = _euler_xyz_from_matrix(np.swapaxes(Ww_pre, -1, -2) @ G[..., None, :, :])
    el = np.broadcast_to(elbow[..., None, None], phi.shape + (1,))
    return np.concatenate([sh, el, wr], axis=-1)


def arm7(subject, target, target_rotation=None, *, swivel=0.0, pole=None, pose=None, end=None,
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
        Wrist position.
    target_rotation : array_like, optional
        Wrist rotation: quaternion (..., 4) with a skeleton, matrix (..., 3, 3)
        with a Chain. Default: keep the wrist's angles.
    pole : array_like, shape (3,), optional
        Direction (base frame) the elbow points to at φ = 0; default −y (down).

    Returns
    -------
    IKResult
        With ``angles`` (..., 7) ordered shoulder x, y, z, elbow, wrist x, y, z,
        ``swivel`` added as an attribute.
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
    t = np.broadcast_to(t, lead + (3,))
    if G is not None:
        G = np.broadcast_to(G, lead + (3, 3))
    th_prev = np.broadcast_to(chain.zero() if theta is None else chain.check_angles(theta),
                              lead + (7,))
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
        rot_err = _rotation_angle(np.swapaxes(f["effector_rotation"], -1, -2) @ G)
    hist = [_norm(chain._effector(chain._frames(th_prev)) - t), _norm(f["effector"] - t)]
    res = _result(chain, th, t, np.zeros(lead, dtype=np.int64), hist, tol, prob, rot_err,
                  rot_tol, f)
    res.swivel = phi_sel
    return res
