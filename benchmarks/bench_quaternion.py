"""Benchmark animlib.quaternion against scipy, numpy-quaternion and pytransform3d.

Measures, in one run and on the same inputs, the best of several repeats
(CPU time of this process by default, ``--clock wall`` for elapsed time) of

* composition of 10⁶ pairs (Hamilton product),
* rotation of 10⁶ vectors by 10⁶ quaternions (one each),
* slerp of 10⁶ pairs at 10⁶ parameters, and of one pair at 10⁶ parameters,
* 10⁵ rotation matrix → quaternion conversions,

and prints a table of times and of each peer's time divided by ours (a ratio
above 1 means animlib is faster). The contenders are timed interleaved (one
call of each per repeat), so a busy machine slows all of them alike.

What is compared, exactly
-------------------------
* scipy ``Rotation`` objects are built before timing (their ``from_quat``
  normalises, like our unit check, which *is* timed), so scipy's rows are the
  bare ``p * q`` / ``apply`` / ``Slerp.__call__``; one extra row shows
  ``from_quat + apply`` for the cost a user of raw arrays pays.
* scipy's ``Slerp`` interpolates along one sequence of keys. For 10⁶ pairs it
  gets the sequence ``k_0 .. k_N`` (N + 1 keys at times 0..N) and the times
  ``i + t_i``: segment ``i`` is the pair ``(k_i, k_{i+1})``. animlib gets
  ``slerp(k[:-1], k[1:], t)``: the same 10⁶ interpolations. ``Slerp``'s
  constructor already computes the relative rotation of every segment (half of
  the work), so the row the target is checked against is "construct + call",
  which starts from the same raw keys as animlib; "call only" is printed too.
  A third scipy row uses the batched
  ``r0 * Rotation.from_rotvec(t * (r0.inv() * r1).as_rotvec())``.
* numpy-quaternion's ``slerp_vectorized`` does not take the shortest path; our
  slerp does (the flip is included in our time).
* pytransform3d has no batched vector rotation by quaternions; its row is
  ``matrices_from_quaternions`` followed by a matrix-vector product.

Targets (checked with the full sizes; the script exits with status 1 if one
fails): composition ≥ 10× scipy and within 4× of numpy-quaternion; slerp of
pairs ≥ 8× scipy ``Slerp`` (construct + call); vector rotation and matrix → quaternion ≥ 1.2×
scipy.

Usage::

    python benchmarks/bench_quaternion.py            # full sizes, checks targets
    python benchmarks/bench_quaternion.py --quick    # 100x smaller, no check
"""
from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from animlib import quaternion as quat


def _best(funcs: dict, repeats: int, clock) -> dict:
    """Best time of each callable over ``repeats`` interleaved rounds."""
    best = {name: np.inf for name in funcs}
    slow = set()
    for name, f in funcs.items():          # warm-up (allocator, caches, imports)
        t0 = clock()
        f()
        if clock() - t0 > 1.0:              # a peer slower than 1 s: time it once more only
            slow.add(name)
    for r in range(repeats):
        for name, f in funcs.items():
            if name in slow and r > 0:
                continue
            t0 = clock()
            f()
            best[name] = min(best[name], clock() - t0)
    return best


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="100x smaller sizes; no target check")
    ap.add_argument("--repeats", type=int, default=None, help="repeats (default 7, quick 3)")
    ap.add_argument("--clock", choices=("cpu", "wall"), default="cpu",
                    help="cpu: this process's CPU time (default; robust on a shared machine, "
                         "all contenders are single-threaded); wall: elapsed time")
    args = ap.parse_args(argv)

    import quaternion as npq                       # numpy-quaternion
    import pytransform3d.batch_rotations as pbr
    from scipy.spatial.transform import Rotation, Slerp

    n = 10**4 if args.quick else 10**6
    n_mat = 10**3 if args.quick else 10**5
    repeats = args.repeats or (3 if args.quick else 7)
    clock = time.process_time if args.clock == "cpu" else time.perf_counter
    rng = np.random.default_rng(0)

    p, q = quat.random(shape=n, rng=rng), quat.random(shape=n, rng=rng)
    v = rng.normal(size=(n, 3))
    t = rng.random(n)
    keys = quat.random(shape=n + 1, rng=rng)
    k0, k1 = keys[:-1].copy(), keys[1:].copy()
    mats = quat.to_matrix(quat.random(shape=n_mat, rng=rng))

    sp, sq = Rotation.from_quat(quat.to_xyzw(p)), Rotation.from_quat(quat.to_xyzw(q))
    s_k0, s_k1 = Rotation.from_quat(quat.to_xyzw(k0)), Rotation.from_quat(quat.to_xyzw(k1))
    s_keys, s_key_times = Rotation.from_quat(quat.to_xyzw(keys)), np.arange(n + 1.0)
    s_slerp = Slerp(s_key_times, s_keys)
    s_times = np.arange(n) + t
    s_pair = Slerp([0.0, 1.0], Rotation.from_quat(quat.to_xyzw(keys[:2])))
    q_xyzw = quat.to_xyzw(q)
    np_p, np_q = npq.from_float_array(p), npq.from_float_array(q)
    np_k0, np_k1 = npq.from_float_array(k0), npq.from_float_array(k1)
    np_v = npq.from_vector_part(v)

    def s_batched_slerp():
        return s_k0 * Rotation.from_rotvec((s_k0.inv() * s_k1).as_rotvec() * t[:, None])

    def pt_rotate():
        return np.einsum("nij,nj->ni", pbr.matrices_from_quaternions(q), v)

    groups = [
        ("composition", n, {
            "animlib mul": lambda: quat.mul(p, q),
            "scipy Rotation p * q": lambda: sp * sq,
            "numpy-quaternion p * q": lambda: np_p * np_q,
            "pytransform3d batch_concatenate_quaternions":
                lambda: pbr.batch_concatenate_quaternions(p, q),
        }),
        ("vector rotation", n, {
            "animlib rotate": lambda: quat.rotate(q, v),
            "scipy Rotation.apply": lambda: sq.apply(v),
            "scipy from_quat + apply": lambda: Rotation.from_quat(q_xyzw).apply(v),
            "numpy-quaternion q v q*":
                lambda: npq.as_vector_part(np_q * np_v * np_q.conjugate()),
            "pytransform3d matrices_from_quaternions @ v": pt_rotate,
        }),
        ("slerp, N pairs at N parameters", n, {
            "animlib slerp": lambda: quat.slerp(k0, k1, t),
            "scipy Slerp (N+1 keys), construct + call":
                lambda: Slerp(s_key_times, s_keys)(s_times),
            "scipy Slerp (N+1 keys), call only": lambda: s_slerp(s_times),
            "scipy Rotation batched formula": s_batched_slerp,
            "numpy-quaternion slerp_vectorized":
                lambda: np.slerp_vectorized(np_k0, np_k1, t),
        }),
        ("slerp, 1 pair at N parameters", n, {
            "animlib slerp": lambda: quat.slerp(keys[0], keys[1], t),
            "scipy Slerp (2 keys)": lambda: s_pair(t),
            "pytransform3d quaternion_slerp_batch":
                lambda: pbr.quaternion_slerp_batch(keys[0], keys[1], t, shortest_path=True),
        }),
        ("matrix -> quaternion", n_mat, {
            "animlib from_matrix": lambda: quat.from_matrix(mats),
            "scipy Rotation.from_matrix": lambda: Rotation.from_matrix(mats),
            "numpy-quaternion from_rotation_matrix": lambda: npq.from_rotation_matrix(mats),
            "pytransform3d quaternions_from_matrices": lambda: pbr.quaternions_from_matrices(mats),
        }),
    ]

    results = {}
    print(f"animlib.quaternion benchmark ({'quick' if args.quick else 'full'}; "
          f"{args.clock} time, best of {repeats}; ratio = peer time / animlib time, "
          f">1 means animlib is faster)")
    for title, size, funcs in groups:
        best = _best(funcs, repeats, clock)
        ours = next(iter(best.values()))
        print(f"\n{title} (n = {size:.0e})")
        print(f"  {'':46s} {'time [ms]':>10s} {'ratio':>8s}")
        for name, sec in best.items():
            ratio = sec / ours
            results[(title, name)] = ratio
            print(f"  {name:46s} {sec * 1e3:10.2f} {ratio:8.2f}")

    targets = [
        ("composition", "scipy Rotation p * q", ">=", 10.0),
        ("composition", "numpy-quaternion p * q", ">=", 0.25),   # within 4x of its C ufunc
        ("slerp, N pairs at N parameters", "scipy Slerp (N+1 keys), construct + call", ">=", 8.0),
        ("vector rotation", "scipy Rotation.apply", ">=", 1.2),
        ("matrix -> quaternion", "scipy Rotation.from_matrix", ">=", 1.2),
    ]
    print("\ntargets")
    failed = 0
    for title, name, _, need in targets:
        got = results[(title, name)]
        ok = got >= need
        failed += not ok
        print(f"  {'ok  ' if ok else 'FAIL'} {title}: vs {name} ratio {got:.2f} (need >= {need})")
    if args.quick:
        print("(quick run: targets are only checked with the full sizes)")
        return 0
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
