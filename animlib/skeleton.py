"""Skeletons, poses and forward kinematics (the lecture's "Kostra" and "Animace kostry").

A skeleton is a tree of joints. Each joint is a coordinate system given relative
to its parent by a local transform, stored as SQT (scale, rotation quaternion,
translation). The skeleton is designed in a *bind pose*; an animation replaces
the local transforms frame by frame and *forward kinematics* composes them down
the tree into model-space matrices.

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

The pipeline stage this module implements is ozz-animation's *local-to-model*
job: one batched matrix product per depth level of the tree, over all frames
and all joints of that level at once.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from animlib import quaternion as quat
from animlib._validate import as_float_array, check_unit

__all__ = [
    "Pose",
    "Skeleton",
    "forward_kinematics",
    "model_to_local",
    "sqt_to_matrix",
    "matrix_to_sqt",
]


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
    """
    s = as_float_array(scale, "scale", trailing=(3,))
    q = as_float_array(rotation, "rotation", trailing=(4,))
    t = as_float_array(translation, "translation", trailing=(3,))
    check_unit(q, "rotation")
    lead = np.broadcast_shapes(s.shape[:-1], q.shape[:-1], t.shape[:-1])
    r = quat.to_matrix(q)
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

def _leading(a: np.ndarray, k: int) -> tuple:
    return a.shape[: a.ndim - k]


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
    >>> p = Pose.identity(3, frames=(10,))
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
    def identity(cls, n_joints: int, frames=()) -> "Pose":
        """The identity pose: unit scale, identity rotation, zero translation.

        Parameters
        ----------
        n_joints : int
            Number of joints ``J``.
        frames : int or tuple of int, optional
            Leading shape, e.g. ``(F,)``; default none.
        """
        frames = (frames,) if np.isscalar(frames) else tuple(frames)
        lead = frames + (int(n_joints),)
        q = np.zeros(lead + (4,))
        q[..., 0] = 1.0
        return cls(np.ones(lead + (3,)), q, np.zeros(lead + (3,)))

    @classmethod
    def from_matrices(cls, m) -> "Pose":
        """Pose from local matrices of shape ``(..., J, 4, 4)`` (see :func:`matrix_to_sqt`)."""
        return cls(*matrix_to_sqt(m))

    @classmethod
    def stack(cls, poses, axis: int = 0) -> "Pose":
        """Stack poses of equal shape along a new leading axis (e.g. frames)."""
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
        """Select joints (the ``J`` axis), keeping the frame axes; an int keeps the axis."""
        index = [index] if np.isscalar(index) else index
        return Pose(self.scale[..., index, :], self.rotation[..., index, :],
                    self.translation[..., index, :])

    # -- changed copies --------------------------------------------------------
    def replace(self, *, scale=None, rotation=None, translation=None) -> "Pose":
        """Return a copy with some fields replaced (broadcast against the others)."""
        return Pose(self.scale if scale is None else scale,
                    self.rotation if rotation is None else rotation,
                    self.translation if translation is None else translation)

    def with_joint(self, joint: int, *, scale=None, rotation=None, translation=None) -> "Pose":
        """Return a copy with joint ``joint``'s scale / rotation / translation set.

        The new values broadcast over the frame axes, e.g. a single quaternion
        ``(4,)`` sets that joint in every frame.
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
        """Local matrices ``T · R · S``, shape ``(..., J, 4, 4)``."""
        return sqt_to_matrix(self.scale, self.rotation, self.translation)

    def copy(self) -> "Pose":
        return Pose(self.scale, self.rotation, self.translation)

    def __repr__(self) -> str:
        return f"Pose(frames={self.shape}, joints={self.n_joints})"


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
        """Index of a joint given by name (an int is checked and returned)."""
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
        """Indices of the direct children of ``joint`` (name or index)."""
        return np.flatnonzero(self._parents == self.index(joint))

    def descendants(self, joint, include_self: bool = False) -> np.ndarray:
        """Indices of every joint below ``joint`` in the tree (sorted)."""
        j = self.index(joint)
        mask = np.zeros(self.n_joints, dtype=bool)
        mask[j] = True
        for k in range(j + 1, self.n_joints):  # topological order: one pass
            mask[k] = mask[self._parents[k]]
        if not include_self:
            mask[j] = False
        return np.flatnonzero(mask)

    def ancestors(self, joint) -> np.ndarray:
        """Indices from the root down to the parent of ``joint``."""
        return self.chain(joint)[:-1]

    def chain(self, end, start=None) -> np.ndarray:
        """Joint indices from ``start`` (default the root) down to ``end``, inclusive.

        Raises
        ------
        ValueError
            If ``start`` is not an ancestor of (or equal to) ``end``.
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
        """Bind-pose translations of every joint from its parent, shape (J, 3)."""
        return self._bind.translation.copy()

    def bone_lengths(self) -> np.ndarray:
        """Bind-pose distance of each joint from its parent (0 for the root), shape (J,)."""
        p = self.bind_matrices()[:, :3, 3]
        d = np.zeros(self.n_joints)
        d[1:] = np.linalg.norm(p[1:] - p[self._parents[1:]], axis=-1)
        return d

    def bind_matrices(self) -> np.ndarray:
        """Model-space bind matrices ``B(j)``, shape (J, 4, 4)."""
        return forward_kinematics(self, self._bind)

    def inverse_bind_matrices(self) -> np.ndarray:
        """Inverses ``B(j)⁻¹`` of the model-space bind matrices, shape (J, 4, 4).

        Multiplied by the animated model matrices they give the skinning palette
        ``F(j) · B(j)⁻¹`` (identity in the bind pose).
        """
        return np.linalg.inv(self.bind_matrices())

    def bind_positions(self) -> np.ndarray:
        """Model-space joint positions in the bind pose, shape (J, 3)."""
        return self.bind_matrices()[:, :3, 3]

    def rest_pose(self, frames=()) -> Pose:
        """The bind pose repeated over ``frames`` leading axes (a Pose to edit)."""
        frames = (frames,) if np.isscalar(frames) else tuple(frames)
        b = self._bind
        J = self.n_joints
        return Pose(np.broadcast_to(b.scale, frames + (J, 3)),
                    np.broadcast_to(b.rotation, frames + (J, 4)),
                    np.broadcast_to(b.translation, frames + (J, 3)))

    def subset(self, joints) -> "Skeleton":
        """A new skeleton keeping only ``joints`` (names or indices).

        Each kept joint is re-parented to its nearest kept ancestor; the bind
        transform of a joint whose parent was removed is composed through the
        removed joints so model-space bind positions are unchanged.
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

