"""Benchmark: a 2D blend-space pose for 1 000 characters in one vectorised call.

The clips are the CMU motion-capture takes shipped in :mod:`animlib.data` (31 joints),
placed on a 2D pad and blended by gradient-band weights
(:class:`animlib.blend.BlendSpace2D`). Each character has its own point on the pad
and its own phase. Measured in the same run:

- ``vectorised``: one ``pad.pose(phases (N,), {"vx": (N,), "vz": (N,)})`` call;
- ``loop``: the same tree evaluated character by character in a Python loop.

The poses of the two are compared, then times and the ratio are printed.

Run: ``python benchmarks/bench_blend.py [--characters N] [--repeat R]``.
"""
from __future__ import annotations

import argparse

import numpy as np

from animlib import blend, data, mocap
from _common import CMU_FILES, best_of



def subject():
    """(skeleton, clips, points, label): the shipped CMU takes on a 2D pad."""
    takes = [mocap.drop_tpose(data.cmu(f.stem, length_scale=data.CMU_TO_METRES))
             for f in CMU_FILES]
    clips = [t.clip for t in takes]
    points = np.array([[0.0, 1.0], [0.0, 3.0], [1.0, 0.0], [-1.0, 0.0]])[:len(clips)]
    return takes[0].skeleton, clips, points, f"CMU {', '.join(f.stem for f in CMU_FILES)}"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--characters", type=int, default=1000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    sk, clips, points, label = subject()
    pad = blend.BlendSpace2D([blend.ClipNode(c, sk) for c in clips], points, ("vx", "vz"))
    rng = np.random.default_rng(0)
    N = args.characters
    lo, hi = points.min(axis=0), points.max(axis=0)
    vel = rng.uniform(lo, hi, (N, 2))
    phase = rng.random(N)

    def vectorised():
        return pad.pose(phase, {"vx": vel[:, 0], "vz": vel[:, 1]})

    def loop():
        return [pad.pose(phase[i], {"vx": vel[i, 0], "vz": vel[i, 1]}) for i in range(N)]

    tv, pv = best_of(vectorised, args.repeat)
    tl, pl = best_of(loop, 1)
    rot = np.stack([p.rotation for p in pl])
    assert np.allclose(np.abs(np.einsum("...i,...i->...", rot, pv.rotation)), 1, atol=1e-9)
    print(f"subject: {label}; {sk.n_joints} joints, {len(clips)} clips on the pad")
    print(f"{N} characters, one 2D blend-space pose each (gradient band, {len(clips)}-way "
          "SQT blend, phase-synchronised sampling)")
    print(f"  vectorised call : {1e3 * tv:9.2f} ms  ({1e6 * tv / N:.2f} µs per character)")
    print(f"  per-character loop: {1e3 * tl:7.2f} ms  ({1e6 * tl / N:.2f} µs per character)")
    print(f"  ratio loop / vectorised: {tl / tv:.1f}x")


if __name__ == "__main__":
    main()
