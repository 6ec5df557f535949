"""The pages of the site: which notebooks, their names and titles, the exporter, the links.

The exporter is nbconvert's ``lab`` HTML template with every script from elsewhere
taken out (require.js, MathJax, mermaid and the widget manager all come from a CDN
in the stock template): formulas are MathML typeset at build time
(:mod:`.formulas`) and the only script a page loads is the site's own
``assets/animlib-site.js``.
"""
from __future__ import annotations

import html
import os
import re
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit

__all__ = ["INDEX_STEM", "find_lessons", "page_name", "title", "exporter", "rewrite_links",
           "check_links", "external_requests"]

INDEX_STEM = "00_index"

# the stock lab template, without the blocks that load scripts from a CDN
_TEMPLATE = """{%- extends 'index.html.j2' -%}
{%- block html_head_js_requirejs -%}{%- endblock html_head_js_requirejs -%}
{%- block html_head_js_mathjax -%}{%- endblock html_head_js_mathjax -%}
{%- block html_head_js_mermaidjs -%}{%- endblock html_head_js_mermaidjs -%}
{%- block jupyter_widgets -%}{%- endblock jupyter_widgets -%}
{%- block extra_css -%}
<style type="text/css">
math[display="block"] { display: block math; margin: 0.6em 0; overflow-x: auto; }
figure.animlib-strip { margin: 0.5em 0; }
figure.animlib-strip img { display: block; max-width: 100%; height: auto; }
figure.animlib-strip figcaption { font-size: 90%; margin-top: 0.3em; }
figure.animlib-strip input[type=range] { width: min(24em, 70%); vertical-align: middle; }
.animlib-strip-label { color: #333; margin-top: 0.2em; }
</style>
{%- endblock extra_css -%}
"""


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


def title(nb) -> str:
    """The text of a notebook's first markdown heading (markup and formulas' ``$`` removed)."""
    for cell in nb.cells:
        if cell.cell_type == "markdown":
            for line in cell.source.splitlines():
                m = re.match(r"\s*#+\s+(.*\S)", line)
                if m:
                    return re.sub(r"[*_`$]|\[([^\]]*)\]\([^)]*\)", r"\1", m.group(1)).strip()
    return ""


def exporter():
    """nbconvert's HTML exporter for the site: the ``lab`` look, no CDN script, MathML.

    The sanitiser stays off (the checker cards keep their style and SVG), which
    is right for lessons the teacher wrote and executed, not for untrusted notebooks.
    """
    from jinja2 import pass_context
    from nbconvert import HTMLExporter
    from nbconvert.filters.markdown_mistune import MarkdownWithMath

    from .formulas import MathMLRenderer

    class SiteExporter(HTMLExporter):
        @pass_context
        def markdown2html(self, context, source):
            cell = context.get("cell", {})
            renderer = MathMLRenderer(
                escape=False, attachments=cell.get("attachments", {}),
                embed_images=self.embed_images,
                path=context.get("resources", {}).get("metadata", {}).get("path", ""),
                anchor_link_text=self.anchor_link_text,
                exclude_anchor_links=self.exclude_anchor_links, **self.lexer_options)
            return MarkdownWithMath(renderer=renderer).render(source)

    exp = SiteExporter(template_name="lab")
    exp.raw_template = _TEMPLATE
    exp.sanitize_html = False
    return exp


# --------------------------------------------------------------------------- links


_HREF = re.compile(r'(\b(?:href|src)\s*=\s*)(["\'])(.*?)\2', re.IGNORECASE | re.DOTALL)


def _is_local(url: str) -> bool:
    parts = urlsplit(url)
    return not (parts.scheme or parts.netloc or url.startswith(("/", "#", "data:")))


def rewrite_links(page: str, pages: dict[str, str]) -> tuple[str, set[str]]:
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
        self.links: list[tuple[str, str]] = []     # (attribute, url)
        self.requests: list[tuple[str, str]] = []  # (tag, url) the browser fetches by itself

    def handle_starttag(self, tag, attrs):
        for key, value in attrs:
            if value is None:
                continue
            if key in ("id", "name"):
                self.ids.add(value)
            elif key in ("href", "src") and not (tag == "a" and key == "src"):
                self.links.append((key, value))
                if tag != "a":
                    self.requests.append((tag, value))


def check_links(site: str | os.PathLike) -> list[str]:
    """Every internal link of a built site that does not resolve.

    Parameters
    ----------
    site : path
        A folder written by :func:`~animlib.lessons.site.build_site`.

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


_CSS_URL = re.compile(r"""(?:@import\s+|url\(\s*)["']?((?:https?:)?//[^"')\s]+)""", re.I)


def external_requests(page: str) -> list[str]:
    """What a page would fetch from elsewhere by itself (scripts, styles, images, frames).

    Parameters
    ----------
    page : str
        The HTML text.

    Returns
    -------
    list of str
        ``"<tag> <url>"`` for every ``src``/``href`` of a non-``<a>`` element that
        is not local or ``data:``, and every CSS ``url(…)``/``@import`` of a
        remote address; links a reader may follow (``<a href>``) are not requests.
    """
    p = _Anchors()
    p.feed(page)
    out = [f"{tag} {url}" for tag, url in p.requests
           if not (_is_local(url) or url.startswith(("#", "data:")))]
    out += [f"css {m.group(1)}" for m in _CSS_URL.finditer(page)]
    return out
