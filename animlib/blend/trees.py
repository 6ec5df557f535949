"""Blend trees: small nodes evaluated at a normalised time (phase).

:class:`Node` (the interface), :class:`ClipNode` (a clip leaf), :class:`Blend`
(N children with weights), :class:`Additive` (a difference clip on top of a
base) and :class:`Mask` (partial blend); the blend spaces are in
:mod:`animlib.blend.spaces`. Weights come from named parameters. A *phase* is
a normalised time in ``[0, 1)`` (time / cycle duration), the way blend trees
keep the feet of phase-aligned clips (walk, run, strafes) in step.

Reference: Unity Mecanim blend trees.
"""
from __future__ import annotations

from typing import Mapping

import numpy as np

from animlib._validate import as_float_array
from animlib.blend.additive import add
from animlib.blend.poses import _check_weights, blend_poses, masked, normalize_blend_weights
from animlib.clip import Clip
from animlib.skeleton import Pose

__all__ = ["Node", "ClipNode", "Blend", "Additive", "Mask"]


def _param(params: Mapping | None, name: str) -> np.ndarray:
    if params is None or name not in params:
        raise ValueError(f"params: missing blend parameter {name!r}")
    return as_float_array(params[name], f"params[{name!r}]")


class Node:
    """A blend-tree node: ``pose(phase, params, time)`` and ``duration(params)``.

    ``phase`` is the normalised time shared by all synchronised nodes, ``time``
    the absolute time in seconds (used by nodes with ``sync=False``);
    ``params`` maps parameter names to values (scalars, or arrays with one
    value per character: every node broadcasts over their shape).
    """

    sync = True

    def duration(self, params=None):
        """The cycle length of this node (s).

        Parameters
        ----------
        params : mapping, optional
            Blend parameters.

        Returns
        -------
        float or ndarray, shape (...)
            The cycle length in seconds (per character when the parameters are arrays).
        """
        raise NotImplementedError

    def pose(self, phase, params=None, time=None) -> Pose:
        """The pose at ``phase`` with ``params``.

        Parameters
        ----------
        phase : array_like, shape (...)
            Normalised time in ``[0, 1)``.
        params : mapping, optional
            Blend parameters.
        time : array_like, shape (...), optional
            Absolute time (s), for unsynchronised nodes.

        Returns
        -------
        Pose
            Frame shape ``phase.shape`` broadcast with the parameters'.

        See Also
        --------
        evaluate : by time in seconds.
        """
        raise NotImplementedError

    def evaluate(self, time, params=None) -> Pose:
        """The pose at ``time`` seconds with constant ``params``: phase = time / duration.

        Parameters
        ----------
        time : array_like, shape (...)
            Seconds.
        params : mapping, optional
            Blend parameters, constant over ``time``.

        Returns
        -------
        Pose
            Frame shape ``time.shape`` (broadcast with the parameters').

        See Also
        --------
        pose : by phase.
        """
        time = as_float_array(time, "time")
        d = as_float_array(self.duration(params), "duration")
        phase = np.mod(time / d, 1.0)
        return self.pose(phase, params, time)

    def weights(self, params=None) -> np.ndarray:
        """Child weights (for nodes with children).

        Parameters
        ----------
        params : mapping, optional

        Returns
        -------
        ndarray, shape (N, ...)
            One convex weight per child.
        """
        raise NotImplementedError


class ClipNode(Node):
    """A clip leaf: samples its clip at ``phase · duration`` (or at ``time`` if ``sync=False``).

    Parameters
    ----------
    clip : Clip
    base : Pose or Skeleton, optional
        For joints the clip does not animate; default the identity pose.
    sync : bool
        Follow the tree's phase (default) or play at its own speed from ``time``.
    """

    def __init__(self, clip: Clip, base=None, *, sync: bool = True):
        if not isinstance(clip, Clip):
            raise ValueError(f"clip: expected a Clip, got {type(clip).__name__}")
        if clip.duration <= 0:
            raise ValueError(f"clip: {clip.name!r} has zero duration")
        self.clip, self.base, self.sync = clip, base, bool(sync)

    def __repr__(self):
        return f"ClipNode({self.clip.name!r})"

    def duration(self, params=None):
        """The clip's duration.

        Parameters
        ----------
        params : mapping, optional
            Unused.

        Returns
        -------
        float
            The clip's duration (s).
        """
        return self.clip.duration

    def pose(self, phase, params=None, time=None) -> Pose:
        """The clip at ``phase`` (or at ``time`` when unsynchronised).

        Parameters
        ----------
        phase, params, time
            As :meth:`Node.pose`; ``time`` is required when ``sync=False``.

        Returns
        -------
        Pose
            The clip sampled at ``phase · duration`` (or at ``time``).
        """
        if not self.sync:
            if time is None:
                raise ValueError(f"time: the unsynchronised clip {self.clip.name!r} needs a time")
            t = np.mod(time, self.clip.duration) if self.clip.loop else time
            return self.clip.sample(t, self.base)
        return self.clip.sample_phase(phase, self.base)


def _children(children, name="children") -> list:
    children = list(children)
    if not children:
        raise ValueError(f"{name}: need at least one child node")
    for i, c in enumerate(children):
        if not isinstance(c, Node):
            raise ValueError(f"{name}[{i}]: expected a Node, got {type(c).__name__}")
    return children


class _Weighted(Node):
    """A node blending its children with weights from :meth:`weights`."""

    children: list

    def duration(self, params=None):
        """Weighted cycle length of the synchronised children (Mecanim's synchronisation)."""
        w = self.weights(params)                            # (N, ...)
        d = np.array([np.broadcast_to(c.duration(params), w.shape[1:]) if c.sync
                      else np.full(w.shape[1:], np.nan) for c in self.children])
        ws = np.where(np.isnan(d), 0.0, w)
        tot = ws.sum(0)
        out = np.where(tot > 0, (ws * np.nan_to_num(d)).sum(0) / np.where(tot > 0, tot, 1), 1.0)
        return out

    def pose(self, phase, params=None, time=None) -> Pose:
        w = self.weights(params)
        poses = [c.pose(phase, params, time) for c in self.children]
        return blend_poses(poses, w)


class Blend(_Weighted):
    """Blend of N children with weights from a parameter (or fixed).

    Parameters
    ----------
    children : sequence of Node
    weights : str or array_like (N,)
        The name of a parameter holding ``(N, ...)`` weights, or fixed weights.
        Normalised; validated (finite, non-negative, not all zero).
    """

    def __init__(self, children, weights):
        self.children = _children(children)
        if isinstance(weights, str):
            self._name, self._fixed = weights, None
        else:
            self._name = None
            self._fixed = normalize_blend_weights(weights, name="weights")
            if self._fixed.shape != (len(self.children),):
                raise ValueError(f"weights: expected shape ({len(self.children)},), "
                                 f"got {self._fixed.shape}")

    def weights(self, params=None) -> np.ndarray:
        """The children's weights: the fixed ones or the named parameter's.

        Parameters
        ----------
        params : mapping, optional
            Holds the named weights ``(N, ...)`` unless they are fixed.

        Returns
        -------
        ndarray, shape (N,) or (N, ...)
            Normalised (:func:`~animlib.blend.normalize_blend_weights`).
        """
        if self._fixed is not None:
            return self._fixed
        w = _param(params, self._name)
        if w.ndim == 0 or w.shape[0] != len(self.children):
            raise ValueError(f"params[{self._name!r}]: expected a first axis of length "
                             f"{len(self.children)}, got shape {w.shape}")
        return normalize_blend_weights(w, name=f"params[{self._name!r}]")


class _OnBase(Node):
    """A node layered on a ``base`` node: it keeps the base's cycle and synchronisation."""

    base: Node

    def duration(self, params=None):
        """The base node's cycle length.

        Parameters
        ----------
        params : mapping, optional

        Returns
        -------
        float or ndarray
            The base node's cycle length.
        """
        return self.base.duration(params)


class Additive(_OnBase):
    """``add(base, additive, weight)``: a difference clip on top of a base node.

    Parameters
    ----------
    base : Node
    additive : Node
        Evaluates to difference poses (e.g. a :class:`ClipNode` of a
        :func:`difference_clip`; use ``sync=False`` for it to keep its own speed).
    weight : str or float
        Parameter name or a fixed weight (>= 0).
    mask : array_like (J,), optional
        Per-joint factor on the weight.
    """

    def __init__(self, base: Node, additive: Node, weight="additive", *, mask=None):
        self.base, self.additive = _children([base, additive], "base/additive")
        self.weight = weight
        if not isinstance(weight, str):
            _check_weights(as_float_array(weight, "weight", finite=False), "weight")
        self.mask = None if mask is None else as_float_array(mask, "mask")
        self.sync = self.base.sync

    def _weight(self, params):
        w = _param(params, self.weight) if isinstance(self.weight, str) else \
            as_float_array(self.weight, "weight")
        _check_weights(w, "weight")
        return w if self.mask is None else w[..., None] * self.mask

    def pose(self, phase, params=None, time=None) -> Pose:
        """The base pose with the additive pose added at the weight.

        Parameters
        ----------
        phase, params, time
            As :meth:`Node.pose`.

        Returns
        -------
        Pose
            :func:`~animlib.blend.add` of the additive node's pose to the base's.
        """
        b, d = self.base.pose(phase, params, time), self.additive.pose(phase, params, time)
        w = self._weight(params)
        if self.mask is not None:
            lead = np.broadcast_shapes(b.shape, d.shape, w.shape[:-1])
            w = np.broadcast_to(w, lead + (b.n_joints,))
        return add(b, d, w)


class Mask(_OnBase):
    """Partial blend: ``overlay`` on the joints of ``mask``, ``base`` elsewhere.

    Parameters
    ----------
    base, overlay : Node
    mask : array_like (J,)
        Per-joint weights in ``[0, 1]`` (see :func:`joint_mask`).
    weight : str or float
        Parameter name or fixed overall weight in ``[0, 1]``.
    """

    def __init__(self, base: Node, overlay: Node, mask, weight=1.0):
        self.base, self.overlay = _children([base, overlay], "base/overlay")
        self.mask = as_float_array(mask, "mask")
        self.weight = weight
        self.sync = self.base.sync

    def pose(self, phase, params=None, time=None) -> Pose:
        """The overlay on the masked joints, the base elsewhere.

        Parameters
        ----------
        phase, params, time
            As :meth:`Node.pose`.

        Returns
        -------
        Pose
            :func:`~animlib.blend.masked` of the overlay onto the base.
        """
        w = _param(params, self.weight) if isinstance(self.weight, str) else self.weight
        return masked(self.base.pose(phase, params, time), self.overlay.pose(phase, params, time),
                      self.mask, w)
