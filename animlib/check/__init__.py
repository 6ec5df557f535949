"""The visual checker: ``check.<name>(student_fn)`` tells a student whether an exercise is right.

Use in a lesson
---------------
One checker per exercise, named after the library function it checks::

    from animlib import check

    def my_mul(p, q):
        \"\"\"Hamilton product of two quaternions (w, x, y, z).\"\"\"
        # BEGIN SOLUTION
        ...
        # END SOLUTION

    check.expect(check.mul(my_mul))

``check.mul(my_mul)`` runs ``my_mul`` on fixed, seeded cases (the hard ones
included) and compares it with the library (``animlib.quaternion.mul``). It
never raises and returns a :class:`CheckResult`: ``.passed``, ``.status``
(``"passed"``, ``"failed"``, ``"not attempted"``, ``"error"``) and
``.subtests`` (each with ``name``, ``passed``, ``worst``, ``where``,
``hint``). In Jupyter it shows as a card with ✓/✗ per sub-test and a picture;
``print(result)`` gives the same as text; ``result.figure`` / ``result.image``
/ ``result.png`` give the picture. **The verdict comes from the data, never
from the picture.**

**The lesson pattern** is the one line ``check.expect(check.<name>(my_fn))``
as the last line of a cell: :func:`expect` returns the result (so the card
shows) when it passed *or* was not attempted, and raises ``AssertionError``
(after showing the card) otherwise. So the teacher copy (solutions in place)
must pass in CI, and the student copy (``python -m animlib.lessons.student``, every
solution replaced by ``raise NotImplementedError``) runs to the end with every
check "not attempted".

Calling convention: the checker calls the student's function **once per case**
with single items (e.g. quaternions of shape ``(4,)``, numpy arrays, copies),
so a function written for one case and a vectorised one both work. Each
checker's docstring states its arguments, shapes and return.

Verdicts: a function that raises ``NotImplementedError`` on every case is "not
attempted"; any other exception is "error", shown with its message, the line
and the case that triggered it; a wrong shape, ``None`` or NaN fails the
sub-test and is named as such.

Add a checker in a few lines
----------------------------
Put it in a topic module here, e.g. ``animlib/check/curves.py``; every public
module in this package is imported on first use of an unknown name, and the
:func:`checker` decorator registers the checker, so nothing else needs editing.
You need a reference (the library function), a seeded case generator, a metric
(:mod:`animlib.check.metrics`) and a picture (:mod:`animlib.check.pictures`)::

    import numpy as np
    from animlib import curves
    from animlib.check import Case, SubTest, checker, metrics, pictures

    def _grid(rng):                                   # seeded cases
        return [Case((t,), f"t = {t:g}") for t in np.linspace(0, 1, 5)] + \\
               [Case((t,), "random t") for t in rng.random(3)]

    @checker(
        reference=curves.hermite_basis,               # same arguments as the student's
        subtests=[SubTest("F0..F3 on a t grid", _grid, metrics.close, tol=1e-9,
                          hint="F0 = 2t³ − 3t² + 1, ...")],
        picture=pictures.series(lambda r: (np.arange(4), r.ref, r.out),
                                xlabel="basis function", ylabel="value"),
    )
    def hermite_basis(fn):
        \"\"\"Check ``fn(t) -> (4,)``: the Hermite basis F0..F3 at a float ``t``.\"\"\"

Then ``check.hermite_basis(my_basis)`` works. A metric is any function
``(out, ref, case) -> float or array`` (the maximum is taken; NaN counts as
infinite) with an optional ``unit`` attribute; ready ones: ``rotation_angle``
(q ≡ −q), ``unit_norm``, ``close``, ``relative``, ``distance`` (points),
``matrix_rotation_angle``, ``orthonormality``, and the array helpers ``angle_error``,
``norm_error``, ``abs_error``, ``limit_violation`` (e.g. joint limits). A
:class:`SubTest` can also take ``call=(fn, case) -> output`` to call the
function differently (e.g. once per ``t`` of a grid, stacking the outputs),
``shape=`` for the expected output shape (default: the reference's), and a
``Case`` carries ``data={...}`` for the metric or picture. Name each sub-test
after what it checks, so the classic wrong answer fails under a telling name
("order: p·q, not q·p", "shortest path", "unit norm"). Pictures come from
factories: ``pictures.series`` (1D against a parameter), ``pictures.points_2d``
(2D points), ``pictures.frames_3d`` (arrows per case, pyvista off-screen); each
draws the reference as a grey ghost, yours coloured by error (green = within
tolerance, red = far off) and marks the worst case. For a custom picture, take
``pictures.new_figure``, ``pictures.pick`` and ``pictures.error_colour``.
Checker names are global: a name already taken by another topic module is a
``ValueError`` at import. Keep a checker call under
~2 s including the picture; pictures are only built when displayed.

Each call of the student's function is limited to ``time_limit`` seconds
(``checker(..., time_limit=)``, default 5 s), so an endless loop is reported as
an error instead of hanging the lesson, whatever the student's code catches
(``except:`` included). In the main thread on Unix a ``SIGALRM`` timer stops it
(an outer ``signal.alarm`` and its handler are put back as they were); in any
other thread a watchdog does. Anything the student's code raises (``SystemExit``
from ``sys.exit()`` too) becomes an error card naming the student's line; only
``KeyboardInterrupt`` goes through. While a check runs, the library's functions
are its own: ``animlib.quaternion.mul = my_mul`` does not change the reference
(see ``animlib/check/_guard.py``).

An exercise asks the student to *write* a function, so the answer must not be the library's
(``my_mul = quat.mul``) or call it: ``checker(..., forbid=("animlib.quaternion.mul", ...))``
names what is off limits — functions, classes (their constructor), methods
(``"animlib.clip.Track.sample"``), whole modules (``"animlib.compress"``) and constants (found
by name in the student's code). The default is the public name of ``reference`` when it is a
library function, else nothing; a checker whose reference is a wrapper states ``forbid=``
(``()`` for none; tests/test_check_forbid.py insists). While the student's function runs each
forbidden function is a trap, however the student reached it (``quat.mul``,
``from animlib.quaternion import mul``, ``np.vectorize``): a call from the student's code fails
the check with "this exercise asks you to write it yourself: your function calls
animlib.quaternion.mul", while calls from inside animlib (``quat.normalize`` using it, the
checker) go through. Allow a helper the lesson offers by leaving it out of ``forbid``.

Available checkers: :func:`available` lists them. Quaternions (lessons 01–02):
``mul``, ``conj``, ``from_axis_angle``, ``rotate``, ``to_matrix``, ``from_matrix``,
``slerp``, ``nlerp``, ``composed_angle``, ``lerp_half``, ``quat_pow``; rotation
matrices: ``matrix_2d``, ``matrix_3d``; curves (03–05): ``hermite_basis``,
``hermite_basis_derivative``, ``hermite_midpoint``, ``hermite_on_interval``,
``cr_tangents``, ``kb_tangents``,
``kb_nonuniform``, ``ease_in_out_speed``, ``equal_arc_length``, ``arc_length_newton``
(the five new ones and ``cr_tangents`` in ``curve_exercises``); skeletons and
clips (06–07): ``chain_fk``, ``forward_kinematics``, ``sample_linear``; blending
and compression (08–09): ``lerp_pose``, ``difference_pose``, ``quantize_channel``,
``smallest_three``, ``fewest_bits``;
inverse kinematics (10–11): ``elbow_angle``, ``two_bone_2d``,
``pole_elbow``, ``ccd_update``, ``dls_step``, ``ccd_chain``; skinning (12–13):
``lbs``, ``dqs_blend``; the capstone (14, in ``capstone``): ``stance_weight``,
``pelvis_offset``, ``costliest_stage``.
"""
from __future__ import annotations

import importlib
import pkgutil

from . import metrics, pictures
from ._core import (
    STATUSES,
    Case,
    CheckResult,
    OutputProblem,
    Record,
    SubResult,
    SubTest,
    checker,
    expect,
    registry,
    stack_calls,
)

__all__ = [
    "Case",
    "SubTest",
    "SubResult",
    "Record",
    "CheckResult",
    "checker",
    "expect",
    "stack_calls",
    "OutputProblem",
    "available",
    "metrics",
    "pictures",
    "STATUSES",
]

_HELPERS = {"metrics", "pictures"}
_loaded = False
#: topic module -> the error that stopped its import (shown when a checker is missing)
import_errors: dict[str, str] = {}


def _load_topics() -> None:
    """Import every topic module of this package once (they register their checkers)."""
    global _loaded
    if _loaded:
        return
    _loaded = True
    for mod in pkgutil.iter_modules(__path__):
        if mod.name.startswith("_") or mod.name in _HELPERS:
            continue
        try:
            importlib.import_module(f"{__name__}.{mod.name}")
        except Exception as exc:  # one broken topic must not hide the others
            import_errors[mod.name] = f"{type(exc).__name__}: {exc}"


def available() -> list[str]:
    """Names of all checkers, sorted."""
    _load_topics()
    return sorted(registry)


def __getattr__(name: str):
    if name.startswith("__"):
        raise AttributeError(name)
    if name not in registry:
        _load_topics()
    if name in registry:
        return registry[name]
    msg = f"animlib.check has no checker {name!r}; available: {available()}"
    if import_errors:
        msg += f"; topic modules that failed to import: {import_errors}"
    raise AttributeError(msg)


def __dir__():
    return sorted(set(globals()) | set(available()))


def _bind_references() -> None:
    """Import every topic module now, with the library's own functions in place, so that a
    student who assigns ``animlib.quaternion.mul = my_mul`` later cannot become the reference
    (each check also puts the library's functions back while it runs: ``_guard.pristine``)."""
    from . import _guard

    with _guard.pristine():
        _load_topics()
        _guard.refresh()


_bind_references()
