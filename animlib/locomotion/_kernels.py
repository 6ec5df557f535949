"""Batched kernels of the locomotion pipeline: every array has a leading crowd axis ``n``.

Unvalidated (the controller validates its inputs once per step); written for speed with
plain numpy over the whole crowd, and checked against the library's validated functions
(:func:`animlib.skinning.dqs`, :func:`animlib.skinning.lbs`,
:func:`animlib.skeleton.forward_kinematics`, :meth:`animlib.clip.Clip.sample`) in
``tests/test_locomotion.py``.
"""
from __future__ import annotations

import numpy as np

from animlib import quaternion as quat
from animlib.skeleton import forward_kinematics

__all__ = []


# ------------------------------------------------------------------- quaternions

def qmul(p, q):
    """Hamilton product of ``(..., 4)`` arrays (w, x, y, z), broadcasting."""
    return quat._mul(p, q)


def qnormalize(q):
    return q / np.sqrt(np.einsum("...i,...i->...", q, q))[..., None]


def qalign(q, ref):
    """``q`` flipped into the hemisphere of ``ref`` (per quaternion)."""
    return np.where((np.einsum("...i,...i->...", q, ref) < 0)[..., None], -q, q)


def quat_to_matrix(q):
    """``(..., 4)`` unit quaternions -> ``(..., 3, 3)`` rotation matrices."""
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    m = np.empty(q.shape[:-1] + (3, 3))
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz, wx, wy, wz = x * y, x * z, y * z, w * x, w * y, w * z
    m[..., 0, 0] = 1 - 2 * (yy + zz)
    m[..., 0, 1] = 2 * (xy - wz)
    m[..., 0, 2] = 2 * (xz + wy)
    m[..., 1, 0] = 2 * (xy + wz)
    m[..., 1, 1] = 1 - 2 * (xx + zz)
    m[..., 1, 2] = 2 * (yz - wx)
    m[..., 2, 0] = 2 * (xz - wy)
    m[..., 2, 1] = 2 * (yz + wx)
    m[..., 2, 2] = 1 - 2 * (xx + yy)
    return m


def matrix_to_quat(m):
    return quat._from_matrix_impl(m)


def local_matrices(rot, trans, scale):
    """``T · R · S`` of local SQT ``(n, J, ·)`` as ``(n, J, 4, 4)``."""
    out = np.zeros(rot.shape[:-1] + (4, 4))
    r = quat_to_matrix(rot)
    out[..., :3, :3] = r if scale is None else r * scale[..., None, :]
    out[..., :3, 3] = trans
    out[..., 3, 3] = 1.0
    return out


# ------------------------------------------------------------------- stages

def sample(baked, t):
    """A baked clip at times ``t`` ``(n,)``: ``(rot (n,J,4) unnormalised, trans, scale)``."""
    times = baked.times
    i = np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2)
    u = ((t - times[i]) / (times[i + 1] - times[i]))[:, None, None]
    q = baked.rotation[i] * (1 - u) + baked.rotation[i + 1] * u
    tr = baked.translation[i] * (1 - u) + baked.translation[i + 1] * u
    sc = None
    if baked.scale is not None:
        sc = baked.scale[i] * (1 - u) + baked.scale[i + 1] * u
    return q, tr, sc


def blend(samples, weights):
    """Weighted nlerp of sampled poses: ``samples`` list of (q, t, s), ``weights`` (C, n).

    Every clip's quaternions are flipped into the first clip's hemisphere before the
    weighted sum; the result is normalised.
    """
    q0 = samples[0][0]
    q = np.zeros_like(q0)
    t = np.zeros_like(samples[0][1])
    any_scale = any(s[2] is not None for s in samples)
    sc = np.zeros_like(t) if any_scale else None
    for (qc, tc, scc), w in zip(samples, weights, strict=True):
        w3 = w[:, None, None]
        q += w3 * qalign(qc, q0)
        t += w3 * tc
        if any_scale:
            sc += w3 * (np.ones_like(tc) if scc is None else scc)
    return qnormalize(q), t, sc


def fk(skeleton, local, root):
    """World matrices ``(n, J, 4, 4)`` from local matrices and root transforms ``(n, 4, 4)``."""
    return forward_kinematics(skeleton, local, root)


def palette(world, joints, inverse_bind):
    return world[:, joints] @ inverse_bind


# ------------------------------------------------------------------- two-bone IK

def _cross(a, b):
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a1 * b2 - a2 * b1
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out


def _dot(a, b):
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def _unit(v, fallback):
    n = np.sqrt(_dot(v, v))[..., None]
    ok = n > 1e-12
    return np.where(ok, v / np.where(ok, n, 1.0), fallback)


def _axis_angle(n, ang):
    """Rotation matrices about unit axes ``n`` (..., 3) by ``ang`` (...) (Rodrigues)."""
    c, s = np.cos(ang), np.sin(ang)
    C = 1.0 - c
    x, y, z = n[..., 0], n[..., 1], n[..., 2]
    m = np.empty(n.shape[:-1] + (3, 3))
    m[..., 0, 0] = c + x * x * C
    m[..., 0, 1] = x * y * C - z * s
    m[..., 0, 2] = x * z * C + y * s
    m[..., 1, 0] = y * x * C + z * s
    m[..., 1, 1] = c + y * y * C
    m[..., 1, 2] = y * z * C - x * s
    m[..., 2, 0] = z * x * C - y * s
    m[..., 2, 1] = z * y * C + x * s
    m[..., 2, 2] = c + z * z * C
    return m


def _frame(e1, hint, fallback, side):
    """Orthonormal frame (columns): ``e1``; ``hint`` made perpendicular to it (else the
    fallback made perpendicular, else ``side × e1``); their cross product."""
    e1 = _unit(e1, side)
    fb = _unit(fallback - _dot(fallback, e1)[..., None] * e1, _unit(_cross(side, e1), side))
    e2 = _unit(hint - _dot(hint, e1)[..., None] * e1, fb)
    return np.stack([e1, e2, _cross(e1, e2)], axis=-1)


def two_bone_legs(a, b, c, t, side):
    """Analytic two-bone IK of legs hip ``a`` → knee ``b`` → ankle ``c`` to targets ``t``.

    The same construction as :func:`animlib.ik.two_bone` with its default pole
    ``b + (b − (a + c) / 2)`` (the knee keeps pointing where it points), written for
    ``(..., 3)`` batches of legs with a fixed number of array operations. ``side`` (..., 3)
    is a unit bend axis used when a leg is straight (the character's left-right axis).

    Returns ``(root_rotation, mid_rotation, end, reached)``: world-space rotations
    (..., 3, 3) about the hip and the knee, the ankle's new position, and whether the
    target was reached (to 1e-6 of the leg's length).
    """
    ab, bc = b - a, c - b
    l1, l2 = np.sqrt(_dot(ab, ab)), np.sqrt(_dot(bc, bc))
    at = t - a
    d = np.sqrt(_dot(at, at))
    d_eff = np.clip(d, np.abs(l1 - l2), l1 + l2)
    cos_int = np.clip((l1 * l1 + l2 * l2 - d_eff * d_eff) / (2 * l1 * l2), -1.0, 1.0)
    nb = _cross(ab, bc)
    theta_old = np.arctan2(np.sqrt(_dot(nb, nb)), _dot(ab, bc))
    n_bend = _unit(nb, side)
    mid = _axis_angle(n_bend, (np.pi - np.arccos(cos_int)) - theta_old)
    c1 = ab + np.einsum("...ij,...j->...i", mid, bc)          # ankle after the bend, from a
    pole = 1.5 * ab - 0.5 * bc                                 # default pole, from a
    u = _unit(at, _unit(c1, side))
    cos_a = np.clip((l1 * l1 + d_eff * d_eff - l2 * l2) / np.maximum(2 * l1 * d_eff, 1e-300),
                    -1.0, 1.0)
    sin_a = np.sqrt(1.0 - cos_a * cos_a)
    v = _unit(pole - _dot(pole, u)[..., None] * u, _cross(n_bend, u))
    b_new = l1[..., None] * (cos_a[..., None] * u + sin_a[..., None] * v)
    old = _frame(c1, ab, pole, side)
    new = _frame(d_eff[..., None] * u, b_new, pole, side)
    root = new @ np.swapaxes(old, -1, -2)
    end = a + np.einsum("...ij,...j->...i", root, c1)
    err = np.sqrt(_dot(end - t, end - t))
    return root, mid, end, err <= 1e-6 * (l1 + l2)


# ------------------------------------------------------------------- skinning

class Skinner:
    """Batched LBS / DQS of one mesh over a crowd of palettes ``(n, J, 4, 4)``.

    One sparse ``(V, J)`` weight-matrix product per frame blends the per-joint tables of
    the whole crowd at once (columns ordered component-major, ``(J, C, n)``), and the
    vertex arithmetic runs on contiguous ``(V, n)`` rows, one per component.
    """

    def __init__(self, vertices, influences):
        from scipy import sparse

        self.v = np.ascontiguousarray(vertices, dtype=float)
        self.vc = [self.v[:, k, None] for k in range(3)]            # (V, 1) columns
        j, w = influences.joints, influences.weights
        nv, k = j.shape
        self.nj = influences.n_joints
        rows = np.arange(0, nv * k + 1, k)
        self.W = sparse.csr_matrix((w.ravel(), j.ravel(), rows), shape=(nv, self.nj))
        piv = j[np.arange(nv), np.argmax(w, axis=1)]
        self.Wp = sparse.csr_matrix((w.ravel(), (j * self.nj + piv[:, None]).ravel(), rows),
                                    shape=(nv, self.nj * self.nj))

    def _blocks(self, n):
        """Vertex blocks whose ``(rows, n)`` temporaries stay in the L2 cache."""
        step = max(16, _BLOCK // n)
        return [(i, min(i + step, len(self.v))) for i in range(0, len(self.v), step)]

    def lbs(self, pal):
        n, nj = pal.shape[:2]
        table = pal[:, :, :3, :].reshape(n, nj, 12).transpose(1, 2, 0).reshape(nj, 12 * n)
        m = np.asarray(self.W @ table).reshape(-1, 12, n)          # (V, 12, n)
        out = np.empty((n, len(self.v), 3))
        for i, j in self._blocks(n):
            mm, v = m[i:j], self.v[i:j]
            vx, vy, vz = v[:, 0, None], v[:, 1, None], v[:, 2, None]
            for r in range(3):
                o = mm[:, 4 * r] * vx
                o += mm[:, 4 * r + 1] * vy
                o += mm[:, 4 * r + 2] * vz
                o += mm[:, 4 * r + 3]
                out[:, i:j, r] = o.T
        return out

    def dqs(self, pal):
        n, nj = pal.shape[:2]
        qr = matrix_to_quat(pal[..., :3, :3])                       # (n, J, 4)
        tq = np.zeros_like(qr)
        tq[..., 1:] = pal[..., :3, 3]
        qd = 0.5 * qmul(tq, qr)
        table = np.concatenate([qr, qd], axis=-1)                   # (n, J, 8)
        dots = qr @ qr.transpose(0, 2, 1)                           # (n, J, J): [i, p]
        if np.all(dots >= 0):
            b = np.asarray(self.W @ table.transpose(1, 2, 0).reshape(nj, 8 * n))
        else:
            sign = np.where(dots < 0, -1.0, 1.0)
            big = sign[..., None] * table[:, :, None, :]            # (n, i, p, 8)
            big = big.transpose(1, 2, 3, 0).reshape(nj * nj, 8 * n)
            b = np.asarray(self.Wp @ big)
        b = b.reshape(-1, 8, n)                                     # (V, 8, n)
        out = np.empty((n, len(self.v), 3))
        for i, j in self._blocks(n):
            _dq_move(b[i:j], self.v[i:j], out[:, i:j])
        return out


#: Elements per temporary in the skinning loops (256 kB of float64: inside the L2 cache).
_BLOCK = 32768


def _dq_move(b, v, out):
    """Move vertices ``v`` (B, 3) by blended, unnormalised dual quaternions ``b`` (B, 8, n).

    ``t = c × v + w v``, ``v' = v + s² (c × t + w e − e_w c + c × e)`` with ``s² = 2 / |b₀|²``
    (Kavan et al. 2008, Alg. 1, the normalisation folded in); written into ``out`` (n, B, 3)
    with in-place arithmetic on ``(B, n)`` rows.
    """
    w, x, y, z = b[:, 0], b[:, 1], b[:, 2], b[:, 3]
    ew, ex, ey, ez = b[:, 4], b[:, 5], b[:, 6], b[:, 7]
    vx, vy, vz = v[:, 0, None], v[:, 1, None], v[:, 2, None]
    s2 = w * w
    s2 += x * x
    s2 += y * y
    s2 += z * z
    np.divide(2.0, s2, out=s2)
    tx = y * vz
    tx -= z * vy
    tx += w * vx
    ty = z * vx
    ty -= x * vz
    ty += w * vy
    tz = x * vy
    tz -= y * vx
    tz += w * vz
    for k, (a1, a2, t1, t2, e0, c0, d1, d2, vv) in enumerate((
            (y, z, tz, ty, ex, x, ez, ey, vx), (z, x, tx, tz, ey, y, ex, ez, vy),
            (x, y, ty, tx, ez, z, ey, ex, vz))):
        r = a1 * t1
        r -= a2 * t2
        r += w * e0
        r -= ew * c0
        r += a1 * d1
        r -= a2 * d2
        r *= s2
        r += vv
        out[..., k] = r.T
