"""examples/pipeline.py runs (with only the core importable) and prints numbers that are right.

The printed numbers are checked against independent sources: the BVH file's own header (joint
and frame counts, frame time), the glTF file read with pygltflib (vertex count), and the skinned
Fox recomputed here. A run with a broken skinning step is shown to fail the same checks.
"""
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
EXAMPLE = REPO / "examples" / "pipeline.py"
NUM = r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?"


def run(prelude: str = "") -> subprocess.CompletedProcess:
    """Run the example in a fresh interpreter (optionally after ``prelude``), cwd = repo."""
    if prelude:
        cmd = [sys.executable, "-c", prelude + "\nimport runpy\n"
               f"runpy.run_path({str(EXAMPLE)!r}, run_name='__main__')"]
    else:
        cmd = [sys.executable, str(EXAMPLE)]
    return subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=300)


def bvh_header(path: Path) -> tuple[int, int, float]:
    """(joints, frames, frame time) from the BVH text itself, without animlib."""
    text = path.read_text()
    joints = len(re.findall(r"^\s*(?:ROOT|JOINT)\s", text, flags=re.M))
    frames = int(re.search(r"^\s*Frames:\s*(\d+)", text, flags=re.M).group(1))
    frame_time = float(re.search(r"^\s*Frame Time:\s*(\S+)", text, flags=re.M).group(1))
    return joints, frames, frame_time


def gltf_vertex_count(path: Path) -> int:
    import pygltflib

    g = pygltflib.GLTF2().load(str(path))
    return sum(g.accessors[p.attributes.POSITION].count for m in g.meshes for p in m.primitives)


def fox_half_way() -> tuple[float, np.ndarray]:
    """Half the Fox's "Run" and its DQS-skinned centroid there, recomputed here."""
    from animlib import data, skinning

    fox = data.gltf("Fox")
    t = 0.5 * fox.clips["Run"].duration
    pal = fox.palette(fox.sample("Run", t))
    m = fox.mesh
    return t, skinning.dqs(m.vertices, m.joints, m.weights, pal).mean(axis=0)


def check_output(out: str) -> None:
    """Assert the example's printed summary is right (raises AssertionError otherwise)."""
    m = re.search(rf"clip 02_01: (\d+) joints, (\d+) frames at ({NUM}) fps \(({NUM}) s\)", out)
    assert m, f"no clip line in:\n{out}"
    joints, frames, frame_time = bvh_header(REPO / "animlib" / "data" / "bvh" / "02_01.bvh")
    assert int(m.group(1)) == joints and int(m.group(2)) == frames
    assert float(m.group(3)) == pytest.approx(1 / frame_time, rel=1e-3)
    assert float(m.group(4)) == pytest.approx((frames - 1) * frame_time, abs=2e-3)

    m = re.search(rf"IK: left foot ({NUM}) from its target \(\[({NUM}), ({NUM}), ({NUM})\]\)", out)
    assert m, f"no IK line in:\n{out}"
    assert float(m.group(1)) < 1e-9, "the foot did not reach the target"
    assert np.all(np.isfinite([float(m.group(i)) for i in (2, 3, 4)]))
    m = re.search(rf"palette \((\d+), 4, 4\): bind-pose hip to posed hip within ({NUM})", out)
    assert m and int(m.group(1)) == joints, f"no palette of {joints} matrices in:\n{out}"
    assert float(m.group(2)) < 1e-9

    m = re.search(rf"Fox at t=({NUM}) s: (\d+) vertices skinned with DQS, centroid "
                  rf"\[({NUM}), ({NUM}), ({NUM})\], largest move ({NUM})", out)
    assert m, f"no Fox line in:\n{out}"
    assert int(m.group(2)) == gltf_vertex_count(REPO / "animlib" / "data" / "gltf" / "Fox" /
                                                "Fox.glb")
    centroid = np.array([float(m.group(i)) for i in (3, 4, 5)])
    t, ref = fox_half_way()
    assert float(m.group(1)) == pytest.approx(t, abs=1e-3)
    np.testing.assert_allclose(centroid, ref, atol=2e-3)
    assert float(m.group(6)) > 1.0, "the Fox did not move"


#: the example needs only the core: the lessons' stack is made unimportable for it
NO_LESSONS = """
import importlib.abc, sys
class _Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.partition(".")[0] in {"matplotlib", "pyvista", "vtk", "vtkmodules", "ipywidgets",
                                      "IPython", "jupyterlab", "nbformat", "trame"}:
            raise ModuleNotFoundError(f"{name} is blocked", name=name)
sys.meta_path.insert(0, _Block())
"""


@pytest.fixture(scope="module")
def output() -> str:
    res = run(NO_LESSONS)
    assert res.returncode == 0, f"examples/pipeline.py failed:\n{res.stdout}\n{res.stderr}"
    return res.stdout


def test_pipeline_example_runs_and_prints_the_right_numbers(output):
    check_output(output)
    assert len(EXAMPLE.read_text().splitlines()) <= 60, "the example should stay about 40 lines"


def test_a_broken_pipeline_fails_the_check():
    """DQS replaced by 'return the bind pose': the run still works, the check does not."""
    res = run(NO_LESSONS + "import animlib.skinning as s\n"
              "s.dqs = lambda vertices, *a, **k: vertices + 0.01")
    assert res.returncode == 0, res.stderr
    with pytest.raises(AssertionError):
        check_output(res.stdout)
