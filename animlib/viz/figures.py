"""2D figures for the lessons, drawn with matplotlib (was ``animlib.plot``).

Organised in sections, one per topic; later lessons add their own section at
the end.  Every function draws into ``ax`` when given one (else a new figure),
returns the figure, and draws only what it is given: the numbers come from the
library, the lesson asserts them, this module only shows them.

* **Rotations** (lesson 01) -- :func:`frames_2d`, :func:`orthonormality_drift`,
  :func:`timings`.
* **Interpolating rotations** (lesson 02) -- :func:`matrix_interpolation_error`,
  :func:`angle_vs_t`.
* **Inverse kinematics** (lessons 10, 11) -- :func:`ik_chain`, :func:`ik_convergence`.

Conventions: matrices act on column vectors, so the columns of a rotation
matrix are the images of the basis vectors; angles are radians in the API and
shown in degrees on axes labelled so.
"""
from __future__ import annotations

from typing import Mapping

import matplotlib.pyplot as plt
import numpy as np

from .._validate import as_float_array
from .colors import AXIS_COLORS, IK_COLORS

__all__ = [
    "frames_2d",
    "orthonormality_drift",
    "timings",
    "matrix_interpolation_error",
    "angle_vs_t",
    "ik_chain",
    "ik_convergence",
]


def _axes(ax, figsize=(5.0, 3.5)):
    if ax is None:
        fig, ax = plt.subplots(figsize=figsize, layout="constrained")
    return ax.figure, ax


# --------------------------------------------------------------------------
# Rotations (lesson 01)
# --------------------------------------------------------------------------

def frames_2d(matrices, origins=None, *, labels=None, ax=None, alpha=1.0):
    """Draw 2D frames: the columns of each 2x2 matrix as arrows (x red, y green).

    Parameters
    ----------
    matrices : array_like, shape (2, 2) or (N, 2, 2)
        The frames (column vectors: ``M @ e_x`` is the first column).
    origins : array_like, shape (N, 2), optional
        Where each frame starts; default the origin.
    labels : sequence of str, optional
        A text next to each frame's x arrow.
    ax : matplotlib.axes.Axes, optional
    alpha : float, optional
        Opacity of the arrows.

    Returns
    -------
    matplotlib.figure.Figure
    """
    m = as_float_array(matrices, "matrices", trailing=(2, 2))
    m = m.reshape(-1, 2, 2)
    n = m.shape[0]
    o = np.zeros((n, 2)) if origins is None else \
        as_float_array(origins, "origins", trailing=(2,)).reshape(-1, 2)
    if o.shape[0] != n:
        raise ValueError(f"origins: expected {n} origins, got {o.shape[0]}")
    fig, ax = _axes(ax, (4.0, 4.0))
    for k in range(2):  # two arrow sets, each vectorised over the frames
        ax.quiver(o[:, 0], o[:, 1], m[:, 0, k], m[:, 1, k], color=AXIS_COLORS[k],
                  angles="xy", scale_units="xy", scale=1, width=0.008, alpha=alpha)
    if labels is not None:
        labels = list(labels)
        if len(labels) != n:
            raise ValueError(f"labels: expected {n} labels, got {len(labels)}")
        for (x, y), (dx, dy), text in zip(o, m[:, :, 0], labels, strict=True):
            ax.annotate(str(text), (x + 1.08 * dx, y + 1.08 * dy), fontsize=8)
    lim = np.abs(o).max() + 1.3 if n else 1.3
    ax.set(xlim=(-lim, lim), ylim=(-lim, lim), aspect="equal", xlabel="x", ylabel="y")
    ax.grid(alpha=0.3)
    return fig


def orthonormality_drift(steps, errors: Mapping[str, np.ndarray], *, ax=None,
                         ylabel=r"$\|M^\top M - I\|_F$"):
    """Plot how far repeated products drift from orthonormality, on a log scale.

    Parameters
    ----------
    steps : array_like, shape (S,)
        Number of products (x axis).
    errors : mapping of str to array_like, shape (S,)
        One named error curve per method (e.g. "plain products",
        "re-orthonormalised").  Zeros are drawn at machine epsilon so the log
        scale can show them.

    Returns
    -------
    matplotlib.figure.Figure
    """
    s = as_float_array(steps, "steps")
    fig, ax = _axes(ax)
    for name, e in errors.items():
        e = as_float_array(e, f"errors[{name!r}]")
        if e.shape != s.shape:
            raise ValueError(f"errors[{name!r}]: expected shape {s.shape}, got {e.shape}")
        ax.plot(s, np.maximum(e, np.finfo(float).eps), label=name)
    ax.set(yscale="log", xlabel="number of products", ylabel=ylabel)
    ax.legend()
    ax.grid(alpha=0.3, which="both")
    return fig


def timings(seconds: Mapping[str, float], *, ax=None, unit="ms", title=None):
    """Horizontal bars of measured times.

    Parameters
    ----------
    seconds : mapping of str to float
        Label -> time in seconds.
    unit : {"s", "ms", "us"}
        Unit shown on the axis.

    Returns
    -------
    matplotlib.figure.Figure
    """
    scale = {"s": 1.0, "ms": 1e3, "us": 1e6}
    if unit not in scale:
        raise ValueError(f"unit: expected one of {sorted(scale)}, got {unit!r}")
    labels = list(seconds)
    vals = as_float_array([seconds[k] for k in labels], "seconds") * scale[unit]
    fig, ax = _axes(ax, (5.0, 0.5 + 0.45 * len(labels)))
    bars = ax.barh(labels, vals, color="#266ed2")
    ax.bar_label(bars, fmt="%.3g", padding=3)
    ax.invert_yaxis()
    ax.set(xlabel=f"time [{unit}]", xlim=(0, vals.max() * 1.25 if len(vals) else 1))
    if title:
        ax.set_title(title)
    return fig


# --------------------------------------------------------------------------
# Interpolating rotations (lesson 02)
# --------------------------------------------------------------------------

def matrix_interpolation_error(t, det, orthogonality_error, *, axes=None):
    """Two panels over ``t``: the determinant and the orthogonality error.

    Parameters
    ----------
    t : array_like, shape (T,)
    det : array_like, shape (T,)
        ``det M(t)`` of the interpolated matrices (1 for a rotation).
    orthogonality_error : array_like, shape (T,)
        e.g. ``||M(t)^T M(t) - I||_F`` (0 for a rotation).
    axes : pair of matplotlib.axes.Axes, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    t = as_float_array(t, "t")
    d = as_float_array(det, "det")
    e = as_float_array(orthogonality_error, "orthogonality_error")
    for name, a in (("det", d), ("orthogonality_error", e)):
        if a.shape != t.shape:
            raise ValueError(f"{name}: expected shape {t.shape}, got {a.shape}")
    if axes is None:
        fig, axes = plt.subplots(1, 2, figsize=(8.0, 3.0), layout="constrained")
    else:
        fig = axes[0].figure
    a0, a1 = axes
    a0.plot(t, d, color="#266ed2")
    a0.axhline(1.0, color="grey", ls="--", lw=1, label="rotation: 1")
    a0.set(xlabel="t", ylabel=r"$\det M(t)$", title="determinant")
    a0.legend(loc="best")
    a1.plot(t, e, color="#dc322f")
    a1.axhline(0.0, color="grey", ls="--", lw=1, label="rotation: 0")
    a1.set(xlabel="t", ylabel=r"$\|M^\top M - I\|_F$", title="orthogonality error")
    a1.legend(loc="best")
    for a in axes:
        a.grid(alpha=0.3)
    return fig


def angle_vs_t(t, angles: Mapping[str, np.ndarray], *, speed: bool = True, axes=None,
               marker_t: float | None = None, ylabel: str = "angle from start [°]"):
    """Angle travelled from the start rotation against ``t``, one curve per method.

    Parameters
    ----------
    t : array_like, shape (T,)
        Increasing interpolation parameters.
    angles : mapping of str to array_like, shape (T,)
        Angle in radians from the start rotation (e.g. ``angle_between(q0, q(t))``).
        Plotted in degrees.
    speed : bool
        Add a second panel with the angular speed ``dθ/dt`` (finite differences),
        where SLERP's constant speed is a flat line.
    marker_t : float, optional
        Draw a vertical line at this ``t``.
    ylabel : str, optional
        Label of the angle axis (the values are shown in degrees).

    Returns
    -------
    matplotlib.figure.Figure
    """
    t = as_float_array(t, "t")
    n_panels = 2 if speed else 1
    if axes is None:
        fig, axes = plt.subplots(1, n_panels, figsize=(4.2 * n_panels, 3.2),
                                 layout="constrained", squeeze=False)
        axes = axes[0]
    else:
        axes = np.atleast_1d(axes)
        fig = axes[0].figure
    styles = ("-", "--", ":", "-.")
    for k, (name, a) in enumerate(angles.items()):
        a = as_float_array(a, f"angles[{name!r}]")
        if a.shape != t.shape:
            raise ValueError(f"angles[{name!r}]: expected shape {t.shape}, got {a.shape}")
        axes[0].plot(t, np.degrees(a), ls=styles[k % 4], lw=2, label=name)
        if speed:
            mid = 0.5 * (t[1:] + t[:-1])
            axes[1].plot(mid, np.degrees(np.diff(a) / np.diff(t)), ls=styles[k % 4], lw=2,
                         label=name)
    axes[0].set(xlabel="t", ylabel=ylabel, title="angle travelled")
    if speed:
        axes[1].set(xlabel="t", ylabel="dθ/dt [°/unit t]", title="angular speed")
    for a in axes:
        if marker_t is not None:
            a.axvline(marker_t, color="grey", lw=1)
        a.grid(alpha=0.3)
        a.legend(loc="best")
    return fig


# --------------------------------------------------------------------------
# Inverse kinematics (lessons 10, 11)
# --------------------------------------------------------------------------

def ik_chain(positions, *, target=None, ax=None, color="#266ed2", label=None, alpha=1.0,
             reach=None, plane=(0, 1), lw=3.0):
    """A joint chain drawn in a plane: bones as a polyline, joints as dots, the target as a star.

    Parameters
    ----------
    positions : array_like, shape (n, 2) or (n, 3)
        Joint positions from the root to the end effector (e.g. ``IKResult.positions``).
    target : array_like, shape (2,) or (3,), optional
        Drawn as a black star.
    ax : matplotlib Axes, optional
    color, label, alpha, lw
        Style of the chain.
    reach : float, optional
        Radius of the reachable disc around the root, drawn dashed.
    plane : tuple of two ints
        Which coordinates to draw (default x and y).

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = _axes(ax, figsize=(4.5, 4.0))
    p = as_float_array(positions, "positions")
    if p.ndim != 2 or p.shape[-1] not in (2, 3):
        raise ValueError(f"positions: expected shape (n, 2) or (n, 3), got {p.shape}")
    i, j = plane
    ax.plot(p[:, i], p[:, j], "-", color=color, lw=lw, alpha=alpha, label=label,
            solid_capstyle="round")
    ax.plot(p[:-1, i], p[:-1, j], "o", color=color, ms=5, alpha=alpha)
    ax.plot(p[:1, i], p[:1, j], "s", color="k", ms=6)
    if target is not None:
        t = as_float_array(target, "target")
        ax.plot([t[i]], [t[j]], "*", color="k", ms=13, label="target" if label else None)
    if reach is not None:
        ang = np.linspace(0, 2 * np.pi, 181)
        ax.plot(p[0, i] + reach * np.cos(ang), p[0, j] + reach * np.sin(ang), "--",
                color="grey", lw=0.8)
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    if label:
        ax.legend(loc="best", fontsize=8)
    return fig


def ik_convergence(histories: Mapping[str, np.ndarray], *, tol=None, ax=None,
                   title="end-effector error per iteration"):
    """Convergence curves: the end-effector error against the iteration, log scale.

    Parameters
    ----------
    histories : mapping name -> array, shape (iterations + 1,) or (iterations + 1, N)
        ``IKResult.history`` of each solver. With ``N`` solves the median is drawn
        as a line and the 10–90 % band shaded; a solve that stopped early keeps its
        last error.
    tol : float, optional
        Drawn as a horizontal line.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = _axes(ax, figsize=(5.5, 3.5))
    for k, (name, h) in enumerate(histories.items()):
        h = as_float_array(h, f"histories[{name!r}]")
        h = h.reshape(h.shape[0], -1)
        h = np.maximum(h, 1e-17)
        color = IK_COLORS.get(name.split()[0], f"C{k}")
        it = np.arange(h.shape[0])
        med = np.median(h, axis=1)
        ax.semilogy(it, med, lw=2, color=color, label=name,
                    ls=("-", "--", ":", "-.")[k % 4])
        if h.shape[1] > 1:
            ax.fill_between(it, np.percentile(h, 10, axis=1), np.percentile(h, 90, axis=1),
                            color=color, alpha=0.15)
    if tol is not None:
        ax.axhline(tol, color="k", lw=0.8, ls=":")
    ax.set(xlabel="iteration (sweep / step / pass)", ylabel="error", title=title)
    ax.grid(alpha=0.3, which="both")
    ax.legend(loc="best", fontsize=8)
    return fig
