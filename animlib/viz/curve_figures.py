"""Figures for the curve lessons (03-05), drawn with matplotlib (was ``animlib.plot_curves``).

Every function draws into ``ax`` when given one (else a new figure) and
returns the figure; the numbers come from :mod:`animlib.curves`, the lesson
asserts them, this module only shows them.

* :func:`basis` -- the Hermite basis functions F0..F3 (or a derivative).
* :func:`curve` -- a 2D curve with its keys and, optionally, its tangents drawn
  as lines through the keys (the lecture: "tangenta je přímka procházející
  daným bodem ve směru tečného vektoru").
* :func:`samples` -- points on a curve, e.g. at uniform ``t`` or equal arc length.
* :func:`speed` -- ``|Q'(t)|`` against ``t``.
* :class:`TCBExplorer` (:func:`tcb_explorer`) -- tension, continuity and bias
  sliders per key of a Kochanek-Bartels curve, a
  :class:`~animlib.viz.sliders.SliderFigure` (sliders that redraw a figure).
"""
from __future__ import annotations

import numpy as np

from .._validate import as_float_array
from .colors import BASIS_COLORS, KEY_COLOR
from .sliders import SliderFigure

__all__ = ["basis", "curve", "samples", "speed", "TCBExplorer", "tcb_explorer"]


def _axes(ax, figsize=(5.0, 3.5)):
    if ax is None:
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=figsize, layout="constrained")
    return ax.figure, ax


def basis(derivative=0, *, ax=None, n=201):
    """Plot the four Hermite basis functions (or their ``derivative``) on ``[0, 1]``.

    Parameters
    ----------
    derivative : int
        0 for the functions F0..F3, 1 or 2 for their derivatives.
    ax : matplotlib Axes, optional
        Draw here; default a new figure.
    n : int
        Samples of ``t``.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from ..curves import hermite_basis

    fig, ax = _axes(ax)
    u = np.linspace(0.0, 1.0, n)
    f = hermite_basis(u, derivative)
    names = ("F0 (P0)", "F1 (P1)", "F2 (P'0)", "F3 (P'1)")
    tick = "'" * derivative
    for k in range(4):
        ax.plot(u, f[:, k], color=BASIS_COLORS[k], lw=2,
                label=names[k].replace(" ", f"{tick} ", 1))
    ax.axhline(0, color="0.6", lw=0.8)
    ax.set(xlabel="t", ylabel="value" if derivative == 0 else f"derivative {derivative}",
           title="Hermite basis" + ("" if derivative == 0 else f", derivative {derivative}"))
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return fig


def curve(c, *, ax=None, n=400, keys=True, tangents=False, tangent_scale=1.0 / 3.0,
          label=None, color="#1f77b4", lw=2.0, **kwargs):
    """Draw a 2D curve ``c`` (curve protocol) with its keys and tangents.

    Parameters
    ----------
    c : curve with ``grid`` and ``evaluate``
        Points of dimension 2.
    n : int
        Samples for the polyline (uniform in ``t``).
    keys : bool
        Mark the points at the knots.
    tangents : bool
        Draw the tangent at each knot as a line through it, from ``Q - s Q'``
        to ``Q + s Q'`` with ``s = tangent_scale``, with an arrow head in the
        direction of ``Q'`` (one third of the derivative is the Bézier
        control-point distance).
    label, color, lw, **kwargs
        Style of the polyline (passed to ``ax.plot``).

    Returns
    -------
    matplotlib.figure.Figure

    See Also
    --------
    samples, speed
    """
    fig, ax = _axes(ax)
    g = np.asarray(c.grid, dtype=float)
    t = np.linspace(g[0], g[-1], n)
    q = c.evaluate(t)
    ax.plot(q[:, 0], q[:, 1], color=color, lw=lw, label=label, **kwargs)
    k = c.evaluate(g)
    if keys:
        ax.plot(k[:, 0], k[:, 1], "o", color=KEY_COLOR, ms=6, zorder=3)
    if tangents:
        d = c.evaluate(g, 1) * tangent_scale
        seg = np.stack([k - d, k + d], axis=1)      # (K, 2, 2)
        from matplotlib.collections import LineCollection

        ax.add_collection(LineCollection(seg, colors="0.3", linewidths=1.2, zorder=2))
        ax.quiver(k[:, 0], k[:, 1], d[:, 0], d[:, 1], angles="xy", scale_units="xy", scale=1,
                  color="0.3", width=0.004, headwidth=5, headlength=6, zorder=2)
    ax.set_aspect("equal", adjustable="datalim")
    return fig


def samples(points, *, ax=None, color="k", label=None, ms=4.0):
    """Mark points on a drawing, e.g. samples of a curve.

    Parameters
    ----------
    points : array_like, shape (N, 2)
    ax : matplotlib Axes, optional
    color, label, ms
        Style of the dots.

    Returns
    -------
    matplotlib.figure.Figure
    """
    p = as_float_array(points, "points", trailing=(2,)).reshape(-1, 2)
    fig, ax = _axes(ax)
    ax.plot(p[:, 0], p[:, 1], "o", color=color, ms=ms, label=label, zorder=4)
    return fig


def speed(c, *, ax=None, n=400, label=None, **kwargs):
    """Plot the speed ``|Q'(t)|`` of curve ``c`` against its parameter; keys dotted.

    Parameters
    ----------
    c : curve with ``grid`` and ``evaluate``
    ax : matplotlib Axes, optional
    n : int
        Samples of ``t``.
    label, **kwargs
        Passed to ``ax.plot``.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = _axes(ax)
    g = np.asarray(c.grid, dtype=float)
    t = np.linspace(g[0], g[-1], n)
    d = np.asarray(c.evaluate(t, 1))
    v = np.abs(d) if d.ndim == 1 else np.linalg.norm(d, axis=-1)
    ax.plot(t, v, label=label, **kwargs)
    for x in g:
        ax.axvline(x, color="0.8", lw=0.8, ls=":", zorder=0)
    ax.set(xlabel="t", ylabel="|Q'(t)|")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    return fig


class TCBExplorer(SliderFigure):
    """Tension, continuity and bias sliders **per key** of a Kochanek-Bartels curve.

    A ``key`` slider picks the key; the ``tension``, ``continuity`` and ``bias``
    sliders then show and change that key's values (each key keeps its own).
    On an open curve the slider offers the interior keys only: with the default
    reflected end points the chords before and after an end key are equal, so
    its continuity or bias alone would change nothing.
    The picture: the Catmull-Rom curve through the same keys as a grey ghost,
    the KB curve in colour, the selected key with its incoming (dotted) and
    outgoing (solid) tangents.

    Parameters
    ----------
    points : array_like, shape (N, 2)
        The keys.
    closed : bool
        A closed curve.

    Attributes
    ----------
    tension, continuity, bias : ndarray, shape (N,)
        The current per-key values.
    curve : animlib.curves.KochanekBartels
        The curve drawn last.
    """

    def __init__(self, points, *, closed=False, figsize=(6.0, 4.0), dpi=80):
        import ipywidgets as widgets

        from ..curves import CatmullRom

        self.points = as_float_array(points, "points", trailing=(2,))
        n = len(self.points)
        self.closed = bool(closed)
        self.tension, self.continuity, self.bias = np.zeros(n), np.zeros(n), np.zeros(n)
        self._ghost = CatmullRom(self.points, closed=closed)
        self.curve = None
        opts = dict(min=-1.0, max=1.0, step=0.1, value=0.0, continuous_update=True,
                    readout_format=".1f")
        # open curves: the end keys have a reflected neighbour, so back and forward chords
        # are equal there and continuity or bias alone change nothing -- offer interior keys
        lo, hi = (0, n - 1) if closed or n < 3 else (1, n - 2)
        sliders = {
            "key": widgets.IntSlider(min=lo, max=hi, value=lo, description="key"),
            "tension": widgets.FloatSlider(description="tension", **opts),
            "continuity": widgets.FloatSlider(description="continuity", **opts),
            "bias": widgets.FloatSlider(description="bias", **opts),
        }
        self._loading = False
        super().__init__(self._draw_tcb, sliders, figsize=figsize, dpi=dpi, main="tension")

    def _on_change(self, change=None):
        if self._hold or self._loading:
            return
        if change is not None and change.get("owner") is self.sliders["key"]:
            self._load_key()
        super()._on_change(change)

    def _load_key(self):
        k = self.sliders["key"].value
        self._loading = True
        try:
            for name in ("tension", "continuity", "bias"):
                self.sliders[name].value = float(getattr(self, name)[k])
        finally:
            self._loading = False

    def set(self, **values):
        """Move sliders as a user would (``key`` first), redraw, return the RGB pixels."""
        if "key" in values:
            self.sliders["key"].value = values.pop("key")   # loads that key's values
        return super().set(**values)

    def _draw_tcb(self, ax, key, tension, continuity, bias):
        from ..curves import KochanekBartels

        self.tension[key], self.continuity[key], self.bias[key] = tension, continuity, bias
        self.curve = KochanekBartels(self.points, tension=self.tension,
                                     continuity=self.continuity, bias=self.bias,
                                     closed=self.closed)
        curve(self._ghost, ax=ax, color="0.75", lw=4, keys=False, label="Catmull-Rom")
        curve(self.curve, ax=ax, color="#1f77b4", label="Kochanek-Bartels")
        p = self.points[key]
        for tan, style, name in ((self.curve.incoming[key], ":", "incoming"),
                                 (self.curve.outgoing[key], "-", "outgoing")):
            d = np.stack([p - tan / 3, p + tan / 3])
            ax.plot(d[:, 0], d[:, 1], style, color="#2ca02c", lw=2, label=f"{name} tangent")
        ax.plot(*p, "o", ms=12, mfc="none", mec="k", mew=2)
        ax.set_title(f"key {key}: T = {tension:+.2f}, C = {continuity:+.2f}, "
                     f"B = {bias:+.2f}", fontsize=10)
        ax.legend(fontsize=7, loc="best")


def tcb_explorer(points, *, closed=False, figsize=(6.0, 4.0)):
    """A :class:`TCBExplorer` for ``points``: per-key tension, continuity and bias sliders.

    Parameters
    ----------
    points : array_like, shape (N, 2)
        The keys.
    closed : bool
        A closed curve.
    figsize : (float, float)

    Returns
    -------
    TCBExplorer
    """
    return TCBExplorer(points, closed=closed, figsize=figsize)
