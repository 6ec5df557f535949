"""The published site as a reader sees it: opened from disk in Chromium with no network.

A small site is built with :func:`animlib.lessons.site.build_site` (every page written, three
lessons executed: 01 with the rotation explorer's scene, 04 with the TCB sliders' strips,
12 with the elbow's scene; each has formulas and checker cards), then every page is opened
from ``file://`` in Debian's chromium driven by ``playwright`` (as in ``test_browser.py``).
Every request that is not a ``file://`` is aborted and recorded; none may happen. A reader
must find that

- the index links every lesson;
- formulas are typeset (MathML, no ``$`` or ``\\command`` source left in the prose);
- moving a published slider (a range input) changes the picture and its label, both for a
  strip of frames and for a 3D scene;
- dragging on a 3D scene turns it (its canvas's pixels change);
- the checker cards are visible;
- no request leaves the site's folder and the console shows no error.

Screenshots go to ``tests/artifacts/site/`` for a person to look at. To read the whole site
that ``bash dev site`` built instead of the small one, set ``ANIMLIB_READER_SITE=site``.
"""
from __future__ import annotations

import io
import json
import os
import re
import shutil
from pathlib import Path
from types import SimpleNamespace
from urllib.parse import unquote, urlsplit

import nbformat
import numpy as np
import pytest

from jupyterlab_harness import chromium, require_browser

pytestmark = [pytest.mark.browser, pytest.mark.notebooks]

REPO = Path(__file__).resolve().parents[1]
NOTEBOOKS = REPO / "notebooks"
ARTIFACTS = REPO / "tests" / "artifacts" / "site"
LESSONS = ["01_rotations_quaternions.ipynb", "04_catmull_rom_kochanek_bartels.ipynb",
           "12_rigid_lbs_skinning.ipynb"]
CHANGED_FRACTION = 0.002        # of a picture's pixels, for "the picture changed"
FORMULA = re.compile(r"\$\$.+?\$\$|(?<![\\$])\$(?!\$)[^$\n]+?(?<!\\)\$", re.DOTALL)
LATEX = re.compile(r"\\[A-Za-z]{2,}|\$")


def _page(nb_name: str) -> str:
    return "index.html" if nb_name.startswith("00_") else nb_name.replace(".ipynb", ".html")


def _image(png: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(np.int16)


def _changed(a: bytes, b: bytes) -> float:
    """Fraction of pixels that differ between two screenshots (1.0 if the sizes differ)."""
    x, y = _image(a), _image(b)
    if x.shape != y.shape:
        return 1.0
    return float((np.abs(x - y).max(axis=-1) > 24).mean())


def _formulas(nb_name: str, folder: Path = NOTEBOOKS) -> int:
    """Formulas in the lesson's prose (``$…$``, ``$$…$$``; code spans and fences left out)."""
    nb = nbformat.read(folder / nb_name, as_version=4)
    text = "\n".join(c.source for c in nb.cells if c.cell_type == "markdown")
    text = re.sub(r"```.*?```|`[^`\n]*`", "", text, flags=re.DOTALL)
    return len(FORMULA.findall(text))


def _checks(nb_name: str, folder: Path = NOTEBOOKS) -> int:
    nb = nbformat.read(folder / nb_name, as_version=4)
    return sum(c.source.count("check.expect(") for c in nb.cells if c.cell_type == "code")


def test_the_reference_counts_work():
    """The counts this test compares the pages with find what they must."""
    assert len(FORMULA.findall(r"a $x$ b $$\frac12$$ c \$5 and $y_1$")) == 3
    assert LATEX.search(r"the \tfrac12 left") and LATEX.search("cost $5")
    assert not LATEX.search("plain prose, 3 × 4 = 12")
    for name in LESSONS:
        assert _formulas(name) >= 5 and _checks(name) >= 3, name


# --------------------------------------------------------------------------- fixtures


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """A site with every page, three lessons executed: ``.folder``, and ``.src`` its lessons."""
    require_browser()
    from animlib.lessons.site import build_site

    built = os.environ.get("ANIMLIB_READER_SITE")
    if built:  # a site `bash dev site` built (every lesson executed): read that one instead
        folder = Path(built).resolve()
        assert (folder / "index.html").is_file(), f"ANIMLIB_READER_SITE={built}: no index.html"
        return SimpleNamespace(folder=folder, src=NOTEBOOKS)
    tmp = tmp_path_factory.mktemp("reader")
    src = tmp / "notebooks"        # a snapshot: the lessons as they are when the test starts
    shutil.copytree(NOTEBOOKS, src, ignore=shutil.ignore_patterns(".ipynb_checkpoints"))
    report = build_site(src, tmp / "site", execute=LESSONS)
    assert sorted(report.executed) == sorted(LESSONS)
    return SimpleNamespace(folder=(tmp / "site").resolve(), src=src)


class Reader:
    """One chromium context; every page opened once; requests and console errors recorded."""

    def __init__(self, context, site: Path):
        self.context, self.site = context, site
        self.requests: list[str] = []       # every URL asked for
        self.blocked: list[str] = []        # those that would leave the folder (aborted)
        self.errors: list[str] = []         # console errors and uncaught exceptions
        self.pages: dict[str, object] = {}
        context.route("**/*", self._route)

    def _route(self, route):
        url = route.request.url
        if url.startswith("file://"):
            route.continue_()
        else:
            self.blocked.append(url)
            route.abort()

    def open(self, name: str):
        """The page ``name`` of the site, loaded, its scenes started (opened once)."""
        if name not in self.pages:
            page = self.context.new_page()
            page.on("request", lambda r: self.requests.append(r.url))
            page.on("console", lambda m, n=name: self.errors.append(f"{n}: {m.text}")
                    if m.type == "error" else None)
            page.on("pageerror", lambda e, n=name: self.errors.append(f"{n}: {e}"))
            page.goto((self.site / name).as_uri(), wait_until="load")
            scenes = page.locator("figure.animlib-scene")
            for k in range(scenes.count()):
                page.wait_for_function("f => f.hasAttribute('data-scene-ready')",
                                       arg=scenes.nth(k).element_handle(), timeout=30_000)
            self.pages[name] = page
        return self.pages[name]


@pytest.fixture(scope="module")
def reader(site, tmp_path_factory):
    from playwright.sync_api import sync_playwright

    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    with sync_playwright() as p:
        context = chromium(p, tmp_path_factory.mktemp("chromium-profile"))
        try:
            yield Reader(context, site.folder)
        finally:
            context.close()


# --------------------------------------------------------------------------- the reader


def test_index_links_every_lesson(site, reader):
    page = reader.open("index.html")
    page.screenshot(path=str(ARTIFACTS / "index.png"), full_page=True)
    hrefs = page.evaluate("() => [...document.querySelectorAll('a[href]')]"
                          ".map(a => a.getAttribute('href'))")
    linked = {unquote(urlsplit(h).path) for h in hrefs if not urlsplit(h).scheme}
    lessons = [_page(p.name) for p in sorted(site.src.glob("[0-9][0-9]_*.ipynb"))
               if not p.name.startswith("00_")]
    assert len(lessons) >= 13
    missing = [p for p in lessons if p not in linked]
    assert not missing, f"the index links no {missing}"
    assert all((site.folder / p).is_file() for p in lessons)


@pytest.mark.parametrize("nb_name", LESSONS)
def test_formulas_are_typeset(site, reader, nb_name):
    page = reader.open(_page(nb_name))
    prose = page.evaluate("""() => [...document.querySelectorAll('.jp-MarkdownCell')].map(c => {
        const copy = c.cloneNode(true);
        copy.querySelectorAll('code, pre, math, script, style').forEach(e => e.remove());
        return copy.textContent; })""")
    assert prose, "no markdown cell on the page"
    left = [" ".join(text[max(0, m.start() - 50):m.end() + 30].split())
            for text in prose for m in LATEX.finditer(text)]
    shown = list(dict.fromkeys(left))[:3]
    assert not left, f"{nb_name}: LaTeX source left in the prose ({len(left)} places): " + \
        " | ".join(shown)
    maths = page.locator(".jp-MarkdownCell math")
    expected = _formulas(nb_name, site.src)
    assert maths.count() >= expected, f"{maths.count()} MathML formulas, {expected} in the lesson"
    first = maths.first
    first.scroll_into_view_if_needed()
    box = first.bounding_box()
    assert box and box["width"] > 4 and box["height"] > 4    # laid out, not hidden
    cell = page.locator(".jp-MarkdownCell", has=page.locator("math")).first
    cell.screenshot(path=str(ARTIFACTS / f"{Path(nb_name).stem}-formulas.png"))


def _move(page, fig, kind: str) -> tuple[int, int]:
    """Move a figure's range input to the position farthest from where it is."""
    rng = fig.locator("input[type=range]")
    lo, hi, now = (int(rng.get_attribute(a)) for a in ("min", "max", "value"))
    target = lo if now - lo > hi - now else hi
    assert target != now, f"a {kind} slider with one position"
    rng.fill(str(target))
    return now, target


def test_strip_slider_changes_picture_and_label(reader):
    name = _page("04_catmull_rom_kochanek_bartels.ipynb")
    page = reader.open(name)
    strips = page.locator("figure.animlib-strip")
    assert strips.count() >= 1, f"{name}: no published slider strip"
    fig = strips.first
    fig.scroll_into_view_if_needed()
    img = fig.locator("img")
    page.wait_for_function("i => i.complete && i.naturalWidth > 0", arg=img.element_handle())
    before, text0 = img.screenshot(), fig.inner_text()
    src0 = img.get_attribute("src")
    _, target = _move(page, fig, "strip")
    page.wait_for_function("([i, s]) => i.getAttribute('src') !== s && i.complete "
                           "&& i.naturalWidth > 0", arg=[img.element_handle(), src0])
    after, text1 = img.screenshot(), fig.inner_text()
    (ARTIFACTS / "strip-before.png").write_bytes(before)
    (ARTIFACTS / "strip-after.png").write_bytes(after)
    assert _changed(before, after) > CHANGED_FRACTION, "the picture did not change"
    assert text1 != text0, f"the label and readout stayed {text0!r}"


def _scene(page, name: str, *, slider: bool):
    figs = page.locator("figure.animlib-scene")
    for k in range(figs.count()):
        fig = figs.nth(k)
        if not slider or fig.locator("input[type=range]").count():
            fig.scroll_into_view_if_needed()
            assert fig.locator("canvas").count() >= 1, f"{name}: the scene has no canvas"
            return fig
    pytest.fail(f"{name}: no published 3D scene{' with a slider' if slider else ''}")


def test_scene_slider_changes_scene_and_label(reader):
    name = _page("01_rotations_quaternions.ipynb")
    page = reader.open(name)
    fig = _scene(page, name, slider=True)
    view = fig.locator(".animlib-scene-view")
    label = fig.locator(".animlib-scene-label")
    before, text0 = view.screenshot(), label.inner_text()
    readout0 = fig.locator("output").inner_text()
    _, target = _move(page, fig, "scene")
    page.wait_for_function("([f, i]) => f.getAttribute('data-scene-ready') === i",
                           arg=[fig.element_handle(), str(target)], timeout=30_000)
    page.wait_for_timeout(200)
    after = view.screenshot()
    (ARTIFACTS / "scene-slider-before.png").write_bytes(before)
    (ARTIFACTS / "scene-slider-after.png").write_bytes(after)
    assert _changed(before, after) > CHANGED_FRACTION, "the scene did not change"
    assert label.inner_text() != text0, f"the label stayed {text0!r}"
    assert fig.locator("output").inner_text() != readout0
    assert fig.locator("canvas").count() == 1, "the previous scene's canvas was not dropped"


@pytest.mark.parametrize("nb_name", ["01_rotations_quaternions.ipynb",
                                     "12_rigid_lbs_skinning.ipynb"])
def test_dragging_turns_a_scene(reader, nb_name):
    name = _page(nb_name)
    page = reader.open(name)
    fig = _scene(page, name, slider=False)
    view = fig.locator(".animlib-scene-view")
    before = view.screenshot()
    assert _image(before).std() > 5, "the scene is blank"
    box = view.bounding_box()
    x, y = box["x"] + box["width"] * 0.4, box["y"] + box["height"] * 0.5
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(x + box["width"] * 0.25, y + box["height"] * 0.15, steps=10)
    page.mouse.up()
    page.wait_for_timeout(300)
    after = view.screenshot()
    stem = Path(nb_name).stem
    (ARTIFACTS / f"{stem}-scene-before-drag.png").write_bytes(before)
    (ARTIFACTS / f"{stem}-scene-after-drag.png").write_bytes(after)
    assert _changed(before, after) > CHANGED_FRACTION, "dragging did not turn the scene"


@pytest.mark.parametrize("nb_name", LESSONS)
def test_checker_cards_are_visible(site, reader, nb_name):
    page = reader.open(_page(nb_name))
    cards = page.locator(".animlib-check")
    expected = _checks(nb_name, site.src)
    assert cards.count() >= expected, f"{cards.count()} checker cards, {expected} checks"
    for k in range(cards.count()):
        card = cards.nth(k)
        card.scroll_into_view_if_needed()
        assert card.is_visible(), f"card {k} is hidden"
        box = card.bounding_box()
        assert box["width"] > 100 and box["height"] > 20, f"card {k} is {box}"
        assert card.get_attribute("data-status") == "passed"
    cards.first.screenshot(path=str(ARTIFACTS / f"{Path(nb_name).stem}-card.png"))


def test_nothing_leaves_the_folder_and_no_console_error(site, reader):
    for page in sorted(p.name for p in site.folder.glob("*.html")):
        reader.open(page)
    assert len(reader.pages) >= 14
    assert not reader.blocked, f"requests that left the site: {reader.blocked[:10]}"
    outside = []
    for url in reader.requests:
        parts = urlsplit(url)
        if parts.scheme in ("data", "blob"):
            continue
        path = Path(unquote(parts.path)).resolve()
        if parts.scheme != "file" or not path.is_relative_to(site.folder):
            outside.append(url)
    assert not outside, f"requests outside {site.folder}: {outside[:10]}"
    assert any(u.endswith(".js") and "/assets/" in u for u in reader.requests)
    assert not reader.errors, "console errors:\n" + "\n".join(reader.errors[:20])
    sizes = {p.name: p.stat().st_size for p in site.folder.rglob("*") if p.is_file()}
    (ARTIFACTS / "sizes.json").write_text(json.dumps(
        {"site_bytes": sum(sizes.values()), "files": len(sizes)}, indent=1))
