"""The skinned mesh and the skinning entry point, plus rig utilities.

:class:`SkinnedMesh` (a triangle mesh bound to a skeleton), :func:`skin` (skin
it by a named method of :data:`METHODS`), :func:`swing_twist` and
:func:`twist_fraction` (split a rotation about a bone axis, spread a twist
over helper joints) and :func:`mesh_volume`.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from animlib import quaternion as quat
from animlib._validate import as_float_array
from animlib.skinning.linear import lbs, rigid
from animlib.skinning.rotational import dqs, log_matrix, spherical
from animlib.skinning.weights import Influences

__all__ = ["SkinnedMesh", "skin", "METHODS", "swing_twist", "twist_fraction", "mesh_volume"]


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
        """The mesh's weights validated once (:class:`Influences`), for per-frame loops.

        Returns
        -------
        Influences
            ``V`` vertices, :attr:`n_joints` joints.
        """
        return Influences(self.joints, self.weights, self.n_joints)


#: The skinning methods by name, for :func:`skin` and the lessons.
METHODS = {
    "rigid": rigid,
    "lbs": lbs,
    "dqs": dqs,
    "log_matrix": log_matrix,
    "spherical": spherical,
}


def skin(mesh: SkinnedMesh, palette, method: str = "lbs", **kwargs):
    """Skin a :class:`SkinnedMesh` with a palette by the named method.

    ``method`` is one of :data:`METHODS`; with ``normals=True`` the mesh's
    normals are skinned too and the pair is returned.

    Parameters
    ----------
    mesh : SkinnedMesh
    palette : array_like, shape (J, 4, 4)
        Skinning matrices (:func:`~animlib.skinning.palette`).
    method : str
        A key of :data:`METHODS` (default ``"lbs"``).
    **kwargs
        ``normals=True`` to skin the normals too; others go to the method
        (e.g. ``shortest``).

    Returns
    -------
    ndarray (V, 3), or the pair (vertices, normals) with ``normals=True``.

    See Also
    --------
    animlib.skinning.lbs, animlib.skinning.dqs
    """
    if method not in METHODS:
        raise ValueError(f"method: unknown skinning method {method!r}; one of {sorted(METHODS)}")
    want_normals = kwargs.pop("normals", False)
    normals = mesh.normals if want_normals else None
    return METHODS[method](mesh.vertices, mesh.joints, mesh.weights, palette, normals, **kwargs)


def _quat_and_axis(q, axis):
    """Checked quaternions ``(..., 4)`` and the unit twist axis ``(..., 3)``."""
    q = as_float_array(q, "q", trailing=(4,))
    a = as_float_array(axis, "axis", trailing=(3,))
    an = np.linalg.norm(a, axis=-1, keepdims=True)
    if np.any(an < 1e-12):
        raise ValueError("axis: zero-length twist axis")
    return q, a / an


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

    Returns
    -------
    swing, twist : ndarray, shape (..., 4)
        Unit quaternions with ``q = swing ⊗ twist``.

    See Also
    --------
    twist_fraction
    """
    q, a = _quat_and_axis(q, axis)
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

    Returns
    -------
    ndarray, shape (..., 4)
        The unit quaternion ``twist^f`` about ``axis``.

    See Also
    --------
    swing_twist, animlib.rig.insert_twist_joints
    """
    q, a = _quat_and_axis(q, axis)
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

    Parameters
    ----------
    vertices : array_like, shape (..., V, 3)
    faces : array_like of int, shape (F, 3)

    Returns
    -------
    ndarray, shape (...)
        Signed volume.
    """
    v = as_float_array(vertices, "vertices", trailing=(3,))
    f = np.asarray(faces, dtype=np.int64)
    a, b, c = v[..., f[:, 0], :], v[..., f[:, 1], :], v[..., f[:, 2], :]
    return np.einsum("...fi,...fi->...", a, np.cross(b, c)) / 6.0
