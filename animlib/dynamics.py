"""Forward dynamics of a joint chain under gravity (the lecture's "dopředná dynamika").

Instead of keys or capture, the joint angles come out of physics: a chain of
rigid links hanging from a fixed pivot (an *n*-link pendulum) falls and swings
under gravity. The simulation uses **reduced coordinates** — one angle per
joint, exactly the local rotations a skeleton stores — so bone lengths are kept
by construction, and :meth:`ChainMotion.pose` turns the result into a
:class:`~animlib.skeleton.Pose` for forward kinematics.

Model
-----
Links ``i = 1..n`` of length ``l_i`` in the vertical x–y plane (y up), massless
rods with a point mass ``m_i`` at the far end of each. ``φ_i`` is the absolute
angle of link *i* from straight down (counter-clockwise about +z). With
``μ_ij = Σ_{k ≥ max(i, j)} m_k`` the Euler–Lagrange equations are (e.g.
Goldstein, *Classical Mechanics*, the multiple pendulum)::

    Σ_j μ_ij l_i l_j [cos(φ_i − φ_j) φ̈_j + sin(φ_i − φ_j) φ̇_j²] + g l_i sin φ_i Σ_{k≥i} m_k
        = −c φ̇_i            (optional viscous damping c at each joint's angle)

i.e. ``M(φ) φ̈ = f(φ, φ̇)``, solved per step with a batched linear solve and
integrated with classical fourth-order Runge–Kutta at a fixed step. Without
damping the total energy is conserved by the equations; RK4's drift at the
default step is far below 0.1 % over several seconds (tested). The loop runs
over time steps only; every step is vectorised over links and over a batch of
chains (leading axes of the initial angles).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from animlib import quaternion as quat
from animlib._validate import as_float_array
from animlib.skeleton import Pose, Skeleton

__all__ = ["simulate_chain", "ChainMotion", "chain_skeleton", "chain_energy", "pendulum_positions"]

GRAVITY = 9.81


def pendulum_positions(phi, lengths) -> np.ndarray:
    """Joint positions of the pendulum chain, pivot first, from its absolute link angles.

    Parameters
    ----------
    phi : array_like, shape (..., n)
        Absolute link angles from straight down (rad), as :func:`simulate_chain`
        records them.
    lengths : array_like, shape (n,)
        Link lengths (m).

    Returns
    -------
    ndarray, shape (..., n + 1, 3)
        Pivot (the origin) and the end of every link, in the x–y plane.

    See Also
    --------
    chain_energy, ChainMotion.positions, animlib.ik.chain_positions
    """
    phi = np.asarray(phi, dtype=float)
    l = np.asarray(lengths, dtype=float)
    x = np.cumsum(l * np.sin(phi), axis=-1)
    y = -np.cumsum(l * np.cos(phi), axis=-1)
    p = np.zeros(phi.shape[:-1] + (phi.shape[-1] + 1, 3))
    p[..., 1:, 0] = x
    p[..., 1:, 1] = y
    return p


def chain_energy(phi, dphi, lengths, masses, *, g: float = GRAVITY) -> np.ndarray:
    """Kinetic plus potential energy (J) of the pendulum chain's state.

    Parameters
    ----------
    phi, dphi : array_like, shape (..., n)
        Absolute link angles (rad) and angular velocities (rad/s).
    lengths, masses : array_like, shape (n,)
        Link lengths (m) and the point masses at their ends (kg).
    g : float, keyword-only
        Gravity (m/s²) along −y.

    Returns
    -------
    ndarray, shape (...)
        Total energy; the potential is 0 at the pivot's height.

    See Also
    --------
    pendulum_positions, ChainMotion.energy
    """
    phi, dphi = np.asarray(phi, float), np.asarray(dphi, float)
    l, m = np.asarray(lengths, float), np.asarray(masses, float)
    vx = np.cumsum(l * np.cos(phi) * dphi, axis=-1)
    vy = np.cumsum(l * np.sin(phi) * dphi, axis=-1)
    y = -np.cumsum(l * np.cos(phi), axis=-1)
    return np.sum(m * (0.5 * (vx**2 + vy**2) + g * y), axis=-1)


def _accel(phi, dphi, l, mu, msum, g, damping):
    d = phi[..., :, None] - phi[..., None, :]
    ll = l[:, None] * l[None, :]
    M = mu * ll * np.cos(d)
    rhs = -np.sum(mu * ll * np.sin(d) * dphi[..., None, :] ** 2, axis=-1) \
        - g * l * np.sin(phi) * msum - damping * dphi
    return np.linalg.solve(M, rhs[..., None])[..., 0]


@dataclass
class ChainMotion:
    """The result of :func:`simulate_chain`.

    Attributes
    ----------
    times : ndarray (F,)
    angles : ndarray (F, ..., n)
        Absolute link angles from straight down (rad).
    velocities : ndarray (F, ..., n)
    lengths, masses : ndarray (n,)
    g : float
    """

    times: np.ndarray
    angles: np.ndarray
    velocities: np.ndarray
    lengths: np.ndarray
    masses: np.ndarray
    g: float

    def positions(self) -> np.ndarray:
        """Joint positions ``(F, ..., n + 1, 3)`` in metres (pivot at the origin).

        Returns
        -------
        ndarray, shape (F, ..., n + 1, 3)

        See Also
        --------
        pendulum_positions
        """
        return pendulum_positions(self.angles, self.lengths)

    def energy(self) -> np.ndarray:
        """Total energy per frame, ``(F, ...)``.

        Returns
        -------
        ndarray, shape (F, ...)

        See Also
        --------
        chain_energy
        """
        return chain_energy(self.angles, self.velocities, self.lengths, self.masses, g=self.g)

    def local_angles(self) -> np.ndarray:
        """Relative joint angles about +z for :func:`chain_skeleton` (links along +x in the bind).

        Joint ``k`` (``k = 0..n−1``) turns link ``k + 1`` relative to link ``k``;
        the bind direction +x is ``φ = π/2`` from straight down.

        Returns
        -------
        ndarray, shape (F, ..., n)
            Radians about +z.

        See Also
        --------
        pose
        """
        alpha = self.angles - np.pi / 2
        rel = np.diff(alpha, axis=-1, prepend=0.0)
        return rel

    def pose(self) -> Pose:
        """The motion as poses of :func:`chain_skeleton` (frames ``(F, ...)``, ``n + 1`` joints).

        Returns
        -------
        Pose
            Frames ``(F, ...)``, ``n + 1`` joints of :func:`chain_skeleton`.

        See Also
        --------
        chain_skeleton, animlib.skeleton.forward_kinematics
        """
        rel = self.local_angles()
        n = rel.shape[-1]
        ang = np.concatenate([rel, np.zeros(rel.shape[:-1] + (1,))], axis=-1)
        q = quat.from_axis_angle(np.broadcast_to([0.0, 0.0, 1.0], ang.shape + (3,)), ang)
        t = np.zeros(ang.shape + (3,))
        t[..., 1:, 0] = self.lengths
        return Pose(np.ones(ang.shape + (3,)), q, t) if n else Pose.identity(1)


def chain_skeleton(lengths) -> Skeleton:
    """A serial chain ``pivot, link1, …, linkn`` with links along +x (identity bind rotations).

    Parameters
    ----------
    lengths : array_like, shape (n,)
        Link lengths (m).

    Returns
    -------
    Skeleton
        ``n + 1`` joints; :meth:`ChainMotion.pose` gives its poses.

    See Also
    --------
    simulate_chain
    """
    lengths = as_float_array(lengths, "lengths")
    J = len(lengths) + 1
    t = np.zeros((J, 3))
    t[1:, 0] = lengths
    names = ["pivot"] + [f"link{k}" for k in range(1, J)]
    return Skeleton(names, np.arange(J) - 1, Pose(np.ones((J, 3)), quat.identity((J,)), t))


def simulate_chain(angles, lengths, masses=None, *, velocities=None, duration: float = 3.0,
                   dt: float = 1 / 480, fps: float = 60.0, g: float = GRAVITY,
                   damping: float = 0.0) -> ChainMotion:
    """Integrate an *n*-link pendulum chain under gravity.

    Parameters
    ----------
    angles : array_like, shape (..., n)
        Initial absolute link angles from straight down (rad); ``π/2`` is
        horizontal along +x. Leading axes simulate a batch of chains at once.
    lengths : array_like, shape (n,)
        Link lengths (m), positive.
    masses : array_like, shape (n,), optional
        Point masses (kg) at the link ends; default 1.
    velocities : array_like, shape (..., n), optional
        Initial angular velocities (rad/s); default 0.
    duration : float
        Simulated time (s).
    dt : float
        Integration step (s); frames are recorded every ``1 / fps`` seconds
        (``1/fps`` is rounded to a whole number of steps).
    g : float
        Gravity (m/s²), acting along −y.
    damping : float
        Viscous damping at each angle (N·m·s); 0 conserves energy.

    Returns
    -------
    ChainMotion
        Frames every ``1 / fps`` s: ``times (F,)``, ``angles`` and
        ``velocities`` ``(F, ..., n)``.

    See Also
    --------
    chain_skeleton, ChainMotion.pose

    Raises
    ------
    ValueError
        On non-positive lengths, masses, step or frame rate, mismatched shapes
        or non-finite input.
    """
    phi = as_float_array(angles, "angles", min_ndim=1)
    n = phi.shape[-1]
    l = as_float_array(lengths, "lengths", trailing=(n,))
    if l.ndim != 1:
        raise ValueError(f"lengths: expected shape ({n},), got {l.shape}")
    if np.any(l <= 0):
        raise ValueError(f"lengths: link [{int(np.flatnonzero(l <= 0)[0])}] is not positive")
    m = np.ones(n) if masses is None else as_float_array(masses, "masses", trailing=(n,))
    if np.any(m <= 0):
        raise ValueError(f"masses: mass [{int(np.flatnonzero(m <= 0)[0])}] is not positive")
    w = np.zeros_like(phi) if velocities is None else np.array(
        np.broadcast_to(as_float_array(velocities, "velocities"), phi.shape))
    for name, v in (("duration", duration), ("dt", dt), ("fps", fps)):
        if not np.isfinite(v) or v <= 0:
            raise ValueError(f"{name}: expected a positive number, got {v!r}")
    if not np.isfinite(damping) or damping < 0:
        raise ValueError(f"damping: expected a number >= 0, got {damping!r}")
    idx = np.arange(n)
    rev = np.cumsum(m[::-1])[::-1]           # Σ_{k >= i} m_k
    mu = rev[np.maximum(idx[:, None], idx[None, :])]
    steps_per_frame = max(1, int(round(1.0 / (fps * dt))))
    h = 1.0 / (fps * steps_per_frame)
    n_frames = int(np.floor(duration * fps + 1e-9)) + 1
    out_phi = np.empty((n_frames,) + phi.shape)
    out_w = np.empty((n_frames,) + phi.shape)
    out_phi[0], out_w[0] = phi, w

    def f(p, v):
        return v, _accel(p, v, l, mu, rev, g, damping)

    for fr in range(1, n_frames):  # time steps are sequential by nature
        with np.errstate(over="ignore", invalid="ignore"):  # divergence is reported below
            for _ in range(steps_per_frame):
                k1p, k1v = f(phi, w)
                k2p, k2v = f(phi + 0.5 * h * k1p, w + 0.5 * h * k1v)
                k3p, k3v = f(phi + 0.5 * h * k2p, w + 0.5 * h * k2v)
                k4p, k4v = f(phi + h * k3p, w + h * k3v)
                phi = phi + h / 6 * (k1p + 2 * k2p + 2 * k3p + k4p)
                w = w + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        if not (np.all(np.isfinite(phi)) and np.all(np.isfinite(w))):
            raise ValueError(f"dt: the integration diverged at t = {fr / fps:g} s; "
                             "use a smaller step")
        out_phi[fr], out_w[fr] = phi, w
    return ChainMotion(np.arange(n_frames) / fps, out_phi, out_w, l, m, float(g))
