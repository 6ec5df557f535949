"""Compression reports: sizes and shell errors over a set of clips (:func:`report`).

Presentation stays out of here: a caller that wants a progress bar passes a
``progress(done, total)`` callback, e.g. :func:`animlib.viz.progress_bar`.
"""
from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np

from animlib.compress.codec import compress
from animlib.compress.compressed import CompressedClip
from animlib.compress.metric import SHELL_DISTANCE
from animlib.compress.segments import SEGMENT_FRAMES
from animlib.skeleton import Pose, Skeleton

__all__ = ["Report", "ReportRow", "report"]


@dataclass(frozen=True)
class ReportRow:
    """One clip of a :class:`Report`.

    Attributes
    ----------
    name : str
    n_frames : int
    raw_bytes, compressed_bytes : int
        Raw (10 float32 per joint per sample) and compressed size.
    ratio : float
        ``raw_bytes / compressed_bytes``.
    max_error, p99_error : float
        Largest and 99th-percentile shell error (skeleton units).
    n_keys : int
        Stored samples of the animated channels.
    method : str
        The method that built the clip (``"keys"`` or ``"segments"``).
    """

    name: str
    n_frames: int
    raw_bytes: int
    compressed_bytes: int
    ratio: float
    max_error: float
    p99_error: float
    n_keys: int
    method: str


@dataclass(frozen=True)
class Report:
    """Result of :func:`report`: one row per clip and the totals.

    Attributes
    ----------
    rows : list of ReportRow
        One per clip, in the order given.
    raw_bytes, compressed_bytes : int
        Totals over all clips.
    max_error, p99_error : float
        Over all frames and joints of all clips (skeleton units).
    """

    rows: list[ReportRow]
    raw_bytes: int
    compressed_bytes: int
    max_error: float
    p99_error: float

    @property
    def ratio(self) -> float:
        """Total raw size / total compressed size."""
        return self.raw_bytes / self.compressed_bytes

    def __str__(self):
        lines = [f"{'clip':<16}{'frames':>7}{'raw kB':>9}{'comp kB':>9}{'ratio':>8}"
                 f"{'max err':>10}{'p99 err':>10}  method"]
        for r in self.rows:
            lines.append(f"{r.name:<16}{r.n_frames:>7}{r.raw_bytes / 1e3:>9.1f}"
                         f"{r.compressed_bytes / 1e3:>9.2f}{r.ratio:>8.1f}"
                         f"{r.max_error:>10.3g}{r.p99_error:>10.3g}  {r.method}")
        lines.append(f"{'total':<16}{'':>7}{self.raw_bytes / 1e3:>9.1f}"
                     f"{self.compressed_bytes / 1e3:>9.2f}{self.ratio:>8.1f}"
                     f"{self.max_error:>10.3g}{self.p99_error:>10.3g}")
        return "\n".join(lines)

    def __repr__(self):
        return str(self)


def report(items: Iterable[tuple[str, Skeleton, Pose, float]], *, tolerance: float = 1e-4,
           shell_distance: float = SHELL_DISTANCE, method: str = "segments",
           segment: int = SEGMENT_FRAMES, rebalance: bool = False, rounding: str = "search",
           max_rounds: int = 8,
           progress: Callable[[int, int], None] | None = None, workers: int = 1,
           ) -> tuple[Report, list[CompressedClip]]:
    """Compress a set of clips and report sizes and shell errors.

    Parameters
    ----------
    items : iterable of (name, skeleton, pose, fps)
        Dense clips (``pose`` of frame shape ``(F,)`` at ``fps`` frames per second).
    tolerance, shell_distance : float
        As in :func:`compress`, in each skeleton's length unit.
    method, segment, rebalance, rounding, max_rounds
        As in :func:`compress`.
    progress : callable, optional
        Called as ``progress(done, total)`` after each clip (``done`` = 1 …
        ``total``), e.g. :func:`animlib.viz.progress_bar` in a notebook.
    workers : int
        Processes that compress the clips (1: in this process; see :func:`compress`).

    Returns
    -------
    report : Report
        One :class:`ReportRow` per clip (name, frames, raw and compressed bytes,
        ratio, max and 99th percentile error); totals over all clips (errors over
        all frames and joints).
    compressed : list of CompressedClip
        In the order of ``items``.

    See Also
    --------
    compress
    """
    items = list(items)
    comp = compress([(sk, pose, fps, name) for name, sk, pose, fps in items] if items else [],
                    tolerance=tolerance, shell_distance=shell_distance, method=method,
                    segment=segment, rebalance=rebalance, rounding=rounding,
                    max_rounds=max_rounds, workers=workers,
                    progress=progress if progress is not None else False)
    rows, errs = [], []
    for (name, *_), c in zip(items, comp, strict=True):
        errs.append(c.errors.ravel())
        rows.append(ReportRow(name, c.n_frames, c.raw_nbytes(), c.nbytes(), c.ratio, c.max_error,
                              c.p99_error, c.n_keys, c.method))
    e = np.concatenate(errs) if errs else np.zeros(1)
    rep = Report(rows, sum(r.raw_bytes for r in rows), sum(r.compressed_bytes for r in rows),
                 float(e.max()), float(np.percentile(e, 99)))
    return rep, comp
