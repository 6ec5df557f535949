"""Helpers shared by the benchmark scripts (run them as ``python benchmarks/bench_<topic>.py``)."""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

#: the CMU motion-capture clips beside the checkout (``../shared/assets/bvh``), when present
BVH_ASSETS = Path(__file__).resolve().parents[1].parent / "shared" / "assets" / "bvh"


def best_of(fn, repeat):
    """``(best wall time in s, last result)`` of ``repeat`` calls of ``fn()``."""
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out
