"""The capstone's per-frame pipeline on the Fox: per-stage milliseconds and frames per second.

sample -> blend -> ik -> fk -> palette -> skin, measured

- for one Fox (:class:`animlib.locomotion.Locomotion`, DQS and LBS), walking and running
  over rolling ground (``HeightField.waves``) with foot IK;
- for 100 Foxes at once (:class:`animlib.locomotion.Crowd`: every stage vectorised over
  the crowd axis), against 100 separate single-Fox controllers stepped in a loop;
- against a *naive* implementation of the same pipeline written here with a Python loop
  per joint (sampling, blending, FK, palette), per leg (IK: ``animlib.ik.two_bone`` one
  leg at a time) and per vertex (skinning), from the same controller state. Its vertices
  are checked against the vectorised ones before anything is timed.

Each figure is the median over the measured frames of that stage's CPU time (the stages
are timed inside ``step``; the benchmark sets the controller's clock to
``time.thread_time``, so other processes on a shared machine do not inflate them);
``total`` is the median of the whole pipeline per frame. ``step()`` is the median CPU and
*wall* time of a whole call (state update and frame assembly included; the wall time
includes waiting for the CPU when the machine is busy, hence the load average printed). Frames per
second = 1000 / total. The vectorised and naive versions run interleaved, frame by frame.

Target (issue 18 §2): one Fox >= 30 frames per second, i.e. the pipeline < 33 ms per frame
(rendering not included).

Run: ``.venv/bin/python benchmarks/bench_pipeline.py`` (``--frames N``, ``--crowd N``).
"""
from __future__ import annotations

import argparse
import bisect
import os
import time

import numpy as np

from animlib import locomotion as loco
from animlib import quaternion as quat
from animlib.ik import two_bone
from animlib.locomotion.controller import STAGES

DT = 1.0 / 30.0


def speeds_for(fox, frames):
    """Walk, speed up to a run, slow down: the speeds of the measured frames."""
    vw, vr = fox.gaits["Walk"].speed, fox.gaits["Run"].speed
    u = np.linspace(0, 2 * np.pi, frames)
    return vw + (vr - vw) * 0.5 * (1 - np.cos(u))


# ----------------------------------------------------------------------------- naive

def _qmul(p, q):
    w1, x1, y1, z1 = p
    w2, x2, y2, z2 = q
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def _local(q, t, s):
    m = np.eye(4)
    m[:3, :3] = quat.to_matrix(q) * s
    m[:3, 3] = t
    return m


def _fk(skeleton, local, root):
    world = [None] * skeleton.n_joints
    for j in range(skeleton.n_joints):
        p = skeleton.parents[j]
        world[j] = (root if p < 0 else world[p]) @ local[j]
    return world


def naive_evaluate(e):
    """The pipeline of ``e`` (a one-Fox engine, after ``advance``) with Python loops."""
    ch, tm, clock = e.ch, {}, e.clock
    J = ch.skeleton.n_joints
    t0 = clock()
    names = (ch.idle, *ch.moving)
    times = [float(e.idle_time[0])] + [((float(e.phase[0]) + g.offset) % 1.0) * g.cycle
                                       for g in e._gm]
    samples = []
    for name, t in zip(names, times, strict=True):
        b = ch._baked[name]
        keys = b.times.tolist()
        i = min(max(bisect.bisect_right(keys, t) - 1, 0), len(keys) - 2)
        u = (t - keys[i]) / (keys[i + 1] - keys[i])
        pose = []
        for j in range(J):
            q = (1 - u) * b.rotation[i, j] + u * b.rotation[i + 1, j]
            tr = (1 - u) * b.translation[i, j] + u * b.translation[i + 1, j]
            pose.append((q, tr))
        samples.append(pose)
    t1 = clock()
    tm["sample"] = t1 - t0
    ramp = float(e.ramp[0])
    m = ramp * ramp * (3 - 2 * ramp)
    v, vs = float(e.speed[0]), e._speeds_nat.tolist()
    x = min(max(v, vs[0]), vs[-1])
    k = min(max(bisect.bisect_right(vs, x) - 1, 0), len(vs) - 2)
    a = (x - vs[k]) / (vs[k + 1] - vs[k])
    wm = [0.0] * len(vs)
    wm[k], wm[k + 1] = 1 - a, a
    w = [1 - m] + [m * wi for wi in wm]
    rot, trans = [], []
    for j in range(J):
        q0 = samples[0][j][0]
        q, tr = np.zeros(4), np.zeros(3)
        for c in range(len(names)):
            qc = samples[c][j][0]
            q += w[c] * (qc if np.dot(qc, q0) >= 0 else -qc)
            tr += w[c] * samples[c][j][1]
        rot.append(q / np.linalg.norm(q))
        trans.append(tr)
    L = len(ch.legs)
    stance = [0.0] * L
    for c, g in enumerate([ch.gaits[ch.idle], *e._gm]):
        f = (times[c] / g.cycle % 1.0) * (len(g.stance) - 1)
        i = min(int(f), len(g.stance) - 2)
        for leg in range(L):
            stance[leg] += w[c] * ((1 - (f - i)) * g.stance[i, leg]
                                   + (f - i) * g.stance[i + 1, leg])
    stance = [min(max(s, 0.0), 1.0) for s in stance]
    t2 = clock()
    tm["blend"] = t2 - t1
    # ik
    h = float(e.heading[0])
    c, s = np.cos(h), np.sin(h)
    px, pz = e.position[0]
    base = 0.0
    for leg in range(L):
        rx, rz = e._rest_xz[leg]
        base += float(e.ground.heights(px + c * rx + s * rz, pz - s * rx + c * rz)) / L
    root = np.array([[c, 0, s, px], [0, 1, 0, base], [-s, 0, c, pz], [0, 0, 0, 1.0]])
    scale = ch.skeleton.bind.scale
    world = _fk(ch.skeleton, [_local(rot[j], trans[j], scale[j]) for j in range(J)], root)
    drop, legs = 0.0, []
    for k, leg in enumerate(ch.legs):
        hip, knee = world[leg.hip][:3, 3], world[leg.knee][:3, 3]
        ankle, cont = world[leg.ankle][:3, 3], world[leg.contact][:3, 3]
        g = float(e.ground.heights(cont[0], cont[2]))
        goal = ankle + np.array([0, g - base + e.foot_offset, 0])
        d = hip - goal
        room = leg.reach ** 2 - d[0] ** 2 - d[2] ** 2
        need = d[1] - np.sqrt(room) if room >= 0 else d[1]
        drop = max(drop, stance[k] * max(need, 0.0))
        low = g + max(ch.sole[k], 0.0) + e.foot_offset - (cont[1] - ankle[1])
        legs.append((hip, knee, ankle, goal, low))
    drop = min(drop, e.max_drop)
    down = np.array([0, drop, 0])
    for k, leg in enumerate(ch.legs):
        hip, knee, ankle, goal, low = legs[k]
        target = ankle - down + stance[k] * (goal - ankle + down)
        target[1] = max(target[1], low)
        res = two_bone(hip - down, target, mid=knee - down, end=ankle - down)
        rr, rm = res.root_rotation, res.mid_rotation
        p = ch.skeleton.parents[leg.hip]
        for j, frame, fix in ((leg.hip, world[p][:3, :3], rr), (leg.knee, world[leg.hip][:3, :3],
                              rm), (leg.ankle, world[leg.knee][:3, :3], (rr @ rm).T)):
            frame = frame / np.linalg.norm(frame, axis=0)
            g = quat.from_matrix(frame.T @ fix @ frame)
            q = _qmul(g, rot[j])
            rot[j] = q / np.linalg.norm(q)
    pp = ch.skeleton.parents[ch.pelvis]
    trans[ch.pelvis] = trans[ch.pelvis] - np.linalg.solve(world[pp][:3, :3], down)
    t3 = clock()
    tm["ik"] = t3 - t2
    world = _fk(ch.skeleton, [_local(rot[j], trans[j], scale[j]) for j in range(J)], root)
    t4 = clock()
    tm["fk"] = t4 - t3
    pal = [world[ch.joints[i]] @ ch.inverse_bind[i] for i in range(len(ch.joints))]
    t5 = clock()
    tm["palette"] = t5 - t4
    verts = _naive_skin(ch, pal, e.skinning)
    t6 = clock()
    tm["skin"] = t6 - t5
    out = {k: 1e3 * v for k, v in tm.items()}
    out["total"] = 1e3 * (t6 - t0)
    return verts, out


def _naive_skin(ch, pal, method):
    mesh = ch.mesh
    V = len(mesh.vertices)
    out = np.empty((V, 3))
    if method == "lbs":
        for i in range(V):
            m = np.zeros((3, 4))
            for jj, ww in zip(mesh.joints[i], mesh.weights[i], strict=True):
                if ww > 0:
                    m += ww * pal[jj][:3]
            out[i] = m[:, :3] @ mesh.vertices[i] + m[:, 3]
        return out
    dq = []
    for p in pal:
        qr = quat.from_matrix(p[:3, :3] / np.linalg.norm(p[:3, :3], axis=0))
        qd = 0.5 * _qmul(np.array([0.0, *p[:3, 3]]), qr)
        dq.append((qr, qd))
    for i in range(V):
        js, ws = mesh.joints[i], mesh.weights[i]
        pivot = dq[js[int(np.argmax(ws))]][0]
        b0, be = np.zeros(4), np.zeros(4)
        for jj, ww in zip(js, ws, strict=True):
            if ww > 0:
                sg = 1.0 if np.dot(dq[jj][0], pivot) >= 0 else -1.0
                b0 += sg * ww * dq[jj][0]
                be += sg * ww * dq[jj][1]
        n = np.linalg.norm(b0)
        b0, be = b0 / n, be / n
        w, c = b0[0], b0[1:]
        v = mesh.vertices[i]
        out[i] = v + 2 * np.cross(c, np.cross(c, v) + w * v) + 2 * (
            w * be[1:] - be[0] * c + np.cross(c, be[1:]))
    return out


# ----------------------------------------------------------------------------- measuring

def median_table(rows):
    return {k: float(np.median([r[k] for r in rows])) for k in STAGES + ("total",)}


def run_single(fox, ground, skinning, speeds, naive_every):
    ctrl = loco.Locomotion(fox, ground, skinning, speed=speeds[0])
    ctrl._e.clock = time.thread_time
    for s in speeds[:5]:
        ctrl.step(DT, s)                                              # warm up
    fast, slow, steps, cpu = [], [], [], []
    for i, s in enumerate(speeds):
        t, c = time.perf_counter(), time.thread_time()
        f = ctrl.step(DT, s)
        steps.append(1e3 * (time.perf_counter() - t))
        cpu.append(1e3 * (time.thread_time() - c))
        fast.append(f.timings)
        if i % naive_every == 0:
            verts, tm = naive_evaluate(ctrl._e)
            err = float(np.abs(verts - f.vertices).max())
            if err > 1e-4:
                raise AssertionError(f"naive {skinning} differs from the vectorised pipeline "
                                     f"by {err:.3g} units at frame {i}")
            slow.append(tm)
    return median_table(fast), median_table(slow), (float(np.median(cpu)),
                                                    float(np.median(steps)))


def run_crowd(fox, ground, n, speeds):
    rng = np.random.default_rng(0)
    crowd = loco.Crowd(fox, ground, n=n, speed=speeds[0])
    crowd._e.clock = time.thread_time
    singles = [loco.Locomotion(fox, ground, position=crowd.positions[i],
                               phase=crowd.phases[i], speed=speeds[0]) for i in range(n)]
    jitter = rng.uniform(0.9, 1.1, n)
    for s in speeds[:2]:
        crowd.step(DT, s * jitter)
    rows, loop = [], []
    for s in speeds:
        f = crowd.step(DT, s * jitter)
        rows.append(f.timings)
        t = time.thread_time()
        for i, c in enumerate(singles):
            c.step(DT, s * jitter[i])
        loop.append(1e3 * (time.thread_time() - t))
    return median_table(rows), float(np.median(loop))


def best_cpu(fn, repeat=30):
    """Smallest CPU time (ms) of ``repeat`` calls of ``fn()``."""
    best = np.inf
    for _ in range(repeat):
        t = time.thread_time()
        fn()
        best = min(best, time.thread_time() - t)
    return 1e3 * best


def speedups(fox, ground, n):
    """The two stages made faster for this pipeline, against the library calls they replace."""
    from animlib import skinning as sk
    from animlib.locomotion import _kernels as K

    crowd = loco.Crowd(fox, ground, n=n, speed=fox.gaits["Walk"].speed)
    f = crowd.step(DT, fox.gaits["Walk"].speed)
    w = f.joints_world
    legs = fox.legs
    a = w[:, [leg.hip for leg in legs]][..., :3, 3]                    # (n, L, 3)
    b = w[:, [leg.knee for leg in legs]][..., :3, 3]
    c = w[:, [leg.ankle for leg in legs]][..., :3, 3]
    t = c + np.array([0.0, 3.0, 1.0])
    side = np.broadcast_to(w[:, None, 0, :3, 0], a.shape)
    lib = best_cpu(lambda: two_bone(a[:1], t[:1], mid=b[:1], end=c[:1]))
    ours = best_cpu(lambda: K.two_bone_legs(a[:1], b[:1], c[:1], t[:1], side[:1]))
    print(f"leg IK, one Fox (4 legs): animlib.ik.two_bone {lib:.3f} ms, the locomotion leg "
          f"kernel {ours:.3f} ms ({lib / ours:.1f}x)")
    lib = best_cpu(lambda: two_bone(a, t, mid=b, end=c), 10)
    ours = best_cpu(lambda: K.two_bone_legs(a, b, c, t, side), 10)
    print(f"leg IK, {n} Foxes: animlib.ik.two_bone {lib:.3f} ms, the leg kernel {ours:.3f} ms "
          f"({lib / ours:.1f}x)")
    pal = w[:, fox.joints] @ fox.inverse_bind
    skinner = crowd._e._skinner
    v, infl = fox.mesh.vertices, fox.influences
    lib = best_cpu(lambda: [sk.dqs(v, infl, None, p) for p in pal], 5)
    ours = best_cpu(lambda: skinner.dqs(pal), 5)
    print(f"DQS, {n} Foxes: animlib.skinning.dqs per Fox {lib:.1f} ms, batched over the crowd "
          f"{ours:.1f} ms ({lib / ours:.1f}x)")
    lib = best_cpu(lambda: sk.dqs(v, infl, None, pal[0]))
    ours = best_cpu(lambda: skinner.dqs(pal[:1]))
    print(f"DQS, one Fox: animlib.skinning.dqs {lib:.3f} ms, the batched kernel {ours:.3f} ms "
          f"({lib / ours:.1f}x)")


def fmt_row(name, tm, extra=""):
    cells = " | ".join(f"{tm[k]:8.2f}" for k in STAGES + ("total",))
    return f"| {name:<34} | {cells} | {1e3 / tm['total']:8.1f} | {extra}"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=120, help="measured frames (one Fox)")
    ap.add_argument("--crowd", type=int, default=100, help="Foxes in the batched crowd")
    args = ap.parse_args(argv)
    fox = loco.Character.fox()
    ground = loco.HeightField.waves(amplitude=8.0, wavelength=150.0)
    speeds = speeds_for(fox, args.frames)
    print(f"Fox: {fox}\nground: {ground}; {args.frames} frames at dt = 1/30 s, speed "
          f"{speeds.min():.0f}..{speeds.max():.0f} units/s (Walk -> Run -> Walk)\n")
    head = " | ".join(f"{k:>8}" for k in STAGES + ("total",))
    print(f"| {'CPU ms per frame (median)':<34} | {head} |      fps | ")
    print("|" + "-" * 36 + ("|" + "-" * 10) * (len(STAGES) + 2) + "|-----")
    results = {}
    for method in ("dqs", "lbs"):
        fast, slow, step = run_single(fox, ground, method, speeds, naive_every=10)
        results[method] = fast
        print(fmt_row(f"one Fox, vectorised, {method.upper()}", fast,
                      f"step() {step[0]:.2f} ms CPU, {step[1]:.2f} ms wall "
                      f"(load {os.getloadavg()[0]:.1f})"))
        print(fmt_row(f"one Fox, naive loops, {method.upper()}", slow,
                      f"{slow['total'] / fast['total']:.0f}x slower"))
    crowd, loop = run_crowd(fox, ground, args.crowd, speeds[:max(10, args.frames // 4)])
    per = {k: v / args.crowd for k, v in crowd.items()}
    print(fmt_row(f"{args.crowd} Foxes, batched Crowd, DQS", crowd,
                  f"{loop:.0f} ms as {args.crowd} single controllers "
                  f"({loop / crowd['total']:.1f}x)"))
    print(fmt_row("  per Fox in the crowd", per, "(fps column: Fox-frames per second)"))
    print()
    speedups(fox, ground, args.crowd)
    one = results["dqs"]
    ok = one["total"] < 1000 / 30
    print(f"\none Fox (DQS): {one['total']:.2f} ms per frame = {1e3 / one['total']:.0f} frames "
          f"per second ({'meets' if ok else 'MISSES'} the 30 fps target, < 33.3 ms); "
          f"costliest stage: {max(STAGES, key=one.get)}")
    print(f"{args.crowd} Foxes (batched, DQS): {crowd['total']:.1f} ms per frame = "
          f"{1e3 / crowd['total']:.1f} frames per second")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
