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

Modules: :mod:`~animlib.skinning.weights` (weights, palette, :class:`Influences`),
:mod:`~animlib.skinning.linear` (rigid, LBS), :mod:`~animlib.skinning.rotational`
(DQS, log-matrix, spherical), :mod:`~animlib.skinning.mesh` (:class:`SkinnedMesh`,
:func:`skin`, rig utilities, :func:`mesh_volume`).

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
from animlib.skinning.linear import lbs, lbs_matrices, rigid
from animlib.skinning.mesh import (
    METHODS,
    SkinnedMesh,
    mesh_volume,
    skin,
    swing_twist,
    twist_fraction,
)
from animlib.skinning.rotational import dqs, log_matrix, spherical
from animlib.skinning.weights import (
    WEIGHT_TOLERANCE,
    Influences,
    from_dense,
    normalize_weights,
    palette,
    prune_weights,
    to_dense,
    validate_weights,
)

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
