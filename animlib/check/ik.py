"""Checkers for the inverse-kinematics exercises (lessons 10, 11).

IK answers are judged by what they *do*, never by their angles — many angles are
right (θ and θ + 2π; elbow up and elbow down). Each checker applies the student's
angles to the chain and measures

- the end-effector error against the best the reference reaches on the same case
  (so an unreachable target is judged by "stretched as far towards it as the
  reference", not by an error of zero), and
- the joint limits: how far an angle lies outside its range.

Calling convention: the student's function is called once per case with numpy
arrays of shape ``(3,)`` (or ``(2,)`` in the plane) and Python floats (radians,
lengths); it returns a float or a small array, as each checker states.
"""
from __future__ import annotations

import numpy as np

from animlib import ik
from animlib.rotation import from_axis_angle

from . import metrics, pictures
from ._core import Case, SubTest, checker

__all__ = ["ccd_update", "two_bone_2d"]

TOL = 1e-7        # length units, on the end-effector distance
TOL_LIMIT = 1e-9  # radians outside a range


def _vec(v) -> str:
    return "(" + ", ".join(f"{a:.2g}" for a in np.asarray(v, dtype=float)) + ")"


# -- ccd_update ------------------------------------------------------------------------

def ccd_reference(pivot, axis, effector, target, angle, lower, upper):
    """One CCD step for one hinge: the new angle (the library's ``ik.ccd_step`` + limits)."""
    axis = np.asarray(axis, dtype=float)
    axis = axis / np.linalg.norm(axis)
    d = ik.ccd_step(pivot, axis, effector, target)
    return float(ik.project_angle(angle + d, lower, upper))


def _effector_after(case, new_angle):
    pivot, axis, effector, target, angle, lower, upper = case.args
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    if not np.isfinite(new_angle):          # a NaN answer: nowhere (drawn as missing)
        return np.full(3, np.nan)
    return pivot + from_axis_angle(axis, new_angle - angle) @ (effector - pivot)


@metrics.with_unit("")
def _ccd_effector_error(out, ref, case):
    """How much farther the student's effector ends from the target than the reference's."""
    target = case.args[3]
    mine = np.linalg.norm(_effector_after(case, float(out)) - target)
    best = np.linalg.norm(_effector_after(case, float(ref)) - target)
    return max(mine - best, 0.0)


@metrics.with_unit("rad")
def _limit_error(out, ref, case):
    lower, upper = case.data["lower"], case.data["upper"]
    out = np.asarray(out, dtype=float)
    return np.max(np.maximum(lower - out, 0.0) + np.maximum(out - upper, 0.0))


def _ccd_case(rng, limited: bool):
    pivot = rng.normal(size=3)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    effector = pivot + rng.normal(size=3)
    target = pivot + rng.normal(size=3) * 1.5
    angle = float(rng.uniform(-1.0, 1.0))
    if not limited:
        return pivot, axis, effector, target, angle, -10.0, 10.0
    # a range around the current angle that the best turn overshoots on one side,
    # by less than half the forbidden arc (so clamping to the near end is the answer)
    best = angle + float(ik.ccd_step(pivot, axis, effector, target))
    width = float(rng.uniform(0.3, 1.5))
    lo = min(angle, best) + rng.uniform(0.1, 0.9) * abs(best - angle) - width * rng.uniform(0, 1)
    lo = min(lo, angle)
    hi = max(lo + width, angle)
    return pivot, axis, effector, target, angle, float(lo), float(hi)


def _ccd_cases(limited):
    def gen(rng):
        out = []
        while len(out) < 6:
            args = _ccd_case(rng, limited)
            if limited:
                _, _, _, _, angle, lo, hi = args
                best = angle + float(ik.ccd_step(*args[:4]))
                if lo <= best <= hi:
                    continue
                if abs(np.clip(best, lo, hi) - ik.project_angle(best, lo, hi)) > 1e-12:
                    continue
                label = (f"limited: angle {angle:.2f} in [{lo:.2f}, {hi:.2f}], "
                         f"axis {_vec(args[1])}")
            else:
                label = f"free hinge, axis {_vec(args[1])}, target {_vec(args[3])}"
            out.append(Case(args, label, data={"lower": args[5], "upper": args[6]}))
        return out
    return gen


def _ccd_degenerate(rng):
    p = np.zeros(3)
    z = np.array([0.0, 0.0, 1.0])
    cases = [
        ((p, z, np.array([0.0, 0.0, 2.0]), np.array([1.0, 0.0, 0.0]), 0.3, -3.0, 3.0),
         "effector on the axis"),
        ((p, z, np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 3.0]), 0.3, -3.0, 3.0),
         "target on the axis"),
        ((p, z, np.array([1.0, 0.0, 0.0]), np.array([1.0, 0.0, 0.5]), 0.0, -3.0, 3.0),
         "already aligned"),
        ((p, z, np.array([1.0, 0.0, 0.0]), np.array([-2.0, 1e-9, 0.0]), 0.0, -3.2, 3.2),
         "target straight behind (180°)"),
    ]
    return [Case(a, lab, data={"lower": a[5], "upper": a[6]}) for a, lab in cases]


def _ccd_plane(rec):
    """2D drawing in the plane perpendicular to the axis: pivot → effector, and the target."""
    case = rec.case
    pivot, axis, effector, target = case.args[:4]
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    e1 = np.cross(axis, np.eye(3)[np.argmin(np.abs(axis))])     # a unit vector ⊥ axis
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)

    def xy(p):
        d = np.asarray(p, dtype=float) - pivot
        return np.array([d @ e1, d @ e2])

    ref = np.stack([xy(pivot), xy(_effector_after(case, float(rec.ref))), xy(target)])
    out = np.stack([xy(pivot), xy(_effector_after(case, float(rec.out))), xy(target)])
    return ref, out


@checker(
    reference=ccd_reference,
    forbid=("animlib.ik.ccd_step", "animlib.ik.ccd"),
    subtests=[
        SubTest("turns the effector towards the target", _ccd_cases(False),
                _ccd_effector_error, tol=TOL,
                hint="project u = effector − pivot and w = target − pivot onto the plane "
                     "perpendicular to the axis; the turn is atan2(axis · (u × w), u · w)"),
        SubTest("degenerate: on the axis, aligned, 180°", _ccd_degenerate,
                _ccd_effector_error, tol=TOL,
                hint="atan2(0, 0) is 0 in numpy — no division by a zero length is needed"),
        SubTest("stays within the joint limits", _ccd_cases(True), _limit_error,
                tol=TOL_LIMIT, hint="clamp the new angle into [lower, upper]"),
        SubTest("best angle inside the limits", _ccd_cases(True), _ccd_effector_error,
                tol=TOL, hint="clamp angle + turn, not the turn alone"),
    ],
    picture=pictures.points_2d(_ccd_plane, title="pivot → effector after your step, and the "
                               "target (plane perpendicular to the axis)"),
)
def ccd_update(fn):
    """Check ``fn(pivot, axis, effector, target, angle, lower, upper) -> new_angle``.

    One CCD step on a hinge: ``pivot``, ``axis`` (unit), ``effector`` and
    ``target`` are arrays of shape ``(3,)``; ``angle``, ``lower``, ``upper`` are
    floats (radians). Return the hinge's new angle (a float) that turns the
    effector about the axis as close to the target as the range allows. Judged
    by the effector's distance to the target after the turn, and by the limits.
    """


# -- two_bone_2d -----------------------------------------------------------------------

def _planar_points(l1, l2, angles):
    t1, t2 = float(angles[0]), float(angles[1])
    elbow = l1 * np.array([np.cos(t1), np.sin(t1)])
    end = elbow + l2 * np.array([np.cos(t1 + t2), np.sin(t1 + t2)])
    return np.stack([np.zeros(2), elbow, end])


def two_bone_2d_reference(l1, l2, target):
    """Planar two-bone angles ``(θ1, θ2)`` with ``0 ≤ θ2 ≤ π``, from :func:`animlib.ik.two_bone`."""
    t = np.array([target[0], target[1], 0.0])
    d = np.hypot(*target)
    u = np.array([1.0, 0.0, 0.0]) if d < 1e-12 else t / d
    pole = np.array([u[1], -u[0], 0.0])              # right of root → target: θ2 ≥ 0
    r = ik.two_bone(np.zeros(3), t, pole, mid=[l1, 0.0, 0.0], end=[l1 + l2, 0.0, 0.0])
    t1 = np.arctan2(r.mid[1], r.mid[0]) if l1 > 0 else 0.0
    fore = r.end - r.mid
    t2 = np.arctan2(fore[1], fore[0]) - t1 if l2 > 0 else 0.0
    t2 = float(np.mod(t2 + 1e-12, 2 * np.pi) - 1e-12)
    if t2 > np.pi:      # straight arm: −0 wrapped to 2π
        t2 -= 2 * np.pi
    return np.array([t1, abs(t2)])


@metrics.with_unit("")
def _two_bone_error(out, ref, case):
    l1, l2, target = case.args
    mine = np.linalg.norm(_planar_points(l1, l2, out)[-1] - target)
    best = np.linalg.norm(_planar_points(l1, l2, ref)[-1] - target)
    return max(mine - best, 0.0)


def _two_bone_cases(kind):
    def gen(rng):
        out = []
        for _ in range(6):
            l1, l2 = (float(x) for x in rng.uniform(0.5, 1.5, 2))
            ang = rng.uniform(-np.pi, np.pi)
            if kind == "reach":
                d = abs(l1 - l2) + rng.uniform(0.05, 0.95) * (l1 + l2 - abs(l1 - l2))
                label = f"reachable: l1={l1:.2f}, l2={l2:.2f}, distance {d:.2f}"
            elif kind == "far":
                d = (l1 + l2) * rng.uniform(1.05, 2.0)
                label = f"out of reach: l1={l1:.2f}, l2={l2:.2f}, distance {d:.2f}"
            else:
                d = abs(l1 - l2) * rng.uniform(0.0, 0.9)
                label = f"too close: l1={l1:.2f}, l2={l2:.2f}, distance {d:.2f}"
            t = d * np.array([np.cos(ang), np.sin(ang)])
            out.append(Case((l1, l2, t), label, data={"lower": np.array([-np.inf, 0.0]),
                                                      "upper": np.array([np.inf, np.pi])}))
        l1 = l2 = 1.0
        edge = {"reach": ((1.0, 1.0, np.array([2.0, 0.0])), "exactly at full reach"),
                "far": ((1.0, 1.0, np.array([0.0, -3.0])), "straight down, out of reach"),
                "near": ((1.0, 1.0, np.array([0.0, 0.0])), "target at the root")}[kind]
        out.append(Case(edge[0], edge[1], data={"lower": np.array([-np.inf, 0.0]),
                                                "upper": np.array([np.inf, np.pi])}))
        del l1, l2
        return out
    return gen


def _two_bone_picture(rec):
    l1, l2, target = rec.case.args
    return _planar_points(l1, l2, rec.ref), _planar_points(l1, l2, rec.out)


@checker(
    reference=two_bone_2d_reference,
    forbid=("animlib.ik.two_bone", "animlib.ik.arm7", "animlib.ik.ccd", "animlib.ik.dls",
            "animlib.ik.fabrik"),
    subtests=[
        SubTest("reaches reachable targets", _two_bone_cases("reach"), _two_bone_error,
                tol=TOL, hint="law of cosines: d² = l1² + l2² + 2 l1 l2 cos θ2"),
        SubTest("out of reach: stretched towards the target", _two_bone_cases("far"),
                _two_bone_error, tol=TOL,
                hint="clip the cosine into [−1, 1]; the arm then points at the target"),
        SubTest("too close: folded towards the target", _two_bone_cases("near"),
                _two_bone_error, tol=TOL, hint="the same clip, at the other end"),
        SubTest("elbow limit 0 ≤ θ2 ≤ π", _two_bone_cases("reach"), _limit_error,
                tol=TOL_LIMIT, hint="arccos returns [0, π]: take θ2 from it directly"),
    ],
    picture=pictures.points_2d(_two_bone_picture, title="root → elbow → hand "
                               "(grey: reference)"),
)
def two_bone_2d(fn):
    """Check ``fn(l1, l2, target) -> (theta1, theta2)``: the planar two-bone triangle.

    A planar arm: the upper arm of length ``l1`` at angle ``theta1`` from the
    x axis, the forearm of length ``l2`` at ``theta2`` relative to the upper arm
    (counter-clockwise positive, radians). ``target`` is an array ``(2,)``.
    Return an array of shape ``(2,)`` with ``0 ≤ theta2 ≤ π`` (the elbow bends
    one way). Judged by the hand's distance to the target (out of reach: as close
    as a stretched arm gets) and by the elbow limit — not by the angles.
    """
