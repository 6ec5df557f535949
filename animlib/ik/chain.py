"""Serial chains for the IK solvers: joint specs, the :class:`Chain`, its FK and limits.

A chain joint's local rotation is ``rest · R(a₁, θ₁) · R(a₂, θ₂) …``: its rest
rotation followed by its DOF rotations, in order, about axes given in the
joint's rest frame; limits ``lower ≤ θ ≤ upper`` are per DOF.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import NamedTuple

import numpy as np

from animlib._validate import as_float_array

from ._kernels import _norm

__all__ = ["Hinge", "Ball", "Fixed", "Chain", "chain_positions", "limit_violation",
           "project_angle", "random_chain"]


_I4 = np.eye(4)


class _Scalars(NamedTuple):
    """Per-chain constants of the solvers' one-target paths (see :attr:`Chain._scalars`)."""

    lower: list                 # the limits, as Python floats
    upper: list
    full: list                  # DOFs without a limit (range >= 2π), as Python bools
    full_array: np.ndarray      # the same, (m,) bool (read-only)
    zero: np.ndarray            # the rest pose of :meth:`Chain.zero`, (m,) (read-only)
    zero_list: list             # the same, as Python floats
    zero_frames: np.ndarray     # its DOF frames (:meth:`Chain._frames`), (m + 1, 4, 4) (read-only)
    root: list                  # joint 0's position in the base frame (x, y, z)
    inert: list                 # DOFs that cannot move the effector in any pose (indices)
    end_column: np.ndarray      # ``_H_end[:, 3]``, (4,): the effector of the last DOF frame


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
        """The joint's degrees of freedom.

        Returns
        -------
        list of (ndarray (3,), float, float)
            One entry: the unit axis in the joint's frame and the limits in radians.
        """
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
        """The joint's degrees of freedom: rotations about x, then y, then z.

        Returns
        -------
        list of (ndarray (3,), float, float)
            Three entries: the unit axis in the joint's frame and the limits in radians.
        """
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
        """The joint's degrees of freedom: none.

        Returns
        -------
        list
            An empty list.
        """
        return []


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
    rest : array_like, shape (n, 3, 3), optional, keyword-only
        Rest rotation matrices (DOF angles are measured from them); default identity.
    end_offset : array_like, shape (3,), optional, keyword-only
        The end effector in the frame of the last joint; default its origin.
    cone : array_like, shape (n,), optional, keyword-only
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
    rest: np.ndarray = field(default=None, kw_only=True)
    end_offset: np.ndarray = field(default=None, kw_only=True)
    cone: np.ndarray = field(default=None, kw_only=True)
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
        s(self, "_reach", float(self.lengths.sum()))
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
        return self._reach

    @cached_property
    def _scalars(self) -> _Scalars:
        """Constants of the chain that a one-target solve would otherwise rebuild on every
        call (limits as lists, the rest pose and its frames, …); computed once, on first
        use: a chain does not change after construction."""
        full = (self.upper - self.lower) >= 2.0 * np.pi - 1e-12
        zero = np.clip(np.zeros(self.n_dofs), self.lower, self.upper)
        frames = self._frames(zero)
        end = self._H_end[:, 3].copy()
        for a in (full, zero, frames, end):
            a.flags.writeable = False
        # the last DOFs whose axis the effector lies on (or whose pivot it is) in every pose,
        # e.g. a twist about the last bone: q is the effector in DOF k's frame, which the
        # inert DOFs after k do not move
        inert = []
        q = self._H_end[:3, 3]
        for k in range(self.n_dofs - 1, -1, -1):
            if _norm(np.cross(self.dof_axis[k], q)) > 1e-12 * max(self._reach, 1e-300):
                break
            inert.append(k)
            q = self._G[k, :3, :3] @ q + self._G[k, :3, 3]
        return _Scalars(self.lower.tolist(), self.upper.tolist(), full.tolist(), full, zero,
                        zero.tolist(), frames, self.offsets[0].tolist(), inert[::-1], end)

    def zero(self, *, shape=()) -> np.ndarray:
        """DOF angles of the rest pose (zero, clipped into the limits).

        Parameters
        ----------
        shape : int or tuple of int, optional
            Leading shape (e.g. ``(F,)``); default none.

        Returns
        -------
        ndarray, shape (*shape, m)
        """
        shape = (shape,) if np.isscalar(shape) else tuple(shape)
        z = np.clip(np.zeros(self.n_dofs), self.lower, self.upper)
        return np.broadcast_to(z, shape + (self.n_dofs,)).copy()

    def check_angles(self, theta, *, name="theta") -> np.ndarray:
        """Validate DOF angles: finite floats with a last axis of length m.

        Parameters
        ----------
        theta : array_like, shape (..., m)
        name : str
            The argument's name in the error message.

        Returns
        -------
        ndarray, shape (..., m)

        Raises
        ------
        ValueError
            On a wrong last axis or non-finite values.
        """
        th = as_float_array(theta, name)
        if th.ndim == 0 or th.shape[-1] != self.n_dofs:
            raise ValueError(f"{name}: expected shape (..., {self.n_dofs}), got {th.shape}")
        return th

    def _frames(self, theta):
        """The DOF frames ``C`` (..., m + 1, 4, 4) of angles ``theta`` (..., m), ``C[..., 0] = I``.

        No validation: the solvers' inner loops call this with checked angles.
        """
        m = self.n_dofs
        lead = theta.shape[:-1]
        C = np.empty(lead + (m + 1, 4, 4))
        C[..., 0, :, :] = _I4
        if not m:
            return C
        L = np.sin(theta)[..., None, None] * self._GK          # in place: large batches
        L += self._G
        L += (1.0 - np.cos(theta))[..., None, None] * self._GK2
        if theta.size <= 32 * m:
            # few poses: the prefix products L₀ L₁ … L_k as a Hillis–Steele scan,
            # ⌈log₂ m⌉ batched products instead of m small ones (numpy's fixed cost
            # per call dominates here)
            d = 1
            while d < m:
                L[..., d:, :, :] = L[..., :-d, :, :] @ L[..., d:, :, :]
                d *= 2
            C[..., 1:, :, :] = L
            return C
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
            DOF angles (not validated; see :meth:`check_angles`).

        Returns
        -------
        dict
            ``positions`` (..., n, 3) joint origins, ``rotations`` (..., n, 3, 3)
            joint frames (after their DOFs), ``pivots`` (..., m, 3) and ``axes``
            (..., m, 3) of the DOFs in the base frame, ``effector`` (..., 3) and
            ``effector_rotation`` (..., 3, 3).

        See Also
        --------
        chain_positions : joint origins and effector in one array, validated.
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
    """Joint origins and the end effector of a chain's DOF angles, in the base frame.

    Parameters
    ----------
    chain : Chain
    theta : array_like, shape (..., m)
        DOF angles (radians).

    Returns
    -------
    ndarray, shape (..., n + 1, 3)
        Joint 0 … n − 1, then the end effector (the rows of ``IKResult.positions``).

    See Also
    --------
    Chain.forward : positions, frames, DOF pivots and axes.
    limit_violation : how far the angles lie outside the limits.
    """
    f = chain.forward(chain.check_angles(theta))
    return np.concatenate([f["positions"], f["effector"][..., None, :]], axis=-2)


def project_angle(angle, lower, upper):
    """Closest angle to ``angle`` (modulo 2π) inside ``[lower, upper]``.

    A range of 2π or more is a joint without a limit: the angle is only wrapped
    into ``[lower, lower + 2π)``. Otherwise an angle in the forbidden arc goes to
    the nearer end of the range, measured around the circle — the right clamp for
    a one-angle step, whose objective is periodic (:func:`ccd` uses it).
    No validation; the arguments broadcast.

    Parameters
    ----------
    angle : array_like, shape (...)
        Angles in radians.
    lower, upper : array_like, shape (...)
        The range, ``lower <= upper``.

    Returns
    -------
    ndarray, shape (...)
        Angles in ``[lower, upper]``.

    See Also
    --------
    limit_violation : how far DOF angles lie outside their ranges.
    ccd_step : the one-angle CCD turn that this clamps.
    """
    x, lo, hi = angle, lower, upper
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
    """How far each DOF angle lies outside its range (0 inside).

    Parameters
    ----------
    chain : Chain
    theta : array_like, shape (..., m)
        DOF angles (radians).

    Returns
    -------
    ndarray, shape (..., m)
        ``max(lower − θ, 0) + max(θ − upper, 0)`` in radians.

    See Also
    --------
    project_angle : the nearest angle inside a range.
    chain_positions : the positions of the angles.
    """
    th = chain.check_angles(theta)
    return np.maximum(chain.lower - th, 0.0) + np.maximum(th - chain.upper, 0.0)


def random_chain(rng, n_dof, *, limited=False, limit=np.pi / 3, lengths=(0.3, 1.5)) -> Chain:
    """A serial chain of hinges with random geometry: a test subject no solver was tuned on.

    Joint 0 sits at the base; each of the ``n_dof`` hinges turns about a random unit
    axis (uniform on the sphere, in its rest frame) and is followed by a link of random
    direction (uniform on the sphere) and length (uniform in ``lengths``); the last
    joint is :class:`Fixed` and is the end effector. Rest rotations are identity.
    Targets made by forward kinematics of angles drawn inside the limits, e.g.
    ``chain.forward(rng.uniform(chain.lower, chain.upper, (100, n_dof)))["effector"]``,
    are reachable by construction.

    Parameters
    ----------
    rng : numpy.random.Generator
        The source of randomness (seed it for a reproducible chain).
    n_dof : int
        Number of hinges, >= 1.
    limited : bool
        With limits ``[-limit, limit]`` on every hinge; otherwise ``[-π, π]`` (no limit).
    limit : float
        Half the range of a limited hinge (radians, in (0, π]); default 60°.
    lengths : (float, float)
        Range of the link lengths (the chain's units), ``0 < low <= high``.

    Returns
    -------
    Chain
        ``n_dof + 1`` joints, ``n_dof`` DOFs.

    Raises
    ------
    TypeError
        If ``rng`` is not a :class:`numpy.random.Generator`.
    ValueError
        On ``n_dof < 1``, a ``limit`` outside (0, π] or bad ``lengths``.

    Examples
    --------
    >>> ch = random_chain(np.random.default_rng(1), 6, limited=True)
    >>> ch.n_dofs, float(ch.upper[0]) == np.pi / 3
    (6, True)
    """
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng: expected a numpy.random.Generator, got {type(rng).__name__}")
    if not (isinstance(n_dof, (int, np.integer)) and n_dof >= 1):
        raise ValueError(f"n_dof: expected an integer >= 1, got {n_dof!r}")
    if not 0 < limit <= np.pi:
        raise ValueError(f"limit: expected an angle in (0, π], got {limit!r}")
    lo_len, hi_len = (float(x) for x in lengths)
    if not 0 < lo_len <= hi_len < np.inf:
        raise ValueError(f"lengths: expected 0 < low <= high < inf, got {lengths!r}")
    axes = rng.normal(size=(n_dof, 3))
    dirs = rng.normal(size=(n_dof, 3))
    axes /= _norm(axes)[:, None]
    dirs /= _norm(dirs)[:, None]
    offsets = np.concatenate([np.zeros((1, 3)),
                              dirs * rng.uniform(lo_len, hi_len, n_dof)[:, None]])
    half = float(limit) if limited else np.pi
    joints = [Hinge(tuple(a), -half, half) for a in axes] + [Fixed()]
    return Chain(offsets, joints)
