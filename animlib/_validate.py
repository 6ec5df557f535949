"""Input validation shared by every module.

Validation is kept apart from the numerical kernels (as pytransform3d does): the
public functions call these helpers at their boundary, then run plain numpy.
Every error is a :class:`ValueError` that names the argument and, where there is
one, the offending element by its index.
"""
from __future__ import annotations

import numpy as np

__all__ = [
    "as_float_array",
    "check_finite",
    "check_unit",
    "check_tree",
    "first_bad_index",
    "UNIT_TOLERANCE",
]

#: Tolerance on ``| |q| - 1 |`` for arguments documented as unit quaternions.
UNIT_TOLERANCE = 1e-6


def first_bad_index(mask: np.ndarray) -> tuple:
    """Return the index tuple of the first ``True`` element of ``mask``."""
    flat = int(np.flatnonzero(mask.ravel())[0])
    return tuple(int(i) for i in np.unravel_index(flat, mask.shape))


def _fmt_index(idx: tuple) -> str:
    return "[" + ", ".join(str(i) for i in idx) + "]" if idx else "(scalar)"


def as_float_array(x, name: str, *, trailing: tuple | None = None,
                   min_ndim: int = 0, finite: bool = True) -> np.ndarray:
    """Convert ``x`` to a float64 array and check its trailing shape.

    Parameters
    ----------
    x : array_like
        The argument.
    name : str
        The argument's name, used in error messages.
    trailing : tuple of int, optional
        Required trailing shape, e.g. ``(4,)`` for quaternions or ``(3, 3)``
        for rotation matrices.
    min_ndim : int, optional
        Minimum number of dimensions.
    finite : bool, optional
        If true (default), NaN and infinity are rejected.

    Raises
    ------
    ValueError
        If the array cannot be built, has the wrong trailing shape, too few
        dimensions, or (with ``finite``) a non-finite element.
    """
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: cannot convert to a float array ({exc})") from None
    if trailing is not None:
        k = len(trailing)
        if a.ndim < k or tuple(a.shape[a.ndim - k:]) != tuple(trailing):
            want = "(..., " + ", ".join(str(t) for t in trailing) + ")"
            raise ValueError(f"{name}: expected shape {want}, got {a.shape}")
    if a.ndim < min_ndim:
        raise ValueError(f"{name}: expected at least {min_ndim} dimensions, got shape {a.shape}")
    if finite:
        check_finite(a, name)
    return a


def check_finite(a: np.ndarray, name: str) -> None:
    """Raise ``ValueError`` naming the first non-finite element of ``a``."""
    bad = ~np.isfinite(a)
    if bad.any():
        idx = first_bad_index(bad)
        raise ValueError(f"{name}: non-finite value {float(a[idx])} at index {_fmt_index(idx)}")


def check_unit(q: np.ndarray, name: str, tol: float = UNIT_TOLERANCE) -> None:
    """Raise ``ValueError`` if any quaternion along the last axis is not unit.

    The test is ``abs(norm(q) - 1) <= tol``; the message names the first
    offending quaternion by its leading index and gives its norm.
    """
    n = np.sqrt(np.einsum("...i,...i->...", q, q))
    bad = np.abs(n - 1.0) > tol
    if np.any(bad):
        idx = first_bad_index(np.atleast_1d(bad)) if np.ndim(bad) else ()
        norm = float(np.asarray(n)[idx]) if idx else float(n)
        raise ValueError(
            f"{name}: quaternion at index {_fmt_index(idx)} is not unit "
            f"(norm {norm:.9g}, tolerance {tol:g})"
        )


def check_tree(names, parents) -> tuple[tuple, np.ndarray, dict]:
    """Check a joint hierarchy given as names and parent indices (topological order).

    Parameters
    ----------
    names : sequence of str, length J
        Unique, non-empty names.
    parents : sequence of int, length J
        ``parents[0] == -1`` (the single root) and ``parents[j] < j`` otherwise.

    Returns
    -------
    names : tuple of str
    parents : ndarray of int64, shape (J,)
    index : dict
        Name → index.

    Raises
    ------
    ValueError
        On duplicate or non-string names, lengths that differ, no root or
        several roots, a parent index out of range, a cycle (named joint by
        joint), or a parent stored after its child.
    """
    names = tuple(names)
    for j, n in enumerate(names):
        if not isinstance(n, str) or not n:
            raise ValueError(f"names: element [{j}] is {n!r}, expected a non-empty str")
    seen: dict[str, int] = {}
    for j, n in enumerate(names):
        if n in seen:
            raise ValueError(f"names: duplicate name {n!r} at [{seen[n]}] and [{j}]")
        seen[n] = j
    try:
        p_raw = np.asarray(parents)
        if p_raw.dtype.kind == "f" and np.any(p_raw != np.round(p_raw)):
            raise TypeError
        p = p_raw.astype(np.int64)
    except (TypeError, ValueError):
        raise ValueError(f"parents: expected a sequence of integers, got {parents!r}") from None
    if p.ndim != 1 or len(p) != len(names):
        raise ValueError(f"parents: expected shape ({len(names)},) to match names, "
                         f"got {p.shape}")
    J = len(names)
    if J == 0:
        raise ValueError("names: a skeleton needs at least one joint")
    roots = np.flatnonzero(p < 0)
    if len(roots) == 0:
        raise ValueError("parents: no root (no element equal to -1); "
                         f"joint 0 {names[0]!r} has parent {int(p[0])}")
    if np.any(p < -1):
        j = int(np.flatnonzero(p < -1)[0])
        raise ValueError(f"parents: element [{j}] ({names[j]!r}) is {int(p[j])}; "
                         "only the root may be negative (-1)")
    if len(roots) > 1:
        raise ValueError(f"parents: {len(roots)} roots at indices {roots.tolist()}; "
                         "exactly one joint may have parent -1")
    if roots[0] != 0:
        raise ValueError(f"parents: the root must be joint 0, found root at [{int(roots[0])}] "
                         f"({names[int(roots[0])]!r})")
    if np.any(p >= J):
        j = int(np.flatnonzero(p >= J)[0])
        raise ValueError(f"parents: element [{j}] ({names[j]!r}) is {int(p[j])}, "
                         f"out of range for {J} joints")
    bad = np.flatnonzero(p >= np.arange(J))
    if len(bad):
        j = int(bad[0])
        cycle = _find_cycle(p, j)
        if cycle is not None:
            path = " -> ".join(f"{names[c]!r}[{c}]" for c in cycle)
            raise ValueError(f"parents: cycle {path}")
        raise ValueError(
            f"parents: joint [{j}] ({names[j]!r}) has parent [{int(p[j])}] "
            f"({names[int(p[j])]!r}) stored after it; joints must be in topological "
            "order (parent index < child index)"
        )
    return names, p, seen


def _find_cycle(p: np.ndarray, j: int) -> list | None:
    """Follow parents from ``j``; return the joints of a cycle if one is met."""
    seen: dict[int, int] = {}
    path = []
    k = j
    while k >= 0 and k not in seen:
        seen[k] = len(path)
        path.append(k)
        k = int(p[k])
    if k < 0:
        return None
    return path[seen[k]:] + [k]
