"""Formulas typeset at build time: the lessons' LaTeX as MathML, so a page needs no script.

The markdown of a lesson is parsed exactly as nbconvert parses it
(:class:`nbconvert.filters.markdown_mistune.MarkdownWithMath`: ``$…$``, ``$$…$$``,
``\\(…\\)``, ``\\[…\\]`` and ``\\begin{env}…\\end{env}``, code spans and blocks left
alone, ``\\$`` and a lone ``$5`` kept as text); each formula goes through
`latex2mathml <https://pypi.org/project/latex2mathml/>`_ and the page carries the
``<math>`` element, which browsers render natively (MathML Core).

A formula latex2mathml cannot convert -- it raises, or it leaves a command it does
not know as text (``<mi>\\foo</mi>``) -- is a :class:`FormulaError` naming the
formula; :func:`notebook_formula_errors` names the lesson and the cell too.
"""
from __future__ import annotations

import html
import re

from nbconvert.filters.markdown_mistune import IPythonRenderer, MarkdownWithMath

__all__ = ["FormulaError", "to_mathml", "markdown_to_html", "formulas",
           "notebook_formula_errors"]

_XMLNS = ' xmlns="http://www.w3.org/1998/Math/MathML"'
# formulas in raw HTML (a <summary> line): nbconvert's own delimiters, display ones first
_HTML_MATH = re.compile(r"(?<!\\)\$\$(?P<block>.+?)(?<!\\)\$\$"
                        r"|(?<!\\)\\\[(?P<block2>.+?)(?<!\\)\\\]"
                        r"|(?<![$\\])\$(?P<inline>.+?)(?<![$\\])\$"
                        r"|(?<!\\)\\\((?P<inline2>.+?)(?<!\\)\\\)", re.DOTALL)
_TAG = re.compile(r"(<!--.*?-->|<[^>]*>)", re.DOTALL)
_VERBATIM = ("code", "pre", "kbd", "samp", "script", "style", "textarea", "math")
_LEFT_COMMAND = re.compile(r"\\[A-Za-z]+|\\.")
# latex2mathml reads a "[" right after \begin{env} as the environment's option
_ENV_BRACKET = re.compile(r"(\\begin\{[A-Za-z]+\*?\})(\s*)\[")


class FormulaError(ValueError):
    """A formula of a lesson that could not be typeset as MathML."""


def to_mathml(tex: str, *, display: bool = False) -> str:
    """One LaTeX formula as a MathML ``<math>`` element.

    Parameters
    ----------
    tex : str
        The formula without its delimiters (``\\tfrac12 (v + R_\\theta v)``), or a
        whole ``\\begin{env}…\\end{env}``.
    display : bool, keyword-only
        ``display="block"`` (a formula on its own line) instead of ``"inline"``.

    Returns
    -------
    str
        ``<math display="inline|block">…</math>`` (no namespace attribute: HTML
        pages do not need it).

    Raises
    ------
    TypeError
        ``tex`` is not a string.
    FormulaError
        latex2mathml raised, or the result still holds LaTeX source (a command
        it does not know); the message quotes the formula.
    """
    from latex2mathml.converter import convert

    if not isinstance(tex, str):
        raise TypeError(f"tex: expected a str, got {type(tex).__name__}")
    source = _ENV_BRACKET.sub(r"\1\2{}[", tex.strip())
    try:
        out = convert(source, display="block" if display else "inline")
    except Exception as exc:  # latex2mathml raises many kinds (its own, IndexError, ...)
        raise FormulaError(f"formula '{tex}': latex2mathml failed: "
                           f"{type(exc).__name__}: {exc}") from exc
    text = html.unescape(re.sub(r"<[^>]*>", " ", out))
    left = _LEFT_COMMAND.findall(text)
    if left:
        raise FormulaError(f"formula '{tex}': latex2mathml does not know "
                           f"{', '.join(dict.fromkeys(left))}")
    return out.replace(_XMLNS, "", 1)


def _html_math(raw: str, typeset) -> str:
    """``raw`` HTML with each formula of its text (not tags, not code) replaced by ``typeset``.

    ``typeset(tex, display, written) -> str``.  Markdown leaves raw HTML alone, and
    JupyterLab's MathJax typesets formulas in it all the same (``<summary>Why
    $R^{-1} Q$?</summary>``): so does the site.
    """
    out, inside = [], []
    for part in _TAG.split(raw):
        if part.startswith("<"):
            m = re.match(r"<(/?)([A-Za-z][A-Za-z0-9]*)", part)
            if m and m.group(2).lower() in _VERBATIM and not part.endswith("/>"):
                if m.group(1):
                    if inside and inside[-1] == m.group(2).lower():
                        inside.pop()
                else:
                    inside.append(m.group(2).lower())
            out.append(part)
        elif inside or "$" not in part and "\\" not in part:
            out.append(part)
        else:
            def one(m):
                display = m.group("block") is not None or m.group("block2") is not None
                tex = next(g for g in m.group("block", "block2", "inline", "inline2")
                           if g is not None)
                return typeset(html.unescape(tex), display, m.group(0))
            out.append(_HTML_MATH.sub(one, part))
    return "".join(out)


class MathMLRenderer(IPythonRenderer):
    """nbconvert's markdown renderer with every formula typeset as MathML.

    Heading anchors stay those nbconvert writes for the LaTeX source
    (``#2.-The-speed-$|Q'(t)|$``), so links written against JupyterLab's and the
    previous site's headings still resolve.
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.sources: dict[str, str] = {}  # MathML -> the formula as written

    def _math(self, tex: str, display: bool, written: str) -> str:
        out = to_mathml(tex, display=display)
        self.sources[out] = written
        return out

    def inline_math(self, body: str) -> str:
        """``$…$`` and ``\\(…\\)``."""
        return self._math(body, False, f"${body}$")

    def block_math(self, body: str) -> str:
        """``$$…$$`` and ``\\[…\\]``."""
        return self._math(body, True, f"$${body}$$")

    def latex_environment(self, name: str, body: str) -> str:
        """``\\begin{name}…\\end{name}``, typeset as a block."""
        tex = f"\\begin{{{name}}}{body}\\end{{{name}}}"
        return self._math(tex, True, tex)

    def multiline_math(self, text: str) -> str:  # older mistune: the raw text goes inline
        return text

    def block_html(self, html: str) -> str:
        """A raw HTML block, its formulas typeset."""
        return super().block_html(_html_math(html, self._math))

    def heading(self, text: str, level: int, **attrs) -> str:
        """A heading whose id is computed from the formulas' LaTeX, as nbconvert does."""
        plain = text
        for mathml, written in self.sources.items():
            plain = plain.replace(mathml, self.escape_html(written))
        anchored = super().heading(plain, level, **attrs)
        if plain == text:
            return anchored
        m = re.search(r'\sid="([^"]*)"', anchored)
        if m is None:
            return super(IPythonRenderer, self).heading(text, level, **attrs)
        ident = m.group(1)
        return (f'<h{level} id="{ident}">{text}<a class="anchor-link" href="#{ident}">'
                f"{self.anchor_link_text}</a></h{level}>")


def markdown_to_html(source: str, **renderer_options) -> str:
    """A markdown cell as HTML, its formulas as MathML.

    Parameters
    ----------
    source : str
        The cell's markdown.
    **renderer_options
        Passed to :class:`nbconvert.filters.markdown_mistune.IPythonRenderer`
        (``attachments``, ``anchor_link_text``, ...).

    Raises
    ------
    FormulaError
        A formula cannot be typeset.
    """
    renderer_options.setdefault("escape", False)
    return MarkdownWithMath(renderer=MathMLRenderer(**renderer_options)).render(source)


class _Collect(IPythonRenderer):
    def __init__(self):
        super().__init__(escape=False)
        self.found: list[tuple[str, bool]] = []

    def inline_math(self, body):
        self.found.append((body, False))
        return ""

    def block_math(self, body):
        self.found.append((body, True))
        return ""

    def latex_environment(self, name, body):
        self.found.append((f"\\begin{{{name}}}{body}\\end{{{name}}}", True))
        return ""

    def block_html(self, html):
        def found(tex, display, written):
            self.found.append((tex, display))
            return ""
        return _html_math(html, found)


def formulas(source: str) -> list[tuple[str, bool]]:
    """Every formula of a markdown text, as the page parses them.

    Returns
    -------
    list of (str, bool)
        ``(tex, display)`` in reading order.
    """
    collect = _Collect()
    MarkdownWithMath(renderer=collect).render(source)
    return collect.found


def notebook_formula_errors(nb, name: str) -> list[str]:
    """Every formula of a notebook's markdown cells that cannot be typeset.

    Parameters
    ----------
    nb : nbformat.NotebookNode
    name : str
        The lesson's name, for the messages.

    Returns
    -------
    list of str
        ``"<name> cell <i>: formula '<tex>': <reason>"`` (the formula as written); empty when every
        formula converts.
    """
    errors = []
    for i, cell in enumerate(nb.cells):
        if cell.cell_type != "markdown":
            continue
        for tex, display in formulas(cell.source):
            try:
                to_mathml(tex, display=display)
            except FormulaError as exc:
                errors.append(f"{name} cell {i}: {exc}")
    return errors
