"""Quaternion algebra: validation, cache blocking, the Hamilton product and friends.

Conventions are stated in :mod:`animlib.quaternion`. The validation helpers and
:func:`_blocked` here are shared by the sibling modules of the package.

References
----------
.. [Shoemake92] K. Shoemake, "Uniform random rotations", Graphics Gems III,
   1992, pp. 124-132.
"""
from __future__ import annotations

import numpy as np

from .._validate import UNIT_TOLERANCE, as_float_array, check_finite, check_unit

__all__ = ["identity", "add", "dot", "mul", "conj", "inv", "norm", "normalize", "random",
           "UNIT_TOLERANCE"]


# --------------------------------------------------------------------------- validation
# Fast paths: one vectorised test, and the shared helpers only build the message.

def _arr(x, name: str, trailing: tuple | None = (4,), finite: bool = True) -> np.ndarray:
    a = as_float_array(x, name, trailing=trailing, finite=False)
    if finite and not np.isfinite(a).all():
        check_finite(a, name)
    return a


def _check_result(out: np.ndarray, inputs: dict, total=None) -> np.ndarray:
    """Reject non-finite input by looking at the output once.

    For the products used here a NaN or infinity in any input reaches the
    output (``inf * 0`` is NaN), so one ``sum`` of the result (``total``, if
    already known) replaces a per-input scan. Only when it is not finite are
    the inputs scanned, to name the offending element; finite inputs with a
    non-finite result overflowed.
    """
    with np.errstate(over="ignore", invalid="ignore"):
        if np.isfinite(out.sum() if total is None else total):
            return out
    for name, a in inputs.items():
        check_finite(a, name)
    if not np.isfinite(out).all():
        raise ValueError(f"{', '.join(inputs)}: the result overflows float64 "
                         f"(inputs are finite but too large)")
    return out


def _sqnorm(q: np.ndarray) -> np.ndarray:
    return np.einsum("...i,...i->...", q, q)


#: |q|² outside this range lost precision (underflow towards subnormals) or overflowed.
_N2_LO, _N2_HI = 2.0 ** -968, 2.0 ** 968


def _scaled_sqnorm(q: np.ndarray):
    """``(n2, s)`` with ``q / s[..., None]`` of squared norm ``n2`` and no overflow or
    underflow (as ``np.hypot`` does: divide by the largest component first).

    The fast path: where every plain ``|q|²`` is in range (two reductions decide it
    for the whole batch), ``n2`` is exactly :func:`_sqnorm` and ``s`` is ``None``.
    Otherwise only the rows out of range are rescaled (``s`` is 1 elsewhere). A zero
    quaternion gives ``n2 = 0``.
    """
    n2 = _sqnorm(q)
    if not n2.size or (n2.min() >= _N2_LO and n2.max() <= _N2_HI):
        return n2, None
    shape = n2.shape
    n2, q2 = np.array(n2).reshape(-1), q.reshape(-1, q.shape[-1])
    s = np.ones(n2.shape)
    bad = ~((n2 >= _N2_LO) & (n2 <= _N2_HI))
    m = np.abs(q2[bad]).max(axis=-1)
    m = np.where(m > 0, m, 1.0)
    n2[bad] = _sqnorm(q2[bad] / m[:, None])    # a zero row stays 0 (m was set to 1)
    s[bad] = m
    return n2.reshape(shape), s.reshape(shape)


def _sqnorm_check(q: np.ndarray) -> np.ndarray:
    # for validation only: (q * q) @ ones is about twice as fast as einsum for a
    # last axis of 4, but BLAS may round a batch differently from a single row,
    # so results that are returned use the deterministic _sqnorm.
    with np.errstate(over="ignore", invalid="ignore"):   # huge or NaN input fails below
        return (q * q) @ np.ones(q.shape[-1])


def _require_unit(q: np.ndarray, name: str, n2: np.ndarray | None = None) -> None:
    if n2 is None:
        n2 = _sqnorm_check(q)
    lo, hi = (1.0 - UNIT_TOLERANCE) ** 2, (1.0 + UNIT_TOLERANCE) ** 2
    # min and max propagate NaN, so these two reductions check finiteness as well
    if n2.size and not (n2.min() >= lo and n2.max() <= hi):
        check_finite(q, name)
        with np.errstate(over="ignore"):
            check_unit(q, name)


def _require_nonzero(n2: np.ndarray, name: str) -> None:
    zero = n2 == 0.0
    if np.any(zero):
        idx = tuple(int(i) for i in np.argwhere(np.atleast_1d(zero))[0]) if np.ndim(zero) else ()
        where = "[" + ", ".join(map(str, idx)) + "]" if idx else "(scalar)"
        raise ValueError(f"{name}: zero quaternion at index {where} (|q|² is 0 in floating point, "
                         "so it has no direction)")


# --------------------------------------------------------------------------- cache blocking

#: Elements per block in :func:`_blocked` (temporaries of a block stay in L2 cache).
_BLOCK = 8192


def _blocked(kernel, arrays, cores, out_core, unit=(), names=()):
    """Evaluate ``kernel(*arrays)`` block by block along the flattened leading axes.

    The hot kernels (mul, rotate, slerp) make 10-30 elementwise numpy passes;
    over 10⁶ elements every pass streams its operands from main memory. Cut
    into blocks of ``_BLOCK`` elements, each still fully vectorised, the
    temporaries stay in cache, which is about 3× faster on 10⁶ elements. The
    loop runs over blocks (``n / _BLOCK`` iterations), never over elements.

    Parameters
    ----------
    kernel : callable
        Vectorised function of the (blocked) arrays; broadcasts like numpy.
    arrays : list of ndarray
        Arguments, each with ``cores[i]`` trailing core axes; their leading
        shapes must be equal or ``()`` (else the kernel runs unblocked).
    out_core : tuple
        Trailing shape of the result.
    unit : tuple of int
        Indices of arguments that must be unit quaternions (checked per block,
        and on failure again on the whole argument for the message).
    names : tuple of str
        Argument names for the messages, aligned with ``arrays``.

    Returns
    -------
    out : ndarray
        ``kernel``'s result of shape ``lead + out_core``.
    total : float
        Sum of the result (NaN or infinite iff some element is).
    """
    leads = [a.shape[:a.ndim - c] for a, c in zip(arrays, cores, strict=True)]
    shape = np.broadcast_shapes(*leads)
    n = int(np.prod(shape))
    full = [lead == shape and lead != () for lead in leads]
    if n < 2 * _BLOCK or not all(f or lead == () for f, lead in zip(full, leads, strict=True)):
        for i in unit:
            _require_unit(arrays[i], names[i])
        out = kernel(*arrays)
        return out, out.sum()
    for i in unit:
        if not full[i]:
            _require_unit(arrays[i], names[i])
    flat = [a.reshape((n,) + a.shape[a.ndim - c:]) if f else a
            for a, c, f in zip(arrays, cores, full, strict=True)]
    lo, hi = (1.0 - UNIT_TOLERANCE) ** 2, (1.0 + UNIT_TOLERANCE) ** 2
    out = np.empty((n,) + tuple(out_core))
    total = 0.0
    for start in range(0, n, _BLOCK):          # over blocks of _BLOCK elements
        sl = slice(start, start + _BLOCK)
        blk = [a[sl] if f else a for a, f in zip(flat, full, strict=True)]
        for i in unit:
            if full[i]:
                n2 = _sqnorm_check(blk[i])
                if not (n2.min() >= lo and n2.max() <= hi):
                    _require_unit(arrays[i], names[i])      # raises, naming the global index
        r = kernel(*blk)
        out[sl] = r
        total += r.sum()
    return out.reshape(shape + tuple(out_core)), total


# --------------------------------------------------------------------------- algebra

def identity(shape=()) -> np.ndarray:
    """Identity rotations ``(1, 0, 0, 0)``.

    Parameters
    ----------
    shape : int or tuple of int
        Leading shape; the result has shape ``shape + (4,)``.

    Returns
    -------
    ndarray, shape (..., 4)

    See Also
    --------
    random, animlib.dualquat.identity
    """
    shape = (shape,) if np.isscalar(shape) else tuple(shape)
    q = np.zeros(shape + (4,))
    q[..., 0] = 1.0
    return q


def add(p, q) -> np.ndarray:
    """Component-wise sum ``p + q`` ("součet po složkách").

    Parameters
    ----------
    p, q : array_like, shape (..., 4)
        Any finite quaternions; leading axes broadcast.

    Returns
    -------
    ndarray, shape (..., 4)

    See Also
    --------
    dot, mul
    """
    return _arr(p, "p") + _arr(q, "q")


def dot(p, q) -> np.ndarray:
    """Component-wise (4D) dot product ``w1 w2 + x1 x2 + y1 y2 + z1 z2``.

    For unit quaternions ``|dot(p, q)| = cos(θ/2)`` where θ is the angle of the
    rotation taking ``p`` to ``q``; a negative sign says that ``-q`` is nearer
    to ``p`` than ``q`` on the 4D sphere (the shortest-path test).

    Parameters
    ----------
    p, q : array_like, shape (..., 4)
        Any finite quaternions; leading axes broadcast.

    Returns
    -------
    ndarray, shape (...)

    See Also
    --------
    angle_between, norm
    """
    p, q = _arr(p, "p"), _arr(q, "q")
    return np.einsum("...i,...i->...", *np.broadcast_arrays(p, q))


def _mul(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    # Hamilton product through the Cayley-Dickson form q = a + b j with complex
    # a = w + x i, b = y + z i (j c = conj(c) j):
    #   (a + b j)(c + d j) = (a c - b conj(d)) + (a d + b conj(c)) j.
    # Viewing (..., 4) floats as (..., 2) complex halves the number of array passes
    # compared with the 16 real products (same arithmetic, fewer temporaries).
    pc = np.ascontiguousarray(p).view(np.complex128)
    qc = np.ascontiguousarray(q).view(np.complex128)
    a, b = pc[..., 0], pc[..., 1]
    c, d = qc[..., 0], qc[..., 1]
    shape = np.broadcast_shapes(a.shape, c.shape)
    out = np.empty(shape + (2,), dtype=np.complex128)
    tmp = np.empty(shape, dtype=np.complex128)
    o0, o1 = out[..., 0], out[..., 1]
    np.multiply(a, c, out=o0)
    np.conjugate(d, out=tmp)
    tmp *= b
    o0 -= tmp
    np.multiply(a, d, out=o1)
    np.conjugate(c, out=tmp)
    tmp *= b
    o1 += tmp
    return out.view(np.float64)


def mul(p, q) -> np.ndarray:
    """Hamilton product ``p q``.

    ``(r1, v1)(r2, v2) = (r1 r2 - v1·v2, r1 v2 + r2 v1 + v1 × v2)``.
    For unit quaternions, ``mul(p, q)`` rotates by ``q`` first, then by ``p``:
    ``to_matrix(mul(p, q)) == to_matrix(p) @ to_matrix(q)``.
    Associative, not commutative. Any finite quaternions are accepted.

    Parameters
    ----------
    p, q : array_like, shape (..., 4)
        ``(w, x, y, z)``; leading axes broadcast.

    Returns
    -------
    ndarray, shape (..., 4)

    See Also
    --------
    conj, inv, rotate, animlib.dualquat.mul

    Notes
    -----
    Computed in the Cayley-Dickson form ``(a + b j)(c + d j)`` on complex views
    of the arrays (twice as fast as 16 real products in numpy). numpy's
    vectorised complex multiply may fuse multiply-adds, so an element of a
    batch can differ from the same product computed alone in the last bit.
    """
    p, q = _arr(p, "p", finite=False), _arr(q, "q", finite=False)
    with np.errstate(invalid="ignore", over="ignore"):   # bad input is reported below
        out, total = _blocked(_mul, [p, q], (1, 1), (4,))
    return _check_result(out, {"p": p, "q": q}, total)


def conj(q) -> np.ndarray:
    """Conjugate ``q* = (r, -v)``: for unit ``q`` the inverse (opposite) rotation.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Any finite quaternions.

    Returns
    -------
    ndarray, shape (..., 4)

    See Also
    --------
    inv, mul
    """
    q = _arr(q, "q")
    out = -q
    out[..., 0] = q[..., 0]
    return out


def norm(q) -> np.ndarray:
    """Euclidean norm ``|q| = sqrt(w² + x² + y² + z²)``.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Any finite quaternions.

    Returns
    -------
    ndarray, shape (...)

    See Also
    --------
    normalize, dot
    """
    n2, s = _scaled_sqnorm(_arr(q, "q"))
    return np.sqrt(n2) if s is None else np.sqrt(n2) * s


def inv(q) -> np.ndarray:
    """Inverse ``q⁻¹ = q* / |q|²``, so that ``q q⁻¹ = q⁻¹ q = 1``.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Non-zero finite quaternions (for unit ones this is :func:`conj`).

    Returns
    -------
    ndarray, shape (..., 4)

    Raises
    ------
    ValueError
        If some ``q`` is zero (``|q|²`` is 0 in floating point).

    See Also
    --------
    conj, normalize
    """
    q = _arr(q, "q")
    n2, s = _scaled_sqnorm(q)
    _require_nonzero(n2, "q")
    out = -q
    out[..., 0] = q[..., 0]
    if s is not None:
        # huge or tiny q: q*/|q|² = (q*/s) / (|q/s|² s), no intermediate overflow
        return out / s[..., None] / (n2 * s)[..., None]
    return out / n2[..., None]


def normalize(q) -> np.ndarray:
    """Scale quaternions to unit length, ``q / |q|``.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Non-zero finite quaternions.

    Returns
    -------
    ndarray, shape (..., 4)
        Unit quaternions (``|norm - 1|`` within a few ulps).

    Raises
    ------
    ValueError
        If some ``q`` is zero: a zero quaternion has no direction to keep.

    See Also
    --------
    norm, inv
    """
    q = _arr(q, "q")
    n2, s = _scaled_sqnorm(q)
    _require_nonzero(n2, "q")
    if s is not None:
        return (q / s[..., None]) / np.sqrt(n2)[..., None]
    return q / np.sqrt(n2)[..., None]


def random(shape=(), *, rng=None) -> np.ndarray:
    """Uniformly distributed random unit quaternions (Shoemake's subgroup algorithm [Shoemake92]_).

    Parameters
    ----------
    shape : int or tuple of int
        Leading shape; the default ``()`` gives a single quaternion of shape ``(4,)``.
    rng : numpy.random.Generator or int or None
        Generator or seed (``np.random.default_rng(rng)``).

    Returns
    -------
    ndarray, shape (*shape, 4)
        Unit quaternions, uniform over rotations (Haar measure), with both signs.

    See Also
    --------
    identity
    """
    rng = np.random.default_rng(rng)
    shape = (shape,) if np.isscalar(shape) else tuple(shape)
    u = rng.random(shape + (3,))
    r1, r2 = np.sqrt(1.0 - u[..., 0]), np.sqrt(u[..., 0])
    a1, a2 = 2.0 * np.pi * u[..., 1], 2.0 * np.pi * u[..., 2]
    out = np.empty(shape + (4,))
    out[..., 0] = r2 * np.cos(a2)
    out[..., 1] = r1 * np.sin(a1)
    out[..., 2] = r1 * np.cos(a1)
    out[..., 3] = r2 * np.sin(a2)
    return out
