"""Assertions for tests of rotation code (numpy only).

A unit quaternion and its negative are the same rotation (the double cover),
so comparing quaternions component by component fails for correct code that
happens to return ``-q``. :func:`assert_same_rotation` compares up to that sign.
"""
from __future__ import annotations

import numpy as np

__all__ = ["assert_same_rotation"]


def assert_same_rotation(a, b, *, atol: float = 1e-10, err_msg: str = "") -> None:
    """Assert that quaternions ``a`` and ``b`` are the same rotations (``q ≡ -q``).

    Each ``b`` is flipped to the sign nearer its ``a`` (``dot(a, b) >= 0``), then
    the components are compared with :func:`numpy.testing.assert_allclose`
    (absolute tolerance only), so the message shows the worst element.

    Parameters
    ----------
    a, b : array_like, shape (..., 4)
        Quaternions ``(w, x, y, z)``; leading axes broadcast.
    atol : float
        Absolute tolerance on every component after the sign flip (a rotation
        angle error of about ``2 * atol`` radians for unit quaternions).
    err_msg : str
        Extra text for the failure message.

    Returns
    -------
    None

    Raises
    ------
    AssertionError
        If some pair differs by more than ``atol`` in a component, or the
        shapes do not broadcast or do not end in 4.

    Examples
    --------
    >>> import numpy as np
    >>> assert_same_rotation([1.0, 0, 0, 0], [-1.0, 0, 0, 0])
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.shape[-1:] != (4,) or b.shape[-1:] != (4,):
        raise AssertionError(f"expected quaternions of shape (..., 4), got {a.shape} and {b.shape}")
    a, b = np.broadcast_arrays(a, b)
    d = np.einsum("...i,...i->...", a, b)
    b = np.where((d < 0)[..., None], -b, b)
    np.testing.assert_allclose(a, b, rtol=0.0, atol=atol,
                               err_msg=err_msg or "quaternions differ (compared up to sign)")
