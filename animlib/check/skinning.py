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

* ``skin_palette(fn)`` -- ``fn(F (J, 4, 4), A_inv (J, 4, 4)) -> (J, 4, 4)``: the
  skinning matrices ``F(j) A(j)⁻¹``. Judged entry by entry against :func:`animlib.skinning.palette`.
* ``lbs_twist_ring(fn)`` -- ``fn(theta) -> float``: the radius of the LBS ring with weights
  ½, ½ under a twist ``theta`` (radians) about the bone axis, as a fraction of the bind
  radius (predict then verify). Judged against the ring radius measured on a skinned cylinder.
* ``dqs_twist_turn(fn)`` -- ``fn(theta) -> float``: the angle (radians, in (−π, π]) by
  which DQS turns that middle ring under a twist ``theta ∈ [0, 2π)`` (the flip past 180°).
  Judged against the turn measured on a DQS-skinned cylinder, as rotations (mod 2π).
* ``dq_transform(fn)`` -- ``fn(dq (8,), points (N, 3)) -> (N, 3)``: points moved by a
  unit dual quaternion, ``R p + t`` with ``t = 2 (q_d q_r*)``. Judged against
  :func:`animlib.dualquat.transform_point`.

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
from . import metrics
from ._core import Case, SubTest, checker, stack_calls

__all__ = ["lbs", "dqs_blend", "skin_palette", "lbs_twist_ring", "dqs_twist_turn",
           "dq_transform"]

TOL = 1e-9


# ------------------------------------------------------------------ helpers


def _vertex_distance(out, ref, case=None):
    return metrics.distance(out, ref, case)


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
    forbid=("animlib.skinning.lbs", "animlib.skinning.lbs_matrices", "animlib.skinning.skin"),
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
    # ±170° about one axis: both real parts have w > 0 but a negative dot product, so a
    # "make w ≥ 0" shortcut blends the long way round
    ax = np.array([0.0, 0.6, 0.8])
    q = quat.from_axis_angle(np.stack([ax, ax]), np.radians([170.0, -170.0]))
    e = dualquat.from_rotation_translation(q, np.array([[0.2, 0.0, 0.0], [0.0, 0.3, 0.0]]))
    return [Case((d, w), "influence 1 stored as −q̂ (same transform)"),
            Case((e, np.array([0.6, 0.4])), "±170° about one axis: both w > 0, dot < 0")]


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
    forbid=("animlib.dualquat.blend",),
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


# ------------------------------------------------------------ skin_palette cases


def _rigid_frames(rng, j):
    m = np.tile(np.eye(4), (j, 1, 1))
    m[:, :3, :3] = quat.to_matrix(quat.normalize(rng.normal(size=(j, 4))))
    m[:, :3, 3] = rng.normal(size=(j, 3))
    return m


def _palette_bind(rng):
    a = _rigid_frames(rng, 4)
    return [Case((a.copy(), np.linalg.inv(a)), "bind pose: F = A (every matrix the identity)")]


def _palette_order(rng):
    from animlib.lessons import models

    arm = models.arm_mesh(rings=15, segments=6)
    p = models.bend_palette(arm, np.radians(80), joints=[1])
    return [Case((p @ arm.bind_world, arm.inverse_bind.copy()), "the arm, elbow bent by 80°")]


def _palette_random(rng):
    return [Case((_rigid_frames(rng, 5), np.linalg.inv(_rigid_frames(rng, 5))),
                 "random rig: 5 joints")]


@checker(
    reference=lambda F, A_inv: sk.palette(F, A_inv),
    forbid=("animlib.skinning.palette",),
    subtests=[
        SubTest("bind pose: F(j) A(j)⁻¹ is the identity", _palette_bind, metrics.close, TOL,
                "In the bind pose F = A, so F(j) A(j)⁻¹ = I. Multiply by the inverse bind "
                "matrix you are given; do not invert it again."),
        SubTest("order: F(j) · A(j)⁻¹ (joint coordinates first)", _palette_order, metrics.close,
                TOL, "The matrix acts on the bind vertex v: first A⁻¹ takes v into the joint's "
                "coordinates, then F takes it to where the joint is now: F @ A_inv, not "
                "A_inv @ F."),
        SubTest("random rigs: one matrix product per joint", _palette_random, metrics.close,
                TOL, "A matrix product per joint (F @ A_inv on (J, 4, 4) stacks), not an "
                "element-wise product."),
    ],
    picture=pictures.series(lambda rec: (np.arange(rec.ref.size), rec.ref.ravel(),
                                         rec.out.ravel()),
                            xlabel="matrix entry (joint · 16 + row · 4 + column)",
                            ylabel="value"),
)
def skin_palette(fn):
    """Check ``fn(F (J,4,4), A_inv (J,4,4)) -> (J,4,4)``: the skinning palette F(j) A(j)⁻¹."""


# ------------------------------------------------------------ the predictions on a twist


def _ring_turn_mesh():
    return _candy(rings=17, segments=16)


def _lbs_ring_ref(theta):
    from animlib.lessons import models

    mesh = _ring_turn_mesh()
    v = sk.lbs(mesh.vertices, mesh.joints, mesh.weights, _twist(mesh, float(theta)))
    return models.ring_radius(mesh, v, 8) / 0.5


def _dqs_turn_ref(theta):
    mesh = _ring_turn_mesh()
    s = mesh.extra["segments"]
    ring = mesh.vertices[8 * s:9 * s]
    v = sk.dqs(mesh.vertices, mesh.joints, mesh.weights, _twist(mesh, float(theta)))[8 * s:9 * s]
    d = np.arctan2(v[:, 2], v[:, 1]) - np.arctan2(ring[:, 2], ring[:, 1])
    return float(np.angle(np.exp(1j * d)).mean())


def _theta_case(degrees, label):
    th = np.radians(np.asarray(degrees, float))
    return Case((th,), label, data={"t": th})


def _theta_call(fn, case):
    th = case.data["t"]
    return stack_calls(fn, [(float(t),) for t in th], (),
                       what=[f"θ = {np.degrees(t):.0f}°" for t in th])


def _theta_picture(ylabel, deg=False):
    def extract(rec):
        x = np.degrees(rec.case.data["t"])
        f = np.degrees if deg else np.asarray
        return x, f(rec.ref), f(rec.out)

    return pictures.series(extract, xlabel="twist θ (°)", ylabel=ylabel)


def _ring_small(rng):
    return [_theta_case([0, 20, 45, 70, 100], "twists below 120°")]


def _ring_halves(rng):
    return [_theta_case([110, 120, 135, 150, 170, 180], "around the halving twist and 180°")]


def _ring_past(rng):
    return [_theta_case([200, 240, 270, 300, 330, 360], "past 180°: the ring opens again")]


@checker(
    reference=_lbs_ring_ref,
    forbid=(),
    subtests=[
        SubTest("small twists: the ring shrinks slowly", _ring_small, metrics.close, 1e-9,
                "The blended matrix of the ring is ½(I + R_θ). In the plane of the ring that "
                "is cos(θ/2) times a rotation by θ/2: a radius shrinks by cos(θ/2) (the "
                "determinant, cos²(θ/2), is an area). θ arrives in radians.",
                call=_theta_call),
        SubTest("120°: the ring halves; 180°: it collapses", _ring_halves, metrics.close, 1e-9,
                "cos(θ/2) = ½ at θ = 120°; at 180° the point and its rotation are opposite "
                "and their mean is on the axis.", call=_theta_call),
        SubTest("past 180°: a radius is never negative", _ring_past, metrics.close, 1e-9,
                "A radius is a distance: past 180° cos(θ/2) < 0, take its absolute value.",
                call=_theta_call),
    ],
    picture=_theta_picture("ring radius / bind radius"),
)
def lbs_twist_ring(fn):
    """Check ``fn(theta) -> float``: the LBS mid-ring radius / bind radius under a twist."""


def _angle_diff(out, ref, case=None):
    """Difference of rotation angles, wrapped into [0, π] (a turn by a and by a + 2π agree)."""
    d = np.asarray(out, float) - np.asarray(ref, float)
    return np.abs(np.angle(np.exp(1j * d)))


_angle_diff.unit = "rad"


def _turn_below(rng):
    return [_theta_case([10, 60, 100, 150, 170, 179], "twists below 180°")]


def _turn_past(rng):
    return [_theta_case([181, 200, 240, 270, 320, 350], "past 180°: the flip")]


@checker(
    reference=_dqs_turn_ref,
    forbid=(),
    subtests=[
        SubTest("below 180°: the ring turns by half the twist", _turn_below, _angle_diff, 1e-6,
                "Both weights are ½: the blend is the rotation half-way between the bones, "
                "θ/2 (in radians, as θ is).", call=_theta_call),
        SubTest("past 180°: the short way round is the other way", _turn_past, _angle_diff,
                1e-6, "q and −q are the same rotation; DQS puts the two influences in one "
                "hemisphere, so past θ = 180° it blends the twist θ − 360° instead: the ring "
                "turns by θ/2 − 180°.", call=_theta_call),
    ],
    picture=_theta_picture("ring turn (°)", deg=True),
)
def dqs_twist_turn(fn):
    """Check ``fn(theta) -> float``: the angle by which DQS turns the middle ring (radians)."""


# ------------------------------------------------------------ dq_transform cases


def _points(rng, n=12):
    return rng.normal(size=(n, 3)) * 1.5


def _dqt_rotation(rng):
    q = quat.normalize(rng.normal(size=(2, 4)))
    return [Case((dualquat.from_rotation_translation(qq, np.zeros(3)), _points(rng)),
                 "a rotation only (dual part zero)") for qq in q]


def _dqt_translation(rng):
    t = np.array([[1.0, -2.0, 0.5], [0.0, 0.0, 3.0]])
    return [Case((dualquat.from_rotation_translation(quat.identity(), tt), _points(rng)),
                 "a translation only, t = (" + ", ".join(f"{x:g}" for x in tt) + ")") for tt in t]


def _dqt_general(rng):
    q = quat.normalize(rng.normal(size=(3, 4)))
    t = rng.normal(size=(3, 3)) * 2
    return [Case((dualquat.from_rotation_translation(qq, tt), _points(rng)),
                 "rotation and translation") for qq, tt in zip(q, t, strict=True)]


def _dqt_blend(rng):
    d = dualquat.blend(_dq_random(rng, 3), np.array([0.5, 0.3, 0.2]))
    return [Case((d, _points(rng)), "a DQS blend of three influences")]


@checker(
    reference=lambda d, p: dualquat.transform_point(d, p),
    forbid=("animlib.dualquat.transform_point", "animlib.dualquat.to_matrix",
            "animlib.dualquat.to_rotation_translation"),
    subtests=[
        SubTest("rotation: R p with R from q_r", _dqt_rotation, _vertex_distance, TOL,
                "Rotate by the real part: p' = q_r p q_r* (or its matrix R), not by its "
                "conjugate (that is R⁻¹).", shape=lambda c: c.args[1].shape),
        SubTest("translation: t = 2 q_d q_r*", _dqt_translation, _vertex_distance, TOL,
                "q_d = ½ (0, t) q_r, so t is the vector part of 2 q_d q_r* — the factor 2 "
                "and the translation are easy to forget.", shape=lambda c: c.args[1].shape),
        SubTest("rotation then translation: R p + t", _dqt_general, _vertex_distance, TOL,
                "Rotate the point first, then add t; the order of q_d q_r* matters once q_r "
                "is not the identity.", shape=lambda c: c.args[1].shape),
        SubTest("the result of a DQS blend", _dqt_blend, _vertex_distance, TOL,
                "The same formula for a blended, normalised dual quaternion.",
                shape=lambda c: c.args[1].shape),
    ],
    picture=pictures.points_2d(lambda rec: (rec.ref[:, :2], rec.out[:, :2]),
                               title="moved points (x, y)"),
)
def dq_transform(fn):
    """Check ``fn(dq (8,), points (N, 3)) -> (N, 3)``: points moved by a unit dual quaternion."""
