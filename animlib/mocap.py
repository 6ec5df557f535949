"""Motion-capture clean-up: sign continuity, smoothing, T-pose removal, resampling.

Raw captures need a few passes before they blend well:

- **Sign continuity** — a quaternion track may jump between ``q`` and ``−q``
  (the same rotation); interpolating across such a jump goes the long way.
  :func:`make_continuous` flips signs so neighbours lie in one hemisphere.
- **Smoothing** — marker noise shows as jitter; :func:`smooth` applies a
  Gaussian filter along time (rotations: on sign-aligned components, then
  renormalised — accurate for the small frame-to-frame angles of a capture).
- **T-pose removal** — CMU takes start with a calibration T-pose frame;
  :func:`drop_tpose` detects a leading frame that jumps away from the rest.
- **Resampling** — :func:`resample` changes the frame rate by sampling the take
  as a clip (slerp for rotations, linear for translations).

Every function takes and returns a :class:`~animlib.motion.Motion` (what
:func:`animlib.io.bvh.load` and :meth:`animlib.io.gltf.GltfModel.motion` give)
or a :class:`~animlib.skeleton.Pose` with a frame axis first; nothing here
depends on a file format.
"""
from __future__ import annotations

import numpy as np

from animlib import quaternion as quat
from animlib._validate import as_float_array
from animlib.clip import Clip
from animlib.motion import Motion
from animlib.skeleton import Pose

__all__ = ["make_continuous", "gaussian_filter", "smooth", "tpose_frames", "drop_tpose",
           "resample", "frame_angles"]


def _pose_of(x) -> Pose:
    if isinstance(x, Motion):
        return x.pose
    if isinstance(x, Pose) and len(x.shape) >= 1:
        return x
    raise ValueError(f"motion: expected a Motion or a Pose with a frame axis, got {x!r}")


def _rebuild(original, pose: Pose, frame_time=None):
    if isinstance(original, Motion):
        return original.with_pose(pose, frame_time=frame_time)
    return pose


def make_continuous(motion):
    """Flip quaternion signs along time so consecutive rotations have ``dot >= 0``.

    Parameters
    ----------
    motion : Motion, or Pose with a frame axis first (F, ..., J)

    Returns
    -------
    Motion or Pose
        The same kind it was given, the same rotations (q ≡ −q) on one
        hemisphere frame to frame.

    See Also
    --------
    smooth, animlib.quaternion.align_signs
    """
    p = _pose_of(motion)
    return _rebuild(motion, p.replace(rotation=quat.align_signs(p.rotation, axis=0)))


def gaussian_filter(x, sigma: float, *, axis: int = 0, mode: str = "nearest") -> np.ndarray:
    """Gaussian smoothing of ``x`` along ``axis`` (``sigma`` in samples).

    Vectorised over every other axis; the loop runs over the kernel taps
    (``2·ceil(3σ) + 1`` of them).

    Parameters
    ----------
    x : array_like, shape (..., N, ...)
    sigma : float
        Standard deviation in samples, ``>= 0`` (0 returns a copy).
    axis : int, keyword-only
        The time axis.
    mode : {"nearest", "wrap"}, keyword-only
        Repeat the end samples, or treat the signal as cyclic.

    Returns
    -------
    ndarray, shape of ``x``

    See Also
    --------
    smooth
    """
    x = as_float_array(x, "x")
    sigma = float(sigma)
    if not np.isfinite(sigma) or sigma < 0:
        raise ValueError(f"sigma: expected a finite value >= 0, got {sigma!r}")
    if mode not in ("nearest", "wrap"):
        raise ValueError(f"mode: expected 'nearest' or 'wrap', got {mode!r}")
    if sigma == 0 or x.shape[axis] < 2:
        return x.copy()
    r = int(np.ceil(3 * sigma))
    k = np.exp(-0.5 * (np.arange(-r, r + 1) / sigma) ** 2)
    k /= k.sum()
    xm = np.moveaxis(x, axis, 0)
    n = xm.shape[0]
    idx = np.arange(-r, n + r)
    idx = np.mod(idx, n) if mode == "wrap" else np.clip(idx, 0, n - 1)
    padded = xm[idx]
    out = np.zeros_like(xm)
    for i, w in enumerate(k):  # over kernel taps only
        out += w * padded[i:i + n]
    return np.moveaxis(out, 0, axis)


def smooth(motion, sigma: float, *, rotations: bool = True, translations: bool = True):
    """Gaussian-smooth a take along time (``sigma`` in frames).

    Rotations are sign-aligned, filtered component-wise and renormalised;
    translations are filtered directly.

    Parameters
    ----------
    motion : Motion, or Pose with a frame axis first (F, ..., J)
    sigma : float
        In frames (:func:`gaussian_filter`).
    rotations, translations : bool, keyword-only
        Which fields to filter (both by default).

    Returns
    -------
    Motion or Pose
        The same kind it was given.

    See Also
    --------
    gaussian_filter, make_continuous
    """
    p = _pose_of(motion)
    q = p.rotation
    if rotations:
        q = gaussian_filter(quat.align_signs(q, axis=0), sigma, axis=0)
        q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    t = gaussian_filter(p.translation, sigma, axis=0) if translations else p.translation
    return _rebuild(motion, Pose(p.scale, q, t))


def frame_angles(motion) -> np.ndarray:
    """Largest joint rotation change between consecutive frames.

    Parameters
    ----------
    motion : Motion, or Pose with a frame axis first (F, ..., J)

    Returns
    -------
    ndarray, shape (F - 1,)
        Radians, the largest over joints (and any other axes).

    See Also
    --------
    tpose_frames
    """
    q = _pose_of(motion).rotation
    ang = quat._angle_between_impl(q[:-1], q[1:])
    return ang.reshape(len(ang), -1).max(axis=1)


def tpose_frames(motion, *, factor: float = 10.0, min_angle: float = np.radians(10)) -> int:
    """Number of leading calibration frames (0 or more) that jump away from the take.

    Frame ``k`` counts while the jump into frame ``k + 1`` exceeds both
    ``min_angle`` and ``factor`` times the median frame-to-frame change of the
    rest of the take.

    Parameters
    ----------
    motion : Motion, or Pose with a frame axis first (F, ..., J)
    factor : float, keyword-only
    min_angle : float, keyword-only
        Radians.

    Returns
    -------
    int
        At most 5.

    See Also
    --------
    drop_tpose, frame_angles
    """
    a = frame_angles(motion)
    if len(a) < 3:
        return 0
    n = 0
    typical = np.median(a[len(a) // 10 + 1:]) if len(a) > 10 else np.median(a)
    while n < min(len(a), 5) and a[n] > max(min_angle, factor * typical):
        n += 1
    return n


def drop_tpose(motion, **kwargs):
    """The take without its leading T-pose frame(s).

    Parameters
    ----------
    motion : Motion, or Pose with a frame axis first (F, ..., J)
    **kwargs
        ``factor``, ``min_angle`` of :func:`tpose_frames`.

    Returns
    -------
    Motion or Pose
        The same kind, ``F - tpose_frames(motion)`` frames.

    See Also
    --------
    tpose_frames
    """
    n = tpose_frames(motion, **kwargs)
    if isinstance(motion, Motion):
        return motion.select_frames(slice(n, None))
    return motion[n:]


def resample(motion, fps: float, *, frame_time: float | None = None, times=None):
    """Resample a take to ``fps`` frames per second (slerp / linear between frames).

    Parameters
    ----------
    motion : Motion, or Pose with a frame axis (F, J) (then give its ``frame_time``)
    fps : float
        The new frame rate.
    frame_time : float, keyword-only
        Seconds per frame of a Pose (a Motion carries its own).
    times : array_like, shape (F',), keyword-only
        Sample at these times instead of every ``1 / fps`` s.

    Returns
    -------
    Motion or Pose
        Frames at ``0, 1/fps, …`` up to the last original frame time.

    See Also
    --------
    animlib.motion.Motion.clip
    """
    fps = float(fps)
    if not np.isfinite(fps) or fps <= 0:
        raise ValueError(f"fps: expected a positive frame rate, got {fps!r}")
    p = _pose_of(motion)
    if isinstance(motion, Motion):
        frame_time = motion.frame_time
    elif frame_time is None:
        raise ValueError("frame_time: required to resample a Pose")
    src_t = np.arange(p.shape[0]) * float(frame_time)
    names = [f"j{j}" for j in range(p.n_joints)]
    clip = Clip.from_dense(names, src_t, p)
    new_t = clip.times(fps) if times is None else as_float_array(times, "times")
    return _rebuild(motion, clip.sample(new_t), 1.0 / fps)
