"""3D views for the blending and compression lessons (08, 09), drawn with pyvista.

* :func:`pose_explorer` -- sliders that drive any pose function, e.g. a blend
  tree's parameters and its phase; the skeleton is redrawn, optionally with a
  second pose as a grey ghost (the base pose of a mask or an additive blend).
* :func:`error_scene` -- a skeleton coloured by per-joint error (compression).

Built on :class:`animlib.viz.SliderView` (a picture refreshed from an
off-screen render: it works headless, under nbval and in a real browser); the
error colours are the checker's (:func:`animlib.viz.colors.error_colours`).
"""
from __future__ import annotations

from typing import Callable, Mapping

import numpy as np

from ..skeleton import Pose, Skeleton, forward_kinematics
from .colors import SKELETON_COLORS, error_colours
from .scene import _interactive, make_plotter, pv
from .skeletons import set_skeleton_pose, skeleton_mesh, skeleton_scene
from .sliders import SliderView, make_slider

__all__ = ["pose_explorer", "error_scene"]


def pose_explorer(skeleton: Skeleton, pose_fn: Callable[..., Pose], sliders: Mapping, *,
                  ghost_fn: Callable[..., Pose] | None = None,
                  label: Callable[..., str] | None = None, fit_poses: Pose | None = None,
                  window_size: tuple[int, int] = (520, 420),
                  jupyter_backend: str | None = None) -> SliderView:
    """Sliders whose values go to ``pose_fn(**values) -> Pose``; the skeleton shows that pose.

    Parameters
    ----------
    skeleton : Skeleton
    pose_fn : callable
        Returns a single local pose (no frame axis) for the slider values.
    sliders : mapping name → ipywidgets widget or ``(min, max, value, step[, label])``
        The names are the keyword arguments of ``pose_fn`` (see
        :func:`animlib.viz.make_slider`).
    ghost_fn : callable, optional
        A second pose drawn in light grey (e.g. the unblended base).
    label : callable, optional
        ``label(**values) -> str`` shown under the sliders.
    fit_poses : Pose, optional
        Poses (with a frame axis) the camera should frame; default the first pose
        and the bind pose.

    Returns
    -------
    SliderView
        ``view.state["model"]`` holds the model matrices drawn last.
    """
    ws = {k: make_slider(k, v) for k, v in sliders.items()}
    first = pose_fn(**{k: w.value for k, w in ws.items()})
    if not isinstance(first, Pose) or first.shape != ():
        raise ValueError("pose_fn: must return a single Pose (no frame axis)")
    fit = skeleton.bind_positions()
    m0 = forward_kinematics(skeleton, first)
    fit = np.concatenate([fit, m0[:, :3, 3]])
    if fit_poses is not None:
        fit = np.concatenate([fit, forward_kinematics(skeleton, fit_poses)[..., :3, 3]
                              .reshape(-1, 3)])
    p = make_plotter(window_size, interactive=_interactive(jupyter_backend))
    skeleton_scene(skeleton, first, plotter=p, ghost=False, frames=False, fit_points=fit)
    state = {}

    def update(p, **values):
        pose = pose_fn(**values)
        if ghost_fn is not None:
            g = forward_kinematics(skeleton, ghost_fn(**values))
            p.add_mesh(skeleton_mesh(skeleton, g), color=SKELETON_COLORS["ghost"],
                       line_width=4, name="ghost")
        state["model"] = set_skeleton_pose(p, skeleton, pose, frames=False)
        return label(**values) if label is not None else None

    return SliderView(p, update, ws, jupyter_backend=jupyter_backend, state=state)


def error_scene(skeleton: Skeleton, model_raw, model_lossy, errors, *, tolerance: float,
                window_size: tuple[int, int] = (520, 420), scale: float = 1.0) -> pv.Plotter:
    """The raw skeleton as a ghost and the decompressed one with joints coloured by error.

    Parameters
    ----------
    model_raw, model_lossy : array_like, shape (J, 4, 4)
        Model matrices of one frame.
    errors : array_like, shape (J,)
        Per-joint shell error of that frame (green within ``tolerance``, red far off).
    scale : float
        Multiplies the displacement of the lossy pose from the raw one, to make
        sub-millimetre errors visible (say so in the figure's text).

    Returns
    -------
    pyvista.Plotter
        Actors ``"raw"`` (the ghost) and ``"joints"`` (coloured by
        :func:`animlib.viz.colors.error_colours`).
    """
    a = np.asarray(model_raw, float)
    b = a.copy()
    b[:, :3, 3] = a[:, :3, 3] + scale * (np.asarray(model_lossy, float)[:, :3, 3] - a[:, :3, 3])
    p = make_plotter(window_size)
    skeleton_scene(skeleton, b, plotter=p, ghost=False, frames=False, fit_points=a[:, :3, 3])
    p.add_mesh(skeleton_mesh(skeleton, a), color=SKELETON_COLORS["ghost"],
               line_width=8, opacity=0.5, name="raw")
    cols = error_colours(errors, tolerance)
    pts = pv.PolyData(b[:, :3, 3])
    pts.point_data["rgb"] = cols
    p.add_mesh(pts, scalars="rgb", rgb=True, point_size=14, render_points_as_spheres=True,
               name="joints")
    return p
