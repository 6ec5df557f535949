"""Parametric curves for animation: Hermite, Catmull-Rom, Kochanek-Bartels (TCB).

Lecture section "Křivky": a curve is a map ``t -> Q(t)``; one Hermite segment
is given by two points ``P0, P1`` and two tangent vectors ``P'0, P'1``::

    Q(u) = P0 F0(u) + P1 F1(u) + P'0 F2(u) + P'1 F3(u),   u in [0, 1]

with ``F0 = 2u³ - 3u² + 1``, ``F1 = -2u³ + 3u²``, ``F2 = u³ - 2u² + u`` and
``F3 = u³ - u²``. Catmull-Rom and Kochanek-Bartels splines are chains of such
segments with a rule for the tangents.

The protocol
------------
Every curve here has

* ``grid`` -- the knot parameters, shape ``(K,)``, strictly increasing;
* ``evaluate(t, derivative=0)`` -- positions (0), first (1) or second (2)
  derivatives with respect to ``t``, vectorised over an array ``t`` of any
  shape; the result has shape ``t.shape + (D,)`` for points of dimension ``D``
  (``t.shape`` for scalar keys given as a 1-D array).

``t`` outside ``[grid[0], grid[-1]]`` raises ``ValueError``; values within
``1e-12`` times the parameter range of an end are clamped to it (so that
``np.linspace(grid[0], grid[-1], n)`` never fails on rounding).

The arc-length tools (:func:`by_arc_length`) and the rotation curves live in
this module too; they accept any object with the protocol.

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
.. [Sho85] K. Shoemake, "Animating rotation with quaternion curves",
   SIGGRAPH 1985, doi:10.1145/325165.325242.
"""
from __future__ import annotations

import numpy as np

from ._validate import as_float_array

__all__ = [
    "HERMITE_MATRIX",
    "hermite_basis",
    "Hermite",
    "CatmullRom",
    "KochanekBartels",
    "ArcLengthCurve",
    "by_arc_length",
    "linear",
    "ease_in",
    "ease_out",
    "ease_in_out",
    "SlerpCurve",
    "QuaternionKochanekBartels",
]

#: Hermite basis in the power basis: ``[F0, F1, F2, F3] = HERMITE_MATRIX @ [u³, u², u, 1]``.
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
    """

    def __init__(self, points, tangents, grid=None, *, incoming=None):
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
    """

    def __init__(self, points, closed=False, alpha=0.0, *, end_points=None):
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
        super().__init__(keys, v, grid)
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
    """

    def __init__(self, points, tension=0.0, continuity=0.0, bias=0.0, closed=False, *,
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

    Attributes
    ----------
    curve : object
        The original curve.
    length : float
        Total arc length.
    tol : float
        Relative accuracy: ``|s(t(s)) - s| <= tol * length``.
    """

    def __init__(self, curve, tol=1e-10):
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
        """Arc length at the original curve's knots, shape ``(K,)``."""
        return self.arc_length(self._g)

    @property
    def table_size(self) -> int:
        """Number of pieces in the ``t -> s`` table (grows near cusps)."""
        return len(self._ta)

    def arc_length(self, t):
        """Arc length ``s(t)`` from the start of the curve, shape of ``t``.

        Raises
        ------
        ValueError
            If ``t`` is outside the curve's range (within ``1e-12`` of the range it is clamped).
        """
        t = _check_range(t, "t", self._g[0], self._g[-1])
        k = np.clip(np.searchsorted(self._t_tab, t, side="right") - 1, 0, len(self._ta) - 1)
        return self._s_tab[k] + self._gl(self._ta[k], t, self._seg[k])

    def parameter(self, s):
        """Original curve parameter ``t(s)`` for arc lengths ``s``, shape of ``s``.

        Accuracy: ``|arc_length(parameter(s)) - s| <= tol * length``.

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
        """``n >= 2`` points at equal arc length, both ends included (the lecture's
        "rasterisation" by arc length); shape ``(n, D)``."""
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

    Examples
    --------
    >>> import numpy as np
    >>> arc = by_arc_length(CatmullRom([[0, 0], [1, 0], [1, 1]]))
    >>> bool(np.isclose(arc.arc_length(arc.parameter(0.5)), 0.5, atol=1e-10 * arc.length))
    True
    """
    return ArcLengthCurve(curve, tol=tol)


def linear(u):
    """Constant speed profile: ``u``."""
    return np.asarray(u, dtype=np.float64)


def ease_in(u):
    """Start from rest, arrive at full speed: ``u²``."""
    u = np.asarray(u, dtype=np.float64)
    return u * u


def ease_out(u):
    """Leave at full speed, stop at rest: ``1 - (1 - u)²``."""
    u = np.asarray(u, dtype=np.float64)
    return 1.0 - (1.0 - u) ** 2


def ease_in_out(u):
    """Start and stop at rest: ``3u² - 2u³`` -- the Hermite basis ``F1`` (zero end tangents)."""
    u = np.asarray(u, dtype=np.float64)
    return u * u * (3.0 - 2.0 * u)


# ---------------------------------------------------------------------------
# Rotation keys: quaternion curves
# ---------------------------------------------------------------------------

def _locate_grid(grid, t):
    seg = np.clip(np.searchsorted(grid, t, side="right") - 1, 0, len(grid) - 2)
    return seg, (t - grid[seg]) / (grid[seg + 1] - grid[seg])


def _align_signs(q):
    """Flip keys so that consecutive ones have a non-negative 4D dot product (q ≡ -q)."""
    d = np.einsum("ni,ni->n", q[:-1], q[1:])
    sign = np.cumprod(np.where(d < 0, -1.0, 1.0))
    return np.concatenate([q[:1], q[1:] * sign[:, None]])


def _as_unit_keys(quaternions, name="quaternions", min_count=2):
    from ._validate import check_unit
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

    Notes
    -----
    Only C⁰: the angular velocity jumps at the keys. ``evaluate(t, derivative=0)``
    returns unit quaternions of shape ``t.shape + (4,)``; only ``derivative=0``.
    """

    def __init__(self, quaternions, grid=None, *, shortest=True):
        q = _as_unit_keys(quaternions)
        self._grid = _as_grid(grid, q.shape[0])
        self.keys = _align_signs(q) if shortest else q.copy()

    def evaluate(self, t, derivative=0):
        """Unit quaternions at ``t`` (shape ``t.shape + (4,)``); ``t`` within the key times."""
        from . import quaternion as quat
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

    Notes
    -----
    Open ends use the reflected neighbour ``q_{-1} = q_0 q_1⁻¹ q_0`` (the
    same rotation step again), as the reflected points of :class:`CatmullRom`.
    ``evaluate(t, derivative=0)`` returns unit quaternions; only ``derivative=0``.
    """

    def __init__(self, quaternions, tension=0.0, continuity=0.0, bias=0.0, closed=False, *,
                 grid=None, shortest=True):
        from . import quaternion as quat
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
            ext = _align_signs(ext)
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
        """Unit quaternions at ``t`` (shape ``t.shape + (4,)``); ``t`` within the key times."""
        from . import quaternion as quat
        t = self._prepare(t, derivative)
        seg, u = _locate_grid(self._grid, t)
        c = self._ctrl[seg]                                   # (..., 4, 4)
        uu = u[..., None]
        # De Casteljau with slerp: 3 + 2 + 1 interpolations
        p = quat.slerp(c[..., :-1, :], c[..., 1:, :], uu, shortest=False)
        p = quat.slerp(p[..., :-1, :], p[..., 1:, :], uu, shortest=False)
        return quat.slerp(p[..., 0, :], p[..., 1, :], u, shortest=False)

    __call__ = evaluate
