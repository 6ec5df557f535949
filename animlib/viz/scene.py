"""Showing a pyvista scene: the backend choice, the plotter, showing, screenshots.

* :func:`backend` picks the Jupyter backend (``"static"`` in CI and headless
  runs, ``"trame"`` in a live JupyterLab so a person can rotate the view);
* :func:`make_plotter` makes a plotter with the lessons' look;
* :func:`show` shows it (a picture outside IPython), :func:`screenshot` renders it.

Importing this module prepares headless rendering (:func:`animlib.viz._headless.configure`:
``VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow`` on a Linux machine without a display)
before pyvista is imported.
"""
from __future__ import annotations

import os

import numpy as np

from . import _headless

_headless.configure()

import pyvista as pv  # noqa: E402

__all__ = ["backend", "make_plotter", "show", "screenshot"]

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
    """
    if not _in_ipython():
        return screenshot(plotter)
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
