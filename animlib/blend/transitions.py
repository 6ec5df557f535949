"""Transitions: cross-fade weight curves and the :class:`Transition` between two clips or trees.

A transition is synchronised (one shared phase), frozen (the source held) or
independent (both at their own speed).
"""
from __future__ import annotations

import numpy as np

from animlib._validate import as_float_array
from animlib.blend.poses import lerp_pose
from animlib.blend.trees import ClipNode, Node
from animlib.clip import Clip
from animlib.curves.easing import _smoothstep_impl
from animlib.skeleton import Pose

__all__ = ["crossfade_weight", "Transition", "CURVES"]

CURVES = ("linear", "smoothstep", "smootherstep")


def crossfade_weight(t, start: float, duration: float, *,
                     curve: str = "smoothstep") -> np.ndarray:
    """The target's weight during a cross-fade: 0 before ``start``, 1 after ``start + duration``.

    Curves of ``u = (t − start) / duration`` clipped to ``[0, 1]``:
    ``"linear"`` (u; C⁰ at the ends), ``"smoothstep"`` (3u² − 2u³; C¹: the weight
    starts and ends with zero slope), ``"smootherstep"`` (6u⁵ − 15u⁴ + 10u³; C²).

    Parameters
    ----------
    t : array_like, shape (...)
        Times (s).
    start, duration : float
        The cross-fade's start and length (s), ``duration > 0``.
    curve : {"linear", "smoothstep", "smootherstep"}, keyword-only

    Returns
    -------
    ndarray, shape (...)
        The target's weight in ``[0, 1]``.

    Raises
    ------
    ValueError
        On a non-positive or non-finite ``duration`` or an unknown curve.

    See Also
    --------
    Transition, animlib.curves.easing.smoothstep
    """
    t = as_float_array(t, "t")
    start, duration = float(start), float(duration)
    if not np.isfinite(start):
        raise ValueError(f"start: expected a finite time, got {start!r}")
    if not (np.isfinite(duration) and duration > 0):
        raise ValueError(f"duration: expected a positive time, got {duration!r}")
    if curve not in CURVES:
        raise ValueError(f"curve: {curve!r} is not one of {CURVES}")
    u = np.clip((t - start) / duration, 0.0, 1.0)
    if curve == "linear":
        return u
    if curve == "smoothstep":
        return _smoothstep_impl(u)
    return u ** 3 * (u * (6.0 * u - 15.0) + 10.0)


def _as_node(x, name) -> Node:
    if isinstance(x, Clip):
        return ClipNode(x)
    if not isinstance(x, Node):
        raise ValueError(f"{name}: expected a Clip or a Node, got {type(x).__name__}")
    return x


class Transition:
    """A cross-fade from ``source`` to ``target`` over ``[start, start + duration]``.

    Parameters
    ----------
    source, target : Clip or Node
    start, duration : float
        Seconds.
    curve : str
        Weight curve, see :func:`crossfade_weight`.
    mode : {"sync", "frozen", "independent"}
        ``"sync"``: both play at one shared phase whose speed is blended from
        their cycle lengths (feet stay in step; both must be phase aligned);
        ``"frozen"``: the source is held at its pose at ``start`` while the
        target plays from its beginning; ``"independent"``: the source keeps
        playing at its own speed and the target plays from its beginning at
        ``start``.
    params : mapping, optional
        Blend-tree parameters passed to both.
    base : Pose or Skeleton, optional
        For joints a clip does not animate.

    The pose is the source's exactly up to ``start`` and the target's exactly
    from ``start + duration``; it is continuous in between because the weight
    is.
    """

    MODES = ("sync", "frozen", "independent")

    def __init__(self, source, target, start: float, duration: float, *,
                 curve: str = "smoothstep", mode: str = "sync", params=None):
        self.source, self.target = _as_node(source, "source"), _as_node(target, "target")
        crossfade_weight(0.0, start, duration, curve=curve)  # validates
        if mode not in self.MODES:
            raise ValueError(f"mode: {mode!r} is not one of {self.MODES}")
        self.start, self.length, self.curve, self.mode = float(start), float(duration), curve, mode
        self.params = params

    def weight(self, t) -> np.ndarray:
        """The target's weight at times ``t``.

        Parameters
        ----------
        t : array_like, shape (...)
            Seconds.

        Returns
        -------
        ndarray, shape (...)
            :func:`crossfade_weight` of this transition.
        """
        return crossfade_weight(t, self.start, self.length, curve=self.curve)

    def phase(self, t) -> np.ndarray:
        """The shared phase of ``"sync"`` mode: ``∫ dt / D(t)``, D the blended cycle length.

        Before the transition it is ``t / D_source``; during it the cycle length
        blends with the weight (integrated exactly by a fine trapezoid table).

        Parameters
        ----------
        t : array_like, shape (...)
            Seconds.

        Returns
        -------
        ndarray, shape (...)
            Phase in ``[0, 1)``.
        """
        t = as_float_array(t, "t")
        ds = float(np.asarray(self.source.duration(self.params)).ravel()[0])
        dt = float(np.asarray(self.target.duration(self.params)).ravel()[0])
        grid = np.linspace(self.start, self.start + self.length, 257)
        rate = 1.0 / ((1 - self.weight(grid)) * ds + self.weight(grid) * dt)
        cum = np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(grid))])
        p0 = self.start / ds
        during = p0 + np.interp(t, grid, cum)
        after = p0 + cum[-1] + (t - self.start - self.length) / dt
        ph = np.where(t < self.start, t / ds, np.where(t > self.start + self.length, after, during))
        return np.mod(ph, 1.0)

    def sample(self, t) -> Pose:
        """The pose at times ``t`` (seconds), frame shape ``t.shape``.

        Parameters
        ----------
        t : array_like, shape (...)
            Seconds.

        Returns
        -------
        Pose
            Frame shape ``t.shape``.

        See Also
        --------
        weight, phase
        """
        t = as_float_array(t, "t")
        w = self.weight(t)
        P = self.params
        if self.mode == "sync":
            ph = self.phase(t)
            a, b = self.source.pose(ph, P, t), self.target.pose(ph, P, t - self.start)
        else:
            local = np.maximum(t - self.start, 0.0)
            if self.mode == "frozen":
                ts = np.where(t < self.start, t, self.start)
            else:
                ts = t
            a = self.source.evaluate(ts, P)
            b = self.target.evaluate(local, P)
        return lerp_pose(a, b, w)
