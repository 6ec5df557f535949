"""Blend spaces: children placed on a line (1D) or in a plane (2D, gradient band).

References: Unity Mecanim blend trees; gradient-band interpolation from R. S.
Johansen, *Automated Semi-Procedural Animation for Character Locomotion*, MSc
thesis, Aarhus University, 2009 (section 6.3), which Mecanim's "2D Freeform
Cartesian" uses.
"""
from __future__ import annotations

import numpy as np

from animlib._validate import as_float_array
from animlib.blend.trees import _children, _param, _Weighted

__all__ = ["blend_space_1d_weights", "gradient_band_weights", "BlendSpace1D", "BlendSpace2D"]


def blend_space_1d_weights(positions, x) -> np.ndarray:
    """Weights of a 1D blend space: linear between the two neighbouring samples.

    Parameters
    ----------
    positions : array_like, shape (N,)
        Strictly increasing sample positions (e.g. speeds in m/s).
    x : array_like, shape (...)
        Parameter values; clamped to ``[positions[0], positions[-1]]``.

    Returns
    -------
    ndarray, shape (N, ...)
        Non-negative, summing to 1, at most two non-zero; one-hot at a sample.

    See Also
    --------
    gradient_band_weights : the 2D blend space.
    BlendSpace1D
    """
    p = as_float_array(positions, "positions")
    if p.ndim != 1 or len(p) < 1:
        raise ValueError(f"positions: expected shape (N,), got {p.shape}")
    if np.any(np.diff(p) <= 0):
        i = int(np.flatnonzero(np.diff(p) <= 0)[0]) + 1
        raise ValueError(f"positions: must be strictly increasing; [{i}] is {float(p[i])!r} "
                         f"after {float(p[i - 1])!r}")
    x = as_float_array(x, "x")
    N = len(p)
    w = np.zeros((N,) + x.shape)
    if N == 1:
        w[0] = 1.0
        return w
    xc = np.clip(x, p[0], p[-1])
    i = np.clip(np.searchsorted(p, xc, side="right") - 1, 0, N - 2)
    u = (xc - p[i]) / (p[i + 1] - p[i])
    np.put_along_axis(w, i[None], (1 - u)[None], axis=0)
    np.put_along_axis(w, (i + 1)[None], u[None], axis=0)
    return w


def gradient_band_weights(points, p) -> np.ndarray:
    """Gradient-band interpolation weights of a 2D blend space (Johansen 2009).

    For sample *i*, ``hᵢ(p) = max(0, min_{j≠i} (1 − (p − pᵢ)·(pⱼ − pᵢ) / |pⱼ − pᵢ|²))``
    and the weights are ``hᵢ / Σ h``: each sample's influence falls to 0 along
    the direction of every other sample. It is Unity Mecanim's "2D Freeform
    Cartesian" blend. At a sample point exactly that sample has weight 1.

    Parameters
    ----------
    points : array_like, shape (N, 2)
        Distinct sample positions (e.g. velocity (x, z) of each clip).
    p : array_like, shape (..., 2)
        Parameter points.

    Returns
    -------
    ndarray, shape (N, ...)
        Non-negative weights summing to 1.

    See Also
    --------
    blend_space_1d_weights : the 1D blend space.
    BlendSpace2D
    """
    P = as_float_array(points, "points", trailing=(2,))
    if P.ndim != 2 or len(P) < 1:
        raise ValueError(f"points: expected shape (N, 2), got {P.shape}")
    d = P[None, :, :] - P[:, None, :]                     # (N, N, 2): p_j − p_i
    d2 = np.einsum("ijk,ijk->ij", d, d)
    N = len(P)
    off = ~np.eye(N, dtype=bool)
    if np.any(d2[off] == 0):
        i, j = np.argwhere((d2 == 0) & off)[0]
        raise ValueError(f"points: samples [{i}] and [{j}] are at the same position {P[i]}")
    p = as_float_array(p, "p", trailing=(2,))
    if N == 1:
        return np.ones((1,) + p.shape[:-1])
    rel = p[None, ...] - P.reshape((N,) + (1,) * (p.ndim - 1) + (2,))    # (N, ..., 2)
    # proj[i, ..., j] = (p − p_i)·(p_j − p_i) / |p_j − p_i|²
    shape = (N,) + (1,) * (p.ndim - 1) + (N,)
    proj = np.einsum("i...k,ijk->i...j", rel, d) / np.where(off, d2, 1.0).reshape(shape)
    h = np.where(off.reshape(shape), 1.0 - proj, np.inf)
    h = np.maximum(h.min(axis=-1), 0.0)
    s = h.sum(0)
    if np.any(s <= 0):  # cannot happen for distinct points; guard anyway
        raise ValueError("p: no sample has a positive weight here")
    return h / s


class BlendSpace1D(_Weighted):
    """A 1D blend space: children placed on a line, e.g. walk at 1.3 m/s, run at 3.5 m/s.

    Parameters
    ----------
    children : sequence of Node
    positions : array_like (N,)
        Strictly increasing.
    parameter : str
        The parameter's name (e.g. ``"speed"``).
    """

    def __init__(self, children, positions, parameter: str):
        self.children = _children(children)
        self.positions = as_float_array(positions, "positions")
        if self.positions.shape != (len(self.children),):
            raise ValueError(f"positions: expected shape ({len(self.children)},), "
                             f"got {self.positions.shape}")
        blend_space_1d_weights(self.positions, 0.0)  # validates
        self.parameter = parameter

    def weights(self, params=None) -> np.ndarray:
        """Weights of the children at the parameter's value.

        Parameters
        ----------
        params : mapping
            Holds the value(s) of :attr:`parameter`, shape ``(...)``.

        Returns
        -------
        ndarray, shape (N, ...)
            :func:`blend_space_1d_weights` at those values.
        """
        return blend_space_1d_weights(self.positions, _param(params, self.parameter))


class BlendSpace2D(_Weighted):
    """A 2D blend space for directional motion, by gradient-band interpolation.

    Parameters
    ----------
    children : sequence of Node
    points : array_like (N, 2)
        Each child's position, e.g. its velocity ``(x, z)``: walk (0, 1.3),
        strafe_left (1, 0), strafe_right (−1, 0), …
    parameters : (str, str)
        Names of the two parameters (default ``("x", "y")``); or one name whose
        value has a trailing axis of 2.
    """

    def __init__(self, children, points, parameters=("x", "y")):
        self.children = _children(children)
        self.points = as_float_array(points, "points", trailing=(2,))
        if self.points.shape != (len(self.children), 2):
            raise ValueError(f"points: expected shape ({len(self.children)}, 2), "
                             f"got {self.points.shape}")
        gradient_band_weights(self.points, np.zeros(2))  # validates
        self.parameters = (parameters,) if isinstance(parameters, str) else tuple(parameters)

    def weights(self, params=None) -> np.ndarray:
        """Weights of the children at the parameter point (gradient band).

        Parameters
        ----------
        params : mapping
            Holds the two parameters (shape ``(...)`` each) or one with a trailing axis of 2.

        Returns
        -------
        ndarray, shape (N, ...)
            :func:`gradient_band_weights` at those points.
        """
        if len(self.parameters) == 1:
            p = _param(params, self.parameters[0])
        else:
            x, y = (_param(params, n) for n in self.parameters)
            x, y = np.broadcast_arrays(x, y)
            p = np.stack([x, y], axis=-1)
        return gradient_band_weights(self.points, p)
