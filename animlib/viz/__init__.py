"""The presentation layer: the lessons' figures (matplotlib) and 3D views (pyvista).

Nothing else in animlib imports this package, except the checker (``animlib.check``)
for its pictures. The public names are re-exported here and their modules imported on
first use, so ``from animlib import viz`` stays cheap (no matplotlib, no pyvista)::

    from animlib import viz
    viz.frames_2d(M)                                   # matplotlib figure
    viz.show(viz.skeleton_scene(skeleton))             # pyvista scene
    ex = viz.rotation_explorer(); ex.set(degrees=90)   # sliders + picture

What is where:

- ``figures`` — 2D figures of rotations (lessons 01–02) and IK (10): ``frames_2d``,
  ``orthonormality_drift``, ``timings``, ``matrix_interpolation_error``, ``angle_vs_t``,
  ``ik_chain``, ``ik_convergence`` (was ``animlib.plot``).
- ``curve_figures`` — curve figures (03–05): ``basis``, ``curve``, ``samples``, ``speed``,
  ``TCBExplorer`` / ``tcb_explorer`` (was ``animlib.plot_curves``).
- ``sliders`` — the one slider framework: ``SliderBase`` (slider specs, widgets, the update
  callback, the static picture), ``SliderView`` (a pyvista scene), ``SliderFigure`` (a
  matplotlib figure), ``make_slider``.
- ``scene`` — showing a pyvista scene: ``backend``, ``make_plotter``, ``show``, ``screenshot``;
  publishing it as a vtk.js scene for the static site: ``export_scene``, ``scene_bundle``,
  ``slider_scene_bundle``, ``SCENE_MIME``.
- ``rotations`` — 3D views of rotations (01–02): ``airplane``, ``rotated_object``,
  ``set_rotation``, ``set_axis``, ``as_matrix``, ``frames``, ``frames_mesh``,
  ``rotation_explorer``, ``interpolation_explorer``.
- ``skeletons`` — skeletons (06–07, 10): ``skeleton_mesh``, ``skeleton_scene``,
  ``set_skeleton_pose``, ``joint_explorer``, ``clip_player``.
- ``skinning`` — skinned meshes (12–13): ``skinned_polydata``, ``weights_view``,
  ``skinning_comparison``, ``skinned_player``.
- ``blend`` — blending and compression (08–09): ``pose_explorer``, ``error_scene``
  (was ``animlib.view_blend``).
- ``colors`` — every colour, and the error scale shared with the checker's pictures:
  ``error_colour``, ``error_colours``, ``GHOST``, ``AXIS_COLORS``, ``AXIS_RGB``, ...
- ``progress`` — ``progress_bar``: a ``progress(done, total)`` callback for long computations
  (e.g. ``compress.report(..., progress=viz.progress_bar())``), an ipywidgets bar in Jupyter.
- ``_png`` (``encode_png``) and ``_headless`` (``configure``: the headless VTK set-up) —
  the one home of each kernel.
"""
from __future__ import annotations

import importlib

_EXPORTS = {
    "figures": ["frames_2d", "orthonormality_drift", "timings", "matrix_interpolation_error",
                "angle_vs_t", "ik_chain", "ik_convergence"],
    "curve_figures": ["basis", "curve", "samples", "speed", "TCBExplorer", "tcb_explorer"],
    "sliders": ["make_slider", "SliderBase", "SliderView", "SliderFigure", "STRIP_MIME",
                "site_mode"],
    "scene": ["backend", "make_plotter", "show", "screenshot", "export_scene", "scene_bundle",
              "slider_scene_bundle", "SCENE_MIME"],
    "rotations": ["airplane", "as_matrix", "rotated_object", "set_axis", "set_rotation",
                  "frames", "frames_mesh", "rotation_explorer", "interpolation_explorer"],
    "skeletons": ["skeleton_mesh", "skeleton_scene", "set_skeleton_pose", "joint_explorer",
                  "clip_player"],
    "skinning": ["skinned_polydata", "weights_view", "skinning_comparison", "skinned_player"],
    "blend": ["pose_explorer", "error_scene"],
    "colors": ["GHOST", "error_colour", "error_colours", "AXIS_COLORS", "AXIS_RGB", "KEY_COLOR",
               "BASIS_COLORS", "IK_COLORS", "SKELETON_COLORS", "SKIN_COLORS"],
    "progress": ["progress_bar"],
    "_png": ["encode_png"],
}
_SUBMODULES = ["figures", "curve_figures", "sliders", "scene", "rotations", "skeletons",
               "skinning", "blend", "colors", "progress"]

_WHERE = {name: mod for mod, names in _EXPORTS.items() for name in names}

__all__ = sorted(_WHERE) + _SUBMODULES


def __getattr__(name: str):
    if name in _SUBMODULES:
        return importlib.import_module(f".{name}", __name__)
    mod = _WHERE.get(name)
    if mod is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{mod}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
