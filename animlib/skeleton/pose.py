"""SQT transforms and poses: ``M = T · R · S`` and local joint transforms over frames.

A local transform is stored as SQT (scale, rotation quaternion, translation):
``M = T · R · S`` (scale first, then rotate, then translate), acting on column
vectors. :class:`Pose` holds the SQT arrays of every joint, optionally over
leading (frame) axes: ``(..., J, 3)`` / ``(..., J, 4)`` / ``(..., J, 3)``.
:func:`sqt_to_matrix` (kernel :func:`_sqt_to_matrix_impl`, the one home of
SQT → matrix) and :func:`matrix_to_sqt` convert.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from animlib import quaternion as quat
from animlib._validate import as_float_array, check_unit

__all__ = ["Pose", "sqt_to_matrix", "matrix_to_sqt"]


# --------------------------------------------------------------------------- SQT

def sqt_to_matrix(scale, rotation, translation) -> np.ndarray:
    """Build homogeneous matrices ``M = T · R · S`` from SQT arrays.

    Parameters
    ----------
    scale : array_like, shape (..., 3)
        Per-axis scale factors (applied first, along the joint's own axes).
    rotation : array_like, shape (..., 4)
        Unit quaternions ``(w, x, y, z)``.
    translation : array_like, shape (..., 3)
        Translation (applied last).

    Returns
    -------
    ndarray, shape (..., 4, 4)
        Matrices acting on column vectors; the leading axes of the three inputs
        broadcast.

    Raises
    ------
    ValueError
        On a wrong trailing shape, a non-finite value or a non-unit quaternion.

    See Also
    --------
    matrix_to_sqt : the inverse.
    Pose.matrices
    """
    s = as_float_array(scale, "scale", trailing=(3,))
    q = as_float_array(rotation, "rotation", trailing=(4,))
    t = as_float_array(translation, "translation", trailing=(3,))
    check_unit(q, "rotation")
    return _sqt_to_matrix_impl(s, q, t)


def _sqt_to_matrix_impl(scale, rotation, translation) -> np.ndarray:
    """``M = T · R · S`` from float SQT arrays, unvalidated (shapes as :func:`sqt_to_matrix`).

    The kernel under :func:`sqt_to_matrix` (the one home of SQT → matrix);
    sibling modules may call it on unit quaternions they trust. The leading
    axes broadcast.
    """
    s = np.asarray(scale, dtype=np.float64)
    t = np.asarray(translation, dtype=np.float64)
    r = quat.to_matrix(rotation)
    lead = np.broadcast_shapes(s.shape[:-1], r.shape[:-2], t.shape[:-1])
    m = np.zeros(lead + (4, 4))
    # R · diag(s): column k of R scaled by s_k
    m[..., :3, :3] = r * s[..., None, :]
    m[..., :3, 3] = t
    m[..., 3, 3] = 1.0
    return m


def matrix_to_sqt(m) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Split homogeneous matrices ``M = T · R · S`` into scale, rotation, translation.

    The scale of axis *k* is the length of column *k* of the upper 3×3 block. A
    reflection (negative determinant) is represented by a negative x scale. Shear
    cannot be represented by SQT; it is absorbed into the nearest rotation.

    Parameters
    ----------
    m : array_like, shape (..., 4, 4)
        Affine matrices (the last row is ignored).

    Returns
    -------
    scale : ndarray, shape (..., 3)
    rotation : ndarray, shape (..., 4)
        Unit quaternions ``(w, x, y, z)`` with ``w >= 0``.
    translation : ndarray, shape (..., 3)

    Raises
    ------
    ValueError
        On a wrong shape, a non-finite value or a zero-length column (a singular
        scale, which has no rotation).

    See Also
    --------
    sqt_to_matrix : the inverse.
    Pose.from_matrices
    """
    m = as_float_array(m, "m", trailing=(4, 4))
    a = m[..., :3, :3]
    t = m[..., :3, 3].copy()
    s = np.linalg.norm(a, axis=-2)
    if np.any(s <= 1e-12):
        idx = np.argwhere(s <= 1e-12)[0]
        raise ValueError(f"m: zero-length axis (singular scale) at index {list(idx)}")
    neg = np.linalg.det(a) < 0
    s = np.where(neg[..., None], s * np.array([-1.0, 1.0, 1.0]), s)
    r = a / s[..., None, :]
    if np.any(np.abs(np.linalg.det(r) - 1) > 1e-6):
        # shear: project onto the nearest rotation (polar decomposition via SVD)
        u, _, vt = np.linalg.svd(r)
        r = u @ vt
    q = quat.from_matrix(r)
    q = np.where(q[..., :1] < 0, -q, q)
    return s, q, t


# --------------------------------------------------------------------------- Pose

def _shape(shape) -> tuple:
    """A leading shape from an int or a sequence of ints."""
    return (int(shape),) if np.isscalar(shape) else tuple(int(n) for n in shape)


@dataclass(frozen=True)
class Pose:
    """Local joint transforms as SQT arrays, optionally over frames.

    Parameters
    ----------
    scale : array_like, shape (..., J, 3)
    rotation : array_like, shape (..., J, 4)
        Quaternions ``(w, x, y, z)``.
    translation : array_like, shape (..., J, 3)

    The leading (frame) axes of the three arrays broadcast against each other and
    are materialised, so every field has the same leading shape ``pose.shape``.
    The arrays are float64 copies of the inputs; the dataclass is frozen (use
    :meth:`replace` or :meth:`with_joint` to make a changed pose).

    Examples
    --------
    >>> p = Pose.identity(3, shape=(10,))
    >>> p.shape, p.n_joints, p[0].shape
    ((10,), 3, ())
    """

    scale: np.ndarray
    rotation: np.ndarray
    translation: np.ndarray

    def __post_init__(self):
        s = as_float_array(self.scale, "scale", trailing=(3,), min_ndim=2)
        q = as_float_array(self.rotation, "rotation", trailing=(4,), min_ndim=2)
        t = as_float_array(self.translation, "translation", trailing=(3,), min_ndim=2)
        try:
            lead = np.broadcast_shapes(s.shape[:-1], q.shape[:-1], t.shape[:-1])
        except ValueError:
            raise ValueError(
                f"Pose: shapes do not broadcast: scale {s.shape}, rotation {q.shape}, "
                f"translation {t.shape}"
            ) from None
        object.__setattr__(self, "scale", np.array(np.broadcast_to(s, lead + (3,))))
        object.__setattr__(self, "rotation", np.array(np.broadcast_to(q, lead + (4,))))
        object.__setattr__(self, "translation", np.array(np.broadcast_to(t, lead + (3,))))

    # -- construction --------------------------------------------------------
    @classmethod
    def identity(cls, n_joints: int, *, shape=()) -> "Pose":
        """The identity pose: unit scale, identity rotation, zero translation.

        Parameters
        ----------
        n_joints : int
            Number of joints ``J``.
        shape : int or tuple of int, keyword-only
            Leading (frame) shape, e.g. ``(F,)``; default none.

        Returns
        -------
        Pose
            Frame shape ``shape``, ``J`` joints.

        See Also
        --------
        Skeleton.rest_pose
        """
        lead = _shape(shape) + (int(n_joints),)
        q = np.zeros(lead + (4,))
        q[..., 0] = 1.0
        return cls(np.ones(lead + (3,)), q, np.zeros(lead + (3,)))

    @classmethod
    def from_matrices(cls, m) -> "Pose":
        """Pose from local matrices of shape ``(..., J, 4, 4)`` (see :func:`matrix_to_sqt`).

        Parameters
        ----------
        m : array_like, shape (..., J, 4, 4)

        Returns
        -------
        Pose
            Frame shape ``...``; rotations with ``w >= 0``.

        See Also
        --------
        matrices, matrix_to_sqt
        """
        return cls(*matrix_to_sqt(m))

    @classmethod
    def stack(cls, poses, *, axis: int = 0) -> "Pose":
        """Stack poses of equal shape along a new leading axis (e.g. frames).

        Parameters
        ----------
        poses : sequence of Pose
            Equal frame shapes ``(...)`` and joint counts.
        axis : int, keyword-only
            Where the new axis goes among the leading axes.

        Returns
        -------
        Pose
            Frame shape with ``len(poses)`` inserted at ``axis``.
        """
        poses = list(poses)
        if not poses:
            raise ValueError("poses: need at least one pose to stack")
        return cls(np.stack([p.scale for p in poses], axis),
                   np.stack([p.rotation for p in poses], axis),
                   np.stack([p.translation for p in poses], axis))

    # -- shape ---------------------------------------------------------------
    @property
    def n_joints(self) -> int:
        """Number of joints ``J``."""
        return self.rotation.shape[-2]

    @property
    def shape(self) -> tuple:
        """Leading (frame) shape, without the joint axis: ``()`` for a single pose."""
        return self.rotation.shape[:-2]

    @property
    def n_frames(self) -> int:
        """Length of the first leading axis (``1`` for a single pose)."""
        return self.shape[0] if self.shape else 1

    def __len__(self) -> int:
        if not self.shape:
            raise TypeError("a single pose (no frame axis) has no len()")
        return self.shape[0]

    def __getitem__(self, index) -> "Pose":
        """Index the leading (frame) axes: ``pose[3]``, ``pose[::2]``, ``pose[[0, 5]]``."""
        if not self.shape:
            raise IndexError("a single pose (no frame axis) cannot be indexed; use .joints()")
        idx = index if isinstance(index, tuple) else (index,)
        if Ellipsis in idx:
            raise IndexError("Pose indexing covers frame axes only; Ellipsis is not supported")
        if len(idx) > len(self.shape):
            raise IndexError(f"too many indices for a pose with frame shape {self.shape}")
        return Pose(self.scale[idx], self.rotation[idx], self.translation[idx])

    def joints(self, index) -> "Pose":
        """Select joints (the ``J`` axis), keeping the frame axes; an int keeps the axis.

        Parameters
        ----------
        index : int, slice or sequence of int

        Returns
        -------
        Pose
            The same frame shape, the selected joints.
        """
        index = [index] if np.isscalar(index) else index
        return Pose(self.scale[..., index, :], self.rotation[..., index, :],
                    self.translation[..., index, :])

    # -- changed copies --------------------------------------------------------
    def replace(self, *, scale=None, rotation=None, translation=None) -> "Pose":
        """Return a copy with some fields replaced (broadcast against the others).

        Parameters
        ----------
        scale : array_like, shape (..., J, 3), keyword-only
        rotation : array_like, shape (..., J, 4), keyword-only
        translation : array_like, shape (..., J, 3), keyword-only

        Returns
        -------
        Pose

        See Also
        --------
        with_joint
        """
        return Pose(self.scale if scale is None else scale,
                    self.rotation if rotation is None else rotation,
                    self.translation if translation is None else translation)

    def with_joint(self, joint: int, *, scale=None, rotation=None, translation=None) -> "Pose":
        """Return a copy with joint ``joint``'s scale / rotation / translation set.

        The new values broadcast over the frame axes, e.g. a single quaternion
        ``(4,)`` sets that joint in every frame.

        Parameters
        ----------
        joint : int
        scale : array_like, shape (3,) or (..., 3), keyword-only
        rotation : array_like, shape (4,) or (..., 4), keyword-only
        translation : array_like, shape (3,) or (..., 3), keyword-only

        Returns
        -------
        Pose

        See Also
        --------
        replace
        """
        j = int(joint)
        if not -self.n_joints <= j < self.n_joints:
            raise ValueError(f"joint: index {j} out of range for {self.n_joints} joints")
        s, q, t = self.scale.copy(), self.rotation.copy(), self.translation.copy()
        if scale is not None:
            s[..., j, :] = as_float_array(scale, "scale", trailing=(3,))
        if rotation is not None:
            q[..., j, :] = as_float_array(rotation, "rotation", trailing=(4,))
        if translation is not None:
            t[..., j, :] = as_float_array(translation, "translation", trailing=(3,))
        return Pose(s, q, t)

    def matrices(self) -> np.ndarray:
        """Local matrices ``T · R · S``, shape ``(..., J, 4, 4)``.

        Returns
        -------
        ndarray, shape (..., J, 4, 4)

        See Also
        --------
        from_matrices, sqt_to_matrix
        """
        return sqt_to_matrix(self.scale, self.rotation, self.translation)

    def copy(self) -> "Pose":
        """Returns
        -------
        Pose
            Independent arrays.
        """
        return Pose(self.scale, self.rotation, self.translation)

    def __repr__(self) -> str:
        return f"Pose(frames={self.shape}, joints={self.n_joints})"
