"""Cross-checks against peer libraries (the ones benchmarks/ compares speed with), at test size.

- ikpy: a 6-joint chain's forward kinematics, and our IK solutions checked by ikpy's FK;
- bvhio: world positions of the shipped CMU take (load + FK);
- libigl: LBS against ``lbs_matrix``, DQS against ``igl.dqs`` (the libigl build that has it:
  the installed one, or the 2.5.1 interpreter of ``ANIMLIB_IGL251_PYTHON``, by default
  ``.venv-igl251/bin/python``, which ``bash dev setup`` makes; see benchmarks/bench_skinning.py);
- splines: Catmull-Rom (uniform and centripetal) and Kochanek-Bartels curves.

Each test is skipped only when its peer cannot be imported.
"""
from __future__ import annotations

import os
import subprocess
import warnings
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]


# --------------------------------------------------------------------------- ikpy

AXES = "zyyzyz"
UNIT = {"y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}


def _chains():
    from animlib import ik

    ikpy_chain = pytest.importorskip("ikpy.chain")
    ikpy_link = pytest.importorskip("ikpy.link")
    ours = ik.Chain(np.array([[0.0, 0.0, 0.0]] + [[0.0, 0.0, 1.0]] * 6),
                    [ik.Hinge(UNIT[a], -np.pi, np.pi) for a in AXES] + [ik.Fixed()])
    links = [ikpy_link.OriginLink()]
    for i, a in enumerate(AXES):
        links.append(ikpy_link.URDFLink(name=f"j{i}", origin_translation=[0, 0, 0 if i == 0 else 1],
                                        origin_orientation=[0, 0, 0], rotation=list(UNIT[a]),
                                        bounds=(-np.pi, np.pi)))
    links.append(ikpy_link.URDFLink(name="end", origin_translation=[0, 0, 1],
                                    origin_orientation=[0, 0, 0], joint_type="fixed"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        theirs = ikpy_chain.Chain(links, active_links_mask=[False] + [True] * 6 + [False])
    return ours, theirs


def _ikpy_effector(chain, angles):
    full = np.zeros(len(chain.links))
    full[1:1 + len(angles)] = angles
    return chain.forward_kinematics(full)[:3, 3]


def test_ikpy_forward_kinematics_agrees():
    ours, theirs = _chains()
    angles = np.random.default_rng(0).uniform(-np.pi, np.pi, (8, 6))
    eff = ours.forward(angles)["effector"]
    ref = np.array([_ikpy_effector(theirs, a) for a in angles])
    np.testing.assert_allclose(eff, ref, atol=1e-9)


@pytest.mark.parametrize("solver", ["ccd", "dls"])
def test_ikpy_confirms_our_ik_solutions(solver):
    """Targets from random reachable poses; ikpy's FK of our angles lands on the target."""
    from animlib import ik

    ours, theirs = _chains()
    rng = np.random.default_rng(1)
    targets = ours.forward(rng.uniform(-np.pi, np.pi, (6, 6)))["effector"]
    res = getattr(ik, solver)(ours, targets, theta=ours.zero(), tol=1e-6, max_iter=1000)
    assert np.all(res.converged)
    reached = np.array([_ikpy_effector(theirs, a) for a in res.angles])
    np.testing.assert_allclose(reached, targets, atol=1e-5)


# --------------------------------------------------------------------------- bvhio


def test_bvhio_world_positions_agree():
    bvhio = pytest.importorskip("bvhio")
    from animlib import data

    motion = data.cmu("02_01")
    ours = motion.world_positions()
    root = bvhio.readAsHierarchy(str(data.path("bvh/02_01.bvh")))
    joints = {j.Name: j for j, _, _ in root.layout()}
    order = [joints[n] for n in motion.skeleton.names]
    assert len(root.Keyframes) == motion.n_frames
    frames = [0, 1, 57, 200, motion.n_frames - 1]
    theirs = np.empty((len(frames), len(order), 3))
    for i, f in enumerate(frames):
        root.loadPose(f)
        theirs[i] = [(j.PositionWorld.x, j.PositionWorld.y, j.PositionWorld.z) for j in order]
    scale = np.ptp(ours[frames], axis=(0, 1)).max()
    np.testing.assert_allclose(ours[frames], theirs, atol=1e-6 * scale)  # bvhio: float32


# --------------------------------------------------------------------------- libigl


def _skinning_case(n_vertices=500, n_joints=6, k=3, seed=0):
    from animlib import quaternion as quat

    rng = np.random.default_rng(seed)
    verts = rng.normal(size=(n_vertices, 3))
    joints = np.argsort(rng.random((n_vertices, n_joints)), axis=1)[:, :k]
    w = rng.random((n_vertices, k)) + 0.01
    w /= w.sum(axis=1, keepdims=True)
    # rotations below 90°: every pair of joint quaternions has a positive dot product, so
    # libigl's dqs (no hemisphere alignment) and ours must agree to rounding
    axes = rng.normal(size=(n_joints, 3))
    q = quat.from_axis_angle(axes / np.linalg.norm(axes, axis=1, keepdims=True),
                             rng.uniform(0.0, 0.49 * np.pi, n_joints))
    t = rng.normal(size=(n_joints, 3))
    pal = np.tile(np.eye(4), (n_joints, 1, 1))
    pal[:, :3, :3] = quat.to_matrix(q)
    pal[:, :3, 3] = t
    return verts, joints, w, pal, q, t


def test_libigl_lbs_matrix_agrees():
    igl = pytest.importorskip("igl")
    if not hasattr(igl, "lbs_matrix"):
        pytest.skip("this libigl build has no lbs_matrix")
    from animlib import skinning as sk

    verts, joints, w, pal, _, _ = _skinning_case()
    dense = sk.to_dense(joints, w, len(pal))
    m = igl.lbs_matrix(verts, dense)
    tt = np.ascontiguousarray(pal[:, :3, :].transpose(0, 2, 1).reshape(len(pal) * 4, 3))
    np.testing.assert_allclose(sk.lbs(verts, joints, w, pal), m @ tt, atol=1e-12)


IGL_DQS = r"""
import sys
import numpy as np
import igl
d = np.load(sys.argv[1])
np.save(sys.argv[2], igl.dqs(d["v"], d["w"], d["q_xyzw"], d["t"]))
"""


def _igl_dqs(verts, dense, q_xyzw, t, tmp_path):
    """libigl's dqs: in this interpreter if its libigl has it, else in the 2.5.1 one."""
    try:
        import igl
    except ImportError:
        igl = None
    if igl is not None and hasattr(igl, "dqs"):
        return igl.dqs(verts, dense, q_xyzw, t)
    peer = Path(__file__).resolve().parents[1] / ".venv-igl251" / "bin" / "python"
    py = os.environ.get("ANIMLIB_IGL251_PYTHON") or str(peer)
    if not Path(py).exists():
        pytest.skip("igl.dqs cannot be imported: the installed libigl has no dqs and there is "
                    f"no libigl 2.5.1 interpreter at {py} (see benchmarks/bench_skinning.py)")
    case, out = tmp_path / "case.npz", tmp_path / "u.npy"
    np.savez(case, v=verts, w=dense, q_xyzw=q_xyzw, t=t)
    res = subprocess.run([py, "-c", IGL_DQS, str(case), str(out)], capture_output=True,
                         text=True, timeout=120)
    if res.returncode != 0 and "No module named 'igl'" in res.stderr:
        pytest.skip(f"{py} cannot import igl")
    assert res.returncode == 0, res.stderr
    return np.load(out)


def test_libigl_dqs_agrees(tmp_path):
    from animlib import quaternion as quat
    from animlib import skinning as sk

    verts, joints, w, pal, q, t = _skinning_case(seed=3)
    dense = sk.to_dense(joints, w, len(pal))
    theirs = _igl_dqs(verts, dense, quat.to_xyzw(q), t, tmp_path)
    np.testing.assert_allclose(sk.dqs(verts, joints, w, pal), theirs, atol=1e-9)


# --------------------------------------------------------------------------- splines


def _points(n=9, seed=0):
    return np.random.default_rng(seed).normal(size=(n, 3))


@pytest.mark.parametrize("alpha", [0.0, 0.5])
def test_splines_catmull_rom_agrees(alpha):
    splines = pytest.importorskip("splines")
    from animlib import curves

    pts = _points()
    # closed: the same curve everywhere
    ours = curves.CatmullRom(pts, closed=True, alpha=alpha)
    theirs = splines.CatmullRom(pts, endconditions="closed", alpha=alpha or None)
    np.testing.assert_allclose(ours.grid - ours.grid[0], np.asarray(theirs.grid) - theirs.grid[0],
                               atol=1e-12)
    t = np.linspace(ours.grid[0], ours.grid[-1], 101)
    np.testing.assert_allclose(ours.evaluate(t), theirs.evaluate(t - ours.grid[0]
                                                                 + theirs.grid[0]), atol=1e-12)
    # open: the end conditions differ (ours reflects the end points, splines is "natural"),
    # the inner segments are the same
    ours = curves.CatmullRom(pts, alpha=alpha)
    theirs = splines.CatmullRom(pts, alpha=alpha or None)
    g = ours.grid
    t = np.linspace(g[1], g[-2], 101)
    np.testing.assert_allclose(ours.evaluate(t), theirs.evaluate(t - g[0] + theirs.grid[0]),
                               atol=1e-12)


@pytest.mark.parametrize("tcb", [(0.2, -0.3, 0.4), (-0.5, 0.0, 0.0), (0.0, 0.7, -0.6)])
def test_splines_kochanek_bartels_agrees(tcb):
    splines = pytest.importorskip("splines")
    from animlib import curves

    pts = _points(seed=1)
    tension, continuity, bias = tcb
    ours = curves.KochanekBartels(pts, tension=tension, continuity=continuity, bias=bias,
                                  closed=True)
    theirs = splines.KochanekBartels(pts, tcb=tcb, endconditions="closed")
    t = np.linspace(ours.grid[0], ours.grid[-1], 101)
    np.testing.assert_allclose(ours.evaluate(t), theirs.evaluate(t), atol=1e-12)
    ours = curves.KochanekBartels(pts, tension=tension, continuity=continuity, bias=bias)
    theirs = splines.KochanekBartels(pts, tcb=tcb)
    t = np.linspace(ours.grid[1], ours.grid[-2], 101)
    np.testing.assert_allclose(ours.evaluate(t), theirs.evaluate(t), atol=1e-12)


def test_peer_checks_can_fail():
    """The comparisons are not vacuous: a different curve is told apart."""
    splines = pytest.importorskip("splines")
    from animlib import curves

    pts = _points()
    ours = curves.KochanekBartels(pts, tension=0.3, closed=True)
    theirs = splines.KochanekBartels(pts, tcb=(0.0, 0.0, 0.0), endconditions="closed")
    t = np.linspace(ours.grid[0], ours.grid[-1], 101)
    assert np.abs(ours.evaluate(t) - theirs.evaluate(t)).max() > 1e-3
