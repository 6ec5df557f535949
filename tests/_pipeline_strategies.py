"""Hypothesis strategies for the pipeline tests: quaternions, angles, points, skeletons, poses
(the maths tests have theirs in ``_strategies.py``).

The property tests draw their inputs from these (rather than only a seed for a
numpy generator), so hypothesis can shrink a failing case to a small one.
Import them as ``from _pipeline_strategies import unit_quaternions`` (pytest puts
``tests/`` on the path).
"""
from __future__ import annotations

import numpy as np
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from animlib.skeleton import Pose, Skeleton

__all__ = ["angles", "points", "unit_vectors", "unit_quaternions", "scales", "skeletons",
           "poses"]


def _shape(shape) -> tuple:
    return (shape,) if isinstance(shape, int) else tuple(shape)


def angles(lo: float = -np.pi, hi: float = np.pi) -> st.SearchStrategy:
    """Angles (rad) in ``[lo, hi]``, finite floats."""
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


def points(shape=(), *, bound: float = 10.0) -> st.SearchStrategy:
    """Arrays ``shape + (3,)`` of coordinates in ``[-bound, bound]``."""
    return hnp.arrays(np.float64, _shape(shape) + (3,),
                      elements=st.floats(-bound, bound, allow_nan=False, width=64))


def _normalised(shape, n, min_norm=0.1):
    """Arrays ``shape + (n,)`` with components in ``[-1, 1]``, scaled to unit length."""
    raw = hnp.arrays(np.float64, _shape(shape) + (n,),
                     elements=st.floats(-1.0, 1.0, allow_nan=False, width=64))
    ok = raw.filter(lambda a: np.all(np.linalg.norm(a, axis=-1) > min_norm))
    return ok.map(lambda a: a / np.linalg.norm(a, axis=-1, keepdims=True))


def unit_vectors(shape=()) -> st.SearchStrategy:
    """Unit 3-vectors of shape ``shape + (3,)``."""
    return _normalised(shape, 3)


def unit_quaternions(shape=()) -> st.SearchStrategy:
    """Unit quaternions ``(w, x, y, z)`` of shape ``shape + (4,)``, both hemispheres."""
    return _normalised(shape, 4)


def scales(shape=(), *, lo: float = 0.5, hi: float = 2.0) -> st.SearchStrategy:
    """Positive per-axis scales ``shape + (3,)`` in ``[lo, hi]``."""
    return hnp.arrays(np.float64, _shape(shape) + (3,),
                      elements=st.floats(lo, hi, allow_nan=False, width=64))


@st.composite
def skeletons(draw, *, min_joints: int = 1, max_joints: int = 8, scaled: bool = False):
    """Random skeletons: any tree in topological order, random bind rotations and offsets."""
    n = draw(st.integers(min_joints, max_joints))
    parents = [-1] + [draw(st.integers(0, j - 1)) for j in range(1, n)]
    s = draw(scales(n)) if scaled else np.ones((n, 3))
    bind = Pose(s, draw(unit_quaternions(n)), draw(points(n, bound=2.0)))
    return Skeleton([f"j{j}" for j in range(n)], parents, bind)


@st.composite
def poses(draw, n_joints: int, shape=(), *, scaled: bool = False, bound: float = 2.0):
    """Poses of ``n_joints`` joints with frame shape ``shape``."""
    lead = _shape(shape) + (n_joints,)
    s = draw(scales(lead)) if scaled else np.ones(lead + (3,))
    return Pose(s, draw(unit_quaternions(lead)), draw(points(lead, bound=bound)))
