"""Skinning benchmark: animlib against libigl, measured in the same run.

Case: 100 000 vertices × 4 influences × 20 joints, a random rigid palette.

- LBS: ``animlib.skinning.lbs`` against libigl's ``lbs_matrix`` product ``M @ T``
  (``M`` built once outside the timing, as libigl intends).
- DQS: ``animlib.skinning.dqs`` against libigl's C++ ``igl.dqs``. Only the
  libigl 2.5.1 wheel has ``dqs``, and it needs numpy < 2, so it runs in a separate
  interpreter: ``bash dev setup`` makes it in ``.venv-igl251/`` (by hand: ``python3 -m venv
  .venv-igl251 && .venv-igl251/bin/pip install libigl==2.5.1 "numpy<2"``), or set
  ``ANIMLIB_IGL251_PYTHON`` to another one. Our DQS is timed in the same interpreter, in
  alternating blocks, so the ratio compares the two under the same machine load:
  once validated on every call (``dqs(vertices, joints, weights, palette)``) and
  once with the weights validated up front (``dqs(vertices, Influences, None,
  palette)``, what a per-frame loop does -- libigl validates nothing). Both also
  pinned to one core, since libigl's ``dqs`` is multi-threaded.
- Twist slider: one update of a 20 000-vertex candy cylinder, skinned (DQS and
  LBS) and rendered off-screen with pyvista (EGL), screenshot included.

Targets (issue 6): LBS ≤ 1.5× libigl's product, DQS ≤ 2× libigl's ``dqs`` and
≤ 2.5× our LBS, slider update < 50 ms. Times are the minimum of repeated runs.

Run: ``.venv/bin/python benchmarks/bench_skinning.py``
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from animlib.viz._headless import configure

configure(off_screen=True)       # off-screen VTK (EGL) before pyvista is imported

from animlib.lessons import models  # noqa: E402
from animlib import quaternion as quat  # noqa: E402
from animlib import skinning as sk  # noqa: E402

V, K, J = 100_000, 4, 20
REPEAT = 15


def case(seed=0):
    rng = np.random.default_rng(seed)
    verts = rng.normal(size=(V, 3))
    joints = np.argsort(rng.random((V, J)), axis=1)[:, :K]
    w = rng.random((V, K)) + 0.01
    w /= w.sum(axis=1, keepdims=True)
    # rotations below 90°: every pair of joint quaternions then has a positive dot
    # product, so libigl's dqs (which blends without hemisphere alignment) and ours
    # must agree to rounding; the timing does not depend on the angles
    axes = rng.normal(size=(J, 3))
    q = quat.from_axis_angle(axes / np.linalg.norm(axes, axis=1, keepdims=True),
                             rng.uniform(0.0, 0.49 * np.pi, J))
    t = rng.normal(size=(J, 3))
    pal = np.tile(np.eye(4), (J, 1, 1))
    pal[:, :3, :3] = quat.to_matrix(q)
    pal[:, :3, 3] = t
    return verts, joints, w, pal, q, t


IGL251_SCRIPT = r"""
import sys, json, os, time
sys.path.insert(0, sys.argv[4])                       # the repository, for animlib
import numpy as np
import igl
from animlib import skinning as sk
d = np.load(sys.argv[1])
v, w, q, t = d["v"], d["w"], d["q_xyzw"], d["t"]
joints, weights, pal = d["joints"], d["weights"], d["palette"]
infl = sk.Influences(joints, weights, len(pal))        # validated once, outside the timing
fns = {"igl": lambda: igl.dqs(v, w, q, t),
       "ours": lambda: sk.dqs(v, joints, weights, pal),
       "ours_infl": lambda: sk.dqs(v, infl, None, pal)}
u = fns["igl"]()
ours = fns["ours"]()
assert np.array_equal(ours, fns["ours_infl"]())
n = max(1, int(sys.argv[3]) // 3)

def best(suffix=""):
    times = {k: [] for k in fns}
    for _ in range(3):                                # blocks in turn: same machine load
        for k, f in fns.items():
            for _ in range(n):
                t0 = time.perf_counter()
                f()
                times[k].append(time.perf_counter() - t0)
    return {k + suffix: min(ts) for k, ts in times.items()}

res = best()
res.update(numpy=np.__version__, diff=float(np.abs(u - ours).max()))
# libigl's dqs runs on all cores (igl::parallel_for), numpy on one: time both on one core too
if hasattr(os, "sched_setaffinity") and len(os.sched_getaffinity(0)) > 1:
    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    res.update(best("_1core"))
np.save(sys.argv[2], u)
print(json.dumps(res))
"""


def interleaved(fns, repeat=REPEAT, blocks=3):
    """Minimum time of each function, timed in alternating blocks of calls.

    Blocks (not single calls) in turn, so both share the machine's load while a
    BLAS call's spinning worker threads do not slow the call right after it.
    """
    for f in fns:
        f()
    times = [[] for _ in fns]
    for _ in range(blocks):
        for f, ts in zip(fns, times, strict=True):
            for _ in range(max(1, repeat // blocks)):
                t0 = time.perf_counter()
                f()
                ts.append(time.perf_counter() - t0)
    return [min(ts) for ts in times]


def bench_igl_dqs(verts, dense, q, t, joints, weights, pal):
    peer = Path(__file__).resolve().parents[1] / ".venv-igl251" / "bin" / "python"
    py = os.environ.get("ANIMLIB_IGL251_PYTHON") or str(peer)
    if not Path(py).exists():
        return None, f"not measured: no libigl 2.5.1 interpreter at {py}"
    repo = str(Path(__file__).resolve().parents[1])
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp) / "case.npz"
        out = Path(tmp) / "u.npy"
        np.savez(data, v=verts, w=dense, q_xyzw=quat.to_xyzw(q), t=t, joints=joints,
                 weights=weights, palette=pal)
        res = subprocess.run([py, "-c", IGL251_SCRIPT, str(data), str(out), str(REPEAT), repo],
                             capture_output=True, text=True, timeout=600)
        if res.returncode != 0:
            return None, "not measured: " + res.stderr.strip().splitlines()[-1]
        info = json.loads(res.stdout.strip().splitlines()[-1])
        return (info, np.load(out)), f"libigl 2.5.1 dqs (numpy {info['numpy']})"


def bench_slider(n_target=20_000):
    """One twist-slider update: skin, upload, render off-screen, read the image back.

    Measured with pyvista's default 8× multisampling and with it off (on Mesa's
    software rasteriser multisampling is most of the render time).
    """
    from animlib import viz
    from animlib.viz.scene import pv

    rings = 401
    segments = n_target // rings
    mesh = models.candy_cylinder(2, rings=rings, segments=segments)
    angles = np.linspace(0.0, np.pi, 12)
    pals = models.twist_palette(mesh, angles)
    out = {}
    for method, samples in (("dqs", None), ("dqs", 0), ("lbs", 0)):
        poly = viz.skinned_polydata(mesh)
        pl = pv.Plotter(off_screen=True, window_size=(480, 360))
        if samples is not None:
            pl.ren_win.SetMultiSamples(samples)
        pl.add_mesh(poly, color="tan", smooth_shading=True)
        pl.render()
        times = []
        for rep in range(2):
            for pal in pals:
                t0 = time.perf_counter()
                poly.points = sk.skin(mesh, pal, method)
                pl.render()
                pl.screenshot(return_img=True)
                if rep:
                    times.append(time.perf_counter() - t0)
        pl.close()
        key = f"{method}, {'default multisampling' if samples is None else 'no multisampling'}"
        out[key] = (float(np.min(times)), float(np.median(times)))
    # the lessons' own slider view: SliderView.set = skin + render + screenshot + PNG
    sv = viz.skinning_comparison(mesh, lambda a: models.twist_palette(mesh, a),
                                 methods=("dqs",), window_size=(480, 360), anti_aliasing=False)
    times = []
    for deg in np.linspace(0.0, 180.0, 13):
        t0 = time.perf_counter()
        sv.set(angle=float(deg))
        times.append(time.perf_counter() - t0)
    sv.plotter.close()
    out["viz.skinning_comparison SliderView.set (dqs, PNG included)"] = (
        float(np.min(times[1:])), float(np.median(times[1:])))
    return len(mesh.vertices), out


def main():
    verts, joints, w, pal, q, t = case()
    print(f"skinning benchmark: {V} vertices x {K} influences x {J} joints, min of {REPEAT}")

    infl = sk.Influences(joints, w, J)         # validated once, as a per-frame loop would
    flipped = pal.copy()                      # joints more than 180° apart: alignment flips
    flipped[:, :3, :3] = quat.to_matrix(quat.random(shape=J, rng=np.random.default_rng(1)))
    t_lbs, t_dqs, t_log, t_sph, t_lbs_i, t_dqs_i, t_dqs_f = interleaved(
        [lambda m=m: sk.METHODS[m](verts, joints, w, pal)
         for m in ("lbs", "dqs", "log_matrix", "spherical")]
        + [lambda: sk.lbs(verts, infl, None, pal), lambda: sk.dqs(verts, infl, None, pal),
           lambda: sk.dqs(verts, infl, None, flipped)])
    print(f"  animlib lbs        {t_lbs * 1e3:8.2f} ms")
    print(f"  animlib dqs        {t_dqs * 1e3:8.2f} ms   ({t_dqs / t_lbs:.2f}x our lbs; "
          "target <= 2.5x)")
    print(f"  with Influences (weights validated once): lbs {t_lbs_i * 1e3:.2f} ms, dqs "
          f"{t_dqs_i * 1e3:.2f} ms ({t_dqs_i / t_lbs_i:.2f}x); dqs with hemisphere flips "
          f"{t_dqs_f * 1e3:.2f} ms")
    print(f"  animlib log_matrix {t_log * 1e3:8.2f} ms   ({t_log / t_lbs:.2f}x our lbs)")
    print(f"  animlib spherical  {t_sph * 1e3:8.2f} ms   ({t_sph / t_lbs:.2f}x our lbs)")

    dense = sk.to_dense(joints, w, J)
    try:
        import igl

        m = igl.lbs_matrix(verts, dense)
        tt = np.ascontiguousarray(pal[:, :3, :].transpose(0, 2, 1).reshape(J * 4, 3))
        err = np.abs(m @ tt - sk.lbs(verts, joints, w, pal)).max()
        t_lbs2, t_lbs3, t_igl = interleaved([lambda: sk.lbs(verts, joints, w, pal),
                                             lambda: sk.lbs(verts, infl, None, pal),
                                             lambda: m @ tt])
        print(f"  libigl lbs_matrix product {t_igl * 1e3:8.2f} ms  (max |diff| {err:.1e}); "
              f"animlib lbs / libigl = {t_lbs2 / t_igl:.2f}, with Influences "
              f"{t_lbs3 / t_igl:.2f}  (target <= 1.5; alternating blocks)")
    except ImportError:
        print("  libigl lbs_matrix: not measured (pip install libigl)")

    res, label = bench_igl_dqs(verts, dense, q, pal[:, :3, 3], joints, w, pal)
    if res is None:
        print(f"  libigl dqs: {label}")
    else:
        info, u = res
        err = np.abs(u - sk.dqs(verts, joints, w, pal)).max()
        print(f"  {label} {info['igl'] * 1e3:8.2f} ms (max |diff| to ours {err:.1e}); "
              "animlib in the same process:")
        for sfx in ("", "_1core"):
            if "igl" + sfx not in info:
                continue
            if sfx:
                print(f"    both pinned to one core (libigl's dqs is multi-threaded): libigl "
                      f"{info['igl_1core'] * 1e3:.2f} ms")
            for key, what in (("ours", "dqs(vertices, joints, weights, palette), validated"),
                              ("ours_infl", "dqs(vertices, Influences, None, palette)")):
                print(f"      animlib {what:52s} {info[key + sfx] * 1e3:6.2f} ms, "
                      f"/ libigl = {info[key + sfx] / info['igl' + sfx]:.2f}  (target <= 2)")

    try:
        n, out = bench_slider()
        for method, (tmin, tmed) in out.items():
            print(f"  twist slider, {n} vertices, {method} + off-screen render + screenshot: "
                  f"min {tmin * 1e3:.1f} ms, median {tmed * 1e3:.1f} ms  (target < 50 ms)")
    except Exception as exc:  # noqa: BLE001 - report, do not hide
        print(f"  twist slider: not measured ({type(exc).__name__}: {exc})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
