"""The IK checkers of lessons 10–11 reject plausible wrong answers and accept right ones.

Each wrong answer is a slip a student might make; the checker must mark it failed under
the sub-test that names the slip. Each checker also passes two right answers written
differently (many IK answers are right: the verdict is on the effector and the limits).
"""
from __future__ import annotations

import numpy as np
import pytest

from animlib import check, ik


def _failed(result, subtest):
    assert result.status == "failed", (result.status, str(result))
    names = {s.name for s in result.subtests if not s.passed}
    assert any(subtest in n for n in names), (subtest, names)


def _passed(result):
    assert result.status == "passed", str(result)


# -- elbow_angle -------------------------------------------------------------------------

def _cos(l1, l2, d):
    return (l1 * l1 + l2 * l2 - d * d) / (2 * l1 * l2)


def elbow_right(l1, l2, d):
    return np.arccos(np.clip(_cos(l1, l2, d), -1.0, 1.0))


def elbow_right_atan2(l1, l2, d):
    c = min(max(_cos(l1, l2, d), -1.0), 1.0)
    return np.arctan2(np.sqrt(1.0 - c * c), c)


ELBOW_WRONG = {
    "exterior angle": (lambda l1, l2, d: np.pi - elbow_right(l1, l2, d),
                       "reachable: the hand at distance d"),
    "sign slip in the law of cosines": (
        lambda l1, l2, d: np.arccos(np.clip((d * d - l1 * l1 - l2 * l2) / (2 * l1 * l2), -1, 1)),
        "reachable: the hand at distance d"),
    "no clip": (lambda l1, l2, d: np.arccos(_cos(l1, l2, d)), "out of reach"),
    "clipped at one end only": (lambda l1, l2, d: np.arccos(min(_cos(l1, l2, d), 1.0)),
                                "out of reach"),
    "degrees": (lambda l1, l2, d: np.degrees(elbow_right(l1, l2, d)), "interior angle"),
    "root angle instead of the elbow's": (
        lambda l1, l2, d: np.arccos(np.clip((l1 * l1 + d * d - l2 * l2) / (2 * l1 * max(d, 1e-9)),
                                            -1, 1)), "reachable: the hand at distance d"),
    "linear in d": (lambda l1, l2, d: np.pi * min(d / (l1 + l2), 1.0),
                    "reachable: the hand at distance d"),
}


@pytest.mark.parametrize("fn", [elbow_right, elbow_right_atan2])
def test_elbow_angle_right(fn):
    _passed(check.elbow_angle(fn))


@pytest.mark.parametrize("name", ELBOW_WRONG)
def test_elbow_angle_wrong(name):
    fn, subtest = ELBOW_WRONG[name]
    _failed(check.elbow_angle(fn), subtest)


# -- pole_elbow --------------------------------------------------------------------------

def _pole_parts(root, target, pole, l1, l2, project=True, relative=True):
    line = target - root
    d = np.linalg.norm(line)
    u = line / d
    p = pole - root if relative else pole
    s = p - (p @ u) * u if project else p
    s = s / np.linalg.norm(s)
    a = (l1 * l1 + d * d - l2 * l2) / (2 * d)
    return u, s, a, np.sqrt(max(l1 * l1 - a * a, 0.0))


def pole_right(root, target, pole, l1, l2):
    u, s, a, h = _pole_parts(root, target, pole, l1, l2)
    return root + a * u + h * s


def pole_right_cross(root, target, pole, l1, l2):
    line = target - root
    d = np.linalg.norm(line)
    n = np.cross(line, pole - root)
    side = np.cross(n, line)                        # in the plane, towards the pole
    side /= np.linalg.norm(side)
    cos_a = (l1 ** 2 + d ** 2 - l2 ** 2) / (2 * l1 * d)
    alpha = np.arccos(np.clip(cos_a, -1, 1))
    return root + l1 * (np.cos(alpha) * line / d + np.sin(alpha) * side)


def _pole_wrong(**kw):
    def fn(root, target, pole, l1, l2):
        u, s, a, h = _pole_parts(root, target, pole, l1, l2, kw.get("project", True),
                                 kw.get("relative", True))
        if kw.get("half"):
            a = np.linalg.norm(target - root) / 2
            h = np.sqrt(max(l1 * l1 - a * a, 0.0))
        if kw.get("swap"):
            h = np.sqrt(max(l2 * l2 - a * a, 0.0))
        sign = -1.0 if kw.get("mirror") else 1.0
        return root + a * u + sign * h * s
    return fn


POLE_WRONG = {
    "mirror elbow": (_pole_wrong(mirror=True), "on the pole's side"),
    "pole not projected": (_pole_wrong(project=False), "bone lengths"),
    "pole as a direction from the origin": (_pole_wrong(relative=False), "in the plane"),
    "midpoint shortcut (right when l1 = l2)": (_pole_wrong(half=True), "bone lengths"),
    "l2 in the height": (_pole_wrong(swap=True), "bone lengths"),
}


@pytest.mark.parametrize("fn", [pole_right, pole_right_cross])
def test_pole_elbow_right(fn):
    _passed(check.pole_elbow(fn))


@pytest.mark.parametrize("name", POLE_WRONG)
def test_pole_elbow_wrong(name):
    fn, subtest = POLE_WRONG[name]
    _failed(check.pole_elbow(fn), subtest)


def test_pole_reference_matches_the_construction():
    rng = np.random.default_rng(3)
    for _ in range(20):
        root, u = rng.normal(size=3), rng.normal(size=3)
        u /= np.linalg.norm(u)
        target, pole = root + 1.2 * u, rng.normal(size=3) * 3
        assert np.allclose(check.ik_analytic.pole_elbow_reference(root, target, pole, 1.0, 0.8),
                           pole_right(root, target, pole, 1.0, 0.8), atol=1e-9)


# -- dls_step ----------------------------------------------------------------------------

def dls_right(J, e, lam):
    return J.T @ np.linalg.solve(J @ J.T + lam ** 2 * np.eye(3), e)


def dls_right_normal_equations(J, e, lam):
    return np.linalg.solve(J.T @ J + lam ** 2 * np.eye(J.shape[1]), J.T @ e)


def dls_right_svd(J, e, lam):
    U, s, Vt = np.linalg.svd(J, full_matrices=False)
    return Vt.T @ (s / (s * s + lam * lam) * (U.T @ e))


DLS_WRONG = {
    "λ instead of λ²": (lambda J, e, lam: J.T @ np.linalg.solve(J @ J.T + lam * np.eye(3), e),
                        "λ² I, not λ I"),
    "no damping (pseudo-inverse)": (lambda J, e, lam: np.linalg.pinv(J) @ e, "singular pose"),
    "Jacobian transpose": (lambda J, e, lam: J.T @ e, "the damped least-squares step"),
    "wrong sign": (lambda J, e, lam: -dls_right(J, e, lam), "the damped least-squares step"),
    "λ² added to every entry": (lambda J, e, lam: J.T @ np.linalg.solve(J @ J.T + lam ** 2, e),
                                "the damped least-squares step"),
    "damping outside the inverse": (
        lambda J, e, lam: J.T @ np.linalg.pinv(J @ J.T) @ e / (1 + lam ** 2), "λ² I, not λ I"),
}


@pytest.mark.parametrize("fn", [dls_right, dls_right_normal_equations, dls_right_svd])
def test_dls_step_right(fn):
    _passed(check.dls_step(fn))


@pytest.mark.parametrize("name", DLS_WRONG)
def test_dls_step_wrong(name):
    fn, subtest = DLS_WRONG[name]
    _failed(check.dls_step(fn), subtest)


# -- ccd_chain ---------------------------------------------------------------------------

def _make_ccd(order="back", project=True, clamp="after", sign=1.0, stale=False, degrees=False):
    def solve(chain, target, sweeps=100):
        theta = chain.zero()
        for _ in range(sweeps):
            f = chain.forward(theta)
            if np.linalg.norm(f["effector"] - target) < 1e-7:
                break
            ks = reversed(range(chain.n_dofs)) if order == "back" else range(chain.n_dofs)
            for k in ks:
                if not stale:
                    f = chain.forward(theta)
                a, p = f["axes"][k], f["pivots"][k]
                u, w = f["effector"] - p, target - p
                if project:
                    u, w = u - (u @ a) * a, w - (w @ a) * a
                turn = sign * np.arctan2(a @ np.cross(u, w), u @ w)
                if degrees:
                    turn = np.degrees(turn)
                lo, hi = chain.lower[k], chain.upper[k]
                if clamp == "after":
                    theta[k] = np.clip(theta[k] + turn, lo, hi)
                elif clamp == "turn":
                    theta[k] = theta[k] + np.clip(turn, lo, hi)
                elif clamp == "before":
                    theta[k] = np.clip(theta[k], lo, hi) + turn
                else:
                    theta[k] = theta[k] + turn
        return theta
    return solve


def ccd_right_library_step(chain, target, sweeps=150):
    theta = chain.zero()
    for _ in range(sweeps):
        for k in range(chain.n_dofs - 1, -1, -1):
            f = chain.forward(theta)
            turn = ik.ccd_step(f["pivots"][k], f["axes"][k], f["effector"], target)
            theta[k] = min(max(theta[k] + turn, chain.lower[k]), chain.upper[k])
    return theta


CCD_WRONG = {
    "no clamp": (_make_ccd(clamp=None), "stays within the limits"),
    "clamping the turn, not the angle": (_make_ccd(clamp="turn"), "stays within the limits"),
    "clamping before the turn": (_make_ccd(clamp="before"), "stays within the limits"),
    "not projected onto the plane ⟂ axis": (_make_ccd(project=False), "after 2 sweeps"),
    "wrong sign of the turn": (_make_ccd(sign=-1.0), "free 3D chain"),
    "degrees": (_make_ccd(degrees=True), "free 3D chain"),
    "effector not recomputed within a sweep": (_make_ccd(stale=True), "free 3D chain"),
}


@pytest.mark.parametrize("fn", [_make_ccd(), ccd_right_library_step])
def test_ccd_chain_right(fn):
    _passed(check.ccd_chain(fn))


@pytest.mark.parametrize("name", CCD_WRONG)
def test_ccd_chain_wrong(name):
    fn, subtest = CCD_WRONG[name]
    _failed(check.ccd_chain(fn), subtest)


@pytest.mark.parametrize("name", ["elbow_angle", "pole_elbow", "dls_step", "ccd_chain"])
def test_not_attempted_and_picture(name):
    def stub(*args, **kwargs):
        raise NotImplementedError
    assert getattr(check, name)(stub).status == "not attempted"
    right = {"elbow_angle": elbow_right, "pole_elbow": pole_right, "dls_step": dls_right,
             "ccd_chain": _make_ccd()}[name]
    assert getattr(check, name)(right).figure is not None
