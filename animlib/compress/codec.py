"""The entry point :func:`compress`: runs the methods and keeps the best clip.

``method="keys"`` (:mod:`animlib.compress.keys`) reduces the keys of smooth
clips; ``method="segments"`` (:mod:`animlib.compress.segments`) keeps every
sample of noisy motion capture; ``"auto"`` runs both and keeps the smaller
clip within the tolerance. Either way the error is measured on the
decompressed frames (:func:`~animlib.compress.shell_error`), not estimated.
"""
from __future__ import annotations

import numpy as np

from animlib.compress.compressed import CompressedClip, _measured
from animlib.compress.keys import _compress_keys
from animlib.compress.metric import SHELL_DISTANCE
from animlib.compress.segments import SEGMENT_FRAMES, _compress_segments
from animlib.skeleton import Pose, Skeleton

__all__ = ["compress"]

_METHODS = ("auto", "keys", "segments")


def compress(skeleton: Skeleton, pose: Pose, fps: float, *, tolerance: float = 1e-4,
             shell_distance: float = SHELL_DISTANCE, name: str = "",
             method: str = "auto", segment: int = SEGMENT_FRAMES, rebalance: bool = True,
             max_rounds: int = 8) -> CompressedClip:
    """Compress a densely sampled clip within a shell-error tolerance.

    Parameters
    ----------
    skeleton : Skeleton
        ``J`` joints.
    pose : Pose, frame shape (F,)
        Local poses at ``fps`` (e.g. ``Motion.pose`` of a BVH take), ``F >= 2``.
    fps : float
        Frames per second.
    tolerance : float
        Largest allowed shell error, in the skeleton's length unit (default
        1e-4 = 0.01 cm for a skeleton in metres, ACL's default precision).
    shell_distance : float
        Virtual-vertex distance in the skeleton's unit (default 3 cm in metres).
    name : str
        Name of the clip (for reports).
    method : {"auto", "keys", "segments"}
        ``"keys"``: keyframe reduction per channel (best for smooth clips).
        ``"segments"``: every sample kept, bit rates per component and segment
        allocated through the hierarchy (ACL's scheme; best for noisy mocap).
        ``"auto"`` runs both and keeps the smaller clip among those within the
        tolerance.
    segment : int
        Frames per segment of the ``"segments"`` method (ACL: about 16; here
        :data:`SEGMENT_FRAMES`).
    rebalance : bool
        Second stage of the ``"segments"`` bit allocation (a few percent smaller,
        about three times slower); off for quick sweeps.
    max_rounds : int
        Tightening rounds of the ``"keys"`` method.

    Returns
    -------
    CompressedClip
        With ``errors`` (the shell error per frame and joint, shape (F, J),
        skeleton units), ``max_error`` and ``p99_error`` measured on the
        decompressed frames, and ``method``. If no method meets the tolerance,
        the clip with the smallest ``max_error``.

    Raises
    ------
    ValueError
        On a pose that does not match the skeleton, fewer than 2 frames, a
        non-positive tolerance, shell distance or fps, an unknown method, or a
        segment shorter than 2 frames.

    See Also
    --------
    report : compress a set of clips.
    CompressedClip.sample, CompressedClip.decompress
    """
    if not isinstance(skeleton, Skeleton):
        raise ValueError(f"skeleton: expected a Skeleton, got {type(skeleton).__name__}")
    if not isinstance(pose, Pose) or len(pose.shape) != 1 or pose.n_joints != skeleton.n_joints:
        raise ValueError(f"pose: expected a Pose of shape (F, {skeleton.n_joints})")
    F = pose.shape[0]
    if F < 2:
        raise ValueError(f"pose: need at least 2 frames, got {F}")
    for nm, val in (("tolerance", tolerance), ("shell_distance", shell_distance), ("fps", fps)):
        if not (np.isfinite(val) and val > 0):
            raise ValueError(f"{nm}: expected a positive number, got {val!r}")
    if method not in _METHODS:
        raise ValueError(f"method: expected 'auto', 'keys' or 'segments', got {method!r}")
    if int(segment) != segment or segment < 2:
        raise ValueError(f"segment: expected an integer >= 2, got {segment!r}")
    if int(max_rounds) != max_rounds or max_rounds < 1:
        raise ValueError(f"max_rounds: expected an integer >= 1, got {max_rounds!r}")
    out = []
    if method in ("auto", "keys"):
        out.append(_compress_keys(skeleton, pose, fps, tolerance, shell_distance, name,
                                  int(max_rounds)))
    if method in ("auto", "segments"):
        c = _compress_segments(skeleton, pose, fps, tolerance, shell_distance, name, int(segment),
                               bool(rebalance))
        out.append(_measured(c, skeleton, pose, shell_distance=shell_distance))
    ok = [c for c in out if c.max_error <= tolerance]
    if ok:
        return min(ok, key=lambda c: c.nbytes())
    return min(out, key=lambda c: c.max_error)
