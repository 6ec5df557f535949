"""Rotation keys: quaternion curves (SLERP chains and the quaternion Kochanek-Bartels spline).

References
----------
.. [Sho85] K. Shoemake, "Animating rotation with quaternion curves",
   SIGGRAPH 1985, doi:10.1145/325165.325242.
"""
from __future__ import annotations

import numpy as np

from .. import quaternion as quat
from .._validate import as_float_array, check_unit
from .catmull_rom import _kb_tangents
from .hermite import _as_grid, _check_range, _per_key

__all__ = ["SlerpCurve", "QuaternionKochanekBartels"]

# ---------------------------------------------------------------------------
# Rotation keys: quaternion curves
# ---------------------------------------------------------------------------

def _locate_grid(grid, t):
    seg = np.clip(np.searchsorted(grid, t, side="right") - 1, 0, len(grid) - 2)
    return seg, (t - grid[seg]) / (grid[seg + 1] - grid[seg])


def _as_unit_keys(quaternions, name="quaternions", min_count=2):
    q = as_float_array(quaternions, name, trailing=(4,))
    if q.ndim != 2:
        raise ValueError(f"{name}: expected shape (N, 4), got {q.shape}")
    if q.shape[0] < min_count:
        raise ValueError(f"{name}: need at least {min_count} keys, got {q.shape[0]}")
    check_unit(q, name)
    return q


class _RotationCurve:
    @property
    def grid(self) -> np.ndarray:
        """Key times, shape ``(K,)``."""
        return self._grid.copy()

    def _prepare(self, t, derivative):
        if isinstance(derivative, bool) or derivative != 0:
            raise ValueError(
                f"derivative: rotation curves give orientations only (0), got {derivative!r}")
        return _check_range(t, "t", self._grid[0], self._grid[-1])


class SlerpCurve(_RotationCurve):
    """Orientation keys joined by SLERP: constant angular speed within each segment.

    Parameters
    ----------
    quaternions : array_like, shape (N, 4)
        Unit keys ``(w, x, y, z)``, ``N >= 2``.
    grid : array_like, shape (N,), optional
        Key times, strictly increasing; default ``0, 1, ..., N-1``.
    shortest : bool
        If true (default) every key is first flipped to the sign nearer its
        predecessor, so each segment turns the short way (q ≡ -q).

    See Also
    --------
    QuaternionKochanekBartels, animlib.quaternion.slerp

    Notes
    -----
    Only C⁰: the angular velocity jumps at the keys. ``evaluate(t, derivative=0)``
    returns unit quaternions of shape ``t.shape + (4,)``; only ``derivative=0``.
    """

    def __init__(self, quaternions, *, grid=None, shortest=True):
        q = _as_unit_keys(quaternions)
        self._grid = _as_grid(grid, q.shape[0])
        self.keys = quat._align_signs_impl(q) if shortest else q.copy()

    def evaluate(self, t, derivative=0):
        """Unit quaternions at ``t``; ``t`` within the key times.

        Parameters
        ----------
        t : array_like, shape (...)
            Times within ``grid[0], grid[-1]``.
        derivative : {0}
            Only orientations are given.

        Returns
        -------
        ndarray, shape (..., 4)
            Unit quaternions.
        """
        t = self._prepare(t, derivative)
        seg, u = _locate_grid(self._grid, t)
        return quat.slerp(self.keys[seg], self.keys[seg + 1], u, shortest=False)

    __call__ = evaluate


class QuaternionKochanekBartels(_RotationCurve):
    """Smooth orientation curve through unit-quaternion keys (TCB on the sphere).

    The KB tangents of :class:`KochanekBartels` are built in the tangent space
    of each key from ``back_i = log(q_{i-1}⁻¹ q_i)`` and
    ``fwd_i = log(q_i⁻¹ q_{i+1})``; each segment is the cubic Bézier on the
    sphere with control points ``q_i``, ``q_i exp(out_i / 3)``,
    ``q_{i+1} exp(-in_{i+1} / 3)``, ``q_{i+1}``, evaluated by De Casteljau's
    construction with SLERP [Sho85]_. With ``T = C = B = 0`` this is the
    quaternion Catmull-Rom spline; keys on one axis with equal steps give a
    rotation at constant angular speed.

    Parameters
    ----------
    quaternions : array_like, shape (N, 4)
        Unit keys ``(w, x, y, z)``, ``N >= 2`` (``N >= 3`` closed).
    tension, continuity, bias : float or array_like, shape (N,)
        In ``[-1, 1]``, as for :class:`KochanekBartels`.
    closed : bool
        Wrap around to the first key.
    grid : array_like, optional
        Key times, ``(N,)`` open or ``(N+1,)`` closed; default uniform.
    shortest : bool
        If true (default) keys are flipped to the sign nearer their predecessor
        first (q ≡ -q), so every segment takes the short way.

    See Also
    --------
    SlerpCurve, KochanekBartels

    Notes
    -----
    Open ends use the reflected neighbour ``q_{-1} = q_0 q_1⁻¹ q_0`` (the
    same rotation step again), as the reflected points of :class:`CatmullRom`.
    ``evaluate(t, derivative=0)`` returns unit quaternions; only ``derivative=0``.
    """

    def __init__(self, quaternions, *, tension=0.0, continuity=0.0, bias=0.0, closed=False,
                 grid=None, shortest=True):
        q = _as_unit_keys(quaternions, min_count=3 if closed else 2)
        n = q.shape[0]
        T = _per_key(tension, n, "tension")
        C = _per_key(continuity, n, "continuity")
        B = _per_key(bias, n, "bias")
        if closed:
            ext = np.concatenate([q[-1:], q, q[:1], q[1:2]])
            T, C, B = np.append(T, T[0]), np.append(C, C[0]), np.append(B, B[0])
        else:
            first = quat.mul(quat.mul(q[0], quat.conj(q[1])), q[0])
            last = quat.mul(quat.mul(q[-1], quat.conj(q[-2])), q[-1])
            ext = np.concatenate([first[None], q, last[None]])
        if shortest:
            ext = quat._align_signs_impl(ext)
        g = _as_grid(grid, n + 1 if closed else n)
        self._grid = g
        keys = ext[1:-1]
        back = quat.log(quat.mul(quat.conj(ext[:-2]), keys))[:, 1:]
        fwd = quat.log(quat.mul(quat.conj(keys), ext[2:]))[:, 1:]
        out_t, in_t = _kb_tangents(back, fwd, T, C, B, g, closed)
        zero = np.zeros((len(keys), 1))
        b1 = quat.mul(keys[:-1], quat.exp(np.concatenate([zero, out_t / 3], axis=1)[:-1]))
        b2 = quat.mul(keys[1:], quat.exp(np.concatenate([zero, -in_t / 3], axis=1)[1:]))
        self.keys = keys
        self._ctrl = np.stack([keys[:-1], b1, b2, keys[1:]], axis=1)  # (S, 4, 4)
        self.tension, self.continuity, self.bias = T[:n], C[:n], B[:n]
        self.closed = bool(closed)

    def evaluate(self, t, derivative=0):
        """Unit quaternions at ``t``; ``t`` within the key times.

        Parameters
        ----------
        t : array_like, shape (...)
            Times within ``grid[0], grid[-1]``.
        derivative : {0}
            Only orientations are given.

        Returns
        -------
        ndarray, shape (..., 4)
            Unit quaternions.
        """
        t = self._prepare(t, derivative)
        seg, u = _locate_grid(self._grid, t)
        c = self._ctrl[seg]                                   # (..., 4, 4)
        uu = u[..., None]
        # De Casteljau with slerp: 3 + 2 + 1 interpolations
        p = quat.slerp(c[..., :-1, :], c[..., 1:, :], uu, shortest=False)
        p = quat.slerp(p[..., :-1, :], p[..., 1:, :], uu, shortest=False)
        return quat.slerp(p[..., 0, :], p[..., 1, :], u, shortest=False)

    __call__ = evaluate
