"""Checkers for the numerical-IK exercises of lesson 11: one DLS step, CCD on a 3D chain.

Judged, as in :mod:`animlib.check.ik`, by what the answer does — the DLS objective against its
minimum, the effector's distance and the joint limits — never by comparing angles.
"""
from __future__ import annotations

import numpy as np

from animlib import ik

from . import metrics, pictures
from ._core import Case, SubTest, checker
from .ik import TOL_LIMIT, _vec

__all__ = ["ccd_chain", "dls_step"]


# -- dls_step (lesson 11, core) --------------------------------------------------------

def dls_step_reference(J, error, lam):
    """The damped least-squares step ``Jᵀ (J Jᵀ + λ² I)⁻¹ e``."""
    J = np.asarray(J, dtype=float)
    return J.T @ np.linalg.solve(J @ J.T + lam * lam * np.eye(J.shape[0]), error)


@metrics.with_unit("")
def _dls_excess(out, ref, case):
    """How much the student's step raises ‖J Δ − e‖² + λ² ‖Δ‖² above its minimum, per ‖e‖²."""
    J, e, lam = case.args

    def f(x):
        return np.sum((J @ x - e) ** 2) + lam * lam * np.sum(x * x)
    return max(f(out) - f(ref), 0.0) / max(float(e @ e), 1e-300)


def _dls_chain(rng, bent):
    axes = [(0.0, 0.0, 1.0), (0.0, 1.0, 0.0)] * 3
    chain = ik.Chain(np.array([[0.0, 0, 0]] + [[0.5, 0, 0]] * 6),
                     [ik.Hinge(a) for a in axes] + [ik.Fixed()])
    theta = rng.uniform(-bent, bent, chain.n_dofs)
    f = chain.forward(theta)
    J = np.cross(f["axes"], f["effector"] - f["pivots"]).T
    return J


def _dls_cases(kind):
    def gen(rng):
        out = []
        for _ in range(5):
            if kind == "general":
                J, lam = _dls_chain(rng, 1.2), float(rng.uniform(0.05, 0.5))
                label = f"bent 3D chain (J is 3 × 6), λ = {lam:.2f}"
            elif kind == "strong":
                J, lam = _dls_chain(rng, 1.2), float(rng.uniform(1.5, 3.0))
                label = f"strong damping, λ = {lam:.2f}"
            else:
                J, lam = _dls_chain(rng, 1e-3), float(rng.uniform(0.05, 0.2))
                label = f"nearly straight arm (J almost singular), λ = {lam:.2f}"
            e = rng.normal(size=3) * 0.3
            out.append(Case((J, e, lam), label))
        return out
    return gen


def _dls_series(rec):
    return np.arange(len(rec.ref)), rec.ref, rec.out


@checker(
    reference=dls_step_reference,
    forbid=("animlib.ik.dls",),
    subtests=[
        SubTest("the damped least-squares step", _dls_cases("general"), _dls_excess,
                tol=1e-9, hint="Δθ = Jᵀ (J Jᵀ + λ² I)⁻¹ e: the minimiser of "
                                "‖J Δθ − e‖² + λ² ‖Δθ‖²"),
        SubTest("strong damping: λ² I, not λ I", _dls_cases("strong"), _dls_excess,
                tol=1e-9, hint="the penalty is λ² ‖Δθ‖², so λ² goes on the diagonal"),
        SubTest("near a singular pose the step stays bounded", _dls_cases("singular"),
                _dls_excess, tol=1e-9,
                hint="without λ (a plain pseudo-inverse) the step explodes at a straight arm"),
    ],
    picture=pictures.series(_dls_series, xlabel="DOF", ylabel="Δθ [rad]"),
)
def dls_step(fn):
    """Check ``fn(J, error, lam) -> dtheta``: one damped least-squares (Jacobian) step.

    ``J`` is the Jacobian ``(3, n)`` (column k: how the effector moves per
    radian of DOF k), ``error`` the vector target − effector ``(3,)``, ``lam``
    the damping λ (float). Return ``dtheta`` of shape ``(n,)`` minimising
    ``‖J dtheta − error‖² + λ² ‖dtheta‖²``. Judged by that objective, against
    its minimum.
    """


# -- ccd_chain (lesson 11, stretch) ----------------------------------------------------

def _ccd_subject(kind, rng):
    n = 4
    offsets = np.array([[0.0, 0, 0]] + [[float(x), 0, 0] for x in rng.uniform(0.4, 0.9, n)])
    if kind == "free":
        return ik.Chain(offsets)                         # ball joints, no limits
    lim = float(rng.uniform(0.5, 0.9))
    joints = [ik.Ball((-lim, -lim, -lim), (lim, lim, lim)),
              ik.Hinge((0.0, 0.0, 1.0), 0.0, 2.0),
              ik.Ball((-lim, -lim, -lim), (lim, lim, lim)),
              ik.Hinge((0.0, 1.0, 0.0), -1.0, 1.0), ik.Fixed()]
    return ik.Chain(offsets, joints)


_FEW = 2      # sweeps of the sub-test that compares the path, not only the end


def ccd_chain_reference(chain, target, sweeps=200):
    """Textbook CCD with limits (``ik.ccd``, no pattern move): the DOF angles."""
    return ik.ccd(chain, target, accelerate=False, max_iter=sweeps, tol=1e-9).angles


def _chain_error(chain, theta, target):
    return float(np.linalg.norm(chain.forward(np.asarray(theta, dtype=float))["effector"]
                                - target))


@metrics.with_unit("")
def _ccd_chain_error(out, ref, case):
    chain, target = case.args
    floor = 1e-5 if case.kwargs["sweeps"] > _FEW else 0.0     # a converged solve is a solve
    return max(_chain_error(chain, out, target) - max(_chain_error(chain, ref, target), floor),
               0.0)


@metrics.with_unit("rad")
def _chain_limit_error(out, ref, case):
    return float(np.max(ik.limit_violation(case.args[0], out)))


def _ccd_chain_cases(kind):
    def gen(rng):
        out = []
        while len(out) < 4:
            chain = _ccd_subject("limited" if kind in ("limited", "far") else "free", rng)
            if kind == "far":
                u = rng.normal(size=3)
                target = 1.3 * chain.reach * u / np.linalg.norm(u)
                label = "limited 3D chain, target out of reach"
            else:
                lo = np.where(np.isfinite(chain.lower), chain.lower, -np.pi)
                hi = np.where(np.isfinite(chain.upper), chain.upper, np.pi)
                if kind == "few":       # angles far from ±π: clamping or wrapping agree
                    lo, hi = np.full_like(lo, -1.0), np.full_like(hi, 1.0)
                target = chain.forward(rng.uniform(lo, hi))["effector"]
                label = {"free": "free 3D chain (ball joints)",
                         "few": f"free 3D chain after {_FEW} sweeps",
                         "limited": "limited 3D chain (balls and hinges), reachable target"}[kind]
                quick = ik.ccd(chain, target, accelerate=False, max_iter=40, tol=1e-7)
                if kind == "limited" and quick.error > 1e-6:
                    continue       # textbook CCD creeps or stalls here: not a fair case
            label += f", target {_vec(target)}"
            sweeps = {"few": _FEW, "far": 30}.get(kind, 100)
            out.append(Case((chain, target), label, {"sweeps": sweeps}))
        return out
    return gen


def _ccd_chain_picture(rec):
    chain, target = rec.case.args
    ref = ik.chain_positions(chain, rec.ref)[:, :2]
    out = ik.chain_positions(chain, rec.out)[:, :2]
    return np.vstack([ref, target[:2]]), np.vstack([out, target[:2]])


@checker(
    reference=ccd_chain_reference,
    forbid=("animlib.ik.ccd", "animlib.ik.dls", "animlib.ik.fabrik"),
    subtests=[
        SubTest("free 3D chain: reaches the target", _ccd_chain_cases("free"),
                _ccd_chain_error, tol=1e-4,
                hint="sweep the DOFs from the effector to the root; after each step the "
                     "effector has moved: recompute it"),
        SubTest(f"after {_FEW} sweeps: as close as textbook CCD", _ccd_chain_cases("few"),
                _ccd_chain_error, tol=1e-6,
                hint="each DOF turns about its own world axis: project u and w onto the plane "
                     "perpendicular to it, then take the signed angle between them"),
        SubTest("limited chain: stays within the limits", _ccd_chain_cases("far"),
                _chain_limit_error, tol=TOL_LIMIT,
                hint="clamp angle + turn into [lower, upper] — after the turn, not before"),
        SubTest("limited chain: reaches what the limits allow", _ccd_chain_cases("limited"),
                _ccd_chain_error, tol=1e-4,
                hint="each DOF turns about its own world axis: project onto the plane "
                     "perpendicular to it"),
        SubTest("out of reach: as close as CCD gets", _ccd_chain_cases("far"),
                _ccd_chain_error, tol=1e-3, hint="keep sweeping: the arm stretches towards "
                                                 "the target within its limits"),
    ],
    picture=pictures.points_2d(_ccd_chain_picture, title="chain seen from +z, target last "
                               "(grey: textbook CCD)"),
    time_limit=10.0,
)
def ccd_chain(fn):
    """Check ``fn(chain, target) -> theta``: a CCD solver with joint limits on a 3D chain.

    ``chain`` is an :class:`animlib.ik.Chain` (ball joints and hinges, with
    ranges ``chain.lower``/``chain.upper`` per DOF), ``target`` a point
    ``(3,)``. Return the DOF angles ``(chain.n_dofs,)``. Judged by the
    effector's distance to the target (against textbook CCD's on the same case)
    and by the limits — not by the angles.
    """
