"""Easing profiles ``[0, 1] -> [0, 1]`` and the smoothstep.

One home for the smoothstep ``3x² - 2x³`` (clamped to ``[0, 1]``), the
C¹ step that blends, rigs and lesson models use.
"""
from __future__ import annotations

import numpy as np

from .._validate import as_float_array

__all__ = ["smoothstep", "linear", "ease_in", "ease_out", "ease_in_out"]


def _smoothstep_impl(x):
    """``3x² - 2x³`` of ``x`` clamped to ``[0, 1]``, unvalidated (kernel of :func:`smoothstep`)."""
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def smoothstep(x) -> np.ndarray:
    """The C¹ step ``3x² - 2x³`` on ``x`` clamped to ``[0, 1]``.

    0 below 0, 1 above 1, with zero slope at both ends: the Hermite basis
    ``F1`` (zero end tangents). Used for cross-fades, rig weights and the
    easing profile :func:`ease_in_out`.

    Parameters
    ----------
    x : array_like, shape (...)
        Any finite values.

    Returns
    -------
    ndarray, shape (...)
        Values in ``[0, 1]``.

    See Also
    --------
    ease_in_out, animlib.curves.hermite_basis
    """
    return _smoothstep_impl(as_float_array(x, "x"))


def linear(u):
    """Constant speed profile: ``u``.

    Parameters
    ----------
    u : array_like, shape (...)
        Fractions of the duration, in ``[0, 1]``.

    Returns
    -------
    ndarray, shape (...)
        Fractions of the distance, ``u``.

    See Also
    --------
    ease_in, ease_out, ease_in_out, animlib.curves.ArcLengthCurve.along
    """
    return np.asarray(u, dtype=np.float64)


def ease_in(u):
    """Start from rest, arrive at full speed: ``u²``.

    Parameters
    ----------
    u : array_like, shape (...)
        Fractions of the duration, in ``[0, 1]``.

    Returns
    -------
    ndarray, shape (...)
        Fractions of the distance, ``u²``.

    See Also
    --------
    linear, ease_out, ease_in_out
    """
    u = np.asarray(u, dtype=np.float64)
    return u * u


def ease_out(u):
    """Leave at full speed, stop at rest: ``1 - (1 - u)²``.

    Parameters
    ----------
    u : array_like, shape (...)
        Fractions of the duration, in ``[0, 1]``.

    Returns
    -------
    ndarray, shape (...)
        Fractions of the distance, ``1 - (1 - u)²``.

    See Also
    --------
    linear, ease_in, ease_in_out
    """
    u = np.asarray(u, dtype=np.float64)
    return 1.0 - (1.0 - u) ** 2


def ease_in_out(u):
    """Start and stop at rest: ``3u² - 2u³`` -- the :func:`smoothstep` on ``[0, 1]``.

    Parameters
    ----------
    u : array_like, shape (...)
        Fractions of the duration, in ``[0, 1]``.

    Returns
    -------
    ndarray, shape (...)
        Fractions of the distance, ``3u² - 2u³``.

    See Also
    --------
    smoothstep, linear, ease_in, ease_out
    """
    return _smoothstep_impl(np.asarray(u, dtype=np.float64))


