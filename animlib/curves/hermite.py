"""Cubic Hermite curves: the basis, the shared piecewise-cubic kernel and :class:`Hermite`.

Every curve of the package follows the protocol stated in :mod:`animlib.curves`
(``grid``, ``evaluate(t, derivative=0)``); :class:`_PiecewiseCubic` here is its
shared implementation for the cubic splines.
"""
from __future__ import annotations

import numpy as np

from .._validate import as_float_array

__all__ = ["HERMITE_MATRIX", "hermite_basis", "Hermite"]

#: Row ``k`` holds the coefficients of ``F_k`` (order P0, P1, P'0, P'1, as in the lecture).
HERMITE_MATRIX = np.array(
    [[2.0, -3.0, 0.0, 1.0],
     [-2.0, 3.0, 0.0, 0.0],
     [1.0, -2.0, 1.0, 0.0],
     [1.0, -1.0, 0.0, 0.0]]
)

_CLAMP_RTOL = 1e-12


def _check_derivative(derivative, allowed=(0, 1, 2)) -> int:
    if isinstance(derivative, bool) or not isinstance(derivative, (int, np.integer)) \
            or int(derivative) not in allowed:
        raise ValueError(f"derivative: expected one of {allowed}, got {derivative!r}")
    return int(derivative)


def hermite_basis(t, derivative=0):
    """The four cubic Hermite basis functions F0..F3 (or their derivatives).

    Parameters
    ----------
    t : array_like, shape (...)
        Local segment parameter; usually in ``[0, 1]`` (not checked, the
        polynomials are defined everywhere).
    derivative : {0, 1, 2, 3}
        Which derivative with respect to ``t``.

    Returns
    -------
    ndarray, shape (..., 4)
        ``F0, F1, F2, F3`` along the last axis, in the lecture's order: the
        weights of ``P0, P1, P'0, P'1`` in
        ``Q(t) = P0 F0 + P1 F1 + P'0 F2 + P'1 F3``.

    See Also
    --------
    Hermite, HERMITE_MATRIX

    Examples
    --------
    >>> hermite_basis([0.0, 1.0]).tolist()
    [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]]
    """
    d = _check_derivative(derivative, (0, 1, 2, 3))
    t = as_float_array(t, "t")
    t2 = t * t
    if d == 0:
        t3 = t2 * t
        f = (2 * t3 - 3 * t2 + 1, -2 * t3 + 3 * t2, t3 - 2 * t2 + t, t3 - t2)
    elif d == 1:
        f = (6 * t2 - 6 * t, -6 * t2 + 6 * t, 3 * t2 - 4 * t + 1, 3 * t2 - 2 * t)
    elif d == 2:
        f = (12 * t - 6, -12 * t + 6, 6 * t - 4, 6 * t - 2)
    else:
        one = np.ones_like(t)
        f = (12 * one, -12 * one, 6 * one, 6 * one)
    return np.stack(f, axis=-1)


def _as_points(points, name="points", min_count=2):
    p = as_float_array(points, name)
    if p.ndim not in (1, 2):
        raise ValueError(f"{name}: expected shape (N,) or (N, D), got {p.shape}")
    if p.shape[0] < min_count:
        raise ValueError(f"{name}: need at least {min_count} points, got {p.shape[0]}")
    scalar = p.ndim == 1
    return (p[:, None] if scalar else p), scalar


def _as_grid(grid, n, name="grid"):
    if grid is None:
        return np.arange(n, dtype=np.float64)
    g = as_float_array(grid, name)
    if g.shape != (n,):
        raise ValueError(f"{name}: expected shape ({n},), got {g.shape}")
    bad = np.flatnonzero(np.diff(g) <= 0)
    if bad.size:
        i = int(bad[0])
        raise ValueError(
            f"{name}: must be strictly increasing; "
            f"{name}[{i}] = {g[i]!r} >= {name}[{i + 1}] = {g[i + 1]!r}"
        )
    return g


def _per_key(value, n, name):
    v = as_float_array(value, name)
    try:
        v = np.broadcast_to(v, (n,)).astype(np.float64)
    except ValueError:
        raise ValueError(
            f"{name}: expected a scalar or one value per key ({n}), got shape {v.shape}") from None
    bad = np.flatnonzero(np.abs(v) > 1.0)
    if bad.size:
        i = int(bad[0])
        raise ValueError(f"{name}: must lie in [-1, 1]; {name}[{i}] = {v[i]!r}")
    return v



def _check_range(x, name, lo, hi):
    x = as_float_array(x, name)
    tol = _CLAMP_RTOL * max(hi - lo, 1e-300)
    bad = (x < lo - tol) | (x > hi + tol)
    if bad.any():
        i = int(np.flatnonzero(bad.ravel())[0])
        raise ValueError(
            f"{name}: value {float(x.ravel()[i])!r} at flat index {i} is outside "
            f"[{float(lo)!r}, {float(hi)!r}]")
    return np.clip(x, lo, hi)



class _PiecewiseCubic:
    """Chain of cubic segments stored in the power basis (the shared kernel).

    Segment ``i`` covers ``[grid[i], grid[i+1]]`` with local ``u = (t - grid[i]) / h_i``
    and ``Q(u) = c[i,0] u³ + c[i,1] u² + c[i,2] u + c[i,3]``.
    """

    def __init__(self, grid, coeffs, scalar):
        self._grid = grid
        self._h = np.diff(grid)
        self._inv_h = 1.0 / self._h
        self._c = coeffs  # (S, 4, D)
        self._scalar = scalar
        d = np.diff(grid)
        self._uniform = bool(np.allclose(d, d[0], rtol=1e-13, atol=0.0))
        # power-basis coefficients of the derivatives, in u
        c = coeffs
        self._c1 = np.stack([3 * c[:, 0], 2 * c[:, 1], c[:, 2]], axis=1)  # (S, 3, D)
        self._c2 = np.stack([6 * c[:, 0], 2 * c[:, 1]], axis=1)            # (S, 2, D)
        self._cT = [np.ascontiguousarray(x.transpose(1, 2, 0)) for x in (c, self._c1, self._c2)]

    @property
    def grid(self) -> np.ndarray:
        """Knot parameters, shape ``(K,)``, strictly increasing."""
        return self._grid.copy()

    @property
    def dimension(self) -> int:
        """Dimension ``D`` of the points (1 for scalar keys)."""
        return self._c.shape[2]

    def _locate(self, t):
        """Segment index and local parameter for an array of valid t."""
        g = self._grid
        s = len(g) - 1
        if self._uniform:
            x = (t - g[0]) * self._inv_h[0]
            seg = np.clip(x.astype(np.intp), 0, s - 1)   # t >= g[0]: truncation is floor
            return seg, x - seg
        seg = np.clip(np.searchsorted(g, t, side="right") - 1, 0, s - 1)
        return seg, (t - np.take(g, seg)) * np.take(self._inv_h, seg)

    def _check_t(self, t):
        return _check_range(t, "t", self._grid[0], self._grid[-1])

    def _eval_seg(self, seg, u, derivative):
        """Evaluate on known segments (no checks); result (..., D).

        Coefficients are stored as (power, D, S) so that one ``np.take`` gathers
        contiguous rows and Horner's rule runs on contiguous (D, N) arrays.
        """
        shape = np.shape(seg)
        seg, u = np.ravel(seg), np.ravel(u)
        k = np.take(self._cT[derivative], seg, axis=2)
        out = k[0] * u
        last = len(k) - 1
        for i in range(1, last + 1):   # Horner over the 2-4 powers, not over samples
            out += k[i]
            if i < last:
                out *= u
        if derivative == 1:
            out *= np.take(self._inv_h, seg)
        elif derivative == 2:
            out *= np.take(self._inv_h, seg) ** 2
        return out.T.reshape(shape + (out.shape[0],))

    def evaluate(self, t, derivative=0):
        """Points (``derivative=0``) or derivatives (1, 2) with respect to ``t``.

        Parameters
        ----------
        t : array_like, shape (...)
            Parameters in ``[grid[0], grid[-1]]`` (see the module notes on clamping).
        derivative : {0, 1, 2}

        Returns
        -------
        ndarray, shape (..., D), or (...) for scalar keys

        Raises
        ------
        ValueError
            If ``t`` is non-finite or outside the curve's range.
        """
        d = _check_derivative(derivative)
        t = self._check_t(t)
        seg, u = self._locate(t)
        out = self._eval_seg(seg, u, d)
        return out[..., 0] if self._scalar else out

    __call__ = evaluate

    def segment_of(self, t):
        """Index of the segment holding each ``t`` (the last knot belongs to the last segment)."""
        return self._locate(self._check_t(t))[0]


def _coeffs_from_hermite(p0, p1, m0, m1):
    """Power-basis coefficients (S, 4, D) from end points and *local* (du) tangents."""
    geom = np.stack([p0, p1, m0, m1], axis=1)  # (S, 4, D)
    return np.einsum("kj,skd->sjd", HERMITE_MATRIX, geom)


def _hermite_chain(points, out_tangents, in_tangents, grid, scalar):
    """Build the kernel: tangents are with respect to the global parameter t."""
    h = np.diff(grid)[:, None]
    coeffs = _coeffs_from_hermite(points[:-1], points[1:], out_tangents * h, in_tangents * h)
    return coeffs


class Hermite(_PiecewiseCubic):
    """Piecewise cubic Hermite curve through ``points`` with given tangents.

    Segment ``i`` joins ``points[i]`` and ``points[i+1]`` over
    ``[grid[i], grid[i+1]]``; with ``u = (t - grid[i]) / h_i`` and
    ``h_i = grid[i+1] - grid[i]`` it is
    ``Q = P_i F0(u) + P_{i+1} F1(u) + h_i P'_i F2(u) + h_i P'_{i+1} F3(u)``
    (the tangents are derivatives with respect to ``t``; on the default grid
    ``h_i = 1`` and this is exactly the lecture's formula).

    Parameters
    ----------
    points : array_like, shape (N, D) or (N,)
        Keys, ``N >= 2``, any dimension ``D``.
    tangents : array_like, same shape as ``points``
        ``dQ/dt`` at each key (the outgoing tangent, and the incoming one too
        unless ``incoming`` is given).
    grid : array_like, shape (N,), optional
        Strictly increasing knot parameters; default ``0, 1, ..., N-1``.
    incoming : array_like, same shape as ``points``, optional
        Separate incoming tangents (``incoming[0]`` is unused); a key whose
        incoming and outgoing tangents differ is a corner (only C⁰).

    See Also
    --------
    hermite_basis, CatmullRom, KochanekBartels
    """

    def __init__(self, points, tangents, *, grid=None, incoming=None):
        p, scalar = _as_points(points)
        m = as_float_array(tangents, "tangents")
        if m.shape != np.shape(points) and not (scalar and m.shape == (p.shape[0],)):
            raise ValueError(
                f"tangents: expected shape {np.shape(points)} like points, got {m.shape}")
        m = m.reshape(p.shape)
        if incoming is None:
            mi = m
        else:
            mi = as_float_array(incoming, "incoming")
            if mi.shape != np.shape(points):
                raise ValueError(
                    f"incoming: expected shape {np.shape(points)} like points, got {mi.shape}")
            mi = mi.reshape(p.shape)
        g = _as_grid(grid, p.shape[0])
        super().__init__(g, _hermite_chain(p, m[:-1], mi[1:], g, scalar), scalar)
        self.points = p[:, 0] if scalar else p
        self.tangents = m[:, 0] if scalar else m


