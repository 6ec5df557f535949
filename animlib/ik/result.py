"""What the IK solvers return: one base dataclass and the two results built on it."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .chain import Chain

__all__ = ["BaseResult", "IKResult", "TwoBoneResult"]


@dataclass(kw_only=True)
class BaseResult:
    """The fields every IK result carries (all fields are keyword-only).

    Attributes
    ----------
    error : ndarray, shape (...)
        Final end-effector distance to the target (the subject's units).
    converged : ndarray of bool, shape (...)
        The target was reached within the solver's tolerance(s).
    iterations : ndarray of int, shape (...)
        Iterations (sweeps, steps, passes) used per solve; 0 for the analytic solvers.
    pose : Pose or None
        With a skeleton: the whole pose (with the pose's and the targets' leading
        shape) with the solved joints' rotations replaced; ``None`` otherwise.
    """

    error: np.ndarray
    converged: np.ndarray
    iterations: np.ndarray
    pose: object = None


@dataclass(kw_only=True)
class IKResult(BaseResult):
    """What :func:`ccd`, :func:`dls`, :func:`fabrik` and :func:`arm7` return.

    Attributes
    ----------
    angles : ndarray, shape (..., m)
        DOF angles of the chain (radians).
    positions : ndarray, shape (..., n + 1, 3)
        Joint origins and end effector: in the chain's base frame for a Chain, in
        the skeleton's model (or world, with ``root_transform``) frame for a skeleton.
    error, converged, iterations, pose
        As in :class:`BaseResult`; ``converged`` is ``error <= tol`` (and the
        rotation error within ``rot_tol`` where a target rotation was given).
    history : ndarray, shape (iterations + 1, ...)
        The end-effector error before each iteration (the convergence curve).
    chain : Chain
        The chain that was solved (cut out of the skeleton for a skeleton call).
    rotation_error : ndarray, shape (...), or None
        Final angle (radians) between effector and target rotation, where one was given.
    joints : ndarray of int, shape (n,), or None
        The skeleton joints of the chain (skeleton calls).
    swivel : ndarray, shape (...), or None
        The swivel angle φ (radians) :func:`arm7` used; ``None`` for the other solvers.
    restarts : ndarray of int, shape (...), or None
        :func:`ccd` and :func:`dls`: how many times each solve stalled and restarted
        from another start pose (0: the first attempt ended it); ``iterations``
        counts the iterations of all attempts. ``None`` for the other solvers.
    """

    angles: np.ndarray
    positions: np.ndarray
    history: np.ndarray
    chain: Chain
    rotation_error: np.ndarray = None
    joints: np.ndarray = None
    swivel: np.ndarray = None
    restarts: np.ndarray = None

    def __repr__(self) -> str:
        e = np.asarray(self.error)
        return (f"IKResult(solves={e.size}, converged={int(np.sum(self.converged))}/{e.size}, "
                f"max error={float(np.max(e)) if e.size else 0.0:.3g}, "
                f"max iterations={int(np.max(self.iterations)) if e.size else 0}"
                + ("" if self.restarts is None or not e.size
                   else f", restarts={int(np.sum(self.restarts))}") + ")")


@dataclass(kw_only=True)
class TwoBoneResult(BaseResult):
    """What :func:`two_bone` returns, for a batch of limbs.

    Attributes
    ----------
    root_rotation, mid_rotation : ndarray, shape (..., 3, 3)
        World-space *delta* rotations: the root joint's frame becomes
        ``root_rotation @ W_root`` and the mid joint's ``root_rotation @
        mid_rotation @ W_mid`` (``mid_rotation`` acts about the old mid position).
    mid, end : ndarray, shape (..., 3)
        New positions of the mid joint (elbow/knee) and of the end (wrist/ankle).
    reached : ndarray of bool, shape (...)
        ``|end − target| ≤ tol``.
    error, converged, iterations, pose
        As in :class:`BaseResult`: ``error`` is ``|end − target|``, ``converged``
        equals ``reached``, ``iterations`` is 0; ``pose`` is set by the skeleton form.
    """

    root_rotation: np.ndarray
    mid_rotation: np.ndarray
    mid: np.ndarray
    end: np.ndarray
    reached: np.ndarray
