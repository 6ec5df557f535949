"""Inverse kinematics: analytic two-bone and 7-DOF arm, CCD, damped least squares, FABRIK.

The lecture's "Inverzní kinematika": a target position (and rotation) is given for
an *end effector* — a hand on a door handle — and IK finds the rotations of its
ancestors that reach it, minimising the end-effector error and the change from
the previous pose. A solution may not exist (the target is out of reach) or may
not be unique (elbow up / elbow down); short chains have analytic solutions
("Analytické řešení"), longer ones are solved numerically ("Numerické řešení",
cyclic coordinate descent: one angle per step), and every degree of freedom may
carry a range-of-motion limit ("Rozsah pohybu kloubů").

Two layers
----------
*Cores on plain arrays.* :func:`two_bone` takes the three joint positions of a
limb (any leading batch shape, 10⁵ solves in one call); a :class:`Chain` holds a
serial chain as offsets, rest rotations and a list of one-angle degrees of
freedom (:class:`Hinge`, :class:`Ball` = three hinges x, y, z) and :func:`ccd`,
:func:`dls`, :func:`fabrik` and :func:`arm7` solve it for a batch of targets.

*Skeletons.* Every solver also accepts an :class:`animlib.skeleton.Skeleton`
with a ``pose`` and an ``end`` joint (the chain is ``skeleton.chain(end, start)``)
and then returns the whole pose with the chain's local rotations replaced. The
DOF angles are measured from the *bind* rotations; the pose's rotations are first
expressed in them (Ball: intrinsic x-y-z angles; Hinge: the twist about its axis —
any other part of that joint's rotation is dropped) and clamped into the limits.
The chain's joints must have uniform scale and, in a pose with frame axes, the
same translations and scales in every frame (one chain solves all frames).

Conventions
-----------
- Quaternions ``(w, x, y, z)``, Hamilton product; matrices act on column
  vectors ``v' = M v``; radians; lengths in the skeleton's units.
- The local rotation of a chain joint is ``rest · R(a₁, θ₁) · R(a₂, θ₂) …`` —
  the rest rotation (a skeleton's bind rotation) followed by its DOF rotations,
  in order, about axes given in the joint's rest frame. Limits ``lower ≤ θ ≤ upper``
  are per DOF; a :class:`Ball` is intrinsic x-y-z angles.
- The end effector is the origin of the chain's last joint plus an optional
  ``end_offset`` in that joint's frame. Solvers work in the frame of the chain's
  parent joint, so any transform above the chain (including scale) is honoured.
- :func:`ccd` and :func:`dls` detect a stall (no progress over a few iterations:
  a folded chain is the typical trap) and restart from a fixed sequence of start
  poses spread over the limits; ``IKResult.restarts`` counts the restarts and
  ``iterations`` the iterations of all attempts. :func:`random_chain` makes chains
  no solver was tuned on (random axes, link directions and lengths).
- Every solver returns a result dataclass built on :class:`BaseResult`
  (``error``, ``converged``, ``iterations``, ``pose``): :class:`IKResult` with the
  angles, positions and error history, or :class:`TwoBoneResult`. An unreachable
  target gives the chain stretched towards it and ``converged=False``; never NaN.
- Options are keyword-only. Skeleton calls broadcast: the pose may carry frame
  axes (a sampled clip, ``(F, J, …)``) and the targets leading axes; all solves
  run in one call and ``.pose`` has the broadcast leading shape.

Files
-----
- ``chain.py`` — :class:`Hinge`, :class:`Ball`, :class:`Fixed`, :class:`Chain` (its
  forward kinematics), :func:`chain_positions`, :func:`limit_violation`,
  :func:`project_angle`, :func:`random_chain` (random geometry, a test subject);
- ``result.py`` — :class:`BaseResult`, :class:`IKResult`, :class:`TwoBoneResult`;
- ``two_bone.py`` — :func:`two_bone`; ``arm7.py`` — :func:`arm7`;
- ``ccd.py`` — :func:`ccd`, :func:`ccd_step`; ``dls.py`` — :func:`dls`;
  ``fabrik.py`` — :func:`fabrik`;
- ``_skeleton.py`` — the skeleton glue (a chain cut out of a pose, and back);
  ``_kernels.py`` — small IK-specific vector kernels; ``_restart.py`` — stall
  detection and the deterministic restart poses.

References
----------
- A. Aristidou, J. Lasenby, "FABRIK: A fast, iterative solver for the Inverse
  Kinematics problem", Graphical Models 73(5), 2011, doi:10.1016/j.gmod.2011.05.003.
- D. Tolani, A. Goswami, N. Badler, "Real-time inverse kinematics techniques for
  anthropomorphic limbs", Graphical Models 62(5), 2000, doi:10.1006/gmod.2000.0528.
- S. R. Buss, "Introduction to inverse kinematics with Jacobian transpose,
  pseudoinverse and damped least squares methods", 2004 (UCSD notes).
- C. Wampler, "Manipulator inverse kinematic solutions based on vector
  formulations and damped least-squares methods", IEEE SMC 16(1), 1986.
- L.-C. T. Wang, C. C. Chen, "A combined optimization method for solving the
  inverse kinematics problem of mechanical manipulators" (CCD), IEEE TRA 7(4), 1991.
- S. R. Buss, J.-S. Kim, "Selectively damped least squares for inverse kinematics",
  Journal of Graphics Tools 10(3), 2005.
- P. Baerlocher, R. Boulic, "An inverse kinematics architecture enforcing an
  arbitrary number of strict priority levels", The Visual Computer 20(6), 2004.
- P. Beeson, B. Ames, "TRAC-IK: An open-source library for improved solving of
  generic inverse kinematics", IEEE-RAS Humanoids 2015.
"""
from .arm7 import arm7
from .ccd import ccd, ccd_step
from .chain import (Ball, Chain, Fixed, Hinge, chain_positions, limit_violation, project_angle,
                    random_chain)
from .dls import dls
from .fabrik import fabrik
from .result import BaseResult, IKResult, TwoBoneResult
from .two_bone import two_bone

__all__ = [
    "Hinge",
    "Ball",
    "Fixed",
    "Chain",
    "BaseResult",
    "IKResult",
    "TwoBoneResult",
    "two_bone",
    "arm7",
    "ccd",
    "ccd_step",
    "dls",
    "fabrik",
    "chain_positions",
    "limit_violation",
    "project_angle",
    "random_chain",
]
