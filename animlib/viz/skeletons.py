"""3D views of skeletons (lessons 06, 07, 10), drawn with pyvista.

* :func:`skeleton_mesh` -- the bones of one pose as line cells;
  :func:`set_skeleton_pose` draws (or redraws) bones, joints and joint frames;
  :func:`skeleton_scene` -- a skeleton with its bind pose as a ghost and a ground grid.
* :func:`joint_explorer` -- sliders that rotate chosen joints.
* :func:`clip_player` -- a clip played with a frame slider and a play button.

Y is up (the humanoid's convention).
"""
from __future__ import annotations

from typing import Mapping

import numpy as np

from .._validate import as_float_array
from .colors import SKELETON_COLORS
from .rotations import frames_mesh
from .scene import _interactive, make_plotter, pv
from .sliders import SliderView

__all__ = [
    "skeleton_mesh",
    "skeleton_scene",
    "set_skeleton_pose",
    "joint_explorer",
    "clip_player",
]


def _model_of(skeleton, pose):
    from ..skeleton import Pose, forward_kinematics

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

    from .. import quaternion as quat
    from ..skeleton import forward_kinematics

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

    return SliderView(p, update, sliders, jupyter_backend=jupyter_backend, state=holder)


def clip_player(skeleton, clip, *, fps: float = 30.0, base=None,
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

    Returns
    -------
    SliderView
        With a ``frame`` slider and ``view.play``, an ``ipywidgets.Play`` linked
        to it at the top of ``view.widget`` (in a browser it plays the clip;
        headless the first frame is shown); ``view.times`` are the frame times,
        ``view.state["frames"]`` the model matrices of every frame (F, J, 4, 4)
        and ``view.state["model"]`` those drawn last (J, 4, 4).
    """
    import ipywidgets as widgets

    from ..skeleton import Pose, forward_kinematics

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
    state = {"frames": model}

    def update(p, frame):
        state["model"] = set_skeleton_pose(p, skeleton, model[frame])
        return f"t = {times[frame]:.3f} s (frame {frame} of {F})"

    return SliderView(p, update, {"frame": slider}, jupyter_backend=jupyter_backend,
                      play="frame", interval=int(1000 / fps), times=times, state=state)
