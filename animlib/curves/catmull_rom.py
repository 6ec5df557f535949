"""Catmull-Rom and Kochanek-Bartels (TCB) splines: Hermite chains with a tangent rule.

References
----------
.. [KB84] D. H. U. Kochanek, R. H. Bartels, "Interpolating splines with local
   tension, continuity, and bias control", SIGGRAPH 1984,
   doi:10.1145/800031.808575.
.. [CR74] E. Catmull, R. Rom, "A class of local interpolating splines",
   Computer Aided Geometric Design, 1974.
.. [YSK11] C. Yuksel, S. Schaefer, J. Keyser, "Parameterization and
   applications of Catmull-Rom curves", Computer-Aided Design 43(7), 2011,
   doi:10.1016/j.cad.2010.08.008 (centripetal: no cusps, no self-intersections
   within a segment).
"""
from __future__ import annotations

import numpy as np

from .._validate import as_float_array
from .hermite import (Hermite, _as_grid, _as_points, _coeffs_from_hermite, _per_key,
                      _PiecewiseCubic)

__all__ = ["CatmullRom", "KochanekBartels"]


def _check_no_repeats(p, closed, name="points"):
    d = np.linalg.norm(np.diff(p, axis=0), axis=-1)
    bad = np.flatnonzero(d == 0)
    if bad.size:
        i = int(bad[0])
        raise ValueError(
            f"{name}: consecutive points {i} and {i + 1} are equal; the chosen "
            f"parametrisation would divide by zero (remove the repeat or use alpha=0)")
    if closed and np.linalg.norm(p[-1] - p[0]) == 0:
        raise ValueError(
            f"{name}: the last point equals the first; a closed curve wraps by itself, "
            f"do not repeat the first point")


def _extend(p, closed, end_points):
    """Add the neighbours the tangent rule needs at both ends.

    Closed: wrap (``p[-1]`` before ``p[0]``, and ``p[0], p[1]`` after the end).
    Open: ``end_points`` or, by default, the reflections ``2 p0 - p1`` and
    ``2 p[-1] - p[-2]`` (so the end tangent points along the first/last chord).
    """
    if closed:
        if end_points is not None:
            raise ValueError("end_points: only for open curves (closed=False)")
        return np.concatenate([p[-1:], p, p[:1], p[1:2]]), True
    if end_points is None:
        first = 2 * p[0] - p[1]
        last = 2 * p[-1] - p[-2]
    else:
        e = as_float_array(end_points, "end_points")
        if e.shape == (2,) and p.shape[1] == 1:
            e = e[:, None]
        if e.shape != (2, p.shape[1]):
            raise ValueError(f"end_points: expected shape (2, {p.shape[1]}), got {e.shape}")
        first, last = e[0], e[1]
    return np.concatenate([first[None], p, last[None]]), False


class CatmullRom(Hermite):
    """Catmull-Rom spline: Hermite segments with tangents from the neighbours.

    On the uniform grid the tangent at key ``i`` is ``(P_{i+1} - P_{i-1}) / 2``:
    parallel to the chord of the two neighbours and half its length (the
    lecture's rule, [CR74]_). With ``alpha > 0`` the knots are spaced by
    ``|P_{i+1} - P_i| ** alpha`` (0.5 centripetal, 1 chordal, [YSK11]_) and the
    tangent is the non-uniform one,
    ``v_i = (Δ_i (P_i - P_{i-1}) / Δ_{i-1} + Δ_{i-1} (P_{i+1} - P_i) / Δ_i) / (Δ_{i-1} + Δ_i)``,
    which makes each segment equal to the Barry-Goldman construction.

    Parameters
    ----------
    points : array_like, shape (N, D) or (N,)
        Keys, ``N >= 2`` (``N >= 3`` when closed).
    closed : bool
        If true the curve wraps: it has ``N`` segments and ends where it started,
        with a continuous tangent there. Do not repeat the first point.
    alpha : float in [0, 1]
        Parametrisation exponent: 0 uniform, 0.5 centripetal, 1 chordal.
    end_points : array_like, shape (2, D), optional
        Open curves only: the extra points before the first and after the last
        key (the lecture: "add a start and an end point"). Default: the
        reflections ``2 P_0 - P_1`` and ``2 P_{N-1} - P_{N-2}``, which make the
        end tangents equal to the first and last chords.

    Attributes
    ----------
    grid : ndarray, shape (N,) open or (N+1,) closed
        Knot parameters starting at 0; the key ``points[i]`` is at ``grid[i]``
        and, for a closed curve, ``points[0]`` again at ``grid[-1]``.

    Raises
    ------
    ValueError
        Fewer than 2 (3 closed) points, ``alpha`` outside [0, 1], or with
        ``alpha > 0`` two equal consecutive points (zero knot spacing).

    See Also
    --------
    Hermite, KochanekBartels, QuaternionKochanekBartels
    """

    def __init__(self, points, *, closed=False, alpha=0.0, end_points=None):
        p, scalar = _as_points(points, min_count=3 if closed else 2)
        alpha = float(alpha)
        if not 0.0 <= alpha <= 1.0 or not np.isfinite(alpha):
            raise ValueError(f"alpha: expected a value in [0, 1], got {alpha!r}")
        if alpha > 0:
            _check_no_repeats(p, closed)
        ext, _ = _extend(p, closed, end_points)
        if alpha > 0:
            if not closed:
                _check_no_repeats(ext, False, "end_points")
            delta = np.linalg.norm(np.diff(ext, axis=0), axis=-1) ** alpha
        else:
            delta = np.ones(len(ext) - 1)
        keys = ext[1:-1]               # points (+ p[0] again when closed)
        d_prev, d_next = delta[:-1, None], delta[1:, None]
        v = (d_next * (keys - ext[:-2]) / d_prev + d_prev * (ext[2:] - keys) / d_next) \
            / (d_prev + d_next)
        grid = np.concatenate([[0.0], np.cumsum(delta[1:-1])])
        if scalar:
            keys, v = keys[:, 0], v[:, 0]
        super().__init__(keys, v, grid=grid)
        self.points = p[:, 0] if scalar else p
        self.closed = bool(closed)
        self.alpha = alpha


def _kb_tangents(back, fwd, T, C, B, g, closed):
    """Outgoing and incoming KB tangents per unit of the local segment parameter.

    ``back``/``fwd`` are the chords before/after each key, shape (nk, D);
    ``T, C, B`` shape (nk,); ``g`` the knot grid (non-uniform rescaling, [KB84]_ §4).
    """
    w = (1 - T)[:, None] / 2
    Bp, Bm = (1 + B)[:, None], (1 - B)[:, None]
    Cp, Cm = (1 + C)[:, None], (1 - C)[:, None]
    out_t = w * (Bp * Cp * back + Bm * Cm * fwd)
    in_t = w * (Bp * Cm * back + Bm * Cp * fwd)
    h = np.diff(g)
    if closed:
        h_prev = np.append(np.concatenate([h[-1:], h[:-1]]), h[-1])
        h_next = np.append(h, h[0])
    else:
        h_prev = np.concatenate([h[:1], h])
        h_next = np.concatenate([h, h[-1:]])
    if not np.allclose(h, h[0], rtol=1e-13, atol=0):
        in_t = in_t * (2 * h_prev / (h_prev + h_next))[:, None]
        out_t = out_t * (2 * h_next / (h_prev + h_next))[:, None]
    return out_t, in_t


class KochanekBartels(_PiecewiseCubic):
    """Kochanek-Bartels (TCB) spline [KB84]_: Catmull-Rom with three shape controls.

    At key ``i`` with tension ``T``, continuity ``C`` and bias ``B`` the
    outgoing tangent (start of segment ``i``) and the incoming tangent (end of
    segment ``i-1``) are, per unit of the local segment parameter (the lecture's
    formulas for ``d_i`` and ``d_{i+1}``)::

        out_i = (1-T)(1+B)(1+C)/2 (P_i - P_{i-1}) + (1-T)(1-B)(1-C)/2 (P_{i+1} - P_i)
        in_i  = (1-T)(1+B)(1-C)/2 (P_i - P_{i-1}) + (1-T)(1-B)(1+C)/2 (P_{i+1} - P_i)

    ``T = C = B = 0`` gives Catmull-Rom. Tension shortens both tangents (T = 1:
    zero tangents, a sharp stop at the key; T = -1: twice as long, rounder);
    continuity makes them differ (C ≠ 0: a corner, only C⁰ at the key); bias
    tilts them towards the previous (B > 0, "overshoot") or next (B < 0,
    "undershoot") chord.

    On a non-uniform ``grid`` the tangents are rescaled as [KB84]_ section 4
    prescribes (``in_i *= 2 h_{i-1} / (h_{i-1} + h_i)``,
    ``out_i *= 2 h_i / (h_{i-1} + h_i)``), which keeps the speed continuous.

    Parameters
    ----------
    points : array_like, shape (N, D) or (N,)
        Keys, ``N >= 2`` (``N >= 3`` closed).
    tension, continuity, bias : float or array_like, shape (N,)
        One value for all keys or one per key, each in ``[-1, 1]``.
    closed : bool
        Wrap around (``N`` segments, ends at the first key).
    grid : array_like, optional
        Knot times, shape ``(N,)`` open or ``(N+1,)`` closed; default uniform.
    end_points : array_like, shape (2, D), optional
        Open curves: the extra neighbours of the end keys (default: reflections,
        as :class:`CatmullRom`; with them the chords before and after an end key
        are equal, so continuity or bias alone have no effect there).

    Attributes
    ----------
    outgoing, incoming : ndarray, shape (N, D)
        ``dQ/dt`` leaving and arriving at each key (``incoming[0]`` and, for an
        open curve, ``outgoing[-1]`` belong to no segment).
    tension, continuity, bias : ndarray, shape (N,)
        The per-key values.

    Raises
    ------
    ValueError
        Fewer than 2 (3 closed) points, a parameter outside ``[-1, 1]`` (named
        with its key), or a per-key array of the wrong length.

    See Also
    --------
    CatmullRom, QuaternionKochanekBartels
    """

    def __init__(self, points, *, tension=0.0, continuity=0.0, bias=0.0, closed=False,
                 grid=None, end_points=None):
        p, scalar = _as_points(points, min_count=3 if closed else 2)
        n = p.shape[0]
        T = _per_key(tension, n, "tension")
        C = _per_key(continuity, n, "continuity")
        B = _per_key(bias, n, "bias")
        ext, _ = _extend(p, closed, end_points)
        nk = n + 1 if closed else n
        g = _as_grid(grid, nk)
        if closed:
            T, C, B = np.append(T, T[0]), np.append(C, C[0]), np.append(B, B[0])
        keys = ext[1:-1]
        back, fwd = keys - ext[:-2], ext[2:] - keys        # (nk, D)
        out_t, in_t = _kb_tangents(back, fwd, T, C, B, g, closed)
        h = np.diff(g)
        # local (du) tangents straight into the power basis
        coeffs = _coeffs_from_hermite(keys[:-1], keys[1:], out_t[:-1], in_t[1:])
        super().__init__(g, coeffs, scalar)
        self.points = p[:, 0] if scalar else p
        self.closed = bool(closed)
        self.tension, self.continuity, self.bias = T[:n], C[:n], B[:n]
        self.outgoing = (out_t / np.append(h, h[-1])[:, None])[:n]
        self.incoming = (in_t / np.concatenate([h[:1], h])[:, None])[:n]
        if scalar:
            self.outgoing, self.incoming = self.outgoing[:, 0], self.incoming[:, 0]


