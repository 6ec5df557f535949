"""One feedback page per student (``OUT/feedback/<student>.html``), to hand back.

The page is self-contained (styles inline, the checkers' pictures as ``data:`` images) and
allows no script (a Content-Security-Policy ``<meta>``; the cards are the checker's own HTML).
It shows, in order: the student's name and when it was graded; a summary table (every exercise,
its verdict, its points); then per lesson its exercises, each with its verdict, the failed
sub-tests, the message, the time taken and the checker's card with its picture.
"""
from __future__ import annotations

import hashlib
import html
import os
import re
from pathlib import Path

from animlib._atomic import write_text

from .report import Exercise

__all__ = ["feedback_page", "write_feedback", "page_name"]

_COLOURS = {"passed": "#1a7f37", "failed": "#cf222e", "error": "#9a6700",
            "not attempted": "#57606a", "missing": "#57606a"}
_CSP = ("default-src 'none'; img-src data:; style-src 'unsafe-inline'; font-src data:; "
        "media-src data:")
_STYLE = """
body{font-family:system-ui,sans-serif;max-width:62rem;margin:2rem auto;padding:0 1rem;color:#222}
table.summary{border-collapse:collapse;margin:1rem 0}
table.summary td,table.summary th{border:1px solid #ccc;padding:.25rem .6rem;text-align:left}
.status{font-weight:600;padding:.05rem .45rem;border-radius:.3rem;color:#fff}
section.lesson{border-top:2px solid #888;margin-top:2rem}
section.exercise{margin:1rem 0 1.8rem 0}
.card{margin-top:.6rem;overflow:auto}
.card img{max-width:100%;height:auto}
pre.error{background:#fff4f4;padding:.5rem;white-space:pre-wrap}
p.meta{color:#555}
"""


def page_name(student: str) -> str:
    """File name of a student's page: ``<student>.html``.

    A name with anything but letters, digits and ``._-`` gets those replaced by ``_`` and a
    short hash of the real name appended, so two students never share a page.

    Parameters
    ----------
    student : str

    Returns
    -------
    str
        A file name without folders, not starting with a dot.
    """
    safe = re.sub(r"[^\w.-]", "_", student, flags=re.UNICODE).lstrip(".")
    if safe != student:
        safe = f"{safe or 'student'}-{hashlib.sha256(student.encode()).hexdigest()[:6]}"
    return safe + ".html"


def _badge(status: str) -> str:
    colour = _COLOURS.get(status, "#57606a")
    return f'<span class="status" style="background:{colour}">{html.escape(status)}</span>'


def feedback_page(student: str, exercises: list[Exercise], verdicts: list[dict],
                  units: list[dict], *, lessons: dict[str, str], problem: str | None = None,
                  graded: str = "") -> str:
    """The HTML page of one student.

    Parameters
    ----------
    student : str
    exercises : list[Exercise]
        Every graded exercise (with weights), in order.
    verdicts : list[dict]
        This student's verdict rows (gradebook dicts: ``lesson``, ``exercise``, ``status``,
        ``failed_subtests``, ``message``, ``seconds``, ``card_html``).
    units : list[dict]
        This student's unit rows (``lesson``, ``notebook``, ``notebook_error``, ``seconds``,
        ``finished``).
    lessons : dict[str, str]
        Lesson stem -> title.
    problem : str, optional
        Why the submission could not be graded at all.
    graded : str
        When (ISO 8601 UTC), shown on the page.

    Returns
    -------
    str
        The whole page (HTML5).
    """
    e = html.escape
    by_key = {(v["lesson"], v["exercise"]): v for v in verdicts}
    unit = {u["lesson"]: u for u in units}
    rows, points, total = [], 0.0, 0.0
    for x in exercises:
        v = by_key.get((x.lesson, x.exercise))
        st = v["status"] if v else ("missing" if x.lesson not in unit else "error")
        got = x.weight if st == "passed" else 0.0
        points += got
        total += x.weight
        rows.append(f"<tr><td>{e(x.lesson)}</td><td>{e(x.exercise)}</td><td>{_badge(st)}</td>"
                    f"<td>{got:g} / {x.weight:g}</td></tr>")
    seconds = sum(float(u["seconds"] or 0) for u in units)
    parts = [f"<h1>Feedback for {e(student)}</h1>",
             f"<p class=\"meta\">Graded {e(graded)} · {len(unit)} lesson(s) · "
             f"{seconds:.1f} s of computing</p>"]
    if problem:
        parts.append(f"<pre class=\"error\">Your submission could not be graded: "
                     f"{e(problem)}</pre>")
    parts.append(f"<h2>Summary: {points:g} of {total:g} points</h2>"
                 "<table class=\"summary\"><tr><th>Lesson</th><th>Exercise</th><th>Verdict</th>"
                 "<th>Points</th></tr>" + "".join(rows) + "</table>")
    for stem in dict.fromkeys(x.lesson for x in exercises):
        parts.append(f'<section class="lesson" id="{e(stem)}"><h2>{e(lessons.get(stem, stem))}'
                     f" <small>({e(stem)})</small></h2>")
        u = unit.get(stem)
        if u is None:
            parts.append("<p>Not handed in.</p></section>")
            continue
        parts.append(f"<p class=\"meta\">{e(Path(u['notebook'] or '').name)} · "
                     f"{float(u['seconds'] or 0):.1f} s</p>")
        if u["notebook_error"]:
            parts.append(f"<pre class=\"error\">While the notebook ran: {e(u['notebook_error'])}"
                         "</pre>")
        for x in (x for x in exercises if x.lesson == stem):
            v = by_key.get((x.lesson, x.exercise))
            title = f"{x.exercise}" + (f" ({x.level})" if x.level else "") + \
                (f" — {x.title}" if x.title else "")
            parts.append(f'<section class="exercise"><h3>{e(title)}</h3>')
            if v is None:
                parts.append(f"<p>{_badge('error')} no verdict was recorded.</p></section>")
                continue
            parts.append(f"<p>{_badge(v['status'])} <code>check.{e(v['checker'] or x.checker)}"
                         f"</code> · {float(v['seconds'] or 0):.2f} s</p>")
            if v["failed_subtests"]:
                parts.append("<p>Failed: " + ", ".join(f"<b>{e(s)}</b>"
                                                       for s in v["failed_subtests"]) + "</p>")
            if v["message"]:
                parts.append(f"<pre class=\"error\">{e(v['message'])}</pre>")
            if v["card_html"]:
                parts.append(f'<div class="card">{v["card_html"]}</div>')
            parts.append("</section>")
        parts.append("</section>")
    body = "\n".join(parts)
    return (f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<meta http-equiv=\"Content-Security-Policy\" content=\"{_CSP}\">"
            f"<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
            f"<title>Feedback: {e(student)}</title><style>{_STYLE}</style></head>"
            f"<body>\n{body}\n</body></html>\n")


def write_feedback(folder, student: str, page: str) -> Path:
    """Write one page atomically into ``folder`` (created).

    Parameters
    ----------
    folder : path-like
    student : str
        Names the file (:func:`page_name`).
    page : str
        From :func:`feedback_page`.

    Returns
    -------
    Path
        The page written.
    """
    folder = Path(os.fspath(folder))
    folder.mkdir(parents=True, exist_ok=True)
    return write_text(folder / page_name(student), page)
