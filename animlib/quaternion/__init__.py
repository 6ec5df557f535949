"""Quaternions for 3D rotation, vectorised over leading axes.

Conventions
-----------
* A quaternion is an array of shape ``(..., 4)`` ordered ``(w, x, y, z)``:
  scalar first, as the lecture writes ``q = (w, x, y, z) = (r, v)``.
  Other orders only through :func:`from_xyzw` / :func:`to_xyzw` (glTF, scipy).
* The product is Hamilton's, ``i² = j² = k² = ijk = -1``, so
  ``mul(p, q)`` is the rotation ``q`` followed by ``p`` (like ``P @ Q``).
* Rotations are active and act on column vectors: ``rotate(q, v) == to_matrix(q) @ v``.
* A unit quaternion and its negative are the same rotation (double cover).
  Every interpolation takes ``shortest=True`` by default, which flips ``q`` to
  ``-q`` when ``dot(p, q) < 0``.
* Angles are in radians.
* Every function broadcasts over the leading axes of its arguments.
* The hot paths (:func:`mul`, :func:`rotate`, :func:`slerp`) evaluate long
  arrays in cache-sized blocks of 8192 elements, each block fully vectorised
  (see ``_blocked``); results are identical to one pass.

Which functions need unit quaternions
-------------------------------------
Functions that read a quaternion *as a rotation* require unit input and raise
``ValueError`` when ``abs(norm(q) - 1) > UNIT_TOLERANCE`` (``1e-6``, from
:mod:`animlib._validate`): :func:`rotate`, :func:`rotate_sandwich`,
:func:`to_matrix`, :func:`to_axis_angle`, :func:`to_euler`,
:func:`to_rotation_vector`, :func:`nlerp`, :func:`slerp`.
The algebra accepts any finite quaternion: :func:`add`, :func:`dot`,
:func:`mul`, :func:`conj`, :func:`norm`, :func:`lerp`, :func:`exp`,
:func:`align_signs`; :func:`inv`, :func:`normalize`, :func:`log` and
:func:`angle_between` accept any non-zero quaternion and reject zero. Every function rejects NaN and
infinity and wrong trailing shapes with a ``ValueError`` naming the argument.

The package
-----------
* :mod:`~animlib.quaternion.algebra` -- identity, add, dot, mul, conj, norm,
  inv, normalize, random (and the shared validation and cache blocking);
* :mod:`~animlib.quaternion.conversions` -- axis-angle, rotate, matrices,
  Euler angles, rotation vectors, scalar-last order;
* :mod:`~animlib.quaternion.interpolation` -- lerp, nlerp, slerp, exp, log,
  angle_between, align_signs.

Every name is re-exported here: ``from animlib import quaternion as quat;
quat.mul(p, q)``. Options are keyword-only (``slerp(p, q, t, shortest=False)``,
``from_euler(a, "zxy", extrinsic=True)``, ``random((5,), rng=0)``).
"""
from __future__ import annotations

from .algebra import (UNIT_TOLERANCE, add, conj, dot, identity, inv, mul, norm, normalize,
                      random)
from .conversions import (EULER_ORDERS, from_axis_angle, from_euler, from_matrix,
                          from_rotation_vector, from_xyzw, rotate, rotate_sandwich,
                          to_axis_angle, to_euler, to_matrix, to_rotation_vector, to_xyzw)
from .interpolation import align_signs, angle_between, exp, lerp, log, nlerp, slerp

# Unvalidated kernels that sibling modules of animlib may call (explicit re-exports).
from .algebra import _mul as _mul
from .conversions import _from_matrix_impl as _from_matrix_impl
from .conversions import _parse_order as _parse_order
from .conversions import _rotate as _rotate
from .conversions import _to_euler_impl as _to_euler_impl
from .interpolation import _align_signs_impl as _align_signs_impl
from .interpolation import _angle_between_impl as _angle_between_impl
from .interpolation import _slerp as _slerp

__all__ = [
    "identity", "add", "dot", "mul", "conj", "inv", "norm", "normalize", "random",
    "from_axis_angle", "to_axis_angle", "rotate", "rotate_sandwich",
    "to_matrix", "from_matrix", "from_euler", "to_euler", "EULER_ORDERS",
    "from_rotation_vector", "to_rotation_vector", "from_xyzw", "to_xyzw",
    "lerp", "nlerp", "slerp", "exp", "log", "angle_between", "align_signs",
    "UNIT_TOLERANCE",
]
