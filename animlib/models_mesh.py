"""Procedural skinned meshes: the candy-wrapper cylinder and an arm.

Both are closed tubes along the model's +x axis, bound to a chain of joints
lying on that axis, with smooth convex weights (a smoothstep across every joint)
and at most two influences per vertex. They return a
:class:`animlib.skinning.SkinnedMesh` with its :class:`animlib.skeleton.Skeleton`.

Conventions as in the rest of the library: quaternions ``(w, x, y, z)``, matrices
on column vectors, radians.
"""
from __future__ import annotations

import numpy as np

from animlib import quaternion as quat
from animlib import skeleton as skel
from animlib import skinning as sk

__all__ = [
    "candy_cylinder",
    "arm_mesh",
    "tube",
    "chain_palette",
    "twist_palette",
    "bend_palette",
    "ring_radius",
]


def _smoothstep(x):
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def tube(profile_x, profile_r, joint_x, *, segments: int = 32, blend_width: float = 0.5,
         names=None) -> sk.SkinnedMesh:
    """A closed tube around the x axis bound to a chain of joints on the axis.

    Parameters
    ----------
    profile_x, profile_r : array_like, shape (R,)
        Ring positions along x (increasing) and their radii (> 0).
    joint_x : array_like, shape (J,)
        Joint positions along x (increasing); joint ``i`` drives the segment from
        ``joint_x[i]`` to ``joint_x[i+1]`` (the last one to the end of the tube).
    segments : int
        Vertices per ring.
    blend_width : float
        Length of the weight transition centred on each inner joint; the weights
        go from one bone to the next by a smoothstep, so the ring at a joint has
        weights ½, ½.
    names : sequence of str, optional
        Joint names (default ``bone0``, ``bone1``, ...).

    Returns
    -------
    SkinnedMesh
        ``R·segments + 2`` vertices (two cap centres), outward triangles,
        ``(V, 2)`` influences and per-vertex normals.
    """
    xs = np.asarray(profile_x, dtype=np.float64)
    rs = np.asarray(profile_r, dtype=np.float64)
    jx = np.asarray(joint_x, dtype=np.float64)
    if xs.ndim != 1 or xs.shape != rs.shape or len(xs) < 2:
        raise ValueError(f"profile_x: expected matching 1-D profiles, got {xs.shape}, {rs.shape}")
    if np.any(np.diff(xs) <= 0):
        raise ValueError("profile_x: ring positions must increase")
    if np.any(rs <= 0):
        raise ValueError(f"profile_r: radius {rs.min():g} is not positive")
    if jx.ndim != 1 or len(jx) < 1 or np.any(np.diff(jx) <= 0):
        raise ValueError("joint_x: joint positions must be a 1-D increasing array")
    if segments < 3:
        raise ValueError(f"segments: need at least 3, got {segments}")
    if not blend_width > 0:
        raise ValueError(f"blend_width: must be positive, got {blend_width!r}")
    n_r, n_s, n_j = len(xs), int(segments), len(jx)
    a = np.linspace(0.0, 2 * np.pi, n_s, endpoint=False)
    ring = np.stack([np.zeros(n_s), np.cos(a), np.sin(a)], axis=1)
    side = ring[None, :, :] * rs[:, None, None]
    side[..., 0] = xs[:, None]
    verts = np.concatenate([side.reshape(-1, 3), [[xs[0], 0, 0], [xs[-1], 0, 0]]])
    # normals: radial, tilted by the profile's slope; caps point along ∓x
    slope = np.gradient(rs, xs)
    nr = np.concatenate([-slope[:, None, None] * np.ones((n_r, n_s, 1)),
                         np.broadcast_to(ring[None, :, 1:], (n_r, n_s, 2))], axis=2)
    nr = nr / np.linalg.norm(nr, axis=2, keepdims=True)
    normals = np.concatenate([nr.reshape(-1, 3), [[-1.0, 0, 0], [1.0, 0, 0]]])
    # faces (counter-clockwise seen from outside)
    i, s = np.meshgrid(np.arange(n_r - 1), np.arange(n_s), indexing="ij")
    a00 = (i * n_s + s).ravel()
    a01 = (i * n_s + (s + 1) % n_s).ravel()
    a10 = ((i + 1) * n_s + s).ravel()
    a11 = ((i + 1) * n_s + (s + 1) % n_s).ravel()
    quads = np.concatenate([np.stack([a00, a11, a10], 1), np.stack([a00, a01, a11], 1)])
    c0, c1 = n_r * n_s, n_r * n_s + 1
    s1 = np.arange(n_s)
    cap0 = np.stack([np.full(n_s, c0), (s1 + 1) % n_s, s1], 1)
    last = (n_r - 1) * n_s
    cap1 = np.stack([np.full(n_s, c1), last + s1, last + (s1 + 1) % n_s], 1)
    faces = np.concatenate([quads, cap0, cap1]).astype(np.int64)
    # weights: step_i(x) rises from 0 to 1 across inner joint i; bone i gets step_i - step_{i+1}
    x = verts[:, 0]
    steps = [np.ones_like(x)]
    steps += [_smoothstep((x - jx[b]) / blend_width + 0.5) for b in range(1, n_j)]
    steps.append(np.zeros_like(x))
    dense = np.stack([steps[b] - steps[b + 1] for b in range(n_j)], axis=1)
    joints, weights = sk.from_dense(np.clip(dense, 0.0, None), k=min(2, n_j))
    names = [f"bone{b}" for b in range(n_j)] if names is None else list(names)
    parents = np.arange(n_j) - 1
    offsets = np.zeros((n_j, 3))
    offsets[:, 0] = np.diff(np.concatenate([[0.0], jx]))
    bind = skel.Pose(np.ones((n_j, 3)), quat.identity(n_j), offsets)
    skeleton = skel.Skeleton(names, parents, bind)
    return sk.SkinnedMesh(vertices=verts, faces=faces, joints=joints, weights=weights,
                          bind_world=skeleton.bind_matrices(), parents=parents, names=names,
                          normals=normals, skeleton=skeleton,
                          extra={"rings": n_r, "segments": n_s, "profile_x": xs,
                                 "profile_r": rs})


def candy_cylinder(n_bones: int = 2, *, radius: float = 0.5, length: float = 4.0,
                   rings: int = 41, segments: int = 32, blend_width: float | None = None
                   ) -> sk.SkinnedMesh:
    """The classic candy-wrapper subject: a cylinder along x with a chain of bones.

    Parameters
    ----------
    n_bones : int
        Bones of equal length ``length / n_bones`` (2 or 3 in the lessons; more
        bones = the twist spread over helper joints).
    radius, length : float
        Cylinder size; it spans ``x ∈ [0, length]``.
    rings, segments : int
        Rings along the axis and vertices per ring. With an odd ``rings`` and
        two bones a ring lies exactly at the middle joint (weights ½, ½).
    blend_width : float, optional
        Width of the weight transition at each inner joint (default: the bone
        length).

    Returns
    -------
    SkinnedMesh
    """
    if int(n_bones) != n_bones or n_bones < 1:
        raise ValueError(f"n_bones: must be a positive integer, got {n_bones!r}")
    n_bones = int(n_bones)
    bone = length / n_bones
    xs = np.linspace(0.0, length, int(rings))
    jx = bone * np.arange(n_bones)
    return tube(xs, np.full_like(xs, radius), jx, segments=segments,
                blend_width=bone if blend_width is None else blend_width)


def arm_mesh(*, upper: float = 3.0, fore: float = 2.6, hand: float = 1.0,
             radius: float = 0.45, rings: int = 57, segments: int = 28) -> sk.SkinnedMesh:
    """A procedural arm: shoulder, elbow and wrist joints on a tapered tube.

    The radius narrows from the shoulder to the wrist, swells a little at the
    biceps and forearm, and flattens into the hand; joints ``shoulder``,
    ``elbow`` and ``wrist`` sit at ``x = 0, upper, upper + fore``.
    """
    total = upper + fore + hand
    xs = np.linspace(0.0, total, int(rings))
    u = xs / total
    r = radius * (1.0 - 0.45 * u + 0.12 * np.sin(np.pi * np.clip(xs / upper, 0, 1))
                  + 0.06 * np.sin(np.pi * np.clip((xs - upper) / fore, 0, 1)))
    r = r * np.where(xs > upper + fore, 1.0 - 0.35 * (xs - upper - fore) / hand, 1.0)
    jx = np.array([0.0, upper, upper + fore])
    return tube(xs, r, jx, segments=segments, blend_width=0.35 * fore,
                names=["shoulder", "elbow", "wrist"])


def chain_palette(mesh: sk.SkinnedMesh, local_rotations) -> np.ndarray:
    """Skinning palette ``F(j) A(j)⁻¹`` after rotating the chain's joints locally.

    Parameters
    ----------
    mesh : SkinnedMesh
        A mesh from this module (its skeleton's bind pose is kept for offsets).
    local_rotations : array_like, shape (..., J, 4)
        Local joint rotations (``(w, x, y, z)``) replacing the bind rotations.

    Returns
    -------
    ndarray, shape (..., J, 4, 4)
    """
    q = np.asarray(local_rotations, dtype=np.float64)
    pose = mesh.skeleton.rest_pose(q.shape[:-2]).replace(rotation=q)
    world = skel.forward_kinematics(mesh.skeleton, pose)
    return sk.palette(world, mesh.inverse_bind)


def twist_palette(mesh: sk.SkinnedMesh, angle, *, spread: bool = False,
                  axis=(1.0, 0.0, 0.0)) -> np.ndarray:
    """Palette twisting the last bone by ``angle`` about the tube's axis.

    With ``spread=False`` only the last joint turns (the candy wrapper); with
    ``spread=True`` every joint after the root carries an equal share
    ``angle / (J - 1)`` (twist spreading over helper joints), so the end turns
    by the same total. ``angle`` may be an array ``(...)`` for many poses.
    """
    angle = np.asarray(angle, dtype=np.float64)
    n = mesh.n_joints
    share = np.zeros(n)
    if n > 1:
        if spread:
            share[1:] = 1.0 / (n - 1)
        else:
            share[-1] = 1.0
    q = quat.from_axis_angle(np.asarray(axis, float), angle[..., None] * share)
    return chain_palette(mesh, q)


def bend_palette(mesh: sk.SkinnedMesh, angle, *, axis=(0.0, 0.0, 1.0),
                 joints=None) -> np.ndarray:
    """Palette bending joints (default: all but the root) by ``angle`` about ``axis``."""
    angle = np.asarray(angle, dtype=np.float64)
    n = mesh.n_joints
    share = np.zeros(n)
    share[list(range(1, n)) if joints is None else list(joints)] = 1.0
    q = quat.from_axis_angle(np.asarray(axis, float), angle[..., None] * share)
    return chain_palette(mesh, q)


def ring_radius(mesh: sk.SkinnedMesh, vertices, ring: int) -> np.ndarray:
    """Mean distance of ring ``ring``'s skinned vertices from the ring's skinned centre.

    The centre is the mean of the ring's vertices; ``vertices`` may carry leading
    (frame) axes ``(..., V, 3)``.
    """
    s = mesh.extra["segments"]
    v = np.asarray(vertices)[..., ring * s:(ring + 1) * s, :]
    c = v.mean(axis=-2, keepdims=True)
    return np.linalg.norm(v - c, axis=-1).mean(axis=-1)
