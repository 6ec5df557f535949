"""The lessons' own tools: procedural subjects, student copies and workspace, the published site.

- :mod:`animlib.lessons.models` — procedural subjects the lessons use: a humanoid, an arm chain,
  cyclic clips (walk, run, strafes, aim, wave) and skinned test meshes;
- :mod:`animlib.lessons.student` — student copies of the lessons, every solution replaced by a stub
  (``python -m animlib.lessons.student SRC DEST``);
- :mod:`animlib.lessons.workspace` — the student workspace that ``bash dev lessons`` prepares and
  that never overwrites a student's work (``python -m animlib.lessons.workspace``);
- :mod:`animlib.lessons.site` — the lessons as a static HTML site
  (``python -m animlib.lessons.site SRC DEST``).

This is the presentation layer: nothing in the core imports it. The submodules are imported on
demand (``from animlib.lessons import models``); ``student``, ``workspace`` and ``site`` need the
``lessons`` extra (nbformat, nbconvert, nbclient).
"""
__all__ = ["models", "student", "workspace", "site"]
