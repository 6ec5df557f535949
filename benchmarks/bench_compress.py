"""Benchmark: channel compression of the CMU clips at ACL's error metric.

ACL (the Animation Compression Library) measures error on virtual vertices 3 cm
from every joint, through the hierarchy, with a threshold of 0.01 cm; on the CMU
database it reports 21.77:1 (v2.1.0; raw = 10 float32 per joint per sample; at
24 fps; its max error there is 0.0495 cm, the 99th percentile 0.0089 cm). The
issue's target is stricter on the error: at least 22:1 with a *max* shell error
of at most 0.01 cm over all joints and frames. This
script compresses the CMU takes shipped in :mod:`animlib.data` with
:func:`animlib.compress.compress` at that metric and prints, measured in the same
run:

- ``animlib``: size ratio, max and 99th-percentile shell error, compression time,
  decompression time of every frame; the keyframe method alone; the bits per
  frame against the 22:1 budget and the rates per body group;
- ``lzma`` (Python's standard library, lossless) and ``float16`` (every value
  rounded to half precision) on the same raw float32 streams, as peers.

The CMU length unit is checked against the skeleton's height: with 1 unit =
0.056444 m the T-pose joints of subject 02 span 1.47 m from the toes to the end
site above the head joint (the skull and the soles add the rest of an adult's
height). The takes start with a T-pose frame, which is
dropped (as a clean-up pass would). Two sample rates are reported: the file's
120 fps and 24 fps (resampled), the rate of the CMU FBX conversion that ACL's
published numbers use.

Run: ``python benchmarks/bench_compress.py [--tolerance-cm 0.01]``.
"""
from __future__ import annotations

import argparse
import lzma
import time

import numpy as np

from animlib import compress as cz
from animlib import mocap
from animlib.io import bvh
from animlib.skeleton import Pose
from _common import CMU_FILES

CMU_TO_METRES = 0.056444
TARGET = 22.0
ACL_CMU = ("ACL v2.1.0 on the CMU database (docs/cmu_performance.md): 2534 clips at 24 fps, "
           "raw 1429.38 MB = 10 float32 x bones x samples (about 44 bones per sample: the FBX "
           "skeleton, not the BVH's 31), 0.01 cm threshold per clip, 3 cm shell: 21.77:1, "
           "max error 0.0495 cm, p99 0.0089 cm, 99.96 % of samples below 0.01 cm")
GROUPS = {"hips": ("Hips",), "legs": ("UpLeg", "Leg", "Foot", "Toe"),
          "spine, neck, head": ("Back", "Spine", "Neck", "Head"),
          "arms": ("Arm", "ForeArm"), "hands, fingers, thumbs": ("Hand", "Finger", "Thumb")}


def group_of(name: str) -> str:
    if name == "Hips":
        return "hips"
    for g, keys in list(GROUPS.items())[1:]:
        if any(k in name for k in keys) and not (g == "arms" and "Hand" in name):
            if g == "legs" and "Arm" in name:
                continue
            return g
    return "other"


def breakdown(comp, sk):
    """Rate per component, averaged over frames, by body group (segments method only)."""
    bits = {}
    for c in comp:
        if c.method != "segments":
            continue
        lengths = np.diff(np.append(np.arange(0, c.n_frames, cz.SEGMENT_FRAMES), c.n_frames))
        for (tgt, j, _k), b in zip(c.components, c.bit_rates, strict=True):
            g = ("hips (translation)" if tgt == "translation" else group_of(sk.names[j]))
            n = np.log2(cz.SEGMENT_LEVELS[b] + 1.0)
            s = bits.setdefault(g, [0.0, 0, 0])
            s[0] += float((n * lengths).sum())
            s[1] += c.n_frames
            s[2] += 1
    return bits


def raw_streams(pose: Pose) -> np.ndarray:
    """The raw 10 float32 per joint per sample."""
    return np.concatenate([pose.scale, pose.rotation, pose.translation], -1).astype(np.float32)


def float16_error(sk, pose):
    h = raw_streams(pose).astype(np.float16).astype(float)
    q = h[..., 3:7] / np.linalg.norm(h[..., 3:7], axis=-1, keepdims=True)
    return cz.shell_error(sk, pose, Pose(h[..., :3], q, h[..., 7:]))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tolerance-cm", type=float, default=0.01)
    args = ap.parse_args(argv)
    files = CMU_FILES
    tol = args.tolerance_cm / 100.0
    takes = [mocap.drop_tpose(bvh.load(f, length_scale=CMU_TO_METRES)) for f in files]
    first = bvh.load(files[0], length_scale=CMU_TO_METRES)
    pts = first.world_positions(end_sites=True)[0]
    print(f"CMU unit check: T-pose height {pts[:, 1].max() - pts[:, 1].min():.3f} m "
          f"with 1 unit = {100 * CMU_TO_METRES:.2f} cm")
    print(f"metric: shell distance 3 cm, tolerance {args.tolerance_cm:g} cm; "
          f"raw = 10 float32 per joint per sample")
    for fps in (None, 24.0):
        items = []
        for f, m in zip(files, takes, strict=True):
            mm = m if fps is None else mocap.resample(m, fps)
            items.append((f.stem, mm.skeleton, mm.pose, mm.fps))
        t0 = time.perf_counter()
        rep, comp = cz.report(items, tolerance=tol)
        t_comp = time.perf_counter() - t0
        t0 = time.perf_counter()
        for c in comp:
            c.decompress()
        t_dec = time.perf_counter() - t0
        frames = sum(c.n_frames for c in comp)
        raw = b"".join(raw_streams(p).tobytes() for _, _, p, _ in items)
        lz = len(lzma.compress(raw, preset=9))
        f16 = np.concatenate([float16_error(sk, p).ravel() for _, sk, p, _ in items])
        # the keyframe method alone, measured in the same run (the previous compressor)
        t0 = time.perf_counter()
        rep_k, _ = cz.report(items, tolerance=tol, method="keys")
        t_keys = time.perf_counter() - t0
        rate = "120 fps (file)" if fps is None else "24 fps (resampled)"
        print(f"\n== {rate}: {len(items)} clips, {frames} frames ==")
        print(rep)
        print(f"animlib : ratio {rep.ratio:6.2f}:1  max {100 * rep.max_error:.5f} cm  "
              f"p99 {100 * rep.p99_error:.4f} cm  compress {t_comp:.2f} s, decompress all "
              f"frames {1e3 * t_dec:.1f} ms")
        print(f"  keys  : ratio {rep_k.ratio:6.2f}:1  max {100 * rep_k.max_error:.4f} cm  "
              f"(method='keys' alone, {t_keys:.2f} s)")
        print(f"lzma    : ratio {len(raw) / lz:6.2f}:1  (lossless)")
        print(f"float16 : ratio {2.0:6.2f}:1  max {100 * f16.max():.4f} cm  "
              f"p99 {100 * np.percentile(f16, 99):.4f} cm")
        print(f"animlib / lzma size ratio: {lz / rep.compressed_bytes:.1f}x smaller")
        J = items[0][1].n_joints
        per_frame = 8 * rep.compressed_bytes / frames
        print(f"bits per frame: {per_frame:.0f} (raw {J * 320}; {TARGET:g}:1 allows "
              f"{J * 320 / TARGET:.0f})")
        groups = breakdown(comp, items[0][1])
        if groups:
            print("mean rate per animated component (bits per sample, before the lossless "
                  "prediction/Rice stage):")
            for g, (s, n, k) in groups.items():
                print(f"  {g:<24}{k / len(comp):5.1f} components  {s / n:5.2f} bits")
        ok = rep.ratio >= TARGET and rep.max_error <= tol
        print(f"target {TARGET:g}:1 at max error <= {args.tolerance_cm:g} cm: "
              f"{'MET' if ok else 'NOT MET'} ({rep.ratio:.2f}:1, max "
              f"{100 * rep.max_error:.4f} cm)")
    print(f"\nreference (not run here): {ACL_CMU}")


if __name__ == "__main__":
    main()
