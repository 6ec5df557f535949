"""Rig utilities: helper (twist) joints that let linear blend skinning survive a twist.

The lecture's remedy *přidat pomocné klouby, rozprostření rotace* (add helper
joints, spread the rotation): linear blend skinning collapses a ring whose two
influences differ by a twist ``θ`` to ``r |cos(θ/2)|`` (the candy wrapper). Split
the bone into ``N + 1`` segments with ``N`` helper joints and give each helper a
share of the child's twist about the bone; neighbouring influences then differ
by ``θ / (N + 1)`` only and the ring keeps ``r |cos(θ / (2 (N + 1)))|``. This is
what a forearm's radius and ulna do, and what production rigs do with forearm
and upper-arm twist joints.

:func:`insert_twist_joints` builds the rig from a :class:`~animlib.skeleton.Skeleton`:

1. the new skeleton, with the helpers inserted between a joint and its child
   (topological order kept) and an index map from old to new joints;
2. :meth:`TwistJoints.weights`: the mesh weights of the joint redistributed
   over the joint and its helpers by each vertex's position along the bone
   (convex, C¹-smooth smoothstep transitions);
3. :meth:`TwistJoints.pose`: a pose of the *original* skeleton turned into a
   pose of the new one, the child's twist (swing–twist decomposition about the
   bone axis) spread over the helpers by fractions. Every original joint keeps
   exactly its model transform, so nothing else in the rig changes.

Conventions as everywhere in animlib: quaternions ``(w, x, y, z)``, matrices
acting on column vectors, joints in topological order.

References
----------
J. P. Lewis, M. Cordner, N. Fong, "Pose space deformation", SIGGRAPH 2000 (the
candy-wrapper artefact and its rig-level fixes). L. Kavan, S. Collins, J. Žára,
C. O'Sullivan, "Geometric skinning with approximate dual quaternion blending",
ACM TOG 27(4), 2008, §2 (helper joints as the classic LBS workaround).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from animlib import quaternion as quat
from animlib import skeleton as skel
from animlib import skinning as sk
from animlib._validate import as_float_array
from animlib.curves.easing import _smoothstep_impl

__all__ = ["TwistJoints", "insert_twist_joints", "add_twist_joints"]


def _fractions(values, n, name, *, strict):
    f = as_float_array(values, name)
    if f.shape != (n,):
        raise ValueError(f"{name}: expected shape ({n},) (one per helper), got {f.shape}")
    lo_bad = (f <= 0.0) if strict else (f < 0.0)
    hi_bad = (f >= 1.0) if strict else (f > 1.0)
    if np.any(lo_bad | hi_bad):
        i = int(np.flatnonzero(lo_bad | hi_bad)[0])
        where = "(0, 1)" if strict else "[0, 1]"
        raise ValueError(f"{name}: element [{i}] is {float(f[i])!r}, outside {where}")
    d = np.diff(f)
    if np.any(d <= 0.0 if strict else d < 0.0):
        i = int(np.flatnonzero(d <= 0.0 if strict else d < 0.0)[0]) + 1
        raise ValueError(f"{name}: element [{i}] ({float(f[i])!r}) does not "
                         f"{'increase' if strict else 'grow'} from the one before it")
    return f


@dataclass(frozen=True)
class TwistJoints:
    """Helper joints inserted along one bone (made by :func:`insert_twist_joints`).

    Attributes
    ----------
    skeleton : Skeleton
        The new skeleton, ``J + N`` joints in topological order.
    index_map : ndarray of int, shape (J,)
        New index of every joint of the original skeleton.
    original : Skeleton
        The skeleton the helpers were inserted into.
    joint, child : int
        New indices of the bone's start joint and of its child.
    helpers : ndarray of int, shape (N,)
        New indices of the helpers, from the joint towards the child.
    positions : ndarray, shape (N,)
        Where the helpers sit along the bone, as fractions in ``(0, 1)``.
    fractions : ndarray, shape (N,)
        The default share of the child's twist each helper carries in model
        space (cumulative, in ``[0, 1]``); equal to ``positions`` unless given.
    """

    skeleton: skel.Skeleton
    index_map: np.ndarray
    original: skel.Skeleton
    joint: int
    child: int
    helpers: np.ndarray
    positions: np.ndarray
    fractions: np.ndarray

    @property
    def n_helpers(self) -> int:
        """Number of helper joints ``N``."""
        return len(self.helpers)

    # -------------------------------------------------------------- posing
    def pose(self, pose, *, fractions=None, shortest: bool = True) -> skel.Pose:
        """Pose of the new skeleton from a pose of the original one.

        The twist ``τ`` of the child's rotation relative to its bind rotation,
        about the bone axis (the child's translation in the joint's frame), is
        found by the swing–twist decomposition (:func:`animlib.skinning.swing_twist`).
        Helper ``k`` turns locally by ``τ^(f_k − f_{k−1})`` about that axis, so in
        the joint's frame it carries ``τ^(f_k)``; the child keeps
        ``τ^(−f_N) q_child``. The helpers' translations split the child's
        translation by :attr:`positions`. A twist about the bone commutes with a
        translation along it, so every original joint -- the child and all its
        descendants -- keeps its model transform exactly (to rounding).

        Parameters
        ----------
        pose : Pose
            A pose of :attr:`original`, with any frame axes ``(...)``.
        fractions : array_like, shape (N,), keyword-only
            Cumulative twist shares of the helpers, non-decreasing in ``[0, 1]``
            (default :attr:`fractions`).
        shortest : bool, keyword-only
            Take the twist angle in ``(−π, π]`` (default), as
            :func:`animlib.skinning.twist_fraction`.

        Returns
        -------
        Pose
            ``J + N`` joints, the same frame axes.

        See Also
        --------
        palette, weights
        """
        if not isinstance(pose, skel.Pose):
            raise ValueError(f"pose: expected a Pose, got {type(pose).__name__}")
        nj = self.original.n_joints
        if pose.n_joints != nj:
            raise ValueError(f"pose: has {pose.n_joints} joints, the original skeleton {nj}")
        f = self.fractions if fractions is None else _fractions(
            fractions, self.n_helpers, "fractions", strict=False)
        oj = int(np.flatnonzero(self.index_map == self.child)[0])        # old child index
        q_c = pose.rotation[..., oj, :]
        t_c = pose.translation[..., oj, :]
        tl = np.linalg.norm(t_c, axis=-1)
        if np.any(tl < 1e-12):
            raise ValueError(f"pose: the child joint {self.original.names[oj]!r} has a "
                             "zero translation, so the bone has no axis to twist about")
        axis = t_c / tl[..., None]
        delta = quat.mul(q_c, quat.conj(self.original.bind.rotation[oj]))  # in the joint frame
        inc = np.diff(np.concatenate([[0.0], f]))                         # (N,) local shares
        lead = pose.shape
        n = self.n_helpers
        h_rot = sk.twist_fraction(delta[..., None, :], axis[..., None, :],
                                  np.broadcast_to(inc, lead + (n,)), shortest=shortest)
        child_rot = quat.mul(sk.twist_fraction(delta, axis, np.full(lead, -f[-1]),
                                               shortest=shortest), q_c)
        steps = np.diff(np.concatenate([[0.0], self.positions, [1.0]]))  # (N+1,)
        h_tr = steps[:n, None] * t_c[..., None, :]
        total = self.skeleton.n_joints
        scale = np.empty(lead + (total, 3))
        rot = np.empty(lead + (total, 4))
        tr = np.empty(lead + (total, 3))
        scale[..., self.index_map, :] = pose.scale
        rot[..., self.index_map, :] = pose.rotation
        tr[..., self.index_map, :] = pose.translation
        scale[..., self.helpers, :] = 1.0
        rot[..., self.helpers, :] = h_rot
        tr[..., self.helpers, :] = h_tr
        rot[..., self.child, :] = child_rot
        tr[..., self.child, :] = steps[-1] * t_c
        return skel.Pose(scale, rot, tr)

    def palette(self, pose, *, fractions=None, inverse_bind=None) -> np.ndarray:
        """Skinning palette of the new rig for a pose of the original skeleton.

        Forward kinematics of :meth:`pose` times ``inverse_bind``.

        Parameters
        ----------
        pose : Pose
            A pose of :attr:`original`, frame axes ``(...)``.
        fractions : array_like, shape (N,), keyword-only
            As :meth:`pose`.
        inverse_bind : array_like, shape (J + N, 4, 4), keyword-only
            Default the new skeleton's inverse bind matrices.

        Returns
        -------
        ndarray, shape (..., J + N, 4, 4)

        See Also
        --------
        pose, animlib.skinning.palette
        """
        world = skel.forward_kinematics(self.skeleton, self.pose(pose, fractions=fractions))
        ib = self.skeleton.inverse_bind_matrices() if inverse_bind is None else inverse_bind
        return sk.palette(world, ib)

    # ------------------------------------------------------------- weights
    def weights(self, vertices, joints, weights, *, blend_width=None, k=None):
        """Redistribute the joint's weights over the joint and its helpers.

        A vertex at bind position ``x`` has the bone coordinate
        ``u = (x − a)·(b − a) / |b − a|²`` (``a``, ``b`` the bind positions of the
        joint and its child), clamped to ``[0, 1]``. The chain's nodes are the
        joint (``p_0 = 0``) and the helpers (``p_k`` = :attr:`positions`); node
        ``i`` drives the piece of bone from ``p_i`` to ``p_{i+1}``. The vertex's
        weight on the joint is split as ``w_i = s_i(u) − s_{i+1}(u)`` with
        ``s_0 = 1``, ``s_{N+1} = 0`` and ``s_i`` a smoothstep rising across
        ``p_i`` over ``blend_width`` -- a telescoping sum, so the split is
        convex, and C¹-smooth in ``u``. Weights on other joints are unchanged;
        vertices without weight on the joint are untouched.

        Parameters
        ----------
        vertices : array_like, shape (V, 3)
            Bind-pose positions, in the model space of :attr:`original`.
        joints : array_like of int, shape (V, K)
            Influences in the original skeleton's indices.
        weights : array_like, shape (V, K)
            Convex weights.
        blend_width : float, optional
            Width of each transition as a fraction of the bone (default the
            smallest spacing between consecutive nodes, so at most two nodes
            share a vertex and ``K + 1`` influences suffice).
        k : int, optional
            Influences per vertex of the result (default: as many as the widest
            vertex needs, so nothing is lost).

        Returns
        -------
        joints : ndarray of int, shape (V, k)
            In the new skeleton's indices, sorted by decreasing weight.
        weights : ndarray, shape (V, k)
            Convex.

        See Also
        --------
        mesh, animlib.skinning.prune_weights
        """
        v = as_float_array(vertices, "vertices", trailing=(3,))
        if v.ndim != 2:
            raise ValueError(f"vertices: expected shape (V, 3), got {v.shape}")
        j, w = sk.validate_weights(joints, weights, self.original.n_joints)
        if len(j) != len(v):
            raise ValueError(f"weights: {len(j)} rows but vertices has {len(v)}")
        nodes = np.concatenate([[0.0], self.positions])                   # (N+1,)
        spacing = float(np.diff(np.concatenate([nodes, [1.0]])).min())
        width = spacing if blend_width is None else blend_width
        if not (np.isscalar(width) and np.isfinite(width) and width > 0.0):
            raise ValueError(f"blend_width: must be a positive number, got {blend_width!r}")
        old_joint = int(np.flatnonzero(self.index_map == self.joint)[0])
        old_child = int(np.flatnonzero(self.index_map == self.child)[0])
        pos = self.original.bind_positions()
        a, b = pos[old_joint], pos[old_child]
        ab = b - a
        u = np.clip((v - a) @ ab / (ab @ ab), 0.0, 1.0)                    # (V,)
        steps = _smoothstep_impl((u[:, None] - nodes[None, 1:]) / width + 0.5)  # (V, N)
        s = np.concatenate([np.ones((len(u), 1)), steps, np.zeros((len(u), 1))], axis=1)
        part = s[:, :-1] - s[:, 1:]                                       # (V, N+1) convex
        on = (j == old_joint) & (w != 0.0)
        wj = np.where(on, w, 0.0).sum(axis=1)                             # weight on the joint
        node_idx = np.concatenate([[self.joint], self.helpers])
        all_j = np.concatenate([np.where(on, 0, self.index_map[np.where(w != 0.0, j, 0)]),
                                np.broadcast_to(node_idx, (len(v), len(node_idx)))], axis=1)
        all_w = np.concatenate([np.where(on, 0.0, w), wj[:, None] * part], axis=1)
        if k is None:
            k = max(1, int((all_w > 0.0).sum(axis=1).max(initial=1)))
        return sk.prune_weights(all_j, all_w, k)

    def mesh(self, mesh: sk.SkinnedMesh, **kwargs) -> sk.SkinnedMesh:
        """A :class:`~animlib.skinning.SkinnedMesh` bound to the new rig.

        Weights by :meth:`weights` (``kwargs`` go there); the helpers' bind
        matrices are the joint's bind matrix moved along the bone, so
        ``mesh.bind_world`` (e.g. from a glTF file's inverse bind matrices) is
        kept for the original joints. Its bind pose skins to ``mesh.vertices``.

        Parameters
        ----------
        mesh : SkinnedMesh
            Bound to :attr:`original` (``bind_world`` of shape ``(J, 4, 4)``).
        **kwargs
            ``blend_width``, ``k`` of :meth:`weights`.

        Returns
        -------
        SkinnedMesh
            Bound to :attr:`skeleton`.

        See Also
        --------
        weights, add_twist_joints
        """
        jn, wn = self.weights(mesh.vertices, mesh.joints, mesh.weights, **kwargs)
        old_joint = int(np.flatnonzero(self.index_map == self.joint)[0])
        old_child = int(np.flatnonzero(self.index_map == self.child)[0])
        bw = np.asarray(mesh.bind_world, dtype=np.float64)
        if bw.shape != (self.original.n_joints, 4, 4):
            raise ValueError(f"mesh: bind_world has shape {bw.shape}, expected "
                             f"({self.original.n_joints}, 4, 4) for the original skeleton")
        rel = np.linalg.solve(bw[old_joint], bw[old_child])[:3, 3]      # child in joint frame
        shift = np.tile(np.eye(4), (self.n_helpers, 1, 1))
        shift[:, :3, 3] = self.positions[:, None] * rel
        new_bw = np.empty((self.skeleton.n_joints, 4, 4))
        new_bw[self.index_map] = bw
        new_bw[self.helpers] = bw[old_joint] @ shift
        return sk.SkinnedMesh(vertices=mesh.vertices, faces=mesh.faces, joints=jn, weights=wn,
                              bind_world=new_bw, parents=np.array(self.skeleton.parents),
                              names=list(self.skeleton.names), normals=mesh.normals,
                              skeleton=self.skeleton, extra=dict(mesh.extra))


def insert_twist_joints(skeleton, joint, child=None, n: int = 1, *, names=None,
                        positions=None, fractions=None) -> TwistJoints:
    """Insert ``n`` twist (helper) joints along the bone from ``joint`` to ``child``.

    The helpers form a chain ``joint → h_1 → … → h_n → child``, evenly spaced
    along the bone by default, with identity bind rotation and unit scale, so
    every original joint keeps its bind model transform. They are stored just
    before ``child``: joints before it keep their index, the others move up by
    ``n`` (:attr:`TwistJoints.index_map`); parents still come before children.

    Parameters
    ----------
    skeleton : Skeleton
    joint : int or str
        The bone's start joint (e.g. the elbow).
    child : int or str, optional
        Its child at the bone's end (e.g. the wrist); may be omitted when
        ``joint`` has exactly one child.
    n : int
        Number of helpers, ``≥ 1``.
    names : sequence of str, optional
        Helper names (default ``"<joint>_twist1"``, ...).
    positions : array_like, shape (n,), optional
        Increasing fractions of the bone in ``(0, 1)`` (default ``k / (n + 1)``).
    fractions : array_like, shape (n,), optional
        Default cumulative twist shares for :meth:`TwistJoints.pose`
        (non-decreasing in ``[0, 1]``; default ``positions``).

    Returns
    -------
    TwistJoints
        With ``.skeleton`` (the new skeleton) and ``.index_map`` (old → new).

    Raises
    ------
    ValueError
        If ``child`` is not a child of ``joint``, the bone has zero length,
        ``n`` is not a positive integer, or names/positions/fractions are bad.

    See Also
    --------
    add_twist_joints, animlib.skinning.twist_fraction
    """
    if not isinstance(skeleton, skel.Skeleton):
        raise ValueError(f"skeleton: expected a Skeleton, got {type(skeleton).__name__}")
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n: must be a positive integer, got {n!r}")
    n = int(n)
    jo = skeleton.index(joint)
    kids = skeleton.children(jo)
    if child is None:
        if len(kids) != 1:
            raise ValueError(f"child: joint {skeleton.names[jo]!r} has {len(kids)} children; "
                             "name the one at the end of the bone")
        ch = int(kids[0])
    else:
        ch = skeleton.index(child)
        if skeleton.parents[ch] != jo:
            par = int(skeleton.parents[ch])
            raise ValueError(f"child: joint {skeleton.names[ch]!r} is not a child of "
                             f"{skeleton.names[jo]!r} (its parent is "
                             f"{skeleton.names[par] if par >= 0 else None!r})")
    t_c = skeleton.bind.translation[ch]
    if np.linalg.norm(t_c) < 1e-12:
        raise ValueError(f"child: the bone {skeleton.names[jo]!r} -> {skeleton.names[ch]!r} "
                         "has zero length (no axis to twist about)")
    pos = (np.arange(1, n + 1) / (n + 1) if positions is None
           else _fractions(positions, n, "positions", strict=True))
    frac = pos.copy() if fractions is None else _fractions(fractions, n, "fractions",
                                                            strict=False)
    if names is None:
        names = [f"{skeleton.names[jo]}_twist{k + 1}" for k in range(n)]
    names = list(names)
    if len(names) != n:
        raise ValueError(f"names: expected {n} helper names, got {len(names)}")
    for i, nm in enumerate(names):
        if nm in skeleton.names:
            raise ValueError(f"names: element [{i}] {nm!r} is already a joint of the skeleton")
    old_n = skeleton.n_joints
    index_map = np.arange(old_n) + np.where(np.arange(old_n) >= ch, n, 0)
    helpers = np.arange(ch, ch + n)
    total = old_n + n
    parents = np.empty(total, dtype=np.int64)
    old_par = skeleton.parents
    parents[index_map] = np.where(old_par >= 0, index_map[np.maximum(old_par, 0)], -1)
    parents[helpers] = np.concatenate([[index_map[jo]], helpers[:-1]])
    parents[index_map[ch]] = helpers[-1]
    all_names = [""] * total
    for i, nm in enumerate(skeleton.names):
        all_names[index_map[i]] = nm
    for h, nm in zip(helpers, names, strict=True):
        all_names[h] = nm
    b = skeleton.bind
    steps = np.diff(np.concatenate([[0.0], pos, [1.0]]))
    scale = np.empty((total, 3))
    rot = np.empty((total, 4))
    tr = np.empty((total, 3))
    scale[index_map], rot[index_map], tr[index_map] = b.scale, b.rotation, b.translation
    scale[helpers] = 1.0
    rot[helpers] = quat.identity()
    tr[helpers] = steps[:n, None] * t_c
    tr[index_map[ch]] = steps[-1] * t_c
    new = skel.Skeleton(all_names, parents, skel.Pose(scale, rot, tr))
    index_map.setflags(write=False)
    return TwistJoints(skeleton=new, index_map=index_map, original=skeleton,
                       joint=int(index_map[jo]), child=int(index_map[ch]), helpers=helpers,
                       positions=pos, fractions=frac)


def add_twist_joints(mesh: sk.SkinnedMesh, joint, child=None, n: int = 1, **kwargs):
    """Insert twist joints into a skinned mesh's skeleton and rebind its weights.

    Shorthand for ``rig = insert_twist_joints(mesh.skeleton, ...)`` and
    ``rig.mesh(mesh)``. ``kwargs`` go to :func:`insert_twist_joints`
    (``names``, ``positions``, ``fractions``).

    Parameters
    ----------
    mesh : SkinnedMesh
        With a ``skeleton``.
    joint, child, n
        As :func:`insert_twist_joints`.
    **kwargs
        ``names``, ``positions``, ``fractions`` of :func:`insert_twist_joints`.

    Returns
    -------
    rig : TwistJoints
    new_mesh : SkinnedMesh
        Weights redistributed over the helpers (:meth:`TwistJoints.mesh`).

    See Also
    --------
    insert_twist_joints
    """
    if not isinstance(mesh, sk.SkinnedMesh) or mesh.skeleton is None:
        raise ValueError("mesh: expected a SkinnedMesh with a skeleton")
    rig = insert_twist_joints(mesh.skeleton, joint, child, n, **kwargs)
    return rig, rig.mesh(mesh)
