"""Tests of animlib.viz: the 2D figures (matplotlib) and the 3D views (pyvista)."""
from __future__ import annotations

import io
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pytest

from animlib import viz
from animlib import quaternion as quat

SIZE = (200, 150)


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def _diff(a, b) -> float:
    return float(np.abs(a.astype(int) - b.astype(int)).mean())


# --------------------------------------------------------------------------
# viz: backend choice
# --------------------------------------------------------------------------

@pytest.fixture
def clean_env(monkeypatch):
    for k in ("ANIMLIB_VIEW_BACKEND", "ANIMLIB_HEADLESS", "CI", "PYVISTA_OFF_SCREEN",
              "JPY_SESSION_NAME"):
        monkeypatch.delenv(k, raising=False)
    return monkeypatch


def test_backend_static_outside_a_jupyter_server(clean_env):
    assert viz.backend() == "static"


def test_backend_trame_in_a_live_jupyter_session(clean_env):
    pytest.importorskip("trame_vtk")
    clean_env.setenv("JPY_SESSION_NAME", "/notebooks/01.ipynb")
    assert viz.backend() == "trame"


@pytest.mark.parametrize("flag", ["ANIMLIB_HEADLESS", "CI", "PYVISTA_OFF_SCREEN"])
def test_backend_headless_flags_force_static(clean_env, flag):
    clean_env.setenv("JPY_SESSION_NAME", "/notebooks/01.ipynb")
    clean_env.setenv(flag, "true")
    assert viz.backend() == "static"
    clean_env.setenv(flag, "0")           # a false value does not count
    pytest.importorskip("trame_vtk")
    assert viz.backend() == "trame"


def test_backend_explicit_override(clean_env):
    clean_env.setenv("CI", "1")
    clean_env.setenv("ANIMLIB_VIEW_BACKEND", "trame")
    assert viz.backend() == "trame"
    clean_env.setenv("ANIMLIB_VIEW_BACKEND", "static")
    clean_env.setenv("JPY_SESSION_NAME", "x")
    assert viz.backend() == "static"


# --------------------------------------------------------------------------
# viz: rotations
# --------------------------------------------------------------------------

def test_as_matrix_accepts_quaternions_and_matrices():
    q = quat.from_axis_angle([0.0, 0.0, 1.0], np.pi / 2)
    m = viz.as_matrix(q)
    assert np.allclose(m @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    assert np.allclose(viz.as_matrix(m), m)
    batch = viz.as_matrix(quat.random(shape=5, rng=0))
    assert batch.shape == (5, 3, 3)
    with pytest.raises(ValueError, match="rotation: expected a quaternion"):
        viz.as_matrix(np.ones(5))
    with pytest.raises(ValueError, match="rotation"):
        viz.as_matrix([1.0, np.nan, 0.0, 0.0])


def test_frames_mesh_tips_are_the_rotated_axes():
    rng = np.random.default_rng(3)
    qs = quat.random(shape=4, rng=rng)
    pos = rng.normal(size=(4, 3))
    mesh = viz.frames_mesh(qs, pos, scale=0.5)
    assert mesh.n_cells == 12 and mesh.n_points == 4 + 12
    lines = mesh.lines.reshape(-1, 3)
    assert (lines[:, 0] == 2).all()
    start, end = mesh.points[lines[:, 1]], mesh.points[lines[:, 2]]
    expected_dirs = np.swapaxes(quat.to_matrix(qs), -1, -2).reshape(-1, 3)  # columns of R
    assert np.allclose(start, np.repeat(pos, 3, axis=0), atol=1e-6)
    assert np.allclose((end - start) / 0.5, expected_dirs, atol=1e-6)
    assert np.array_equal(mesh.cell_data["rgb"][:3], viz.AXIS_RGB)
    assert np.array_equal(mesh.cell_data["frame"], np.repeat(np.arange(4), 3))
    # the same frames from matrices
    mesh2 = viz.frames_mesh(quat.to_matrix(qs), pos, scale=0.5)
    assert np.allclose(mesh2.points, mesh.points)


def test_frames_mesh_bad_input():
    with pytest.raises(ValueError, match="positions: expected 2 positions, got 3"):
        viz.frames_mesh(quat.random(shape=2, rng=0), np.zeros((3, 3)))
    with pytest.raises(ValueError, match="rotations"):
        viz.frames_mesh(np.zeros((2, 3)))


def test_airplane_is_coloured_and_asymmetric():
    m = viz.airplane()
    assert m.n_cells > 0 and m.cell_data["rgb"].shape == (m.n_cells, 3)
    lo, hi = np.array(m.bounds).reshape(3, 2).T
    assert hi[0] > 0.9 and lo[0] < -0.9          # nose and tail along x
    assert hi[2] > 0.5 and lo[2] > -0.2           # the fin points up only


def test_rotated_object_screenshot_changes_with_the_angle():
    p = viz.rotated_object(quat.identity(), axis=[0, 0, 1], window_size=SIZE)
    try:
        rest = viz.screenshot(p)
        assert rest.shape == (SIZE[1], SIZE[0], 3) and rest.dtype == np.uint8
        assert rest.std() > 5                                   # not blank
        q = quat.from_axis_angle([0, 0, 1], np.pi / 2)
        viz.set_rotation(p, q)
        turned = viz.screenshot(p)
        assert _diff(rest, turned) > 1.0
        viz.set_rotation(p, -q)                                # q and -q: the same picture
        assert _diff(turned, viz.screenshot(p)) < 1e-9
        viz.set_rotation(p, quat.to_matrix(q))                 # a matrix works too
        assert _diff(turned, viz.screenshot(p)) < 1e-9
        assert np.allclose(p.actors["object"].user_matrix[:3, :3], quat.to_matrix(q))
        with pytest.raises(ValueError, match="expected one rotation"):
            viz.set_rotation(p, quat.random(shape=2, rng=0))
        with pytest.raises(ValueError, match="axis: the rotation axis must not be the zero"):
            viz.set_axis(p, [0.0, 0.0, 0.0])
    finally:
        p.close()


def test_encode_png_round_trip():
    from PIL import Image

    img = np.random.default_rng(0).integers(0, 255, size=(7, 9, 3), dtype=np.uint8)
    back = np.asarray(Image.open(io.BytesIO(viz.encode_png(img))))
    assert np.array_equal(back, img)


def test_viz_reexports_every_public_name_and_imports_nothing_heavy():
    import ast
    import importlib
    import subprocess
    import sys

    for mod in viz._SUBMODULES:
        m = importlib.import_module(f"animlib.viz.{mod}")
        for name in m.__all__:
            assert getattr(viz, name) is getattr(m, name), f"viz.{name} (from {mod})"
    assert viz.encode_png is importlib.import_module("animlib.viz._png").encode_png
    # `from animlib import viz` is cheap: no matplotlib, pyvista or ipywidgets yet
    code = ("import sys; from animlib import viz; "
            "print(sorted(m for m in ('matplotlib', 'pyvista', 'ipywidgets', 'vtk') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "[]"
    # the presentation layer never imports the checker (the checker imports viz)
    for path in Path(viz.__file__).parent.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                target = ("." * node.level) + (node.module or "")
                assert "check" not in target.split("."), f"{path.name} imports {target}"


def test_headless_configure_fills_only_what_is_missing():
    from animlib.viz._headless import configure

    env = configure({"VTK_DEFAULT_OPENGL_WINDOW": "", "PYVISTA_OFF_SCREEN": "false"},
                    off_screen=True, wasm_dir="/tmp/x")
    assert env["PYVISTA_OFF_SCREEN"] == "false"                 # a value already set wins
    assert env["ANIMLIB_HEADLESS"] == "1" and env["PYVISTA_JUPYTER_BACKEND"] == "static"
    assert env["VTK_WASM_DIR_OVERRIDE"] == "/tmp/x"
    import sys

    if sys.platform.startswith("linux"):
        assert env["VTK_DEFAULT_OPENGL_WINDOW"] == "vtkEGLRenderWindow"   # empty replaced
        assert "VTK_DEFAULT_OPENGL_WINDOW" not in configure({"DISPLAY": ":0"})
    live = configure({"DISPLAY": ":0"})                  # a person's desktop: nothing forced
    assert "PYVISTA_OFF_SCREEN" not in live and "VTK_WASM_DIR_OVERRIDE" not in live


def test_error_colours_are_the_checkers_scale():
    from animlib.check import pictures

    assert pictures.error_colour is viz.error_colour and pictures.GHOST is viz.GHOST
    errs = [0.0, 1e-4, 1e-3, 1e-1, np.inf, np.nan]
    rgb = viz.error_colours(errs, 1e-4)
    assert rgb.dtype == np.uint8 and rgb.shape == (6, 3)
    assert rgb[0, 1] > rgb[0, 0] and rgb[-1, 0] > rgb[-1, 1]     # green ... red
    np.testing.assert_array_equal(rgb[-2], rgb[-1])              # inf and NaN alike
    np.testing.assert_allclose(viz.error_colours(errs, 1e-4, dtype=float)[2],
                               viz.error_colour(1e-3, 1e-4))
    np.testing.assert_array_equal(viz.AXIS_RGB, [[220, 50, 47], [60, 160, 60], [38, 110, 210]])


def test_show_outside_ipython_returns_a_picture():
    p = viz.frames(quat.random(shape=3, rng=1), window_size=SIZE)
    try:
        img = viz.show(p)
        assert img.shape == (SIZE[1], SIZE[0], 3) and img.std() > 1
    finally:
        p.close()


# --------------------------------------------------------------------------
# viz: sliders
# --------------------------------------------------------------------------

def test_slider_view_updates_picture_and_label():
    import ipywidgets as widgets

    calls = []
    p = viz.rotated_object(window_size=SIZE)

    def update(p, degrees):
        calls.append(degrees)
        viz.set_rotation(p, quat.from_axis_angle([0, 0, 1], np.radians(degrees)))
        return f"{degrees:.0f} degrees"

    sv = viz.SliderView(p, update, {"degrees": widgets.FloatSlider(value=0, min=-180, max=180)},
                         jupyter_backend="static")
    assert sv.backend == "static" and calls == [0]
    first = sv.image.copy()
    png_before = sv.widget.children[-1].value
    # a person moving the slider: the widget's value changes, the observer fires
    sv.sliders["degrees"].value = 90
    assert calls[-1] == 90 and sv.label.value == "90 degrees"
    assert _diff(first, sv.image) > 1.0
    assert sv.widget.children[-1].value != png_before            # the Image widget changed
    again = sv.set(degrees=0)
    assert _diff(first, again) < 1e-9 and sv.values == {"degrees": 0}
    with pytest.raises(ValueError, match="unknown slider 'angle'"):
        sv.set(angle=3)
    def broken(p, degrees):
        raise RuntimeError("boom")

    sv._update = broken
    sv.sliders["degrees"].value = 45                  # a slider move: shown, not raised
    assert "update failed: RuntimeError: boom" in sv.label.value
    with pytest.raises(RuntimeError, match="boom"):   # a programmatic set: raised
        sv.set(degrees=10)
    sv._update = update
    bundle = sv._repr_mimebundle_()
    assert "application/vnd.jupyter.widget-view+json" in bundle
    assert bundle["image/png"][:8] == b"\x89PNG\r\n\x1a\n"
    p.close()


def test_slider_change_from_another_thread_renders_on_the_creating_thread():
    # JupyterLab can deliver widget messages on a kernel subshell thread; VTK must
    # still render on the thread (and event loop) that made the plotter.
    import asyncio
    import threading

    import ipywidgets as widgets

    threads = []

    async def scenario():
        p = viz.rotated_object(window_size=SIZE)

        def update(p, degrees):
            threads.append(threading.get_ident())
            viz.set_rotation(p, quat.from_axis_angle([0, 0, 1], np.radians(degrees)))

        sv = viz.SliderView(p, update, {"degrees": widgets.FloatSlider(value=0, max=180)},
                             jupyter_backend="static")
        first = sv.image.copy()
        worker = threading.Thread(target=lambda: setattr(sv.sliders["degrees"], "value", 90))
        worker.start()
        worker.join()
        assert len(threads) == 1                      # not rendered on the worker thread
        for _ in range(100):
            await asyncio.sleep(0.01)
            if len(threads) == 2:
                break
        p.close()
        return first, sv.image

    first, later = asyncio.run(scenario())
    assert threads == [threading.get_ident()] * 2
    assert _diff(first, later) > 1.0


def test_rotation_explorer_sliders_and_zero_axis():
    ex = viz.rotation_explorer(axis=(0, 0, 1), angle=0.0, window_size=SIZE,
                                jupyter_backend="static")
    try:
        a = ex.set(degrees=0)
        b = ex.set(degrees=120)
        assert _diff(a, b) > 1.0
        q = quat.from_axis_angle([0, 0, 1], np.radians(120))
        assert f"{q[0]:.3f}" in ex.label.value
        assert np.allclose(ex.plotter.actors["object"].user_matrix[:3, :3], quat.to_matrix(q))
        ex.set(x=0, y=0, z=0)                    # zero axis: reported, nothing breaks
        assert "zero vector" in ex.label.value
    finally:
        ex.plotter.close()


def test_interpolation_explorer_label_and_picture():
    q0 = quat.identity()
    q1 = quat.from_axis_angle([1.0, 0.0, 0.0], np.radians(100))
    ex = viz.interpolation_explorer(q0, q1, window_size=SIZE, jupyter_backend="static")
    try:
        a = ex.set(t=0.0)
        b = ex.set(t=0.8)
        assert _diff(a, b) > 0.2
        assert "slerp: 80.0°" in ex.label.value                     # constant speed: 0.8·100°
        assert "now_slerp" in ex.plotter.actors and "now_nlerp" in ex.plotter.actors
    finally:
        ex.plotter.close()
    with pytest.raises(ValueError, match="methods: 'squad' is not a function"):
        viz.interpolation_explorer(q0, q1, methods=("squad",), jupyter_backend="static")


# --------------------------------------------------------------------------
# viz: 2D figures
# --------------------------------------------------------------------------

def test_frames_2d_draws_the_columns():
    phi = np.radians([0.0, 30.0, 90.0])
    c, s = np.cos(phi), np.sin(phi)
    m = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)
    fig = viz.frames_2d(m, labels=["a", "b", "c"])
    ax = fig.axes[0]
    qx, qy = ax.collections[:2]
    assert np.allclose(qx.U, c) and np.allclose(qx.V, s)         # x axis: first column
    assert np.allclose(qy.U, -s) and np.allclose(qy.V, c)        # y axis: second column
    assert [t.get_text() for t in ax.texts] == ["a", "b", "c"]
    with pytest.raises(ValueError, match="origins: expected 3 origins, got 1"):
        viz.frames_2d(m, origins=[[0.0, 0.0]])
    with pytest.raises(ValueError, match="labels: expected 3 labels, got 2"):
        viz.frames_2d(m, labels=["a", "b"])
    with pytest.raises(ValueError, match=r"matrices: expected shape \(\.\.\., 2, 2\)"):
        viz.frames_2d(np.eye(3))


def test_orthonormality_drift_lines_and_zero_floor():
    steps = np.arange(1, 6)
    fig = viz.orthonormality_drift(steps, {"plain": np.array([0, 1e-8, 1e-7, 1e-6, 1e-5]),
                                            "fixed": np.zeros(5)})
    ax = fig.axes[0]
    assert ax.get_yscale() == "log"
    plain, fixed = ax.get_lines()
    assert np.allclose(plain.get_ydata()[1:], [1e-8, 1e-7, 1e-6, 1e-5])
    assert np.allclose(fixed.get_ydata(), np.finfo(float).eps)
    with pytest.raises(ValueError, match=r"errors\['x'\]: expected shape \(5,\)"):
        viz.orthonormality_drift(steps, {"x": np.zeros(4)})


def test_timings_bars_in_the_requested_unit():
    fig = viz.timings({"a": 0.002, "b": 0.0005}, unit="ms")
    widths = [r.get_width() for r in fig.axes[0].patches]
    assert np.allclose(widths, [2.0, 0.5])
    with pytest.raises(ValueError, match="unit: expected one of"):
        viz.timings({"a": 1.0}, unit="min")


def test_matrix_interpolation_error_panels():
    t = np.linspace(0, 1, 11)
    fig = viz.matrix_interpolation_error(t, 1 - t * (1 - t), t * (1 - t))
    a0, a1 = fig.axes
    assert np.allclose(a0.get_lines()[0].get_ydata(), 1 - t * (1 - t))
    assert np.allclose(a1.get_lines()[0].get_ydata(), t * (1 - t))
    with pytest.raises(ValueError, match="det: expected shape"):
        viz.matrix_interpolation_error(t, t[:-1], t)


def test_angle_vs_t_degrees_and_speed():
    t = np.linspace(0, 1, 21)
    fig = viz.angle_vs_t(t, {"linear": t * np.pi / 2, "square": (t ** 2) * np.pi / 2},
                          marker_t=0.5)
    a0, a1 = fig.axes
    lin = a0.get_lines()[0]
    assert np.allclose(lin.get_ydata(), t * 90.0)                # radians in, degrees shown
    speed_lin, speed_sq = a1.get_lines()[:2]
    assert np.allclose(speed_lin.get_ydata(), 90.0)              # constant speed is flat
    assert np.allclose(speed_sq.get_ydata(), 180.0 * speed_sq.get_xdata())
    one = viz.angle_vs_t(t, {"x": t}, speed=False, ylabel="turned [°]")
    assert len(one.axes) == 1 and one.axes[0].get_ylabel() == "turned [°]"
    with pytest.raises(ValueError, match=r"angles\['x'\]: expected shape"):
        viz.angle_vs_t(t, {"x": t[:3]})


# --------------------------------------------------------------------------
# viz: the interactive trame backend in a live JupyterLab (real browser)
# --------------------------------------------------------------------------

REPO_ROOT = Path(__file__).resolve().parents[1]

TRAME_DEMO = [
    "from animlib import viz\nprint('backend:', viz.backend())",
    "ex = viz.rotation_explorer()\nprint('explorer:', ex.backend)\nex",
]


def _png_array(data: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(data)).convert("RGB")).astype(int)


@pytest.mark.browser
def test_trame_view_turns_with_the_mouse_and_follows_the_slider(tmp_path):
    """A person in JupyterLab (no headless flags) gets trame: drag turns it, a slider moves it."""
    import os
    import re

    import nbformat
    from jupyterlab_harness import chromium, jupyterlab, require_browser

    require_browser()
    pytest.importorskip("trame_vtk")
    from playwright import sync_api

    root = tmp_path / "nb"
    root.mkdir()
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell(src) for src in TRAME_DEMO]
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    nbformat.write(nb, root / "trame_demo.ipynb")
    # the environment of a person's JupyterLab: none of the headless flags
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYVISTA_OFF_SCREEN", "CI", "ANIMLIB_HEADLESS", "ANIMLIB_VIEW_BACKEND",
                        "PYVISTA_JUPYTER_BACKEND", "MPLBACKEND")}
    log_path = tmp_path / "jupyterlab.log"
    with jupyterlab(root, tmp_path, env) as (base, token), sync_api.sync_playwright() as p:
        ctx = chromium(p, tmp_path / "profile")
        try:
            page = ctx.new_page()
            page.goto(f"{base}/lab/tree/trame_demo.ipynb?reset&token={token}")
            page.wait_for_selector(".jp-Notebook .jp-Cell", timeout=60_000)
            page.wait_for_selector(".jp-Notebook-ExecutionIndicator[data-status='idle']",
                                   timeout=60_000)
            page.wait_for_timeout(1500)
            select = page.locator(".jp-Dialog button", has_text=re.compile(r"^Select$"))
            if select.count():          # JupyterLab asks for a kernel: take its proposal
                select.first.click()
                page.wait_for_timeout(1000)
            page.locator(".lm-MenuBar-itemLabel", has_text=re.compile(r"^Run$")).first \
                .click(timeout=20_000)
            page.locator(".lm-Menu-itemLabel", has_text=re.compile(r"^Run All Cells$")) \
                .first.click(timeout=20_000)
            try:
                page.wait_for_selector("text=explorer: trame", timeout=90_000)
            except Exception:
                shot = REPO_ROOT / "tests" / "artifacts" / "trame_view_failure.png"
                shot.parent.mkdir(parents=True, exist_ok=True)
                page.screenshot(path=str(shot))
                raise AssertionError(f"no trame explorer; page saved at {shot}; log: "
                                     + log_path.read_text()[-1500:]) from None
            frame = page.locator(".jp-OutputArea-output iframe").first
            frame.wait_for(timeout=30_000)
            page.wait_for_timeout(4000)                   # first image streamed
            texts = " ".join(page.locator(".jp-OutputArea-output").all_inner_texts())
            assert "backend: trame" in texts
            assert "Traceback" not in texts, texts[:2000]
            frame.scroll_into_view_if_needed()
            shot0 = _png_array(frame.screenshot())
            assert shot0.std() > 5                         # the view is not blank
            box = frame.bounding_box()
            cx, cy = box["x"] + box["width"] / 2, box["y"] + box["height"] * 0.65
            page.mouse.move(cx, cy)
            page.mouse.down()
            for k in range(1, 11):
                page.mouse.move(cx + 12 * k, cy + 3 * k)
                page.wait_for_timeout(40)
            page.mouse.up()
            page.wait_for_timeout(2500)
            shot1 = _png_array(frame.screenshot())
            assert np.abs(shot1 - shot0).mean() > 1.0      # the mouse turned the view
            handle = page.locator(".widget-slider .noUi-handle").nth(3)   # the angle
            handle.focus()
            for _ in range(10):
                handle.press("ArrowRight")
                page.wait_for_timeout(80)
            page.wait_for_selector("text=q = (0.819", timeout=20_000)   # 60° -> 70°
            page.wait_for_timeout(2500)
            shot2 = _png_array(frame.screenshot())
            assert np.abs(shot2 - shot1).mean() > 0.5      # the slider moved the plane
        finally:
            ctx.close()
    assert "ERR|" not in log_path.read_text()                      # no VTK errors in the kernel
