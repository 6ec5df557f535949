"""Benchmark animlib.curves against splines and scipy, measured in the same run.

Run: ``.venv/bin/python benchmarks/bench_curves.py``

Prints times and ratios for
* evaluating 20 000 points on a 3-D Catmull-Rom / Kochanek-Bartels curve
  (target: >= 100x faster than ``splines``, within 2x of scipy's
  ``CubicHermiteSpline`` on the same segments);
* arc-length queries s -> point, ours in a batch of 1e5, ``splines.UnitSpeedAdapter``
  on a few queries (target: >= 1000x faster per query), with our accuracy
  ``max |s(t(s)) - s| / length`` (target <= 1e-10).
"""
from __future__ import annotations

import time

import numpy as np

from animlib import curves


def best(fn, repeat=5, number=1):
    """Best wall time of ``number`` calls, over ``repeat`` rounds (seconds per call)."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        times.append((time.perf_counter() - t0) / number)
    return min(times)


def main():
    import splines
    from scipy.interpolate import CubicHermiteSpline

    rng = np.random.default_rng(0)
    pts = rng.normal(size=(50, 3))
    n_eval = 20_000

    ours_cr = curves.CatmullRom(pts)
    ours_kb = curves.KochanekBartels(pts, tension=0.2, continuity=-0.3, bias=0.4)
    ref_cr = splines.CatmullRom(pts)
    ref_kb = splines.KochanekBartels(pts, tcb=(0.2, -0.3, 0.4))
    g = ours_cr.grid
    sci = CubicHermiteSpline(g, pts, ours_cr.evaluate(g, 1), axis=0)

    t = np.sort(rng.uniform(g[0], g[-1], n_eval))
    np.testing.assert_allclose(sci(t), ours_cr.evaluate(t), atol=1e-12)

    rows = []
    t_ours_cr = best(lambda: ours_cr.evaluate(t))
    t_ours_kb = best(lambda: ours_kb.evaluate(t))
    t_sci = best(lambda: sci(t))
    t_spl_cr = best(lambda: ref_cr.evaluate(t), repeat=1)
    t_spl_kb = best(lambda: ref_kb.evaluate(t), repeat=1)
    rows.append(("evaluate 20k, CatmullRom", t_ours_cr, "splines.CatmullRom", t_spl_cr))
    rows.append(("evaluate 20k, KochanekBartels", t_ours_kb, "splines.KochanekBartels", t_spl_kb))
    rows.append(("evaluate 20k, CatmullRom", t_ours_cr, "scipy CubicHermiteSpline", t_sci))

    cen = curves.CatmullRom(pts, alpha=0.5)
    gc = cen.grid
    sci_c = CubicHermiteSpline(gc, pts, cen.evaluate(gc, 1), axis=0)
    tc = np.sort(rng.uniform(gc[0], gc[-1], n_eval))
    np.testing.assert_allclose(sci_c(tc), cen.evaluate(tc), atol=1e-12)
    rows.append(("evaluate 20k, centripetal CR", best(lambda: cen.evaluate(tc)),
                 "scipy CubicHermiteSpline", best(lambda: sci_c(tc))))

    t_ours_d1 = best(lambda: ours_cr.evaluate(t, 1))
    t_sci_d1 = best(lambda: sci(t, 1))
    rows.append(("evaluate 20k, 1st derivative", t_ours_d1, "scipy CubicHermiteSpline", t_sci_d1))

    # arc length: a batch of 1e5 queries s -> point on the curve
    n_q = 100_000
    t_build = best(lambda: curves.by_arc_length(ours_cr), repeat=3)
    arc = curves.by_arc_length(ours_cr)
    s = rng.uniform(0, arc.length, n_q)
    t_query = best(lambda: arc.evaluate(s), repeat=3) / n_q
    err = np.abs(arc.arc_length(arc.parameter(s)) - s).max() / arc.length
    ref_arc = splines.UnitSpeedAdapter(ref_cr)
    s_ref = rng.uniform(0, ref_arc.grid[-1], 5)
    t0 = time.perf_counter()
    ref_arc.evaluate(s_ref)
    t_ref_query = (time.perf_counter() - t0) / len(s_ref)
    rows.append(("arc-length query (batch 1e5)", t_query, "splines.UnitSpeedAdapter", t_ref_query))

    print(f"{'task':34s} {'ours':>12s}   {'peer':26s} {'peer time':>12s} {'peer/ours':>10s}")
    for name, ours, peer, peer_t in rows:
        print(f"{name:34s} {ours * 1e3:10.3f}ms   {peer:26s} {peer_t * 1e3:10.3f}ms "
              f"{peer_t / ours:9.1f}x")
    print(f"arc-length table build: {t_build * 1e3:.2f} ms ({arc.table_size} pieces); "
          f"length {arc.length:.12f} vs splines {ref_arc.grid[-1]:.12f}")
    print(f"arc-length accuracy: max |s(t(s)) - s| / length = {err:.2e} (target 1e-10)")
    print("targets: splines eval >= 100x, scipy eval ratio >= 0.5x, UnitSpeedAdapter >= 1000x")


if __name__ == "__main__":
    main()
