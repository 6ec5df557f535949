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
"""
from __future__ import annotations

import asyncio
import contextlib
import io
import threading
from typing import Callable, Mapping

import numpy as np

from ._png import encode_png

__all__ = ["make_slider", "SliderBase", "SliderView", "SliderFigure"]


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

    def __init__(self, update: Callable[..., str | None], sliders: Mapping, *,
                 play: str | None = None, interval: int = 100, times=None,
                 state: dict | None = None):
        import ipywidgets as widgets

        self._update = update
        self.sliders = {k: make_slider(k, v) for k, v in sliders.items()}
        if play is not None and play not in self.sliders:
            raise ValueError(f"play: {play!r} is not one of the sliders {list(self.sliders)}")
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
        self.widget = widgets.VBox([*controls, self.label, self.picture])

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

    def _repr_mimebundle_(self, **kwargs):
        # The widget for live front ends, and a PNG for front ends without a
        # widget manager (nbconvert HTML, GitHub): the view is never blank.
        bundle = dict(self.widget._repr_mimebundle_(**kwargs) or {})
        bundle.setdefault("text/plain", f"{type(self).__name__}({', '.join(self.sliders)})")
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
    play, interval, times, state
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
                 interval: int = 100, times=None, state: dict | None = None):
        from . import scene

        self.plotter = plotter
        self.backend = jupyter_backend or scene.backend()
        self._viewer = None
        super().__init__(update, sliders, play=play, interval=interval, times=times,
                         state=state)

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

    def __init__(self, draw: Callable, sliders: Mapping, *, figsize=(6.0, 4.0), dpi=80):
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        self.figure = Figure(figsize=figsize, dpi=dpi, layout="constrained")
        FigureCanvasAgg(self.figure)
        self.ax = self.figure.add_subplot()
        super().__init__(draw, sliders)

    def _call_update(self, values):
        self.ax.clear()
        text = self._update(self.ax, **values)
        return text if isinstance(text, str) else None   # not the artists a draw returns

    def _render(self) -> np.ndarray:
        self.figure.canvas.draw()
        return np.asarray(self.figure.canvas.buffer_rgba())[..., :3].copy()
