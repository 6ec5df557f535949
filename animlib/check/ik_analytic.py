"""Checkers for the analytic-IK exercises of lesson 10: the elbow angle and the pole's elbow.

Judged, as in :mod:`animlib.check.ik`, by what the answer does (the hand's distance, the bone
lengths, the pole's plane and side), never by comparing angles.
"""
from __future__ import annotations

import numpy as np

from animlib import ik

from . import metrics, pictures
from ._core import Case, SubTest, checker
from .ik import TOL, TOL_LIMIT, _limit_error

__all__ = ["elbow_angle", "pole_elbow"]


# -- elbow_angle (lesson 10, warm-up) --------------------------------------------------

def elbow_angle_reference(l1, l2, d):
    """The elbow's interior angle β in [0, π] for a root–hand distance ``d`` (clipped)."""
    return float(np.arccos(np.clip((l1 * l1 + l2 * l2 - d * d) / (2 * l1 * l2), -1.0, 1.0)))


def _hand_distance(l1, l2, beta):
    return float(np.sqrt(max(l1 * l1 + l2 * l2 - 2 * l1 * l2 * np.cos(float(beta)), 0.0)))


@metrics.with_unit("")
def _elbow_distance_error(out, ref, case):
    """How much farther the hand ends from the target distance than the reference's hand."""
    l1, l2, d = case.args
    return max(abs(_hand_distance(l1, l2, out) - d) - abs(_hand_distance(l1, l2, ref) - d), 0.0)


def _elbow_cases(kind):
    def gen(rng):
        out = []
        for _ in range(6):
            l1, l2 = (float(x) for x in rng.uniform(0.4, 1.6, 2))
            lo, hi = abs(l1 - l2), l1 + l2
            if kind == "reach":
                d = lo + rng.uniform(0.05, 0.95) * (hi - lo)
                label = f"reachable: l1={l1:.2f}, l2={l2:.2f}, d={d:.2f}"
            elif kind == "far":
                d = hi * rng.uniform(1.02, 1.8)
                label = f"out of reach: l1={l1:.2f}, l2={l2:.2f}, d={d:.2f}"
            else:
                d = lo * rng.uniform(0.0, 0.9)
                label = f"too close: l1={l1:.2f}, l2={l2:.2f}, d={d:.2f}"
            out.append(Case((l1, l2, float(d)), label,
                            data={"lower": np.array(0.0), "upper": np.array(np.pi)}))
        edge = {"reach": ((1.0, 1.0, np.sqrt(2.0)), "right angle: l1 = l2 = 1, d = √2"),
                "far": ((0.8, 0.6, 1.4), "exactly at full reach"),
                "near": ((0.8, 0.8, 0.0), "hand on the root")}[kind]
        out.append(Case(edge[0], edge[1], data={"lower": np.array(0.0),
                                                "upper": np.array(np.pi)}))
        return out
    return gen


def _elbow_picture(rec):
    l1, l2, _ = rec.case.args

    def tri(beta):
        beta = float(beta)
        return np.array([[0.0, 0.0], [l1, 0.0], [l1 - l2 * np.cos(beta), l2 * np.sin(beta)]])
    return tri(rec.ref), tri(rec.out)


@checker(
    reference=elbow_angle_reference,
    forbid=("animlib.ik.two_bone", "animlib.ik.arm7"),
    subtests=[
        SubTest("reachable: the hand at distance d", _elbow_cases("reach"),
                _elbow_distance_error, tol=TOL,
                hint="law of cosines: d² = l1² + l2² − 2 l1 l2 cos β, solved for β (radians)"),
        SubTest("out of reach: straight arm (β = π)", _elbow_cases("far"),
                _elbow_distance_error, tol=TOL,
                hint="the cosine leaves [−1, 1]: clip it before arccos"),
        SubTest("too close: folded arm (β = 0)", _elbow_cases("near"),
                _elbow_distance_error, tol=TOL, hint="clip at both ends, not only at one"),
        SubTest("interior angle 0 ≤ β ≤ π", _elbow_cases("reach"), _limit_error,
                tol=TOL_LIMIT, hint="β is the angle inside the triangle, in radians"),
    ],
    picture=pictures.points_2d(_elbow_picture, title="root → elbow → hand with your β "
                               "(grey: reference)"),
)
def elbow_angle(fn):
    """Check ``fn(l1, l2, d) -> beta``: the elbow's interior angle of a two-bone limb.

    ``l1``, ``l2`` are the bone lengths and ``d`` the root–target distance
    (floats). Return the interior angle ``beta`` (radians, ``0 ≤ beta ≤ π``;
    π is a straight arm) that puts the hand at distance ``d`` — or, out of
    reach, as near to it as the limb gets. Judged by the hand's distance, not by
    the angle.
    """


# -- pole_elbow (lesson 10, stretch) ---------------------------------------------------

def pole_elbow_reference(root, target, pole, l1, l2):
    """The elbow of a two-bone limb in the plane of ``pole``, on its side (``ik.two_bone``)."""
    root, target = np.asarray(root, dtype=float), np.asarray(target, dtype=float)
    u = (target - root) / np.linalg.norm(target - root)
    x = np.eye(3)[np.argmin(np.abs(u))]
    mid = root + l1 * x
    r = ik.two_bone(root, target, pole, mid=mid, end=mid + l2 * x)
    return r.mid


def _pole_frame(case):
    root, target, pole = (np.asarray(a, dtype=float) for a in case.args[:3])
    u = (target - root) / np.linalg.norm(target - root)
    s = (pole - root) - ((pole - root) @ u) * u
    s /= np.linalg.norm(s)
    return root, target, u, s, np.cross(u, s)


@metrics.with_unit("")
def _bone_length_error(out, ref, case):
    root, target = case.args[0], case.args[1]
    l1, l2 = case.args[3], case.args[4]
    return max(abs(np.linalg.norm(out - root) - l1), abs(np.linalg.norm(target - out) - l2))


@metrics.with_unit("")
def _off_plane(out, ref, case):
    root, _, _, _, n = _pole_frame(case)
    return abs((out - root) @ n)


@metrics.with_unit("")
def _wrong_side(out, ref, case):
    """Distance from the elbow the pole asks for (its mirror image is 2 h away)."""
    return float(np.linalg.norm(out - ref))


def _pole_cases(kind):
    def gen(rng):
        out = []
        for _ in range(6):
            root = rng.normal(size=3)
            l1, l2 = (float(x) for x in rng.uniform(0.5, 1.5, 2))
            d = abs(l1 - l2) + rng.uniform(0.1, 0.9) * (l1 + l2 - abs(l1 - l2))
            u = rng.normal(size=3)
            u /= np.linalg.norm(u)
            target = root + d * u
            side = rng.normal(size=3)
            side -= (side @ u) * u
            side /= np.linalg.norm(side)
            if kind == "plain":
                pole = root + 0.5 * d * u + rng.uniform(0.5, 2.0) * side
                label = f"pole beside the limb: l1={l1:.2f}, l2={l2:.2f}, d={d:.2f}"
            else:
                pole = root + rng.uniform(2.0, 4.0) * d * u + rng.uniform(0.3, 1.0) * side
                label = f"pole far beyond the target: l1={l1:.2f}, l2={l2:.2f}, d={d:.2f}"
            out.append(Case((root, target, pole, l1, l2), label))
        return out
    return gen


def _pole_picture(rec):
    root, target, u, s, _ = _pole_frame(rec.case)

    def xy(p):
        return np.array([(p - root) @ u, (p - root) @ s])
    ref = np.stack([xy(root), xy(rec.ref), xy(target)])
    out = np.stack([xy(root), xy(rec.out), xy(target)])
    return ref, out


_POLE_CASES = [_pole_cases("plain"), _pole_cases("beyond")]


@checker(
    reference=pole_elbow_reference,
    forbid=("animlib.ik.two_bone", "animlib.ik.arm7"),
    subtests=[
        SubTest("bone lengths |elbow − root| = l1, |target − elbow| = l2", _POLE_CASES[0],
                _bone_length_error, tol=TOL,
                hint="along the root→target line a = (l1² + d² − l2²) / (2d); off it "
                     "h = √(l1² − a²)"),
        SubTest("in the plane of root, target and pole", _POLE_CASES[1], _off_plane, tol=TOL,
                hint="take the pole relative to the root and remove its part along the line"),
        SubTest("on the pole's side (not the mirror elbow)", _POLE_CASES[0], _wrong_side,
                tol=TOL, hint="the elbow is a u + h s with s pointing towards the pole"),
        SubTest("pole far beyond the target", _POLE_CASES[1], _wrong_side, tol=TOL,
                hint="project the pole onto the plane perpendicular to the root→target line"),
    ],
    picture=pictures.points_2d(_pole_picture, title="root → elbow → target, in the "
                               "pole's plane (grey: reference)"),
)
def pole_elbow(fn):
    """Check ``fn(root, target, pole, l1, l2) -> elbow``: the elbow a pole vector chooses.

    ``root``, ``target``, ``pole`` are points of shape ``(3,)``; ``l1``, ``l2``
    the bone lengths, the target within reach. Return the elbow position
    ``(3,)``: at ``l1`` from the root and ``l2`` from the target, in the plane of
    root, target and pole, on the pole's side of the root→target line.
    """
