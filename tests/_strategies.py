"""Hypothesis strategies for the maths tests: inputs that hypothesis draws (and shrinks) itself.

Each strategy builds its values from plain floats, so a failing case shrinks to
small, readable numbers (an axis along x, an angle of 0 or π, a step of length
one), rather than to a random seed.
"""
from __future__ import annotations

import numpy as np
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

PI = float(np.pi)

#: Angles in radians over two full turns, with the special values mixed in.
angles = st.one_of(
    st.floats(-2 * PI, 2 * PI, allow_nan=False),
    st.sampled_from([0.0, 1e-12, PI / 2, PI - 1e-9, PI, -PI, 2 * PI]),
)

#: Angles of a rotation in [0, π], near 0 and near π included.
half_turn_angles = st.one_of(
    st.floats(0.0, PI, allow_nan=False),
    st.sampled_from([0.0, 1e-12, 1e-6, PI - 1e-6, PI - 1e-9, PI]),
)

#: Parameters of interpolation in [0, 1].
unit_t = st.floats(0.0, 1.0, allow_nan=False)


def _unit_rows(a: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(a, axis=-1, keepdims=True)
    return np.where(n > 1e-3, a / np.where(n > 1e-3, n, 1.0), np.eye(a.shape[-1])[0])


def axes(n: int | None = None):
    """Non-zero rotation axes ``(3,)`` (or ``(n, 3)``), unit length."""
    shape = 3 if n is None else (n, 3)
    return arrays(np.float64, shape, elements=st.floats(-1, 1, allow_nan=False)).map(_unit_rows)


def unit_quats(n: int | None = None):
    """Unit quaternions ``(4,)`` (or ``(n, 4)``), both signs, ``w`` of any sign."""
    shape = 4 if n is None else (n, 4)
    return arrays(np.float64, shape, elements=st.floats(-1, 1, allow_nan=False)).map(_unit_rows)


def points(n: int, dim: int = 2, min_step: float = 0.05, max_step: float = 3.0):
    """``n`` points ``(n, dim)`` whose consecutive distances lie in ``[min_step, max_step]``.

    Built as a start point plus steps (direction times length), so no filter
    rejects draws and consecutive points never coincide.
    """
    start = arrays(np.float64, dim, elements=st.floats(-3, 3, allow_nan=False))
    dirs = arrays(np.float64, (n - 1, dim), elements=st.floats(-1, 1, allow_nan=False))
    lengths = arrays(np.float64, n - 1, elements=st.floats(min_step, max_step, allow_nan=False))

    def build(args):
        p0, d, r = args
        d = _unit_rows(d)
        return np.concatenate([p0[None], p0 + np.cumsum(d * r[:, None], axis=0)])

    return st.tuples(start, dirs, lengths).map(build)


def vectors(shape, bound: float = 10.0):
    """Float arrays of ``shape`` with entries in ``[-bound, bound]``."""
    return arrays(np.float64, shape, elements=st.floats(-bound, bound, allow_nan=False))


def rigid(n: int, scale: float = 4.0):
    """Rigid transforms: unit quaternions ``(n, 4)`` and translations ``(n, 3)``."""
    return st.tuples(unit_quats(n), vectors((n, 3), scale))
