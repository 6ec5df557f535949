"""3D views of rotations (lessons 01 and 02), drawn with pyvista.

* :func:`airplane` -- an asymmetric test subject; :func:`rotated_object` shows it
  rotated, its rest pose as a ghost; :func:`set_rotation`, :func:`set_axis` move it.
* :func:`frames_mesh`, :func:`frames` -- coordinate frames (x red, y green, z blue)
  of many rotations in one mesh.
* :func:`rotation_explorer` (axis and angle sliders), :func:`interpolation_explorer`
  (a t slider along slerp / nlerp).

Conventions: rotations are given either as unit quaternions ``(..., 4)`` in
``(w, x, y, z)`` order or as rotation matrices ``(..., 3, 3)`` acting on column
vectors (``v' = R v``); angles are radians in the API and degrees only in
slider labels.
"""
from __future__ import annotations

import numpy as np

from .._validate import as_float_array
from .colors import AXIS_RGB
from .scene import _interactive, make_plotter, pv
from .sliders import SliderView

__all__ = [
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

    Returns
    -------
    numpy.ndarray, shape (..., 3, 3)

    Raises
    ------
    ValueError
        If the shape is neither ``(..., 4)`` nor ``(..., 3, 3)``, or values are
        not finite (unit-ness of quaternions is checked by
        :func:`animlib.quaternion.to_matrix`).
    """
    a = as_float_array(rotation, name)
    if a.ndim >= 1 and a.shape[-1] == 4:
        from .. import quaternion as quat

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

    Parameters
    ----------
    plotter : pyvista.Plotter
    axis : array_like, shape (3,)
        The direction (need not be unit).
    length : float
        Half the length of the drawn line.

    Returns
    -------
    None
        The actor ``"axis"`` is added or replaced.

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
    """Rotate the actor ``name`` of ``plotter`` to ``rotation`` (quaternion or matrix).

    Parameters
    ----------
    plotter : pyvista.Plotter
    rotation : array_like, shape (4,) or (3, 3)
        One unit quaternion ``(w, x, y, z)`` or rotation matrix.
    name : str
        The actor (default ``"object"`` of :func:`rotated_object`).

    Returns
    -------
    None
        The actor's ``user_matrix`` is set.
    """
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
    poly.cell_data["rgb"] = np.tile(AXIS_RGB, (n, 1))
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

    from .. import quaternion as quat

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

    return SliderView(p, update, sliders, jupyter_backend=jupyter_backend, main="degrees")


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

    from .. import quaternion as quat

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
