"""The capstone's live view (lesson 14): the Fox driven by a speed slider over uneven ground.

* :func:`locomotion_view` -- a :class:`LocomotionView`: a pyvista scene of the skinned Fox and
  the ground under it, a speed slider, an LBS / DQS toggle and a play / pause button. In a
  live JupyterLab (:func:`animlib.viz.backend` ``"trame"``) the scene is the interactive
  trame view and a background loop on the kernel's event loop steps the controller and
  pushes a new picture every ``1 / fps`` s while it plays; the speed slider changes the
  motion while it plays, and the measured frame rate is shown in a label. Elsewhere (static
  backend) the same loop refreshes the picture, a PNG.
* :func:`walk_film` -- a fixed run of the controller rendered off-screen: a strip of frames
  (PNG) and a short animated GIF of the walk over the ground (:class:`Film`; both in
  :mod:`animlib.viz.locomotion_film`, available here too).

The controller is an :class:`animlib.locomotion.Locomotion` (anything with its ``step(dt,
speed) -> Frame``, ``character`` and ``ground``); the view only draws what it returns.
"""
from __future__ import annotations

import asyncio
import contextlib
import io
import threading
import time
from collections import deque

import numpy as np

from .scene import _interactive, make_plotter, pv
from .sliders import SliderView

__all__ = ["locomotion_view", "LocomotionView", "walk_film", "Film", "pipeline_text"]

FOX_COLOUR = "#d9895b"
GROUND_COLOUR = "#9cbf86"
#: camera offset from the Fox's root (model units: about centimetres), looking at it
CAMERA_OFFSET = np.array([240.0, 75.0, 110.0])
#: how far the camera looks above the root
CAMERA_LIFT = np.array([0.0, 22.0, 0.0])


def pipeline_text(timings: dict, *, html: bool = True) -> str:
    """The per-stage milliseconds of one frame as one line: ``sample 0.4 → blend 0.2 → …``.

    Parameters
    ----------
    timings : dict of str to float
        Milliseconds by stage name, in pipeline order (``Frame.timings``); a ``"total"``
        entry is the frame's total (default: the sum of the stages).
    html : bool
        Bold the costliest stage (HTML) or mark it with ``*`` (plain text).

    Returns
    -------
    str
    """
    stages = {k: float(v) for k, v in timings.items() if k != "total"}
    if not stages:
        return ""
    top = max(stages, key=stages.get)
    parts = []
    for k, ms in stages.items():
        s = f"{k} {ms:.2f}"
        parts.append((f"<b>{s}</b>" if html else f"{s}*") if k == top else s)
    total = float(timings.get("total", sum(stages.values())))
    return " → ".join(parts) + f" ms (total {total:.2f} ms)"


#: half the side of the square of ground drawn around the Fox, and its node spacing
GROUND_HALF, GROUND_STEP = 260.0, 10.0
#: the ground is drawn anew around the Fox when it has walked this far from the centre
GROUND_RECENTRE = 90.0


def _ground_polydata(ground, centre) -> pv.PolyData:
    """A PolyData of the ground's mesh on a square around ``centre`` (x, z)."""
    cx, cz = float(centre[0]), float(centre[1])
    verts, faces = ground.mesh(GROUND_STEP, extent=((cx - GROUND_HALF, cx + GROUND_HALF),
                                                    (cz - GROUND_HALF, cz + GROUND_HALF)))
    faces = np.asarray(faces, dtype=np.int64)
    cells = np.hstack([np.full((len(faces), 1), faces.shape[1]), faces]).ravel()
    return pv.PolyData(np.asarray(verts, dtype=np.float64), cells)


def _follow_ground(ground_poly, ground, frame, centre) -> np.ndarray:
    """Redraw the ground around the Fox when it walked far from ``centre``; the new centre."""
    root = _root_position(frame)
    if np.hypot(root[0] - centre[0], root[2] - centre[1]) < GROUND_RECENTRE:
        return centre
    new = np.array([root[0], root[2]])
    ground_poly.copy_from(_ground_polydata(ground, new))
    return new


def _root_position(frame) -> np.ndarray:
    """Where the camera looks: the first joint's world position of ``frame``."""
    jw = np.asarray(frame.joints_world)
    return jw[0, :3, 3].astype(float)


def _build_scene(ctrl, frame, window_size, interactive: bool):
    """The plotter, the Fox's PolyData, the ground's and the ground's centre, for ``frame``."""
    mesh = ctrl.character.mesh
    p = make_plotter(window_size, interactive=interactive)
    p.ren_win.SetMultiSamples(0)          # no MSAA: a software renderer draws faster
    cells = np.hstack([np.full((len(mesh.faces), 1), 3), mesh.faces]).ravel()
    fox = pv.PolyData(np.asarray(frame.vertices, dtype=np.float64).copy(), cells)
    p.add_mesh(fox, color=FOX_COLOUR, smooth_shading=False)
    root = _root_position(frame)
    centre = np.array([root[0], root[2]])
    ground = _ground_polydata(ctrl.ground, centre)
    p.add_mesh(ground, color=GROUND_COLOUR, show_edges=True, edge_color="#6f9a5c",
               line_width=0.5)
    _aim(p, frame)
    return p, fox, ground, centre


def _aim(plotter, frame) -> None:
    """Point the camera at the Fox from :data:`CAMERA_OFFSET` (it follows the Fox)."""
    root = _root_position(frame)
    cam = plotter.camera
    cam.focal_point = tuple(root + CAMERA_LIFT)
    cam.position = tuple(root + CAMERA_LIFT + CAMERA_OFFSET)
    cam.up = (0.0, 1.0, 0.0)
    plotter.renderer.ResetCameraClippingRange()


class LocomotionView(SliderView):
    """The Fox walking over the ground, driven by a speed slider (see :func:`locomotion_view`).

    Attributes
    ----------
    controller : animlib.locomotion.Locomotion
        What is drawn; stepped by :meth:`advance` and by the play loop.
    frame : animlib.locomotion.Frame
        The last frame drawn.
    playing : bool
        Whether the play loop runs.
    toggle : ipywidgets.ToggleButton
        Play / pause.
    fps_label : ipywidgets.HTML
        The measured frame rate while playing (``"… frames/s"``).
    fps : float
        The frame rate asked for.
    measured_fps : float
        Frames drawn per second over the last second of playing (0 before).
    frame_ms, pipeline_ms, picture_ms : float
        Mean milliseconds per played frame over the same window: in all, in the controller's
        pipeline, and drawing and sending the picture.

    The other attributes are those of :class:`animlib.viz.SliderView`; ``state["timings"]``
    holds the last frame's per-stage milliseconds.
    """

    def __init__(self, controller, *, speed: float, max_speed: float, fps: float,
                 window_size, jupyter_backend: str | None, settle: float, quality: int = 70,
                 ratio: float = 0.75):
        import ipywidgets as widgets

        self.controller = controller
        self.fps = float(fps)
        self.playing = False
        self.measured_fps = 0.0
        self.frame_ms = self.pipeline_ms = self.picture_ms = 0.0
        self._settle = float(settle)
        self._task = None
        self._ticks: deque = deque(maxlen=240)
        self._work: deque = deque(maxlen=240)
        self._last_step = None
        self._skinning = getattr(controller, "skinning", "dqs")
        self.quality = int(quality)
        self.ratio = float(ratio)
        self._still_quality = None
        self.frame = controller.step(1.0 / self.fps, float(speed))
        interactive = _interactive(jupyter_backend)
        p, self._fox, self._ground, self._centre = _build_scene(controller, self.frame,
                                                                window_size, interactive)
        sliders = {
            "speed": widgets.FloatSlider(value=float(speed), min=0.0, max=float(max_speed),
                                         step=max(float(max_speed) / 100.0, 1e-6),
                                         description="speed", readout_format=".0f",
                                         continuous_update=True),
            "skinning": widgets.ToggleButtons(options=["dqs", "lbs"], value=self._skinning,
                                              description="skinning"),
        }
        super().__init__(p, self._update_values, sliders, jupyter_backend=jupyter_backend,
                         state={"timings": dict(self.frame.timings)})
        self.toggle = widgets.ToggleButton(value=False, description="play", icon="play",
                                           tooltip="play / pause")
        self.fps_label = widgets.HTML(value="paused")
        self.toggle.observe(self._on_toggle, names="value")
        # names a page (or a person's stylesheet) can find the controls by
        self.toggle.add_class("animlib-play")
        self.fps_label.add_class("animlib-fps")
        self.sliders["speed"].add_class("animlib-speed")
        self.label.add_class("animlib-pipeline")
        # the play button and the frame rate above the sliders, in the framework's own box
        # (in site mode its display adds the published strip over the speed slider)
        self.widget.children = (widgets.HBox([self.toggle, self.fps_label]),
                                *self.widget.children)

    def _open_view(self):
        """The trame view with its menu folded (it would cover the top of the picture)."""
        if self.backend != "trame":
            return None
        from . import _headless

        try:
            _headless.configure(trame=True)
            with contextlib.redirect_stdout(io.StringIO()):  # trame's "Using wasm_dir"
                view = self.plotter.show(jupyter_backend="trame", return_viewer=True,
                                         jupyter_kwargs={"collapse_menu": True})
            self._viewer = getattr(view, "viewer", None)
            return view
        except Exception:  # trame cannot start here: fall back to pictures
            self.backend = "static"
            return None

    def _show_picture(self) -> None:
        if self._viewer is not None:
            self._push_image()
        else:
            super()._show_picture()

    def _on_change(self, change=None) -> None:
        # While playing the loop reads the speed slider every frame: a slider move needs
        # no picture of its own (a drag would otherwise render dozens in between).
        if self.playing and not self._hold:
            method = self.sliders["skinning"].value
            if method != self._skinning:
                self._set_skinning(method)
            return
        super()._on_change(change)

    # -- the slider callback ------------------------------------------------
    def _update_values(self, plotter, speed, skinning):
        if skinning != self._skinning:
            self._set_skinning(skinning)
        if not self.playing:
            # paused: let the controller follow the new speed for a moment, so the
            # picture shows the gait the slider asks for
            n = max(1, int(round(self._settle * self.fps)))
            for _ in range(n):
                self.frame = self.controller.step(1.0 / self.fps, float(speed))
            self._draw_frame()
        return self._caption()

    def _set_skinning(self, method: str) -> None:
        ctrl = self.controller
        if hasattr(ctrl, "set_skinning"):
            ctrl.set_skinning(method)
        else:
            ctrl.skinning = method
        self._skinning = method

    def _caption(self) -> str:
        f = self.frame
        w = np.round(np.asarray(f.ik_weight, dtype=float), 2)
        return (f"{self._skinning.upper()} · pelvis {float(f.pelvis_offset):+.1f} · IK weights "
                f"{w.tolist()}<br>{pipeline_text(f.timings)}")

    def _draw_frame(self) -> None:
        self._fox.points = np.asarray(self.frame.vertices, dtype=np.float64)
        self._centre = _follow_ground(self._ground, self.controller.ground, self.frame,
                                      self._centre)
        _aim(self.plotter, self.frame)
        self.state["timings"] = dict(self.frame.timings)

    # -- stepping and playing -----------------------------------------------
    def advance(self, seconds: float, speed: float | None = None) -> np.ndarray:
        """Step the controller ``seconds`` forward at ``1 / fps`` and redraw; return the picture.

        Parameters
        ----------
        seconds : float
            How long to walk (≥ one frame).
        speed : float, optional
            Move the speed slider first (default: keep its value).

        Returns
        -------
        numpy.ndarray, shape (H, W, 3), uint8
        """
        if speed is not None:
            self._hold = True
            try:
                self.sliders["speed"].value = float(speed)
            finally:
                self._hold = False
        n = max(1, int(round(float(seconds) * self.fps)))
        for _ in range(n):
            self.frame = self.controller.step(1.0 / self.fps, float(self.sliders["speed"].value))
        self._draw_frame()
        self.label.value = self._caption()
        self.image = self._render()
        self._show_picture()
        return self.image

    def _on_toggle(self, change) -> None:
        if change["new"]:
            self.start()
        else:
            self.stop()

    def start(self) -> None:
        """Start the play loop on the event loop that built the view (the kernel's, in Jupyter).

        Called from another thread (a widget message on a kernel subshell), the loop is
        started on that event loop's own thread: VTK's OpenGL context belongs to it.
        """
        if self.playing:
            return
        loop = self._loop
        if loop is None or loop.is_closed():
            self.fps_label.value = "no event loop to play on: use advance() instead"
            self.toggle.value = False
            return
        self.playing = True
        self.toggle.description, self.toggle.icon = "pause", "pause"
        self._ticks.clear()
        self._work.clear()
        self._last_step = None
        self._stream_quality(self.quality)
        if threading.get_ident() == self._thread:
            self._task = loop.create_task(self._play())
        else:
            loop.call_soon_threadsafe(lambda: setattr(self, "_task",
                                                      loop.create_task(self._play())))

    def stop(self) -> None:
        """Stop the play loop (the last frame stays)."""
        self.playing = False
        self.toggle.description, self.toggle.icon = "play", "play"
        if self.toggle.value:
            self.toggle.value = False

    def play_frame(self) -> float:
        """One frame of the play loop: step by the elapsed time, draw, show; its milliseconds.

        Returns
        -------
        float
            Milliseconds the frame took (pipeline and drawing).
        """
        t0 = time.perf_counter()
        dt = 1.0 / self.fps if self._last_step is None else min(t0 - self._last_step, 0.1)
        self._last_step = t0
        self.frame = self.controller.step(max(dt, 1e-4), float(self.sliders["speed"].value))
        t1 = time.perf_counter()
        self._draw_frame()
        if self._viewer is not None:
            self._push_image()
        else:
            self.image = self._render()
            self._show_picture()
        t2 = time.perf_counter()
        self._ticks.append(t2)
        self._work.append((t1 - t0, t2 - t1))
        self._measure()
        return 1e3 * (t2 - t0)

    def _stream_quality(self, quality: int | None) -> None:
        """Stream JPEG pictures of ``quality`` (0–100) at :attr:`ratio` of the view's size
        while playing; ``None`` puts back what the view had (a still picture at full quality
        and size). A software renderer's cost grows with the pixels: 0.75 of each side
        draws and encodes about half of them."""
        if self._viewer is None:
            return
        rw = self.plotter.render_window
        for v in self._viewer.views:
            helper = getattr(v, "_helper", None)
            if helper is None or not getattr(v.server, "protocol", None):
                continue
            try:
                if quality is None:
                    if self._still_quality is not None:
                        helper.set_image_quality(rw, **self._still_quality)
                else:
                    if self._still_quality is None:
                        self._still_quality = helper.get_current_image_quality(rw)
                    helper.set_image_quality(rw, int(quality), self.ratio)
            except Exception:  # an older trame without these calls: keep its quality
                pass

    def _push_image(self) -> None:
        """Send the new picture to the trame view(s): rendered here, streamed as an image.

        A trame view that can switch between server and client rendering updates both the
        image and the client's copy of the scene on ``update()`` (the whole mesh, serialised,
        every frame); while it renders on the server only the image is needed.
        """
        for v in self._viewer.views:
            key = getattr(v, "_VtkRemoteLocalView__mode_key", None)
            local = key is not None and v.server.state[key] == "local"
            if hasattr(v, "update_image") and not local:
                v.update_image()
            else:
                v.update()

    def _measure(self) -> None:
        ticks = [t for t in self._ticks if t >= self._ticks[-1] - 1.0]
        if len(ticks) >= 2 and ticks[-1] > ticks[0]:
            self.measured_fps = (len(ticks) - 1) / (ticks[-1] - ticks[0])
            work = np.array(list(self._work)[-len(ticks):])
            self.pipeline_ms, self.picture_ms = 1e3 * work.mean(axis=0)
            self.frame_ms = self.pipeline_ms + self.picture_ms
            self.fps_label.value = (f"<b>{self.measured_fps:.1f} frames/s</b> (a frame: "
                                    f"pipeline {self.pipeline_ms:.1f} ms + picture "
                                    f"{self.picture_ms:.1f} ms)")
            if len(self._ticks) % 5 == 0:
                self.label.value = self._caption()

    async def _play(self) -> None:
        period = 1.0 / self.fps
        due = time.perf_counter()
        try:
            while self.playing:
                try:
                    self.play_frame()
                except Exception as exc:      # nobody to raise to: show it and stop
                    self.fps_label.value = f"<b>stopped: {type(exc).__name__}: {exc}</b>"
                    self.playing = False
                    break
                due += period
                delay = due - time.perf_counter()
                if delay < -period:           # more than a frame late: start the pace anew
                    due = time.perf_counter()
                await asyncio.sleep(max(delay, 0.0))   # a little late: catch up next frame
        finally:
            self.playing = False
            if self.measured_fps and not self.fps_label.value.startswith("<b>stopped"):
                self.fps_label.value = f"paused (it played at {self.measured_fps:.1f} fps)"
            self._stream_quality(None)
            self.image = self._render()
            if self.toggle.value:
                self.toggle.value = False


def locomotion_view(controller, *, speed: float | None = None, max_speed: float | None = None,
                    fps: float = 30.0, window_size: tuple[int, int] = (480, 320),
                    jupyter_backend: str | None = None, settle: float = 0.3,
                    quality: int = 70, ratio: float = 0.75) -> LocomotionView:
    """A live view of ``controller``: speed slider, LBS / DQS toggle, play / pause, frame rate.

    Parameters
    ----------
    controller : animlib.locomotion.Locomotion
        Stepped by the view (``step(dt, speed)``); its ``character.mesh`` faces and its
        ``ground.mesh()`` are drawn.
    speed : float, optional
        The slider's first value (model units per second); default the slowest moving
        clip's natural speed (the Walk's).
    max_speed : float, optional
        The slider's end; default 1.25 × the fastest clip's natural speed (the Run's).
    fps : float
        Frames per second the play loop aims at.
    window_size : (int, int)
        Pixels.
    jupyter_backend : {"static", "trame"}, optional
        Default :func:`animlib.viz.backend` (trame in a live JupyterLab).
    settle : float
        Seconds the controller walks after a slider move while paused, so the picture shows
        the new gait.
    quality : int
        JPEG quality (1–100) of the pictures the trame view streams while playing.
    ratio : float
        Size of the streamed pictures while playing, as a fraction (0.1–1) of the view's
        (the browser scales them up); paused, the picture is full size and quality.

    Returns
    -------
    LocomotionView
        ``view.set(speed=...)`` moves the slider (paused) and returns the picture;
        ``view.advance(seconds)`` walks on; ``view.toggle`` plays and pauses.

    Raises
    ------
    ValueError
        If ``fps``, ``speed`` or ``max_speed`` is not a positive finite number (``speed``
        may be 0), ``speed > max_speed``, or ``quality`` / ``ratio`` is out of range.
    """
    char = controller.character
    natural = [char.gaits[c].speed for c in char.moving]
    if speed is None:
        speed = float(natural[0])
    if max_speed is None:
        max_speed = 1.25 * float(natural[-1])
    for name, v, zero_ok in (("fps", fps, False), ("speed", speed, True),
                             ("max_speed", max_speed, False), ("settle", settle, True)):
        v = float(v)
        if not np.isfinite(v) or v < 0 or (v == 0 and not zero_ok):
            raise ValueError(f"{name}: expected a positive finite number, got {v!r}")
    if float(speed) > float(max_speed):
        raise ValueError(f"speed: {speed!r} is above max_speed {max_speed!r}")
    if not 1 <= int(quality) <= 100:
        raise ValueError(f"quality: expected 1 to 100, got {quality!r}")
    if not 0.1 <= float(ratio) <= 1.0:
        raise ValueError(f"ratio: expected 0.1 to 1, got {ratio!r}")
    return LocomotionView(controller, speed=float(speed), max_speed=float(max_speed),
                          fps=float(fps), window_size=tuple(window_size),
                          jupyter_backend=jupyter_backend, settle=float(settle),
                          quality=int(quality), ratio=float(ratio))


# the film (a strip and a GIF) lives next door; its names are this module's too
from .locomotion_film import Film, walk_film  # noqa: E402
