"""Load skinned glTF 2.0 characters: mesh, skin, skeleton and animation clips.

``load(path)`` reads a ``.gltf`` (JSON with external or ``data:`` buffers) or a
``.glb`` (binary container) with :mod:`pygltflib` for the JSON, and reads every
accessor itself so that it can check it:

- a buffer URI must stay inside the model's folder (``../`` or an absolute path
  is a ``ValueError``), the file must exist and hold ``byteLength`` bytes;
- an accessor must fit inside its buffer view, and the view inside its buffer
  (sparse accessors too: their indices must stay below the accessor's count);
  an accessor without a buffer view holds at most :data:`MAX_UNBACKED_BYTES`, so
  no allocation is larger than what the file holds or that documented limit;
- every index, count, offset and stride is checked, and every error is a
  ``ValueError`` naming its JSON path (``animations[0].samplers[3]``,
  ``accessors[5].count``, ``bufferViews[2].byteStride``, ``nodes[4].children``).

What is returned (:class:`GltfModel`):

- ``skeleton``: the skin's joints and all their ancestors as an
  :class:`animlib.skeleton.Skeleton` in topological order (a synthetic root
  ``"__root__"`` is added when they have several roots); its bind pose is the
  nodes' rest transforms (TRS or matrix);
- ``joints``: for each joint of the skin (glTF order, which ``JOINTS_0`` refers
  to), its index in the skeleton; ``inverse_bind`` ``(J, 4, 4)``;
- ``mesh``: a :class:`animlib.skinning.SkinnedMesh` merging the triangle
  primitives of every node that uses the skin (positions, normals — computed
  from the faces when the file has none —, ``JOINTS_0``/``WEIGHTS_0``
  renormalised to sum 1, faces);
- ``clips``: one :class:`animlib.clip.Clip` per animation, over the skeleton's
  joints (``STEP`` → ``"step"``, ``LINEAR`` → ``"linear"`` (slerp for rotations),
  ``CUBICSPLINE`` → ``"hermite"`` with the file's tangents); ``channels`` keeps the
  raw data (times, values, interpolation per node and path).

Conventions: glTF quaternions are ``(x, y, z, w)``; they are converted to the
library's ``(w, x, y, z)``. glTF matrices are column-major; they are returned as
ordinary ``(4, 4)`` arrays acting on column vectors. Following the glTF
specification, the transform of the node that carries a skinned mesh is
ignored: skinned positions are ``F(j) · IBM(j) · v`` with ``F(j)`` the joint's
model (scene) transform.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from animlib import quaternion as quat
from animlib import skinning as sk
from animlib.motion import Motion
from animlib.skeleton import Pose, Skeleton, forward_kinematics, matrix_to_sqt

from . import _gltf_read as _rd
from ._gltf_read import MAX_UNBACKED_BYTES, index

__all__ = ["GltfModel", "Channel", "load", "MAX_UNBACKED_BYTES"]

_INTERP = {"STEP": "step", "LINEAR": "linear", "CUBICSPLINE": "hermite"}


@dataclass
class Channel:
    """Raw keys of one animated node property, as stored in the file.

    ``values`` are ``(K, D)`` (rotations already ``(w, x, y, z)``); for
    ``CUBICSPLINE`` the tangents are in ``in_tangents``/``out_tangents``.
    """

    node: int
    path: str
    times: np.ndarray
    values: np.ndarray
    interpolation: str
    in_tangents: np.ndarray | None = None
    out_tangents: np.ndarray | None = None


@dataclass
class GltfModel:
    """A skinned glTF character (see the module docstring).

    ``mesh_world`` is the scene transform of the (first) node carrying the mesh,
    for reference only: the glTF specification ignores it for skinned meshes.
    In the nodes' rest pose every palette matrix is the same rigid transform
    (the identity for most files), so the mesh is undeformed.
    """

    path: Path
    skeleton: Skeleton
    joints: np.ndarray
    inverse_bind: np.ndarray
    mesh: sk.SkinnedMesh
    clips: dict
    channels: dict
    node_of_joint: np.ndarray
    mesh_world: np.ndarray = field(default_factory=lambda: np.eye(4))
    notes: list = field(default_factory=list)

    def palette(self, pose=None) -> np.ndarray:
        """Skinning palette ``F(j) · IBM(j)`` in skin order for a skeleton pose.

        ``pose`` is a :class:`~animlib.skeleton.Pose` over the skeleton (default
        its bind pose), possibly with frame axes; returns ``(..., J, 4, 4)``.

        Parameters
        ----------
        pose : Pose, optional
            Frames ``(...)``; default the bind pose.

        Returns
        -------
        ndarray, shape (..., J, 4, 4)

        See Also
        --------
        skin, animlib.skinning.palette
        """
        pose = self.skeleton.bind if pose is None else pose
        world = forward_kinematics(self.skeleton, pose)
        return world[..., self.joints, :, :] @ self.inverse_bind

    def sample(self, clip: str, t) -> Pose:
        """The skeleton pose of animation ``clip`` at times ``t`` (seconds).

        Parameters
        ----------
        clip : str
            A key of :attr:`clips`.
        t : array_like, shape (...)
            Seconds.

        Returns
        -------
        Pose
            Frame shape ``t.shape``.

        See Also
        --------
        motion
        """
        if clip not in self.clips:
            raise ValueError(f"clip: no animation {clip!r}; have {sorted(self.clips)}")
        return self.clips[clip].sample(t, base=self.skeleton)

    def motion(self, clip: str, *, fps: float = 30.0) -> Motion:
        """Animation ``clip`` sampled every ``1 / fps`` s as a :class:`~animlib.motion.Motion`.

        Parameters
        ----------
        clip : str
            The animation's name (a key of :attr:`clips`).
        fps : float, keyword-only
            Frame rate of the samples (the clip's end is the last frame).

        Returns
        -------
        animlib.motion.Motion
            Over :attr:`skeleton`, frames ``(F,)``, named after the clip.

        See Also
        --------
        sample, animlib.mocap
        """
        if clip not in self.clips:
            raise ValueError(f"clip: no animation {clip!r}; have {sorted(self.clips)}")
        fps = float(fps)
        if not (np.isfinite(fps) and fps > 0):
            raise ValueError(f"fps: expected a positive frame rate, got {fps!r}")
        c = self.clips[clip]
        n = np.floor(c.duration * fps + 1e-9) + 1
        if not n * self.skeleton.n_joints <= c.MAX_SAMPLES:
            raise ValueError(f"fps: {n:.4g} frames of {self.skeleton.n_joints} joints is more "
                             f"than Clip.MAX_SAMPLES = {c.MAX_SAMPLES} joint samples")
        n = int(n)
        pose = c.sample(np.arange(n) / fps, base=self.skeleton)
        return Motion(self.skeleton, pose, 1.0 / fps, name=clip)

    def skin(self, clip: str | None = None, t=0.0, method: str = "lbs") -> np.ndarray:
        """Skinned vertex positions for animation ``clip`` at time ``t`` (default bind pose).

        Parameters
        ----------
        clip : str, optional
            Default none: the bind pose.
        t : float or array_like
            Seconds.
        method : str
            A key of :data:`animlib.skinning.METHODS`.

        Returns
        -------
        ndarray, shape (V, 3)

        See Also
        --------
        palette, animlib.skinning.skin
        """
        pose = None if clip is None else self.sample(clip, t)
        return sk.skin(self.mesh, self.palette(pose), method)


# ----------------------------------------------------------------- buffers
# checked reading of buffers, views and accessors lives in animlib/io/_gltf_read.py


def _vertex_normals(v, f):
    fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])   # area-weighted
    n = np.zeros_like(v)
    for c in range(3):
        np.add.at(n, f[:, c], fn)
    ln = np.linalg.norm(n, axis=1, keepdims=True)
    return n / np.where(ln > 0, ln, 1.0)


# -------------------------------------------------------------------- load


def load(path, *, skin: int = 0) -> GltfModel:
    """Load skin ``skin`` of a glTF 2.0 file with its mesh, skeleton and animations.

    Parameters
    ----------
    path : str or Path
        A ``.gltf`` or ``.glb`` file; external buffers are read only from its
        folder.
    skin : int
        Which skin of the file (default the first).

    Returns
    -------
    GltfModel

    Raises
    ------
    ValueError
        When the file is missing or not glTF 2.0, has no such skin or no skinned
        triangle mesh, a buffer URI leaves the folder or names a missing file, an
        accessor runs past its buffer or has the wrong type for its use, an index,
        count, offset or stride is out of range, or the nodes form a cycle. The
        message starts with the JSON path of the offending value.

    See Also
    --------
    animlib.data.gltf : the shipped models.
    """
    import pygltflib

    path = Path(path)
    if not path.is_file():
        raise ValueError(f"path: no file {str(path)!r}")
    try:
        if path.suffix.lower() == ".glb":
            g = pygltflib.GLTF2().load_binary(str(path))
            blob = g.binary_blob()
        else:
            g = pygltflib.GLTF2().load_json(str(path))
            blob = None
    except Exception as exc:  # noqa: BLE001 - pygltflib raises many kinds
        raise ValueError(f"path: {path.name} is not a readable glTF file ({exc})") from None
    if g is None or g.asset is None or not str(g.asset.version or "").startswith("2"):
        raise ValueError(f"path: {path.name} is not a glTF 2.0 file")
    try:
        return _build(g, path, blob, skin)
    except (TypeError, AttributeError, KeyError, IndexError, OverflowError) as exc:
        # a JSON value of an unexpected kind that no check above names (a string where
        # an object belongs, ...): still a malformed file, so still a ValueError
        raise ValueError(f"path: {path.name} is not a valid glTF file "
                         f"({type(exc).__name__}: {exc})") from None


def _located(where: str, exc: ValueError) -> ValueError:
    """``exc`` with the JSON path ``where`` in front (unless it names one already)."""
    msg = str(exc)
    return ValueError(msg if msg.startswith(where) else f"{where}: {msg}")


def _build(g, path: Path, blob, skin: int) -> GltfModel:
    buffers = _rd.load_buffers(g, path.parent, blob)
    nodes = g.nodes or []
    skins = g.skins or []
    if not (isinstance(skin, (int, np.integer)) and 0 <= skin < len(skins)):
        raise ValueError(f"skin: file has {len(skins)} skins, no skin {skin}")
    s = skins[skin]
    if not isinstance(s.joints, list) or not s.joints:
        raise ValueError(f"skins[{skin}].joints: expected a non-empty list of nodes")
    try:
        skin_nodes = np.array([index(j, len(nodes), f"skins[{skin}].joints[{i}]", "nodes")
                               for i, j in enumerate(s.joints)], dtype=np.int64)
    except ValueError as exc:
        raise ValueError(f"skins[{skin}]: joints {s.joints} are not valid nodes ({exc})") from None
    if len(set(skin_nodes.tolist())) != len(skin_nodes):
        raise ValueError(f"skins[{skin}].joints: a node appears twice ({skin_nodes.tolist()})")
    n_j = len(skin_nodes)
    if s.inverseBindMatrices is None:
        ibm = np.tile(np.eye(4), (n_j, 1, 1))
    else:
        ibm = _rd.accessor(g, buffers, s.inverseBindMatrices,
                           f"skins[{skin}].inverseBindMatrices", ("MAT4",), _rd.FLOAT)
        ibm = ibm.reshape(-1, 4, 4).transpose(0, 2, 1)
        if len(ibm) != n_j:
            raise ValueError(f"skins[{skin}].inverseBindMatrices: {len(ibm)} matrices for "
                             f"{n_j} joints")
        if not np.all(np.abs(np.linalg.det(ibm)) > 1e-300):
            j = int(np.flatnonzero(~(np.abs(np.linalg.det(ibm)) > 1e-300))[0])
            raise ValueError(f"skins[{skin}].inverseBindMatrices: matrix {j} is singular")

    # --- skeleton: the joints and their ancestors, in topological (BFS) order
    parent = np.full(len(nodes), -1, dtype=np.int64)
    children = []
    for i, n in enumerate(nodes):
        kids = n.children or []
        if not isinstance(kids, list):
            raise ValueError(f"nodes[{i}].children: expected a list, got {kids!r}")
        kids = [index(c, len(nodes), f"nodes[{i}].children", "nodes") for c in kids]
        for c in kids:
            if parent[c] != -1:
                raise ValueError(f"nodes[{c}]: has two parents ({parent[c]} and {i})")
            parent[c] = i
        children.append(kids)
    keep = set()
    for jn in skin_nodes:
        k, walk = int(jn), []
        while k != -1 and k not in keep:
            if k in walk:
                raise ValueError(f"nodes[{k}].children: the node hierarchy has a cycle "
                                 f"through nodes {walk[walk.index(k):]}")
            walk.append(k)
            k = int(parent[k])
        keep.update(walk)
    roots = sorted(k for k in keep if parent[k] == -1 or parent[k] not in keep)
    order, frontier = [], roots
    while frontier:
        order += frontier
        frontier = [c for k in frontier for c in children[k] if c in keep]
    synthetic = len(roots) > 1
    names, used = [], set()
    if synthetic:
        names.append("__root__")
        used.add("__root__")
    for k in order:
        base = nodes[k].name if isinstance(nodes[k].name, str) and nodes[k].name else f"node{k}"
        nm, c = base, 1
        while nm in used:
            nm, c = f"{base}.{c}", c + 1
        used.add(nm)
        names.append(nm)
    node_list = ([-1] if synthetic else []) + order
    index_of = {k: i for i, k in enumerate(node_list) if k != -1}
    parents = [(-1 if k == -1 else index_of.get(int(parent[k]), 0 if synthetic else -1))
               for k in node_list]
    local = np.stack([np.eye(4) if k == -1 else _rd.node_matrix(nodes[k], k) for k in node_list])
    try:
        sc, rot, tr = matrix_to_sqt(local)
        skeleton = Skeleton(names, parents, Pose(sc, rot, tr))
    except ValueError as exc:
        raise _located("nodes", exc) from None
    joints = np.array([index_of[int(k)] for k in skin_nodes], dtype=np.int64)

    # --- mesh: every triangle primitive of the nodes that use this skin
    meshes = g.meshes or []
    verts, norms, jnts, wts, faces, notes = [], [], [], [], [], []
    offset = 0
    mesh_world = None
    for i, n in enumerate(nodes):
        if n.mesh is None or n.skin != skin:
            continue
        mi = index(n.mesh, len(meshes), f"nodes[{i}].mesh", "meshes")
        if mesh_world is None:
            mesh_world, k = np.eye(4), i
            while k != -1:
                mesh_world = _rd.node_matrix(nodes[k], k) @ mesh_world
                k = int(parent[k])
        for pi, prim in enumerate(meshes[mi].primitives or []):
            here = f"meshes[{mi}].primitives[{pi}]"
            at = prim.attributes
            mode = 4 if prim.mode is None else prim.mode
            if mode != 4:
                notes.append(f"nodes[{i}] primitive {pi}: mode {mode} is not triangles, skipped")
                continue
            if at.POSITION is None or at.JOINTS_0 is None or at.WEIGHTS_0 is None:
                notes.append(f"nodes[{i}] primitive {pi}: no POSITION/JOINTS_0/WEIGHTS_0, "
                             "skipped")
                continue
            p = _rd.accessor(g, buffers, at.POSITION, f"{here}.attributes.POSITION",
                             ("VEC3",), _rd.FLOAT)
            jj = _rd.accessor(g, buffers, at.JOINTS_0, f"{here}.attributes.JOINTS_0",
                              ("VEC4",), (5121, 5123)).astype(np.int64)
            ww = _rd.accessor(g, buffers, at.WEIGHTS_0, f"{here}.attributes.WEIGHTS_0",
                              ("VEC4",), (5126, 5121, 5123)).astype(np.float64)
            if len(jj) != len(p) or len(ww) != len(p):
                raise ValueError(f"{here}: JOINTS_0/WEIGHTS_0 counts differ from POSITION")
            if np.any(ww < 0):
                raise ValueError(f"{here}.attributes.WEIGHTS_0: negative weights")
            if prim.indices is None:
                if len(p) % 3:
                    raise ValueError(f"{here}: {len(p)} vertices is not a multiple of 3")
                f = np.arange(len(p)).reshape(-1, 3)
            else:
                f = _rd.accessor(g, buffers, prim.indices, f"{here}.indices", ("SCALAR",),
                                 _rd.UINT).astype(np.int64)
                if len(f) % 3:
                    raise ValueError(f"{here}.indices: {len(f)} indices is not a multiple of 3")
                f = f.reshape(-1, 3)
                if f.size and (f.min() < 0 or f.max() >= len(p)):
                    raise ValueError(f"{here}.indices: index {f.max()} past {len(p)} vertices")
            if at.NORMAL is not None:
                nn = _rd.accessor(g, buffers, at.NORMAL, f"{here}.attributes.NORMAL",
                                  ("VEC3",), _rd.FLOAT)
                if len(nn) != len(p):
                    raise ValueError(f"{here}.attributes.NORMAL: {len(nn)} normals for "
                                     f"{len(p)} vertices")
            else:
                nn = _vertex_normals(p, f)
            bad = (ww > 0) & ((jj < 0) | (jj >= n_j))
            if bad.any():
                v, k = np.argwhere(bad)[0]
                raise ValueError(f"{here}: vertex {v} uses joint {jj[v, k]} but the skin has "
                                 f"{n_j}")
            try:
                wn = sk.normalize_weights(ww)
            except ValueError as exc:
                raise _located(f"{here}.attributes.WEIGHTS_0", exc) from None
            verts.append(p)
            norms.append(nn)
            jnts.append(np.where(ww > 0, jj, 0))
            wts.append(wn)
            faces.append(f + offset)
            offset += len(p)
    if not verts:
        raise ValueError(f"skin: no skinned triangle mesh uses skin {skin}")
    bind_world = np.linalg.inv(ibm)
    jset = set(skin_nodes.tolist())
    jparents = []
    for k in skin_nodes:
        a = int(parent[k])
        while a != -1 and a not in jset:
            a = int(parent[a])
        jparents.append(-1 if a == -1 else int(np.flatnonzero(skin_nodes == a)[0]))
    try:
        mesh = sk.SkinnedMesh(vertices=np.concatenate(verts), faces=np.concatenate(faces),
                              joints=np.concatenate(jnts), weights=np.concatenate(wts),
                              bind_world=bind_world, parents=np.asarray(jparents),
                              names=[names[i] for i in joints], normals=np.concatenate(norms),
                              skeleton=skeleton, extra={"source": str(path)})
    except ValueError as exc:
        raise _located(f"skins[{skin}]", exc) from None
    clips, channels = _animations(g, buffers, skeleton, index_of, len(nodes))
    return GltfModel(path=path, skeleton=skeleton, joints=joints, inverse_bind=ibm, mesh=mesh,
                     clips=clips, channels=channels, node_of_joint=np.asarray(node_list),
                     mesh_world=mesh_world, notes=notes)


_PATH_TYPES = {"translation": ("VEC3",), "scale": ("VEC3",), "rotation": ("VEC4",),
               "weights": ("SCALAR",)}


def _animations(g, buffers, skeleton, index_of, n_nodes):
    """Clips and raw channels of every animation (each error names its JSON path)."""
    from animlib.clip import Clip, Track

    clips, channels = {}, {}
    for ai, anim in enumerate(g.animations or []):
        aname = anim.name if isinstance(anim.name, str) and anim.name else f"animation{ai}"
        samplers = anim.samplers or []
        raw, chans = [], []
        for ci, ch in enumerate(anim.channels or []):
            here = f"animations[{ai}].channels[{ci}]"
            if ch.target is None or ch.target.node is None:
                continue
            si = index(ch.sampler, len(samplers), f"{here}.sampler",
                       f"animations[{ai}].samplers")
            smp = samplers[si]
            at = f"animations[{ai}].samplers[{si}]"
            interp = smp.interpolation or "LINEAR"
            if interp not in _INTERP:
                raise ValueError(f"{at}.interpolation: unknown interpolation {interp!r}")
            path_ = ch.target.path
            if path_ not in _PATH_TYPES:
                raise ValueError(f"{here}.target.path: unknown path {path_!r}")
            node = index(ch.target.node, n_nodes, f"{here}.target.node", "nodes")
            times = _rd.accessor(g, buffers, smp.input, f"{at}.input", ("SCALAR",),
                                 _rd.FLOAT)[:, 0]
            comps = _rd.FLOAT if path_ in ("translation", "scale") else _rd.FLOAT_OR_NORMALIZED
            vals = _rd.accessor(g, buffers, smp.output, f"{at}.output", _PATH_TYPES[path_],
                                comps)
            k = len(times)
            if k == 0:
                raise ValueError(f"{at}.input: no key times")
            tin = tout = None
            if interp == "CUBICSPLINE":
                if (len(vals) % (3 * k) if path_ == "weights" else len(vals) != 3 * k):
                    raise ValueError(f"{at}.output: CUBICSPLINE needs 3×{k} outputs, got "
                                     f"{len(vals)}")
                vals = vals.reshape(k, 3, -1)
                tin, vals, tout = vals[:, 0], vals[:, 1], vals[:, 2]
            elif len(vals) != k and path_ != "weights":
                raise ValueError(f"{at}.output: {len(vals)} outputs for {k} key times")
            try:
                if path_ == "rotation":
                    vals = quat.from_xyzw(vals)
                    if tin is not None:
                        tin, tout = quat.from_xyzw(tin), quat.from_xyzw(tout)
                    else:
                        vals = quat.normalize(vals)
                raw.append(Channel(node, path_, times, vals, interp, tin, tout))
                if path_ == "weights" or node not in index_of:
                    continue
                if path_ == "rotation" and interp == "CUBICSPLINE":
                    vals = quat.normalize(vals)
                track = Track(times, vals[:, None, :], _INTERP[interp],
                              rotation=path_ == "rotation", shortest=interp != "CUBICSPLINE",
                              in_tangents=None if tin is None else tin[:, None, :],
                              out_tangents=None if tout is None else tout[:, None, :])
            except ValueError as exc:
                raise _located(at, exc) from None
            chans.append((path_, [index_of[node]], track))
        channels[aname] = raw
        if chans:
            try:
                clips[aname] = Clip(skeleton.names, chans, name=aname)
            except ValueError as exc:
                raise _located(f"animations[{ai}]", exc) from None
    return clips, channels
