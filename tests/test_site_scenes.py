"""Published 3D scenes: what a pyvista view hands the site (``animlib.viz.scene``) and the files
and HTML the site makes of it (``animlib.lessons.site_scenes``). The browser side is
``test_site_reader.py``."""
from __future__ import annotations

import base64
import hashlib
import io
import json
import re
import zipfile

from pathlib import Path

import numpy as np
import pytest

pv = pytest.importorskip("pyvista")

from animlib import viz  # noqa: E402
from animlib.lessons import site_scenes  # noqa: E402
from animlib.viz import scene  # noqa: E402

REPO = Path(__file__).resolve().parents[1]


def _archive(b64: str) -> dict:
    """The ``index.json`` of a base64 vtk.js scene archive."""
    with zipfile.ZipFile(io.BytesIO(base64.b64decode(b64))) as z:
        return json.loads(z.read("index.json"))


def _points(index: dict) -> list[np.ndarray]:
    """Every vtkPoints array of a scene (the geometry the reader sees)."""
    out = []
    for h in index["hashes"].values():
        if h.get("vtk") == "vtkPoints":
            dtype = {"Float64Array": np.float64, "Float32Array": np.float32}[h["type"]]
            out.append(np.frombuffer(base64.b64decode(h["content"]), dtype))
    return out


def _user_matrices(node) -> list[list[float]]:
    """Every actor's ``userMatrix`` in a scene (how the views place what they move)."""
    if isinstance(node, dict):
        own = [node["properties"]["userMatrix"]] if "userMatrix" in node.get("properties", {}) \
            else []
        return own + [m for v in node.values() for m in _user_matrices(v)]
    if isinstance(node, list):
        return [m for v in node for m in _user_matrices(v)]
    return []


# The scenes are exported in a child process: pyvista's exporter starts a trame server, which
# patches asyncio (nest_asyncio2) and keeps a server thread -- not in the test process.
PRODUCER = r"""
import hashlib, json, sys
import ipywidgets as widgets
import numpy as np
import pyvista as pv
from animlib import viz
from animlib.viz import scene

out = {}
p = scene.make_plotter((160, 120), interactive=False)
p.add_mesh(pv.Sphere(radius=0.5), color="tan")
p.add_text("a sphere", font_size=9, color="black")
out["sphere"] = scene.scene_bundle(p, label="one <b>sphere</b>")

view = viz.rotation_explorer(axis=(0, 0, 1), angle=np.radians(60), window_size=(160, 120))
view.set(x=0.3, y=0.2, z=1.0, degrees=50)
def state(v):
    return {"values": v.values, "label": v.label.value, "main": v.main,
            "min": v.sliders["degrees"].min, "max": v.sliders["degrees"].max,
            "image": hashlib.sha256(v.image.tobytes()).hexdigest(),
            "png": scene._png_b64(v.image)}
out["before"] = state(view)
out["explorer"] = scene.slider_scene_bundle(view, positions=4)
out["after"] = state(view)

cube = scene.make_plotter((120, 90), interactive=False)
actor = cube.add_mesh(pv.Cube(), color="tan")
def update(plotter, size):
    actor.scale = {"small": 0.5, "large": 1.0}[size]
    return f"a {size} cube"
drop = viz.SliderView(cube, update, {"size": widgets.Dropdown(options=["small", "large"],
                                                              value="large")})
out["dropdown"] = scene.slider_scene_bundle(drop, slider="size")

import os
from IPython.core.interactiveshell import InteractiveShell
shell, shown = InteractiveShell.instance(), []
shell.display_pub.publish = lambda data, metadata=None, **kw: shown.append(data)
os.environ["ANIMLIB_SITE"] = "1"
out["show_site"] = viz.show(p) is None, list(shown)
os.environ["ANIMLIB_SITE"] = "0"
out["show_off"] = viz.show(p, jupyter_backend="static") is None, len(shown)
json.dump(out, open(sys.argv[1], "w"))
"""


@pytest.fixture(scope="module")
def produced(tmp_path_factory):
    """What the producer makes, from a child process (see PRODUCER)."""
    import os
    import subprocess
    import sys

    from animlib.viz._headless import configure

    path = tmp_path_factory.mktemp("scenes") / "bundles.json"
    env = configure(dict(os.environ), off_screen=True,
                    wasm_dir=str(tmp_path_factory.mktemp("vtk-wasm")))
    run = subprocess.run([sys.executable, "-c", PRODUCER, str(path)], env=env, cwd=REPO,
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-3000:]
    return json.loads(path.read_text())


@pytest.fixture(scope="module")
def sphere_bundle(produced):
    return produced["sphere"][scene.SCENE_MIME]


@pytest.fixture(scope="module")
def explorer_bundle(produced):
    return produced["explorer"][scene.SCENE_MIME]


@pytest.fixture(scope="module")
def explorer():
    """A view in this process, for what needs no export (argument checks)."""
    view = viz.rotation_explorer(axis=(0, 0, 1), angle=np.radians(60), window_size=(160, 120))
    view.set(x=0.3, y=0.2, z=1.0, degrees=50)
    return view


def test_scene_bundle_is_the_protocol(sphere_bundle):
    b = sphere_bundle
    assert b["slider"] is None and b["labels"] == ["one <b>sphere</b>"] and b["size"] == [160, 120]
    assert base64.b64decode(b["png"])[:8] == b"\x89PNG\r\n\x1a\n"
    index = _archive(b["scenes"][0])                   # the OfflineLocalView archive
    assert {"scene", "hashes"} <= set(index)
    (pts,) = _points(index)
    radius = np.linalg.norm(pts.reshape(-1, 3), axis=1)
    assert np.allclose(radius, 0.5, atol=1e-6)          # the sphere itself, not a picture of it
    assert [o["text"] for o in b["overlays"]] == ["a sphere"]   # vtk.js drops 2D text
    assert (b["overlays"][0]["h"], b["overlays"][0]["v"]) == ("left", "top")


def test_slider_scene_sweeps_the_main_slider_and_puts_it_back(produced, explorer_bundle):
    b, before, after = explorer_bundle, produced["before"], produced["after"]
    s = b["slider"]
    assert s["name"] == "degrees" == before["main"]
    assert 50.0 in s["values"] and s["values"][s["index"]] == 50.0
    assert s["values"] == sorted(s["values"]) and len(s["values"]) == len(b["scenes"]) == 5
    assert s["values"][0] == before["min"] and s["values"][-1] == before["max"]
    assert len(set(b["labels"])) == len(b["labels"])  # the quaternion label follows the angle
    placed = [np.array(_user_matrices(_archive(x)["scene"])) for x in b["scenes"]]
    assert s["values"][:2] == [-180.0, -60.0]
    assert np.allclose(placed[0], placed[-1])            # -180° and 180°: the same rotation
    assert not np.allclose(placed[0], placed[1])         # the airplane turned in between
    assert after == before                               # values, label, picture put back
    assert b["png"] == before["png"]


def test_slider_scene_refuses_bad_arguments(explorer):
    with pytest.raises(ValueError, match="slider: 'w'"):
        scene.slider_scene_bundle(explorer, slider="w")
    for bad in (1, 2.5, True, 101):
        with pytest.raises(ValueError, match="positions"):
            scene.slider_scene_bundle(explorer, positions=bad)


def test_slider_positions_are_on_the_grid_and_hold_the_value():
    import ipywidgets as widgets

    w = widgets.FloatSlider(value=12.5, min=0, max=150, step=5)
    assert scene._positions(w, 5) == [0.0, 12.5, 40.0, 75.0, 110.0, 150.0]
    i = widgets.IntSlider(value=3, min=0, max=9)
    assert scene._positions(i, 3) == [0, 3, 4, 9]
    assert all(isinstance(v, int) for v in scene._positions(i, 3))


def test_render_scene_writes_shared_files_and_a_fragment(sphere_bundle, explorer_bundle,
                                                         tmp_path):
    assets = tmp_path / "assets"
    b = explorer_bundle
    html = site_scenes.render_scene(b, assets)
    viewer = assets / site_scenes.VIEWER_NAME
    mtime = viewer.stat().st_mtime_ns
    payloads = sorted(assets.glob("*.js"))
    assert len(payloads) == len(b["scenes"]) + 1           # one per scene, and the viewer
    for scene_b64 in b["scenes"]:
        data = base64.b64decode(scene_b64)
        name = hashlib.sha256(data).hexdigest()[:16]
        text = (assets / f"{name}.js").read_text()
        assert f'["{name}"] = "{base64.b64encode(data).decode()}"' in text
        assert f'src="assets/{name}.js"' in html
    assert f'src="assets/{site_scenes.VIEWER_NAME}"' in html
    assert re.search(rf'<input type="range" min="0" max="{len(b["scenes"]) - 1}" step="1" '
                     rf'value="{b["slider"]["index"]}"', html)
    assert f'{b["slider"]["description"]} <input' in html
    assert "fetch(" not in html and "http" not in html
    data = json.loads(re.search(r"data-scene='([^']*)'", html).group(1).replace("&quot;", '"'))
    assert data["index"] == b["slider"]["index"] and len(data["labels"]) == len(b["scenes"])
    # a second page with the same scene: no new file, the viewer is not rewritten
    again = site_scenes.render_scene(b, assets)
    assert sorted(assets.glob("*.js")) == payloads and viewer.stat().st_mtime_ns == mtime
    assert again != html                                    # its own id on the page
    one = site_scenes.render_scene(sphere_bundle, assets)
    assert "range" not in one and "a sphere" in one and "one <b>sphere</b>" in one
    assert len(list(assets.glob("*.png"))) == 2


def test_viewer_script_runs_offline_as_a_classic_script():
    js = site_scenes.viewer_script()
    assert js.count("OfflineLocalView") >= 2 and "window.animlibScene" in js
    assert "kitware.github.io/vtk-js/icon" not in js          # no favicon from the network
    assert not re.search(r"^\s*(import|export)\s", js, re.MULTILINE)
    assert "loadDataSet?.(),ra&&" not in js and "&&q0())" not in js   # no file-drop box
    assert js.rstrip().endswith("})();")


@pytest.mark.parametrize("bundle, message", [
    ([], "expected a dict"),
    ({}, "'scenes' must be a non-empty list"),
    ({"scenes": ["AAAA"], "labels": ["a", "b"]}, "'labels' must be a list of 1"),
    ({"scenes": ["AAAA", "AAAA"], "slider": {"values": [1]}}, "one per scene"),
    ({"scenes": ["AAAA"], "slider": {"values": [1], "index": 1}}, "index"),
    ({"scenes": ["AAAA"], "slider": {"values": [1], "index": True}}, "index"),
    ({"scenes": ["not base64!"]}, r"scenes\[0\] is not base64"),
    ({"scenes": ["AAAA"], "size": ["wide", 3]}, "'size'"),
    ({"scenes": ["AAAA"], "overlays": [{"txt": 1}]}, "overlay"),
])
def test_render_scene_refuses_a_malformed_bundle(bundle, message, tmp_path):
    with pytest.raises((TypeError, ValueError), match=message):
        site_scenes.render_scene(bundle, tmp_path / "assets")


def test_a_dropdown_view_publishes_its_scene_without_a_slider(produced):
    b = produced["dropdown"][scene.SCENE_MIME]
    assert b["slider"] is None and b["labels"] == ["a large cube"] and len(b["scenes"]) == 1


def test_show_in_site_mode_displays_the_scene_and_its_picture(produced):
    returned, (data,) = produced["show_site"]
    assert returned and set(data) == {scene.SCENE_MIME, "image/png", "text/plain"}
    assert data["image/png"] == data[scene.SCENE_MIME]["png"]
    assert _archive(data[scene.SCENE_MIME]["scenes"][0])["scene"]
    assert produced["show_off"] == [True, 1]   # outside site mode: no scene is displayed
