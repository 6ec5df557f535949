"""Publish the lessons as a static HTML site that works in a browser with no server.

Usage (from the repository root)::

    python -m animlib.lessons.site notebooks/ site/ [--workers N]

executes every lesson ``notebooks/*.ipynb`` top to bottom in a fresh headless
kernel (off-screen VTK, pyvista's ``static`` backend, ``ANIMLIB_SITE=1``), ``N`` at
a time, exports each one with nbconvert's HTML exporter and writes

- ``site/index.html`` -- the exported ``00_index.ipynb`` followed by a generated
  list of every lesson in the site;
- ``site/NN_topic.html`` -- one page per lesson (pictures embedded);
- ``site/assets/`` -- the published sliders' frames (``<sha256[:16]>.png``, one
  file per distinct frame, shared by every page), the scenes' files and one small
  script, ``animlib-site.js``.

A page loads nothing from elsewhere: formulas are MathML typeset at build time
(:mod:`.formulas`, latex2mathml), the stock template's CDN scripts are gone
(:mod:`.pages`), and each slider view is a strip of frames the reader scrubs with a
range input, its label following (:mod:`.strips`; the view makes the strip,
:meth:`animlib.viz.SliderBase.strip`).  Other widgets become what they last showed
(:mod:`.widgets`): the output of an ``interact`` its figure, an ipympl canvas its
last image, a slider a line with its label and value.  HTML outputs (the checker's
cards) are kept as they are: the exporter's sanitiser stays off, which is right for
lessons the teacher wrote and executed, not for untrusted notebooks.

Links between lessons (``01_rotations.ipynb#Section``) are rewritten to the pages
(``01_rotations.html#Section``; links to ``00_index.ipynb`` go to ``index.html``).
Local files that a page refers to (an image next to the notebooks) are copied into
the site; only files inside the source folder are read. :func:`check_links` lists
every internal link of a built site that does not resolve (missing page, missing
file, or a ``#fragment`` with no matching ``id``); :func:`external_requests` what a
page would fetch from elsewhere.

The site-mode protocol (views ↔ builder): in site mode a view displays, besides its
``image/png``, a :data:`STRIP_MIME` bundle ``{"frames": [PNG base64, ...], "labels":
[HTML, ...], "slider": {"name", "values", "readouts", "index"}, "alt"}`` and/or a
:data:`SCENE_MIME` bundle (``animlib.viz.scene``), which
``animlib.lessons.site_scenes.render_scene(bundle, assets)`` turns into HTML.
"""
from .build import LessonFailed, SiteReport, build_site, default_workers, kernel_env, main
from .pages import INDEX_STEM, check_links, external_requests, find_lessons, page_name
from .widgets import SCENE_MIME, STRIP_MIME, WIDGET_STATE, WIDGET_VIEW, staticise_widgets

__all__ = ["build_site", "check_links", "external_requests", "find_lessons", "page_name",
           "kernel_env", "default_workers", "staticise_widgets", "to_mathml",
           "notebook_formula_errors", "FormulaError", "LessonFailed", "SiteReport", "main",
           "INDEX_STEM", "WIDGET_VIEW", "WIDGET_STATE", "STRIP_MIME", "SCENE_MIME"]


def __getattr__(name: str):
    # the formula tools import nbconvert's markdown parser: only when asked for
    if name in ("FormulaError", "notebook_formula_errors", "to_mathml"):
        from . import formulas

        return getattr(formulas, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
