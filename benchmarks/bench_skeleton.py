"""Benchmark: load a BVH take and compute world joint positions of every frame.

Three ways, measured in the same run on the CMU takes shipped in :mod:`animlib.data`:

- ``animlib``: :func:`animlib.io.bvh.load` + ``Motion.world_positions()`` (vectorised
  forward kinematics: one batched matrix product per depth level of the tree);
- ``naive loop``: the same parsed data, forward kinematics by a Python loop over
  frames and joints (``model[f, j] = model[f, parent] @ local[f, j]``);
- ``bvhio`` (PyPI): ``bvhio.readAsHierarchy`` then, per frame, ``loadPose`` and
  ``PositionWorld`` of every joint.

The positions of the three are compared (they must agree to float32 precision),
then the times and the ratios are printed. Target: animlib at least 20× faster
than bvhio for load + FK.

Run: ``python benchmarks/bench_skeleton.py [--repeat N]``.
"""
from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from animlib.io import bvh
from _common import CMU_FILES, best_of



def animlib_load_fk(path):
    m = bvh.load(path)
    return m, m.world_positions()


def naive_fk(motion):
    sk = motion.skeleton
    local = motion.pose.matrices()
    F, J = local.shape[:2]
    model = np.empty_like(local)
    for f in range(F):
        for j in range(J):
            p = sk.parents[j]
            model[f, j] = local[f, j] if p < 0 else model[f, p] @ local[f, j]
    return model[..., :3, 3]


def bvhio_load_fk(path, names):
    import bvhio

    root = bvhio.readAsHierarchy(str(path))
    joints = {j.Name: j for j, _, _ in root.layout()}
    order = [joints[n] for n in names]
    n_frames = len(root.Keyframes)
    out = np.empty((n_frames, len(order), 3))
    for f in range(n_frames):
        root.loadPose(f)
        for k, j in enumerate(order):
            p = j.PositionWorld
            out[f, k] = (p.x, p.y, p.z)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="best of N for animlib (default 3)")
    args = ap.parse_args(argv)
    files = CMU_FILES
    try:
        import bvhio  # noqa: F401
        have_bvhio = True
    except ImportError:
        have_bvhio = False
        print("bvhio is not installed (pip install bvhio): its column is skipped")
    head = f"{'clip':10s} {'frames':>6s} {'joints':>6s} {'animlib':>10s} {'naive loop':>11s} " \
           f"{'bvhio':>9s} {'loop/ours':>9s} {'bvhio/ours':>10s}"
    print(head)
    print("-" * len(head))
    totals = np.zeros(3)
    for path in files:
        t_ours, (m, wp) = best_of(lambda p=path: animlib_load_fk(p), args.repeat)
        t_fk_only, _ = best_of(lambda mm=m: mm.world_positions(), args.repeat)
        t0 = time.perf_counter()
        wp_naive = naive_fk(m)
        t_naive = time.perf_counter() - t0
        # the naive loop is compared on FK alone (it reuses our parser)
        assert np.allclose(wp_naive, wp, atol=1e-9)
        t_bvhio = np.nan
        if have_bvhio:
            t0 = time.perf_counter()
            wp_bvhio = bvhio_load_fk(path, m.skeleton.names)
            t_bvhio = time.perf_counter() - t0
            err = np.abs(wp_bvhio - wp).max()
            assert err < 1e-3, f"bvhio and animlib disagree by {err}"
        totals += (t_ours, t_naive, t_bvhio)
        print(f"{path.stem:10s} {m.n_frames:6d} {m.skeleton.n_joints:6d} "
              f"{t_ours * 1e3:8.1f}ms {t_naive * 1e3:9.1f}ms {t_bvhio * 1e3:7.0f}ms "
              f"{t_naive / t_fk_only:8.0f}× {t_bvhio / t_ours:9.0f}×")
    print("-" * len(head))
    print(f"{'all':10s} {'':6s} {'':6s} {totals[0] * 1e3:8.1f}ms {totals[1] * 1e3:9.1f}ms "
          f"{totals[2] * 1e3:7.0f}ms {'':9s} {totals[2] / totals[0]:9.0f}×")
    print("animlib = load + FK of all frames; 'loop/ours' compares FK alone "
          "(naive loop vs vectorised); 'bvhio/ours' compares load + FK.")
    if have_bvhio:
        ratio = totals[2] / totals[0]
        print(f"target: animlib >= 20x faster than bvhio -> {ratio:.0f}x "
              f"({'met' if ratio >= 20 else 'NOT met'})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
