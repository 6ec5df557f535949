"""Skinning: move a mesh with its skeleton.

The lecture's sections *Rigid skinning*, *Linear Blend Skinning* and *Pokročilé
metody skinningu* (advanced skinning). Every method takes the same inputs:

- ``vertices`` ``(V, 3)``: the mesh in its bind pose (model space);
- ``joints`` ``(V, K)``: integer joint indices of each vertex's K influences (or an
  :class:`Influences`, validated once, with ``weights=None``);
- ``weights`` ``(V, K)``: their weights, convex (non-negative, summing to 1 within
  :data:`WEIGHT_TOLERANCE`); an influence with weight 0 is ignored;
- ``palette`` ``(J, 4, 4)``: the skinning matrices ``F(j) A(j)⁻¹`` (:func:`palette`)
  -- the joint's current model transform times the inverse of its bind transform --
  acting on column vectors, ``v' = M v``.

and optionally ``normals`` ``(V, 3)``; with normals the result is the pair
``(vertices, normals)``, otherwise just the vertices.

Methods
-------
:func:`rigid`
    each vertex follows its strongest joint: ``v' = F(j) A(j)⁻¹ v``.
:func:`lbs`
    linear blend skinning ``v' = Σ w_k M_k v`` (Magnenat-Thalmann et al. 1988):
    smooth, but the blended matrix is not a rotation and the mesh loses volume
    under large rotations -- the *candy wrapper* under a twist.
:func:`dqs`
    dual-quaternion skinning (Kavan et al. 2008): blends unit dual quaternions,
    so each vertex moves rigidly; it keeps volume but bulges under bending.
:func:`log_matrix`
    blends the matrix logarithms of the rigid transforms, ``exp(Σ w_k log M_k)``
    (Alexa 2002), in closed form on se(3).
:func:`spherical`
    spherical blend skinning (Kavan & Žára 2005): blends rotations as quaternions
    about a centre of rotation chosen per set of influencing joints.

Scale: :func:`rigid` and :func:`lbs` apply the palette matrices as they are. The
rotation-based methods (:func:`dqs`, :func:`log_matrix`, :func:`spherical`) split
every matrix by the polar decomposition ``M₃ = R S`` into a rotation ``R`` and a
symmetric stretch ``S``; the stretches are blended linearly in bind space first,
then the rigid parts ``(R, t)`` by the method (the two-phase scheme of Kavan et al.
2008, §4.2). With a rigid palette the first phase is skipped and the result is
the method exactly. A reflection (``det M₃ < 0``) is a ``ValueError``.

Per-frame loops: every method validates the weights and builds the sparse
weight matrix on each call. Build an :class:`Influences` once per mesh
(``mesh.influences()``) and pass it as ``joints`` with ``weights=None``; the
result is bit-for-bit the same and DQS on 100 000 vertices runs about twice as
fast (``benchmarks/bench_skinning.py``).

Rig utilities: :func:`swing_twist` splits a rotation into swing and twist about a
bone axis, :func:`twist_fraction` gives the rotation a helper joint carries when a
twist is spread over several joints; :mod:`animlib.rig` builds the rig itself
(:func:`animlib.rig.insert_twist_joints`: helper joints along a bone, the weights
redistributed onto them, and poses with the twist spread over them).

References
----------
N. Magnenat-Thalmann, R. Laperrière, D. Thalmann, "Joint-dependent local
deformations for hand animation and object grasping", Graphics Interface 1988.
M. Alexa, "Linear combination of transformations", ACM TOG 21(3), 2002.
doi:10.1145/566654.566592
L. Kavan, J. Žára, "Spherical blend skinning: a real-time deformation of
articulated models", I3D 2005. doi:10.1145/1053427.1053429
L. Kavan, S. Collins, J. Žára, C. O'Sullivan, "Geometric skinning with approximate
dual quaternion blending", ACM TOG 27(4), 2008. doi:10.1145/1409625.1409627
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from animlib import quaternion as quat
from animlib._validate import as_float_array

try:  # the sparse weight-matrix product is 4-5x faster than a numpy gather loop
    from scipy import sparse as _sparse
except ImportError:  # pragma: no cover - scipy is optional
    _sparse = None

__all__ = [
    "WEIGHT_TOLERANCE",
    "SkinnedMesh",
    "Influences",
    "palette",
    "validate_weights",
    "normalize_weights",
    "prune_weights",
    "from_dense",
    "to_dense",
    "rigid",
    "lbs",
    "lbs_matrices",
    "dqs",
    "log_matrix",
    "spherical",
    "skin",
    "METHODS",
    "swing_twist",
    "twist_fraction",
    "mesh_volume",
]

#: Tolerance on ``|Σ_k w_k - 1|`` and on ``w_k ≥ -tol`` for convex weights.
WEIGHT_TOLERANCE = 1e-5


# --------------------------------------------------------------------------- data


@dataclass
class SkinnedMesh:
    """A triangle mesh bound to a skeleton.

    Attributes
    ----------
    vertices : ndarray, shape (V, 3)
        Bind-pose positions (model space).
    faces : ndarray of int, shape (F, 3)
        Triangles, counter-clockwise seen from outside.
    joints, weights : ndarray, shape (V, K)
        Influences: joint indices and convex weights.
    bind_world : ndarray, shape (J, 4, 4)
        Model transform of every joint in the bind pose, ``A(j)``.
    parents : ndarray of int, shape (J,)
        Parent of each joint, ``-1`` for a root (topological order).
    names : list of str
        Joint names.
    normals : ndarray, shape (V, 3), optional
        Bind-pose unit normals.
    skeleton : animlib.skeleton.Skeleton or None
        The skeleton, when :mod:`animlib.skeleton` is available.
    """

    vertices: np.ndarray
    faces: np.ndarray
    joints: np.ndarray
    weights: np.ndarray
    bind_world: np.ndarray
    parents: np.ndarray
    names: list
    normals: np.ndarray | None = None
    skeleton: object | None = None
    extra: dict = field(default_factory=dict)

    @property
    def inverse_bind(self) -> np.ndarray:
        """``A(j)⁻¹`` for every joint, shape ``(J, 4, 4)``."""
        return np.linalg.inv(self.bind_world)

    @property
    def n_joints(self) -> int:
        return int(self.bind_world.shape[0])

    def influences(self) -> "Influences":
        """The mesh's weights validated once (:class:`Influences`), for per-frame loops."""
        return Influences(self.joints, self.weights, self.n_joints)

    def pyvista(self, vertices=None):
        """The mesh as a ``pyvista.PolyData`` (optionally with other positions)."""
        import pyvista as pv

        v = self.vertices if vertices is None else vertices
        f = np.hstack([np.full((len(self.faces), 1), 3), self.faces]).ravel()
        return pv.PolyData(np.asarray(v, dtype=np.float64), f)


# ------------------------------------------------------------------ validation


def palette(world, inverse_bind) -> np.ndarray:
    """Skinning matrices ``F(j) A(j)⁻¹``.

    Parameters
    ----------
    world : array_like, shape (..., J, 4, 4)
        Current model transform of every joint (forward kinematics).
    inverse_bind : array_like, shape (J, 4, 4)
        Inverse bind matrices ``A(j)⁻¹``.

    Returns
    -------
    ndarray, shape (..., J, 4, 4)
        The palette: a bind-pose vertex ``v`` moves to ``palette[j] @ v``.
    """
    world = as_float_array(world, "world", trailing=(4, 4), min_ndim=3)
    inverse_bind = as_float_array(inverse_bind, "inverse_bind", trailing=(4, 4), min_ndim=3)
    if world.shape[-3] != inverse_bind.shape[-3]:
        raise ValueError(
            f"world: has {world.shape[-3]} joints but inverse_bind has {inverse_bind.shape[-3]}"
        )
    return world @ inverse_bind


def validate_weights(joints, weights, n_joints: int | None = None, *,
                     tol: float = WEIGHT_TOLERANCE) -> tuple[np.ndarray, np.ndarray]:
    """Check influences and return them as ``(int64 joints, float64 weights)``.

    Weights must be convex: every weight ``≥ -tol`` and every row summing to 1
    within ``tol``. Joint indices must lie in ``[0, n_joints)``.

    Raises
    ------
    ValueError
        Naming the first offending vertex (and influence).
    """
    w = as_float_array(weights, "weights")
    try:
        j = np.asarray(joints)
    except (TypeError, ValueError) as exc:  # pragma: no cover - exotic input
        raise ValueError(f"joints: cannot convert to an integer array ({exc})") from None
    if w.ndim == 1:
        w = w[:, None]
    if j.ndim == 1:
        j = j[:, None]
    if w.ndim != 2:
        raise ValueError(f"weights: expected shape (V, K), got {w.shape}")
    if j.shape != w.shape:
        raise ValueError(f"joints: shape {j.shape} does not match weights {w.shape}")
    if j.size and not np.issubdtype(j.dtype, np.integer):
        jf = np.asarray(j, dtype=np.float64)
        if not np.all(np.isfinite(jf)) or np.any(jf != np.round(jf)):
            bad = np.argwhere(~np.isfinite(jf) | (jf != np.round(jf)))[0]
            raise ValueError(
                f"joints: vertex {bad[0]} influence {bad[1]} is not an integer ({jf[tuple(bad)]!r})"
            )
    j = j.astype(np.int64, copy=False)
    # fast whole-array tests first; locate the offending vertex only on failure
    if w.size and w.min() < -tol:
        v, k = np.argwhere(w < -tol)[0]
        raise ValueError(
            f"weights: vertex {v} has a negative weight {w[v, k]:.6g} (influence {k}); "
            "weights must be convex"
        )
    s = w @ np.ones(w.shape[1])           # row sums (a BLAS matvec: fastest for (V, K))
    if s.size and np.abs(s - 1.0).max() > tol:
        v = int(np.flatnonzero(np.abs(s - 1.0) > tol)[0])
        raise ValueError(
            f"weights: vertex {v} weights sum to {s[v]:.9g}, not 1 (tolerance {tol:g}); "
            "use normalize_weights"
        )
    if n_joints is not None and _out_of_range(j, n_joints):
        # an unused influence (weight 0) may carry any index, e.g. glTF's padding 0
        bad = ((j < 0) | (j >= n_joints)) & (w != 0.0)
        if bad.any():
            v, k = np.argwhere(bad)[0]
            raise ValueError(
                f"joints: vertex {v} influence {k} refers to joint {j[v, k]}, "
                f"outside [0, {n_joints})"
            )
    return j, w


def _out_of_range(j, n):
    """Whether any int64 index lies outside ``[0, n)``: one unsigned comparison pass.

    Seen as unsigned, a negative index is huge, so ``j ≥ n`` catches both ends
    (one ``max`` instead of a ``min`` and a ``max``).
    """
    return bool(j.size) and bool(j.view(np.uint64).max() >= n)


def normalize_weights(weights) -> np.ndarray:
    """Clip negative weights to 0 and scale every row to sum 1.

    Raises
    ------
    ValueError
        If a vertex has no positive weight (naming it).
    """
    w = np.clip(as_float_array(weights, "weights"), 0.0, None)
    s = w.sum(axis=-1, keepdims=True)
    if np.any(s <= 0.0):
        v = int(np.flatnonzero(s[..., 0] <= 0.0)[0])
        raise ValueError(f"weights: vertex {v} has no positive weight")
    return w / s


def prune_weights(joints, weights, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Keep each vertex's ``k`` largest influences and renormalise.

    Returns ``(joints, weights)`` of shape ``(V, k)``, sorted by decreasing
    weight. When ``k`` exceeds the number of influences, the extra columns get
    joint 0 with weight 0.
    """
    if int(k) != k or k < 1:
        raise ValueError(f"k: must be a positive integer, got {k!r}")
    k = int(k)
    j = np.asarray(joints, dtype=np.int64)
    w = as_float_array(weights, "weights")
    if j.shape != w.shape or w.ndim != 2:
        raise ValueError(f"joints: shape {j.shape} does not match weights {w.shape} (V, K)")
    if k > w.shape[1]:
        pad = k - w.shape[1]
        j = np.concatenate([j, np.zeros((len(j), pad), np.int64)], axis=1)
        w = np.concatenate([w, np.zeros((len(w), pad))], axis=1)
    order = np.argsort(-w, axis=1, kind="stable")[:, :k]
    j = np.take_along_axis(j, order, axis=1)
    w = np.take_along_axis(w, order, axis=1)
    return j, normalize_weights(w)


def from_dense(dense, k: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Turn dense weights ``(V, J)`` into influences ``(V, k)``.

    With ``k=None`` the largest number of non-zero weights of any vertex is used,
    so nothing is lost; otherwise the ``k`` largest are kept and renormalised.
    """
    d = as_float_array(dense, "dense")
    if d.ndim != 2:
        raise ValueError(f"dense: expected shape (V, J), got {d.shape}")
    if k is None:
        k = max(1, int((d > 0).sum(axis=1).max(initial=1)))
    j = np.broadcast_to(np.arange(d.shape[1]), d.shape)
    return prune_weights(j, d, k)


def to_dense(joints, weights, n_joints: int) -> np.ndarray:
    """Dense weights ``(V, n_joints)`` (repeated joints are summed)."""
    j = np.asarray(joints, dtype=np.int64)
    w = as_float_array(weights, "weights")
    out = np.zeros((w.shape[0], int(n_joints)))
    rows = np.broadcast_to(np.arange(w.shape[0])[:, None], w.shape)
    np.add.at(out, (rows.ravel(), j.ravel()), w.ravel())
    return out


class Influences:
    """Vertex influences validated once, with their sparse weight matrix cached.

    Every skinning function accepts an ``Influences`` in place of ``joints``
    (with ``weights=None``): the weights are then not validated again and the
    sparse ``(V, J)`` weight matrix is not rebuilt, which is what a per-frame
    loop (a slider, a clip being played) wants. Build it once per mesh::

        infl = Influences(mesh.joints, mesh.weights, mesh.n_joints)
        for pal in palettes:
            v = dqs(mesh.vertices, infl, None, pal)

    The arrays are copied and made read-only, so the cache cannot go stale.

    Parameters
    ----------
    joints : array_like of int, shape (V, K)
    weights : array_like, shape (V, K)
        Convex weights (:func:`validate_weights`, tolerance ``tol``).
    n_joints : int
        Number of joints ``J`` of the palettes this mesh will be skinned with.
    tol : float, keyword-only
        Weight tolerance, default :data:`WEIGHT_TOLERANCE`.

    Raises
    ------
    ValueError
        As :func:`validate_weights`, naming the offending vertex.
    """

    def __init__(self, joints, weights, n_joints: int, *, tol: float = WEIGHT_TOLERANCE,
                 _copy: bool = True):
        if isinstance(n_joints, bool) or int(n_joints) != n_joints or n_joints < 1:
            raise ValueError(f"n_joints: must be a positive integer, got {n_joints!r}")
        n_joints = int(n_joints)
        j, w = validate_weights(joints, weights, n_joints, tol=tol)
        if _out_of_range(j, n_joints):
            j = np.where(w != 0.0, j, 0)       # unused influences may carry any index
        if _copy:      # a temporary one (inside a single call) uses the arrays as they are
            j, w = np.array(j, dtype=np.int64), np.array(w, dtype=np.float64)
            j.setflags(write=False)
            w.setflags(write=False)
        self.joints, self.weights = j, w
        self.n_joints = n_joints
        self._matrix = None
        self._pivot_matrix = None
        self._pivots = None

    @property
    def n_vertices(self) -> int:
        return int(self.joints.shape[0])

    def __repr__(self) -> str:
        return (f"Influences({self.n_vertices} vertices x {self.joints.shape[1]} influences, "
                f"{self.n_joints} joints)")

    @property
    def pivots(self) -> np.ndarray:
        """Each vertex's strongest joint (first on ties), shape ``(V,)``."""
        if self._pivots is None:
            j = self.joints
            self._pivots = j[np.arange(len(j)), _strongest(self.weights)]
        return self._pivots

    def _csr(self, cols, n_cols):
        nv, kk = self.joints.shape
        idx = np.int32 if n_cols < 2**31 - 1 and nv * kk < 2**31 - 1 else np.int64
        return _sparse.csr_matrix(
            (self.weights.ravel(), cols.ravel().astype(idx),
             np.arange(0, nv * kk + 1, kk, dtype=idx)), shape=(nv, n_cols))

    def blend(self, table) -> np.ndarray:
        """``out[v] = Σ_k w[v, k] table[j[v, k]]`` for a per-joint table ``(J, C)``.

        The product of the sparse ``(V, J)`` weight matrix with the table (one
        scipy CSR product; without scipy a loop over the K influence columns).
        """
        table = np.ascontiguousarray(table, dtype=np.float64)
        if _sparse is None:
            return _weighted_rows(self.joints, self.weights, table)
        if self._matrix is None:
            self._matrix = self._csr(self.joints, self.n_joints)
        return np.asarray(self._matrix @ table)

    def blend_aligned(self, qtab, table) -> np.ndarray:
        """:meth:`blend` with every row of ``table`` flipped to its pivot's hemisphere.

        The row of joint ``i`` is multiplied by ``s(i, p) = sign(q_i · q_p)``,
        ``p`` the vertex's :attr:`pivots` joint and ``qtab`` ``(J, 4)`` the
        joints' quaternions. The sign depends only on the pair ``(i, p)``, so it
        is folded into a ``J² × C`` table indexed by ``i·J + p`` and the blend
        stays one sparse product (no per-vertex dot products). The result does
        not change when a joint's quaternion (and its table row) is negated.
        """
        table = np.ascontiguousarray(table, dtype=np.float64)
        qtab = np.asarray(qtab, dtype=np.float64)
        dots = qtab @ qtab.T
        if np.all(dots >= 0.0):
            return self.blend(table)          # nothing to flip (the common case)
        nj = self.n_joints
        sign = np.where(dots < 0.0, -1.0, 1.0)                       # (J, J): [i, p]
        if _sparse is None:
            s = sign.ravel()[self.joints * nj + self.pivots[:, None]]
            return _weighted_rows(self.joints, self.weights * s, table)
        if self._pivot_matrix is None:
            self._pivot_matrix = self._csr(self.joints * nj + self.pivots[:, None], nj * nj)
        big = (sign[:, :, None] * table[:, None, :]).reshape(nj * nj, table.shape[1])
        return np.asarray(self._pivot_matrix @ big)


def _inputs(vertices, joints, weights, n_joints, normals):
    """Checked ``(vertices, Influences, normals)``; ``joints`` may be an :class:`Influences`."""
    v = as_float_array(vertices, "vertices", trailing=(3,))
    if v.ndim != 2:
        raise ValueError(f"vertices: expected shape (V, 3), got {v.shape}")
    if isinstance(joints, Influences):
        if weights is not None:
            raise ValueError("weights: must be None when joints is an Influences "
                             "(it carries the weights)")
        infl = joints
        if infl.n_joints != n_joints:
            raise ValueError(f"palette: has {n_joints} joints but the influences were built "
                             f"for {infl.n_joints}")
    else:
        infl = Influences(joints, weights, n_joints, _copy=False)
    if infl.n_vertices != v.shape[0]:
        raise ValueError(f"weights: {infl.n_vertices} rows but vertices has {v.shape[0]}")
    n = None
    if normals is not None:
        n = as_float_array(normals, "normals", trailing=(3,))
        if n.shape != v.shape:
            raise ValueError(f"normals: shape {n.shape} does not match vertices {v.shape}")
    return v, infl, n


def _palette(palette_):
    p = as_float_array(palette_, "palette", trailing=(4, 4))
    if p.ndim != 3:
        raise ValueError(f"palette: expected shape (J, 4, 4), got {p.shape}")
    return p


def _apply_affine(m, v):
    """``m[:, :3, :3] v + m[:, :3, 3]`` for per-vertex ``m`` (V, 3, 4)."""
    return np.einsum("vij,vj->vi", m[:, :, :3], v) + m[:, :, 3]


def _normal_transform(m, n):
    """Apply the cofactor (``det · inverse transpose``) of ``m[:, :3, :3]`` and renormalise."""
    a0, a1, a2 = m[:, :, 0], m[:, :, 1], m[:, :, 2]
    out = (_cross(a1, a2) * n[:, 0:1] + _cross(a2, a0) * n[:, 1:2]
           + _cross(a0, a1) * n[:, 2:3])
    return _unit(out)


def _strongest(w):
    """Column index of each row's largest weight (first on ties), by a column loop."""
    best = w[:, 0]
    idx = np.zeros(len(w), dtype=np.int64)
    for k in range(1, w.shape[1]):
        better = w[:, k] > best
        best = np.maximum(best, w[:, k])
        idx = np.where(better, k, idx)
    return idx


def _cross(a, b):
    """Row-wise cross product of ``(V, 3)`` arrays (``np.cross`` copies its inputs)."""
    a0, a1, a2 = a[:, 0], a[:, 1], a[:, 2]
    b0, b1, b2 = b[:, 0], b[:, 1], b[:, 2]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    np.subtract(a1 * b2, a2 * b1, out=out[:, 0])
    np.subtract(a2 * b0, a0 * b2, out=out[:, 1])
    np.subtract(a0 * b1, a1 * b0, out=out[:, 2])
    return out


def _unit(x):
    n = np.linalg.norm(x, axis=-1, keepdims=True)
    return x / np.where(n > 0.0, n, 1.0)


def _result(v, n):
    return v if n is None else (v, n)


# ------------------------------------------------------------- rigid and LBS


def rigid(vertices, joints, weights, palette, normals=None):
    """Rigid skinning: every vertex follows one joint, ``v' = F(j) A(j)⁻¹ v``.

    The joint of a vertex is its influence with the largest weight (ties go to
    the first). ``joints`` may also be a plain ``(V,)`` array with ``weights=None``.

    Parameters
    ----------
    vertices : array_like, shape (V, 3)
    joints : array_like of int, shape (V, K) or (V,)
    weights : array_like, shape (V, K), or None
    palette : array_like, shape (J, 4, 4)
    normals : array_like, shape (V, 3), optional

    Returns
    -------
    ndarray (V, 3), or the pair (vertices, normals) when normals are given.
    """
    if weights is None and not isinstance(joints, Influences):
        j1 = np.asarray(joints)
        weights = np.ones(j1.shape[:1] + (1,))
        joints = j1.reshape(-1, 1)
    p = _palette(palette)
    v, infl, n = _inputs(vertices, joints, weights, p.shape[0], normals)
    m = p[infl.pivots, :3, :]
    vo = _apply_affine(m, v)
    return _result(vo, None if n is None else _normal_transform(m, n))


def lbs_matrices(joints, weights, palette) -> np.ndarray:
    """Per-vertex blended matrices ``Σ_k w_k M_{j_k}`` (top 3×4 rows), shape ``(V, 3, 4)``.

    This is the matrix LBS applies to each vertex; its 3×3 block is in general
    *not* a rotation (the source of the candy wrapper).
    """
    p = _palette(palette)
    infl = joints if isinstance(joints, Influences) else Influences(
        joints, weights, p.shape[0], _copy=False)
    if infl.n_joints != p.shape[0]:
        raise ValueError(f"palette: has {p.shape[0]} joints but the influences were built "
                         f"for {infl.n_joints}")
    return _blend_matrices(infl, p[:, :3, :])


def _weighted_rows(j, w, table):
    """``out[v] = Σ_k w[v, k] table[j[v, k]]`` without scipy: a loop over the K columns."""
    out = w[:, 0, None] * table[j[:, 0]]
    for k in range(1, j.shape[1]):
        out += w[:, k, None] * table[j[:, k]]
    return out


def _blend_matrices(infl, p34):
    """Per-vertex blended 3×4 matrices ``Σ_k w_k p34[j_k]``, shape ``(V, 3, 4)``."""
    return infl.blend(np.reshape(p34, (-1, 12))).reshape(-1, 3, 4)


def lbs(vertices, joints, weights, palette, normals=None):
    """Linear blend skinning ``v' = (Σ_k w_k F(j_k) A(j_k)⁻¹) v``.

    Parameters
    ----------
    vertices : array_like, shape (V, 3)
        Bind-pose positions.
    joints : array_like of int, shape (V, K), or Influences
        Joint indices; or an :class:`Influences` (then ``weights`` is None).
    weights : array_like, shape (V, K)
        Convex weights (:func:`validate_weights`).
    palette : array_like, shape (J, 4, 4)
        Skinning matrices (:func:`palette`).
    normals : array_like, shape (V, 3), optional
        Transformed by the cofactor of the blended 3×3 block (the inverse
        transpose up to scale) and renormalised.

    Returns
    -------
    ndarray (V, 3), or the pair (vertices, normals) when normals are given.
    """
    p = _palette(palette)
    v, infl, n = _inputs(vertices, joints, weights, p.shape[0], normals)
    m = _blend_matrices(infl, p[:, :3, :])
    vo = _apply_affine(m, v)
    return _result(vo, None if n is None else _normal_transform(m, n))


# ------------------------------------------------- rotation-based methods


def _split_rigid(p):
    """Polar split of each palette matrix: rotations (J,3,3), translations (J,3), stretches."""
    a = p[:, :3, :3]
    t = p[:, :3, 3]
    det = np.linalg.det(a)
    if np.any(det <= 0.0):
        jb = int(np.flatnonzero(det <= 0.0)[0])
        raise ValueError(
            f"palette: matrix {jb} has determinant {det[jb]:.6g} <= 0 "
            "(a reflection or degenerate), it has no rotation part"
        )
    eye = np.eye(3)
    if np.allclose(np.einsum("jki,jkl->jil", a, a), eye, atol=1e-9):
        return a, t, None
    u, _, vt = np.linalg.svd(a)
    r = u @ vt
    s = np.swapaxes(r, -1, -2) @ a
    return r, t, s


def _prephase(v, n, infl, stretch):
    """First phase of two-phase skinning: blend the stretches in bind space."""
    if stretch is None:
        return v, n
    s34 = np.concatenate([stretch, np.zeros(stretch.shape[:-1] + (1,))], axis=-1)
    m = _blend_matrices(infl, s34)
    vs = _apply_affine(m, v)
    ns = None if n is None else _normal_transform(m, n)
    return vs, ns


def dqs(vertices, joints, weights, palette, normals=None, *, shortest: bool = True):
    """Dual-quaternion skinning (Kavan, Collins, Žára & O'Sullivan 2008).

    Each palette matrix becomes a unit dual quaternion ``q̂_j``; each vertex is
    moved by the normalised blend ``b̂ = Σ w_k s_k q̂_{j_k} / ‖Σ w_k s_k q̂_{j_k}‖``,
    a rigid transform, so a twist never collapses the mesh. The signs
    ``s_k = ±1`` put every influence in the hemisphere of the vertex's strongest
    influence (``shortest=True``, the default), which makes the result
    independent of the sign chosen for any joint's quaternion. Scale and shear
    in the palette are handled by the two-phase scheme (module docstring).

    Parameters
    ----------
    vertices, joints, weights, normals
        As :func:`lbs`; normals are rotated by ``b̂``.
    palette : array_like, shape (J, 4, 4) or (J, 8)
        Skinning matrices, or directly the joints' unit dual quaternions
        (:mod:`animlib.dualquat` layout, normalised here).
    shortest : bool, keyword-only
        Hemisphere alignment (default true).

    Raises
    ------
    ValueError
        For invalid influences, a palette matrix with ``det ≤ 0``, or (with
        ``shortest=False``) a blend whose real part vanishes.
    """
    pal = np.asarray(palette)
    if pal.ndim == 2 and pal.shape[-1] == 8:
        from animlib import dualquat

        dqp = dualquat.normalize(as_float_array(pal, "palette", trailing=(8,)))
        v, infl, n = _inputs(vertices, joints, weights, len(dqp), normals)
        qr, qd = dqp[:, :4], dqp[:, 4:]
    else:
        p = _palette(pal)
        v, infl, n = _inputs(vertices, joints, weights, p.shape[0], normals)
        rmat, t, stretch = _split_rigid(p)
        v, n = _prephase(v, n, infl, stretch)
        qr = quat.from_matrix(rmat)                                  # (J, 4)
        qd = 0.5 * quat.mul(np.concatenate([np.zeros((len(t), 1)), t], axis=1), qr)
    table = np.concatenate([qr, qd], axis=1)                          # (J, 8)
    b = infl.blend_aligned(qr, table) if shortest else infl.blend(table)   # (V, 8)
    vo = _dq_move(b, v, translate=True, what="dual-quaternion")
    if n is None:
        return vo
    return vo, _dq_move(b, n, translate=False, what="dual-quaternion")


#: Vertices per block in :func:`_dq_move`: the block's temporaries stay in the L2 cache.
_BLOCK = 8192


def _dq_move(b, x, translate, what="dual-quaternion"):
    """Move points ``x`` (V, 3) by the blended, *unnormalised* dual quaternions ``b`` (V, 8).

    ``x' = x + s2 [c0×(c0×x + a0 x) + (a0 ce − ae c0 + c0×ce)]`` with
    ``s2 = 2 / |b0|²`` (Kavan et al. 2008, Alg. 1, with the normalisation folded
    in: every term is quadratic in ``(b0, be)``). With ``translate=False`` only
    the real part ``b[:, :4]`` is used (a rotation by the normalised quaternion).

    Written on contiguous per-component rows (structure of arrays), in blocks of
    :data:`_BLOCK` vertices with in-place arithmetic on one scratch block, so the
    temporaries stay in cache (a loop over ~V/8192 blocks, each vectorised).

    Raises
    ------
    ValueError
        If the real part of a vertex's blend vanishes (naming the vertex).
    """
    nv = len(x)
    out = np.empty((nv, 3))
    mul = np.multiply
    cols = 8 if translate else 4
    size = max(1, min(_BLOCK, nv))
    scratch = np.empty((8, size))
    for s0 in range(0, nv, size):
        s1 = min(s0 + size, nv)
        parts = b[s0:s1, :cols].T.copy()
        w, cx, cy, cz = parts[:4]
        vx, vy, vz = x[s0:s1].T.copy()
        tx, ty, tz, ox, oy, oz, tmp, s2 = scratch[:, :s1 - s0]
        mul(w, w, out=s2)                               # |b0|², then 2 / |b0|²
        s2 += mul(cx, cx, out=tmp)
        s2 += mul(cy, cy, out=tmp)
        s2 += mul(cz, cz, out=tmp)
        if s2.min() < 1e-24:
            bad = s0 + int(np.flatnonzero(s2 < 1e-24)[0])
            raise ValueError(f"weights: the {what} blend of vertex {bad} vanishes "
                             "(opposite influences with shortest=False)")
        np.divide(2.0, s2, out=s2)
        # t = c0 × x + a0 x, one component row at a time
        for t, (p1, q1, p2, q2), xk in ((tx, (cy, vz, cz, vy), vx), (ty, (cz, vx, cx, vz), vy),
                                        (tz, (cx, vy, cy, vx), vz)):
            mul(p1, q1, out=t)
            t -= mul(p2, q2, out=tmp)
            t += mul(w, xk, out=tmp)
        # o = c0 × t
        for o, (p1, q1, p2, q2) in ((ox, (cy, tz, cz, ty)), (oy, (cz, tx, cx, tz)),
                                    (oz, (cx, ty, cy, tx))):
            mul(p1, q1, out=o)
            o -= mul(p2, q2, out=tmp)
        if translate:
            # + a0 ce − ae c0 + c0 × ce
            e0, ex, ey, ez = parts[4:]
            for o, ec, c, (p1, q1, p2, q2) in ((ox, ex, cx, (cy, ez, cz, ey)),
                                               (oy, ey, cy, (cz, ex, cx, ez)),
                                               (oz, ez, cz, (cx, ey, cy, ex))):
                o += mul(w, ec, out=tmp)
                o -= mul(e0, c, out=tmp)
                o += mul(p1, q1, out=tmp)
                o -= mul(p2, q2, out=tmp)
        block = out[s0:s1]
        for k, (o, v) in enumerate(((ox, vx), (oy, vy), (oz, vz))):
            o *= s2
            o += v
            block[:, k] = o
    return out


def _so3_log_vec(rmat):
    """Rotation vectors (J,3) with angle in [0, π] (the principal logarithm)."""
    q = quat.from_matrix(rmat)
    q = np.where(q[:, :1] < 0.0, -q, q)
    s = np.linalg.norm(q[:, 1:], axis=1)
    ang = 2.0 * np.arctan2(s, q[:, 0])
    scale = np.where(s > 1e-12, ang / np.where(s > 1e-12, s, 1.0), 2.0)
    return q[:, 1:] * scale[:, None], ang


def _coeffs(theta):
    """``A = sin θ/θ``, ``B = (1-cos θ)/θ²``, ``C = (θ - sin θ)/θ³`` with series near 0."""
    small = theta < 1e-4
    th = np.where(small, 1.0, theta)
    t2 = theta * theta
    a = np.where(small, 1.0 - t2 / 6.0, np.sin(th) / th)
    b = np.where(small, 0.5 - t2 / 24.0, (1.0 - np.cos(th)) / th**2)
    c = np.where(small, 1.0 / 6.0 - t2 / 120.0, (th - np.sin(th)) / th**3)
    return a, b, c


def _se3_log(rmat, t):
    """Twist coordinates ``(ω, u)`` of rigid transforms, with ``t = V(ω) u``."""
    omega, theta = _so3_log_vec(rmat)
    a, b, _ = _coeffs(theta)
    small = theta < 1e-4
    th = np.where(small, 1.0, theta)
    # V⁻¹ = I - ½[ω]× + γ [ω]×²,  γ = (1 - A/(2B)) / θ²  (series 1/12 near 0)
    gamma = np.where(small, 1.0 / 12.0 + theta**2 / 720.0,
                     (1.0 - a / (2.0 * np.where(small, 1.0, b))) / th**2)
    wxt = _cross(omega, t)
    u = t - 0.5 * wxt + gamma[:, None] * _cross(omega, wxt)
    return omega, u


def log_matrix(vertices, joints, weights, palette, normals=None):
    """Log-matrix blending (Alexa 2002): ``v' = exp(Σ_k w_k log M_{j_k}) v``.

    The logarithm of a rigid transform is a twist ``(ω, u)`` in se(3); the blend
    of twists is exponentiated in closed form (Rodrigues for the rotation,
    ``t = V(ω) u`` for the translation), so each vertex moves rigidly. The
    principal logarithm (rotation angle in ``[0, π]``) is used, so the blend of
    a joint rotated by more than 180° jumps; and, unlike :func:`dqs`, the
    result depends on where the origin of the model frame is. Scale and shear:
    two-phase, as in the module docstring.

    Parameters and returns as :func:`lbs`; normals are rotated by the blended
    rotation.
    """
    p = _palette(palette)
    v, infl, n = _inputs(vertices, joints, weights, p.shape[0], normals)
    rmat, t, stretch = _split_rigid(p)
    v, n = _prephase(v, n, infl, stretch)
    omega, u = _se3_log(rmat, t)
    ou = infl.blend(np.concatenate([omega, u], axis=1))
    om, uu = ou[:, :3], ou[:, 3:]
    theta = np.linalg.norm(om, axis=1)
    a, b, c = _coeffs(theta)

    def rot(x):  # Rodrigues with ω unnormalised: x + A ω×x + B ω×(ω×x)
        wx = _cross(om, x)
        return x + a[:, None] * wx + b[:, None] * _cross(om, wx)

    wu = _cross(om, uu)
    tv = uu + b[:, None] * wu + c[:, None] * _cross(om, wu)
    vo = rot(v) + tv
    return _result(vo, None if n is None else _unit(rot(n)))


def spherical(vertices, joints, weights, palette, normals=None, *, shortest: bool = True):
    """Spherical blend skinning (Kavan & Žára 2005).

    For every distinct set of influencing joints a centre of rotation ``r_c`` is
    found by least squares, as the point the joints' rigid transforms move most
    alike: ``min Σ_{a<b} ‖(R_a r + t_a) − (R_b r + t_b)‖²`` (minimum-norm
    solution when the rotations share an axis, the origin when they are all
    equal). The vertex is rotated by the normalised quaternion blend about
    ``r_c`` and ``r_c`` itself is moved by the linear blend:
    ``v' = R_b (v − r_c) + Σ_k w_k (R_k r_c + t_k)``.
    Quaternions are put in the hemisphere of the strongest influence when
    ``shortest`` (default). Scale and shear: two-phase (module docstring).

    Parameters and returns as :func:`lbs`; normals are rotated by ``R_b``.
    """
    p = _palette(palette)
    v, infl, n = _inputs(vertices, joints, weights, p.shape[0], normals)
    rmat, t, stretch = _split_rigid(p)
    v, n = _prephase(v, n, infl, stretch)
    j, w = infl.joints, infl.weights
    used = np.sort(np.where(w > 0.0, j, -1), axis=1)
    # one integer key per influence set, so np.unique runs on a flat array
    base = p.shape[0] + 1
    keys = (used + 1) @ (base ** np.arange(used.shape[1], dtype=np.int64))
    _, first, inverse = np.unique(keys, return_index=True, return_inverse=True)
    sets = used[first]
    inverse = inverse.reshape(-1)
    kk = sets.shape[1]
    ia, ib = np.triu_indices(kk, 1)
    if len(ia):
        ja, jb = sets[:, ia], sets[:, ib]                              # (U, P)
        valid = ((ja >= 0) & (jb >= 0))[..., None, None]
        d = np.where(valid, rmat[np.maximum(ja, 0)] - rmat[np.maximum(jb, 0)], 0.0)
        e = np.where(valid[..., 0], t[np.maximum(ja, 0)] - t[np.maximum(jb, 0)], 0.0)
        amat = np.einsum("upki,upkl->uil", d, d)
        bvec = -np.einsum("upki,upk->ui", d, e)
        scale = np.maximum(np.abs(amat).max(axis=(1, 2)), 1e-300)
        centres = np.einsum("uij,uj->ui",
                            np.linalg.pinv(amat / scale[:, None, None], rcond=1e-9),
                            bvec / scale[:, None])
    else:
        centres = np.zeros((len(sets), 3))
    rc = centres[inverse]                                              # (V, 3)
    qtab = quat.from_matrix(rmat)                                      # (J, 4)
    qb = infl.blend_aligned(qtab, qtab) if shortest else infl.blend(qtab)
    # the centre moves by the linear blend of the joints' transforms
    moved_c = _apply_affine(_blend_matrices(infl, p[:, :3, :] if stretch is None else
                                            np.concatenate([rmat, t[:, :, None]], axis=2)), rc)
    # rotation by the normalised blend (the normalisation folded into _dq_move)
    vo = _dq_move(qb, v - rc, translate=False, what="quaternion") + moved_c
    return _result(vo, None if n is None else _dq_move(qb, n, translate=False,
                                                        what="quaternion"))


#: The skinning methods by name, for :func:`skin` and the lessons.
METHODS = {
    "rigid": rigid,
    "lbs": lbs,
    "dqs": dqs,
    "log_matrix": log_matrix,
    "spherical": spherical,
}


def skin(mesh: SkinnedMesh, palette_, method: str = "lbs", **kwargs):
    """Skin a :class:`SkinnedMesh` with a palette by the named method.

    ``method`` is one of :data:`METHODS`; with ``normals=True`` the mesh's
    normals are skinned too and the pair is returned.
    """
    if method not in METHODS:
        raise ValueError(f"method: unknown skinning method {method!r}; one of {sorted(METHODS)}")
    want_normals = kwargs.pop("normals", False)
    normals = mesh.normals if want_normals else None
    return METHODS[method](mesh.vertices, mesh.joints, mesh.weights, palette_, normals, **kwargs)


# ----------------------------------------------------------------- rig utils


def swing_twist(q, axis) -> tuple[np.ndarray, np.ndarray]:
    """Split rotations into swing and twist about ``axis``: ``q = swing ⊗ twist``.

    ``twist`` is the rotation about ``axis`` closest to ``q``; ``swing`` rotates
    ``axis`` the shortest way. When ``q`` turns ``axis`` by 180° the twist is
    undefined and the identity is returned.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Unit quaternions ``(w, x, y, z)``.
    axis : array_like, shape (..., 3)
        Twist axis in the same frame as ``q`` acts (normalised here).
    """
    q = as_float_array(q, "q", trailing=(4,))
    a = as_float_array(axis, "axis", trailing=(3,))
    an = np.linalg.norm(a, axis=-1, keepdims=True)
    if np.any(an < 1e-12):
        raise ValueError("axis: zero-length twist axis")
    a = a / an
    proj = np.einsum("...i,...i->...", q[..., 1:], a)[..., None] * a
    lead = np.broadcast_shapes(q.shape[:-1], proj.shape[:-1])
    tw = np.concatenate([np.broadcast_to(q[..., :1], lead + (1,)),
                         np.broadcast_to(proj, lead + (3,))], axis=-1)
    tn = np.linalg.norm(tw, axis=-1, keepdims=True)
    ident = np.zeros_like(tw)
    ident[..., 0] = 1.0
    tw = np.where(tn > 1e-12, tw / np.where(tn > 1e-12, tn, 1.0), ident)
    sw = quat.mul(q, quat.conj(tw))
    return sw, tw


def twist_fraction(q, axis, fraction, *, shortest: bool = True) -> np.ndarray:
    """The part ``twist^f`` of ``q``'s twist about ``axis`` (a helper joint's rotation).

    Spreading a twist over a chain of ``n`` joints gives each of them
    ``twist_fraction(q, axis, 1/n)`` locally, so the chain's product is the twist
    and neighbouring joints differ by ``θ/n`` only: linear blend skinning then
    loses ``r (1 - |cos(θ/2n)|)`` of the radius instead of ``r (1 - |cos(θ/2)|)``.

    Parameters
    ----------
    q : array_like, shape (..., 4)
    axis : array_like, shape (3,) or (..., 3)
    fraction : array_like, shape (...)
        ``0`` gives the identity, ``1`` the whole twist.
    shortest : bool, keyword-only
        If true (default) the twist angle is taken in ``(-π, π]`` (``q ≡ -q``);
        otherwise the angle the quaternion itself encodes, in ``(-2π, 2π]``.
    """
    q = as_float_array(q, "q", trailing=(4,))
    a = as_float_array(axis, "axis", trailing=(3,))
    an = np.linalg.norm(a, axis=-1, keepdims=True)
    if np.any(an < 1e-12):
        raise ValueError("axis: zero-length twist axis")
    a = a / an
    f = as_float_array(fraction, "fraction")
    s = np.einsum("...i,...i->...", q[..., 1:], a)
    phi = 2.0 * np.arctan2(s, q[..., 0])                   # twist angle, (-2π, 2π]
    if shortest:
        phi = np.where(phi > np.pi, phi - 2 * np.pi, np.where(phi <= -np.pi, phi + 2 * np.pi, phi))
    half = 0.5 * f * phi
    vec = np.sin(half)[..., None] * a
    return np.concatenate([np.broadcast_to(np.cos(half)[..., None], vec.shape[:-1] + (1,)), vec],
                          axis=-1)


def mesh_volume(vertices, faces) -> np.ndarray:
    """Signed volume enclosed by a closed triangle mesh (divergence theorem).

    ``V = Σ_f (a · (b × c)) / 6``, positive for outward (counter-clockwise)
    faces. Broadcasts over leading axes of ``vertices`` ``(..., V, 3)``.
    """
    v = as_float_array(vertices, "vertices", trailing=(3,))
    f = np.asarray(faces, dtype=np.int64)
    a, b, c = v[..., f[:, 0], :], v[..., f[:, 1], :], v[..., f[:, 2], :]
    return np.einsum("...fi,...fi->...", a, np.cross(b, c)) / 6.0
