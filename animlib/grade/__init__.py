"""Grading a class: the students' lesson notebooks executed safely, their checkers re-run.

``animlib.grade.run`` grades one unit (one student's one lesson): :func:`grade_unit` returns a
:class:`UnitResult` with one :class:`ExerciseVerdict` per exercise of the teacher's lesson.
The class level (command line, gradebook, reports, parallel pool) is built on top of it.
"""
from __future__ import annotations

__all__ = ["ExerciseVerdict", "Limits", "UnitResult", "grade_unit"]


def __getattr__(name: str):
    # on demand: the kernel launcher (animlib.grade._kernel) and the checker processes import
    # this package and must not pay for nbclient
    if name in __all__:
        from . import run

        return getattr(run, name)
    raise AttributeError(f"module 'animlib.grade' has no attribute {name!r}")
