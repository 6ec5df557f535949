"""Benchmark: animlib.ik against ikpy, measured in the same run.

The problem (issue 8): a 6-joint chain with hinge axes z, y, y, z, y, z, unit
links along z and limits ±π; 100 reachable targets made by forward kinematics
of random angles (fixed seed); every solve starts from the zero pose. Printed
per solver: the success rate at 1e-4, the median and max iterations, the mean
time per solve and the ratio to ikpy (ikpy time / ours, so > 1 means faster).

animlib's iterative solvers are vectorised over targets, so two timings are
shown: all 100 targets in one call (divided by 100) and one call per target
(the path a game loop takes: for one target CCD sweeps on Python floats and
the chain's FK uses 2-d products, as numpy's fixed cost per call would
dominate a batch of one). Both are timed once, like ikpy. The last lines say
whether issue 8's target holds in this run: CCD and DLS reach >= 99 % of the
targets and are >= 10x faster per solve than ikpy, batched and one by one.
ikpy counts chain evaluations, not iterations (scipy's least_squares does not
report iterations); they are printed in the iterations columns for reference.

Then the chains nobody tuned on (issue 15): ``GEOMETRIES`` seeded random chains
(:func:`animlib.ik.random_chain`: random hinge axes, link directions and lengths,
4–8 DOF, every other one with ±60° limits) × 100 reachable targets each (forward
kinematics of random angles within the limits), every solve from the zero pose,
one call per target for ccd, dls and ikpy alike, all with their default options
(tolerance 1e-4). Per geometry: success and time per target of each, and ikpy's
time over ours (measured in the same run); the summary row pools all targets
(success over all of them, mean time per target). Issue 15's target: ccd and dls
>= 99.5 % and >= 15x ikpy in the summary row. The benchmark's own chain above is
the table's first row (geometry "bench").

Run: ``.venv/bin/python benchmarks/bench_ik.py`` (``--geometries N`` for fewer or
more random chains, ``--only-random`` to skip the other tables).
"""
from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

from animlib import ik

SEED = 2024
N = 100
GEOMETRIES = 20
GEOMETRY_SEED = 15
TOL = 1e-4
AXES = "zyyzyz"
UNIT = {"y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}


def our_chain() -> ik.Chain:
    joints = [ik.Hinge(UNIT[a], -np.pi, np.pi) for a in AXES] + [ik.Fixed()]
    offsets = np.array([[0.0, 0.0, 0.0]] + [[0.0, 0.0, 1.0]] * 6)
    return ik.Chain(offsets, joints)


def ikpy_chain():
    from ikpy.chain import Chain
    from ikpy.link import OriginLink, URDFLink

    links = [OriginLink()]
    for i, a in enumerate(AXES):
        links.append(URDFLink(name=f"j{i}", origin_translation=[0, 0, 0 if i == 0 else 1],
                              origin_orientation=[0, 0, 0], rotation=list(UNIT[a]),
                              bounds=(-np.pi, np.pi)))
    links.append(URDFLink(name="end", origin_translation=[0, 0, 1], origin_orientation=[0, 0, 0],
                          joint_type="fixed"))
    mask = [False] + [True] * 6 + [False]
    return Chain(links, active_links_mask=mask)


def ikpy_of(chain: ik.Chain):
    """The same chain for ikpy: one URDF link per hinge (origin = our offset), then the end."""
    from ikpy.chain import Chain
    from ikpy.link import OriginLink, URDFLink

    m = chain.n_dofs
    assert chain.n_joints == m + 1 and np.all(chain.dof_joint == np.arange(m))
    assert np.all(chain.rest == np.eye(3)) and np.all(chain.end_offset == 0)
    links = [OriginLink()]
    for i in range(m):
        links.append(URDFLink(name=f"j{i}", origin_translation=chain.offsets[i],
                              origin_orientation=[0, 0, 0], rotation=chain.dof_axis[i],
                              bounds=(float(chain.lower[i]), float(chain.upper[i]))))
    links.append(URDFLink(name="end", origin_translation=chain.offsets[m],
                          origin_orientation=[0, 0, 0], joint_type="fixed"))
    return Chain(links, active_links_mask=[False] + [True] * m + [False])


def geometries(n):
    """``n`` seeded random chains: DOF 4, 5 … 8 in turn, every other one with ±60° limits."""
    rng = np.random.default_rng(GEOMETRY_SEED)
    out = []
    for g in range(n):
        limited = g % 2 == 1
        ch = ik.random_chain(rng, 4 + (g // 2) % 5, limited=limited)
        angles = rng.uniform(ch.lower, ch.upper, (N, ch.n_dofs))
        out.append((f"random {g}", ch, limited, ch.forward(angles)["effector"]))
    return out


def one_by_one(chain, targets):
    """ccd, dls and ikpy, one call per target from the zero pose: {name: (success, s/target,
    restarts)}. The three run target by target, interleaved, so a change of the machine's
    load during the run affects all three alike."""
    kc = ikpy_of(chain)
    z = np.zeros(chain.n_dofs + 2)
    probe = np.linspace(-0.5, 0.5, chain.n_dofs)
    assert np.allclose(kc.forward_kinematics(np.r_[0.0, probe, 0.0])[:3, 3],
                       chain.forward(probe)["effector"], atol=1e-9), "ikpy chain differs"
    zero = chain.zero()
    spent = {"ccd": 0.0, "dls": 0.0, "ikpy": 0.0}
    res = {"ccd": [], "dls": []}
    ikpy_err = []
    clock = time.perf_counter
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for t in targets:
            for name, fn in (("ccd", ik.ccd), ("dls", ik.dls)):
                t0 = clock()
                r = fn(chain, t, theta=zero, tol=TOL)
                spent[name] += clock() - t0
                res[name].append(r)
            t0 = clock()
            sol = kc.inverse_kinematics(t, initial_position=z)
            spent["ikpy"] += clock() - t0
            ikpy_err.append(np.linalg.norm(kc.forward_kinematics(sol)[:3, 3] - t))
    out = {}
    for name, rs in res.items():
        assert all(np.all(ik.limit_violation(chain, r.angles) == 0) for r in rs), name
        ok = np.array([r.converged for r in rs])
        assert np.all(ok == (np.array([r.error for r in rs]) <= TOL)), name
        out[name] = (ok, spent[name] / len(targets), np.array([r.restarts for r in rs]))
    out["ikpy"] = (np.array(ikpy_err) <= TOL, spent["ikpy"] / len(targets), None)
    return out


def random_table(n_geometries) -> bool:
    """Print the random-geometry table; True if issue 15's target holds in this run."""
    rows = [("bench", our_chain(), False, None)] + geometries(n_geometries)
    rng = np.random.default_rng(SEED)
    print(f"\nRandom chains (issue 15): {n_geometries} geometries (seed {GEOMETRY_SEED}) "
          f"+ the benchmark chain, {N} reachable targets each, one call per target from "
          f"zero, tol {TOL:g}")
    head = (f"{'geometry':10s} {'DOF':>3s} {'limits':>6s} | {'ccd':>6s} {'dls':>6s} {'ikpy':>6s}"
            f" | {'ms/target: ccd':>14s} {'dls':>6s} {'ikpy':>7s} | {'x ikpy: ccd':>11s}"
            f" {'dls':>5s} | {'restarts: ccd':>13s} {'dls':>4s}")
    print(head)
    print("-" * len(head))
    pooled = {"ccd": [], "dls": [], "ikpy": []}
    times = {"ccd": [], "dls": [], "ikpy": []}
    restarts = {"ccd": [], "dls": []}
    for name, ch, limited, targets in rows:
        if targets is None:
            targets = ch.forward(rng.uniform(-np.pi, np.pi, (N, ch.n_dofs)))["effector"]
        r = one_by_one(ch, targets)
        for k in pooled:
            pooled[k].append(r[k][0])
            times[k].append(r[k][1])
        for k in restarts:
            restarts[k].append(r[k][2])
        ref = r["ikpy"][1]
        print(f"{name:10s} {ch.n_dofs:3d} {'±60°' if limited else 'none':>6s} | "
              + " ".join(f"{100 * r[k][0].mean():5.1f}%" for k in ("ccd", "dls", "ikpy"))
              + f" | {1e3 * r['ccd'][1]:14.3f} {1e3 * r['dls'][1]:6.3f} {1e3 * ref:7.2f} | "
              f"{ref / r['ccd'][1]:11.1f} {ref / r['dls'][1]:5.1f} | "
              f"{restarts['ccd'][-1].sum():13d} {restarts['dls'][-1].sum():4d}", flush=True)
    print("-" * len(head))
    ok = {k: np.concatenate(v).mean() for k, v in pooled.items()}
    dt = {k: np.mean(v) for k, v in times.items()}
    print(f"{'all':10s} {'4-8':>3s} {'mixed':>6s} | "
          + " ".join(f"{100 * ok[k]:5.1f}%" for k in ("ccd", "dls", "ikpy"))
          + f" | {1e3 * dt['ccd']:14.3f} {1e3 * dt['dls']:6.3f} {1e3 * dt['ikpy']:7.2f} | "
          f"{dt['ikpy'] / dt['ccd']:11.1f} {dt['ikpy'] / dt['dls']:5.1f} | "
          f"{sum(x.sum() for x in restarts['ccd']):13d} "
          f"{sum(x.sum() for x in restarts['dls']):4d}")
    met = True
    for k in ("ccd", "dls"):
        good = ok[k] >= 0.995 and dt["ikpy"] / dt[k] >= 15.0
        met &= good
        print(f"issue 15 target (>= 99.5 %, >= 15x ikpy per target) {k}: "
              f"{'met' if good else 'NOT met'} ({100 * ok[k]:.2f} %, "
              f"{dt['ikpy'] / dt[k]:.1f}x)")
    return met


def timed(fn, repeat=1):
    best = np.inf
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--geometries", type=int, default=GEOMETRIES)
    ap.add_argument("--only-random", action="store_true")
    args = ap.parse_args()
    if args.only_random:
        random_table(args.geometries)
        return
    rng = np.random.default_rng(SEED)
    chain = our_chain()
    angles = rng.uniform(-np.pi, np.pi, (N, 6))
    targets = chain.forward(angles)["effector"]

    rows = []
    ref = None
    try:
        kc = ikpy_chain()
        full = np.zeros((N, 8))
        full[:, 1:7] = angles
        fk = np.array([kc.forward_kinematics(f)[:3, 3] for f in full[:5]])
        assert np.allclose(fk, targets[:5], atol=1e-9), "ikpy chain differs from ours"
        calls = [0]
        fk_orig = kc.forward_kinematics

        def counting(*a, **k):
            calls[0] += 1
            return fk_orig(*a, **k)

        kc.forward_kinematics = counting
        errs, evals = [], []
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            for t in targets:
                calls[0] = 0
                sol = kc.inverse_kinematics(t, initial_position=np.zeros(8))
                evals.append(calls[0])
                errs.append(np.linalg.norm(fk_orig(sol)[:3, 3] - t))
        dt = (time.perf_counter() - t0) / N
        errs = np.array(errs)
        ref = dt
        rows.append(("ikpy (scipy least_squares)", np.mean(errs <= TOL), np.median(evals),
                     np.max(evals), dt, None, "FK evaluations"))
    except ImportError:
        print("ikpy is not installed: no reference (pip install ikpy)")

    solvers = [("ccd", ik.ccd, dict(max_iter=1000)), ("dls", ik.dls, dict(max_iter=1000))]
    zero = chain.zero()
    tb, res = timed(lambda: ik.ccd(chain, targets, theta=zero, tol=TOL, max_iter=3000,
                                   accelerate=False))
    rows.append(("animlib ccd textbook (no pattern move)", res.converged.mean(),
                 np.median(res.iterations), res.iterations.max(), tb / N, None, "batched"))
    for name, fn, kw in solvers:
        tb, res = timed(lambda fn=fn, kw=kw: fn(chain, targets, theta=zero, tol=TOL, **kw), 3)
        ts, singles = timed(lambda fn=fn, kw=kw: [fn(chain, t, theta=zero, tol=TOL, **kw)
                                                  for t in targets])
        assert np.all(ik.limit_violation(chain, res.angles) == 0)
        ok1 = np.array([r.converged for r in singles])
        it1 = np.array([r.iterations for r in singles])
        assert all(np.all(ik.limit_violation(chain, r.angles) == 0) for r in singles)
        rows.append((f"animlib {name}, batched", res.converged.mean(), np.median(res.iterations),
                     res.iterations.max(), tb / N, None, "sweeps" if name == "ccd" else "steps"))
        rows.append((f"animlib {name}, one call per target", ok1.mean(), np.median(it1),
                     it1.max(), ts / N, None,
                     "same iterations as batched" if np.array_equal(it1, res.iterations)
                     else "iterations differ from batched"))

    # FABRIK solves positions of ball joints: same links, unconstrained (not the same problem)
    ball = ik.Chain(np.array([[0.0, 0.0, 0.0]] + [[0.0, 0.0, 1.0]] * 6))
    tb, res = timed(lambda: ik.fabrik(ball, targets, tol=TOL, max_iter=1000), 3)
    rows.append(("animlib fabrik (ball joints), batched", res.converged.mean(),
                 np.median(res.iterations), res.iterations.max(), tb / N, None, "passes"))

    print(f"6-joint chain z,y,y,z,y,z, unit links, limits ±π; {N} targets, seed {SEED}, "
          f"tol {TOL:g}, start at zero")
    print(f"{'solver':40s} {'success':>8s} {'med it':>7s} {'max it':>7s} "
          f"{'ms/solve':>9s} {'× ikpy':>8s}")
    for name, ok, med, mx, dt, _, unit in rows:
        ratio = "" if ref is None else f"{ref / dt:8.1f}"
        print(f"{name:40s} {100 * ok:7.0f}% {med:7.0f} {mx:7.0f} {1e3 * dt:9.3f} {ratio:>8s}"
              + (f"   ({unit})" if unit else ""))

    if ref is not None:
        for name, ok, _, _, dt, _, _ in rows:
            if name.startswith(("animlib ccd,", "animlib dls,")):
                met = ok >= 0.99 and ref / dt >= 10.0
                print(f"issue 8 target (>= 99 %, >= 10x ikpy) {name[8:]:28s} "
                      f"{'met' if met else 'NOT met'}")

    # two-bone: 10⁵ limbs in one vectorised call
    n = 100_000
    a = np.zeros((n, 3))
    b = a + rng.normal(size=(n, 3))
    c = b + rng.normal(size=(n, 3))
    t = rng.normal(size=(n, 3))
    pole = rng.normal(size=(n, 3))
    dt, r = timed(lambda: ik.two_bone(a, t, pole, mid=b, end=c), 3)
    print(f"two_bone: {n} solves in one call: {1e3 * dt:.1f} ms "
          f"({1e9 * dt / n:.0f} ns per solve); reached {r.reached.mean():.0%} "
          "(random targets, some out of reach)")
    arm = ik.Chain(np.array([[0, 0, 0], [0.3, 0, 0], [0.25, 0, 0]]),
                   [ik.Ball(), ik.Hinge((0, 0, 1)), ik.Ball()])
    th = rng.uniform(-1, 1, (10_000, 7))
    f = arm.forward(th)
    dt, r = timed(lambda: ik.arm7(arm, f["effector"], target_rotation=f["effector_rotation"],
                                  swivel=0.3), 3)
    print(f"arm7 (position + rotation, given swivel): 10^4 solves in {1e3 * dt:.1f} ms, "
          f"max error {r.error.max():.1e}")
    dt, r = timed(lambda: ik.arm7(arm, f["effector"][:100],
                                  target_rotation=f["effector_rotation"][:100],
                                  swivel="min_change", theta=th[:100]))
    print(f"arm7 swivel='min_change' (360 swivel samples): {1e3 * dt / 100:.2f} ms per solve")
    random_table(args.geometries)


if __name__ == "__main__":
    main()
