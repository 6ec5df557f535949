"""Benchmark: the CMU takes compressed to real bytes at ACL's error metric and setting.

ACL (the Animation Compression Library) measures error on virtual vertices 3 cm from every
joint, through the hierarchy, with a 0.01 cm threshold, and counts the raw size as 10 float32
per joint per sample. Its published CMU figure (v2.0, 2 534 clips, resampled to 24 fps) is
19.81:1 with a max error of 0.0725 cm and 99.86 % of samples under 0.01 cm. Here every sample
of every joint must be within 0.01 cm, on the bytes: each take is compressed with
:func:`animlib.compress.compress`, its byte string decoded again with
:func:`animlib.compress.decompress`, and the shell error measured against the raw take at
every sample. The takes (:mod:`animlib.data`, CMU subject 2) have their T-pose frame dropped
and 1 unit = 5.6444 cm (``data.CMU_TO_METRES``); two rates: 24 fps (ACL's) and the files'
120 fps.

Printed, measured in the same run: per take the frames, bytes, ratio (raw = 10 floats, and
7 floats: rotation 4 + translation 3), max and 99th-percentile error, share of samples under
0.01 cm; at 24 fps the same takes with nearest rounding (``rounding="nearest"``, no rounding
search); sampling one whole pose at a random time from the decoder against sampling the raw
dense clip (:class:`animlib.clip.Clip`); the time to parse and decode the bytes; clips per
second compressing a list of clips with 1 and 2 worker processes.

Run: ``python benchmarks/bench_compress.py [--tolerance-cm 0.01] [--quick]``.
"""
from __future__ import annotations

import argparse
import os
import resource
import time

import numpy as np

from animlib import compress as cz
from animlib import data, mocap
from animlib.clip import Clip

ACL = ("ACL v2.0 on the CMU database: 2534 clips at 24 fps, 19.81:1, max error 0.0725 cm, "
       "99.86 % of samples under 0.01 cm (raw = 10 float32 per joint per sample)")
TARGETS = {24.0: 20.0, 120.0: 25.0}


def takes(fps):
    out = []
    for name in data.CMU_TAKES:
        m = mocap.drop_tpose(data.cmu(name, length_scale=data.CMU_TO_METRES))
        out.append(m if fps == 120.0 else mocap.resample(m, fps))
    return out


def table(fps, motions, tol):
    print(f"\n== {fps:g} fps: {len(motions)} takes, tolerance {100 * tol:g} cm, 3 cm shell ==")
    print(f"{'take':<8}{'frames':>7}{'bytes':>8}{'ratio':>8}{'7-float':>9}{'max cm':>10}"
          f"{'p99 cm':>10}{'< 0.01 cm':>11}")
    t0 = time.perf_counter()
    clips = cz.compress(motions, tolerance=tol, workers=2, progress=False)
    seconds = time.perf_counter() - t0
    raw = comp = 0
    errs = []
    for m, c in zip(motions, clips, strict=True):
        back = cz.decompress(c.to_bytes())          # from the bytes alone, no skeleton
        e = cz.shell_error(m.skeleton, m.pose, back.decompress())
        errs.append(e.ravel())
        raw, comp = raw + c.raw_nbytes(), comp + len(c.to_bytes())
        print(f"{m.name[:7]:<8}{c.n_frames:>7}{len(c.to_bytes()):>8}{c.ratio:>8.2f}"
              f"{c.ratio7:>9.2f}{100 * e.max():>10.5f}{100 * np.percentile(e, 99):>10.5f}"
              f"{100 * np.mean(e < 1e-4):>10.2f}%")
    e = np.concatenate(errs)
    ratio = raw / comp
    print(f"{'total':<8}{'':>7}{comp:>8}{ratio:>8.2f}{0.7 * ratio:>9.2f}{100 * e.max():>10.5f}"
          f"{100 * np.percentile(e, 99):>10.5f}{100 * np.mean(e < 1e-4):>10.2f}%")
    target = TARGETS.get(fps)
    ok = target is not None and ratio >= target and e.max() <= tol
    print(f"compressed in {seconds:.1f} s (2 workers); target {target:g}:1 with every sample "
          f"<= {100 * tol:g} cm: {'MET' if ok else 'NOT MET'} ({ratio:.2f}:1, max "
          f"{100 * e.max():.5f} cm)")
    return clips


def nearest(motions, clips, tol):
    """The same takes with every value rounded to its nearest code (no rounding search)."""
    near = cz.compress(motions, tolerance=tol, rounding="nearest", workers=2, progress=False)
    raw = sum(c.raw_nbytes() for c in near)
    a, b = sum(len(c.to_bytes()) for c in near), sum(len(c.to_bytes()) for c in clips)
    print(f"nearest rounding instead of the rounding search: {a} bytes, {raw / a:.2f}:1, max "
          f"{100 * max(c.max_error for c in near):.5f} cm (the search stores "
          f"{100 * (1 - b / a):.1f} % fewer bytes)")


def sampling(motion, clip, repeat=2000):
    """Median seconds to sample one whole pose at a random time: decoder vs raw dense clip."""
    rng = np.random.default_rng(0)
    ts = rng.uniform(0, clip.duration, repeat)
    dec = cz.decompress(clip.to_bytes())
    names = list(motion.skeleton.names)
    raw = Clip.from_dense(names, np.arange(motion.pose.shape[0]) / motion.fps, motion.pose)

    def med(fn):
        out = []
        for t in ts:
            a = time.perf_counter()
            fn(t)
            out.append(time.perf_counter() - a)
        return float(np.median(out))

    t_dec, t_raw = med(dec.sample), med(raw.sample)
    t_parse = min(_timed(lambda: cz.decompress(clip.to_bytes()))
                  for _ in range(5))
    print(f"sampling one pose at a random time ({motion.name}, {motion.fps:g} fps): from the "
          f"bytes' decoder {1e6 * t_dec:.0f} us, raw dense clip {1e6 * t_raw:.0f} us "
          f"(decoder / raw = {t_dec / t_raw:.2f}); parsing + decoding the "
          f"{len(clip.to_bytes())} bytes once: {1e3 * t_parse:.2f} ms")


def _timed(fn):
    a = time.perf_counter()
    fn()
    return time.perf_counter() - a


def _cpu():
    """CPU seconds of this process and of its finished children."""
    me = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def throughput(motions, tol):
    """Clips per second (wall clock) and CPU seconds per clip with 1 and 2 workers; the CPU
    time shows whether a slow wall clock is the pool's overhead or a busy machine."""
    items = list(motions) * 2
    for workers in (1, 2):
        c0 = _cpu()
        t = _timed(lambda w=workers: cz.compress(items, tolerance=tol, workers=w,
                                                 progress=False))
        cpu = _cpu() - c0
        print(f"compressing {len(items)} clips (24 fps) with {workers} "
              f"worker{'s' if workers > 1 else ''}: {len(items) / t:.2f} clips/s ({t:.1f} s "
              f"wall, {cpu / len(items):.2f} CPU s per clip; load average "
              f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs)")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tolerance-cm", type=float, default=0.01)
    ap.add_argument("--quick", action="store_true", help="24 fps only")
    args = ap.parse_args(argv)
    tol = args.tolerance_cm / 100.0
    m24 = takes(24.0)
    c24 = table(24.0, m24, tol)
    nearest(m24, c24, tol)
    if not args.quick:
        table(120.0, takes(120.0), tol)
    sampling(m24[0], c24[0])
    throughput(m24, tol)
    print(f"\nreference (not run here): {ACL}")


if __name__ == "__main__":
    main()
