"""3D views of skinned meshes (lessons 12, 13), drawn with pyvista.

* :func:`skinned_polydata` -- a ``pyvista.PolyData`` of a
  :class:`animlib.skinning.SkinnedMesh` (bind pose or skinned vertices).
* :func:`weights_view` -- a joint's weights painted on the mesh.
* :func:`skinning_comparison` -- several skinning methods side by side, one slider.
* :func:`skinned_player` -- a glTF character playing a clip.
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from .colors import SKIN_COLORS
from .scene import _interactive, make_plotter, pv
from .sliders import SliderView

__all__ = ["skinned_polydata", "weights_view", "skinning_comparison", "skinned_player"]


def skinned_polydata(mesh, vertices=None) -> pv.PolyData:
    """A ``pyvista.PolyData`` of a :class:`animlib.skinning.SkinnedMesh` (bind or skinned).

    Parameters
    ----------
    mesh : animlib.skinning.SkinnedMesh
    vertices : array_like, shape (V, 3), optional
        Skinned positions; default the bind-pose ``mesh.vertices``.

    Returns
    -------
    pyvista.PolyData
        ``V`` points (a copy) and the mesh's triangles.
    """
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
    plotter : pyvista.Plotter, optional
        Draw into this plotter; default a new off-screen one of ``window_size``.
    show_edges, bones : bool
        Draw the triangle edges; the joints as black dots.

    Returns
    -------
    pyvista.Plotter
    """
    from ..skinning import to_dense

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
                        anti_aliasing: bool = True, texture=None,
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
    texture : array_like, shape (F,) or (V,), optional
        Scalars painted on the mesh instead of one colour per method (per
        triangle or per vertex, e.g. :func:`animlib.lessons.models.angle_stripes`,
        which makes a twist visible); drawn dark/light.
    jupyter_backend : {"static", "trame"}, optional
        Default :func:`animlib.viz.backend`: the interactive trame view (turn it
        with the mouse) in a live JupyterLab, a picture headless.

    Returns
    -------
    SliderView
        Slider ``angle``; ``view.state["polys"]`` maps
        each method to its PolyData and ``view.state["vertices"]`` to its last
        skinned vertices.
    """
    import ipywidgets as widgets

    from ..skinning import METHODS, skin

    for m in methods:
        if m not in METHODS:
            raise ValueError(f"methods: unknown skinning method {m!r}; one of {sorted(METHODS)}")
    n = len(methods)
    if window_size is None:
        window_size = (min(230 * n, 920), 260)
    if texture is not None:
        texture = np.asarray(texture, dtype=np.float64)
        if texture.shape not in ((len(mesh.faces),), (len(mesh.vertices),)):
            raise ValueError(f"texture: expected shape ({len(mesh.faces)},) or "
                             f"({len(mesh.vertices)},), got {texture.shape}")
    if _interactive(jupyter_backend):
        p = pv.Plotter(notebook=True, window_size=list(window_size), shape=(1, n), border=False)
    else:
        p = pv.Plotter(off_screen=True, window_size=list(window_size), shape=(1, n),
                       border=False)
    if not anti_aliasing:
        p.ren_win.SetMultiSamples(0)
    p.set_background("white")
    polys, last = {}, {}
    for i, m in enumerate(methods):
        p.subplot(0, i)
        polys[m] = skinned_polydata(mesh)
        if texture is None:
            p.add_mesh(polys[m], color=SKIN_COLORS.get(m, "tan"), smooth_shading=True,
                       specular=0.3)
        else:
            if len(texture) == len(mesh.faces):
                polys[m].cell_data["texture"] = texture
            else:
                polys[m].point_data["texture"] = texture
            p.add_mesh(polys[m], scalars="texture",
                       cmap=["#f4efe6", SKIN_COLORS.get(m, "tan")], clim=[0.0, 1.0],
                       show_scalar_bar=False, smooth_shading=True, specular=0.3)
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

    return SliderView(p, update, {"angle": slider}, jupyter_backend=jupyter_backend,
                      state={"polys": polys, "vertices": last})


def skinned_player(model, clip: str, *, method: str = "lbs", fps: float = 15.0,
                   window_size: tuple[int, int] = (420, 340),
                   jupyter_backend: str | None = None) -> SliderView:
    """A glTF character (:func:`animlib.io.gltf.load`) playing one of its clips.

    The clip is sampled at ``fps``, every frame's palette computed at once and
    the mesh skinned by ``method`` when the frame slider moves (with a play
    button in a browser).

    Parameters
    ----------
    model : animlib.io.gltf.GltfModel
    clip : str
        The name of one of ``model.clips``.
    method : str
        A name in :data:`animlib.skinning.METHODS`.
    fps : float
        Frames per second of the slider and the play button.
    window_size : (int, int)
    jupyter_backend : {"static", "trame"}, optional
        Default :func:`animlib.viz.backend` (trame in a live JupyterLab).

    Returns
    -------
    SliderView
        ``view.times`` are the frame times,
        ``view.state["palettes"]`` the palette of every frame (F, J, 4, 4) and
        ``view.state["poly"]`` the drawn PolyData.
    """
    import ipywidgets as widgets

    from ..skinning import skin

    times = model.clips[clip].times(fps)
    pals = model.palette(model.sample(clip, times))                 # (F, J, 4, 4)
    frames_v = [skin(model.mesh, pals[0], method)]
    p = make_plotter(window_size, interactive=_interactive(jupyter_backend))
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

    return SliderView(p, update, {"frame": slider}, jupyter_backend=jupyter_backend, play="frame",
                      interval=int(1000 / fps), times=times,
                      state={"palettes": pals, "poly": poly})
