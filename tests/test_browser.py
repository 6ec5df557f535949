"""Real-browser check: in JupyterLab, moving a lesson's slider changes its figure.

JupyterLab is served on 127.0.0.1 (a free port, a random token) from a temporary copy
of ``notebooks/`` (so autosave never writes outputs into the repository), and Debian's
``/usr/bin/chromium`` is driven headless by the ``playwright`` package (never
``playwright install``). For every lesson whose code makes a slider (``interact``,
``*Slider``, ``widgets.``, an ``animlib.viz`` ``*_explorer(`` or ``*_player(``): open
``/lab/tree/<nb>?reset``, *Run -> Run All Cells*, wait until the kernel is idle, check
that no cell raised, then for each slider (up to ``MAX_SLIDERS`` per lesson) press arrow
keys on its handle and compare screenshots of its cell's output (sliders masked): the
figure must change, and stay a figure (not a frame of noise). Screenshots (before,
after, difference) are saved under ``tests/artifacts/browser/`` for a person to look at.

A tiny demo notebook written here checks the harness itself both ways: a slider that
redraws its figure is seen as changed, a slider whose figure ignores it is not.
"""
from __future__ import annotations

import re
import shutil
import time
import urllib.request
from pathlib import Path

import nbformat
import numpy as np
import pytest

from animlib.lessons.site import kernel_env
from jupyterlab_harness import chromium, jupyterlab, require_browser

pytestmark = pytest.mark.browser

REPO = Path(__file__).resolve().parents[1]
NOTEBOOKS = REPO / "notebooks"
ARTIFACTS = REPO / "tests" / "artifacts" / "browser"
# interact, FloatSlider..., ipywidgets used directly, or animlib.viz's slider explorers
SLIDER_CODE = re.compile(r"\binteract(?:ive)?\b|\w*Slider\w*\b|\bwidgets\.|_(?:explorer|player)\(")
MAX_SLIDERS = 2  # per lesson: each costs a few seconds of kernel rendering
CHANGED_FRACTION = 0.002  # of the output area's pixels


def lessons_with_sliders(folder: Path) -> list[Path]:
    """Notebooks of ``folder`` whose code cells make a widget slider."""
    found = []
    for path in sorted(folder.glob("*.ipynb")):
        nb = nbformat.read(path, as_version=4)
        code = "\n".join(c.source for c in nb.cells if c.cell_type == "code")
        if SLIDER_CODE.search(code):
            found.append(path)
    return found


DEMO = [
    "import numpy as np\nimport matplotlib.pyplot as plt\nimport ipywidgets as widgets",
    "@widgets.interact(a=widgets.FloatSlider(min=0, max=3, value=1, step=0.1,"
    " description='amplitude'))\n"
    "def wave(a):\n    x = np.linspace(0, 6, 100)\n    plt.figure(figsize=(4, 2.5))\n"
    "    plt.plot(x, a * np.sin(x))\n    plt.ylim(-3, 3)\n    plt.show()",
    "@widgets.interact(b=widgets.IntSlider(min=0, max=10, value=3, description='ignored'))\n"
    "def still(b):\n    plt.figure(figsize=(4, 2.5))\n    plt.plot([0, 1], [0, 1])\n"
    "    plt.show()",
]


def _write_demo(folder: Path) -> Path:
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_markdown_cell("# Harness demo")]
                                  + [nbformat.v4.new_code_cell(c) for c in DEMO])
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    path = folder / "zz_browser_demo.ipynb"
    nbformat.write(nb, path)
    return path


def test_slider_lessons_are_discovered(tmp_path):
    demo = _write_demo(tmp_path)
    plain = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("x = 1  # no widget")])
    nbformat.write(plain, tmp_path / "01_plain.ipynb")
    assert lessons_with_sliders(tmp_path) == [demo]


def test_noise_is_told_from_a_figure():
    rng = np.random.default_rng(0)
    figure = np.full((120, 160, 3), 255, np.int16)
    figure[40:80, 30:130] = (40, 90, 200)  # a flat-coloured shape on white
    noise = rng.integers(0, 256, figure.shape).astype(np.int16)
    assert _snow(figure) < 3 < 30 < _snow(noise)
    assert _changed_fraction(figure, figure) == 0.0
    assert _changed_fraction(figure, noise) > 0.9


# --------------------------------------------------------------------------- the harness


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    """JupyterLab serving a copy of the lessons plus the demo; yields (base_url, token, root)."""
    require_browser()
    tmp = tmp_path_factory.mktemp("lab")
    root = tmp / "notebooks"
    if NOTEBOOKS.is_dir():
        shutil.copytree(NOTEBOOKS, root, ignore=shutil.ignore_patterns(".ipynb_checkpoints"))
    else:
        root.mkdir()
    _write_demo(root)
    with jupyterlab(root, tmp, kernel_env()) as (base, token):
        yield base, token, root


@pytest.fixture(scope="module")
def browser(lab, tmp_path_factory):
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        context = chromium(p, tmp_path_factory.mktemp("chromium-profile"))
        try:
            yield context
        finally:
            context.close()


def _shutdown_sessions(base: str, token: str) -> None:
    """Stop every kernel the lessons started (so idle kernels do not pile up)."""
    import json

    def call(method, path):
        req = urllib.request.Request(f"{base}{path}", method=method,
                                     headers={"Authorization": f"token {token}"})
        with urllib.request.urlopen(req, timeout=10) as r:
            return r.read()

    for session in json.loads(call("GET", "/api/sessions")):
        call("DELETE", f"/api/sessions/{session['id']}")


def _prompts(page) -> list[str]:
    return page.evaluate("() => [...document.querySelectorAll('.jp-CodeCell .jp-InputPrompt')]"
                         ".map(e => e.textContent.trim())")


def _wait_idle(page, timeout: float) -> None:
    """Until no cell is queued or running and the kernel says idle."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        busy = any("*" in p for p in _prompts(page))
        idle = page.locator(".jp-Notebook-ExecutionIndicator[data-status='idle']").count() > 0
        if idle and not busy:
            return
        page.wait_for_timeout(300)
    raise AssertionError(f"kernel still busy after {timeout:.0f} s; prompts {_prompts(page)}")


def _started(page) -> bool:
    """Some code cell has run or is queued, or the kernel is busy. (JupyterLab renders only the
    cells near the viewport: a lesson that opens with long prose may show no code cell at all.)"""
    if any(p != "[ ]:" for p in _prompts(page)):
        return True
    return page.locator(".jp-Notebook-ExecutionIndicator[data-status='busy']").count() > 0


def _run_all(page, name: str, base: str, token: str, timeout: float = 120) -> None:
    """Open ``name`` in JupyterLab, *Run -> Run All Cells*, and wait until the kernel is idle."""
    from playwright.sync_api import TimeoutError as PlaywrightTimeout

    page.goto(f"{base}/lab/tree/{name}?reset&token={token}")
    page.wait_for_selector(".jp-Notebook .jp-Cell", timeout=60_000)
    page.wait_for_selector(".jp-Notebook-ExecutionIndicator[data-status='idle']",
                           timeout=60_000)  # the kernel has started
    # On a busy machine the first click can land before the notebook panel has the focus or the
    # kernel's connection is up (the menu item is then disabled): focus the notebook, retry, and
    # give the kernel longer each time.
    def take_kernel() -> bool:
        """JupyterLab asks for a kernel when it cannot tell (or when Run All meets a kernel
        that is not connected yet): take its proposal and wait for that kernel to be idle.
        Pressing Escape there would leave the notebook without a kernel."""
        select = page.locator(".jp-Dialog button", has_text=re.compile(r"^Select$"))
        if not select.count():
            return False
        select.first.click()
        try:
            page.wait_for_selector(".jp-Notebook-ExecutionIndicator[data-status='idle']",
                                   timeout=60_000)
        except PlaywrightTimeout:
            pass
        return True

    for attempt in range(5):
        page.wait_for_timeout(1000 + 1000 * attempt)
        take_kernel()
        try:
            # the notebook's own tab: activates its panel (nothing inside the notebook is hit)
            page.locator(".lm-DockPanel-tabBar .lm-TabBar-tab",
                         has_text=name.rsplit("/", 1)[-1]).first.click(timeout=5000)
            page.locator(".lm-MenuBar-itemLabel", has_text=re.compile(r"^Run$")).first.click(
                timeout=5000)
            page.locator(".lm-Menu-itemLabel", has_text=re.compile(r"^Run All Cells$")).first.click(
                timeout=5000)
        except PlaywrightTimeout:
            page.keyboard.press("Escape")
            continue
        deadline = time.monotonic() + 20 + 15 * attempt
        while time.monotonic() < deadline and not _started(page):
            if take_kernel():
                break                   # the kernel came late: Run All again
            page.wait_for_timeout(300)
        if _started(page):
            break
        if not take_kernel():
            page.keyboard.press("Escape")  # close whatever menu is in the way
    else:
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        shot = ARTIFACTS / f"{Path(name).stem}-run-all-did-not-start.png"
        page.screenshot(path=str(shot))
        raise AssertionError(f"{name}: Run -> Run All Cells did not start the cells; "
                             f"prompts {_prompts(page)[:5]}; see {shot}")
    _wait_idle(page, timeout)


def _errors(page) -> list[str]:
    texts = page.evaluate(
        "() => [...document.querySelectorAll("
        "'.jp-OutputArea-output[data-mime-type=\"application/vnd.jupyter.stderr\"]')]"
        ".map(e => e.textContent)")
    return [t for t in texts if "Traceback" in t or re.search(r"^\w+Error\b", t, re.M)]


def _image(png: bytes) -> np.ndarray:
    import io

    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(np.int16)


def _changed_fraction(a: np.ndarray, b: np.ndarray) -> float:
    if a.shape != b.shape:  # the output area was resized: that is a change
        return 1.0
    return float((np.abs(a - b).max(axis=-1) > 16).mean())


def _snow(a: np.ndarray) -> float:
    """Mean jump between horizontal neighbours: a few units for a figure, tens for noise."""
    return float(np.abs(np.diff(a, axis=1)).mean())


def _settled_shot(page, area, masks, timeout: float = 20) -> bytes:
    """Screenshot ``area`` once the kernel is idle and two shots in a row agree."""
    _wait_idle(page, timeout)
    last = None
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        shot = area.screenshot(mask=masks, animations="disabled")
        if shot == last:
            return shot
        last = shot
        page.wait_for_timeout(400)
    return last


def _move_sliders(page, stem: str) -> list[tuple[str, float]]:
    """Move each slider (up to ``MAX_SLIDERS``); return (label, changed fraction) for each.

    The picture compared is the output area of the slider's cell, with every slider,
    label and readout masked, so a moved handle alone does not count as a change.
    """
    sliders = page.locator(".jp-CodeCell .widget-slider")
    results = []
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    for k in range(min(sliders.count(), MAX_SLIDERS)):
        slider = sliders.nth(k)
        cell = slider.locator("xpath=ancestor::div[contains(concat(' ', normalize-space(@class),"
                              " ' '), ' jp-CodeCell ')][1]")
        slider.scroll_into_view_if_needed()
        area = cell.locator(".jp-Cell-outputArea").first
        masks = [cell.locator(".widget-slider, .widget-readout, .widget-label, .jp-OutputPrompt")]
        handle = slider.locator(".noUi-handle, input[type=range]").first
        label = slider.locator(".widget-label").first.text_content() or ""
        label = label.strip() or f"slider {k}"
        value = handle.get_attribute("aria-valuenow")
        at_max = value is not None and value == handle.get_attribute("aria-valuemax")
        before = _settled_shot(page, area, masks)
        handle.focus()
        for _ in range(5):
            handle.press("ArrowLeft" if at_max else "ArrowRight")
            page.wait_for_timeout(120)
        page.wait_for_timeout(500)
        after = _settled_shot(page, area, masks)
        tag = f"{stem}-{k}-{re.sub(r'[^A-Za-z0-9]+', '_', label)[:30]}"
        (ARTIFACTS / f"{tag}-before.png").write_bytes(before)
        (ARTIFACTS / f"{tag}-after.png").write_bytes(after)
        dialog = page.locator(".jp-Dialog")
        assert not dialog.count(), (f"{stem}: after moving slider {label!r} JupyterLab says: "
                                    + " ".join(dialog.first.inner_text().split()))
        moved = handle.get_attribute("aria-valuenow")
        assert moved != value, f"{stem}: slider {label!r} did not move with the keyboard"
        a, b = _image(before), _image(after)
        assert _snow(b) <= 2 * _snow(a) + 1, (
            f"{stem}: after moving slider {label!r} the output is noise, not a figure "
            f"(neighbour jump {_snow(b):.1f} vs {_snow(a):.1f} before; a frame rendered outside "
            f"the kernel's main thread looks like this); see {ARTIFACTS / tag}-after.png")
        if a.shape == b.shape:  # what changed, dark on white, for a person to look at
            from PIL import Image

            diff = 255 - np.clip(np.abs(a - b).max(axis=-1) * 4, 0, 255).astype(np.uint8)
            Image.fromarray(diff).save(ARTIFACTS / f"{tag}-diff.png")
        results.append((label, _changed_fraction(a, b)))
    return results


def test_harness_sees_change_and_no_change(lab, browser):
    base, token, _ = lab
    page = browser.new_page()
    try:
        _run_all(page, "zz_browser_demo.ipynb", base, token, timeout=60)
        assert _errors(page) == []
        changed = dict(_move_sliders(page, "demo"))
    finally:
        page.close()
        _shutdown_sessions(base, token)
    assert changed["amplitude"] > CHANGED_FRACTION, changed
    assert changed["ignored"] < CHANGED_FRACTION / 4, changed  # the masked slider alone: no change


@pytest.mark.parametrize("lesson", lessons_with_sliders(NOTEBOOKS), ids=lambda p: p.name)
def test_moving_a_slider_changes_the_figure(lab, browser, lesson):
    base, token, root = lab
    page = browser.new_page()
    try:
        # 300 s: lesson 09 compresses three motion-capture takes twice over (about a minute of
        # CPU); the others take 20-40 s
        _run_all(page, lesson.name, base, token, timeout=300)
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(ARTIFACTS / f"{lesson.stem}-after-run-all.png"))
        errors = _errors(page)
        assert not errors, f"{lesson.name} raised in JupyterLab:\n" + "\n".join(errors)
        unrun = [i for i, p in enumerate(_prompts(page)) if not re.fullmatch(r"\[\d+\]:", p)]
        log = (root.parent / "jupyterlab.log").read_text(errors="replace").splitlines()
        assert not unrun, (f"{lesson.name}: code cells {unrun} did not run; JupyterLab's log "
                           "ends:\n" + "\n".join(line for line in log[-40:]
                                                  if "without encryption" not in line))
        results = _move_sliders(page, lesson.stem)
    finally:
        page.close()
        _shutdown_sessions(base, token)
    assert results, f"{lesson.name}: no slider (.widget-slider) rendered in JupyterLab"
    still = [(label, f) for label, f in results if f <= CHANGED_FRACTION]
    assert not still, (f"{lesson.name}: moving these sliders did not change their output "
                       f"(changed fraction of pixels): {still}; see {ARTIFACTS}")


# --------------------------------------------------------------------------- skinning views turn

SKINNING_DEMO = [
    "from animlib import viz\nfrom animlib.lessons import models\nprint('backend:', viz.backend())",
    "candy = models.candy_cylinder(2, rings=21, segments=16)\n"
    "view = viz.skinning_comparison(candy, lambda a: models.twist_palette(candy, a),\n"
    "                               methods=('lbs', 'dqs'), value=150.0,\n"
    "                               texture=models.angle_stripes(candy, 8))\n"
    "print('skinning view:', view.backend)\nview",
]


def test_skinning_view_turns_with_the_mouse(tmp_path, browser):
    """In a person's JupyterLab a skinning view of lessons 12–13 is trame: a drag turns it."""
    import os

    require_browser()
    pytest.importorskip("trame_vtk")

    root = tmp_path / "nb"
    root.mkdir()
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(c) for c in SKINNING_DEMO])
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    nbformat.write(nb, root / "skinning_demo.ipynb")
    # the environment of a person's JupyterLab: none of the flags that force pictures
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYVISTA_OFF_SCREEN", "CI", "ANIMLIB_HEADLESS", "ANIMLIB_VIEW_BACKEND",
                        "PYVISTA_JUPYTER_BACKEND", "MPLBACKEND")}
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    # the module's browser (one Playwright per thread), on a JupyterLab of its own
    with jupyterlab(root, tmp_path, env) as (base, token):
        page = browser.new_page()
        try:
            _run_all(page, "skinning_demo.ipynb", base, token, timeout=150)
            page.screenshot(path=str(ARTIFACTS / "skinning-trame-after-run-all.png"))
            texts = " ".join(page.locator(".jp-OutputArea-output").all_inner_texts())
            assert "skinning view: trame" in texts, texts[:2000]
            assert not _errors(page), _errors(page)
            frame = page.locator(".jp-OutputArea-output iframe").first
            frame.wait_for(timeout=30_000)
            frame.scroll_into_view_if_needed()
            page.wait_for_timeout(4000)                      # the first image streamed
            before = frame.screenshot()
            box = frame.bounding_box()
            cx, cy = box["x"] + box["width"] * 0.3, box["y"] + box["height"] * 0.6
            page.mouse.move(cx, cy)
            page.mouse.down()
            for k in range(1, 11):
                page.mouse.move(cx + 10 * k, cy - 4 * k)
                page.wait_for_timeout(40)
            page.mouse.up()
            page.wait_for_timeout(2500)
            after = frame.screenshot()
            (ARTIFACTS / "skinning-trame-before.png").write_bytes(before)
            (ARTIFACTS / "skinning-trame-after.png").write_bytes(after)
        finally:
            page.close()
    a, b = _image(before), _image(after)
    assert a.std() > 5, "the skinning view is blank"
    assert _changed_fraction(a, b) > 0.02, "dragging the mouse did not turn the skinning view"
    assert "ERR|" not in (tmp_path / "jupyterlab.log").read_text()   # no VTK errors
