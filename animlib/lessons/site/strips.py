"""Published sliders: a view's strip of frames as files, and the figure a reader scrubs.

A slider view displayed in site mode carries a strip (:data:`STRIP_MIME`, made by
:meth:`animlib.viz.SliderBase.strip`): the picture and the label at ~24 positions of
its main slider.  The builder

1. palettises each frame (:func:`optimise_png`: at most 256 colours, Pillow's
   optimiser; a slider figure is mostly flat colour) and writes it once to
   ``site/assets/<sha256[:16]>.png`` (:func:`write_asset`: the name is the hash of
   the bytes, so a frame two pages show is one file);
2. replaces the output by a ``<figure class="animlib-strip">``: the initial frame in an
   ``<img>``, an ``<input type=range>`` over the positions, the slider's readout and
   the live view's label, the frames' and labels' lists in ``data-`` attributes;
3. adds ``site/assets/animlib-site.js`` (:data:`SITE_JS`, a few lines, one copy for
   every page) that swaps the picture, the readout and the label when the range moves.

Outputs carrying a vtk.js scene (:data:`SCENE_MIME`) go to
``animlib.lessons.site_scenes.render_scene`` when that module is there; a view that
publishes both is shown as its scene, the strip being the fallback.
"""
from __future__ import annotations

import base64
import hashlib
import html
import io
import json
from pathlib import Path

from animlib._atomic import write_bytes

from .widgets import SCENE_MIME, STRIP_MIME

__all__ = ["SITE_JS", "SCRIPT_NAME", "optimise_png", "write_asset", "strip_frames",
           "strip_figure", "publish_outputs", "scene_renderer"]

SCRIPT_NAME = "animlib-site.js"

SITE_JS = """\
// animlib's published sliders: the range input shows the precomputed frame and label.
document.querySelectorAll("figure.animlib-strip").forEach(function (fig) {
  var frames = JSON.parse(fig.dataset.frames), labels = JSON.parse(fig.dataset.labels),
      readouts = JSON.parse(fig.dataset.readouts), img = fig.querySelector("img"),
      input = fig.querySelector("input[type=range]"), out = fig.querySelector("output"),
      label = fig.querySelector(".animlib-strip-label"), loaded = false;
  function preload() {
    if (loaded) return;
    loaded = true;
    frames.forEach(function (src) { new Image().src = src; });
  }
  input.addEventListener("pointerdown", preload);
  input.addEventListener("focus", preload);
  input.addEventListener("input", function () {
    var i = Number(input.value);
    img.src = frames[i];
    out.textContent = readouts[i];
    label.innerHTML = labels[i];
  });
});
"""


def optimise_png(data: bytes, *, colors: int = 256) -> bytes:
    """A PNG palettised to at most ``colors`` colours and optimised (smaller, same look).

    Parameters
    ----------
    data : bytes
        A PNG file (RGB or RGBA).
    colors : int, keyword-only
        Palette size, 2 … 256.  An image with fewer distinct colours keeps them exactly.

    Returns
    -------
    bytes
        The smaller of the palettised PNG and ``data`` itself.
    """
    from PIL import Image

    if not 2 <= int(colors) <= 256:
        raise ValueError(f"colors: expected 2 … 256, got {colors!r}")
    img = Image.open(io.BytesIO(data))
    img = img.convert("RGBA" if "A" in img.getbands() else "RGB")
    if img.mode == "RGBA" and img.getextrema()[3][0] == 255:
        img = img.convert("RGB")           # opaque: no alpha channel to keep
    method = Image.Quantize.FASTOCTREE if img.mode == "RGBA" else Image.Quantize.MEDIANCUT
    pal = img.quantize(colors=int(colors), method=method, dither=Image.Dither.NONE)
    buf = io.BytesIO()
    pal.save(buf, format="PNG", optimize=True)
    out = buf.getvalue()
    return out if len(out) < len(data) else data


def write_asset(folder: Path, data: bytes, suffix: str = ".png") -> str:
    """Write ``data`` once as ``folder/<sha256[:16]><suffix>``; return the file name.

    A file of that name already there is the same bytes (the name is their
    hash), so it is not written again: pages share their assets.
    """
    name = hashlib.sha256(data).hexdigest()[:16] + suffix
    target = Path(folder) / name
    if not (target.is_file() and target.stat().st_size == len(data)):
        write_bytes(target, data)
    return name


def _bundle(output) -> dict | None:
    if output.get("output_type") not in ("display_data", "execute_result"):
        return None
    b = output.get("data", {}).get(STRIP_MIME)
    if isinstance(b, str):
        b = json.loads(b)
    return b


def strip_frames(nb, *, scenes: bool = False) -> list[str]:
    """The base64 frames of every strip a notebook's outputs carry (in order, repeats kept).

    ``scenes=True``: skip the strips of outputs that also carry a scene (the page
    shows the scene).
    """
    frames = []
    for cell in nb.cells:
        for o in cell.get("outputs", []) if cell.cell_type == "code" else []:
            b = _bundle(o)
            if b is not None and not (scenes and SCENE_MIME in o.get("data", {})):
                frames += list(b["frames"])
    return frames


def _png_size(data: bytes) -> tuple[int, int]:
    if data[:8] != b"\x89PNG\r\n\x1a\n" or data[12:16] != b"IHDR":
        return 0, 0
    return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")


def strip_figure(bundle: dict, files: list[str], size: tuple[int, int] = (0, 0)) -> str:
    """The HTML of a published strip.

    Parameters
    ----------
    bundle : dict
        The :data:`STRIP_MIME` bundle (``labels``, ``slider``, ``alt``).
    files : list of str
        The frames' paths relative to the page (``assets/….png``), one per frame.
    size : (int, int)
        Width and height of the frames in pixels (``(0, 0)``: not stated).

    Returns
    -------
    str
        ``<figure class="animlib-strip">`` with the initial frame, a range input, its
        readout and the label; :data:`SITE_JS` makes it move.

    Raises
    ------
    ValueError
        The bundle's lists do not match (frames, labels, values, readouts) or its
        index is outside them.
    """
    slider = bundle.get("slider") or {}
    labels = [str(x) for x in bundle.get("labels", [])]
    values = list(slider.get("values", []))
    readouts = [str(x) for x in slider.get("readouts") or [f"{v:g}" for v in values]]
    n = len(files)
    if n == 0 or not (len(labels) == len(values) == len(readouts) == n):
        raise ValueError(f"bundle: {n} frames, {len(labels)} labels, {len(values)} values and "
                         f"{len(readouts)} readouts: expected as many of each, at least one")
    index = slider.get("index", 0)
    if not isinstance(index, int) or not 0 <= index < n:
        raise ValueError(f"bundle: slider index {index!r} is outside 0 … {n - 1}")

    def attr(x) -> str:
        return html.escape(json.dumps(x, ensure_ascii=False), quote=True)

    name = html.escape(str(slider.get("name", "")))
    wh = f' width="{size[0]}" height="{size[1]}"' if size[0] and size[1] else ""
    return (
        f'<figure class="animlib-strip" data-frames="{attr(files)}" '
        f'data-labels="{attr(labels)}" data-readouts="{attr(readouts)}">'
        f'<img src="{html.escape(files[index])}" alt="{html.escape(str(bundle.get("alt", "")))}"'
        f'{wh}><figcaption><label>{name} <input type="range" min="0" max="{n - 1}" step="1" '
        f'value="{index}" aria-label="{name}"></label> <output>{html.escape(readouts[index])}'
        f'</output><div class="animlib-strip-label">{labels[index]}</div></figcaption></figure>')


def scene_renderer():
    """``render_scene(bundle, assets) -> str`` of :mod:`animlib.lessons.site_scenes`, or None."""
    try:
        from animlib.lessons.site_scenes import render_scene
    except ImportError:
        return None
    return render_scene


def publish_outputs(nb, assets: Path, frame_files: dict[str, str], *, render_scene=None) -> int:
    """Turn a notebook's strip and scene outputs into HTML outputs (in place).

    Parameters
    ----------
    nb : nbformat.NotebookNode
        An executed lesson (widgets already static).
    assets : Path
        ``site/assets`` (the scenes' renderer writes its files there).
    frame_files : dict of str to str
        Each base64 frame -> its asset's file name (:func:`write_asset`).
    render_scene : callable, optional
        ``render_scene(bundle, assets) -> str`` for :data:`SCENE_MIME` bundles;
        ``None``: scenes fall back to their strip, else their PNG.

    Returns
    -------
    int
        How many strips the notebook publishes.
    """
    import nbformat

    count = 0
    for cell in nb.cells:
        if cell.cell_type != "code":
            continue
        outs = []
        for o in cell.outputs:
            data = o.get("data", {}) if o.get("output_type") in ("display_data",
                                                                 "execute_result") else {}
            if STRIP_MIME not in data and SCENE_MIME not in data:
                outs.append(o)
                continue
            plain = data.get("text/plain", "")
            fragment = None
            if SCENE_MIME in data and render_scene is not None:
                scene = data[SCENE_MIME]
                fragment = render_scene(json.loads(scene) if isinstance(scene, str) else scene,
                                        assets)
            elif STRIP_MIME in data:
                b = _bundle(o)
                files = [f"assets/{frame_files[f]}" for f in b["frames"]]
                first = base64.b64decode(b["frames"][0])
                fragment = strip_figure(b, files, _png_size(first))
                count += 1
            if fragment is None:   # a scene and nothing to show it with: its picture
                kept = {k: v for k, v in data.items() if k not in (SCENE_MIME, STRIP_MIME)}
                outs.append(nbformat.v4.new_output("display_data", data=kept))
            else:
                outs.append(nbformat.v4.new_output(
                    "display_data", data={"text/html": fragment, "text/plain": plain}))
        cell.outputs = outs
    return count
