"""Skinning weights and the palette: validation, normalisation, pruning, :class:`Influences`.

The inputs every skinning method shares (see :mod:`animlib.skinning`):
``joints`` ``(V, K)`` integer joint indices of each vertex's K influences,
``weights`` ``(V, K)`` convex weights (non-negative, summing to 1 within
:data:`WEIGHT_TOLERANCE`) and ``palette`` ``(J, 4, 4)``, the skinning matrices
``F(j) A(j)⁻¹`` (:func:`palette`). :class:`Influences` validates the weights
once and caches their sparse ``(V, J)`` matrix for per-frame loops.

The private helpers at the end (input checks, affine and normal transforms)
are shared by :mod:`animlib.skinning.linear` and
:mod:`animlib.skinning.rotational`.
"""
from __future__ import annotations

import numpy as np

from animlib._validate import as_float_array

__all__ = [
    "WEIGHT_TOLERANCE",
    "Influences",
    "palette",
    "validate_weights",
    "normalize_weights",
    "prune_weights",
    "from_dense",
    "to_dense",
]

#: Tolerance on ``|Σ_k w_k - 1|`` and on ``w_k ≥ -tol`` for convex weights.
WEIGHT_TOLERANCE = 1e-5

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

    See Also
    --------
    animlib.skeleton.forward_kinematics : the ``world`` matrices.
    animlib.skeleton.Skeleton.inverse_bind_matrices : the ``inverse_bind`` matrices.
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

    Parameters
    ----------
    joints : array_like of int, shape (V, K) or (V,)
    weights : array_like, shape (V, K) or (V,)
    n_joints : int, optional
        Check the indices against ``[0, n_joints)`` (an unused influence, weight 0,
        may carry any index).
    tol : float, keyword-only
        Default :data:`WEIGHT_TOLERANCE`.

    Returns
    -------
    joints : ndarray of int64, shape (V, K)
    weights : ndarray of float64, shape (V, K)

    Raises
    ------
    ValueError
        Naming the first offending vertex (and influence).

    See Also
    --------
    normalize_weights, Influences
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

    Parameters
    ----------
    weights : array_like, shape (V, K)
        Per-vertex influence weights.

    Returns
    -------
    ndarray, shape (V, K)
        Non-negative, every row summing to 1.

    Raises
    ------
    ValueError
        If a vertex has no positive weight (naming it).

    See Also
    --------
    validate_weights, prune_weights
    animlib.blend.normalize_blend_weights : convex weights over blended poses (another function).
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

    Parameters
    ----------
    joints : array_like of int, shape (V, K)
    weights : array_like, shape (V, K)
    k : int
        Influences to keep per vertex, ``>= 1``.

    See Also
    --------
    from_dense, normalize_weights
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

    Parameters
    ----------
    dense : array_like, shape (V, J)
        One weight per vertex and joint.
    k : int, optional
        Influences per vertex of the result.

    Returns
    -------
    joints : ndarray of int, shape (V, k)
    weights : ndarray, shape (V, k)
        Sorted by decreasing weight, rows summing to 1.

    See Also
    --------
    to_dense, prune_weights
    """
    d = as_float_array(dense, "dense")
    if d.ndim != 2:
        raise ValueError(f"dense: expected shape (V, J), got {d.shape}")
    if k is None:
        k = max(1, int((d > 0).sum(axis=1).max(initial=1)))
    j = np.broadcast_to(np.arange(d.shape[1]), d.shape)
    return prune_weights(j, d, k)


def to_dense(joints, weights, n_joints: int) -> np.ndarray:
    """Dense weights ``(V, n_joints)`` (repeated joints are summed).

    Parameters
    ----------
    joints : array_like of int, shape (V, K)
    weights : array_like, shape (V, K)
    n_joints : int

    Returns
    -------
    ndarray, shape (V, n_joints)

    See Also
    --------
    from_dense
    """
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
        # scipy.sparse on first use, not at import (it costs ~0.1 s); the sparse product is
        # 4-5x faster than a numpy gather loop over the influences
        from scipy import sparse as _sparse

        nv, kk = self.joints.shape
        idx = np.int32 if n_cols < 2**31 - 1 and nv * kk < 2**31 - 1 else np.int64
        return _sparse.csr_matrix(
            (self.weights.ravel(), cols.ravel().astype(idx),
             np.arange(0, nv * kk + 1, kk, dtype=idx)), shape=(nv, n_cols))

    def blend(self, table) -> np.ndarray:
        """``out[v] = Σ_k w[v, k] table[j[v, k]]`` for a per-joint table ``(J, C)``.

        The product of the sparse ``(V, J)`` weight matrix with the table (one
        scipy CSR product, built on the first call and kept).

        Parameters
        ----------
        table : array_like, shape (J, C)
            One row per joint.

        Returns
        -------
        ndarray, shape (V, C)

        See Also
        --------
        blend_aligned
        """
        table = np.ascontiguousarray(table, dtype=np.float64)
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

        Parameters
        ----------
        qtab : array_like, shape (J, 4)
            The joints' quaternions (their signs decide the flips).
        table : array_like, shape (J, C)

        Returns
        -------
        ndarray, shape (V, C)

        See Also
        --------
        blend
        """
        table = np.ascontiguousarray(table, dtype=np.float64)
        qtab = np.asarray(qtab, dtype=np.float64)
        dots = qtab @ qtab.T
        if np.all(dots >= 0.0):
            return self.blend(table)          # nothing to flip (the common case)
        nj = self.n_joints
        sign = np.where(dots < 0.0, -1.0, 1.0)                       # (J, J): [i, p]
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


def _blend_matrices(infl, p34):
    """Per-vertex blended 3×4 matrices ``Σ_k w_k p34[j_k]``, shape ``(V, 3, 4)``."""
    return infl.blend(np.reshape(p34, (-1, 12))).reshape(-1, 3, 4)
