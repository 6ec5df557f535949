"""Real-browser check of the capstone (lesson 14): the Fox plays live in JupyterLab.

JupyterLab serves a temporary copy of the lesson with the environment of a person's
JupyterLab (none of the flags that force pictures), so the live view is the interactive
trame view. Debian's chromium, driven by playwright (the harness of tests/test_browser.py),
runs every cell, presses *play*, lets the Fox walk for a few seconds, moves the speed
slider while it plays, and checks:

- the picture changes while it plays, and again after the slider moved;
- the kernel's frame-rate label (frames stepped, drawn and pushed per second, measured by
  the view itself over the last second) reports at least ``MIN_FPS``;
- the browser received most of those pictures (counted in the trame iframe: each streamed
  frame replaces the image element's ``src``): at least ``MIN_RECEIVED_SHARE`` of the
  kernel's rate.

The goal is 30 frames a second (``TARGET_FPS``). On the 2-core test machine, shared by the
browser, JupyterLab, the kernel and other work, the view measured 29.7 frames/s walking and
27.8 running (the browser received 29.0 and 26.4 pictures/s) at a load average of 3.7, and
6.7–14 frames/s (60–100 % received) at a load average of 11–18, while this was written: the
software renderer's picture (45–60 ms at 0.75 of 480 × 320 pixels under that load) dominates;
the pipeline itself takes 2–3 ms. The floor below holds the worst measured, not the goal;
the loop must also keep to its pace (never much above the target). The figures of every
run, with the load average, are written to ``tests/artifacts/browser/capstone-fps.json``
next to the screenshots.
"""
from __future__ import annotations

import json
import os
import re
import shutil
import time
from pathlib import Path

import pytest

from jupyterlab_harness import chromium, jupyterlab, require_browser
from test_browser import _changed_fraction, _errors, _image, _run_all

pytestmark = [pytest.mark.browser, pytest.mark.notebooks]

REPO = Path(__file__).resolve().parents[1]
LESSON = REPO / "notebooks" / "14_capstone_fox.ipynb"
ARTIFACTS = REPO / "tests" / "artifacts" / "browser"
#: the frame rate the live view aims at
TARGET_FPS = 30.0
#: the kernel-side frame rate it must reach here (frames stepped, drawn and pushed): see above
MIN_FPS = 5.0
#: the share of the kernel's pictures the browser must receive (trame drops what it cannot send)
MIN_RECEIVED_SHARE = 0.4
PLAY_SECONDS = 4.0

# counts the images the trame view shows (each streamed frame gets a new blob URL)
COUNT_FRAMES = """(ms) => new Promise((done) => {
  const seen = new Map(); let changes = 0; const t0 = performance.now();
  function tick() {
    for (const im of document.querySelectorAll('img')) {
      const src = im.currentSrc || im.src;
      if (seen.has(im) && seen.get(im) !== src) changes += 1;
      seen.set(im, src);
    }
    if (performance.now() - t0 < ms) requestAnimationFrame(tick);
    else done(changes * 1000 / (performance.now() - t0));
  }
  tick();
})"""


def _live_env() -> dict:
    return {k: v for k, v in os.environ.items()
            if k not in ("PYVISTA_OFF_SCREEN", "CI", "ANIMLIB_HEADLESS", "ANIMLIB_VIEW_BACKEND",
                         "PYVISTA_JUPYTER_BACKEND", "MPLBACKEND", "ANIMLIB_SITE")}


@pytest.fixture(scope="module")
def live_lab(tmp_path_factory):
    require_browser()
    pytest.importorskip("trame_vtk")
    tmp = tmp_path_factory.mktemp("capstone-lab")
    root = tmp / "notebooks"
    root.mkdir()
    shutil.copy(LESSON, root / LESSON.name)
    with jupyterlab(root, tmp, _live_env()) as (base, token):
        yield base, token, tmp


@pytest.fixture(scope="module")
def browser(live_lab, tmp_path_factory):
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        context = chromium(p, tmp_path_factory.mktemp("chromium-profile"))
        try:
            yield context
        finally:
            context.close()


def _scene_share(img) -> float:
    """The share of the view's lower two thirds (below trame's menu) that is not white."""
    low = img[img.shape[0] // 3:]
    return float((low.min(axis=-1) < 200).mean())


def _first_picture(page, frame_el, timeout: float = 45.0) -> bytes:
    """A screenshot of the trame view once its first streamed picture shows."""
    deadline = time.monotonic() + timeout
    shot = frame_el.screenshot()
    while _scene_share(_image(shot)) < 0.05 and time.monotonic() < deadline:
        page.wait_for_timeout(500)
        shot = frame_el.screenshot()
    return shot


def _fps(label: str) -> float:
    m = re.search(r"([\d.]+)\s*frames/s", label)
    assert m, f"the frame-rate label says {label!r}"
    return float(m.group(1))


def test_the_fox_plays_live_at_the_measured_frame_rate(live_lab, browser):
    base, token, tmp = live_lab
    page = browser.new_page()
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    figures: dict = {}
    try:
        _run_all(page, LESSON.name, base, token, timeout=300)
        assert not _errors(page), _errors(page)
        texts = " ".join(page.locator(".jp-OutputArea-output").all_text_contents())
        backend = re.search(r"live view: (\w+)", texts)
        assert backend and backend.group(1) == "trame", (backend, texts[-1500:])
        play = page.locator(".animlib-play").first
        play.scroll_into_view_if_needed()
        cell = play.locator("xpath=ancestor::div[contains(concat(' ', normalize-space(@class),"
                            " ' '), ' jp-CodeCell ')][1]")
        frame_el = cell.locator("iframe").first
        frame_el.wait_for(timeout=60_000)
        frame_el.scroll_into_view_if_needed()
        still = _first_picture(page, frame_el)
        play.click()
        page.wait_for_timeout(1000 * PLAY_SECONDS)
        inner = frame_el.element_handle().content_frame()
        figures["received_fps_walk"] = inner.evaluate(COUNT_FRAMES, 2000)
        figures["label_walk"] = cell.locator(".animlib-fps").first.inner_text()
        fps_walk = _fps(figures["label_walk"])
        walking = frame_el.screenshot()
        handle = cell.locator(".animlib-speed .noUi-handle, .animlib-speed input[type=range]")
        handle.first.focus()
        for _ in range(15):                                  # towards the run
            handle.first.press("ArrowRight")
            page.wait_for_timeout(60)
        page.wait_for_timeout(3000)
        figures["received_fps_run"] = inner.evaluate(COUNT_FRAMES, 2000)
        figures["label_run"] = cell.locator(".animlib-fps").first.inner_text()
        fps_run = _fps(figures["label_run"])
        running = frame_el.screenshot()
        caption = cell.locator(".animlib-pipeline").first.inner_text()
        play.click()                                         # pause
        page.wait_for_timeout(1500)
        paused_label = cell.locator(".animlib-fps").first.inner_text()
        for name, shot in (("still", still), ("walking", walking), ("running", running)):
            (ARTIFACTS / f"capstone-live-{name}.png").write_bytes(shot)
        assert not _errors(page), _errors(page)
    finally:
        page.close()
    figures.update(kernel_fps_walk=fps_walk, kernel_fps_run=fps_run, caption=caption,
                   paused_label=paused_label, target_fps=TARGET_FPS,
                   load_average=os.getloadavg())
    (ARTIFACTS / "capstone-fps.json").write_text(json.dumps(figures, indent=1))
    a, b, c = _image(still), _image(walking), _image(running)
    assert _scene_share(a) > 0.05, "the live view shows no picture before it plays"
    assert _changed_fraction(a, b) > 0.01, "playing did not change the picture"
    assert _changed_fraction(b, c) > 0.01, "the picture did not change after the slider moved"
    assert "ERR|" not in (tmp / "jupyterlab.log").read_text()      # no VTK errors
    assert min(fps_walk, fps_run) >= MIN_FPS, figures
    assert max(fps_walk, fps_run) <= 1.2 * TARGET_FPS, figures        # the loop keeps its pace
    assert figures["received_fps_walk"] >= MIN_RECEIVED_SHARE * fps_walk, figures
    assert figures["received_fps_run"] >= MIN_RECEIVED_SHARE * fps_run, figures
    assert "frames/s" not in paused_label                # paused: the loop has stopped
