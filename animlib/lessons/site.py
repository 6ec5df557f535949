"""Publish the lessons as a static HTML site.

Usage (from the repository root)::

    python -m animlib.lessons.site notebooks/ site/

executes every lesson ``notebooks/*.ipynb`` top to bottom in a fresh headless
kernel (off-screen VTK, pyvista's ``static`` backend, so 3D views become
images), exports each one with nbconvert's HTML exporter and writes

- ``site/index.html`` -- the exported ``00_index.ipynb`` followed by a generated
  list of every lesson in the site;
- ``site/NN_topic.html`` -- one self-contained page per lesson (images embedded).

Links between lessons (``01_rotations.ipynb#Section``) are rewritten to the pages
(``01_rotations.html#Section``; links to ``00_index.ipynb`` go to ``index.html``).
Widgets cannot run without a kernel, so every widget view is replaced by what it
last showed: the output of an ``interact`` (its figure), an ipympl canvas as its
last image, a slider as a line with its label and value. The pages then need no
JavaScript from a CDN to show the figures. HTML outputs (the checker's cards) are
kept as they are: the exporter's sanitiser stays off, which is right for lessons
the teacher wrote and executed, not for untrusted notebooks.

Local files that a page refers to (an image next to the notebooks) are copied into
the site; only files inside the source folder are read.

:func:`check_links` lists every internal link of a built site that does not
resolve (missing page, missing file, or a ``#fragment`` with no matching ``id``).
"""
from __future__ import annotations

import argparse
import copy
import html
import os
import re
import shutil
import sys
import tempfile
import time
from dataclasses import dataclass, field
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit

from animlib._atomic import check_destination, check_target, write_bytes, write_text

__all__ = ["build_site", "check_links", "find_lessons", "page_name", "kernel_env",
           "staticise_widgets", "LessonFailed", "SiteReport", "main"]

INDEX_STEM = "00_index"
WIDGET_VIEW = "application/vnd.jupyter.widget-view+json"
WIDGET_STATE = "application/vnd.jupyter.widget-state+json"


# --------------------------------------------------------------------------- discovery


def find_lessons(src: str | os.PathLike) -> list[Path]:
    """The notebooks of a lessons folder, in name order (index first).

    Parameters
    ----------
    src : path
        Folder holding ``NN_topic.ipynb`` files (not searched recursively;
        checkpoints are skipped).

    Returns
    -------
    list of Path
        ``00_index.ipynb`` first when present, then the others sorted by name.
    """
    src = Path(src)
    if not src.is_dir():
        raise ValueError(f"src: {str(src)!r} is not a folder")
    found = sorted(p for p in src.glob("*.ipynb") if not p.name.startswith("."))
    found.sort(key=lambda p: (p.stem != INDEX_STEM, p.name))
    return found


def page_name(notebook: str | os.PathLike) -> str:
    """The site page of a notebook: ``index.html`` for ``00_index``, else ``<stem>.html``."""
    stem = Path(notebook).stem
    return "index.html" if stem == INDEX_STEM else f"{stem}.html"


def kernel_env(base: dict | None = None, wasm_dir: str | None = None) -> dict:
    """Environment for a headless lesson kernel.

    Off-screen VTK through EGL, pyvista's ``static`` Jupyter backend (3D views
    become PNG images), an empty VTK WASM folder (so trame never downloads it) and
    no ``MPLBACKEND`` (an exported ``Agg`` would make ``plt.show()`` show nothing).
    Values already set in ``base`` win, except ``MPLBACKEND`` which is removed.
    """
    from ..viz._headless import configure  # the standard library only

    env = dict(os.environ if base is None else base)
    env.pop("MPLBACKEND", None)
    return configure(env, off_screen=True, wasm_dir=wasm_dir)


def _title(nb) -> str:
    for cell in nb.cells:
        if cell.cell_type == "markdown":
            for line in cell.source.splitlines():
                m = re.match(r"\s*#+\s+(.*\S)", line)
                if m:
                    return re.sub(r"[*_`]|\[([^\]]*)\]\([^)]*\)", r"\1", m.group(1)).strip()
    return ""


# --------------------------------------------------------------------------- widgets


def _widget_outputs(model_id: str, state: dict, seen: set) -> list[dict]:
    """Static outputs standing in for the widget ``model_id`` (recursively)."""
    import nbformat

    entry = state.get(model_id)
    if entry is None or model_id in seen:
        return []
    seen = seen | {model_id}
    name = entry.get("model_name", "")
    st = entry.get("state", {})
    out: list[dict] = []

    def children(key="children"):
        refs = st.get(key) or []
        if isinstance(refs, str):
            refs = [refs]
        res = []
        for ref in refs:
            if isinstance(ref, str) and ref.startswith("IPY_MODEL_"):
                res += _widget_outputs(ref[len("IPY_MODEL_"):], state, seen)
        return res

    if name == "OutputModel":
        for o in st.get("outputs", []):
            out += _static_outputs([nbformat.from_dict(o)], state, seen)
    elif name == "MPLCanvasModel":  # ipympl keeps its last image while no front end is attached
        url = st.get("_data_url") or ""
        b64 = url.split(",", 1)[1] if url.startswith("data:") else url
        if b64:
            out.append(nbformat.v4.new_output("display_data", data={"image/png": b64}))
    elif name == "ImageModel":
        for buf in entry.get("buffers", []):
            if buf.get("path") == ["value"] and buf.get("encoding", "base64") == "base64":
                fmt = st.get("format", "png")
                out.append(nbformat.v4.new_output(
                    "display_data", data={f"image/{fmt}": buf.get("data", "")}))
    elif name in ("HTMLModel", "HTMLMathModel"):
        out.append(nbformat.v4.new_output("display_data", data={"text/html": st.get("value", "")}))
    elif name == "LabelModel":
        out.append(nbformat.v4.new_output("display_data", data={"text/plain": st.get("value", "")}))
    elif "children" in st:  # boxes, interact's VBox
        out += children()
    elif "value" in st and name.endswith("Model"):  # sliders, dropdowns, checkboxes, text
        value = st["value"]
        if isinstance(value, (list, tuple)):
            value = " – ".join(str(v) for v in value)
        label = html.escape(str(st.get("description") or ""))
        kind = html.escape(name[: -len("Model")])
        out.append(nbformat.v4.new_output("display_data", data={
            "text/html": (
                f'<div class="animlib-static-widget" style="color:#555;font-size:90%">'
                f"{label} <b>{html.escape(str(value))}</b> "
                f'<span style="color:#999">({kind}; drag it when the lesson runs in '
                f"JupyterLab)</span></div>"),
            "text/plain": f"{st.get('description') or ''} {value}"}))
    return out


def _static_outputs(outputs, state: dict, seen: set = frozenset()) -> list:
    res = []
    for o in outputs:
        rich = o.get("output_type") in ("display_data", "execute_result")
        data = o.get("data", {}) if rich else {}
        if WIDGET_VIEW in data:
            static = _widget_outputs(data[WIDGET_VIEW].get("model_id", ""), state, set(seen))
            rich = {k: v for k, v in data.items() if k not in (WIDGET_VIEW, "text/plain")}
            if not static and rich:  # no usable widget state: keep the output's own picture
                o = copy.deepcopy(o)
                o["data"] = {k: v for k, v in o["data"].items() if k != WIDGET_VIEW}
                static = [o]
            res += static
        else:
            res.append(o)
    return res


def staticise_widgets(nb) -> None:
    """Replace every widget view in ``nb`` by static outputs and drop the widget state.

    Works on the state that nbclient stores in ``nb.metadata.widgets`` after
    execution (in place).
    """
    state = nb.metadata.get("widgets", {}).get(WIDGET_STATE, {}).get("state", {})
    for cell in nb.cells:
        if cell.cell_type == "code":
            cell.outputs = _static_outputs(cell.outputs, state)
    nb.metadata.pop("widgets", None)


# --------------------------------------------------------------------------- links


_HREF = re.compile(r'(\b(?:href|src)\s*=\s*)(["\'])(.*?)\2', re.IGNORECASE | re.DOTALL)


def _is_local(url: str) -> bool:
    parts = urlsplit(url)
    return not (parts.scheme or parts.netloc or url.startswith(("/", "#", "data:")))


def _rewrite_links(page: str, pages: dict[str, str]) -> tuple[str, set[str]]:
    """Point ``*.ipynb`` links at the pages; return the page and the local files it uses."""
    files: set[str] = set()

    def fix(m):
        url = html.unescape(m.group(3))
        if not _is_local(url):
            return m.group(0)
        parts = urlsplit(url)
        path = unquote(parts.path)
        frag = f"#{parts.fragment}" if parts.fragment else ""
        if path.endswith(".ipynb"):
            name = Path(path).name
            new = pages.get(name, page_name(name))
            return f"{m.group(1)}{m.group(2)}{html.escape(new + frag)}{m.group(2)}"
        if path:
            files.add(path)
        return m.group(0)

    return _HREF.sub(fix, page), files


class _Anchors(HTMLParser):
    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.ids: set[str] = set()
        self.links: list[tuple[str, str]] = []  # (attribute, url)

    def handle_starttag(self, tag, attrs):
        for key, value in attrs:
            if value is None:
                continue
            if key in ("id", "name"):
                self.ids.add(value)
            elif key in ("href", "src") and not (tag == "a" and key == "src"):
                self.links.append((key, value))


def check_links(site: str | os.PathLike) -> list[str]:
    """Every internal link of a built site that does not resolve.

    Parameters
    ----------
    site : path
        A folder written by :func:`build_site`.

    Returns
    -------
    list of str
        One line per broken link, ``"page.html: href 'x.html#y' -> <reason>"``;
        empty when every local ``href``/``src`` points at an existing file and
        every ``#fragment`` at an ``id`` (or ``name``) in the target page.
        External links (``http:``, ``mailto:``, ``data:``) are not checked.
    """
    site = Path(site)
    root = site.resolve()
    parsed: dict[Path, _Anchors] = {}

    def parse(path: Path) -> _Anchors:
        if path not in parsed:
            p = _Anchors()
            p.feed(path.read_text(encoding="utf-8"))
            parsed[path] = p
        return parsed[path]

    broken = []
    for page in sorted(site.glob("*.html")):
        for attr, url in parse(page).links:
            if not (_is_local(url) or url.startswith("#")):
                continue
            parts = urlsplit(url)
            target = page if not parts.path else (page.parent / unquote(parts.path)).resolve()
            if parts.path and not target.is_relative_to(root):
                broken.append(f"{page.name}: {attr} {url!r} -> outside the site")
                continue
            if parts.path and not target.is_file():
                broken.append(f"{page.name}: {attr} {url!r} -> missing file")
                continue
            if parts.fragment and target.suffix == ".html":
                ids = parse(target).ids  # nbconvert writes heading ids percent-encoded
                if parts.fragment not in ids and unquote(parts.fragment) not in ids:
                    broken.append(f"{page.name}: {attr} {url!r} -> no id {parts.fragment!r}")
    return broken


# --------------------------------------------------------------------------- build


class LessonFailed(RuntimeError):
    """A lesson raised, timed out or killed its kernel while the site was built."""


@dataclass
class SiteReport:
    """What :func:`build_site` wrote."""

    site: Path
    pages: dict[str, str] = field(default_factory=dict)  # notebook name -> page name
    executed: list[str] = field(default_factory=list)
    seconds: dict[str, float] = field(default_factory=dict)  # notebook name -> execution time
    copied: list[str] = field(default_factory=list)
    notebooks: dict = field(default_factory=dict, repr=False)  # name -> notebook as exported

    def __str__(self) -> str:
        lines = [f"site written to {self.site}: {len(self.pages)} pages"]
        for nb, page in self.pages.items():
            t = f"executed in {self.seconds[nb]:.1f} s" if nb in self.seconds else "not executed"
            lines.append(f"  {page:<32} from {nb} ({t})")
        if self.copied:
            lines.append(f"  copied files: {', '.join(self.copied)}")
        return "\n".join(lines)


def _lesson_list_cell(nbs: list[tuple[str, str]]):
    import nbformat

    items = "\n".join(f"1. [{title or name}]({name})" for name, title in nbs)
    return nbformat.v4.new_markdown_cell(f"## Every lesson in this site\n\n{items}\n")


def build_site(src, dst, *, execute=True, timeout: int = 600, kernel_name: str = "python3",
               log=None) -> SiteReport:
    """Execute the lessons of ``src`` and write them as a static HTML site to ``dst``.

    Parameters
    ----------
    src : path
        The lessons folder (``notebooks/``).
    dst : path
        Output folder; created if needed. Pages already there are overwritten.
    execute : bool or iterable of str, keyword-only
        ``True`` executes every lesson, ``False`` none (the committed notebooks have
        no outputs, so pages show only code and prose); a collection of notebook
        names executes only those (all pages are still written, so links resolve).
    timeout : int, keyword-only
        Seconds allowed per cell.
    kernel_name : str, keyword-only
        Jupyter kernel to run the lessons in.
    log : callable, optional
        Called with a progress line per lesson (e.g. ``print``).

    Returns
    -------
    SiteReport
        Pages written, which were executed and how long each took.

    Raises
    ------
    ValueError
        ``src`` is not a folder or holds no notebook; ``execute`` names a
        notebook that is not in ``src``; ``dst`` is ``src`` or inside it; a page
        or file about to be written is a link (nothing is written through a link,
        and no file of ``src`` is overwritten). Each page is replaced atomically.
    LessonFailed
        A lesson raised, a cell ran longer than ``timeout`` or the kernel died;
        the message names the notebook, the cell and the error.
    """
    import nbformat
    from nbconvert import HTMLExporter

    src, dst = Path(src).resolve(), Path(dst)
    notebooks = find_lessons(src)
    if not notebooks:
        raise ValueError(f"src: no notebooks (*.ipynb) in {str(src)!r}")
    names = [p.name for p in notebooks]
    if isinstance(execute, str):
        execute = [execute]
    if execute is True:
        run = set(names)
    elif execute is False:
        run = set()
    else:
        run = set(execute)
        unknown = sorted(run - set(names))
        if unknown:
            raise ValueError(f"execute: {unknown[0]!r} is not a notebook in {str(src)!r}")
    check_destination(src, dst, what="dst")   # never the lessons folder or inside it
    dst.mkdir(parents=True, exist_ok=True)
    report = SiteReport(site=dst.resolve())
    report.pages = {n: page_name(n) for n in names}

    loaded = {p.name: nbformat.read(p, as_version=4) for p in notebooks}
    titles = [(n, _title(loaded[n])) for n in names if Path(n).stem != INDEX_STEM]
    exporter = HTMLExporter(template_name="lab")
    exporter.sanitize_html = False  # keep the checker cards (trusted lessons only)
    wasm_dir = tempfile.mkdtemp(prefix="animlib-site-vtk-wasm-")
    env = kernel_env(wasm_dir=wasm_dir)
    used_files: set[str] = set()
    try:
        for path in notebooks:
            nb = copy.deepcopy(loaded[path.name])
            if path.name in run:
                from nbclient import NotebookClient
                from nbclient.exceptions import (CellExecutionError, CellTimeoutError,
                                                 DeadKernelError)

                if log:
                    log(f"executing {path.name} ...")
                t0 = time.perf_counter()
                client = NotebookClient(nb, timeout=timeout, kernel_name=kernel_name,
                                        resources={"metadata": {"path": str(path.parent)}})
                try:
                    client.execute(env=env, cwd=str(path.parent))
                except (CellExecutionError, CellTimeoutError, DeadKernelError) as exc:
                    plain = re.sub(r"\x1b\[[0-9;]*m", "", str(exc))  # no terminal colours
                    raise LessonFailed(f"{path.name} failed ({type(exc).__name__}):\n{plain}") \
                        from exc
                report.seconds[path.name] = time.perf_counter() - t0
                report.executed.append(path.name)
                staticise_widgets(nb)
            if path.stem == INDEX_STEM:
                nb.cells.append(_lesson_list_cell(titles))
            report.notebooks[path.name] = nb
            title = _title(nb) or path.stem
            body, _ = exporter.from_notebook_node(nb, resources={"metadata": {"name": title}})
            body, files = _rewrite_links(body, report.pages)
            used_files |= files
            write_text(check_target(dst / report.pages[path.name], dst, src), body)
            if log:
                log(f"wrote {report.pages[path.name]}")
        if INDEX_STEM not in [p.stem for p in notebooks]:
            # no index notebook: the generated list alone is the index page
            idx = nbformat.v4.new_notebook(cells=[nbformat.v4.new_markdown_cell("# Lessons"),
                                                  _lesson_list_cell(titles)])
            body, _ = exporter.from_notebook_node(idx, resources={"metadata": {"name": "Lessons"}})
            write_text(check_target(dst / "index.html", dst, src),
                       _rewrite_links(body, report.pages)[0])
        # local files the pages use: copy them from inside src only
        for rel in sorted(used_files):
            source = (src / rel).resolve()
            if source.is_file() and source.is_relative_to(src) and source.suffix != ".ipynb":
                target = dst / source.relative_to(src)
                target.parent.mkdir(parents=True, exist_ok=True)
                write_bytes(check_target(target, dst, src), source.read_bytes())
                report.copied.append(str(source.relative_to(src)))
    finally:
        shutil.rmtree(wasm_dir, ignore_errors=True)
    return report


def main(argv=None) -> int:
    """Command line: ``python -m animlib.lessons.site SRC DST [--no-execute] [--timeout S]``."""
    ap = argparse.ArgumentParser(
        prog="python -m animlib.lessons.site",
        description="Execute every lesson and write a static HTML site (index.html + one page "
                    "per lesson) for a teacher to publish.")
    ap.add_argument("src", help="lessons folder, e.g. notebooks/")
    ap.add_argument("dst", help="output folder, e.g. site/")
    ap.add_argument("--no-execute", action="store_true",
                    help="export the notebooks as they are (no outputs), for a quick look")
    ap.add_argument("--only", nargs="+", metavar="NOTEBOOK",
                    help="execute only these notebooks (every page is still written)")
    ap.add_argument("--timeout", type=int, default=600, help="seconds allowed per cell")
    args = ap.parse_args(argv)
    execute = False if args.no_execute else (args.only or True)
    try:
        report = build_site(args.src, args.dst, execute=execute, timeout=args.timeout,
                            log=lambda s: print(s, file=sys.stderr, flush=True))
    except (ValueError, LessonFailed) as exc:
        print(f"animlib.lessons.site: {exc}", file=sys.stderr)
        return 1
    print(report)
    broken = check_links(args.dst)
    for line in broken:
        print(f"broken link: {line}", file=sys.stderr)
    return 1 if broken else 0


if __name__ == "__main__":
    sys.exit(main())
