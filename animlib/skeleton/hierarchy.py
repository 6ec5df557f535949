"""Skeletons and forward kinematics (the lecture's "Kostra" and "Animace kostry").

:class:`Skeleton` is a tree of joints in topological order with a bind pose
(conventions in :mod:`animlib.skeleton`); :func:`forward_kinematics` composes
local transforms down the tree into model-space matrices and
:func:`model_to_local` inverts it.

The pipeline stage this module implements is ozz-animation's *local-to-model*
job: one batched matrix product per depth level of the tree, over all frames
and all joints of that level at once.
"""
from __future__ import annotations

import numpy as np

from animlib._validate import as_float_array, check_tree, check_unit
from animlib.skeleton.pose import Pose, _shape

__all__ = ["Skeleton", "forward_kinematics", "model_to_local"]


# --------------------------------------------------------------------------- Skeleton

class Skeleton:
    """A joint hierarchy in topological order with a bind pose.

    Parameters
    ----------
    names : sequence of str, length J
        Unique joint names.
    parents : sequence of int, length J
        ``parents[j]`` is the index of joint *j*'s parent; ``parents[0] == -1``
        (the single root) and ``parents[j] < j`` for every other joint.
    bind_pose : Pose, optional
        The local bind (rest) transforms, ``J`` joints without frame axes; default
        the identity pose (all joints at the origin).

    Attributes
    ----------
    names : tuple of str
    parents : ndarray of int, shape (J,)
    bind : Pose
        The bind pose (local SQT).
    n_joints : int
    depth : ndarray of int, shape (J,)
        Number of edges from the root (root has depth 0).
    levels : list of ndarray
        ``levels[d]`` holds the joints of depth *d* (used by vectorised FK).

    Raises
    ------
    ValueError
        On duplicate or non-string names, lengths that differ, no root or
        several roots, a parent index out of range, a cycle, a parent stored after
        its child, or a bind pose of the wrong shape.
    """

    def __init__(self, names, parents, bind_pose: Pose | None = None):
        names, p, seen = check_tree(names, parents)
        J = len(names)
        self._names = names
        self._parents = p
        self._parents.setflags(write=False)
        self._index = seen
        depth = np.zeros(J, dtype=np.int64)
        for j in range(1, J):  # one pass: parents come first
            depth[j] = depth[p[j]] + 1
        depth.setflags(write=False)
        self._depth = depth
        self._levels = [np.flatnonzero(depth == d) for d in range(int(depth.max()) + 1)]
        if bind_pose is None:
            bind_pose = Pose.identity(J)
        if not isinstance(bind_pose, Pose):
            raise ValueError(f"bind_pose: expected a Pose, got {type(bind_pose).__name__}")
        if bind_pose.shape != () or bind_pose.n_joints != J:
            raise ValueError(f"bind_pose: expected {J} joints and no frame axes, got "
                             f"frames {bind_pose.shape} and {bind_pose.n_joints} joints")
        check_unit(bind_pose.rotation, "bind_pose.rotation")
        self._bind = bind_pose

    # -- attributes ------------------------------------------------------------
    @property
    def names(self) -> tuple:
        return self._names

    @property
    def parents(self) -> np.ndarray:
        return self._parents

    @property
    def bind(self) -> Pose:
        return self._bind

    @property
    def n_joints(self) -> int:
        return len(self._names)

    def __len__(self) -> int:
        return len(self._names)

    @property
    def depth(self) -> np.ndarray:
        return self._depth

    @property
    def levels(self) -> list:
        return self._levels

    def __repr__(self) -> str:
        return (f"Skeleton({self.n_joints} joints, depth {len(self._levels) - 1}, "
                f"root {self._names[0]!r})")

    # -- queries -----------------------------------------------------------------
    def index(self, name) -> int:
        """Index of a joint given by name (an int is checked and returned).

        Parameters
        ----------
        name : str or int

        Returns
        -------
        int

        Raises
        ------
        ValueError
            For an unknown name or an index out of range.
        """
        if isinstance(name, (int, np.integer)):
            j = int(name)
            if not 0 <= j < self.n_joints:
                raise ValueError(f"joint: index {j} out of range for {self.n_joints} joints")
            return j
        try:
            return self._index[name]
        except (KeyError, TypeError):
            raise ValueError(f"joint: no joint named {name!r}") from None

    def children(self, joint) -> np.ndarray:
        """Indices of the direct children of ``joint`` (name or index).

        Parameters
        ----------
        joint : str or int

        Returns
        -------
        ndarray of int, shape (C,)

        See Also
        --------
        descendants, ancestors
        """
        return np.flatnonzero(self._parents == self.index(joint))

    def descendants(self, joint, *, include_self: bool = False) -> np.ndarray:
        """Indices of every joint below ``joint`` in the tree (sorted).

        Parameters
        ----------
        joint : str or int
        include_self : bool, keyword-only

        Returns
        -------
        ndarray of int, shape (D,)

        See Also
        --------
        children, ancestors
        """
        j = self.index(joint)
        mask = np.zeros(self.n_joints, dtype=bool)
        mask[j] = True
        for k in range(j + 1, self.n_joints):  # topological order: one pass
            mask[k] = mask[self._parents[k]]
        if not include_self:
            mask[j] = False
        return np.flatnonzero(mask)

    def ancestors(self, joint) -> np.ndarray:
        """Indices from the root down to the parent of ``joint``.

        Parameters
        ----------
        joint : str or int

        Returns
        -------
        ndarray of int, shape (A,)

        See Also
        --------
        chain, descendants
        """
        return self.chain(joint)[:-1]

    def chain(self, end, start=None) -> np.ndarray:
        """Joint indices from ``start`` (default the root) down to ``end``, inclusive.

        Parameters
        ----------
        end : str or int
        start : str or int, optional

        Returns
        -------
        ndarray of int, shape (L,)
            ``start`` first, ``end`` last.

        Raises
        ------
        ValueError
            If ``start`` is not an ancestor of (or equal to) ``end``.

        See Also
        --------
        ancestors
        """
        e = self.index(end)
        s = 0 if start is None else self.index(start)
        out = [e]
        while out[-1] != s:
            p = int(self._parents[out[-1]])
            if p < 0:
                raise ValueError(f"start: joint {self._names[s]!r} is not an ancestor of "
                                 f"{self._names[e]!r}")
            out.append(p)
        return np.array(out[::-1], dtype=np.int64)

    def offsets(self) -> np.ndarray:
        """Bind-pose translations of every joint from its parent, shape (J, 3).

        Returns
        -------
        ndarray, shape (J, 3)

        See Also
        --------
        bone_lengths
        """
        return self._bind.translation.copy()

    def bone_lengths(self) -> np.ndarray:
        """Bind-pose distance of each joint from its parent (0 for the root), shape (J,).

        Returns
        -------
        ndarray, shape (J,)

        See Also
        --------
        offsets, bind_positions
        """
        p = self.bind_matrices()[:, :3, 3]
        d = np.zeros(self.n_joints)
        d[1:] = np.linalg.norm(p[1:] - p[self._parents[1:]], axis=-1)
        return d

    def bind_matrices(self) -> np.ndarray:
        """Model-space bind matrices ``B(j)``, shape (J, 4, 4).

        Returns
        -------
        ndarray, shape (J, 4, 4)

        See Also
        --------
        inverse_bind_matrices, bind_positions
        """
        return forward_kinematics(self, self._bind)

    def inverse_bind_matrices(self) -> np.ndarray:
        """Inverses ``B(j)⁻¹`` of the model-space bind matrices, shape (J, 4, 4).

        Multiplied by the animated model matrices they give the skinning palette
        ``F(j) · B(j)⁻¹`` (identity in the bind pose).

        Returns
        -------
        ndarray, shape (J, 4, 4)

        See Also
        --------
        bind_matrices, animlib.skinning.palette
        """
        return np.linalg.inv(self.bind_matrices())

    def bind_positions(self) -> np.ndarray:
        """Model-space joint positions in the bind pose, shape (J, 3).

        Returns
        -------
        ndarray, shape (J, 3)

        See Also
        --------
        bind_matrices
        """
        return self.bind_matrices()[:, :3, 3]

    def rest_pose(self, *, shape=()) -> Pose:
        """The bind pose repeated over leading axes (a Pose to edit).

        Parameters
        ----------
        shape : int or tuple of int, keyword-only
            Leading (frame) shape, e.g. ``(F,)``; default none (one pose).

        Returns
        -------
        Pose
            Frame shape ``shape``, ``J`` joints, every frame the bind pose.

        See Also
        --------
        Pose.identity
        """
        lead = _shape(shape) + (self.n_joints,)
        b = self._bind
        return Pose(np.broadcast_to(b.scale, lead + (3,)), np.broadcast_to(b.rotation, lead + (4,)),
                    np.broadcast_to(b.translation, lead + (3,)))

    def subset(self, joints) -> "Skeleton":
        """A new skeleton keeping only ``joints`` (names or indices).

        Each kept joint is re-parented to its nearest kept ancestor; the bind
        transform of a joint whose parent was removed is composed through the
        removed joints so model-space bind positions are unchanged.

        Parameters
        ----------
        joints : sequence of str or int
            Must include the root.

        Returns
        -------
        Skeleton
            ``len(set(joints))`` joints in the original order.
        """
        keep = np.unique([self.index(j) for j in joints])
        if keep[0] != 0:
            raise ValueError("joints: the root (joint 0) must be kept")
        model = self.bind_matrices()
        newidx = -np.ones(self.n_joints, dtype=np.int64)
        newidx[keep] = np.arange(len(keep))
        parents = []
        for j in keep:
            p = int(self._parents[j])
            while p >= 0 and newidx[p] < 0:
                p = int(self._parents[p])
            parents.append(-1 if p < 0 else int(newidx[p]))
        sub_model = model[keep]
        sk = Skeleton([self._names[j] for j in keep], parents)
        local = model_to_local(sk, sub_model)
        return Skeleton(sk.names, parents, local)


# --------------------------------------------------------------------------- FK

def _as_local_matrices(skeleton: Skeleton, pose) -> np.ndarray:
    if isinstance(pose, Pose):
        m = pose.matrices()
    else:
        m = as_float_array(pose, "pose", trailing=(4, 4))
    if m.ndim < 3 or m.shape[-3] != skeleton.n_joints:
        raise ValueError(f"pose: expected {skeleton.n_joints} joints, got shape {m.shape}")
    return m


def forward_kinematics(skeleton: Skeleton, pose, root_transform=None) -> np.ndarray:
    """Model-space matrices of every joint: ``model(j) = model(parent(j)) · local(j)``.

    Vectorised over all frames and over all joints of one depth: the loop runs
    over the depth levels of the tree only.

    Parameters
    ----------
    skeleton : Skeleton
        The hierarchy (``J`` joints).
    pose : Pose or array_like, shape (..., J, 4, 4)
        Local transforms as SQT (a :class:`Pose` with frames ``...``) or as local
        matrices.
    root_transform : array_like, shape (..., 4, 4), optional
        A transform placed above the root (e.g. the character's placement in the
        world); broadcasts against the frame axes.

    Returns
    -------
    ndarray, shape (..., J, 4, 4)
        Model (or world, with ``root_transform``) matrices acting on column vectors.

    See Also
    --------
    model_to_local : the inverse.
    Skeleton.bind_matrices
    """
    if not isinstance(skeleton, Skeleton):
        raise ValueError(f"skeleton: expected a Skeleton, got {type(skeleton).__name__}")
    local = _as_local_matrices(skeleton, pose)
    model = np.empty_like(local)
    levels = skeleton.levels
    if root_transform is None:
        model[..., levels[0], :, :] = local[..., levels[0], :, :]
    else:
        r = as_float_array(root_transform, "root_transform", trailing=(4, 4))
        lead = np.broadcast_shapes(local.shape[:-3], r.shape[:-2])
        if lead != local.shape[:-3]:
            local = np.broadcast_to(local, lead + local.shape[-3:])
            model = np.empty(local.shape)
        model[..., levels[0], :, :] = r[..., None, :, :] @ local[..., levels[0], :, :]
    par = skeleton.parents
    for idx in levels[1:]:
        model[..., idx, :, :] = model[..., par[idx], :, :] @ local[..., idx, :, :]
    return model


def model_to_local(skeleton: Skeleton, model_matrices) -> Pose:
    """Invert forward kinematics: local SQT from model matrices.

    ``local(j) = model(parent(j))⁻¹ · model(j)`` and ``local(root) = model(root)``.

    Parameters
    ----------
    skeleton : Skeleton
    model_matrices : array_like, shape (..., J, 4, 4)

    Returns
    -------
    Pose
        With frame shape ``...``; rotations have ``w >= 0``.

    See Also
    --------
    forward_kinematics : the inverse.
    """
    m = as_float_array(model_matrices, "model_matrices", trailing=(4, 4))
    if m.ndim < 3 or m.shape[-3] != skeleton.n_joints:
        raise ValueError(f"model_matrices: expected {skeleton.n_joints} joints, "
                         f"got shape {m.shape}")
    par = skeleton.parents
    local = np.empty_like(m)
    local[..., 0, :, :] = m[..., 0, :, :]
    if skeleton.n_joints > 1:
        inv_parent = np.linalg.inv(m[..., par[1:], :, :])
        local[..., 1:, :, :] = inv_parent @ m[..., 1:, :, :]
    return Pose.from_matrices(local)
