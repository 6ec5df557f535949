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
    # keep going: the page is written without outputs, the failure reported
    report = site.build_site(src, tmp_path / "kg", keep_going=True)
    assert list(report.failed) == ["03_broken.ipynb"] and report.executed == []
    assert "ZeroDivisionError" in report.failed["03_broken.ipynb"]
    assert (tmp_path / "kg" / "03_broken.html").is_file() and "FAILED" in str(report)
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


# --------------------------------------------------------------------------- formulas

def test_every_formula_of_the_lessons_typesets():
    """Each formula of every lesson's markdown converts to MathML (failures name all three)."""
    from animlib.lessons.site import formulas

    lessons = sorted(NOTEBOOKS.glob("*.ipynb"))
    assert len(lessons) >= 14
    errors, count = [], 0
    for p in lessons:
        nb = nbformat.read(p, as_version=4)
        errors += site.notebook_formula_errors(nb, p.name)
        count += sum(len(formulas.formulas(c.source)) for c in nb.cells
                     if c.cell_type == "markdown")
    assert errors == [], "\n".join(errors)
    assert count > 500  # the lessons are full of formulas: the walk did find them


def test_no_lesson_prose_keeps_latex_source():
    """Rendered as the pages render it, no markdown cell of a lesson shows $…$ or \\commands.

    (A formula markdown splits -- a line of it starting with "+ " becomes a list -- would.)
    """
    from bs4 import BeautifulSoup

    from animlib.lessons.site import formulas

    left = []
    for p in sorted(NOTEBOOKS.glob("*.ipynb")):
        for i, cell in enumerate(nbformat.read(p, as_version=4).cells):
            if cell.cell_type != "markdown":
                continue
            soup = BeautifulSoup(formulas.markdown_to_html(cell.source), "html.parser")
            for tag in soup.select("code, pre, math"):
                tag.decompose()
            text = soup.get_text(" ")
            found = re.findall(r"\\[A-Za-z]+|\$[^$\s][^$]*?\$", text)
            left += [f"{p.name} cell {i}: {f[:60]!r}" for f in found]
    assert left == [], "\n".join(left)


def test_formulas_become_mathml_and_other_dollars_survive():
    from animlib.lessons.site import formulas

    page = formulas.markdown_to_html(
        "## 2. The speed $|Q'(t)|$\n\nA ticket costs $5.\n\nCode `p = \"$x$\"`, an escaped "
        "\\$ sign and $\\tfrac12 (v + R_\\theta v)$.\n\n$$L = \\begin{pmatrix}[\\omega]_\\times "
        "& v\\\\ 0 & 0\\end{pmatrix}$$\n\n```python\nprice = '$3'  # $y$\n```\n")
    assert page.count("<math") == 3 and page.count('display="block"') == 1
    assert "costs $5." in page and "<code>p = &quot;$x$&quot;</code>" in page
    assert "escaped $ sign" in page and "'$3'" in page and "$y$" in page
    assert "\\tfrac" not in page and "\\omega" not in page and "\\begin" not in page
    assert "<mfrac>" in page and "&#x003C9;" in page  # ½ and ω typeset
    # the heading keeps the anchor nbconvert gives the LaTeX source (links stay valid)
    assert 'id="2.-The-speed-$%7CQ\'(t)%7C$"' in page
    # raw HTML (a <summary>): its formulas too, not those in its code
    raw = formulas.markdown_to_html("<details><summary>Why $R^{-1} Q$, not <code>$x$</code>?"
                                    "</summary>\n\nBecause $a$.\n\n</details>")
    assert raw.count("<math") == 2 and "<code>$x$</code>" in raw and "R^" not in raw
    assert formulas.formulas("<summary>$b$ and $$c$$</summary>") == [("b", False), ("c", True)]
    with pytest.raises(formulas.FormulaError, match=r"'\\nosuchcommand x'.*know \\nosuchcommand$"):
        formulas.to_mathml("\\nosuchcommand x")
    with pytest.raises(formulas.FormulaError, match="latex2mathml failed"):
        formulas.to_mathml("\\frac{1}{")
    with pytest.raises(TypeError, match="tex: expected a str"):
        formulas.to_mathml(3)
    nb = v4.new_notebook(cells=[v4.new_markdown_cell("ok $x$"), v4.new_code_cell("$y$"),
                                v4.new_markdown_cell("bad $\\nosuch$ and $\\alpha$")])
    errors = site.notebook_formula_errors(nb, "07_demo.ipynb")
    assert len(errors) == 1 and errors[0].startswith("07_demo.ipynb cell 2: formula '\\nosuch'")


def test_a_formula_that_cannot_be_typeset_stops_the_build(tmp_path):
    src = tmp_path / "nbs"
    src.mkdir()
    _write(src, "04_four.ipynb", [v4.new_markdown_cell("# Four\n\n$\\nosuchcommand$")])
    with pytest.raises(ValueError, match=r"04_four.ipynb cell 0: formula '\\nosuchcommand'"):
        site.build_site(src, tmp_path / "out", execute=False)
    assert not (tmp_path / "out").exists()


# --------------------------------------------------------------------------- strips

STRIP_VIEW = (
    "from animlib.viz.sliders import SliderFigure\n"
    "def ring(ax, r):\n"
    "    ax.add_patch(__import__('matplotlib.patches').patches.Circle((0, 0), r, fill=False))\n"
    "    ax.set(xlim=(-1.1, 1.1), ylim=(-1.1, 1.1), aspect='equal')\n"
    "    return f'mid-ring radius <b>{r:.2f}</b>'\n"
    "view = SliderFigure(ring, {'r': (LO, 1.0, 0.5, 0.25, 'radius')}, figsize=(1.6, 1.6),"
    " dpi=40)\n"
    "view")


def _strip_lessons(folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    _write(folder, "01_a.ipynb", [
        v4.new_markdown_cell("# Rings\n\nThe area is $\\pi r^2$; a ring costs $5.\n\n"
                             "$$A = \\begin{pmatrix}a & b\\\\ c & d\\end{pmatrix}$$\n\n"
                             "<details><summary>Think about it: why $\\sqrt{A}$?</summary>\n\n"
                             "Because.\n\n</details>"),
        v4.new_code_cell(STRIP_VIEW.replace('LO', '0.0'))])
    _write(folder, "02_b.ipynb", [
        v4.new_markdown_cell("# Rings again\n\n`cost = \"$x$\"` in code"),
        v4.new_code_cell(STRIP_VIEW.replace('LO', '0.0')),          # the same frames as 01_a
        v4.new_code_cell(STRIP_VIEW.replace('LO', '0.25').replace('view', 'other'))])
    return folder


def _figures(page: str):
    import json

    from bs4 import BeautifulSoup

    soup = BeautifulSoup(page, features="html.parser")
    return soup, [(f, json.loads(f["data-frames"]), json.loads(f["data-labels"]))
                  for f in soup.select("figure.animlib-strip")]


@pytest.fixture(scope="module")
def strip_sites(tmp_path_factory):
    root = tmp_path_factory.mktemp("strips")
    src = _strip_lessons(root / "nbs")
    one = site.build_site(src, root / "one", workers=1)
    return src, root, one


def test_a_slider_view_is_published_as_a_strip(strip_sites):
    _, root, report = strip_sites
    out = root / "one"
    soup, figs = _figures((out / "01_a.html").read_text())
    assert len(figs) == 1 and report.strips == {"01_a.ipynb": 1, "02_b.ipynb": 2}
    fig, frames, labels = figs[0]
    # 0 … 1 on the slider's 0.25 grid: five positions, the label the live view shows at each
    assert labels == [f"mid-ring radius <b>{r:.2f}</b>" for r in (0, 0.25, 0.5, 0.75, 1.0)]
    assert len(frames) == 5 and len(set(frames)) == 5
    rng = fig.select_one("input[type=range]")
    assert (rng["min"], rng["max"], rng["value"]) == ("0", "4", "2")  # opens at r = 0.5
    assert fig.img["src"] == frames[2] and fig.select_one("output").text == "0.50"
    assert fig.select_one(".animlib-strip-label").decode_contents() == labels[2]
    from PIL import Image

    for f in frames:
        with Image.open(out / f) as im:   # palettised frames of the figure's size
            assert im.mode == "P" and im.size == (64, 64)
    assert soup.select_one('script[src="assets/animlib-site.js"]') is not None
    assert "label.innerHTML = labels[i]" in (out / "assets" / "animlib-site.js").read_text()
    assert site.check_links(out) == []


def test_strip_frames_are_shared_between_pages(strip_sites):
    _, root, report = strip_sites
    out = root / "one"
    _, a = _figures((out / "01_a.html").read_text())
    _, b = _figures((out / "02_b.html").read_text())
    assert a[0][1] == b[0][1]                       # the same view: the same files
    used = {f for figs in (a, b) for _, frames, _ in figs for f in frames}
    assert sorted(p.name for p in (out / "assets").glob("*.png")) == \
        sorted(Path(f).name for f in used)          # each frame once, nothing else
    assert len(used) == 9 and len(b[1][1]) == 4  # 5 shared + 4 of the other view
    assert report.assets == {Path(f).name for f in used}
    assert report.page_bytes["01_a.html"] > (out / "01_a.html").stat().st_size


def test_pages_load_nothing_from_elsewhere_and_formulas_are_typeset(strip_sites):
    _, root, _ = strip_sites
    out = root / "one"
    for page in out.glob("*.html"):
        text = page.read_text()
        assert site.external_requests(text) == [], page.name
        assert "mathjax" not in text.lower() and "require.min.js" not in text
    soup, _ = _figures((out / "01_a.html").read_text())
    prose = " ".join(d.get_text(" ") for d in soup.select(".jp-MarkdownOutput"))
    assert "$" in prose and "costs $5" in prose        # a price is not a formula
    assert "\\pi" not in prose and "r^2" not in prose and "\\begin" not in prose
    assert "\\" not in prose and prose.count("$") == 1 and "sqrt" not in prose
    assert len(soup.select(".jp-MarkdownOutput math")) == 3   # one in the raw <summary>
    soup_b, _ = _figures((out / "02_b.html").read_text())
    assert soup_b.select_one(".jp-MarkdownOutput code").text == 'cost = "$x$"'
    assert site.external_requests('<script src="https://cdn.example/x.js"></script>'
                                  '<style>@import "//fonts.example/f.css";</style>'
                                  '<a href="https://example.org">a link</a>') == \
        ["script https://cdn.example/x.js", "css //fonts.example/f.css"]


def test_two_workers_build_the_same_site(strip_sites, capsys):
    src, root, _ = strip_sites
    assert site.main([str(src), str(root / "two"), "--workers", "2"]) == 0
    err = capsys.readouterr().err
    assert re.search(r"lessons 1/2  0[12]_[ab]\.ipynb +\d+\.\d s", err)
    assert re.search(r"lessons 2/2  0[12]_[ab]\.ipynb", err) and "frames 9/9" in err \
        and "pages 2/2" in err
    one = {p.relative_to(root / "one"): p.read_bytes() for p in (root / "one").rglob("*")
           if p.is_file()}
    two = {p.relative_to(root / "two"): p.read_bytes() for p in (root / "two").rglob("*")
           if p.is_file()}
    assert sorted(one) == sorted(two)
    assert [k for k in one if one[k] != two[k]] == []


def _figure_view(sliders, draw=None, **kw):
    from animlib.viz.sliders import SliderFigure

    def ring(ax, **values):
        ax.plot([0, 1], [0, sum(float(v) for v in values.values())])
        return " ".join(f"{k}={v}" for k, v in values.items())

    return SliderFigure(draw or ring, sliders, figsize=(1.0, 1.0), dpi=30, **kw)


def test_a_view_makes_its_strip_and_is_left_as_it_was(monkeypatch):
    import base64

    import ipywidgets as widgets
    import numpy as np

    from animlib.viz.sliders import STRIP_MIME

    view = _figure_view({"flag": widgets.Checkbox(value=True),
                         "frame": widgets.IntSlider(min=0, max=100, value=37),
                         "k": widgets.SelectionSlider(options=[("1 cm", 1), ("5 cm", 5),
                                                               ("2 m", 200)], value=5)})
    assert view.main == "frame"                     # the first slider (not the checkbox)
    before, label, image = view.values, view.label.value, view.image.copy()
    s = view.strip(20)
    values = s["slider"]["values"]
    assert 20 <= len(values) <= 21 and 37 in values and values[s["slider"]["index"]] == 37
    assert values == sorted(values) and values[0] == 0 and values[-1] == 100
    assert s["labels"][s["slider"]["index"]] == label
    assert s["labels"][0] == "flag=True frame=0 k=5" and len(s["frames"]) == len(values)
    assert base64.b64decode(s["frames"][0])[:4] == b"\x89PNG"
    assert view.values == before and view.label.value == label
    # the same picture again (constrained layout may move the axes by a pixel between draws)
    assert view.image.shape == image.shape and np.abs(view.image.astype(int) - image).mean() < 3
    # a selection slider: its options, their labels as the readout
    sel = _figure_view({"k": widgets.SelectionSlider(options=[("1 cm", 1), ("5 cm", 5),
                                                              ("2 m", 200)], value=5)}).strip()
    assert sel["slider"]["readouts"] == ["1 cm", "5 cm", "2 m"]
    assert sel["slider"]["values"] == [1.0, 5.0, 200.0] and sel["slider"]["index"] == 1
    # a small integer slider gives every value; main chooses the slider
    small = _figure_view({"a": (0.0, 1.0, 0.5, 0.5), "i": widgets.IntSlider(min=2, max=5)},
                         main="i").strip()
    assert small["slider"]["values"] == [2, 3, 4, 5] and small["slider"]["name"] == "i"
    assert _figure_view({"on": widgets.Checkbox()}).strip() is None
    with pytest.raises(ValueError, match="main: 'x' is not one of the sliders"):
        _figure_view({"a": (0.0, 1.0, 0.5, 0.1)}, main="x")
    with pytest.raises(ValueError, match="n: expected an integer in 2"):
        view.strip(1)
    # only the site builder's kernel (ANIMLIB_SITE=1) publishes strips
    monkeypatch.delenv("ANIMLIB_SITE", raising=False)
    assert STRIP_MIME not in view.widget._repr_mimebundle_()
    monkeypatch.setenv("ANIMLIB_SITE", "1")
    small_view = _figure_view({"i": widgets.IntSlider(min=0, max=2)})
    for bundle in (small_view._repr_mimebundle_(), small_view.widget._repr_mimebundle_()):
        assert len(bundle[STRIP_MIME]["frames"]) == 3 and "image/png" in bundle


def test_a_strip_whose_callback_fails_raises_and_restores():
    def draw(ax, x):
        if x > 0.7:
            raise RuntimeError(f"no picture at {x}")
        ax.plot([0, x])
        return f"x = {x:.1f}"

    view = _figure_view({"x": (0.0, 1.0, 0.2, 0.1)}, draw=draw)
    with pytest.raises(RuntimeError, match="no picture at 0.8"):
        view.strip()
    assert view.values == {"x": 0.2} and view.label.value == "x = 0.2"


def test_optimised_frames_look_the_same_and_are_smaller():
    import io

    import numpy as np
    from PIL import Image

    from animlib.lessons.site import strips
    from animlib.viz._png import encode_png

    rng = np.random.default_rng(3)
    palette = rng.integers(0, 256, (50, 3), dtype=np.uint8)  # 50 colours, in noise
    img = palette[rng.integers(0, 50, (60, 80))]
    raw = encode_png(img)
    small = strips.optimise_png(raw)
    back = np.asarray(Image.open(io.BytesIO(small)).convert("RGB"))
    assert np.array_equal(back, img) and len(small) < len(raw)
    with pytest.raises(ValueError, match="colors: expected 2"):
        strips.optimise_png(raw, colors=1)
    with pytest.raises(ValueError, match="bundle: 2 frames, 1 labels"):
        strips.strip_figure({"labels": ["a"], "slider": {"values": [0, 1]}}, ["x", "y"])
