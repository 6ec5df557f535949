"""Stall detection and deterministic restarts for the iterative solvers (CCD, DLS).

A local method can settle in a pose that is not a solution: on a folded chain (a
DOF at 0 with its neighbour at π) every one-angle turn or linearised step only
makes things worse, so more iterations do not help, another start does. The
solvers watch each solve's error: when, at the rate of the last :data:`WINDOW`
iterations, it would not reach the tolerance within :data:`HORIZON` more windows
(or did not drop at all), the solve *stalls* and restarts from the next of a
fixed sequence of start poses, keeping the best pose seen; the last restart
allowed resumes that best pose and runs to the iteration cap (a solve that was
only slow gets its time).

Random restarts on a detected local minimum are what TRAC-IK adds to KDL's Newton
iteration (P. Beeson, B. Ames, "TRAC-IK: An open-source library for improved
solving of generic inverse kinematics", IEEE-RAS Humanoids 2015). Here the starts
are not random but the additive recurrence ("R_d") low-discrepancy sequence
(M. Roberts, "The unreasonable effectiveness of quasirandom sequences", 2018):
deterministic, so a call is reproducible, and evenly spread over the box of joint
limits, so a few of them cover it.
"""
from __future__ import annotations

import functools
import math

import numpy as np

from ._kernels import _norm

#: Iterations over which a solve must make progress.
WINDOW = 6
#: A solve stalls when, at the rate of its last :data:`WINDOW` iterations, it would need
#: more than ``HORIZON * WINDOW`` further iterations to reach the tolerance.
HORIZON = 10.0
#: Default number of restarts per solve.
RESTARTS = 12


def _check_restarts(restarts):
    if not (isinstance(restarts, (int, np.integer)) and not isinstance(restarts, bool)
            and restarts >= 0):
        raise ValueError(f"restarts: expected a non-negative integer, got {restarts!r}")
    return int(restarts)


def slow(err, err_w, tol, horizon=HORIZON):
    """Whether a solve at error ``err`` that had ``err_w`` :data:`WINDOW` iterations ago
    is stalled: ``ln(err / tol) > horizon · ln(err_w / err)`` (no progress, or too little
    to reach ``tol`` within ``horizon`` more windows, default :data:`HORIZON`). Floats or
    arrays."""
    tol = max(tol, 1e-12)
    if isinstance(err, float):
        return err > tol and (err >= err_w or math.log(err / tol) > horizon * math.log(err_w / err))
    with np.errstate(divide="ignore", invalid="ignore"):
        return (err > tol) & ((err >= err_w) | (np.log(err / tol)
                                               > horizon * np.log(err_w / np.maximum(err, 1e-300))))


@functools.lru_cache(maxsize=64)
def _alpha(m):
    phi = 2.0
    for _ in range(80):                       # fixed point of φ = (1 + φ)^(1/(m+1))
        phi = (1.0 + phi) ** (1.0 / (m + 1))
    return phi ** -np.arange(1, m + 1)


def start_poses(lower, upper, k):
    """Restart poses number ``k`` (1, 2, …) inside the limits, shape (len(k), m) (or (m,)).

    Pose k is ``lower + frac(½ + k α) · width`` with ``α_j = φ_m^-(j+1)``, φ_m the
    positive root of ``x^(m+1) = x + 1`` (Roberts 2018), ``width`` the range (2π for a
    joint without a limit), clipped into ``[lower, upper]`` so the limits hold exactly.
    Computed on demand: any number of restarts costs no memory up front.
    """
    lo, hi = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    k = np.asarray(k, dtype=float)
    x = np.mod(0.5 + k[..., None] * _alpha(lo.shape[0]), 1.0)
    width = np.minimum(hi - lo, 2.0 * math.pi)
    return np.clip(lo + x * width, lo, hi)


def hopeless(chain, t, tol):
    """Targets farther from joint 0 than the chain's reach (+ tol): no start can reach them,
    so a stall there is not restarted (the stretched pose is the answer)."""
    return _norm(t - chain.offsets[0]) > chain.reach + tol
