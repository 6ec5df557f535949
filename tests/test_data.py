"""Tests of ``animlib.data``: the shipped files, their checksums, the loaders, and the wheel."""
from __future__ import annotations

import hashlib
import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from animlib import data

REPO = Path(__file__).resolve().parents[1]
DATA = REPO / "animlib" / "data"

#: the SHA-256 of every shipped file, as published by the sources (see ATTRIBUTION.md)
SHA256 = {
    "bvh/02_01.bvh": "b2558c5701c98f3382ae242860eebcecfce817fa53ca879bfea753a36390d2bc",
    "bvh/02_03.bvh": "8a67fae01bea08a7a75057ce806eafe3deb1b3d45d82ef7126fb7bea70d08ef0",
    "bvh/02_04.bvh": "49d09ed98ad70fe9ece8aa42ea17437ee73094c86398476707036cd74683a17d",
    "gltf/Fox/Fox.glb": "d97044e701822bac5a62696459b27d7b375aada5de8574ed4362edbba94771f7",
    "gltf/RiggedSimple/RiggedSimple.gltf":
        "18cd3e4d50ecadc93f6b6a720a4ee0d5154443c2fa331bc0dd3bef7499c02eb0",
    "gltf/RiggedSimple/RiggedSimple0.bin":
        "b18e39089acca03219a7a3aa4dd3f00eaedebf438bc3bd58fdcda855f64eafe6",
    "gltf/SimpleSkin/SimpleSkin.gltf":
        "8d92e9888340eb98e82a65a1f8b037d9a1d9f09e5fd0b6ba6d40fd93700b3239",
    "gltf/SimpleSkin/SimpleSkin_animation.bin":
        "ff21b1bc3d0abbe53f7665060ec6c22d873b6e85a7669171a2b6b8ae01c39347",
    "gltf/SimpleSkin/SimpleSkin_geometry.bin":
        "35f0ca6bc07976c0aadc163d4737758989cfcc9870a99800004c4478fe698b63",
    "gltf/SimpleSkin/SimpleSkin_inverseBindMatrices.bin":
        "5844ab221cd2ad367420a248f6387b46e5f8498604427730a37ee96b4d4ec599",
    "gltf/SimpleSkin/SimpleSkin_skinningData.bin":
        "413bc8a8c0da673df767874e6f05f0b00c9261756a08586b9d555bd5535414b5",
}


def _sha(b: bytes) -> str:
    return hashlib.sha256(b).hexdigest()


# ------------------------------------------------------------------ the files and their credits


def test_names_are_exactly_the_shipped_files_with_their_published_checksums():
    assert data.names() == sorted(SHA256)
    for name, want in SHA256.items():
        p = data.path(name)
        assert p.is_absolute() and p.is_file() and p.parent.is_relative_to(DATA)
        assert _sha(p.read_bytes()) == want, name


def test_attribution_lists_every_file_its_checksum_and_the_credits():
    text = (DATA / "ATTRIBUTION.md").read_text(encoding="utf-8")
    table = dict(re.findall(r"^\| `([^`]+)` \| [\d,]+ \| `([0-9a-f]{64})` \|", text, re.M))
    assert table == SHA256
    for credit in ("mocap.cs.cmu.edu", "NSF EIA-0196217", "@tomkranis", "@AsoboStudio",
                   "@scurest", "PixelMannen", "Cesium", "CC BY 4.0", "CC0 1.0",
                   "creativecommons.org/licenses/by/4.0"):
        assert credit in text, credit
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    assert "animlib/data/ATTRIBUTION.md" in readme


def test_path_of_an_unknown_name_lists_what_is_there():
    with pytest.raises(FileNotFoundError, match=r"bvh/02_01\.bvh.*gltf/Fox/Fox\.glb"):
        data.path("bvh/99_99.bvh")
    with pytest.raises(FileNotFoundError):
        data.path("../__init__.py")       # nothing outside the data files
    with pytest.raises(FileNotFoundError, match="02_01, 02_03, 02_04"):
        data.cmu("01_01")
    with pytest.raises(FileNotFoundError, match="Fox, RiggedSimple, SimpleSkin"):
        data.gltf("CesiumMan")


# ------------------------------------------------------------------ the loaders


def test_cmu_takes_load_with_the_documented_skeleton_and_rate():
    assert data.CMU_TAKES == ("02_01", "02_03", "02_04")
    frames = {"02_01": 344, "02_03": 174, "02_04": 484}
    for take in data.CMU_TAKES:
        m = data.cmu(take)
        assert m.skeleton.n_joints == 31 and m.skeleton.names[0] == "Hips"
        assert m.n_frames == frames[take] and abs(m.frame_time - 1 / 120) < 1e-6
    # load_kwargs reach the loader: CMU units to metres, the T-pose about 1.5 m tall
    m = data.cmu("02_01", length_scale=data.CMU_TO_METRES)
    pts = m.world_positions(end_sites=True)[0]
    assert 1.3 < np.ptp(pts[:, 1]) < 1.7


def test_gltf_models_load():
    assert data.GLTF_MODELS == ("Fox", "RiggedSimple", "SimpleSkin")
    fox = data.gltf("Fox")
    assert len(fox.joints) == 24 and set(fox.clips) == {"Survey", "Walk", "Run"}
    assert np.all(np.isfinite(fox.skin("Walk", 0.3)))
    assert data.gltf("RiggedSimple").mesh.vertices.shape == (160, 3)
    assert data.gltf("SimpleSkin", skin=0).mesh.vertices.shape == (10, 3)


# ------------------------------------------------------------------ the wheel


def test_the_wheel_ships_the_data_and_a_non_editable_install_loads_it(tmp_path):
    """Build the wheel, check its data files, install it elsewhere and load from there."""
    wheels, target, elsewhere = tmp_path / "wheels", tmp_path / "site", tmp_path / "cwd"
    elsewhere.mkdir()
    # build from a clean copy of the sources: no stale build/ or egg-info can leak into the wheel
    src = tmp_path / "src"
    shutil.copytree(REPO, src, ignore=shutil.ignore_patterns(
        ".git", ".venv", "build", "dist", "*.egg-info", "__pycache__", ".*_cache", ".hypothesis",
        "student", "site", "notebooks", "tests", "benchmarks"))
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH",)}
    env["PIP_DISABLE_PIP_VERSION_CHECK"] = "1"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
                    "-q", "-w", str(wheels), str(src)], check=True, env=env, cwd=elsewhere,
                   timeout=180)
    (wheel,) = wheels.glob("animlib-*.whl")
    with zipfile.ZipFile(wheel) as z:
        shipped = {n[len("animlib/data/"):]: z.read(n) for n in z.namelist()
                   if n.startswith("animlib/data/") and not n.endswith((".py", ".pyc"))}
    assert set(shipped) == set(SHA256) | {"ATTRIBUTION.md"}
    for name, want in SHA256.items():
        assert _sha(shipped[name]) == want, name

    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "--no-index", "-q",
                    "--target", str(target), str(wheel)], check=True, env=env, cwd=elsewhere,
                   timeout=180)
    script = (
        "import animlib, animlib.data as d\n"
        "print(animlib.__file__)\n"
        "m = d.cmu('02_03'); f = d.gltf('Fox')\n"
        "print(m.n_frames, len(f.joints), d.path('gltf/Fox/Fox.glb'))\n"
    )
    out = subprocess.run([sys.executable, "-c", script], check=True, capture_output=True,
                         text=True, env=env | {"PYTHONPATH": str(target)}, cwd=elsewhere,
                         timeout=120).stdout.split("\n")
    assert Path(out[0]).resolve().is_relative_to(target.resolve()), out
    frames, joints, fox = out[1].split(" ", 2)
    assert (frames, joints) == ("174", "24")
    assert Path(fox).resolve().is_relative_to(target.resolve())
