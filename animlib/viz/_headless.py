"""The environment for VTK rendering without a display, in one place.

Every headless run -- the lessons' kernels (``animlib.lessons.site``), the tests
(``tests/conftest.py``), the benchmarks, and :mod:`animlib.viz` itself on import --
calls :func:`configure`. Only the standard library is used: calling it imports neither
VTK nor pyvista, and it must run *before* the first VTK render window is made.
"""
from __future__ import annotations

import os
import sys
import tempfile
from typing import MutableMapping

__all__ = ["configure"]

EGL_WINDOW = "vtkEGLRenderWindow"


def _has_display(env) -> bool:
    return bool(env.get("DISPLAY") or env.get("WAYLAND_DISPLAY"))


def configure(env: MutableMapping[str, str] | None = None, *, off_screen: bool = False,
              trame: bool = False, wasm_dir: str | None = None) -> MutableMapping[str, str]:
    """Prepare ``env`` (default ``os.environ``) for rendering without a display.

    Values already set win, except an empty ``VTK_DEFAULT_OPENGL_WINDOW`` (which
    breaks VTK).

    * On Linux, ``VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow`` (off-screen
      OpenGL through EGL, e.g. Mesa's software renderer) when there is no
      ``DISPLAY`` / ``WAYLAND_DISPLAY``, or always with ``off_screen``.
    * ``off_screen=True`` (tests, scripts, lesson kernels run by nbval or the
      site builder): also ``PYVISTA_OFF_SCREEN=true``,
      ``PYVISTA_JUPYTER_BACKEND=static`` and ``ANIMLIB_HEADLESS=1``, so every
      3D view is a picture (see :func:`animlib.viz.backend`).
    * ``off_screen`` or ``trame``: ``VTK_WASM_DIR_OVERRIDE`` points at an empty
      folder (``wasm_dir``, else a new temporary one). The views render in the
      kernel and stream images; without the override trame downloads VTK
      WebAssembly at start-up (a traceback on an offline machine).

    Parameters
    ----------
    env : mutable mapping of str to str, optional
        The environment to change in place (e.g. a copy for a subprocess).
    off_screen : bool
        A run without any person looking: force the headless settings.
    trame : bool
        The interactive trame backend is about to start.
    wasm_dir : str, optional
        The folder for ``VTK_WASM_DIR_OVERRIDE`` when it is unset.

    Returns
    -------
    mutable mapping
        ``env`` (``os.environ`` when not given).
    """
    env = os.environ if env is None else env
    if sys.platform.startswith("linux") and (off_screen or not _has_display(env)):
        if not env.get("VTK_DEFAULT_OPENGL_WINDOW"):
            env["VTK_DEFAULT_OPENGL_WINDOW"] = EGL_WINDOW
    if off_screen:
        env.setdefault("PYVISTA_OFF_SCREEN", "true")
        env.setdefault("PYVISTA_JUPYTER_BACKEND", "static")
        env.setdefault("ANIMLIB_HEADLESS", "1")
    if (off_screen or trame or wasm_dir) and not env.get("VTK_WASM_DIR_OVERRIDE"):
        env["VTK_WASM_DIR_OVERRIDE"] = wasm_dir or tempfile.mkdtemp(prefix="animlib-vtk-wasm-")
    return env
