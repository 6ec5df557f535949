"""The entry point :func:`compress`: one clip, or many in a process pool.

``method="segments"`` (the default, :mod:`animlib.compress.segments`) keeps every sample
and writes the clip's byte string (:mod:`animlib.compress.container`); the error is measured
on what those bytes decode to (:func:`~animlib.compress.decompress`). ``method="keys"``
(:mod:`animlib.compress.keys`) reduces the keys of smooth clips, the lessons' method: it has
no byte format, its size is counted from its bit layout. ``"auto"`` runs both and keeps the
smaller clip within the tolerance. The error is always measured
(:func:`~animlib.compress.shell_error`), not estimated.

A list of clips is compressed in a process pool (:mod:`concurrent.futures`), with a one-line
text progress on stderr (presentation-free: no widget library here).
"""
from __future__ import annotations

import os
import sys
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from animlib.compress.compressed import CompressedClip, _measured
from animlib.compress.decoder import decompress
from animlib.compress.keys import _compress_keys
from animlib.compress.metric import SHELL_DISTANCE
from animlib.compress.container import MAX_SEGMENT
from animlib.compress.segments import SEGMENT_FRAMES, _compress_segments
from animlib.motion import Motion
from animlib.skeleton import Pose, Skeleton

__all__ = ["compress"]

_METHODS = ("segments", "keys", "auto")
_ROUNDINGS = ("search", "nearest")


def compress(clip, pose: Pose | None = None, fps: float | None = None, *,
             tolerance: float = 1e-4, shell_distance: float = SHELL_DISTANCE, name: str = "",
             method: str = "segments", segment: int = SEGMENT_FRAMES, rebalance: bool = False,
             rounding: str = "search", max_rounds: int = 8, workers: int | None = None,
             progress=True):
    """Compress a densely sampled clip (or a list of them) within a shell-error tolerance.

    Parameters
    ----------
    clip : Motion, Skeleton, or list
        A :class:`~animlib.motion.Motion` (its skeleton, pose, fps and name), or a
        ``Skeleton`` followed by ``pose`` and ``fps``, or a list of Motions and/or
        ``(skeleton, pose, fps)`` / ``(skeleton, pose, fps, name)`` tuples (then the result
        is a list, computed in a process pool).
    pose : Pose, frame shape (F,)
        With a skeleton: local poses at ``fps``, ``F >= 2``.
    fps : float
        With a skeleton: frames per second.
    tolerance : float
        Largest allowed shell error, in the skeleton's length unit (default 1e-4 = 0.01 cm
        for a skeleton in metres, ACL's default precision).
    shell_distance : float
        Virtual-vertex distance in the skeleton's unit (default 3 cm in metres).
    name : str
        Name of the clip (stored in the bytes; default the Motion's name).
    method : {"segments", "keys", "auto"}
        ``"segments"``: every sample kept, bit rates per component and segment allocated
        through the hierarchy (ACL's scheme), written as bytes. ``"keys"``: keyframe
        reduction per channel (the lessons' method; no byte format). ``"auto"``: both, the
        smaller clip among those within the tolerance.
    segment : int
        Frames per segment of the ``"segments"`` method, 2 .. 1024
        (:data:`SEGMENT_FRAMES` by default).
    rebalance : bool
        Second stage of the ``"segments"`` bit allocation: refine one component, coarsen
        the others again, keep it while the clip shrinks (slower). Off by default: with the
        rounding search it no longer pays (the three CMU takes at 24 fps: 11 988 bytes with
        it, 11 986 without).
    rounding : {"search", "nearest"}
        How the ``"segments"`` method rounds values to codes: ``"nearest"`` rounds every
        value to its nearest code; ``"search"`` (default) lets the codes of the frames that
        stop a coarser step move one step from the nearest where that keeps the frame within
        the tolerance (:mod:`animlib.compress.allocator`; 10.6 % smaller on the CMU takes
        at 24 fps, about 1.6 times slower). The byte format is the same.
    max_rounds : int
        Tightening rounds of the ``"keys"`` method.
    workers : int, optional
        A list of clips: processes of the pool (default: the CPUs, at most the clips);
        1 compresses in this process.
    progress : bool or callable
        A list of clips: True writes ``compress k/n clips`` to stderr; a callable is called
        as ``progress(done, total)``; False is silent.

    Returns
    -------
    CompressedClip, or list of CompressedClip
        With ``errors`` (the shell error per frame and joint, shape (F, J), skeleton units),
        ``max_error`` and ``p99_error`` measured on the decompressed frames, and
        ``method``; a ``"segments"`` clip carries its bytes (:meth:`~CompressedClip.to_bytes`,
        ``nbytes() == len(to_bytes())``) and decodes from them. If no method meets the
        tolerance, the clip with the smallest ``max_error``.

    Raises
    ------
    ValueError
        On a pose that does not match the skeleton, fewer than 2 frames, a non-positive
        tolerance, shell distance or fps, an unknown method or rounding, a segment outside
        2..1024, or a bad list item or worker count.

    Notes
    -----
    :attr:`CompressedClip.ratio` counts the raw size as ACL does: 10 float32 per joint
    per sample (scale 3, rotation 4, translation 3); :attr:`CompressedClip.ratio7` counts
    7 (no scale).

    See Also
    --------
    decompress : a clip from its bytes.
    report : compress a set of clips and tabulate them.
    """
    options = dict(tolerance=tolerance, shell_distance=shell_distance, method=method,
                   segment=segment, rebalance=rebalance, rounding=rounding,
                   max_rounds=max_rounds)
    if isinstance(clip, (list, tuple)):
        if pose is not None or fps is not None:
            raise ValueError("pose, fps: give them inside the list's items")
        return _compress_many(clip, options, workers, progress)
    if isinstance(clip, Motion):
        if pose is not None or fps is not None:
            raise ValueError("pose, fps: a Motion carries its own")
        return _compress_one(clip.skeleton, clip.pose, clip.fps, name=name or clip.name,
                             **options)
    if pose is None or fps is None:
        raise ValueError("clip: expected a Motion, a list, or a Skeleton with pose and fps")
    return _compress_one(clip, pose, fps, name=name, **options)


def _compress_one(skeleton, pose, fps, *, tolerance, shell_distance, name, method, segment,
                  rebalance, rounding, max_rounds) -> CompressedClip:
    if not isinstance(skeleton, Skeleton):
        raise ValueError(f"skeleton: expected a Skeleton, got {type(skeleton).__name__}")
    if not isinstance(pose, Pose) or len(pose.shape) != 1 or pose.n_joints != skeleton.n_joints:
        raise ValueError(f"pose: expected a Pose of shape (F, {skeleton.n_joints})")
    F = pose.shape[0]
    if F < 2:
        raise ValueError(f"pose: need at least 2 frames, got {F}")
    fps = float(fps)
    for nm, val in (("tolerance", tolerance), ("shell_distance", shell_distance), ("fps", fps)):
        if not (np.isfinite(val) and val > 0):
            raise ValueError(f"{nm}: expected a positive number, got {val!r}")
    if method not in _METHODS:
        raise ValueError(f"method: expected 'segments', 'keys' or 'auto', got {method!r}")
    if rounding not in _ROUNDINGS:
        raise ValueError(f"rounding: expected 'search' or 'nearest', got {rounding!r}")
    if int(segment) != segment or not 2 <= segment <= MAX_SEGMENT:
        raise ValueError(f"segment: expected an integer in 2..{MAX_SEGMENT}, got {segment!r}")
    if int(max_rounds) != max_rounds or max_rounds < 1:
        raise ValueError(f"max_rounds: expected an integer >= 1, got {max_rounds!r}")
    if skeleton.n_joints > 65535 or F >= 2**32:
        raise ValueError("pose: at most 65535 joints and 2**32 - 1 frames")
    out = []
    if method in ("auto", "keys"):
        out.append(_compress_keys(skeleton, pose, fps, tolerance, shell_distance, name,
                                  int(max_rounds)))
    if method in ("auto", "segments"):
        data = _compress_segments(skeleton, pose, fps, tolerance, shell_distance, name,
                                  int(segment), bool(rebalance), rounding)
        c = decompress(data, skeleton)                # measured on what the bytes decode to
        out.append(_measured(c, skeleton, pose, shell_distance=shell_distance))
    ok = [c for c in out if c.max_error <= tolerance]
    if ok:
        return min(ok, key=lambda c: c.nbytes())
    return min(out, key=lambda c: c.max_error)


def _item(i, it):
    if isinstance(it, Motion):
        return it.skeleton, it.pose, it.fps, it.name
    if isinstance(it, tuple) and len(it) in (3, 4):
        return (*it[:3], it[3] if len(it) == 4 else "")
    raise ValueError(f"clip[{i}]: expected a Motion or a (skeleton, pose, fps[, name]) tuple, "
                     f"got {type(it).__name__}")


def _work(args):
    (skeleton, pose, fps, name), options = args
    return _compress_one(skeleton, pose, fps, name=name, **options)


def _text_progress(done: int, total: int) -> None:
    sys.stderr.write(f"\rcompress {done}/{total} clips" + ("\n" if done == total else ""))
    sys.stderr.flush()


def _compress_many(items, options, workers, progress):
    """A list of clips, in order, through a process pool (``workers`` processes)."""
    jobs = [(_item(i, it), options) for i, it in enumerate(items)]
    if workers is None:
        workers = min(len(jobs), os.cpu_count() or 1)
    if isinstance(workers, bool) or int(workers) != workers or workers < 1:
        raise ValueError(f"workers: expected a positive integer, got {workers!r}")
    report = (_text_progress if progress is True else progress if callable(progress)
              else None)
    n = len(jobs)
    out = [None] * n
    if workers == 1 or n <= 1:
        for i, job in enumerate(jobs):
            out[i] = _work(job)
            if report:
                report(i + 1, n)
        return out
    with ProcessPoolExecutor(max_workers=int(workers)) as pool:
        for i, c in enumerate(pool.map(_work, jobs)):
            out[i] = c
            if report:
                report(i + 1, n)
    return out
