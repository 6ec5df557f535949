"""3D scenes on the published pages: the reader turns them with the mouse, no kernel, no server.

The site builder (:mod:`animlib.lessons.site`) calls :func:`render_scene` for every output
that carries a :data:`SCENE_MIME` bundle.

A pyvista view of a lesson run for the site (``ANIMLIB_SITE=1``) displays a
:data:`~animlib.viz.scene.SCENE_MIME` bundle (:func:`animlib.viz.scene.scene_bundle`,
:func:`animlib.viz.scene.slider_scene_bundle`): one vtk.js scene archive per slider
position, the labels, the slider, a picture. :func:`render_scene` turns a bundle into
the HTML fragment of the page and writes what it needs into the site's ``assets/``
folder:

- ``assets/<hash>.js`` per scene (``<hash>``: the first 16 hex digits of the archive's
  SHA-256): ``animlibScenePayloads["<hash>"] = "<base64>"``. A page opened from disk
  (``file://``) may not ``fetch`` a file next to it in Chromium, nor load a module
  script, but it may load a classic ``<script src>``: every scene is a script that hands
  its archive to the viewer. Named by content, so the same scene twice (on two pages, or
  at two slider positions) is one file;
- ``assets/<sha256[:16]>.png``: the view's picture, shown until the scene is ready (and
  when the browser has no WebGL);
- ``assets/animlib-scene-viewer.js`` (:data:`VIEWER_NAME`, about 1 MB), once for the
  whole site: vtk.js's ``OfflineLocalView`` viewer (the script pyvista's ``export_html``
  embeds in every page it writes; here read from the installed ``trame_vtk`` package,
  never downloaded), wrapped to run as a classic script once per page however many
  scenes it has, after the loader below. Three things of the stand-alone page are taken
  out: its favicon links to kitware.github.io (a request from the reader's browser), the
  file-drop box it opens when no scene came within 100 ms, and a debugging print.

The fragment is a ``<figure class="animlib-scene">``: a box the size of the view, a range
input and its value when the view has a slider, the label; then the ``<script src>`` of
its scenes and of the viewer, and one line that starts it. The loader shows the scene of
the slider's position; moving the slider loads the scene of the new position into a
second canvas over the first, gives it the camera the reader left (so turning the view and
scrubbing the slider combine), and drops the old canvas and its WebGL context: a figure
holds at most two contexts, however fast the slider moves. The view's 2D texts (subplot
titles), which vtk.js scenes leave out, are laid over it as HTML.
"""
from __future__ import annotations

import base64
import hashlib
import html
import itertools
import json
import os
import re
from pathlib import Path

from animlib._atomic import write_bytes, write_text

__all__ = ["render_scene", "viewer_script", "VIEWER_NAME", "SCENE_MIME"]

SCENE_MIME = "application/vnd.animlib.scene+json"
#: The stable name of the shared viewer script in ``assets/``.
VIEWER_NAME = "animlib-scene-viewer.js"

_MODULE = re.compile(r'<script type="module">(.*?)</script>', re.DOTALL)
_B64 = re.compile(r"[A-Za-z0-9+/=\s]*")

# Runs before vtk.js's code (inside the same function): defines the loader; vtk.js's own
# last statement calls window.loadDataSet, i.e. starts the scenes already on the page.
_LOADER = r"""
window.global = window.global || {};
var payloads = window.animlibScenePayloads = window.animlibScenePayloads || {};
function cameras(rw) {
  return rw.getRenderers().map(function (r) {
    var c = r.getActiveCamera();
    return {position: c.getPosition(), focalPoint: c.getFocalPoint(), viewUp: c.getViewUp(),
            viewAngle: c.getViewAngle(), parallelScale: c.getParallelScale()};
  });
}
function setCameras(rw, cams) {
  rw.getRenderers().forEach(function (r, k) {
    var c = cams[k], cam = r.getActiveCamera();
    if (!c) return;
    cam.setPosition.apply(cam, c.position); cam.setFocalPoint.apply(cam, c.focalPoint);
    cam.setViewUp.apply(cam, c.viewUp); cam.setViewAngle(c.viewAngle);
    cam.setParallelScale(c.parallelScale); r.resetCameraClippingRange();
  });
}
function drop(shown) {
  try {
    shown.rw.getViews().forEach(function (v) {
      var canvas = v.getCanvas && v.getCanvas();
      var gl = canvas && (canvas.getContext("webgl2") || canvas.getContext("webgl"));
      var lose = gl && gl.getExtension("WEBGL_lose_context");
      if (lose) lose.loseContext();
    });
  } catch (e) { /* the canvas is gone either way */ }
  shown.stage.remove();
}
function ready(rw) {
  return rw.getRenderers().some(function (r) { return r.getActors().length > 0; });
}
function show(fig, i) {
  var st = fig.animlibScene;
  st.index = i;
  if (st.input) { st.input.value = String(i); }
  if (st.output) { st.output.textContent = st.values[i]; }
  if (st.label) { st.label.innerHTML = st.labels[i] || ""; }
  load(fig);
}
// One scene loads at a time per figure (at most two WebGL contexts: the one shown, the one
// coming); a slider moved meanwhile is caught up with when the coming one is ready.
function load(fig) {
  var st = fig.animlibScene, hash = st.scenes[st.index];
  if (st.busy || (st.shown && st.shown.hash === hash)) return;
  if (!window.OfflineLocalView || payloads[hash] === undefined) return;
  var cams = st.shown ? cameras(st.shown.rw) : null;
  var stage = document.createElement("div");
  stage.className = "animlib-scene-stage";
  stage.style.cssText = "position:absolute;left:0;top:0;width:100%;height:100%;" +
    (st.shown ? "visibility:hidden" : "");
  st.view.appendChild(stage);
  var rw, frames = 0, index = st.index;
  try {
    window.OfflineLocalView.load(stage, {base64Str: payloads[hash]});
    rw = window.global.renderWindow;
  } catch (e) {
    stage.remove();
    return;
  }
  st.busy = true;
  (function wait() {
    if ((!ready(rw) || ++frames < 3) && frames < 600) { requestAnimationFrame(wait); return; }
    if (cams) setCameras(rw, cams);
    rw.render();
    stage.style.visibility = "visible";
    var old = st.shown;
    st.shown = {rw: rw, stage: stage, hash: hash};
    st.busy = false;
    if (old) drop(old);
    if (st.poster) { st.poster.remove(); st.poster = null; }
    fig.setAttribute("data-scene-ready", String(index));
    load(fig);
  })();
}
function start(fig) {
  if (!fig || fig.animlibScene) return;
  var data = JSON.parse(fig.getAttribute("data-scene"));
  var st = fig.animlibScene = {
    scenes: data.scenes, labels: data.labels, values: data.values, busy: false, shown: null,
    view: fig.querySelector(".animlib-scene-view"), poster: fig.querySelector("img"),
    input: fig.querySelector("input[type=range]"), output: fig.querySelector("output"),
    label: fig.querySelector(".animlib-scene-label")
  };
  if (st.input) {
    st.input.addEventListener("input", function () { show(fig, Number(st.input.value)); });
  }
  show(fig, data.index);
}
function startAll() {
  document.querySelectorAll("figure.animlib-scene[data-scene]").forEach(start);
}
window.animlibScene = {start: start, startAll: startAll, show: show};
window.loadDataSet = startAll;
"""


def _vtk_js() -> str:
    """vtk.js's OfflineLocalView script, from the installed trame-vtk package."""
    try:
        from trame_vtk.tools.vtksz2html import HTML_VIEWER_PATH
    except ImportError as exc:  # pragma: no cover - trame-vtk comes with pyvista[jupyter]
        raise RuntimeError("the 3D scenes need trame-vtk (pip install 'pyvista[jupyter]')") \
            from exc
    page = Path(HTML_VIEWER_PATH).read_text(encoding="utf-8")
    m = _MODULE.search(page)
    if m is None or "OfflineLocalView" not in m.group(1):
        raise RuntimeError(f"no OfflineLocalView script in {HTML_VIEWER_PATH}")
    js = m.group(1)
    # its own start-up would put a file-drop box over the page when no scene was loaded
    js = re.sub(r"setTimeout\(\(\)=>\{\w+&&\(window\?\.loadDataSet\?\.\(\),\w+&&\w+\(\)\)\},"
                r"\d+\);", "", js)
    js = re.sub(r"console\.log\(Object\.keys\(\w+\)\),", "", js)   # a debugging print
    # it links the page's icons to kitware.github.io: a request from the reader's browser
    js = re.sub(r"`https://kitware\.github\.io/vtk-js/icon/[^`]*`", '"data:,"', js)
    if re.search(r"['\"`]https?://", js.replace("http://any", "")):
        raise RuntimeError(f"the viewer of {HTML_VIEWER_PATH} refers to the network")
    if re.search(r"^\s*(import|export)\s", js, re.MULTILINE):
        raise RuntimeError(f"the viewer of {HTML_VIEWER_PATH} is an ES module with imports")
    return js


def viewer_script() -> str:
    """The shared viewer script (``assets/animlib-scene-viewer.js``): vtk.js and the loader.

    vtk.js's module script is wrapped in a function, so it runs as a classic script
    (a ``file://`` page may not load module scripts) and only once per page.
    """
    try:
        from importlib.metadata import version
        origin = f"trame-vtk {version('trame-vtk')}"
    except Exception:  # pragma: no cover - metadata missing
        origin = "trame-vtk"
    return (f"/* animlib 3D scenes: vtk.js OfflineLocalView (from {origin}, BSD-3-Clause) "
            "and the animlib loader. */\n"
            "(function () {\n\"use strict\";\n"
            "if (window.animlibScene) { window.animlibScene.startAll(); return; }\n"
            + _LOADER + "\n" + _vtk_js() + "\n})();\n")


_written: dict[str, float] = {}   # viewer paths written by this process -> mtime
_ids = itertools.count(1)         # figure ids unique in a page (the same scene may come twice)


def _write_viewer(assets: Path) -> str:
    path = assets / VIEWER_NAME
    key = str(path.resolve())
    try:
        if _written.get(key) == path.stat().st_mtime:
            return VIEWER_NAME
    except OSError:
        pass
    text = viewer_script()
    if not (path.is_file() and path.read_text(encoding="utf-8") == text):
        write_text(path, text)
    _written[key] = path.stat().st_mtime
    return VIEWER_NAME


def _write_asset(assets: Path, data: bytes, ext: str, digest: str | None = None) -> str:
    name = f"{digest or hashlib.sha256(data).hexdigest()[:16]}.{ext}"
    path = assets / name
    if not (path.is_file() and path.stat().st_size == len(data)):
        write_bytes(path, data)
    return name


def _decode(value, what: str) -> bytes:
    if not isinstance(value, str) or not _B64.fullmatch(value):
        raise ValueError(f"bundle: {what} is not base64 text")
    try:
        return base64.b64decode(value, validate=False)
    except ValueError as exc:
        raise ValueError(f"bundle: {what} is not base64: {exc}") from exc


def _check(bundle) -> tuple[list, list, dict | None]:
    if not isinstance(bundle, dict):
        raise TypeError(f"bundle: expected a dict ({SCENE_MIME}), got {type(bundle).__name__}")
    scenes = bundle.get("scenes")
    if not isinstance(scenes, list) or not scenes:
        raise ValueError("bundle: 'scenes' must be a non-empty list of base64 scene archives")
    labels = bundle.get("labels") or [""] * len(scenes)
    if not isinstance(labels, list) or len(labels) != len(scenes):
        raise ValueError(f"bundle: 'labels' must be a list of {len(scenes)} strings "
                         f"(one per scene), got {labels!r:.80}")
    slider = bundle.get("slider")
    if slider is not None:
        values = slider.get("values") if isinstance(slider, dict) else None
        if not isinstance(values, list) or len(values) != len(scenes):
            raise ValueError(f"bundle: 'slider' must hold 'values', one per scene "
                             f"({len(scenes)}), got {slider!r:.80}")
        index = slider.get("index", 0)
        if isinstance(index, bool) or not isinstance(index, int) \
                or not 0 <= index < len(scenes):
            raise ValueError(f"bundle: slider 'index' must be an integer in "
                             f"[0, {len(scenes)}), got {index!r}")
    return scenes, labels, slider


def _overlay(o) -> str:
    """A 2D text of the view (a subplot's title) laid over the scene."""
    if not isinstance(o, dict) or not isinstance(o.get("text"), str):
        raise ValueError(f"bundle: an overlay must be a dict with a 'text', got {o!r:.80}")
    h = o.get("h") if o.get("h") in ("left", "right", "center") else "left"
    v = o.get("v") if o.get("v") in ("top", "bottom") else "top"
    try:
        x, y = (min(max(float(o.get(k, 0.0)), 0.0), 1.0) for k in ("x", "y"))
        size = min(max(int(o.get("size", 12)), 6), 48)
    except (TypeError, ValueError):
        raise ValueError(f"bundle: overlay {o!r:.80} has non-numeric x, y or size") from None
    colour = o.get("color") if re.fullmatch(r"#[0-9a-fA-F]{6}", str(o.get("color"))) \
        else "#000000"
    where = (f"left:{100 * x:.2f}%;transform:translateX(-50%)" if h == "center"
             else f"{h}:{100 * x:.2f}%") + f";{v}:{100 * y:.2f}%"
    return (f'<div class="animlib-scene-text" style="position:absolute;{where};z-index:1;'
            f"pointer-events:none;padding:2px 4px;color:{colour};font:{size}px sans-serif;"
            f'white-space:pre">{html.escape(o["text"])}</div>')


def _fmt(v) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def render_scene(bundle: dict, assets: str | os.PathLike) -> str:
    """The HTML fragment of a published 3D view; writes its files into ``assets``.

    Parameters
    ----------
    bundle : dict
        A :data:`SCENE_MIME` bundle (:func:`animlib.viz.scene.scene_bundle`):
        ``scenes`` (base64 vtk.js archives), ``labels`` (HTML, one per scene),
        ``slider`` (``{"name", "values", "index"[, "description"]}`` or ``None``),
        ``alt``, ``png`` (base64) and optionally ``size`` (``[width, height]`` pixels)
        and ``overlays`` (the view's 2D texts, laid over the scene;
        :func:`animlib.viz.scene.scene_bundle`).
    assets : path
        The site's assets folder (created if needed). The pages sit in its parent: the
        fragment refers to ``<assets folder name>/<file>``.

    Returns
    -------
    str
        ``<figure class="animlib-scene" ...>`` with the picture, the range input and
        label when there is a slider, then the scripts that load the scenes and start
        the viewer. Works from ``file://`` (no ``fetch``, no module script, nothing
        from the network).

    Raises
    ------
    TypeError, ValueError
        The bundle is not of the protocol's shape (the message names the key).
    """
    scenes, labels, slider = _check(bundle)
    assets = Path(assets)
    assets.mkdir(parents=True, exist_ok=True)
    prefix = assets.name + "/"
    hashes, scripts = [], []
    for k, scene in enumerate(scenes):
        data = _decode(scene, f"scenes[{k}]")
        digest = hashlib.sha256(data).hexdigest()[:16]
        js = (f"(window.animlibScenePayloads = window.animlibScenePayloads || {{}})"
              f"[{json.dumps(digest)}] = \"{base64.b64encode(data).decode('ascii')}\";\n")
        name = _write_asset(assets, js.encode("ascii"), "js", digest)   # named by the scene
        hashes.append(digest)
        if name not in scripts:
            scripts.append(name)
    viewer = _write_viewer(assets)
    alt = str(bundle.get("alt") or "3D view")
    size = bundle.get("size") or [480, 360]
    try:
        width, height = (max(1, min(int(s), 4000)) for s in size)
    except (TypeError, ValueError):
        raise ValueError(f"bundle: 'size' must be [width, height] in pixels, "
                         f"got {size!r}") from None
    poster = ""
    if bundle.get("png"):
        png = _write_asset(assets, _decode(bundle["png"], "png"), "png")
        poster = (f'<img src="{html.escape(prefix + png)}" alt="{html.escape(alt)}" '
                  f'width="{width}" height="{height}" style="display:block">')
    overlays = "".join(_overlay(o) for o in bundle.get("overlays") or [])
    index = slider.get("index", 0) if slider else 0
    values = [_fmt(v) for v in slider["values"]] if slider else [""]
    data = {"scenes": hashes, "labels": [str(t) for t in labels], "values": values,
            "index": index}
    uid = f"animlib-scene-{hashes[index]}-{next(_ids)}"
    controls = ""
    if slider:
        desc = html.escape(str(slider.get("description") or slider.get("name") or "value"))
        controls = (f'<div class="animlib-scene-controls" style="margin:4px 0">'
                    f'<label>{desc} <input type="range" min="0" max="{len(scenes) - 1}" '
                    f'step="1" value="{index}" aria-label="{desc}"> '
                    f'<output>{html.escape(values[index])}</output></label></div>')
    label = f'<div class="animlib-scene-label">{labels[index]}</div>' \
        if any(labels) else ""
    hint = ('<div class="animlib-scene-hint" style="color:#777;font-size:85%">'
            "drag to turn the view, scroll to zoom</div>")
    tags = "".join(f'<script src="{html.escape(prefix + n)}"></script>' for n in scripts)
    return (f'<figure class="animlib-scene" id="{uid}" '
            f"data-scene='{html.escape(json.dumps(data), quote=True)}' style=\"margin:0\">"
            f'{controls}<div class="animlib-scene-view" role="img" aria-label="{html.escape(alt)}"'
            f' style="position:relative;width:{width}px;height:{height}px;max-width:100%;'
            f'touch-action:none">{poster}{overlays}</div>{label}{hint}</figure>'
            f'{tags}<script src="{html.escape(prefix + viewer)}"></script>'
            f'<script>window.animlibScene && window.animlibScene.start('
            f'document.getElementById("{uid}"));</script>')
