"""Showing a pyvista scene: the backend choice, the plotter, showing, screenshots.

* :func:`backend` picks the Jupyter backend (``"static"`` in CI and headless
  runs, ``"trame"`` in a live JupyterLab so a person can rotate the view);
* :func:`make_plotter` makes a plotter with the lessons' look;
* :func:`show` shows it (a picture outside IPython), :func:`screenshot` renders it;
* site mode (``ANIMLIB_SITE=1``, set by the site builder :mod:`animlib.lessons.site`;
  :func:`animlib.viz.sliders.site_mode`): :func:`export_scene` (the vtk.js scene of a plotter),
  :func:`scene_bundle` and :func:`slider_scene_bundle` (the ``SCENE_MIME`` bundle a view
  displays besides its PNG, so the published page can show a scene the reader turns;
  see :mod:`animlib.lessons.site_scenes` for the page side).

Importing this module prepares headless rendering (:func:`animlib.viz._headless.configure`:
``VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow`` on a Linux machine without a display)
before pyvista is imported.
"""
from __future__ import annotations

import base64
import contextlib
import io
import os
import re

import numpy as np

from . import _headless

_headless.configure()

import pyvista as pv  # noqa: E402

__all__ = ["backend", "make_plotter", "show", "screenshot", "export_scene", "scene_bundle",
           "slider_scene_bundle", "SCENE_MIME"]

_TRUE = {"1", "true", "yes", "on"}


def _env_flag(name: str) -> bool:
    return os.environ.get(name, "").strip().lower() in _TRUE


def backend() -> str:
    """Return the pyvista Jupyter backend to use: ``"static"`` or ``"trame"``.

    The choice is automatic:

    1. ``ANIMLIB_VIEW_BACKEND`` (``static`` or ``trame``) forces a backend.
    2. ``"static"`` when ``ANIMLIB_HEADLESS``, ``CI`` or ``PYVISTA_OFF_SCREEN``
       is set to a true value (CI, nbval, the published site, tests).
    3. ``"static"`` when the kernel was not started by a Jupyter server
       (``JPY_SESSION_NAME`` is absent: a script, nbclient or nbval).
    4. ``"static"`` when trame is not installed; otherwise ``"trame"``, the
       interactive backend in which the view can be rotated with the mouse.

    Returns
    -------
    str
        ``"static"`` or ``"trame"``.
    """
    forced = os.environ.get("ANIMLIB_VIEW_BACKEND", "").strip().lower()
    if forced in ("static", "trame"):
        return forced
    if any(_env_flag(k) for k in ("ANIMLIB_HEADLESS", "CI", "PYVISTA_OFF_SCREEN")):
        return "static"
    if not os.environ.get("JPY_SESSION_NAME"):
        return "static"
    try:
        import trame_vtk  # noqa: F401
    except ImportError:
        return "static"
    return "trame"


def _interactive(jupyter_backend: str | None) -> bool:
    """Whether a view for ``jupyter_backend`` (default :func:`backend`) needs a notebook plotter."""
    return (jupyter_backend or backend()) == "trame"


def make_plotter(window_size: tuple[int, int] = (480, 360), *,
                 interactive: bool | None = None) -> pv.Plotter:
    """Create a pyvista plotter with the lessons' look (white background).

    Parameters
    ----------
    window_size : (int, int), optional
        Width and height in pixels.
    interactive : bool, optional
        ``True`` builds a notebook plotter for the trame backend; ``False``
        an off-screen plotter for screenshots.  Default: ``backend() == "trame"``.

    Returns
    -------
    pyvista.Plotter
    """
    if interactive is None:
        interactive = backend() == "trame"
    if interactive:
        p = pv.Plotter(notebook=True, window_size=list(window_size))
    else:
        p = pv.Plotter(off_screen=True, window_size=list(window_size))
    p.set_background("white")
    return p


def show(plotter: pv.Plotter, *, jupyter_backend: str | None = None, **kwargs):
    """Show ``plotter`` with the automatic backend (see :func:`backend`).

    Outside IPython this renders off-screen and returns the screenshot instead
    of opening a window, so scripts and tests never block.

    Parameters
    ----------
    plotter : pyvista.Plotter
    jupyter_backend : {"static", "trame"}, optional
        Default :func:`backend`.
    **kwargs
        Passed to :meth:`pyvista.Plotter.show`.

    Returns
    -------
    object
        Whatever :meth:`pyvista.Plotter.show` returns (``None`` in a notebook),
        or the ``(H, W, 3)`` screenshot outside IPython.

    Notes
    -----
    In site mode (the lesson runs for the published site) the notebook gets the
    :data:`SCENE_MIME` bundle of :func:`scene_bundle` and the picture instead, and the
    plotter stays open.
    """
    if not _in_ipython():
        return screenshot(plotter)
    from .sliders import site_mode

    if site_mode():                 # the published page: a scene to turn, and its picture
        from IPython.display import display

        bundle = scene_bundle(plotter)
        display({**bundle, "image/png": bundle[SCENE_MIME]["png"],
                 "text/plain": "pyvista scene"}, raw=True)
        return None
    chosen = jupyter_backend or backend()
    if chosen == "trame":
        _headless.configure(trame=True)
    return plotter.show(jupyter_backend=chosen, **kwargs)


def _in_ipython() -> bool:
    try:
        from IPython import get_ipython
    except ImportError:  # pragma: no cover - IPython comes with jupyter
        return False
    return get_ipython() is not None


def screenshot(plotter: pv.Plotter) -> np.ndarray:
    """Render ``plotter`` and return its picture.

    Parameters
    ----------
    plotter : pyvista.Plotter

    Returns
    -------
    numpy.ndarray
        ``(H, W, 3)`` ``uint8`` RGB image.
    """
    plotter.render()  # a fresh frame before every screenshot (pyvista pitfall)
    img = plotter.screenshot(return_img=True)
    return np.asarray(img)[..., :3].astype(np.uint8, copy=False)


# --------------------------------------------------------------------------- site mode

#: The MIME type of a published 3D view (the protocol of :mod:`animlib.lessons.site`).
SCENE_MIME = "application/vnd.animlib.scene+json"

#: Slider positions a published slider scene shows by default (the view's own value added).
SCENE_POSITIONS = 5

_BASE64_SCENE = re.compile(r'base64Str\s*=\s*"([A-Za-z0-9+/=]+)"')


def export_scene(plotter: pv.Plotter) -> str:
    """The vtk.js scene of ``plotter``: what pyvista's ``export_html`` embeds, without the viewer.

    The scene is the ``OfflineLocalView`` archive (a zip holding ``index.json``: the
    actors, their arrays, the cameras) that ``Plotter.export_html`` embeds in its page
    next to a ~1 MB viewer script; only the archive is kept here (the published site
    shares one copy of the viewer, :mod:`animlib.lessons.site_scenes`). Nothing is
    downloaded: ``VTK_WASM_DIR_OVERRIDE`` points at an empty folder
    (:func:`animlib.viz._headless.configure`).

    Parameters
    ----------
    plotter : pyvista.Plotter
        Its current actors and camera are exported (draw the scene first).

    Returns
    -------
    str
        The archive, base64-encoded (ASCII).

    Raises
    ------
    RuntimeError
        pyvista exported nothing (no trame server could start).
    """
    _headless.configure(trame=True)
    with contextlib.redirect_stdout(io.StringIO()):      # trame's "Using wasm_dir: ..."
        exporter = getattr(plotter, "trame", None)
        if exporter is not None and hasattr(exporter, "export_vtksz"):
            data = exporter.export_vtksz(filename=None)  # the payload of export_html
        else:                                             # older pyvista: split the page
            page = plotter.export_html(None).getvalue()
            m = _BASE64_SCENE.search(page)
            data = base64.b64decode(m.group(1)) if m else None
    if not data:
        raise RuntimeError("pyvista exported no scene (the trame server did not start)")
    return base64.b64encode(data).decode("ascii")


def _png_b64(img: np.ndarray) -> str:
    from ._png import encode_png

    return base64.b64encode(encode_png(img)).decode("ascii")


# vtkCornerAnnotation's corners: (horizontal anchor, vertical anchor)
_CORNERS = {0: ("left", "bottom"), 1: ("right", "bottom"), 2: ("left", "top"),
            3: ("right", "top"), 4: ("center", "bottom"), 6: ("center", "top")}


def _overlays(plotter: pv.Plotter) -> list[dict]:
    """The plotter's 2D texts (``add_text``), which vtk.js scenes leave out, as page overlays.

    Each is ``{"text", "h": "left"|"right"|"center", "v": "top"|"bottom", "x", "y",
    "color": "#rrggbb", "size": px}``: ``x`` and ``y`` are the fractions of the view's
    width and height from the anchored sides (``center``: ``x`` is the centre).
    """
    out = []
    width, height = (max(1, int(v)) for v in plotter.window_size)
    for ren in plotter.renderers:
        x0, y0, x1, y1 = ren.GetViewport()
        props = ren.GetViewProps()
        props.InitTraversal()
        for _ in range(props.GetNumberOfItems()):
            prop = props.GetNextProp()
            if not prop.GetVisibility():
                continue
            if prop.IsA("vtkCornerAnnotation"):
                items = [(prop.GetText(k), *_CORNERS[k]) for k in _CORNERS if prop.GetText(k)]
            elif prop.IsA("vtkTextActor") and prop.GetInput():
                items = [(prop.GetInput(), "left", "bottom")]
            else:
                continue
            tp = prop.GetTextProperty()
            colour = "#" + "".join(f"{int(round(255 * min(max(c, 0.0), 1.0))):02x}"
                                   for c in tp.GetColor())
            for text, h, v in items:
                if prop.IsA("vtkTextActor"):
                    px, py = prop.GetPositionCoordinate().GetValue()[:2]
                    x, y = px / width, py / height
                else:
                    x = {"left": x0, "right": 1 - x1, "center": (x0 + x1) / 2}[h]
                    y = y0 if v == "bottom" else 1 - y1
                out.append({"text": str(text), "h": h, "v": v, "x": round(float(x), 4),
                            "y": round(float(y), 4), "color": colour,
                            "size": int(min(max(tp.GetFontSize(), 9), 24))})
    return out


def scene_bundle(plotter: pv.Plotter, *, label: str = "", alt: str | None = None) -> dict:
    """The published form of a pyvista view: its vtk.js scene and its picture.

    Parameters
    ----------
    plotter : pyvista.Plotter
    label : str, optional
        A caption (HTML) shown under the scene.
    alt : str, optional
        The picture's text alternative; default "3D view (drag to turn it)".

    Returns
    -------
    dict
        The MIME bundle ``{SCENE_MIME: {"scenes": [base64 archive], "labels": [label],
        "slider": None, "alt": str, "png": base64 PNG, "size": [width, height],
        "overlays": [...]}}`` (``size``: pixels of the view; ``overlays``: its 2D texts,
        which the vtk.js scene leaves out); see :func:`export_scene`.
    """
    img = screenshot(plotter)
    bundle = {"scenes": [export_scene(plotter)], "labels": [str(label)], "slider": None,
              "alt": alt or "3D view (drag to turn it)", "png": _png_b64(img),
              "size": [int(img.shape[1]), int(img.shape[0])], "overlays": _overlays(plotter)}
    return {SCENE_MIME: bundle}


def _main_slider(view) -> str:
    """The slider a published view sweeps: its ``main``, its play slider, else the last."""
    names = list(view.sliders)
    main = getattr(view, "main", None)
    if main in view.sliders:
        return main
    play = getattr(view, "play", None)
    if play is not None:
        for n, w in view.sliders.items():
            if (getattr(w, "min", None), getattr(w, "max", None)) == (play.min, play.max):
                return n
    return names[-1]


def _positions(widget, count: int) -> list:
    """``count`` values over the widget's range, on its step grid, with its own value."""
    lo, hi, value = widget.min, widget.max, widget.value
    step = float(getattr(widget, "step", 0) or 0)
    vals = np.linspace(float(lo), float(hi), count)
    if step > 0:
        vals = lo + np.round((vals - lo) / step) * step
    integer = isinstance(value, (int, np.integer)) and not isinstance(value, bool)
    vals = np.unique(np.clip(np.append(vals, value), lo, hi))
    return [int(round(v)) for v in vals] if integer else [float(v) for v in vals]


def slider_scene_bundle(view, *, slider: str | None = None,
                        positions: int = SCENE_POSITIONS) -> dict:
    """The published form of a :class:`~animlib.viz.SliderView`: its scene at a few slider values.

    The main slider is moved through ``positions`` values over its range (plus its own
    value) as a person would (:meth:`~animlib.viz.SliderView.set`), the scene exported
    at each, then every slider is put back where it was (the view and its ``state`` are
    as before). The other sliders keep their values.

    Parameters
    ----------
    view : animlib.viz.SliderView
    slider : str, optional
        The slider to sweep; default the view's ``main`` slider (the one its published
        strip runs over), else the slider its play button drives, else the last one.
    positions : int
        How many values over the range (2 … 100), the view's own value added.

    Returns
    -------
    dict
        The MIME bundle ``{SCENE_MIME: {"scenes": [base64 archive per value], "labels":
        [the view's label (HTML) per value], "slider": {"name", "description", "values",
        "index"}, "alt", "png", "size", "overlays"}}``: ``index`` is the position of the
        view's own value (the scene shown first, and the picture ``png``); see
        :func:`scene_bundle`. A slider with no numeric range (a dropdown) is not swept:
        the bundle then holds the scene as it is, with the view's label, and no slider.

    Raises
    ------
    ValueError
        ``slider`` is not one of the view's sliders, or ``positions`` is not an integer
        in 2 … 100.
    """
    if isinstance(positions, bool) or not isinstance(positions, (int, np.integer)) \
            or not 2 <= positions <= 100:
        raise ValueError(f"positions: expected an integer in 2 … 100, got {positions!r}")
    name = _main_slider(view) if slider is None else slider
    if name not in view.sliders:
        raise ValueError(f"slider: {name!r} is not one of the sliders {list(view.sliders)}")
    widget = view.sliders[name]
    numeric = all(isinstance(getattr(widget, a, None), (int, float, np.number))
                  and not isinstance(getattr(widget, a), bool) for a in ("min", "max", "value"))
    if not numeric:
        return scene_bundle(view.plotter, label=str(view.label.value or ""))
    before = view.values
    values = _positions(widget, int(positions))
    scenes, labels = [], []
    try:
        for v in values:
            view.set(**{name: v})
            scenes.append(export_scene(view.plotter))
            labels.append(str(view.label.value or ""))
    finally:
        view.set(**before)
    desc = str(getattr(widget, "description", "") or name)
    bundle = {"scenes": scenes, "labels": labels,
              "slider": {"name": name, "description": desc, "values": values,
                         "index": values.index(before[name])},
              "alt": f"3D view at {desc} = {before[name]:g} (drag to turn it)",
              "png": _png_b64(view.image),
              "size": [int(view.image.shape[1]), int(view.image.shape[0])],
              "overlays": _overlays(view.plotter)}
    return {SCENE_MIME: bundle}
