"""3D views for the lessons, drawn with pyvista.

The module is organised in sections, one per topic; later lessons add their
own section at the end and name their functions after what they draw.

* **Showing** -- :func:`backend` picks the Jupyter backend (``"static"`` in CI
  and headless runs, ``"trame"`` in a live JupyterLab so a person can rotate the
  view), :func:`make_plotter`, :func:`show`, :func:`screenshot`, :func:`to_png`.
* **Sliders** -- :class:`SliderView`: ipywidgets sliders that change a pyvista
  scene.  The picture is an ``ipywidgets.Image`` refreshed from an off-screen
  screenshot (works headless, in nbval and in a real browser) or, with the
  trame backend, the interactive trame view itself.
* **Skinning** (lessons 11, 12) -- :func:`skinned_polydata`, :func:`weights_view`
  (weights painted on the mesh), :func:`skinning_comparison` (methods side by side
  with one slider), :func:`skinned_player` (a glTF character playing a clip).
* **Rotations** (lessons 01, 02) -- :func:`airplane` (an asymmetric test
  subject), :func:`rotated_object`, :func:`set_rotation`, :func:`frames`,
  :func:`rotation_explorer`, :func:`interpolation_explorer`.

Conventions: rotations are given either as unit quaternions ``(..., 4)`` in
``(w, x, y, z)`` order or as rotation matrices ``(..., 3, 3)`` acting on column
vectors (``v' = R v``); angles are radians in the API and degrees only in
slider labels.

With the trame backend the views are rendered in the kernel and streamed as
images (no VTK WebAssembly needed), so ``VTK_WASM_DIR_OVERRIDE`` is pointed at
an empty folder when unset, to stop trame from downloading WebAssembly.

Headless rendering needs ``VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow`` on a
Linux machine without a display; this module sets it (if unset) on import when
neither ``DISPLAY`` nor ``WAYLAND_DISPLAY`` is present.
"""
from __future__ import annotations

import asyncio
import contextlib
import io
import os
import sys
import tempfile
import threading
from typing import Callable, Mapping

import numpy as np

from ._validate import as_float_array

if sys.platform.startswith("linux") and not (
    os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
):
    os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")

import pyvista as pv  # noqa: E402

__all__ = [
    "backend",
    "make_plotter",
    "show",
    "screenshot",
    "to_png",
    "SliderView",
    "airplane",
    "as_matrix",
    "rotated_object",
    "set_axis",
    "set_rotation",
    "frames",
    "frames_mesh",
    "rotation_explorer",
    "interpolation_explorer",
]

#: Axis colours used by every frame drawing: x red, y green, z blue.
AXIS_COLORS = np.array([[220, 50, 47], [60, 160, 60], [38, 110, 210]], dtype=np.uint8)

_TRUE = {"1", "true", "yes", "on"}


# --------------------------------------------------------------------------
# Showing
# --------------------------------------------------------------------------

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

    Returns
    -------
    object
        Whatever :meth:`pyvista.Plotter.show` returns (``None`` in a notebook),
        or the ``(H, W, 3)`` screenshot outside IPython.
    """
    if not _in_ipython():
        return screenshot(plotter)
    chosen = jupyter_backend or backend()
    if chosen == "trame":
        _prepare_trame()
    return plotter.show(jupyter_backend=chosen, **kwargs)


def _prepare_trame() -> None:
    # The views render on the server (in the kernel) and stream images, so trame's
    # VTK WebAssembly is not needed; without an override folder trame tries to
    # download it at start-up, which prints a traceback on an offline machine.
    os.environ.setdefault("VTK_WASM_DIR_OVERRIDE", tempfile.mkdtemp(prefix="animlib-vtk-wasm-"))


def _in_ipython() -> bool:
    try:
        from IPython import get_ipython
    except ImportError:  # pragma: no cover - IPython comes with jupyter
        return False
    return get_ipython() is not None


def screenshot(plotter: pv.Plotter) -> np.ndarray:
    """Render ``plotter`` and return its picture.

    Returns
    -------
    numpy.ndarray
        ``(H, W, 3)`` ``uint8`` RGB image.
    """
    plotter.render()  # a fresh frame before every screenshot (pyvista pitfall)
    img = plotter.screenshot(return_img=True)
    return np.asarray(img)[..., :3].astype(np.uint8, copy=False)


def to_png(img: np.ndarray) -> bytes:
    """Encode an ``(H, W, 3)`` or ``(H, W, 4)`` ``uint8`` image as PNG bytes."""
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(img)).save(buf, format="PNG")
    return buf.getvalue()


# --------------------------------------------------------------------------
# Sliders
# --------------------------------------------------------------------------

class SliderView:
    """ipywidgets sliders that change a pyvista scene, and the scene's picture.

    Moving a slider calls ``update(plotter, **values)`` with the current value
    of every slider; the callback changes actors (e.g. ``actor.user_matrix``)
    and may return a short text shown under the sliders.  Then the picture is
    refreshed:

    * ``"static"`` backend: a new off-screen screenshot goes into an
      ``ipywidgets.Image`` -- visible as a changed image in the page, also in a
      headless browser;
    * ``"trame"`` backend: the interactive trame view is updated, and the mouse
      still rotates it.

    Parameters
    ----------
    plotter : pyvista.Plotter
        The scene (see :func:`make_plotter`).
    update : callable
        ``update(plotter, **values) -> str | None``.
    sliders : mapping of str to ipywidgets.Widget
        Named value widgets (``FloatSlider``...); the names are the keyword
        arguments of ``update``.
    jupyter_backend : str, optional
        ``"static"`` or ``"trame"``; default :func:`backend`.

    An exception in ``update`` raised by a slider move is shown under the
    sliders; one raised by :meth:`set` propagates.  Slider changes that arrive on
    another thread (JupyterLab can deliver widget messages on a kernel subshell)
    are rendered on the thread and event loop that built the view, because VTK's
    OpenGL context belongs to that thread.

    Attributes
    ----------
    widget : ipywidgets.VBox
        What the notebook displays.
    image : numpy.ndarray
        The last picture (``(H, W, 3)`` ``uint8``), for assertions in lessons.
    """

    def __init__(self, plotter: pv.Plotter, update: Callable[..., str | None],
                 sliders: Mapping[str, object], *, jupyter_backend: str | None = None):
        import ipywidgets as widgets

        # VTK's OpenGL context belongs to the thread that made it.  JupyterLab may
        # deliver widget messages on a kernel *subshell* thread (ipykernel >= 7);
        # rendering there corrupts the picture and can kill the kernel.  So slider
        # changes from another thread are handed to this thread's event loop.
        self._thread = threading.get_ident()
        try:
            self._loop = asyncio.get_running_loop()
        except RuntimeError:
            self._loop = None
        self._pending = False
        self._lock = threading.Lock()
        self.plotter = plotter
        self._update = update
        self.sliders = dict(sliders)
        self.backend = jupyter_backend or backend()
        self.label = widgets.HTML()
        self.image = np.zeros((1, 1, 3), np.uint8)
        self._viewer = None
        self._run_update()
        view = None
        if self.backend == "trame":
            try:
                _prepare_trame()
                with contextlib.redirect_stdout(io.StringIO()):  # trame's "Using wasm_dir"
                    view = plotter.show(jupyter_backend="trame", return_viewer=True)
                self._viewer = getattr(view, "viewer", None)
            except Exception:  # trame cannot start here: fall back to pictures
                self.backend, view = "static", None
        self.image = screenshot(plotter)
        if view is None:
            view = widgets.Image(value=to_png(self.image), format="png",
                                 width=int(self.image.shape[1]))
        self._view = view
        for w in self.sliders.values():
            w.observe(self._on_change, names="value")
        self.widget = widgets.VBox([*self.sliders.values(), self.label, view])

    @property
    def values(self) -> dict:
        """Current slider values by name."""
        return {k: w.value for k, w in self.sliders.items()}

    def _run_update(self) -> None:
        text = self._update(self.plotter, **self.values)
        self.label.value = "" if text is None else str(text)

    def _on_change(self, _change=None) -> None:
        if threading.get_ident() != self._thread and self._loop is not None \
                and not self._loop.is_closed():
            with self._lock:                 # coalesce a burst of key presses
                if self._pending:
                    return
                self._pending = True
            self._loop.call_soon_threadsafe(self._scheduled_refresh)
            return
        self._safe_refresh()

    def _scheduled_refresh(self) -> None:
        with self._lock:
            self._pending = False
        self._safe_refresh()

    def _safe_refresh(self) -> None:
        # A slider callback has nobody to raise to: show the error under the sliders.
        try:
            self._refresh()
        except Exception as exc:
            self.label.value = f"<b>update failed: {type(exc).__name__}: {exc}</b>"

    def _refresh(self) -> None:
        self._run_update()
        self.image = screenshot(self.plotter)
        if self._viewer is not None:
            self._viewer.update()
        elif hasattr(self._view, "format"):
            self._view.value = to_png(self.image)

    def set(self, **values) -> np.ndarray:
        """Move sliders programmatically (as a person would) and return the picture.

        Raises
        ------
        ValueError
            If a name is not one of the sliders.
        """
        for k in values:
            if k not in self.sliders:
                raise ValueError(f"values: unknown slider {k!r}; sliders are {list(self.sliders)}")
        for w in self.sliders.values():
            w.unobserve(self._on_change, names="value")
        try:
            for k, v in values.items():
                self.sliders[k].value = v
        finally:
            for w in self.sliders.values():
                w.observe(self._on_change, names="value")
        self._refresh()
        return self.image

    def _repr_mimebundle_(self, **kwargs):
        # The widget for live front ends, and a PNG for front ends without a
        # widget manager (nbconvert HTML, GitHub): the view is never blank.
        bundle = self.widget._repr_mimebundle_(**kwargs) or {}
        bundle = dict(bundle)
        bundle.setdefault("text/plain", f"SliderView({', '.join(self.sliders)})")
        bundle["image/png"] = to_png(self.image)
        return bundle


# --------------------------------------------------------------------------
# Rotations (lessons 01 and 02)
# --------------------------------------------------------------------------

def airplane() -> pv.PolyData:
    """A small toy airplane: an asymmetric subject that shows any rotation.

    Nose along +x, left wing along +y, tail fin up +z, about 2 units long and
    centred on the origin.  Cell data ``"rgb"`` (``uint8``, (n_cells, 3))
    colours the parts: body grey, wings blue, fin red, nose yellow.

    Returns
    -------
    pyvista.PolyData
    """
    parts = [
        (pv.Box((-1.0, 0.8, -0.12, 0.12, -0.12, 0.12)), (150, 150, 150)),   # body
        (pv.Cone(center=(0.95, 0, 0), direction=(1, 0, 0), height=0.3,
                 radius=0.12, resolution=16), (235, 190, 30)),              # nose
        (pv.Box((-0.1, 0.25, -1.0, 1.0, -0.03, 0.03)), (38, 110, 210)),     # wings
        (pv.Box((-0.95, -0.75, -0.35, 0.35, -0.02, 0.02)), (38, 110, 210)),  # tailplane
        (pv.Box((-1.0, -0.75, -0.02, 0.02, 0.1, 0.55)), (220, 50, 47)),     # fin
    ]
    meshes = []
    for mesh, rgb in parts:
        mesh = mesh.triangulate()
        mesh.cell_data["rgb"] = np.tile(np.array(rgb, np.uint8), (mesh.n_cells, 1))
        meshes.append(mesh)
    return pv.merge(meshes)


def as_matrix(rotation, name: str = "rotation") -> np.ndarray:
    """Return rotation matrices ``(..., 3, 3)`` from quaternions or matrices.

    Parameters
    ----------
    rotation : array_like, shape (..., 4) or (..., 3, 3)
        Unit quaternions ``(w, x, y, z)`` or rotation matrices (column vectors).
    name : str
        The argument's name for error messages.

    Raises
    ------
    ValueError
        If the shape is neither ``(..., 4)`` nor ``(..., 3, 3)``, or values are
        not finite (unit-ness of quaternions is checked by
        :func:`animlib.quaternion.to_matrix`).
    """
    a = as_float_array(rotation, name)
    if a.ndim >= 1 and a.shape[-1] == 4:
        from . import quaternion as quat

        return quat.to_matrix(a)
    if a.ndim >= 2 and a.shape[-2:] == (3, 3):
        return a
    raise ValueError(f"{name}: expected a quaternion (..., 4) or a matrix (..., 3, 3), "
                     f"got shape {a.shape}")


def _homogeneous(m: np.ndarray, translation=None) -> np.ndarray:
    h = np.zeros(m.shape[:-2] + (4, 4))
    h[..., :3, :3] = m
    h[..., 3, 3] = 1.0
    if translation is not None:
        h[..., :3, 3] = translation
    return h


def _world_axes(p: pv.Plotter, length: float = 1.6) -> None:
    p.add_mesh(frames_mesh(np.eye(3)[None], scale=length), scalars="rgb", rgb=True,
               line_width=2, name="world_axes")


def rotated_object(rotation=None, *, axis=None, plotter: pv.Plotter | None = None,
                   mesh: pv.PolyData | None = None, ghost: bool = True,
                   window_size: tuple[int, int] = (480, 360)) -> pv.Plotter:
    """A scene with ``mesh`` rotated by ``rotation``, its rest pose as a ghost.

    Parameters
    ----------
    rotation : array_like, shape (4,) or (3, 3), optional
        Unit quaternion ``(w, x, y, z)`` or rotation matrix; default identity.
    axis : array_like, shape (3,), optional
        Rotation axis to draw as a black line through the origin.
    plotter : pyvista.Plotter, optional
        Draw into this plotter; default a new one (:func:`make_plotter`).
    mesh : pyvista.PolyData, optional
        The subject; default :func:`airplane`.  Cell data ``"rgb"`` colours it.
    ghost : bool, optional
        Draw the unrotated mesh as a translucent grey ghost (default true).

    Returns
    -------
    pyvista.Plotter
        The actors are named ``"object"``, ``"ghost"``, ``"axis"`` and
        ``"world_axes"`` (``plotter.actors[name]``); change the rotation with
        :func:`set_rotation`.
    """
    p = plotter if plotter is not None else make_plotter(window_size)
    mesh = airplane() if mesh is None else mesh
    if ghost:
        p.add_mesh(mesh.copy(), color="lightgrey", opacity=0.25, name="ghost")
    kw = {"scalars": "rgb", "rgb": True} if "rgb" in mesh.cell_data else {"color": "orange"}
    p.add_mesh(mesh, name="object", smooth_shading=False, **kw)
    _world_axes(p)
    if axis is not None:
        set_axis(p, axis)
    set_rotation(p, np.eye(3) if rotation is None else rotation)
    p.camera_position = [(3.0, -3.6, 2.2), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0)]
    return p


def set_axis(plotter: pv.Plotter, axis, length: float = 2.0) -> None:
    """Draw (or move) the rotation-axis line of a :func:`rotated_object` scene.

    Raises
    ------
    ValueError
        If ``axis`` is not a finite, non-zero 3-vector.
    """
    a = as_float_array(axis, "axis", trailing=(3,))
    n = float(np.linalg.norm(a))
    if n == 0.0:
        raise ValueError("axis: the rotation axis must not be the zero vector")
    a = a / n * length
    plotter.add_mesh(pv.Line(-a, a), color="black", line_width=4, name="axis")


def set_rotation(plotter: pv.Plotter, rotation, name: str = "object") -> None:
    """Rotate the actor ``name`` of ``plotter`` to ``rotation`` (quaternion or matrix)."""
    m = as_matrix(rotation)
    if m.shape != (3, 3):
        raise ValueError(f"rotation: expected one rotation, got shape {m.shape}")
    plotter.actors[name].user_matrix = _homogeneous(m)


def frames_mesh(rotations, positions=None, *, scale: float = 1.0) -> pv.PolyData:
    """Line segments of the coordinate frames of many rotations, in one mesh.

    Frame ``i`` is three segments from ``positions[i]`` along the columns of
    ``R_i`` (the rotated x, y, z axes), coloured red, green, blue.  Built in one
    vectorised pass, no loop over frames.

    Parameters
    ----------
    rotations : array_like, shape (N, 4) or (N, 3, 3)
        Unit quaternions ``(w, x, y, z)`` or rotation matrices.
    positions : array_like, shape (N, 3), optional
        Frame origins; default all at the origin.
    scale : float, optional
        Axis length.

    Returns
    -------
    pyvista.PolyData
        ``3 N`` line cells with cell data ``"rgb"`` and ``"frame"`` (its index).
    """
    m = as_matrix(rotations, "rotations")
    if m.ndim == 2:
        m = m[None]
    m = m.reshape(-1, 3, 3)
    n = m.shape[0]
    if positions is None:
        pos = np.zeros((n, 3))
    else:
        pos = as_float_array(positions, "positions", trailing=(3,)).reshape(-1, 3)
        if pos.shape[0] != n:
            raise ValueError(f"positions: expected {n} positions, got {pos.shape[0]}")
    tips = pos[:, None, :] + scale * np.swapaxes(m, -1, -2)     # (N, 3 axes, 3)
    points = np.concatenate([pos, tips.reshape(-1, 3)])          # origins first
    origin_idx = np.repeat(np.arange(n), 3)
    tip_idx = n + np.arange(3 * n)
    lines = np.column_stack([np.full(3 * n, 2), origin_idx, tip_idx]).ravel()
    poly = pv.PolyData(points, lines=lines)
    poly.cell_data["rgb"] = np.tile(AXIS_COLORS, (n, 1))
    poly.cell_data["frame"] = origin_idx
    return poly


def frames(rotations, positions=None, *, plotter: pv.Plotter | None = None,
           scale: float = 1.0, line_width: float = 3.0, name: str = "frames",
           window_size: tuple[int, int] = (480, 360)) -> pv.Plotter:
    """Draw coordinate frames (red x, green y, blue z) of many rotations.

    Parameters are those of :func:`frames_mesh`, plus the plotter to draw into
    (default a new one) and the actor ``name`` (drawing again under the same
    name replaces the frames).

    Returns
    -------
    pyvista.Plotter
    """
    p = plotter if plotter is not None else make_plotter(window_size)
    p.add_mesh(frames_mesh(rotations, positions, scale=scale), scalars="rgb", rgb=True,
               line_width=line_width, name=name)
    return p


def rotation_explorer(axis=(0.0, 0.0, 1.0), angle: float = np.pi / 3, *,
                      window_size: tuple[int, int] = (480, 360),
                      jupyter_backend: str | None = None) -> SliderView:
    """The toy airplane rotated about an axis, with axis and angle sliders.

    The sliders are the axis components x, y, z (the axis is normalised; the
    zero vector is reported, not drawn) and the angle in degrees.  The rotation
    is the quaternion ``(cos φ/2, a sin φ/2)`` of the lecture's "Kvaterniony".

    Parameters
    ----------
    axis : array_like, shape (3,)
        Initial axis (need not be unit).
    angle : float
        Initial angle in radians.

    Returns
    -------
    SliderView
    """
    import ipywidgets as widgets

    from . import quaternion as quat

    ax = as_float_array(axis, "axis", trailing=(3,))
    kw = {"min": -1.0, "max": 1.0, "step": 0.05, "continuous_update": False}
    sliders = {
        "x": widgets.FloatSlider(value=float(ax[0]), description="axis x", **kw),
        "y": widgets.FloatSlider(value=float(ax[1]), description="axis y", **kw),
        "z": widgets.FloatSlider(value=float(ax[2]), description="axis z", **kw),
        "degrees": widgets.FloatSlider(value=float(np.degrees(angle)), min=-180, max=180,
                                       step=1, description="angle °",
                                       continuous_update=False),
    }
    p = rotated_object(axis=ax if np.any(ax) else None, window_size=window_size,
                       plotter=make_plotter(window_size, interactive=_interactive(jupyter_backend)))

    def update(p, x, y, z, degrees):
        a = np.array([x, y, z])
        if not np.any(a):
            return "<b>the axis is the zero vector: choose a direction</b>"
        q = quat.from_axis_angle(a / np.linalg.norm(a), np.radians(degrees))
        set_axis(p, a)
        set_rotation(p, q)
        w, qx, qy, qz = q
        return f"q = ({w:.3f}, {qx:.3f}, {qy:.3f}, {qz:.3f})"

    return SliderView(p, update, sliders, jupyter_backend=jupyter_backend)


def _interactive(jupyter_backend: str | None) -> bool:
    return (jupyter_backend or backend()) == "trame"


def interpolation_explorer(q0, q1, *, methods=("slerp", "nlerp"), shortest: bool = True,
                           n_trail: int = 21, window_size: tuple[int, int] = (480, 360),
                           jupyter_backend: str | None = None) -> SliderView:
    """Interpolated frames between two rotations, with a t slider.

    Draws the end frames thin, the trail of ``n_trail`` interpolated frames
    (small, with the first method) and the frame at the slider's ``t`` for
    every method, side by side along y so they can be compared.

    Parameters
    ----------
    q0, q1 : array_like, shape (4,)
        Unit quaternions ``(w, x, y, z)``.
    methods : sequence of str
        Names of functions in :mod:`animlib.quaternion` with the signature
        ``f(p, q, t, shortest=...)`` (``"slerp"``, ``"nlerp"``).
    shortest : bool
        Passed to the interpolation (the double cover: q and -q).

    Returns
    -------
    SliderView
        Its label shows the angle from ``q0`` at ``t`` for each method.
    """
    import ipywidgets as widgets

    from . import quaternion as quat

    q0 = as_float_array(q0, "q0", trailing=(4,))
    q1 = as_float_array(q1, "q1", trailing=(4,))
    fns = {}
    for m in methods:
        fn = getattr(quat, m, None)
        if fn is None:
            raise ValueError(f"methods: {m!r} is not a function of animlib.quaternion")
        fns[m] = fn
    offsets = (np.arange(len(fns)) - (len(fns) - 1) / 2) * 2.6
    p = make_plotter(window_size, interactive=_interactive(jupyter_backend))
    ts = np.linspace(0.0, 1.0, n_trail)
    for k, (m, fn) in enumerate(fns.items()):
        origin = np.array([0.0, offsets[k], 0.0])
        ends = np.stack([q0, q1])
        frames(ends, np.tile(origin, (2, 1)), plotter=p, scale=1.0, line_width=1.5,
               name=f"ends_{m}")
        trail = fn(q0, q1, ts, shortest=shortest)
        tips = origin + quat.rotate(trail, np.array([1.0, 0.0, 0.0])) * 1.0
        p.add_mesh(pv.PolyData(tips), color="black", point_size=5,
                   render_points_as_spheres=True, name=f"trail_{m}")
        p.add_point_labels([origin + np.array([0.0, 0.0, -1.3])], [m], font_size=14,
                           shape=None, text_color="black", show_points=False, name=f"label_{m}")
    p.camera_position = [(6.0, 0.0, 2.5), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0)]
    if len(fns) > 1:
        p.camera.zoom(0.9)

    def update(p, t):
        parts = []
        for k, (m, fn) in enumerate(fns.items()):
            q = fn(q0, q1, t, shortest=shortest)
            frames(q[None], np.array([[0.0, offsets[k], 0.0]]), plotter=p, scale=1.2,
                   line_width=5, name=f"now_{m}")
            parts.append(f"{m}: {np.degrees(quat.angle_between(q0, q)):.1f}°")
        return f"t = {t:.2f} — angle from q0: " + ", ".join(parts)

    sliders = {"t": widgets.FloatSlider(value=0.5, min=0.0, max=1.0, step=0.05,
                                        description="t", continuous_update=False)}
    return SliderView(p, update, sliders, jupyter_backend=jupyter_backend)


# --------------------------------------------------------------------------
# Skeletons (lessons 06, 07): bones, joint frames, joint sliders, a clip player
# --------------------------------------------------------------------------

__all__ += [
    "skeleton_mesh",
    "skeleton_scene",
    "set_skeleton_pose",
    "joint_explorer",
    "clip_player",
]

#: Colours of the skeleton drawing: bones, moved bones, the ghost (bind pose).
SKELETON_COLORS = {"bone": (60, 60, 70), "moved": (230, 120, 20), "ghost": (190, 190, 190)}


def _model_of(skeleton, pose):
    from .skeleton import Pose, forward_kinematics

    if pose is None:
        return skeleton.bind_matrices()
    if isinstance(pose, Pose):
        return forward_kinematics(skeleton, pose)
    m = as_float_array(pose, "pose", trailing=(4, 4))
    if m.shape != (skeleton.n_joints, 4, 4):
        raise ValueError(f"pose: expected a Pose or model matrices ({skeleton.n_joints}, 4, 4), "
                         f"got shape {m.shape}")
    return m


def skeleton_mesh(skeleton, model_matrices, *, highlight=None) -> pv.PolyData:
    """The bones of one pose as line cells (parent → child), in one mesh.

    Parameters
    ----------
    skeleton : animlib.skeleton.Skeleton
    model_matrices : array_like, shape (J, 4, 4)
        Model-space joint matrices (from :func:`animlib.skeleton.forward_kinematics`).
    highlight : array_like of int, optional
        Joints whose bones (to their parent) are coloured as "moved".

    Returns
    -------
    pyvista.PolyData
        ``J`` points (the joints) and ``J - 1`` line cells with cell data
        ``"rgb"`` and ``"joint"`` (the child joint of each bone).
    """
    m = as_float_array(model_matrices, "model_matrices", trailing=(4, 4))
    if m.shape != (skeleton.n_joints, 4, 4):
        raise ValueError(f"model_matrices: expected shape ({skeleton.n_joints}, 4, 4), "
                         f"got {m.shape}")
    pts = m[:, :3, 3]
    child = np.arange(1, skeleton.n_joints)
    lines = np.column_stack([np.full(len(child), 2), skeleton.parents[1:], child]).ravel()
    poly = pv.PolyData(pts, lines=lines) if len(child) else pv.PolyData(pts)
    rgb = np.tile(np.array(SKELETON_COLORS["bone"], np.uint8), (len(child), 1))
    if highlight is not None and len(child):
        mask = np.isin(child, np.asarray(highlight, dtype=int))
        rgb[mask] = SKELETON_COLORS["moved"]
    if len(child):
        poly.cell_data["rgb"] = rgb
        poly.cell_data["joint"] = child
    return poly


def _fit_camera(p: pv.Plotter, points: np.ndarray) -> None:
    lo, hi = points.reshape(-1, 3).min(axis=0), points.reshape(-1, 3).max(axis=0)
    c = 0.5 * (lo + hi)
    s = max(float(np.max(hi - lo)), 1e-6)
    p.camera_position = [tuple(c + s * np.array([1.1, 0.5, 1.9])), tuple(c), (0.0, 1.0, 0.0)]


def set_skeleton_pose(plotter: pv.Plotter, skeleton, pose=None, *, highlight=None,
                      frames: bool = True, frame_scale: float | None = None) -> np.ndarray:
    """Draw (or redraw) the actors ``"bones"``, ``"joints"``, ``"joint_frames"`` for a pose.

    Parameters
    ----------
    pose : Pose or array_like (J, 4, 4), optional
        A single local pose (SQT) or model matrices; default the bind pose.

    Returns
    -------
    numpy.ndarray, shape (J, 4, 4)
        The model matrices drawn.
    """
    m = _model_of(skeleton, pose)
    if m.ndim != 3:
        raise ValueError(f"pose: expected a single pose, got model matrices of shape {m.shape}")
    pts = m[:, :3, 3]
    if frame_scale is None:
        frame_scale = 0.12 * float(np.max(np.ptp(skeleton.bind_positions(), axis=0)) or 1.0)
    plotter.add_mesh(skeleton_mesh(skeleton, m, highlight=highlight), scalars="rgb", rgb=True,
                     line_width=6, name="bones", show_scalar_bar=False)
    plotter.add_mesh(pv.PolyData(pts), color="black", point_size=9,
                     render_points_as_spheres=True, name="joints")
    if frames:
        rot = m[:, :3, :3] / np.linalg.norm(m[:, :3, :3], axis=-2, keepdims=True)
        plotter.add_mesh(frames_mesh(rot, pts, scale=frame_scale), scalars="rgb", rgb=True,
                         line_width=2, name="joint_frames", show_scalar_bar=False)
    return m


def skeleton_scene(skeleton, pose=None, *, plotter: pv.Plotter | None = None,
                   ghost: bool = True, frames: bool = True, highlight=None,
                   fit_points=None, window_size: tuple[int, int] = (480, 400)) -> pv.Plotter:
    """A scene with a skeleton: bones, joints, joint frames, the bind pose as a ghost.

    Y is up (the humanoid's convention), with a ground grid at ``y = 0``.

    Parameters
    ----------
    skeleton : animlib.skeleton.Skeleton
    pose : Pose or array_like (J, 4, 4), optional
        Default the bind pose.
    ghost : bool
        Draw the bind pose in light grey (actor ``"ghost"``).
    frames : bool
        Draw each joint's coordinate frame (x red, y green, z blue).
    highlight : array_like of int, optional
        Joints whose bones are drawn in orange (e.g. the descendants of a joint).
    fit_points : array_like (..., 3), optional
        Points the camera should frame (default the pose and the bind pose).

    Returns
    -------
    pyvista.Plotter
    """
    p = plotter if plotter is not None else make_plotter(window_size)
    bind = skeleton.bind_matrices()
    if ghost:
        p.add_mesh(skeleton_mesh(skeleton, bind), color=SKELETON_COLORS["ghost"], line_width=4,
                   name="ghost")
    m = set_skeleton_pose(p, skeleton, pose, highlight=highlight, frames=frames)
    pts = np.concatenate([bind[:, :3, 3], m[:, :3, 3]]) if fit_points is None else \
        as_float_array(fit_points, "fit_points", trailing=(3,))
    lo, hi = pts.reshape(-1, 3).min(axis=0), pts.reshape(-1, 3).max(axis=0)
    size = float(np.max(hi - lo)) or 1.0
    floor = min(0.0, float(lo[1]))
    grid = pv.Plane(center=(0.5 * (lo[0] + hi[0]), floor, 0.5 * (lo[2] + hi[2])),
                    direction=(0, 1, 0), i_size=1.6 * size, j_size=1.6 * size,
                    i_resolution=8, j_resolution=8)
    p.add_mesh(grid, style="wireframe", color=(210, 210, 215), line_width=1, name="ground")
    _fit_camera(p, pts)
    return p


def joint_explorer(skeleton, joints, *, axis=(0.0, 0.0, 1.0), pose=None,
                   window_size: tuple[int, int] = (480, 400),
                   jupyter_backend: str | None = None) -> SliderView:
    """Sliders that rotate chosen joints; the moved bones are drawn in orange.

    Each slider sets the local rotation of one joint, in degrees about ``axis``
    (in the joint's parent-relative frame, composed after its bind rotation).
    The label reports which joints moved — the joint's descendants, as the
    lecture says: a joint's rotation moves everything below it.

    Parameters
    ----------
    skeleton : animlib.skeleton.Skeleton
    joints : sequence of str or int
        The joints that get a slider.
    axis : array_like (3,) or a mapping joint → axis
        The rotation axis of every slider (or one per joint).
    pose : Pose, optional
        The starting local pose (default the bind pose).

    Returns
    -------
    SliderView
        ``view.values`` are degrees by joint name; ``view.state["model"]`` holds
        the last model matrices drawn and ``view.state["moved"]`` the joints whose
        bones moved.
    """
    import ipywidgets as widgets

    from . import quaternion as quat
    from .skeleton import forward_kinematics

    idx = [skeleton.index(j) for j in joints]
    names = [skeleton.names[j] for j in idx]
    axes = {}
    for n in names:
        a = axis.get(n, (0.0, 0.0, 1.0)) if isinstance(axis, Mapping) else axis
        a = as_float_array(a, "axis", trailing=(3,))
        if not np.any(a):
            raise ValueError(f"axis: the rotation axis of joint {n!r} is the zero vector")
        axes[n] = a / np.linalg.norm(a)
    base = skeleton.bind if pose is None else pose
    sliders = {n: widgets.FloatSlider(value=0.0, min=-180, max=180, step=5, description=f"{n} °",
                                      continuous_update=False) for n in names}
    p = make_plotter(window_size, interactive=_interactive(jupyter_backend))
    reach = skeleton.bind_positions()
    sub = skeleton.descendants(idx[0], include_self=True) if idx else np.arange(1)
    r = float(np.max(np.linalg.norm(reach[sub] - reach[idx[0]], axis=1))) if idx else 1.0
    fit = np.concatenate([reach, reach[idx[0]] + r * np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0],
                                                                [0, -1, 0]])]) if idx else reach
    skeleton_scene(skeleton, base, plotter=p, fit_points=fit)
    holder = {}

    def update(p, **deg):
        q = base.rotation.copy()
        moved = []
        for n, j in zip(names, idx, strict=True):
            if deg[n] != 0:
                moved.append(j)
            q[j] = quat.mul(base.rotation[j], quat.from_axis_angle(axes[n], np.radians(deg[n])))
        posed = base.replace(rotation=q)
        hl = np.unique(np.concatenate([skeleton.descendants(j) for j in moved])) if moved \
            else np.zeros(0, int)
        holder["model"] = set_skeleton_pose(p, skeleton, forward_kinematics(skeleton, posed),
                                            highlight=hl)
        holder["moved"] = hl
        if not moved:
            return "bind pose: move a slider"
        return f"{len(hl)} joints moved: " + ", ".join(skeleton.names[k] for k in hl[:8]) + \
            (" …" if len(hl) > 8 else "")

    view = SliderView(p, update, sliders, jupyter_backend=jupyter_backend)
    view.state = holder
    return view


def clip_player(skeleton, clip, *, fps: float = 30.0, base=None, positions=None,
                window_size: tuple[int, int] = (480, 400),
                jupyter_backend: str | None = None) -> SliderView:
    """A skeleton animated by a clip, with a frame slider and a play button.

    Parameters
    ----------
    skeleton : animlib.skeleton.Skeleton
    clip : animlib.clip.Clip, or a Pose with one frame axis (F, J)
        What to play; a clip is sampled at ``fps``.
    fps : float
        Frames per second of the slider (and of a pose given directly).
    base : Pose or Skeleton, optional
        For joints the clip does not animate (default the skeleton's bind pose).
    positions : None
        Reserved.

    Returns
    -------
    SliderView
        With a ``frame`` slider; ``view.widget`` starts with an
        ``ipywidgets.Play`` linked to the slider (in a browser it plays the clip;
        headless the first frame is shown).
    """
    import ipywidgets as widgets

    from .skeleton import Pose, forward_kinematics

    if isinstance(clip, Pose):
        frames_pose = clip
        if len(frames_pose.shape) != 1:
            raise ValueError("clip: a Pose needs exactly one frame axis (F, J)")
        times = np.arange(frames_pose.shape[0]) / float(fps)
    else:
        times = clip.times(fps)
        frames_pose = clip.sample(times, skeleton if base is None else base)
    model = forward_kinematics(skeleton, frames_pose)
    F = model.shape[0]
    p = make_plotter(window_size, interactive=_interactive(jupyter_backend))
    skeleton_scene(skeleton, model[0], plotter=p, ghost=False, fit_points=model[..., :3, 3])
    slider = widgets.IntSlider(value=0, min=0, max=F - 1, step=1, description="frame",
                               continuous_update=False)

    def update(p, frame):
        set_skeleton_pose(p, skeleton, model[frame])
        return f"t = {times[frame]:.3f} s (frame {frame} of {F})"

    view = SliderView(p, update, {"frame": slider}, jupyter_backend=jupyter_backend)
    play = widgets.Play(value=0, min=0, max=F - 1, step=1, interval=int(1000 / fps),
                        description="play")
    widgets.jslink((play, "value"), (slider, "value"))
    view.widget = widgets.VBox([play, view.widget])
    view.model = model
    view.times = times
    return view


# --------------------------------------------------------------------------
# Skinning (lessons 11, 12): skinned meshes, painted weights, method comparison
# --------------------------------------------------------------------------

__all__ += ["SKIN_COLORS", "skinned_polydata", "weights_view", "skinning_comparison",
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
    from .skinning import to_dense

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

    from .skinning import METHODS, skin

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

    from .skinning import skin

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
