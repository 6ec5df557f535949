"""One slider framework for every interactive picture of the lessons.

:class:`SliderBase` holds what every slider picture shares: the slider specs
(:func:`make_slider`), the ipywidgets construction (sliders, a label, the
picture, an optional play button), the update callback (moving a slider calls
it with every slider's value; its text goes under the sliders, its exception
too), the thread hand-over and the static rendering (the picture is an
``ipywidgets.Image`` refreshed from an off-screen render, so it works headless,
under nbval and in a real browser; a PNG fallback for front ends without
widgets).  Two renderers sit on top:

* :class:`SliderView` -- a pyvista scene, ``update(plotter, **values)``; with the
  trame backend the picture is the interactive trame view itself;
* :class:`SliderFigure` -- a matplotlib figure, ``draw(ax, **values)`` into a
  cleared axes (Agg, not pyplot: nothing leaks into the cell's other outputs).

Site mode (``ANIMLIB_SITE=1`` in the kernel's environment, set by the site builder
:mod:`animlib.lessons.site`): a displayed view adds to its MIME bundle a *strip*
(:data:`STRIP_MIME`, :meth:`SliderBase.strip`): the picture and the label at
~24 values of its main slider, which the published page scrubs with a range input
and no kernel.  A :class:`SliderView` also offers ``viz.scene.slider_scene_bundle``
(when that exists) the chance to add a vtk.js scene (``SCENE_MIME``); the strip is
published in any case as the fallback.
"""
from __future__ import annotations

import asyncio
import contextlib
import io
import numbers
import os
import threading
from typing import Callable, Mapping

import numpy as np

from ._png import encode_png

__all__ = ["make_slider", "SliderBase", "SliderView", "SliderFigure", "STRIP_MIME",
           "site_mode"]

#: The MIME type of a published strip (see :meth:`SliderBase.strip`).
STRIP_MIME = "application/vnd.animlib.strip+json"


def site_mode() -> bool:
    """True when the kernel runs for the site builder (``ANIMLIB_SITE=1``)."""
    return os.environ.get("ANIMLIB_SITE", "").strip().lower() in ("1", "true", "yes", "on")


def _is_range(w) -> bool:
    """A widget a strip can run over: a numeric slider or a selection slider."""
    if hasattr(w, "options") and hasattr(w, "index"):
        return len(w.options) > 0
    return all(hasattr(w, a) for a in ("min", "max", "value")) \
        and isinstance(w.value, numbers.Real) and not isinstance(w.value, bool)


def _strip_values(w, n: int) -> tuple[list, list[float], list[str], int]:
    """``(values, numbers, readouts, index)`` of ``n`` (about) positions of the slider ``w``.

    The current value is always one of them (``values[index]``), so the page opens
    on the picture the notebook showed.  Integer sliders with at most ``n`` values
    give them all; selection sliders their options (evenly thinned).
    """
    if hasattr(w, "options") and hasattr(w, "index"):        # SelectionSlider and kin
        labels = [str(x) for x in w._options_labels]
        count = len(labels)
        keep = np.unique(np.round(np.linspace(0, count - 1, min(n, count))).astype(int))
        keep = np.union1d(keep, [w.index]).astype(int)
        values = [w._options_values[i] for i in keep]
        nums = [float(v) if isinstance(v, numbers.Real) and not isinstance(v, bool)
                else float(i) for v, i in zip(values, keep, strict=True)]
        return values, nums, [labels[i] for i in keep], int(np.searchsorted(keep, w.index))
    lo, hi, cur = w.min, w.max, w.value
    fmt = getattr(w, "readout_format", "") or ""
    if isinstance(cur, numbers.Integral):
        if hi - lo + 1 <= n:
            grid = np.arange(lo, hi + 1)
        else:
            grid = np.unique(np.round(np.linspace(lo, hi, n)).astype(int))
        grid = np.union1d(grid, [cur]).astype(int)
        values = [int(v) for v in grid]
    else:
        grid = np.linspace(float(lo), float(hi), n)
        step = float(getattr(w, "step", 0) or 0)
        if step > 0:                                         # on the slider's own grid
            grid = np.clip(lo + np.round((grid - lo) / step) * step, lo, hi)
        grid = np.unique(np.round(np.append(grid, float(cur)), 12))
        if hasattr(w, "base"):                               # FloatLogSlider: exponents
            grid = np.unique(np.append(float(w.base) ** np.linspace(lo, hi, n), float(cur)))
        values = [float(v) for v in grid]
    index = int(np.argmin(np.abs(np.asarray(values, float) - float(cur))))
    try:
        readouts = [format(v, fmt) for v in values] if fmt else [str(v) for v in values]
    except (ValueError, TypeError):
        readouts = [str(v) for v in values]
    return values, [float(v) for v in values], readouts, index


_BOX = None


def _box_class():
    """``ipywidgets.VBox`` whose display carries its view's site bundles (``view.widget``)."""
    global _BOX
    if _BOX is None:
        import ipywidgets as widgets

        class ViewBox(widgets.VBox):
            """The view's box; in site mode its display adds the strip and the PNG."""

            def _repr_mimebundle_(self, **kwargs):
                bundle = dict(super()._repr_mimebundle_(**kwargs) or {})
                view = getattr(self, "_animlib_view", None)
                if view is not None and site_mode():
                    bundle.setdefault("text/plain", view._plain())
                    bundle["image/png"] = encode_png(view.image)
                    bundle.update(view._site_bundles())
                return bundle

        _BOX = ViewBox
    return _BOX


def make_slider(name: str, spec):
    """An ipywidgets value widget from a slider spec.

    Parameters
    ----------
    name : str
        The slider's name (its description when the spec has no label).
    spec : ipywidgets widget or tuple ``(min, max, value, step[, label])``
        A widget is returned as it is; a tuple makes a ``FloatSlider`` that
        updates on release (``continuous_update=False``).

    Returns
    -------
    ipywidgets.ValueWidget
    """
    import ipywidgets as widgets

    if not isinstance(spec, (tuple, list)):
        return spec                                 # a widget already
    if len(spec) not in (4, 5):
        raise ValueError(f"sliders[{name!r}]: expected (min, max, value, step[, label]), "
                         f"got {len(spec)} items")
    lo, hi, value, step = spec[:4]
    desc = spec[4] if len(spec) > 4 else name
    return widgets.FloatSlider(value=value, min=lo, max=hi, step=step, description=desc,
                               continuous_update=False, readout_format=".2f")


class SliderBase:
    """Sliders whose values go to an update callback, and the picture it makes.

    Subclasses are renderers: they say how the callback is called
    (:meth:`_call_update`) and how the picture is made (:meth:`_render`).

    Parameters
    ----------
    update : callable
        Called with the renderer's target first and every slider's value by
        name (``update(target, **values)``); may return a short text (HTML)
        shown under the sliders.
    sliders : mapping of str to widget or slider spec
        See :func:`make_slider`; the names are the keyword arguments of ``update``.
    play : str, optional
        The name of an integer slider to drive with an ``ipywidgets.Play`` button.
    interval : int
        Milliseconds between the play button's steps.
    times : array_like, optional
        The time (s) of each frame, for views that play frames.
    state : dict, optional
        The dict the callback fills (shared with the caller); default a new one.
    main : str, optional
        The slider a published strip runs over (:meth:`strip`); default the
        ``play`` slider, else the first numeric or selection slider.

    Attributes
    ----------
    sliders : dict of str to ipywidgets.ValueWidget
        The controls by name.
    label : ipywidgets.HTML
        The callback's text, or the error of an update a slider move caused.
    picture : ipywidgets.Widget
        What shows the picture: an ``ipywidgets.Image`` (or the trame view).
    widget : ipywidgets.VBox
        What the notebook displays: the play button, the sliders, the label, the picture.
    image : numpy.ndarray, shape (H, W, 3), uint8
        The last picture, for assertions in lessons.
    play : ipywidgets.Play or None
        The play button, when there is one.
    times : numpy.ndarray or None
        The time (s) of each frame, for views that play frames.
    state : dict
        What the view computed last, by name (documented by the function that
        builds the view, e.g. ``state["model"]``).
    main : str or None
        The slider of the published strip (``None``: no slider a strip can run over).

    Notes
    -----
    An exception in the callback raised by a slider move is shown in
    :attr:`label`; one raised by :meth:`set` or :meth:`redraw` propagates.
    Slider changes that arrive on another thread (JupyterLab can deliver widget
    messages on a kernel subshell) are handed to the thread and event loop that
    built the view: VTK's OpenGL context belongs to that thread.
    """

    sliders: dict
    label: object
    picture: object
    widget: object
    image: np.ndarray
    play: object | None
    times: np.ndarray | None
    state: dict

    #: Lay the sliders out in a wrapping row (figures) instead of a column (3D views).
    _row = False
    #: Positions of the main slider in a published strip (:meth:`strip`).
    strip_frames = 24

    def __init__(self, update: Callable[..., str | None], sliders: Mapping, *,
                 play: str | None = None, interval: int = 100, times=None,
                 state: dict | None = None, main: str | None = None):
        import ipywidgets as widgets

        self._update = update
        self.sliders = {k: make_slider(k, v) for k, v in sliders.items()}
        if play is not None and play not in self.sliders:
            raise ValueError(f"play: {play!r} is not one of the sliders {list(self.sliders)}")
        if main is not None and main not in self.sliders:
            raise ValueError(f"main: {main!r} is not one of the sliders {list(self.sliders)}")
        if main is None:
            ranged = [k for k, w in self.sliders.items() if _is_range(w)]
            main = play if play is not None else (ranged[0] if ranged else None)
        self.main = main
        self.label = widgets.HTML()
        self.image = np.zeros((1, 1, 3), np.uint8)
        self.times = None if times is None else np.asarray(times, dtype=float)
        self.state = {} if state is None else state
        self.play = None
        self._hold = False
        # VTK's OpenGL context belongs to the thread that made it; JupyterLab may deliver
        # widget messages on a kernel *subshell* thread (ipykernel >= 7), so changes from
        # another thread are handed to this thread's event loop.
        self._thread = threading.get_ident()
        try:
            self._loop = asyncio.get_running_loop()
        except RuntimeError:
            self._loop = None
        self._pending = False
        self._lock = threading.Lock()

        self._run_update()
        view = self._open_view()
        self.image = self._render()
        if view is None:
            view = widgets.Image(value=encode_png(self.image), format="png",
                                 width=int(self.image.shape[1]))
        self.picture = view
        for w in self.sliders.values():
            w.observe(self._on_change, names="value")
        controls = list(self.sliders.values())
        if self._row:
            controls = [widgets.HBox(controls, layout=widgets.Layout(flex_flow="row wrap"))]
        if play is not None:
            s = self.sliders[play]
            self.play = widgets.Play(value=s.value, min=s.min, max=s.max, step=1,
                                     interval=int(interval), description="play")
            widgets.jslink((self.play, "value"), (s, "value"))
            controls.insert(0, self.play)
        self.widget = _box_class()([*controls, self.label, self.picture])
        self.widget._animlib_view = self

    # -- the renderer's part -------------------------------------------------
    def _call_update(self, values: dict):
        """Call the update callback for ``values``; return its text."""
        raise NotImplementedError

    def _render(self) -> np.ndarray:
        """Render the picture; return ``(H, W, 3)`` ``uint8`` pixels."""
        raise NotImplementedError

    def _open_view(self):
        """An interactive widget to show instead of the image, or ``None``."""
        return None

    def _show_picture(self) -> None:
        self.picture.value = encode_png(self.image)

    # -- shared --------------------------------------------------------------
    @property
    def values(self) -> dict:
        """Current slider values by name."""
        return {k: w.value for k, w in self.sliders.items()}

    def _run_update(self) -> None:
        text = self._call_update(self.values)
        self.label.value = "" if text is None else str(text)

    def redraw(self) -> np.ndarray:
        """Run the callback for the current values, refresh the picture, return it.

        Returns
        -------
        numpy.ndarray, shape (H, W, 3), uint8
        """
        self._run_update()
        self.image = self._render()
        self._show_picture()
        return self.image

    def _on_change(self, change=None) -> None:
        if self._hold:
            return
        if threading.get_ident() != self._thread and self._loop is not None \
                and not self._loop.is_closed():
            with self._lock:                 # coalesce a burst of key presses
                if self._pending:
                    return
                self._pending = True
            self._loop.call_soon_threadsafe(self._scheduled_redraw)
            return
        self._safe_redraw()

    def _scheduled_redraw(self) -> None:
        with self._lock:
            self._pending = False
        self._safe_redraw()

    def _safe_redraw(self) -> None:
        # A slider callback has nobody to raise to: show the error under the sliders.
        try:
            self.redraw()
        except Exception as exc:
            self.label.value = f"<b>update failed: {type(exc).__name__}: {exc}</b>"

    def set(self, **values) -> np.ndarray:
        """Move sliders programmatically (as a person would), redraw once, return the picture.

        Parameters
        ----------
        **values
            New values by slider name.

        Returns
        -------
        numpy.ndarray, shape (H, W, 3), uint8

        Raises
        ------
        ValueError
            If a name is not one of the sliders.
        """
        for k in values:
            if k not in self.sliders:
                raise ValueError(f"values: unknown slider {k!r}; sliders are {list(self.sliders)}")
        self._hold = True
        try:
            for k, v in values.items():
                self.sliders[k].value = v
        finally:
            self._hold = False
        return self.redraw()

    def strip(self, n: int | None = None) -> dict | None:
        """The picture and the label at ``n`` positions of the main slider: a published strip.

        Each position is set as a person would (:meth:`set`), so the frames and
        labels are exactly what the live view shows there; the sliders are put
        back afterwards (the view and :attr:`state` are as before).

        Parameters
        ----------
        n : int, optional
            About how many positions (default :attr:`strip_frames`, 2 … 200);
            integer sliders with fewer values give them all, the current value is
            always one of them.

        Returns
        -------
        dict or None
            The :data:`STRIP_MIME` bundle ``{"frames": [PNG base64, ...], "labels":
            [HTML str, ...], "slider": {"name", "values": [float, ...], "readouts":
            [str, ...], "index": int}, "alt": str}`` (``index``: the current
            position); ``None`` when the view has no slider a strip can run over.

        Raises
        ------
        ValueError
            ``n`` is out of range.
        Exception
            Whatever the callback raises at one of the positions (after the
            sliders are put back).
        """
        import base64

        n = self.strip_frames if n is None else n
        if isinstance(n, bool) or not isinstance(n, numbers.Integral) or not 2 <= n <= 200:
            raise ValueError(f"n: expected an integer in 2 … 200, got {n!r}")
        if self.main is None:
            return None
        w = self.sliders[self.main]
        values, nums, readouts, index = _strip_values(w, int(n))
        initial = w.value
        frames, labels = [], []
        try:
            for v in values:
                self.set(**{self.main: v})
                frames.append(base64.b64encode(encode_png(self.image)).decode("ascii"))
                labels.append(str(self.label.value))
        finally:
            self.set(**{self.main: initial})
        name = str(getattr(w, "description", "") or self.main)
        return {"frames": frames, "labels": labels,
                "slider": {"name": name, "values": nums, "readouts": readouts, "index": index},
                "alt": f"{type(self).__name__}: the picture at {len(values)} values of "
                       f"{name} from {readouts[0]} to {readouts[-1]}"}

    def _site_bundles(self) -> dict:
        """The site-mode MIME bundles besides the PNG (the strip)."""
        s = self.strip()
        return {} if s is None else {STRIP_MIME: s}

    def _plain(self) -> str:
        return f"{type(self).__name__}({', '.join(self.sliders)})"

    def _repr_mimebundle_(self, **kwargs):
        # The widget for live front ends, and a PNG for front ends without a
        # widget manager (nbconvert HTML, GitHub): the view is never blank.
        # In site mode the box adds the strip (and the PNG) itself.
        bundle = dict(self.widget._repr_mimebundle_(**kwargs) or {})
        bundle.setdefault("text/plain", self._plain())
        bundle["image/png"] = encode_png(self.image)
        return bundle


class SliderView(SliderBase):
    """Sliders that change a pyvista scene, and the scene's picture.

    Moving a slider calls ``update(plotter, **values)`` with the current value
    of every slider; the callback changes actors (e.g. ``actor.user_matrix``)
    and may return a short text shown under the sliders.  Then the picture is
    refreshed: with the ``"static"`` backend a new off-screen screenshot goes
    into the ``ipywidgets.Image``; with ``"trame"`` the interactive view is
    updated (and the mouse still rotates it).

    Parameters
    ----------
    plotter : pyvista.Plotter
        The scene (see :func:`animlib.viz.make_plotter`).
    update : callable
        ``update(plotter, **values) -> str | None``.
    sliders : mapping of str to widget or slider spec
        See :func:`make_slider`.
    jupyter_backend : {"static", "trame"}, optional
        Default :func:`animlib.viz.backend`.
    play, interval, times, state, main
        See :class:`SliderBase`.

    Attributes
    ----------
    plotter : pyvista.Plotter
        The scene.
    backend : str
        ``"static"`` or ``"trame"`` (``"static"`` when trame could not start).

    The other attributes (``sliders``, ``label``, ``picture``, ``widget``,
    ``image``, ``play``, ``times``, ``state``) are those of :class:`SliderBase`.
    """

    plotter: object
    backend: str

    def __init__(self, plotter, update: Callable[..., str | None], sliders: Mapping, *,
                 jupyter_backend: str | None = None, play: str | None = None,
                 interval: int = 100, times=None, state: dict | None = None,
                 main: str | None = None):
        from . import scene

        self.plotter = plotter
        self.backend = jupyter_backend or scene.backend()
        self._viewer = None
        super().__init__(update, sliders, play=play, interval=interval, times=times,
                         state=state, main=main)

    def _site_bundles(self) -> dict:
        """The strip, and the vtk.js scene when :mod:`animlib.viz.scene` offers one."""
        from . import scene

        bundles = super()._site_bundles()
        make = getattr(scene, "slider_scene_bundle", None)
        extra = make(self) if make is not None else None
        if extra:
            bundles.update(extra)
        return bundles

    def _call_update(self, values):
        return self._update(self.plotter, **values)

    def _render(self) -> np.ndarray:
        from .scene import screenshot

        return screenshot(self.plotter)

    def _open_view(self):
        if self.backend != "trame":
            return None
        from . import _headless

        try:
            _headless.configure(trame=True)
            with contextlib.redirect_stdout(io.StringIO()):  # trame's "Using wasm_dir"
                view = self.plotter.show(jupyter_backend="trame", return_viewer=True)
            self._viewer = getattr(view, "viewer", None)
            return view
        except Exception:  # trame cannot start here: fall back to pictures
            self.backend = "static"
            return None

    def _show_picture(self) -> None:
        if self._viewer is not None:
            self._viewer.update()
        elif hasattr(self.picture, "format"):
            super()._show_picture()


class SliderFigure(SliderBase):
    """Sliders that redraw a matplotlib figure shown as an image widget.

    Parameters
    ----------
    draw : callable ``(ax, **values) -> str | None``
        Draws the picture for the current slider values into a cleared axes;
        may return a short text shown under the sliders.
    sliders : mapping of str to widget or slider spec
        See :func:`make_slider`.
    figsize : (float, float), optional
        Inches.
    dpi : int, optional
    main : str, optional
        See :class:`SliderBase`.

    Attributes
    ----------
    figure : matplotlib.figure.Figure
        Rendered with Agg (not pyplot), so nothing leaks into the cell's other outputs.
    ax : matplotlib.axes.Axes
        The axes ``draw`` draws into.

    The other attributes are those of :class:`SliderBase`.
    """

    figure: object
    ax: object
    _row = True

    def __init__(self, draw: Callable, sliders: Mapping, *, figsize=(6.0, 4.0), dpi=80,
                 main: str | None = None):
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        self.figure = Figure(figsize=figsize, dpi=dpi, layout="constrained")
        FigureCanvasAgg(self.figure)
        self.ax = self.figure.add_subplot()
        super().__init__(draw, sliders, main=main)

    def _call_update(self, values):
        self.ax.clear()
        text = self._update(self.ax, **values)
        return text if isinstance(text, str) else None   # not the artists a draw returns

    def _render(self) -> np.ndarray:
        self.figure.canvas.draw()
        return np.asarray(self.figure.canvas.buffer_rgba())[..., :3].copy()
