"""The checker's result card: a :class:`~animlib.check.CheckResult` as text and as HTML.

``str(result)`` and ``result._repr_html_()`` (the card Jupyter shows, with the picture
embedded as PNG) call :func:`as_text` and :func:`as_html`.
"""
from __future__ import annotations

import base64
import html
import math

__all__ = ["fmt_err", "headline", "as_text", "as_html"]


def fmt_err(e: float | None, unit: str) -> str:
    """An error with its unit, e.g. ``"0.31 rad (17.8°)"``; ``"—"`` for none, ``"∞"``."""
    if e is None:
        return "—"
    if not math.isfinite(e):
        return "∞"
    s = f"{e:.3g}"
    if unit == "rad":
        return f"{s} rad ({math.degrees(e):.3g}°)"
    return f"{s} {unit}".rstrip()


def headline(result) -> str:
    """``check.<name>: ✓ passed (3/3 sub-tests passed)``."""
    n_ok = sum(s.passed for s in result.subtests)
    mark = {"passed": "✓", "failed": "✗", "not attempted": "…", "error": "✗"}[result.status]
    head = f"check.{result.name}: {mark} {result.status}"
    if result.status in ("passed", "failed"):
        head += f" ({n_ok}/{len(result.subtests)} sub-tests passed)"
    return head


def as_text(result) -> str:
    """The result as lines of text: the headline, then one line per sub-test."""
    lines = [headline(result)]
    if result.message:
        lines.append(f"  {result.message}")
    if result.status == "not attempted" and result.subtests:
        lines.append("  it will check: " + "; ".join(s.name for s in result.subtests))
    if result.status != "not attempted":
        for s in result.subtests:
            mark = "✓" if s.passed else "✗"
            line = f"  {mark} {s.name}: worst error {s.worst_text()}"
            if s.where:
                line += f" at {s.where}"
            line += f" (tolerance {fmt_err(s.tol, s.unit)})"
            lines.append(line)
            if not s.passed:
                if s.problem:
                    lines.append(f"      problem: {s.problem}")
                if s.hint:
                    lines.append(f"      hint: {s.hint}")
    return "\n".join(lines)


def as_html(result) -> str:
    """The result card as HTML: headline, sub-test table, the picture."""
    colour = {"passed": "#1a7f37", "failed": "#cf222e", "not attempted": "#6e7781",
              "error": "#cf222e"}[result.status]
    e = html.escape
    rows = []
    if result.status != "not attempted":
        for s in result.subtests:
            mark = ("<span style='color:#1a7f37'>✓</span>" if s.passed
                    else "<span style='color:#cf222e'>✗</span>")
            detail = ""
            if not s.passed:
                bits = []
                if s.problem:
                    bits.append(f"<b>problem:</b> {e(s.problem)}")
                if s.hint:
                    bits.append(f"<b>hint:</b> {e(s.hint)}")
                detail = "<br>".join(bits)
            rows.append(
                f"<tr><td style='font-size:1.2em'>{mark}</td><td>{e(s.name)}</td>"
                f"<td>{e(s.worst_text())}</td><td>{e(s.where)}</td>"
                f"<td style='color:#57606a'>{detail}</td></tr>")
    table = ""
    if rows:
        table = ("<table style='border-collapse:collapse;margin:4px 0'>"
                 "<tr style='text-align:left'><th></th><th>sub-test</th><th>worst error</th>"
                 "<th>where</th><th></th></tr>" + "".join(rows) + "</table>")
    msg = f"<div>{e(result.message)}</div>" if result.message else ""
    if result.status == "not attempted" and result.subtests:
        msg += ("<div style='color:#57606a'>it will check: "
                + "; ".join(e(s.name) for s in result.subtests) + "</div>")
    img = ""
    png = result.png
    if png is not None:
        b64 = base64.b64encode(png).decode("ascii")
        img = (f"<img alt='check.{e(result.name)} picture' style='max-width:100%' "
               f"src='data:image/png;base64,{b64}'/>")
    elif result.picture_error:
        img = f"<div style='color:#6e7781'>(no picture: {e(result.picture_error)})</div>"
    return (f"<div class='animlib-check' data-status='{e(result.status)}' "
            f"style='border:2px solid {colour};border-radius:6px;padding:6px 10px;"
            f"margin:4px 0'>"
            f"<div style='font-weight:bold;color:{colour}'>{e(headline(result))}</div>"
            f"{msg}{table}{img}</div>")
