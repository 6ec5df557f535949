"""The published site: every page exists, every link resolves, figures and checker cards survive.

A tiny set of notebooks written here exercises each feature (a slider with a figure, a
pyvista view, an HTML card, links with fragments, a local image) in a few seconds; the
real lessons are then built with only the index and one lesson executed (every page is
still written, so every link of the whole site is checked).
"""
from __future__ import annotations

import re
from pathlib import Path

import nbformat
import pytest

from animlib.lessons import site

REPO = Path(__file__).resolve().parents[1]
NOTEBOOKS = REPO / "notebooks"
v4 = nbformat.v4

CARD = ('<div class="demo-card"><style>.demo-card b{color:#0a0}</style>'
        '<b>&#10003; passed</b> <svg width="10" height="10">'
        '<circle cx="5" cy="5" r="4"/></svg></div>')


def _as_exported(fragment: str) -> str:
    """An HTML output as nbconvert writes it: re-serialised by BeautifulSoup, alt text added."""
    from bs4 import BeautifulSoup

    soup = BeautifulSoup(fragment, features="html.parser")
    for img in soup.select("img:not([alt])"):
        img.attrs["alt"] = "No description has been provided for this image"
    return str(soup).strip()


def _write(folder: Path, name: str, cells) -> Path:
    nb = v4.new_notebook(cells=cells)
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    path = folder / name
    nbformat.write(nb, path)
    return path


def _lessons(folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    _write(folder, "00_index.ipynb", [v4.new_markdown_cell(
        "# Demo index\n\n- [Lesson one](01_one.ipynb)\n- [its section](01_one.ipynb#A-section)\n"
        "- [part two](01_one.ipynb#Part-%E2%80%94-two)")])
    _write(folder, "01_one.ipynb", [
        v4.new_markdown_cell("[Back to the index](00_index.ipynb)\n\n# Lesson one\n\n"
                             "## A section\n\n![a local picture](pic.png)\n\n## Part — two"),
        v4.new_code_cell("import numpy as np\nimport matplotlib.pyplot as plt\n"
                         "import ipywidgets as widgets\nfrom IPython.display import HTML, display"),
        v4.new_code_cell(
            "@widgets.interact(a=widgets.FloatSlider(min=0, max=3, value=1.25, "
            "description='amplitude'))\n"
            "def f(a):\n    x = np.linspace(0, 6, 50)\n    plt.plot(x, a * np.sin(x))\n"
            "    plt.show()"),
        v4.new_code_cell(f"display(HTML({CARD!r}))"),
        v4.new_code_cell("import pyvista as pv\np = pv.Plotter(window_size=(160, 120))\n"
                         "p.add_mesh(pv.Sphere())\np.show()"),
    ])
    (folder / "pic.png").write_bytes(
        bytes.fromhex("89504e470d0a1a0a0000000d4948445200000001000000010806000000"
                      "1f15c4890000000d49444154789c6360000002000001e221bc330000000049454e44ae426082"))
    return folder


@pytest.fixture(scope="module")
def small_site(tmp_path_factory):
    root = tmp_path_factory.mktemp("site")
    src = _lessons(root / "nbs")
    report = site.build_site(src, root / "out")
    return src, root / "out", report


def test_every_page_exists_and_every_link_resolves(small_site):
    _, out, report = small_site
    assert sorted(p.name for p in out.glob("*.html")) == ["01_one.html", "index.html"]
    assert report.executed == ["00_index.ipynb", "01_one.ipynb"]
    assert site.check_links(out) == []
    index = (out / "index.html").read_text()
    assert 'href="01_one.html"' in index and 'href="01_one.html#A-section"' in index
    assert "Every lesson in this site" in index  # the generated list
    lesson = (out / "01_one.html").read_text()
    assert 'href="index.html"' in lesson  # the link back to 00_index.ipynb
    assert not re.search(r'href="[^"]*\.ipynb', index + lesson)
    assert (out / "pic.png").read_bytes() == (small_site[0] / "pic.png").read_bytes()
    assert "<title>Lesson one</title>" in lesson


def test_widgets_become_their_last_output(small_site):
    _, out, report = small_site
    nb = report.notebooks["01_one.ipynb"]
    kinds = [set(o.get("data", {})) for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    assert not any(site.WIDGET_VIEW in k for k in kinds)
    assert "widgets" not in nb.metadata
    lesson = (out / "01_one.html").read_text()
    assert re.search(r"amplitude <b>1\.25</b>", lesson)
    assert "widget-state+json" not in lesson  # nothing left for a CDN widget manager
    # the interact figure and the pyvista view are both embedded PNG images
    assert lesson.count('src="data:image/png;base64,') >= 2


def test_html_cards_survive_the_export(small_site):
    _, out, _ = small_site
    page = (out / "01_one.html").read_text()
    assert _as_exported(CARD) in page
    assert "<style>.demo-card b{color:#0a0}</style>" in page and "<svg" in page


def test_check_links_reports_what_is_broken(tmp_path):
    src = _lessons(tmp_path / "nbs")
    _write(src, "02_two.ipynb", [v4.new_markdown_cell(
        "# Two\n\n[gone](99_missing.ipynb) [bad anchor](01_one.ipynb#No-such-heading) "
        "[outside](../secret.txt) [web](https://example.org/x.ipynb)")])
    (tmp_path / "secret.txt").write_text("not to be published")
    site.build_site(src, tmp_path / "out", execute=False)
    broken = site.check_links(tmp_path / "out")
    assert len(broken) == 3, broken
    assert any("99_missing.html" in b and "missing file" in b for b in broken)
    assert any("No-such-heading" in b and "no id" in b for b in broken)
    assert any("secret.txt" in b for b in broken)
    assert not (tmp_path / "out" / "secret.txt").exists()
    assert not list((tmp_path / "out").rglob("secret.txt"))
    # the command line fails on a broken link
    assert site.main([str(src), str(tmp_path / "out2"), "--no-execute"]) == 1


def test_bad_input(tmp_path):
    with pytest.raises(ValueError, match="src: .* is not a folder"):
        site.build_site(tmp_path / "nope", tmp_path / "out")
    with pytest.raises(ValueError, match="src: no notebooks"):
        site.build_site(tmp_path, tmp_path / "out")
    src = _lessons(tmp_path / "nbs")
    with pytest.raises(ValueError, match="execute: '07_x.ipynb' is not a notebook"):
        site.build_site(src, tmp_path / "out", execute=["07_x.ipynb"])


def test_a_failing_lesson_names_itself(tmp_path):
    src = tmp_path / "nbs"
    src.mkdir()
    _write(src, "03_broken.ipynb", [v4.new_code_cell("1 / 0")])
    with pytest.raises(site.LessonFailed, match=r"(?s)03_broken.ipynb failed .*ZeroDivisionError"):
        site.build_site(src, tmp_path / "out")
    assert site.main([str(src), str(tmp_path / "out")]) == 1
    _write(src, "03_broken.ipynb", [v4.new_code_cell("import time\ntime.sleep(30)")])
    with pytest.raises(site.LessonFailed, match=r"(?s)03_broken.ipynb failed .*Timeout"):
        site.build_site(src, tmp_path / "out", timeout=1, execute="03_broken.ipynb")


def test_without_an_index_the_list_is_the_index(tmp_path):
    src = tmp_path / "nbs"
    src.mkdir()
    _write(src, "05_five.ipynb", [v4.new_markdown_cell("# Five")])
    site.build_site(src, tmp_path / "out", execute=False)
    index = (tmp_path / "out" / "index.html").read_text()
    assert 'href="05_five.html"' in index and ">Five</a>" in index
    assert site.check_links(tmp_path / "out") == []


def test_kernel_env_is_headless_and_keeps_mpl_backend_out():
    env = site.kernel_env({"MPLBACKEND": "Agg", "VTK_DEFAULT_OPENGL_WINDOW": "", "PATH": "/bin"})
    assert "MPLBACKEND" not in env
    assert env["VTK_DEFAULT_OPENGL_WINDOW"] == "vtkEGLRenderWindow"
    assert env["PYVISTA_JUPYTER_BACKEND"] == "static" and env["PYVISTA_OFF_SCREEN"] == "true"
    assert Path(env["VTK_WASM_DIR_OVERRIDE"]).is_dir()


def _lesson_to_execute():
    lessons = [p for p in sorted(NOTEBOOKS.glob("[0-9][0-9]_*.ipynb"))
               if not p.name.startswith("00_")]
    if not lessons:
        return None
    # prefer a lesson with checker cards and sliders (it exercises the most), and among
    # those the one with the fewest code cells (to keep this test fast)
    def score(p):
        nb = nbformat.read(p, as_version=4)
        code = "\n".join(c.source for c in nb.cells if c.cell_type == "code")
        n_code = sum(c.cell_type == "code" for c in nb.cells)
        sliders = bool(re.search(r"interact|Slider|_explorer\(", code))
        return ("check." in code) + sliders, -n_code
    return max(lessons, key=score)


@pytest.mark.notebooks
def test_real_lessons_site(tmp_path):
    """The repository's lessons: index + one lesson executed, every page written and linked."""
    lesson = _lesson_to_execute()
    if lesson is None or not (NOTEBOOKS / "00_index.ipynb").is_file():
        pytest.skip("no numbered lessons in notebooks/ yet")
    out = tmp_path / "site"
    report = site.build_site(NOTEBOOKS, out, execute=["00_index.ipynb", lesson.name])
    expected = {site.page_name(p) for p in NOTEBOOKS.glob("*.ipynb")}
    assert {p.name for p in out.glob("*.html")} == expected
    assert site.check_links(out) == []
    index = (out / "index.html").read_text()
    for p in NOTEBOOKS.glob("[0-9][0-9]_*.ipynb"):
        if p.stem != site.INDEX_STEM:
            assert f'href="{site.page_name(p)}"' in index, f"index does not link {p.name}"
    # every HTML output of the executed lesson (the checker cards among them) is in its page
    page = (out / site.page_name(lesson)).read_text()
    html_outputs = [o["data"]["text/html"] for c in report.notebooks[lesson.name].cells
                    if c.cell_type == "code" for o in c.outputs if "text/html" in o.get("data", {})]
    for h in html_outputs:
        h = "".join(h) if isinstance(h, list) else h
        assert _as_exported(h) in page, f"an HTML output of {lesson.name} is not in its page"
    assert not any(site.WIDGET_VIEW in o.get("data", {})
                   for c in report.notebooks[lesson.name].cells if c.cell_type == "code"
                   for o in c.outputs)


def test_widget_state_becomes_static_outputs():
    """Boxes, output widgets, ipympl canvases, images and labels, from saved state alone."""
    def ref(i):
        return f"IPY_MODEL_{i}"

    state = {
        "box": {"model_name": "VBoxModel", "state": {"children": [ref("s"), ref("out"), ref("h")]}},
        "s": {"model_name": "IntSliderModel", "state": {"value": 7, "description": "frame"}},
        "h": {"model_name": "HTMLModel", "state": {"value": "<b>t = 0.5 s</b>"}},
        "out": {"model_name": "OutputModel", "state": {"outputs": [
            {"output_type": "display_data", "metadata": {},
             "data": {site.WIDGET_VIEW: {"model_id": "canvas"}, "text/plain": "Canvas"}}]}},
        "canvas": {"model_name": "MPLCanvasModel",
                   "state": {"_data_url": "data:image/png;base64,QUJD"}},
        "img": {"model_name": "ImageModel", "state": {"format": "png"},
                "buffers": [{"path": ["value"], "encoding": "base64", "data": "REVG"}]},
        "loop": {"model_name": "VBoxModel", "state": {"children": [ref("loop")]}},
    }
    nb = v4.new_notebook(cells=[v4.new_code_cell("x", outputs=[
        v4.new_output("display_data", data={site.WIDGET_VIEW: {"model_id": m}, "text/plain": m})
        for m in ("box", "img", "loop", "gone")]
        + [v4.new_output("display_data", data={site.WIDGET_VIEW: {"model_id": "gone"},
                                               "image/png": "R0hJ", "text/plain": "view"}),
           v4.new_output("stream", text="kept\n")])])
    nb.metadata["widgets"] = {site.WIDGET_STATE: {"state": state}}
    site.staticise_widgets(nb)
    outs = nb.cells[0].outputs
    assert "widgets" not in nb.metadata
    assert "frame <b>7</b>" in outs[0].data["text/html"]
    assert outs[1].data["image/png"] == "QUJD"  # the canvas inside the output widget
    assert outs[2].data["text/html"] == "<b>t = 0.5 s</b>"
    assert outs[3].data["image/png"] == "REVG"
    # a widget with no state keeps its own picture; a self-loop or an unknown one shows nothing
    assert outs[4].data == {"image/png": "R0hJ", "text/plain": "view"}
    assert outs[5].output_type == "stream" and len(outs) == 6


def test_command_line_executes_only_what_it_is_told(tmp_path, capsys):
    src = _lessons(tmp_path / "nbs")
    _write(src, "02_two.ipynb", [v4.new_markdown_cell("# Two"), v4.new_code_cell("1 + 1")])
    assert site.main([str(src), str(tmp_path / "out"), "--only", "02_two.ipynb"]) == 0
    printed = capsys.readouterr().out
    assert "02_two.ipynb (executed in" in printed and "01_one.ipynb (not executed)" in printed
    assert re.search(r"In\s*\[1\]:", (tmp_path / "out" / "02_two.html").read_text())
    assert re.search(r"In\s*\[\s*\]:", (tmp_path / "out" / "01_one.html").read_text())
    assert not re.search(r"In\s*\[1\]:", (tmp_path / "out" / "01_one.html").read_text())
