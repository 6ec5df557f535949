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
