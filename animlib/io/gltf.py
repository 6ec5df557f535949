"""Load skinned glTF 2.0 characters: mesh, skin, skeleton and animation clips.

``load(path)`` reads a ``.gltf`` (JSON with external or ``data:`` buffers) or a
``.glb`` (binary container) with :mod:`pygltflib` for the JSON, and reads every
accessor itself so that it can check it:

- a buffer URI must stay inside the model's folder (``../`` or an absolute path
  is a ``ValueError``), the file must exist and hold ``byteLength`` bytes;
- an accessor must fit inside its buffer view, and the view inside its buffer
  (sparse accessors too: their indices must stay below the accessor's count).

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

import base64
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from animlib import quaternion as quat
from animlib import skinning as sk
from animlib.motion import Motion
from animlib.skeleton import (
    Pose,
    Skeleton,
    _sqt_to_matrix_impl,
    forward_kinematics,
    matrix_to_sqt,
)

__all__ = ["GltfModel", "Channel", "load"]

_COMPONENT = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16,
              5125: np.uint32, 5126: np.float32}
_NCOMP = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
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
        n = int(np.floor(c.duration * fps + 1e-9)) + 1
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


def _err(msg):
    return ValueError(msg)


def _load_buffers(g, folder: Path, blob: bytes | None) -> list:
    out = []
    root = folder.resolve()
    for i, b in enumerate(g.buffers or []):
        n = int(b.byteLength or 0)
        if b.uri is None:
            if blob is None:
                raise _err(f"buffers[{i}]: has no uri and the file has no binary chunk")
            data = blob
        elif b.uri.startswith("data:"):
            try:
                data = base64.b64decode(b.uri.split(",", 1)[1], validate=True)
            except (IndexError, ValueError) as exc:
                raise _err(f"buffers[{i}]: bad data URI ({exc})") from None
        else:
            from urllib.parse import unquote

            rel = unquote(b.uri)
            target = (folder / rel).resolve()
            if Path(rel).is_absolute() or not target.is_relative_to(root):
                raise _err(f"buffers[{i}]: uri {b.uri!r} leaves the model's folder {folder}")
            if not target.is_file():
                raise _err(f"buffers[{i}]: file {b.uri!r} not found in {folder}")
            data = target.read_bytes()
        if len(data) < n:
            raise _err(f"buffers[{i}]: byteLength is {n} but only {len(data)} bytes are there")
        out.append(memoryview(data)[:n])
    return out


def _read_view(g, buffers, view_index, byte_offset, count, dt, nc, what) -> np.ndarray:
    """``count`` elements of ``nc`` components from a buffer view, bounds-checked."""
    if view_index is None or not (0 <= view_index < len(g.bufferViews or [])):
        raise _err(f"{what}: bufferView {view_index} out of range")
    v = g.bufferViews[view_index]
    if not (0 <= v.buffer < len(buffers)):
        raise _err(f"bufferViews[{view_index}]: buffer {v.buffer} out of range")
    buf = buffers[v.buffer]
    v_off = int(v.byteOffset or 0)
    v_len = int(v.byteLength)
    if v_off + v_len > len(buf):
        raise _err(f"bufferViews[{view_index}]: bytes {v_off}..{v_off + v_len} run past "
                   f"buffer {v.buffer} ({len(buf)} bytes)")
    elem = nc * dt.itemsize
    stride = int(v.byteStride or elem)
    off = int(byte_offset or 0)
    need = off + (stride * (count - 1) + elem if count else 0)
    if need > v_len:
        raise _err(f"{what}: {count} elements of {elem} bytes (stride {stride}) "
                   f"from offset {off} need {need} bytes but bufferView {view_index} "
                   f"has {v_len}")
    start = v_off + off
    if count == 0:
        return np.zeros((0, nc), dtype=dt)
    if stride == elem:
        return np.frombuffer(buf, dtype=dt, count=count * nc, offset=start).reshape(count, nc)
    # interleaved: take each element's bytes out of its stride
    rows = np.frombuffer(buf, dtype=np.uint8, count=need - off, offset=start)
    rows = np.concatenate([rows, np.zeros(count * stride - len(rows), np.uint8)])
    return rows.reshape(count, stride)[:, :elem].copy().view(dt).reshape(count, nc)


def _accessor(g, buffers, index: int) -> np.ndarray:
    """Read accessor ``index`` as float64 or integer array ``(count, ncomp)``.

    Sparse accessors are applied on top of their base (the buffer view, or zeros).
    """
    if index is None or not (0 <= index < len(g.accessors or [])):
        raise _err(f"accessors: index {index!r} out of range")
    a = g.accessors[index]
    if a.componentType not in _COMPONENT:
        raise _err(f"accessors[{index}]: unknown componentType {a.componentType}")
    if a.type not in _NCOMP:
        raise _err(f"accessors[{index}]: unknown type {a.type!r}")
    dt = np.dtype(_COMPONENT[a.componentType]).newbyteorder("<")
    nc = _NCOMP[a.type]
    count = int(a.count)
    if a.bufferView is None:
        arr = np.zeros((count, nc), dtype=dt)
    else:
        arr = _read_view(g, buffers, a.bufferView, a.byteOffset, count, dt, nc,
                         f"accessors[{index}]")
    sp = getattr(a, "sparse", None)
    if sp is not None:
        n = int(sp.count)
        it = _COMPONENT.get(sp.indices.componentType)
        if it is None or np.dtype(it).kind != "u":
            raise _err(f"accessors[{index}].sparse: index componentType "
                       f"{sp.indices.componentType} is not an unsigned integer")
        idx = _read_view(g, buffers, sp.indices.bufferView, sp.indices.byteOffset, n,
                         np.dtype(it).newbyteorder("<"), 1,
                         f"accessors[{index}].sparse.indices")[:, 0].astype(np.int64)
        val = _read_view(g, buffers, sp.values.bufferView, sp.values.byteOffset, n, dt, nc,
                         f"accessors[{index}].sparse.values")
        if n and idx.max() >= count:
            raise _err(f"accessors[{index}].sparse: index {int(idx.max())} past count {count}")
        arr = arr.copy()
        arr[idx] = val
    if a.normalized and dt.kind in "iu":
        info = np.iinfo(dt)
        arr = np.maximum(arr.astype(np.float64) / info.max, -1.0)
    elif dt.kind == "f":
        arr = arr.astype(np.float64)
    if arr.dtype.kind == "f" and not np.all(np.isfinite(arr)):
        raise _err(f"accessors[{index}]: contains non-finite values")
    return arr


def _node_matrix(n) -> np.ndarray:
    if n.matrix is not None:
        return np.asarray(n.matrix, dtype=np.float64).reshape(4, 4).T
    s = np.asarray(n.scale if n.scale is not None else [1, 1, 1], dtype=np.float64)
    q = quat.from_xyzw(np.asarray(n.rotation if n.rotation is not None else [0, 0, 0, 1], float))
    t = np.asarray(n.translation if n.translation is not None else [0, 0, 0], dtype=np.float64)
    return _sqt_to_matrix_impl(s, quat.normalize(q), t)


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
        triangle mesh, a buffer URI leaves the folder or names a missing file,
        or an accessor runs past its buffer.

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
    buffers = _load_buffers(g, path.parent, blob)
    nodes = g.nodes or []
    if not (0 <= skin < len(g.skins or [])):
        raise ValueError(f"skin: file has {len(g.skins or [])} skins, no skin {skin}")
    s = g.skins[skin]
    skin_nodes = np.asarray(s.joints, dtype=np.int64)
    if len(skin_nodes) == 0 or np.any((skin_nodes < 0) | (skin_nodes >= len(nodes))):
        raise ValueError(f"skins[{skin}]: joints {skin_nodes.tolist()} are not valid nodes")
    n_j = len(skin_nodes)
    if s.inverseBindMatrices is None:
        ibm = np.tile(np.eye(4), (n_j, 1, 1))
    else:
        ibm = _accessor(g, buffers, s.inverseBindMatrices).reshape(-1, 4, 4).transpose(0, 2, 1)
        if len(ibm) != n_j:
            raise ValueError(f"skins[{skin}]: {len(ibm)} inverse bind matrices for {n_j} joints")

    # --- skeleton: the joints and their ancestors, in topological (BFS) order
    parent = np.full(len(nodes), -1, dtype=np.int64)
    for i, n in enumerate(nodes):
        for c in n.children or []:
            if not (0 <= c < len(nodes)):
                raise ValueError(f"nodes[{i}]: child {c} is not a node")
            if parent[c] != -1:
                raise ValueError(f"nodes[{c}]: has two parents ({parent[c]} and {i})")
            parent[c] = i
    keep = set()
    for jn in skin_nodes:
        k, steps = int(jn), 0
        while k != -1 and k not in keep:
            keep.add(k)
            k = int(parent[k])
            steps += 1
            if steps > len(nodes):
                raise ValueError(f"nodes: the hierarchy above node {jn} has a cycle")
    roots = sorted(k for k in keep if parent[k] == -1 or parent[k] not in keep)
    order, frontier = [], roots
    while frontier:
        order += frontier
        frontier = [c for k in frontier for c in (nodes[k].children or []) if c in keep]
    synthetic = len(roots) > 1
    names, used = [], set()
    if synthetic:
        names.append("__root__")
        used.add("__root__")
    for k in order:
        base = nodes[k].name or f"node{k}"
        nm, c = base, 1
        while nm in used:
            nm, c = f"{base}.{c}", c + 1
        used.add(nm)
        names.append(nm)
    node_list = ([-1] if synthetic else []) + order
    index_of = {k: i for i, k in enumerate(node_list) if k != -1}
    parents = [(-1 if k == -1 else index_of.get(int(parent[k]), 0 if synthetic else -1))
               for k in node_list]
    local = np.stack([np.eye(4) if k == -1 else _node_matrix(nodes[k]) for k in node_list])
    sc, rot, tr = matrix_to_sqt(local)
    skeleton = Skeleton(names, parents, Pose(sc, rot, tr))
    joints = np.array([index_of[int(k)] for k in skin_nodes], dtype=np.int64)

    # --- mesh: every triangle primitive of the nodes that use this skin
    verts, norms, jnts, wts, faces, notes = [], [], [], [], [], []
    offset = 0
    mesh_world = None
    for i, n in enumerate(nodes):
        if n.mesh is None or n.skin != skin:
            continue
        if mesh_world is None:
            mesh_world, k = np.eye(4), i
            while k != -1:
                mesh_world = _node_matrix(nodes[k]) @ mesh_world
                k = int(parent[k])
        for pi, prim in enumerate(g.meshes[n.mesh].primitives):
            at = prim.attributes
            mode = 4 if prim.mode is None else prim.mode
            if mode != 4:
                notes.append(f"nodes[{i}] primitive {pi}: mode {mode} is not triangles, skipped")
                continue
            if at.POSITION is None or at.JOINTS_0 is None or at.WEIGHTS_0 is None:
                notes.append(f"nodes[{i}] primitive {pi}: no POSITION/JOINTS_0/WEIGHTS_0, "
                             "skipped")
                continue
            p = _accessor(g, buffers, at.POSITION)
            jj = _accessor(g, buffers, at.JOINTS_0).astype(np.int64)
            ww = _accessor(g, buffers, at.WEIGHTS_0).astype(np.float64)
            if len(jj) != len(p) or len(ww) != len(p):
                raise ValueError(f"meshes[{n.mesh}] primitive {pi}: JOINTS_0/WEIGHTS_0 counts "
                                 "differ from POSITION")
            if prim.indices is None:
                if len(p) % 3:
                    raise ValueError(f"meshes[{n.mesh}] primitive {pi}: {len(p)} vertices "
                                     "is not a multiple of 3")
                f = np.arange(len(p)).reshape(-1, 3)
            else:
                f = _accessor(g, buffers, prim.indices).astype(np.int64).reshape(-1, 3)
                if f.size and (f.min() < 0 or f.max() >= len(p)):
                    raise ValueError(f"meshes[{n.mesh}] primitive {pi}: index {f.max()} past "
                                     f"{len(p)} vertices")
            nn = _accessor(g, buffers, at.NORMAL) if at.NORMAL is not None else \
                _vertex_normals(p, f)
            bad = (ww > 0) & ((jj < 0) | (jj >= n_j))
            if bad.any():
                v, k = np.argwhere(bad)[0]
                raise ValueError(f"meshes[{n.mesh}] primitive {pi}: vertex {v} uses joint "
                                 f"{jj[v, k]} but the skin has {n_j}")
            verts.append(p)
            norms.append(nn)
            jnts.append(np.where(ww > 0, jj, 0))
            wts.append(sk.normalize_weights(ww))
            faces.append(f + offset)
            offset += len(p)
    if not verts:
        raise ValueError(f"skin: no skinned triangle mesh uses skin {skin}")
    bind_world = np.linalg.inv(ibm)
    jparents = []
    for k in skin_nodes:
        a = int(parent[k])
        while a != -1 and a not in set(skin_nodes.tolist()):
            a = int(parent[a])
        jparents.append(-1 if a == -1 else int(np.flatnonzero(skin_nodes == a)[0]))
    mesh = sk.SkinnedMesh(vertices=np.concatenate(verts), faces=np.concatenate(faces),
                          joints=np.concatenate(jnts), weights=np.concatenate(wts),
                          bind_world=bind_world, parents=np.asarray(jparents),
                          names=[names[i] for i in joints], normals=np.concatenate(norms),
                          skeleton=skeleton, extra={"source": str(path)})

    # --- animations
    clips, channels = {}, {}
    from animlib.clip import Clip, Track

    for ai, anim in enumerate(g.animations or []):
        aname = anim.name or f"animation{ai}"
        raw, chans = [], []
        for ci, ch in enumerate(anim.channels):
            if ch.target is None or ch.target.node is None:
                continue
            smp = anim.samplers[ch.sampler]
            interp = smp.interpolation or "LINEAR"
            if interp not in _INTERP:
                raise ValueError(f"animations[{ai}] sampler {ch.sampler}: unknown interpolation "
                                 f"{interp!r}")
            times = _accessor(g, buffers, smp.input)[:, 0]
            vals = _accessor(g, buffers, smp.output)
            path_ = ch.target.path
            k = len(times)
            tin = tout = None
            if interp == "CUBICSPLINE":
                if len(vals) != 3 * k:
                    raise ValueError(f"animations[{ai}] channel {ci}: CUBICSPLINE needs 3×{k} "
                                     f"outputs, got {len(vals)}")
                vals = vals.reshape(k, 3, -1)
                tin, vals, tout = vals[:, 0], vals[:, 1], vals[:, 2]
            elif len(vals) != k and path_ != "weights":
                raise ValueError(f"animations[{ai}] channel {ci}: {len(vals)} outputs for "
                                 f"{k} key times")
            if path_ == "rotation":
                vals = quat.from_xyzw(vals)
                if tin is not None:
                    tin, tout = quat.from_xyzw(tin), quat.from_xyzw(tout)
                else:
                    vals = quat.normalize(vals)
            raw.append(Channel(int(ch.target.node), path_, times, vals, interp, tin, tout))
            node = int(ch.target.node)
            if path_ not in ("rotation", "translation", "scale") or node not in index_of:
                continue
            if path_ == "rotation" and interp == "CUBICSPLINE":
                vals = vals / np.linalg.norm(vals, axis=-1, keepdims=True)
            track = Track(times, vals[:, None, :], _INTERP[interp],
                          rotation=path_ == "rotation", shortest=interp != "CUBICSPLINE",
                          in_tangents=None if tin is None else tin[:, None, :],
                          out_tangents=None if tout is None else tout[:, None, :])
            chans.append((path_, [index_of[node]], track))
        channels[aname] = raw
        if chans:
            clips[aname] = Clip(skeleton.names, chans, name=aname)
    return GltfModel(path=path, skeleton=skeleton, joints=joints, inverse_bind=ibm, mesh=mesh,
                     clips=clips, channels=channels, node_of_joint=np.asarray(node_list),
                     mesh_world=mesh_world, notes=notes)
