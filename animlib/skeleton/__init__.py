"""Skeletons, poses and forward kinematics (the lecture's "Kostra" and "Animace kostry").

A skeleton is a tree of joints. Each joint is a coordinate system given relative
to its parent by a local transform, stored as SQT (scale, rotation quaternion,
translation). The skeleton is designed in a *bind pose*; an animation replaces
the local transforms frame by frame and *forward kinematics* composes them down
the tree into model-space matrices.

- :mod:`~animlib.skeleton.pose`: :class:`Pose`, :func:`sqt_to_matrix`,
  :func:`matrix_to_sqt` (and the kernel ``_sqt_to_matrix_impl``);
- :mod:`~animlib.skeleton.hierarchy`: :class:`Skeleton`,
  :func:`forward_kinematics`, :func:`model_to_local`.

Conventions
-----------
- Joints are stored in topological order: ``parents[j] < j`` and
  ``parents[root] == -1`` (exactly one root, joint 0).
- Quaternions are ``(w, x, y, z)``, scalar first, Hamilton product.
- Matrices are 4×4 homogeneous and act on column vectors, ``v' = M v``.
- A local transform is ``M = T · R · S`` (scale first, then rotate, then
  translate) and ``model(j) = model(parent(j)) · local(j)``.
- Every array may carry leading (frame) axes: a pose of a clip is
  ``(F, J, 3)`` / ``(F, J, 4)`` / ``(F, J, 3)``.
"""
from animlib.skeleton.hierarchy import Skeleton, forward_kinematics, model_to_local
from animlib.skeleton.pose import _sqt_to_matrix_impl  # noqa: F401  (the agreed kernel home)
from animlib.skeleton.pose import Pose, matrix_to_sqt, sqt_to_matrix

__all__ = [
    "Pose",
    "Skeleton",
    "forward_kinematics",
    "model_to_local",
    "sqt_to_matrix",
    "matrix_to_sqt",
]
