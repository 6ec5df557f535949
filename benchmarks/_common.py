"""Helpers shared by the benchmark scripts (run them as ``python benchmarks/bench_<topic>.py``)."""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from animlib import data

#: the CMU motion-capture takes shipped with animlib (:mod:`animlib.data`), in take order
CMU_FILES: list[Path] = [data.path(f"bvh/{take}.bvh") for take in data.CMU_TAKES]


def best_of(fn, repeat):
    """``(best wall time in s, last result)`` of ``repeat`` calls of ``fn()``."""
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out
