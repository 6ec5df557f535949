"""Checkers for the skinning exercises (lessons 12, 13).

* ``lbs(fn)`` -- ``fn(vertices (V, 3), joints (V, K), weights (V, K), palette (J, 4, 4))
  -> (V, 3)``: linear blend skinning ``v' = Σ_k w_k M_{j_k} v`` with the palette
  matrices acting on column vectors and ``v`` taken as the homogeneous point
  ``(x, y, z, 1)``. Judged by the distance of every vertex from the reference
  (:func:`animlib.skinning.lbs`).
* ``dqs_blend(fn)`` -- ``fn(dq (K, 8), weights (K,)) -> (8,)``: the dual-quaternion
  blend of dual-quaternion skinning: align every ``q̂_k`` to the hemisphere of the
  strongest one, sum ``Σ w_k q̂_k`` and normalise (``|real| = 1``, ``real · dual = 0``).
  Layout of :mod:`animlib.dualquat`: real part ``(w, x, y, z)`` then dual part.
  Judged against :func:`animlib.dualquat.blend` by moving probe points with the
  DQS vertex formula (so ``q̂ ≡ −q̂`` and the real·dual component do not matter,
  a missing normalisation does).

Pictures are 3D: the reference mesh as a grey ghost with the student's vertices
coloured by error (worst vertex marked) for ``lbs``; the blended frames as
arrows for ``dqs_blend``.
"""
from __future__ import annotations

import numpy as np

from animlib import dualquat
from animlib import quaternion as quat
from animlib import skinning as sk

from ..viz.colors import error_colours
from . import pictures
from ._core import Case, SubTest, checker

__all__ = ["lbs", "dqs_blend"]

TOL = 1e-9


# ------------------------------------------------------------------ helpers


def _vertex_distance(out, ref, case=None):
    return np.linalg.norm(np.asarray(out, float) - np.asarray(ref, float), axis=-1)


_vertex_distance.unit = "m"


def _candy(rings=17, segments=14):
    from animlib.lessons import models

    return models.candy_cylinder(2, radius=0.5, length=4.0, rings=rings, segments=segments)


def _twist(mesh, angle):
    from animlib.lessons import models

    return models.twist_palette(mesh, angle)


def _mesh_case(mesh, pal, label):
    return Case((mesh.vertices.copy(), mesh.joints.copy(), mesh.weights.copy(), pal), label,
                data={"faces": mesh.faces})


def _random_rig(rng, v=60, j=6, k=4):
    verts = rng.normal(size=(v, 3))
    joints = np.argsort(rng.random((v, j)), axis=1)[:, :k]
    w = rng.random((v, k)) + 0.05
    w /= w.sum(axis=1, keepdims=True)
    q = quat.normalize(rng.normal(size=(j, 4)))
    pal = np.tile(np.eye(4), (j, 1, 1))
    pal[:, :3, :3] = quat.to_matrix(q)
    pal[:, :3, 3] = rng.normal(size=(j, 3))
    return verts, joints, w, pal


# ------------------------------------------------------------ lbs cases


def _lbs_bind(rng):
    mesh = _candy()
    return [_mesh_case(mesh, np.tile(np.eye(4), (2, 1, 1)), "bind pose (identity palette)")]


def _lbs_one_joint(rng):
    v, j, w, pal = _random_rig(rng, v=40)
    j[:] = 3
    return [Case((v, j, w, pal), "every influence on joint 3 (a rotation and a translation)")]


def _lbs_twist(rng):
    mesh = _candy()
    return [_mesh_case(mesh, _twist(mesh, np.pi / 2), "candy cylinder twisted by 90°"),
            _mesh_case(mesh, _twist(mesh, np.pi), "candy cylinder twisted by 180°")]


def _lbs_random(rng):
    return [Case(_random_rig(rng), "random rig: 6 joints, 4 influences per vertex"),
            Case(_random_rig(rng, k=2), "random rig: 2 influences per vertex")]


def _mesh_picture(result):
    recs = pictures.pick(result, 4, usable=lambda r: r.ref is not None and r.ref.ndim == 2)
    if not recs:
        return None
    from ..viz.scene import pv

    worst = result.worst
    pl = pv.Plotter(off_screen=True, window_size=[300 * len(recs), 260], shape=(1, len(recs)),
                    border=False)
    try:
        pl.set_background("white")
        for i, rec in enumerate(recs):
            pl.subplot(0, i)
            ref = np.asarray(rec.ref, float)
            out = np.asarray(rec.out, float)
            tol = next(s.tol for s in result.subtests if s.name == rec.subtest)
            faces = rec.case.data.get("faces")
            if faces is not None:
                f = np.hstack([np.full((len(faces), 1), 3), faces]).ravel()
                pl.add_mesh(pv.PolyData(ref, f), color=pictures.GHOST, opacity=0.35)
            else:
                pl.add_points(ref, color=pictures.GHOST, point_size=12,
                              render_points_as_spheres=True, opacity=0.5)
            err = np.linalg.norm(out - ref, axis=1)
            ok = np.isfinite(out).all(axis=1)
            if ok.any():
                cloud = pv.PolyData(out[ok])
                cloud["rgb"] = error_colours(err[ok], tol)
                pl.add_points(cloud, scalars="rgb", rgb=True, point_size=7,
                              render_points_as_spheres=True)
            if rec is worst and not rec.ok and np.isfinite(err).any():
                k = int(np.nanargmax(np.where(np.isfinite(err), err, -1)))
                if ok[k]:
                    pl.add_points(out[k:k + 1], color="red", point_size=18,
                                  render_points_as_spheres=True)
                pl.add_points(ref[k:k + 1], color="black", point_size=12,
                              render_points_as_spheres=True)
            pl.add_text(rec.case.label[:40], font_size=7, color="black")
            pl.view_isometric()
            pl.reset_camera()
        pl.render()
        img = np.asarray(pl.screenshot(return_img=True))
    finally:
        pl.close()
    fig = pictures.new_figure(min(3.4 * len(recs), 12.0), 3.2)
    ax = fig.add_subplot(1, 1, 1)
    ax.imshow(img)
    ax.set_axis_off()
    ax.set_title("grey: reference mesh · dots: your vertices (green ok → red far) · "
                 "red: worst vertex", fontsize=8)
    return fig


@checker(
    reference=sk.lbs,
    subtests=[
        SubTest("bind pose: identity matrices give the mesh back", _lbs_bind, _vertex_distance,
                TOL, "With every palette matrix the identity, v' = Σ w_k v = v because the "
                "weights sum to 1."),
        SubTest("one joint: the vertex moves rigidly with it (translation too)", _lbs_one_joint,
                _vertex_distance, TOL,
                "Use the homogeneous point (x, y, z, 1): M v = R v + t. Forgetting the 1 "
                "drops the translation column."),
        SubTest("blend the transformed points with the weights (candy wrapper)", _lbs_twist,
                _vertex_distance, TOL,
                "LBS is Σ_k w_k (M_{j_k} v) — no normalising, no rotation blending: the "
                "middle ring of a 180° twist collapses onto the axis, that is the right "
                "answer here."),
        SubTest("random rigs: joints[v, k] picks the matrix, weights[v, k] its weight",
                _lbs_random, _vertex_distance, TOL,
                "Index the palette with joints[v, k] (a joint index), not with k."),
    ],
    picture=_mesh_picture,
)
def lbs(fn):
    """Check ``fn(vertices (V,3), joints (V,K), weights (V,K), palette (J,4,4)) -> (V,3)``."""


# ------------------------------------------------------------ dqs_blend cases


def _dq_random(rng, k):
    q = quat.normalize(rng.normal(size=(k, 4)))
    t = rng.normal(size=(k, 3))
    return dualquat.from_rotation_translation(q, t)


_PROBE = 1.5 * np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)


def _move(d, p):
    """Points moved by ``d`` with the DQS vertex formula, *without* normalising ``d``."""
    d = np.asarray(d, float).reshape(8)
    a0, c0, ae, ce = d[0], d[1:4], d[4], d[5:8]
    return (p + 2.0 * np.cross(c0, np.cross(c0, p) + a0 * p)
            + 2.0 * (a0 * ce - ae * c0 + np.cross(c0, ce)))


def _transform_error(out, ref, case=None):
    """Largest distance between probe points moved by ``out`` and by ``ref``.

    Invariant under ``q̂ → −q̂`` and under the dual part's component along the
    real part (which the vertex formula ignores), but a blend that is not
    normalised scales the points and fails.
    """
    return np.linalg.norm(_move(out, _PROBE) - _move(ref, _PROBE), axis=1)


_transform_error.unit = "m"
_signed_close = _transform_error


def _blend_one(rng):
    d = _dq_random(rng, 1)
    return [Case((d, np.array([1.0])), "a single influence with weight 1")]


def _blend_normalise(rng):
    # two rotations 120° apart about z: the plain sum has |real| = cos 60° < 1
    q = quat.from_axis_angle([0.0, 0, 1], np.array([0.0, 2 * np.pi / 3]))
    d = dualquat.from_rotation_translation(q, np.array([[1.0, 0, 0], [0, 2.0, 0]]))
    return [Case((d, np.array([0.5, 0.5])), "two influences 120° apart (the sum is not unit)")]


def _blend_hemisphere(rng):
    d = _dq_random(rng, 3)
    d[:, :4] *= np.sign(d[:, :1])
    d[:, 4:] *= np.sign(d[:, :1])
    d[1] = -d[1]                          # same transform, other sign
    w = np.array([0.5, 0.3, 0.2])
    return [Case((d, w), "influence 1 stored as −q̂ (same transform)")]


def _blend_random(rng):
    out = []
    for k in (2, 4):
        w = rng.random(k) + 0.1
        out.append(Case((_dq_random(rng, k), w / w.sum()), f"random blend of {k} influences"))
    return out


def _frame_dirs(d, case):
    d = np.asarray(d, float).reshape(8)
    r = d[:4] / max(np.linalg.norm(d[:4]), 1e-12)
    m = quat.to_matrix(r)
    t = 2.0 * quat.mul(d[4:], quat.conj(r))[1:]
    tn = np.linalg.norm(t)
    return np.vstack([m.T, t / tn * min(tn, 1.0) if tn > 1e-12 else np.zeros(3)])


@checker(
    reference=lambda dq, weights: dualquat.blend(dq, weights),
    subtests=[
        SubTest("one influence comes back (up to sign)", _blend_one, _signed_close, 1e-9,
                "With one weight 1 the blend is the influence itself."),
        SubTest("normalise: divide by |Σ w q_r|", _blend_normalise, _signed_close,
                1e-9, "The weighted sum of unit dual quaternions is not unit: divide both "
                "parts by the norm of its real part."),
        SubTest("hemisphere: q̂ and −q̂ are the same transform", _blend_hemisphere,
                _signed_close, 1e-9,
                "Before summing, flip every q̂_k whose real part has a negative dot product "
                "with the strongest influence's real part."),
        SubTest("random blends", _blend_random, _signed_close, 1e-9,
                "b̂ = Σ s_k w_k q̂_k / |Σ s_k w_k q_r,k|, s_k = ±1 from the hemisphere test."),
    ],
    picture=pictures.frames_3d(_frame_dirs, title="blended frame (axes) and translation"),
)
def dqs_blend(fn):
    """Check ``fn(dq (K, 8), weights (K,)) -> (8,)``: the normalised DQS blend."""
