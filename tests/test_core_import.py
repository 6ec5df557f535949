"""A core that installs alone (issue 11 §4): ``pip install animlib`` brings numpy, scipy and
pygltflib, nothing of the lessons' stack.

A fresh interpreter is started in which the presentation stack cannot be imported: before
anything else (``python -S``; ``site`` runs only after the blocker is in ``sys.meta_path``) a
finder raises ImportError for matplotlib, pyvista, vtk, ipywidgets, IPython, jupyter*, nbformat,
trame and their kin, and records who asked. In it every module of animlib except the
presentation packages (``viz``, ``check``, ``lessons``), found with :mod:`pkgutil`, is imported,
and the pipeline runs end to end -- a CMU take from the shipped data (a procedural leg when
``animlib.data`` is missing), sampled, blended, two-bone IK, FK, palette, and LBS/DQS skinning of
a glTF character -- with its values checked. The child reports what it found as JSON.
"""
from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

#: top-level names (fnmatch patterns) the core must never import
BLOCKED = ["matplotlib", "mpl_toolkits", "pyvista", "vtk", "vtkmodules", "ipywidgets", "IPython",
           "ipykernel", "ipympl", "jupyter*", "nbformat", "nbconvert", "nbclient", "nbval",
           "trame*", "PIL"]
#: animlib's presentation packages: everything else is the core
PRESENTATION = ["viz", "check", "lessons"]

BLOCKER = r"""
import fnmatch, importlib.abc, sys
BLOCKED = __BLOCKED__
ATTEMPTS = []
PKG = __PKG__

class Blocker(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        top = name.partition(".")[0]
        if not any(fnmatch.fnmatchcase(top, p) for p in BLOCKED):
            return None
        # who asked: the first frame outside the import machinery (an optional import that a
        # third-party library tries on its own is not animlib's)
        f, who = sys._getframe(1), None
        while f is not None and (f.f_code.co_filename.startswith("<frozen")
                                 or f.f_globals.get("__name__", "").startswith("importlib")):
            f = f.f_back
        mod = "" if f is None else f.f_globals.get("__name__", "")
        if mod.split(".")[0] == __PKG__:
            who = f"{mod} ({f.f_code.co_filename.rsplit('/animlib/', 1)[-1]}:{f.f_lineno})"
        ATTEMPTS.append((name, who))
        raise ModuleNotFoundError(f"{name} is blocked: the core must not import it", name=name)

sys.meta_path.insert(0, Blocker())
for _m in [m for m in sys.modules if any(fnmatch.fnmatchcase(m.partition(".")[0], p)
                                         for p in BLOCKED)]:
    del sys.modules[_m]
import site  # noqa: E402  (python -S: site-packages only now, behind the blocker)
site.main()
sys.path.insert(0, __REPO__)
"""

CHILD = r"""
import importlib, json, pkgutil, traceback
import numpy as np

PRESENTATION = __PRESENTATION__
report = {"modules": [], "failed": {}, "pipeline": {}, "pipeline_error": None}

def failed(name, exc=None):
    report["failed"][name] = traceback.format_exc(limit=-3).strip().splitlines()[-4:]

package = importlib.import_module(PKG)
for info in pkgutil.iter_modules(package.__path__):
    if info.name in PRESENTATION:
        continue
    name = PKG + "." + info.name
    try:
        mod = importlib.import_module(name)
    except Exception:
        failed(name)
        continue
    report["modules"].append(name)
    if info.ispkg and hasattr(mod, "__path__"):
        found = pkgutil.walk_packages(mod.__path__, name + ".", onerror=failed)
        for sub in found:
            if sub.name.split(".")[1] in PRESENTATION:
                continue
            try:
                importlib.import_module(sub.name)
                report["modules"].append(sub.name)
            except Exception:
                failed(sub.name)

def same_rotation(p, q, atol=1e-9):
    return bool(np.all(np.abs(np.abs(np.sum(p * q, axis=-1)) - 1) < atol))

def pipeline(out):
    from animlib import blend, ik, skinning
    from animlib import quaternion as quat
    from animlib.clip import Clip
    from animlib.skeleton import Pose, Skeleton, forward_kinematics
    try:
        from animlib import data
        have_data = hasattr(data, "cmu") and hasattr(data, "gltf")
    except ImportError:
        have_data = False
    out["data"] = have_data
    if have_data:
        motion = data.cmu("02_01")
        skel, clip, frames = motion.skeleton, motion.clip, motion.pose
        times = motion.times
        foot = "LeftFoot"
    else:  # a procedural leg: hip - thigh - shin - foot, knee bending over time
        names = ["hips", "thigh", "shin", "foot"]
        bind = Pose.identity(4).replace(translation=np.array(
            [[0, 1.0, 0], [0.1, 0, 0], [0, -0.45, 0], [0, -0.45, 0]]))
        skel = Skeleton(names, [-1, 0, 1, 2], bind)
        times = np.linspace(0, 1, 11)
        angle = np.stack([np.zeros(11), 0.2 * np.sin(times * 6), 0.8 * times, np.zeros(11)], 1)
        rot = quat.from_axis_angle(np.broadcast_to([1.0, 0, 0], (11, 4, 3)), angle)
        frames = Pose(np.ones((11, 4, 3)), rot, np.broadcast_to(bind.translation, (11, 4, 3)))
        clip = Clip.from_dense(names, times, frames)
        foot = "foot"
    J = skel.n_joints
    # sample: the clip reproduces the keyed frames, and samples between keys are unit rotations
    k = [0, len(times) // 2, len(times) - 1]
    keyed = clip.sample(times[k], base=skel)
    assert keyed.rotation.shape == (3, J, 4), keyed.rotation.shape
    assert same_rotation(keyed.rotation, frames.rotation[k]), "sampled keys differ from the take"
    mid_t = 0.5 * (times[1] + times[2])
    between = clip.sample(mid_t, base=skel)
    assert np.allclose(np.linalg.norm(between.rotation, axis=-1), 1)
    out["n_joints"], out["n_frames"] = J, len(times)
    # blend two poses half-way: per joint the result sits half-way on the arc between them
    a, b = clip.sample(times[0], base=skel), clip.sample(times[-1], base=skel)
    half = blend.lerp_pose(a, b, 0.5)
    ang = lambda p, q: 2 * np.arccos(np.clip(np.abs(np.sum(p * q, -1)), 0, 1))
    ab, ah, hb = ang(a.rotation, b.rotation), ang(a.rotation, half.rotation), \
        ang(half.rotation, b.rotation)
    assert np.allclose(ah, hb, atol=1e-9) and np.allclose(ah + hb, ab, atol=1e-9), (ah, hb, ab)
    assert same_rotation(blend.lerp_pose(a, b, 0.0).rotation, a.rotation)
    out["blend_max_angle"] = float(ab.max())
    # two-bone IK on the leg: the foot reaches a target 80 % of the leg's reach from the hip
    end = skel.index(foot)
    knee, hip = skel.parents[end], skel.parents[skel.parents[end]]
    world = forward_kinematics(skel, half)
    p_hip, p_knee, p_foot = (world[j, :3, 3] for j in (hip, knee, end))
    reach = np.linalg.norm(p_knee - p_hip) + np.linalg.norm(p_foot - p_knee)
    d = p_foot - p_hip + np.array([0.3, 0.0, 0.3]) * reach
    target = p_hip + 0.8 * reach * d / np.linalg.norm(d)
    res = ik.two_bone(skel, target, p_knee + (p_knee - p_hip), end=foot, pose=half)
    solved = forward_kinematics(skel, res.pose)
    err = float(np.linalg.norm(solved[end, :3, 3] - target))
    assert err < 1e-6 * reach, f"two-bone: foot {err} from the target"
    assert bool(np.all(res.reached))
    changed = np.flatnonzero(~np.all(np.isclose(res.pose.rotation, half.rotation), axis=-1))
    assert set(changed.tolist()) <= {hip, knee}, f"two-bone changed joints {changed}"
    out["ik_error"], out["reach"] = err, float(reach)
    # FK against a plain loop over the joints
    local = res.pose.matrices()
    ref = np.empty_like(local)
    for j in range(J):
        p = skel.parents[j]
        ref[j] = local[j] if p < 0 else ref[p] @ local[j]
    assert solved.shape == (J, 4, 4) and np.allclose(solved, ref, atol=1e-9)
    # palette: identity in the bind pose, F·B⁻¹ otherwise
    inv_bind = skel.inverse_bind_matrices()
    bind_pal = skinning.palette(forward_kinematics(skel, skel.bind), inv_bind)
    assert np.allclose(bind_pal, np.eye(4), atol=1e-9)
    pal = skinning.palette(solved, inv_bind)
    assert pal.shape == (J, 4, 4) and np.all(np.isfinite(pal))
    # skin a glTF character: the bind pose reproduces the mesh, an animated frame moves it
    if have_data:
        for name in ("RiggedSimple", "Fox"):
            model = data.gltf(name)
            mesh = model.mesh
            p0 = model.palette()
            rest = mesh.vertices @ p0[0, :3, :3].T + p0[0, :3, 3]
            for method in ("lbs", "dqs"):
                v = getattr(skinning, method)(mesh.vertices, mesh.joints, mesh.weights, p0)
                assert v.shape == mesh.vertices.shape
                assert np.allclose(v, rest, atol=1e-6 * np.ptp(rest)), f"{name} {method} bind"
            clip_name = sorted(model.clips)[0]
            t = 0.5 * model.clips[clip_name].duration
            p1 = model.palette(model.sample(clip_name, t))
            lbs = skinning.lbs(mesh.vertices, mesh.joints, mesh.weights, p1)
            dqs = skinning.dqs(mesh.vertices, mesh.joints, mesh.weights, p1)
            assert np.all(np.isfinite(lbs)) and np.all(np.isfinite(dqs))
            moved = float(np.abs(dqs - rest).max())
            assert moved > 1e-3 * np.ptp(rest), f"{name}: the animation does not move the mesh"
            out[name] = {"vertices": len(mesh.vertices), "clip": clip_name, "moved": moved,
                         "lbs_dqs": float(np.abs(lbs - dqs).max())}

try:
    if PKG == "animlib":
        pipeline(report["pipeline"])
except Exception:
    report["pipeline_error"] = traceback.format_exc()
report["attempts"] = ATTEMPTS
print("REPORT " + json.dumps(report))
"""


def run_blocked(body: str, timeout: float = 300, *, package: str = "animlib",
                path: Path = REPO) -> subprocess.CompletedProcess:
    """Run ``body`` in a fresh ``python -S`` behind the blocker (``path`` first on sys.path)."""
    code = (BLOCKER.replace("__BLOCKED__", repr(BLOCKED)).replace("__REPO__", repr(str(path)))
            .replace("__PKG__", repr(package)) + textwrap.dedent(body))
    return subprocess.run([sys.executable, "-S", "-c", code], cwd=REPO, capture_output=True,
                          text=True, timeout=timeout)


def child_report(package: str = "animlib", path: Path = REPO) -> dict:
    res = run_blocked(CHILD.replace("__PRESENTATION__", repr(PRESENTATION)), package=package,
                      path=path)
    lines = [ln for ln in res.stdout.splitlines() if ln.startswith("REPORT ")]
    assert res.returncode == 0 and lines, f"the child failed:\n{res.stdout}\n{res.stderr}"
    return json.loads(lines[-1][len("REPORT "):])


@pytest.fixture(scope="module")
def report() -> dict:
    return child_report()


def test_the_blocker_blocks_and_records():
    res = run_blocked("""
        import animlib
        for name in ("matplotlib.pyplot", "pyvista", "ipywidgets", "jupyterlab", "vtkmodules.all",
                     "trame_vtk", "IPython.display", "nbformat"):
            try:
                __import__(name)
            except ImportError:
                pass
            else:
                raise SystemExit(f"{name} was imported")
        import numpy, scipy.spatial  # the core's own dependencies are allowed
        print(len(ATTEMPTS))
        """)
    assert res.returncode == 0, res.stderr
    assert res.stdout.split()[-1] == "8"


def test_core_modules_import_without_the_presentation_stack(report):
    assert "animlib.skeleton" in report["modules"] and len(report["modules"]) >= 10, report
    assert not any(m.split(".")[1] in PRESENTATION for m in report["modules"])
    failed = "\n".join(f"{m}:\n    " + "\n    ".join(tb) for m, tb in report["failed"].items())
    assert not report["failed"], f"core modules that do not import without the lessons:\n{failed}"


def test_no_core_module_even_tries_the_presentation_stack(report):
    """Also an import inside ``try: ... except ImportError`` counts: the core must not ask."""
    asked = sorted({f"{who} imports {name}" for name, who in report["attempts"] if who})
    assert not asked, "core modules reaching for the presentation stack:\n  " + "\n  ".join(asked)


def test_pipeline_end_to_end_without_the_presentation_stack(report):
    assert report["pipeline_error"] is None, report["pipeline_error"]
    out = report["pipeline"]
    assert out["n_joints"] >= 4 and out["n_frames"] >= 3
    assert out["ik_error"] < 1e-6 * out["reach"]
    assert out["blend_max_angle"] > 0.01  # the two blended poses do differ
    if out["data"]:
        assert out["n_joints"] == 31 and out["n_frames"] == 344  # CMU 02_01
        for name in ("RiggedSimple", "Fox"):
            assert out[name]["moved"] > 0 and out[name]["vertices"] > 100


def test_a_core_module_reaching_for_the_lessons_is_caught(tmp_path):
    """A stand-in package: one module imports ipywidgets, one only tries matplotlib."""
    pkg = tmp_path / "fakecore"
    (pkg / "viz").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "fine.py").write_text("import numpy\n")
    (pkg / "compress.py").write_text("import ipywidgets\n")
    (pkg / "quiet.py").write_text("try:\n    import matplotlib\nexcept ImportError:\n    pass\n")
    (pkg / "viz" / "__init__.py").write_text("import pyvista\n")  # presentation: not imported
    rep = child_report("fakecore", tmp_path)
    assert sorted(rep["modules"]) == ["fakecore.fine", "fakecore.quiet"]
    assert list(rep["failed"]) == ["fakecore.compress"]
    assert "ipywidgets is blocked" in rep["failed"]["fakecore.compress"][-1]
    who = sorted(w for _, w in rep["attempts"] if w)
    assert who == ["fakecore.compress (" + str(pkg / "compress.py") + ":1)",
                   "fakecore.quiet (" + str(pkg / "quiet.py") + ":2)"], who
