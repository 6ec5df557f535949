"""3D views for the skinning lessons (11, 12), drawn with pyvista.

Skinned meshes, painted weights, the side-by-side method comparison with a twist
slider, and a glTF character player. The sliders are :class:`animlib.view.SliderView`
objects: an ``ipywidgets.Image`` refreshed from an off-screen screenshot, so a
slider's effect is a changed image in the page (also headless and in a real
browser). This is the skinning section of :mod:`animlib.view`, kept in its own
file while that module is being edited by others.

Conventions: angles are radians in the API and degrees only in slider labels.
"""
from __future__ import annotations

from typing import Callable

import numpy as np
import pyvista as pv

from animlib.view import SliderView, make_plotter

__all__ = ["SKIN_COLORS", "skinned_polydata", "weights_view", "skinning_comparison",
           "skinned_player"]

#: Colours of the skinning methods in the side-by-side views.
SKIN_COLORS = {"rigid": "#c9a66b", "lbs": "#d9895b", "dqs": "#6b9bd1",
               "spherical": "#7fb77e", "log_matrix": "#b48ccf"}


def skinned_polydata(mesh, vertices=None) -> pv.PolyData:
    """A ``pyvista.PolyData`` of a :class:`animlib.skinning.SkinnedMesh` (bind or skinned)."""
    v = mesh.vertices if vertices is None else np.asarray(vertices, dtype=np.float64)
    cells = np.hstack([np.full((len(mesh.faces), 1), 3), mesh.faces]).ravel()
    return pv.PolyData(v.copy(), cells)


def weights_view(mesh, joint: int = 1, *, vertices=None, plotter: pv.Plotter | None = None,
                 window_size: tuple[int, int] = (480, 300), show_edges: bool = True,
                 bones: bool = True) -> pv.Plotter:
    """The weight of ``joint`` painted on the mesh (0 blue … 1 red).

    Parameters
    ----------
    mesh : animlib.skinning.SkinnedMesh
    joint : int
        Which joint's weight to paint; ``-1`` paints the *strongest* joint's
        index per vertex instead (rigid skinning's partition).
    vertices : array_like, optional
        Skinned positions to draw instead of the bind pose.
    """
    from animlib.skinning import to_dense

    dense = to_dense(mesh.joints, mesh.weights, mesh.n_joints)
    if joint == -1:
        scalars, clim, cmap, title = np.argmax(dense, axis=1).astype(float), \
            [0, mesh.n_joints - 1], "tab10", "strongest joint"
    else:
        if not 0 <= joint < mesh.n_joints:
            raise ValueError(f"joint: {joint} is not in [0, {mesh.n_joints})")
        scalars, clim, cmap, title = dense[:, joint], [0.0, 1.0], "coolwarm", \
            f"weight of {mesh.names[joint]}"
    p = plotter or make_plotter(window_size, interactive=False)
    poly = skinned_polydata(mesh, vertices)
    poly["w"] = scalars
    p.add_mesh(poly, scalars="w", cmap=cmap, clim=clim, show_edges=show_edges,
               edge_color="#555555", line_width=0.3, smooth_shading=not show_edges,
               scalar_bar_args={"title": title, "color": "black"})
    if bones:
        pts = mesh.bind_world[:, :3, 3]
        p.add_points(pts, color="black", point_size=10, render_points_as_spheres=True)
    p.view_xy()
    p.camera.zoom(1.2)
    return p


def skinning_comparison(mesh, palette_fn, *, methods=("lbs", "dqs", "spherical", "log_matrix"),
                        value: float = 0.0, limits=(0.0, 360.0), description: str = "twist °",
                        measure: Callable | None = None,
                        window_size: tuple[int, int] | None = None, view: str = "iso",
                        anti_aliasing: bool = True,
                        jupyter_backend: str | None = None) -> SliderView:
    """The same mesh skinned by several methods side by side, driven by one slider.

    Parameters
    ----------
    mesh : animlib.skinning.SkinnedMesh
    palette_fn : callable ``angle (rad) -> palette (J, 4, 4)``
        E.g. ``lambda a: models.twist_palette(mesh, a)``.
    methods : sequence of str
        Names in :data:`animlib.skinning.METHODS`.
    value, limits : float, (float, float)
        Initial slider value and its range, in **degrees** (the label's unit);
        the callback gets radians.
    measure : callable ``(method, vertices) -> str``, optional
        A number to show per method under the sliders (e.g. the mid-ring radius).
    view : {"iso", "xy", "xz"}
        Camera direction.
    anti_aliasing : bool
        Keep pyvista's multisampling (default). Off, a software-rendered
        update of a 20 000-vertex mesh is about three times faster.

    Returns
    -------
    SliderView
        Slider ``angle``; ``view.polys`` maps each method to its PolyData and
        ``view.last`` to its last skinned vertices.
    """
    import ipywidgets as widgets

    from animlib.skinning import METHODS, skin

    for m in methods:
        if m not in METHODS:
            raise ValueError(f"methods: unknown skinning method {m!r}; one of {sorted(METHODS)}")
    n = len(methods)
    if window_size is None:
        window_size = (min(230 * n, 920), 260)
    p = pv.Plotter(off_screen=True, window_size=list(window_size), shape=(1, n), border=False)
    if not anti_aliasing:
        p.ren_win.SetMultiSamples(0)
    p.set_background("white")
    polys, last = {}, {}
    for i, m in enumerate(methods):
        p.subplot(0, i)
        polys[m] = skinned_polydata(mesh)
        p.add_mesh(polys[m], color=SKIN_COLORS.get(m, "tan"), smooth_shading=True,
                   specular=0.3)
        p.add_text(m, font_size=9, color="black")
    # frame the camera on every pose the slider can reach (a few samples of its range)
    probe = np.concatenate([skin(mesh, palette_fn(np.radians(a)), methods[0])
                            for a in np.linspace(limits[0], limits[1], 7)])
    lo, hi = probe.min(axis=0), probe.max(axis=0)
    bounds = [lo[0], hi[0], lo[1], hi[1], lo[2], hi[2]]
    p.link_views()
    if view == "xy":
        p.view_xy()
    elif view == "xz":
        p.view_xz()
    else:
        p.view_isometric()
    p.reset_camera(bounds=bounds)
    p.camera.zoom(1.1)
    slider = widgets.FloatSlider(value=value, min=limits[0], max=limits[1], step=5.0,
                                 description=description, continuous_update=False)

    def update(plotter, angle):
        pal = palette_fn(np.radians(angle))
        texts = []
        for m in methods:
            v = skin(mesh, pal, m)
            polys[m].points = v
            last[m] = v
            if measure is not None:
                texts.append(f"{m}: {measure(m, v)}")
        return " &nbsp;·&nbsp; ".join(texts) if texts else None

    sv = SliderView(p, update, {"angle": slider}, jupyter_backend="static")
    sv.polys = polys
    sv.last = last
    return sv


def skinned_player(model, clip: str, *, method: str = "lbs", fps: float = 15.0,
                   window_size: tuple[int, int] = (420, 340),
                   jupyter_backend: str | None = None) -> SliderView:
    """A glTF character (:func:`animlib.io.gltf.load`) playing one of its clips.

    The clip is sampled at ``fps``, every frame's palette computed at once and
    the mesh skinned by ``method`` when the frame slider moves (with a play
    button in a browser).
    """
    import ipywidgets as widgets

    from animlib.skinning import skin

    times = model.clips[clip].times(fps)
    pals = model.palette(model.sample(clip, times))                 # (F, J, 4, 4)
    frames_v = [skin(model.mesh, pals[0], method)]
    p = make_plotter(window_size, interactive=False)
    poly = skinned_polydata(model.mesh, frames_v[0])
    p.add_mesh(poly, color="#d9895b", smooth_shading=False, show_edges=True,
               edge_color="#7a4a2a", line_width=0.3)
    p.view_vector((1.0, 0.4, 1.6), viewup=(0, 1, 0))
    p.reset_camera()
    p.camera.zoom(1.6)
    slider = widgets.IntSlider(value=0, min=0, max=len(times) - 1, step=1, description="frame",
                               continuous_update=False)

    def update(plotter, frame):
        poly.points = skin(model.mesh, pals[frame], method)
        return f"{clip}: t = {times[frame]:.2f} s (frame {frame + 1} of {len(times)}), {method}"

    sv = SliderView(p, update, {"frame": slider}, jupyter_backend="static")
    play = widgets.Play(value=0, min=0, max=len(times) - 1, step=1, interval=int(1000 / fps),
                        description="play")
    widgets.jslink((play, "value"), (slider, "value"))
    sv.widget = widgets.VBox([play, sv.widget])
    sv.times = times
    sv.palettes = pals
    sv.poly = poly
    return sv
