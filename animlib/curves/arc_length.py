"""Arc-length reparametrisation of curves.

Lecture: "Rasterizace" -- equal distances along the curve.
"""
from __future__ import annotations

import numpy as np

from .._validate import as_float_array
from .easing import linear
from .hermite import _check_derivative, _check_range, _PiecewiseCubic, hermite_basis

__all__ = ["ArcLengthCurve", "by_arc_length"]

# ---------------------------------------------------------------------------
# Arc length (lecture: "Rasterizace" -- equal distances along the curve)
# ---------------------------------------------------------------------------

_GL_X, _GL_W = np.polynomial.legendre.leggauss(10)
_MAX_LEVELS = 40
_MAX_PIECES = 100_000
_MAX_NEWTON = 60


class ArcLengthCurve:
    """A curve reparametrised by its arc length ``s`` in ``[0, length]``.

    Built by :func:`by_arc_length`; follows the curve protocol (``grid``,
    ``evaluate(s, derivative=0)``) with ``s`` in place of ``t``, so it moves at
    unit speed: ``|dQ/ds| = 1``.

    How it works
    ------------
    * The length of each piece of the parameter range is a 10-point
      Gauss-Legendre sum of the speed ``|Q'(t)|``. Pieces start as quarters of
      the curve's segments and are halved (all pieces of a level at once) until
      a piece and its two halves agree within ``0.01 * tol * length`` (times the
      piece's share of the range); this handles the kink of the speed at a cusp.
      The result is a table of parameters ``t_k`` and lengths ``s_k``.
    * ``s -> t`` finds the table piece by binary search, starts from linear
      interpolation in it, then runs Newton steps ``t -= (s(t) - s) / |Q'(t)|``
      kept inside the piece's bracket, with a bisection step whenever Newton
      would leave the bracket (zero speed), until ``|s(t) - s| <= 0.1 * tol *
      length``. All queries of a batch iterate together.

    Parameters
    ----------
    curve : object with ``grid`` and ``evaluate(t, derivative)``
        The curve to reparametrise (see :func:`by_arc_length`).
    tol : float, keyword-only
        Relative accuracy of ``s -> t``, in ``[1e-14, 1)``.

    Attributes
    ----------
    curve : object
        The original curve.
    length : float
        Total arc length.
    tol : float
        Relative accuracy: ``|s(t(s)) - s| <= tol * length``.

    See Also
    --------
    by_arc_length
    """

    def __init__(self, curve, *, tol=1e-10):
        if not (hasattr(curve, "grid") and hasattr(curve, "evaluate")):
            raise ValueError("curve: expected an object with .grid and .evaluate(t, derivative)")
        tol = float(tol)
        if not (1e-14 <= tol < 1):
            raise ValueError(f"tol: expected a value in [1e-14, 1), got {tol!r}")
        self.curve = curve
        self.tol = tol
        g = np.asarray(curve.grid, dtype=np.float64)
        self._g = g
        self._fast = isinstance(curve, _PiecewiseCubic)
        self._build_table()

    # -- speed and Gauss-Legendre on known segments --------------------------
    def _speed(self, seg, t):
        if self._fast:
            c = self.curve
            u = (t - c._grid[seg]) * c._inv_h[seg]
            # the norm of the derivative vector, not a quartic for |Q'|² expanded in
            # powers of u: near a zero of the speed (a cusp) the expanded form
            # cancels to noise, which no refinement can integrate away
            k = np.take(c._cT[1], np.ravel(seg), axis=2)              # (3, D, N)
            uf = np.ravel(u)
            d = (k[0] * uf + k[1]) * uf + k[2]
            return np.sqrt(np.einsum("dn,dn->n", d, d)).reshape(np.shape(u)) * c._inv_h[seg]
        else:
            d = np.asarray(self.curve.evaluate(t, 1), dtype=np.float64)
            if d.ndim == np.ndim(t):
                return np.abs(d)
        return np.sqrt(np.einsum("...i,...i->...", d, d))

    def _gl(self, a, b, seg):
        half = 0.5 * (b - a)
        x = (0.5 * (a + b))[..., None] + half[..., None] * _GL_X
        v = self._speed(np.broadcast_to(seg[..., None], x.shape), x)
        return half * (v @ _GL_W)

    def _build_table(self):
        g = self._g
        nseg = len(g) - 1
        m = 4
        frac = np.arange(m + 1) / m
        edges = g[:-1, None] + np.diff(g)[:, None] * frac            # (S, m+1)
        edges[:, -1] = g[1:]
        a = edges[:, :-1].ravel()
        b = edges[:, 1:].ravel()
        seg = np.repeat(np.arange(nseg), m)
        val = self._gl(a, b, seg)
        total = float(val.sum())
        if not total > 0:
            raise ValueError("curve: has zero length; arc length reparametrisation is undefined")
        span = g[-1] - g[0]
        budget = 0.01 * self.tol * total
        out_a, out_b, out_s, out_v = [], [], [], []
        for level in range(_MAX_LEVELS + 1):
            mid = 0.5 * (a + b)
            v1, v2 = self._gl(a, mid, seg), self._gl(mid, b, seg)
            ok = np.abs(v1 + v2 - val) <= budget * (b - a) / span
            if level == _MAX_LEVELS or a.size > _MAX_PIECES:
                ok[:] = True            # a safeguard; never reached on cubic segments
            for lo, hi, vv in ((a, mid, v1), (mid, b, v2)):
                out_a.append(lo[ok])
                out_b.append(hi[ok])
                out_s.append(seg[ok])
                out_v.append(vv[ok])
            keep = ~ok
            if not keep.any():
                break
            a = np.concatenate([a[keep], mid[keep]])
            b = np.concatenate([mid[keep], b[keep]])
            seg = np.concatenate([seg[keep], seg[keep]])
            val = np.concatenate([v1[keep], v2[keep]])
        a, b = np.concatenate(out_a), np.concatenate(out_b)
        seg, v = np.concatenate(out_s), np.concatenate(out_v)
        order = np.argsort(a, kind="stable")
        self._ta = a[order]
        self._seg = seg[order]
        self._t_tab = np.append(self._ta, b[order][-1])
        self._s_tab = np.concatenate([[0.0], np.cumsum(v[order])])
        self.length = float(self._s_tab[-1])
        tb = self._t_tab
        with np.errstate(divide="ignore"):
            self._inv_speed_lo = 1.0 / self._speed(self._seg, tb[:-1])
            self._inv_speed_hi = 1.0 / self._speed(self._seg, tb[1:])

    # -- public API ------------------------------------------------------------
    @property
    def grid(self) -> np.ndarray:
        """Arc length at the original curve's knots, shape ``(K,)``.
        """
        return self.arc_length(self._g)

    @property
    def table_size(self) -> int:
        """Number of pieces in the ``t -> s`` table (grows near cusps)."""
        return len(self._ta)

    def arc_length(self, t):
        """Arc length ``s(t)`` from the start of the curve.

        Parameters
        ----------
        t : array_like, shape (...)
            Parameters of the original curve, within its grid.

        Returns
        -------
        ndarray, shape (...)
            Arc lengths in ``[0, length]``.

        See Also
        --------
        parameter

        Raises
        ------
        ValueError
            If ``t`` is outside the curve's range (within ``1e-12`` of the range it is clamped).
        """
        t = _check_range(t, "t", self._g[0], self._g[-1])
        k = np.clip(np.searchsorted(self._t_tab, t, side="right") - 1, 0, len(self._ta) - 1)
        return self._s_tab[k] + self._gl(self._ta[k], t, self._seg[k])

    def parameter(self, s):
        """Original curve parameter ``t(s)`` for arc lengths ``s`` (inverse of :meth:`arc_length`).

        Accuracy: ``|arc_length(parameter(s)) - s| <= tol * length``.

        Parameters
        ----------
        s : array_like, shape (...)
            Arc lengths in ``[0, length]``.

        Returns
        -------
        ndarray, shape (...)
            Parameters ``t`` of the original curve.

        See Also
        --------
        arc_length, evaluate

        Raises
        ------
        ValueError
            If ``s`` is outside ``[0, length]`` (within ``1e-12 * length`` it is clamped).
        """
        s = _check_range(s, "s", 0.0, self.length)
        shape = s.shape
        s = s.ravel()
        K = len(self._ta)
        k = np.clip(np.searchsorted(self._s_tab, s, side="right") - 1, 0, K - 1)
        a0 = self._ta[k]
        lo, hi = a0.copy(), self._t_tab[k + 1].copy()
        target = s - self._s_tab[k]
        ds = self._s_tab[k + 1] - self._s_tab[k]
        seg = self._seg[k]
        # initial guess: cubic Hermite interpolation of t(s) in the piece, with
        # slopes dt/ds = 1/speed at its ends (linear where a speed is zero)
        dt = hi - lo
        with np.errstate(divide="ignore", invalid="ignore"):
            u = np.where(ds > 0, target / ds, 0.0)
            m0 = ds * self._inv_speed_lo[k]
            m1 = ds * self._inv_speed_hi[k]
            cubic = np.isfinite(m0) & np.isfinite(m1)
            hb = hermite_basis(u)
            t = lo + np.where(cubic, hb[:, 1] * dt + hb[:, 2] * m0 + hb[:, 3] * m1, u * dt)
        t = np.where((t > lo) & (t < hi), t, lo + u * dt)
        ftol = 0.1 * self.tol * self.length
        idx = np.arange(s.size)
        for _ in range(_MAX_NEWTON):
            if idx.size == 0:
                break
            ti, ai, si = t[idx], a0[idx], seg[idx]
            f = self._gl(ai, ti, si) - target[idx]
            done = np.abs(f) <= ftol
            narrow = (hi[idx] - lo[idx]) <= 4e-16 * np.maximum(1.0, np.abs(ti))
            done |= narrow
            if done.all():
                break
            keep = ~done
            idx, ti, si, f = idx[keep], ti[keep], si[keep], f[keep]
            pos = f > 0
            hi[idx] = np.where(pos, ti, hi[idx])
            lo[idx] = np.where(pos, lo[idx], ti)
            v = self._speed(si, ti)
            with np.errstate(divide="ignore", invalid="ignore"):
                tn = ti - f / v
            bad = ~((tn > lo[idx]) & (tn < hi[idx]))
            tn[bad] = 0.5 * (lo[idx][bad] + hi[idx][bad])
            t[idx] = tn
        return t.reshape(shape)

    def evaluate(self, s, derivative=0):
        """Point (0), unit tangent ``dQ/ds`` (1) or curvature vector ``d²Q/ds²`` (2).

        Parameters
        ----------
        s : array_like, shape (...)
            Arc lengths in ``[0, length]``.
        derivative : {0, 1, 2}

        Returns
        -------
        ndarray, shape like the curve's ``evaluate``.

        Notes
        -----
        With ``T = Q'/|Q'|``: ``dQ/ds = T`` and
        ``d²Q/ds² = (Q'' - (Q''·T) T) / |Q'|²``. Where the speed is zero (a cusp)
        the tangent is taken as the direction of ``Q''`` (its one-sided limit)
        and the curvature vector is reported as zero.
        """
        d = _check_derivative(derivative)
        t = self.parameter(s)
        if d == 0:
            return self.curve.evaluate(t, 0)
        d1 = np.asarray(self.curve.evaluate(t, 1), dtype=np.float64)
        d2 = np.asarray(self.curve.evaluate(t, 2), dtype=np.float64)
        scalar = d1.ndim == t.ndim
        if scalar:
            d1, d2 = d1[..., None], d2[..., None]
        sp = np.linalg.norm(d1, axis=-1, keepdims=True)
        zero = sp[..., 0] <= 1e-300
        with np.errstate(divide="ignore", invalid="ignore"):
            tang = d1 / sp
            if zero.any():
                n2 = np.linalg.norm(d2[zero], axis=-1, keepdims=True)
                tang[zero] = np.where(n2 > 0, d2[zero] / np.where(n2 > 0, n2, 1.0), 0.0)
            if d == 1:
                out = tang
            else:
                out = (d2 - np.sum(d2 * tang, axis=-1, keepdims=True) * tang) / (sp * sp)
                out[zero] = 0.0
        return out[..., 0] if scalar else out

    __call__ = evaluate

    def sample(self, n):
        """``n`` points at equal arc length, both ends included.

        The lecture's "rasterisation" by arc length.

        Parameters
        ----------
        n : int
            Number of points, at least 2.

        Returns
        -------
        ndarray, shape (n, D)
        """
        n = int(n)
        if n < 2:
            raise ValueError(f"n: need at least 2 samples, got {n}")
        return self.evaluate(np.linspace(0.0, self.length, n))

    def along(self, time, duration, ease=None):
        """Positions of an object moving along the whole curve in ``duration`` seconds.

        Parameters
        ----------
        time : array_like, shape (...)
            Times in seconds; clamped to ``[0, duration]`` (before the start the
            object waits at the first key, after the end at the last one).
        duration : float
            Seconds for the whole path, ``> 0``.
        ease : callable, optional
            Speed profile ``u -> fraction of the length``, mapping ``[0, 1]``
            monotonically onto ``[0, 1]``: :func:`linear` (default, constant
            speed ``length / duration``), :func:`ease_in`, :func:`ease_out`,
            :func:`ease_in_out`, or your own.

        Returns
        -------
        ndarray, shape (..., D)
        """
        duration = float(duration)
        if not (np.isfinite(duration) and duration > 0):
            raise ValueError(f"duration: expected a positive number of seconds, got {duration!r}")
        time = as_float_array(time, "time")
        u = np.clip(time / duration, 0.0, 1.0)
        frac = np.asarray((ease or linear)(u), dtype=np.float64)
        check = (frac < -1e-12) | (frac > 1 + 1e-12) | ~np.isfinite(frac)
        if check.any():
            raise ValueError("ease: must map [0, 1] into [0, 1]; got a value "
                             f"{frac[check].ravel()[0]!r}")
        return self.evaluate(np.clip(frac, 0.0, 1.0) * self.length)


def by_arc_length(curve, *, tol=1e-10):
    """Reparametrise ``curve`` by arc length (see :class:`ArcLengthCurve`).

    Parameters
    ----------
    curve : object with ``grid`` and ``evaluate(t, derivative)``
        Any curve of this module, or your own following the protocol (for
        those, derivative 1 must be given and pieces follow ``curve.grid``).
    tol : float
        Relative accuracy of ``s -> t``: ``|s(t(s)) - s| <= tol * length``.

    Returns
    -------
    ArcLengthCurve

    Raises
    ------
    ValueError
        If the curve has zero length.

    See Also
    --------
    ArcLengthCurve, animlib.curves.ease_in_out

    Examples
    --------
    >>> import numpy as np
    >>> arc = by_arc_length(CatmullRom([[0, 0], [1, 0], [1, 1]]))
    >>> bool(np.isclose(arc.arc_length(arc.parameter(0.5)), 0.5, atol=1e-10 * arc.length))
    True
    """
    return ArcLengthCurve(curve, tol=tol)


