"""The colours of every figure and view, and the one error colour scale.

The error scale (:func:`error_colour`, :func:`error_colours`) is shared by the
checker's pictures (:mod:`animlib.check.pictures`) and the views that colour
something by an error (:func:`animlib.viz.error_scene`): green up to the
tolerance, through yellow to red at a thousand times it.  :data:`GHOST` is the
grey of every reference ("ghost") drawing.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = [
    "GHOST",
    "error_colour",
    "error_colours",
    "AXIS_COLORS",
    "AXIS_RGB",
    "KEY_COLOR",
    "BASIS_COLORS",
    "IK_COLORS",
    "SKELETON_COLORS",
    "SKIN_COLORS",
]

#: Colour of the reference ("ghost") drawing, RGB in [0, 1].
GHOST = (0.62, 0.62, 0.62)

#: Colours of the x, y, z axes in every frame drawing (2D figures and 3D views).
AXIS_COLORS = ("#dc322f", "#3ca03c", "#266ed2")
#: :data:`AXIS_COLORS` as ``uint8`` RGB rows, shape (3, 3) (x red, y green, z blue).
AXIS_RGB = np.array([[int(c[i:i + 2], 16) for i in (1, 3, 5)] for c in AXIS_COLORS],
                    dtype=np.uint8)

#: Key points of a curve.
KEY_COLOR = "#d62728"
#: The four Hermite basis functions F0..F3.
BASIS_COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd")
#: The IK solvers in every IK figure.
IK_COLORS = {"two_bone": "#6c71c4", "ccd": "#dc322f", "dls": "#266ed2", "fabrik": "#3ca03c",
             "arm7": "#b58900"}
#: The skeleton drawing: bones, moved bones, the ghost (bind pose), ``uint8`` RGB.
SKELETON_COLORS = {"bone": (60, 60, 70), "moved": (230, 120, 20), "ghost": (190, 190, 190)}
#: The skinning methods in the side-by-side views.
SKIN_COLORS = {"rigid": "#c9a66b", "lbs": "#d9895b", "dqs": "#6b9bd1",
               "spherical": "#7fb77e", "log_matrix": "#b48ccf"}


def _scale_position(err: float, tol: float) -> float:
    if not math.isfinite(err):
        return 1.0
    if err <= tol or tol <= 0:
        return 0.0 if err <= tol else 1.0
    return min(1.0, 0.15 + 0.85 * math.log10(err / tol) / 3.0)


def error_colour(err: float, tol: float) -> tuple:
    """RGB colour of an error: green up to ``tol``, through yellow to red at ``1000·tol``.

    Parameters
    ----------
    err : float
        The error (NaN and inf are red).
    tol : float
        The tolerance; ``tol <= 0`` makes every non-zero error red.

    Returns
    -------
    tuple of 3 floats
        RGB in ``[0, 1]`` from matplotlib's ``RdYlGn_r`` colour map.

    See Also
    --------
    error_colours : many errors at once, as ``uint8`` or float rows.
    """
    from matplotlib import colormaps

    x = _scale_position(float(err), float(tol))
    return tuple(float(c) for c in colormaps["RdYlGn_r"](0.05 + 0.9 * x)[:3])


def error_colours(errors, tol: float, *, dtype=np.uint8) -> np.ndarray:
    """The colours of :func:`error_colour` for many errors.

    Parameters
    ----------
    errors : array_like, shape (N,)
    tol : float
    dtype : numpy dtype
        ``uint8`` (default: 0..255, for pyvista point data) or a float type (0..1).

    Returns
    -------
    numpy.ndarray, shape (N, 3)
    """
    e = np.asarray(errors, dtype=float).reshape(-1)
    cols = np.array([error_colour(float(x), tol) for x in e]).reshape(-1, 3)
    if np.issubdtype(np.dtype(dtype), np.integer):
        return (np.clip(cols, 0, 1) * 255).astype(dtype)
    return cols.astype(dtype)
