"""Pictures for the checker: the reference as a grey ghost, the student's output
coloured by error, the worst case marked.

A picture is a function ``CheckResult -> Figure | ndarray | None``; the factories
here build them for you:

- :func:`series` — 1D data against a parameter (e.g. rotation angle against t),
  matplotlib.
- :func:`points_2d` — 2D points or curves (e.g. curve positions on a t grid),
  matplotlib.
- :func:`frames_3d` — 3D arrows per case (rotated frames, rotated vectors),
  rendered off-screen with pyvista (set up for headless rendering by
  :mod:`animlib.viz.scene`) and framed in a matplotlib figure with a caption;
  falls back to matplotlib's 3D axes when VTK cannot render.

The colours are the library's one error scale, :func:`animlib.viz.colors.error_colour`
(green up to the tolerance, through yellow to red at a thousand times it), and its
:data:`~animlib.viz.colors.GHOST` grey; both are re-exported here for custom pictures.

Figures are made with :class:`matplotlib.figure.Figure` directly (not pyplot),
so they never leak into a notebook's inline output or an ipympl canvas.
"""
from __future__ import annotations

import math
from typing import Callable

import numpy as np

from ..viz.colors import GHOST, error_colour

__all__ = ["error_colour", "pick", "new_figure", "series", "points_2d", "frames_3d", "GHOST"]


def pick(result, n: int = 8, *, usable: Callable | None = None) -> list:
    """Choose up to ``n`` records to draw: the worst one, each sub-test's worst, then others.

    Only records with an output (and passing ``usable(record)``) are drawn. They come back
    in their original order; the worst overall is ``result.worst``.
    """
    recs = [r for r in result.records if r.out is not None and (usable is None or usable(r))]
    if not recs:
        return []
    chosen = []
    w = result.worst
    if w in recs:
        chosen.append(w)
    by_sub = {}
    for r in recs:
        if r.subtest not in by_sub or r.error > by_sub[r.subtest].error:
            by_sub[r.subtest] = r
    for r in by_sub.values():
        if r not in chosen:
            chosen.append(r)
    for r in recs:
        if len(chosen) >= n:
            break
        if r not in chosen:
            chosen.append(r)
    chosen = chosen[:n]
    order = {id(r): i for i, r in enumerate(result.records)}
    return sorted(chosen, key=lambda r: order[id(r)])


def _tol(result, rec) -> float:
    for s in result.subtests:
        if s.name == rec.subtest:
            return s.tol
    return 0.0


def new_figure(w: float, h: float):
    """A matplotlib :class:`~matplotlib.figure.Figure` of ``w × h`` inches, not attached to
    pyplot (so it never shows up by itself in a notebook), for custom pictures."""
    from matplotlib.figure import Figure

    return Figure(figsize=(w, h), dpi=80, layout="constrained")


_new_figure = new_figure


def _short(label: str, n: int = 38) -> str:
    return label if len(label) <= n else label[: n - 1] + "…"


def _mark_worst(ax, rec, worst, err, x, y) -> None:
    """Ring the largest error of the worst failing case (NaN and inf count as largest)."""
    if rec is worst and not rec.ok and len(err):
        k = int(np.nanargmax(np.where(np.isfinite(err), err, np.inf)))
        ax.scatter([x[k]], [y[k]], s=180, facecolors="none",
                   edgecolors="red", linewidths=2, zorder=3, label="worst")


def _scatter_yours(ax, rec, worst, err, x, y, tol: float, size: float) -> None:
    """The student's points at ``(x, y)``, coloured by ``err`` against ``tol``, worst ringed."""
    cols = [error_colour(float(e), max(tol, 1e-300)) for e in err]
    ax.scatter(x, y, c=cols, s=size, edgecolors="k", linewidths=0.4, label="yours", zorder=2)
    _mark_worst(ax, rec, worst, err, x, y)


def _panel_title(ax, rec) -> None:
    """✓/✗, the sub-test and the case, green or red."""
    mark = "✓" if rec.ok else "✗"
    ax.set_title(f"{mark} {_short(rec.subtest, 30)}\n{_short(rec.case.label)}",
                 fontsize=8, color="#1a7f37" if rec.ok else "#cf222e")


def _keep_flat_readable(ax, *ys) -> None:
    """A flat series (rounding noise only, e.g. 6e-16) gets a readable unit-wide axis, no offset."""
    y = np.concatenate([np.ravel(v) for v in ys])
    y = y[np.isfinite(y)]
    if y.size and np.ptp(y) <= 1e-9 * max(1.0, float(np.abs(y).max())):
        mid = float(np.round(y.mean(), 9))
        ax.set_ylim(mid - 0.05 * max(1.0, abs(mid)), mid + 0.05 * max(1.0, abs(mid)))
        ax.ticklabel_format(axis="y", useOffset=False, style="plain")


def _panel_row(result, n: int, usable: Callable | None, height: float):
    """The records to draw and one panel each in a row: ``(recs, worst, fig, axs)``; ``None``
    when there is nothing to draw (the start of :func:`series` and :func:`points_2d`)."""
    recs = pick(result, n, usable=usable)
    if not recs:
        return None
    worst = result.worst
    fig = _new_figure(3.0 * len(recs) + 0.4, height)
    return recs, worst, fig, fig.subplots(1, len(recs), squeeze=False)[0]


def _finish_row(fig, axs, title: str):
    """The legend on the first panel and the title over the row (the end of both factories)."""
    axs[0].legend(fontsize=7, loc="best")
    if title:
        fig.suptitle(title, fontsize=9)
    return fig


def series(extract: Callable, *, xlabel: str, ylabel: str, title: str = "",
           n: int = 4, usable: Callable | None = None,
           errors: Callable | None = None) -> Callable:
    """Picture factory for 1D data against a parameter.

    Parameters
    ----------
    extract : callable ``record -> (x, y_ref, y_out)``
        Three 1D arrays of the same length for one case.
    xlabel, ylabel, title : str
        Axis labels and the title.
    n : int
        At most this many cases, one panel each.
    usable : callable ``record -> bool``, optional
        Which records can be drawn (e.g. only those with a ``t`` grid).
    errors : callable ``record -> array``, optional
        Per-point errors in the sub-test's unit, for the colours; by default
        ``|y_out − y_ref|``.
    """

    def picture(result):
        row = _panel_row(result, n, usable, 2.9)
        if row is None:
            return None
        recs, worst, fig, axs = row
        for ax, rec in zip(axs, recs, strict=True):
            x, y_ref, y_out = (np.asarray(a, dtype=float) for a in extract(rec))
            tol = _tol(result, rec)
            ax.plot(x, y_ref, color=GHOST, lw=5, alpha=0.6, label="reference", zorder=1)
            err = (np.abs(y_out - y_ref) if errors is None
                   else np.broadcast_to(np.asarray(errors(rec), dtype=float), x.shape))
            _scatter_yours(ax, rec, worst, err, x, y_out, tol, 22)
            _keep_flat_readable(ax, y_ref, y_out)
            _panel_title(ax, rec)
            ax.set_xlabel(xlabel, fontsize=8)
            ax.tick_params(labelsize=7)
        axs[0].set_ylabel(ylabel, fontsize=8)
        return _finish_row(fig, axs, title)

    return picture


def points_2d(extract: Callable, *, title: str = "", n: int = 4,
              usable: Callable | None = None, equal: bool = True) -> Callable:
    """Picture factory for 2D points: ghost polyline for the reference, dots coloured by error.

    ``extract(record) -> (ref_xy, out_xy)``, two ``(N, 2)`` arrays.
    """

    def picture(result):
        row = _panel_row(result, n, usable, 3.0)
        if row is None:
            return None
        recs, worst, fig, axs = row
        for ax, rec in zip(axs, recs, strict=True):
            ref_xy, out_xy = (np.asarray(a, dtype=float).reshape(-1, 2) for a in extract(rec))
            tol = _tol(result, rec)
            ax.plot(ref_xy[:, 0], ref_xy[:, 1], color=GHOST, lw=5, alpha=0.6,
                    label="reference")
            err = np.linalg.norm(out_xy - ref_xy, axis=-1)
            _scatter_yours(ax, rec, worst, err, out_xy[:, 0], out_xy[:, 1], tol, 18)
            if equal:
                ax.set_aspect("equal", adjustable="datalim")
            _panel_title(ax, rec)
            ax.tick_params(labelsize=7)
        return _finish_row(fig, axs, title)

    return picture


_ARROW_TEMPLATES: dict = {}


def _arrow_template(tip_radius: float, shaft_radius: float):
    """Points ``(n, 3)`` and triangles ``(m, 3)`` of a unit arrow along +x (cached)."""
    key = (tip_radius, shaft_radius)
    if key not in _ARROW_TEMPLATES:
        from ..viz.scene import pv

        a = pv.Arrow(start=(0, 0, 0), direction=(1, 0, 0), tip_radius=tip_radius,
                     shaft_radius=shaft_radius, tip_resolution=12,
                     shaft_resolution=12).triangulate()
        _ARROW_TEMPLATES[key] = (np.asarray(a.points, dtype=float),
                                 np.asarray(a.faces).reshape(-1, 4)[:, 1:])
    return _ARROW_TEMPLATES[key]


def _arrows_mesh(origins, dirs, tip_radius: float, shaft_radius: float):
    """One PolyData with an arrow from each origin along each direction (length = |d|)."""
    from ..viz.scene import pv

    pts, tris = _arrow_template(tip_radius, shaft_radius)
    o = np.asarray(origins, dtype=float).reshape(-1, 3)
    d = np.asarray(dirs, dtype=float).reshape(-1, 3)
    length = np.linalg.norm(d, axis=-1)
    e1 = d / length[:, None]
    helper = np.where(np.abs(e1[:, :1]) < 0.9, [[1.0, 0, 0]], [[0, 1.0, 0]])
    e2 = np.cross(e1, helper)
    e2 /= np.linalg.norm(e2, axis=-1, keepdims=True)
    e3 = np.cross(e1, e2)
    rot = np.stack([e1, e2, e3], axis=-1)                       # columns: x -> e1
    world = o[:, None, :] + length[:, None, None] * np.einsum("kij,nj->kni", rot, pts)
    k, n = len(o), len(pts)
    faces = tris[None] + (n * np.arange(k))[:, None, None]
    cells = np.concatenate([np.full((k * len(tris), 1), 3), faces.reshape(-1, 3)], axis=1)
    return pv.PolyData(world.reshape(-1, 3), cells.ravel())


def _pyvista_arrows(items, spacing: float, height: int = 200) -> np.ndarray:
    """Render ``items`` = [(ref_dirs, out_dirs, colour, is_worst)] side by side; RGB array."""
    from ..viz.scene import pv

    width = int(height * ((len(items) - 1) * spacing + 3.1) / 3.1)
    pl = pv.Plotter(off_screen=True, window_size=[width, height])
    try:
        pl.set_background("white")
        ghost_o, ghost_d, rings, dots = [], [], [], []
        coloured: dict[tuple, tuple[list, list]] = {}
        for i, (ref_dirs, out_dirs, colour, is_worst) in enumerate(items):
            o = np.array([i * spacing, 0.0, 0.0])
            dots.append(o)
            for d in ref_dirs:
                if np.all(np.isfinite(d)) and np.linalg.norm(d) > 1e-12:
                    ghost_o.append(o)
                    ghost_d.append(d)
            for d in out_dirs:
                L = float(np.linalg.norm(d))
                if np.all(np.isfinite(d)) and L > 1e-12:
                    oo, dd = coloured.setdefault(colour, ([], []))
                    oo.append(o)
                    dd.append(d * min(1.0, 3.0 / L))
            if is_worst:
                rings.append(pv.Disc(center=o, inner=1.25, outer=1.35, normal=(0, 1, 0),
                                     c_res=48))
        pl.add_points(np.array(dots), color="black", point_size=6, render_points_as_spheres=True)
        if ghost_o:
            pl.add_mesh(_arrows_mesh(ghost_o, ghost_d, 0.12, 0.05), color=GHOST, opacity=0.45)
        for colour, (oo, dd) in coloured.items():
            pl.add_mesh(_arrows_mesh(oo, dd, 0.07, 0.022), color=colour)
        for ring in rings:
            pl.add_mesh(ring, color="red")
        cx = (len(items) - 1) * spacing / 2
        pl.enable_parallel_projection()
        pl.camera_position = [(cx + 4.0, -20.0, 8.0), (cx, 0.0, 0.0), (0, 0, 1)]
        pl.camera.parallel_scale = 1.55
        pl.render()
        return np.asarray(pl.screenshot(return_img=True))
    finally:
        pl.close()


def _mpl_arrows(ax, items, spacing: float) -> None:
    for i, (ref_dirs, out_dirs, colour, is_worst) in enumerate(items):
        o = np.array([i * spacing, 0.0, 0.0])
        for d in ref_dirs:
            ax.quiver(*o, *d, color=GHOST, linewidth=4, alpha=0.5, arrow_length_ratio=0.15)
        for d in out_dirs:
            if np.all(np.isfinite(d)):
                ax.quiver(*o, *d, color=colour, linewidth=1.5, arrow_length_ratio=0.15)
        if is_worst:
            th = np.linspace(0, 2 * np.pi, 60)
            ax.plot(o[0] + 1.3 * np.cos(th), 0 * th, 1.3 * np.sin(th), color="red")
    ax.set_xlim(-1.3, (len(items) - 1) * spacing + 1.3)
    ax.set_ylim(-1.3, 1.3)
    ax.set_zlim(-1.3, 1.3)
    ax.set_box_aspect(((len(items) - 1) * spacing + 2.6, 2.6, 2.6))
    ax.set_axis_off()


def frames_3d(to_dirs: Callable, *, title: str = "", n: int = 6,
              usable: Callable | None = None, backend: str = "auto") -> Callable:
    """Picture factory for 3D arrows per case (rotated frames or vectors).

    Parameters
    ----------
    to_dirs : callable ``(array, case) -> (k, 3)``
        Directions to draw from a reference or student output, e.g. the three
        columns of a rotation matrix (a frame) or one rotated vector. Called
        with the reference output and with the student's.
    title : str
        Figure title.
    n : int
        At most this many cases, side by side.
    usable : callable ``record -> bool``, optional
        Which records can be drawn.
    backend : {"auto", "pyvista", "matplotlib"}
        ``"auto"`` renders with pyvista off-screen and falls back to
        matplotlib's 3D axes if that fails.
    """

    def picture(result):
        recs = pick(result, n, usable=usable)
        if not recs:
            return None
        worst = result.worst
        items = []
        for rec in recs:
            with np.errstate(all="ignore"):
                ref_d = np.asarray(to_dirs(rec.ref, rec.case), dtype=float).reshape(-1, 3)
                out_d = np.asarray(to_dirs(rec.out, rec.case), dtype=float).reshape(-1, 3)
            items.append((ref_d, out_d, error_colour(rec.error, _tol(result, rec)),
                          rec is worst and not rec.ok))
        spacing = 2.8
        img = None
        if backend in ("auto", "pyvista"):
            try:
                img = _pyvista_arrows(items, spacing)
            except Exception:
                if backend == "pyvista":
                    raise
        fig = _new_figure(min(2.2 * len(items) + 1.0, 12.0), 3.4)
        gs = fig.add_gridspec(2, 1, height_ratios=[3, 1])
        if img is not None:
            ax = fig.add_subplot(gs[0])
            ax.imshow(img)
            ax.set_axis_off()
        else:
            ax = fig.add_subplot(gs[0], projection="3d")
            ax.view_init(elev=20, azim=-90)
            _mpl_arrows(ax, items, spacing)
        cap = fig.add_subplot(gs[1])
        cap.set_axis_off()
        lines = []
        for i, rec in enumerate(recs):
            mark = "✓" if rec.ok else "✗"
            star = "  ← worst" if items[i][3] else ""
            err = "—" if not math.isfinite(rec.error) else f"{rec.error:.2g}"
            lines.append(f"{i + 1}. {mark} [{_short(rec.subtest, 22)}] "
                         f"{_short(rec.case.label, 40)} (error {err}){star}")
        half = (len(lines) + 1) // 2
        cap.text(0.0, 1.0, "\n".join(lines[:half]), va="top", fontsize=7, family="monospace",
                 transform=cap.transAxes)
        cap.text(0.5, 1.0, "\n".join(lines[half:]), va="top", fontsize=7, family="monospace",
                 transform=cap.transAxes)
        fig.suptitle(title or "grey: reference · coloured: yours (green = right, red = wrong)",
                     fontsize=8)
        return fig

    return picture
