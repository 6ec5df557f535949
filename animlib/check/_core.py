"""The checker engine: cases, sub-tests, running a student's function, the result card.

Nothing here knows about quaternions or curves; the topic modules
(``animlib/check/quaternion.py``, ...) describe their exercises with
:class:`Case` and :class:`SubTest` and turn them into checkers with
:func:`checker`. See the package docstring for a worked example.
"""
from __future__ import annotations

import functools
import math
import warnings
import zlib
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from ..viz._png import encode_png
from . import _card, _guard

__all__ = [
    "Case",
    "SubTest",
    "SubResult",
    "Record",
    "CheckResult",
    "checker",
    "expect",
    "registry",
    "stack_calls",
    "OutputProblem",
    "STATUSES",
]

#: The four verdicts a check can give.
STATUSES = ("passed", "failed", "not attempted", "error")

#: name -> checker function; filled by :func:`checker` when a topic module is imported.
registry: dict[str, Callable] = {}

#: Seconds one call of the student's function may take before it counts as an endless loop.
TIME_LIMIT = 5.0


@dataclass(eq=False)
class Case:
    """One fixed input for the student's function.

    Parameters
    ----------
    args : tuple
        Positional arguments, passed to the student's function (as copies) and
        to the reference.
    label : str
        Where this case is, in words the student understands (shown as
        "worst error ... at <label>").
    kwargs : dict, optional
        Keyword arguments.
    data : dict, optional
        Anything the metric or the picture needs besides the arguments
        (e.g. the ``t`` grid of an interpolation). ``data["rows"]``, a list of
        labels for the first axis of a stacked output (e.g. ``"t = 0.5"``), makes
        a NaN message say where it is.
    """

    args: tuple
    label: str
    kwargs: dict = field(default_factory=dict)
    data: dict = field(default_factory=dict)


def _default_call(fn: Callable, case: Case) -> Any:
    return fn(*case.args, **case.kwargs)


class OutputProblem(Exception):
    """Raised by a sub-test's ``call`` when one output is unusable (wrong shape, None).

    The engine reports its message as the sub-test's problem (a failure, not an error).
    """


def stack_calls(fn: Callable, arg_tuples, shape: tuple, what: str = "call") -> np.ndarray:
    """Call ``fn(*args)`` for each tuple in ``arg_tuples``; stack outputs of shape ``shape``.

    Use it in a :class:`SubTest`'s ``call`` to check a whole grid (e.g. every
    ``t`` of an interpolation) as one case. Each output is checked; a wrong one
    raises :class:`OutputProblem` naming ``what`` (e.g. ``"t = 0.5"``).

    ``what`` may be a list with one description per call.
    """
    outs = []
    for i, args in enumerate(arg_tuples):
        label = what[i] if isinstance(what, (list, tuple)) else f"{what} {i}"
        out = fn(*args)
        a, problem, kind = _as_output(out, shape)
        if kind == "shape":
            raise OutputProblem(f"{problem} for {label}")
        outs.append(a)
    return np.stack(outs) if outs else np.zeros((0,) + tuple(shape))


@dataclass
class SubTest:
    """A named group of cases judged by one metric against one tolerance.

    Parameters
    ----------
    name : str
        What this sub-test checks, e.g. ``"order: p·q, not q·p"``; the name a
        classic wrong answer is caught under.
    cases : list of Case, or callable ``rng -> iterable of Case``
        The inputs; a callable receives a seeded :class:`numpy.random.Generator`.
    metric : callable ``(out, ref, case) -> float or array``
        Error of the student's output ``out`` against the reference output
        ``ref`` (both float arrays of the same shape); an array is reduced with
        ``max``. NaN counts as an infinite error. See :mod:`animlib.check.metrics`.
    tol : float
        The sub-test passes when every case's error is ``<= tol``.
    hint : str
        What to look at when it fails.
    unit : str, optional
        Unit of the metric for display (``"rad"`` also shows degrees). By
        default the metric's ``unit`` attribute, if it has one.
    call : callable ``(fn, case) -> output``, optional
        How to call a function on a case; the default is
        ``fn(*case.args, **case.kwargs)``. Used for both the student's function
        and the reference (e.g. to loop over a ``t`` grid).
    shape : tuple or callable ``case -> tuple``, optional
        The output shape the student must return; by default the reference
        output's shape.
    """

    name: str
    cases: Sequence[Case] | Callable
    metric: Callable
    tol: float
    hint: str = ""
    unit: str | None = None
    call: Callable | None = None
    shape: tuple | Callable | None = None


@dataclass(eq=False)
class Record:
    """What happened on one case: the outputs, the error, the problem if any."""

    subtest: str
    case: Case
    ref: np.ndarray | None
    out: np.ndarray | None
    error: float          # metric value; inf when the output is unusable
    ok: bool
    problem: str = ""     # "raised ...", "returned shape ...", "returned NaN ..."
    kind: str = ""        # "", "not attempted", "exception", "shape", "nan", "forbidden"


@dataclass
class SubResult:
    """The verdict of one sub-test: name, passed, worst error, where, hint."""

    name: str
    passed: bool
    worst: float | None
    where: str
    hint: str
    tol: float
    unit: str = ""
    problem: str = ""

    def worst_text(self) -> str:
        """The worst error with its unit, e.g. ``"0.31 rad (17.8°)"``."""
        return _card.fmt_err(self.worst, self.unit)


class CheckResult:
    """The outcome of ``check.<name>(fn)``.

    Attributes
    ----------
    name : str
        The checker's name (the library function it checks).
    status : str
        ``"passed"``, ``"failed"``, ``"not attempted"`` (the function raised
        ``NotImplementedError``) or ``"error"`` (it raised something else, or the
        checker itself broke).
    passed : bool
        ``status == "passed"``.
    subtests : list of SubResult
        One per named sub-test: ``name``, ``passed``, ``worst``, ``where``,
        ``hint``.
    message : str
        A one-line summary (the exception for "error").
    records : list of Record
        Every case with both outputs, for pictures and tests.
    figure : matplotlib.figure.Figure or None
        The picture when it is a matplotlib figure (2D); built on first access.
    image : numpy.ndarray or None
        The picture as an ``(H, W, 3)`` uint8 RGB array (2D or 3D); built on
        first access. ``None`` when there is nothing to draw (not attempted).
    png : bytes or None
        The picture as PNG.

    In Jupyter the result shows as a card (``_repr_html_``) with the picture
    embedded; ``str(result)`` gives the same as text.
    """

    def __init__(self, name: str, status: str, subtests: list[SubResult],
                 message: str = "", records: list[Record] | None = None,
                 picture: Callable | None = None):
        assert status in STATUSES
        self.name = name
        self.status = status
        self.subtests = subtests
        self.message = message
        self.records = records or []
        self._picture_fn = picture
        self._picture_done = False
        self._figure = None
        self._image = None
        self._png = None
        self.picture_error = ""

    # -- verdict -------------------------------------------------------------
    @property
    def passed(self) -> bool:
        return self.status == "passed"

    def subtest(self, name: str) -> SubResult:
        """The sub-test called ``name`` (exact, else the unique one containing it)."""
        for s in self.subtests:
            if s.name == name:
                return s
        hits = [s for s in self.subtests if name in s.name]
        if len(hits) == 1:
            return hits[0]
        raise KeyError(f"no single sub-test named {name!r} in check.{self.name}: "
                       f"{[s.name for s in self.subtests]}")

    @property
    def failed(self) -> list[str]:
        """Names of the sub-tests that did not pass."""
        return [s.name for s in self.subtests if not s.passed]

    @property
    def worst(self) -> Record | None:
        """The record with the largest error relative to its tolerance, failing ones first."""
        tol = {s.name: s.tol for s in self.subtests}
        cand = [r for r in self.records if r.kind != "not attempted"]
        if not cand:
            return None

        def key(r: Record):
            rel = r.error / tol[r.subtest] if tol.get(r.subtest) else r.error
            return (not r.ok, rel if math.isfinite(rel) else math.inf)

        return max(cand, key=key)

    # -- picture -------------------------------------------------------------
    def _make_picture(self) -> None:
        if self._picture_done:
            return
        self._picture_done = True
        if self._picture_fn is None or self.status == "not attempted":
            return
        if not any(r.out is not None for r in self.records):
            return
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                pic = self._picture_fn(self)
            if pic is None:
                return
            if isinstance(pic, np.ndarray):
                self._image = np.ascontiguousarray(pic[..., :3]).astype(np.uint8)
            else:  # a matplotlib Figure
                self._figure = pic
                from matplotlib.backends.backend_agg import FigureCanvasAgg

                canvas = FigureCanvasAgg(pic)
                canvas.draw()
                self._image = np.asarray(canvas.buffer_rgba())[..., :3].copy()
            self._png = encode_png(self._image)
        except Exception as exc:  # a picture must never break the verdict
            self.picture_error = f"{type(exc).__name__}: {exc}"
            self._figure = self._image = self._png = None

    @property
    def figure(self):
        self._make_picture()
        return self._figure

    @property
    def image(self):
        self._make_picture()
        return self._image

    @property
    def png(self):
        self._make_picture()
        return self._png

    # -- display (animlib/check/_card.py) ------------------------------------
    def _headline(self) -> str:
        return _card.headline(self)

    def __str__(self) -> str:
        return _card.as_text(self)

    __repr__ = __str__

    def _repr_html_(self) -> str:
        return _card.as_html(self)


# -- running -------------------------------------------------------------------

def _copy_arg(a):
    if isinstance(a, np.ndarray):
        return a.copy()
    return a


_exc_text = _guard.exc_text


def _as_output(out, want_shape: tuple, rows=None) -> tuple[np.ndarray | None, str, str]:
    """Convert a student's return value; return (array, problem, kind)."""
    if out is None:
        return None, "returned None (is a `return` missing?)", "shape"
    try:
        raw = np.asarray(out)
        if np.iscomplexobj(raw):
            raise TypeError("complex")
        a = raw.astype(np.float64)
    except (KeyboardInterrupt, _guard.TimeUp, _guard.OuterAlarm):
        raise
    except BaseException:  # str, generator, complex, ragged list, a broken __array__ ...
        kind = type(out).__name__
        return None, f"returned a {kind} that is not an array of real numbers", "shape"
    if a.shape != tuple(want_shape):
        return None, f"returned shape {a.shape}, expected {tuple(want_shape)}", "shape"
    bad = ~np.isfinite(a)
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        what = "NaN" if np.isnan(a[idx]) else "infinity"
        if rows is not None and idx and idx[0] < len(rows):
            at = f" for {rows[idx[0]]}" + (f" at index {list(idx[1:])}" if idx[1:] else "")
        else:
            at = f" at index {list(idx)}" if idx else ""
        return a, f"returned {what}{at}", "nan"
    return a, "", ""


def _run_subtest(st: SubTest, fn: Callable, reference: Callable, rng: np.random.Generator,
                 time_limit: float = TIME_LIMIT, traps: _guard.Traps | None = None
                 ) -> tuple[list[Record], str | None, bool]:
    """Run one sub-test; return its records, a checker-bug message (or None), and whether
    the run must stop (the student's function did not return in time)."""
    call = st.call or _default_call
    traps = traps or _guard.Traps((), None)
    cases = st.cases(rng) if callable(st.cases) else st.cases
    records = []
    for case in cases:
        try:
            with np.errstate(all="ignore"), warnings.catch_warnings():
                warnings.simplefilter("ignore")
                ref = np.asarray(call(reference, case), dtype=np.float64)
        except Exception as exc:  # our bug, not the student's
            return records, (f"the checker's reference failed on {case.label}: "
                             f"{_exc_text(exc)} (a bug in animlib, please report it)"), False
        want = st.shape(case) if callable(st.shape) else (st.shape or ref.shape)
        student_case = Case(tuple(_copy_arg(a) for a in case.args), case.label,
                            {k: _copy_arg(v) for k, v in case.kwargs.items()}, case.data)
        rows = case.data.get("rows")

        def student(sc=student_case, want=want, rows=rows):
            return _as_output(call(fn, sc), want, rows)

        with np.errstate(all="ignore"), warnings.catch_warnings(), traps.trapped() as hits:
            warnings.simplefilter("ignore")
            how, value = _guard.call_limited(student, (), {}, time_limit)
        _guard.repair()  # whatever the call replaced in the library is put back
        if hits:  # it called what the exercise asks the student to write
            records.append(Record(st.name, case, ref, None, math.inf, False,
                                  f"calls {hits[0]} (write it yourself)", "forbidden"))
            continue
        if how == "timeout":
            records.append(Record(st.name, case, ref, None, math.inf, False,
                                  f"did not return within {time_limit:g} s (an endless loop?)",
                                  "exception"))
            return records, None, True
        if how == "raised":
            exc = value
            if isinstance(exc, NotImplementedError):
                records.append(Record(st.name, case, ref, None, math.inf, False,
                                      "raised NotImplementedError", "not attempted"))
            elif isinstance(exc, OutputProblem):
                records.append(Record(st.name, case, ref, None, math.inf, False,
                                      _exc_text(exc).partition(": ")[2]
                                      or "returned an unusable value", "shape"))
            else:
                records.append(Record(st.name, case, ref, None, math.inf, False,
                                      f"raised {_exc_text(exc)}{_guard.student_frame(exc)}",
                                      "exception"))
            continue
        out, problem, kind = value
        if out is None or kind == "nan":  # unusable: the student's answer, not a checker bug
            records.append(Record(st.name, case, ref, out, math.inf, False, problem, kind))
            continue
        try:
            with np.errstate(all="ignore"):
                err = float(np.max(st.metric(out, ref, case)))
        except Exception as exc:
            try:  # the metric refuses the student's output but judges the reference: the
                with np.errstate(all="ignore"):  # output is wrong, not the checker
                    float(np.max(st.metric(ref.copy(), ref, case)))
            except Exception:
                return records, (f"the metric of {st.name!r} failed on {case.label}: "
                                 f"{_exc_text(exc)} (a bug in animlib, please report it)"), False
            records.append(Record(st.name, case, ref, out, math.inf, False,
                                  f"returned a value that cannot be judged ({_exc_text(exc)})",
                                  "shape"))
            continue
        if not math.isfinite(err):
            err = math.inf
        ok = not problem and err <= st.tol
        records.append(Record(st.name, case, ref, out, err, ok, problem, kind))
    return records, None, False


def _summarise(st: SubTest, records: list[Record]) -> SubResult:
    unit = st.unit if st.unit is not None else getattr(st.metric, "unit", "")
    if not records:
        return SubResult(st.name, False, None, "", st.hint, st.tol, unit, "no cases")
    bad = [r for r in records if r.problem]
    worst = max(records, key=lambda r: r.error)
    passed = all(r.ok for r in records)
    if bad:  # a crash, a wrong shape or a NaN is what the student must see first
        where, problem = bad[0].case.label, bad[0].problem
        if len(bad) > 1:
            problem += f" (and on {len(bad) - 1} more case{'s' if len(bad) > 2 else ''})"
    else:
        where, problem = worst.case.label, ""
    hint = "" if bad and bad[0].kind == "forbidden" else st.hint
    return SubResult(st.name, passed, worst.error, where, hint, st.tol, unit, problem)


def run(name: str, fn: Callable, reference: Callable, subtests: Sequence[SubTest],
        picture: Callable | None = None, seed: int | None = None,
        time_limit: float = TIME_LIMIT, forbid: Sequence[str] | None = None) -> CheckResult:
    """Run ``fn`` on every sub-test's cases and judge it; never raises.

    ``seed`` defaults to a stable hash of ``name``, so the cases are the same
    on every run and every machine. A call of ``fn`` that takes longer than
    ``time_limit`` seconds is stopped and reported as an error, so an endless
    loop cannot hang a lesson (:func:`animlib.check._guard.call_limited`); the
    library's own functions are in place while it runs (``_guard.pristine``).
    ``forbid`` names the library functions ``fn`` must not be or call (default: the public
    name of ``reference``; see :func:`checker`).
    """
    if not callable(fn):
        return CheckResult(name, "error", [], f"expected a function, got {type(fn).__name__}")
    try:
        with _guard.pristine():  # the library's own functions, whatever the student replaced
            if _guard.replaced:
                return CheckResult(name, "error", [], (
                    "the library was changed before animlib.check was imported: "
                    + ", ".join(_guard.replaced) + " (restart the kernel, import animlib.check "
                    "first, and do not assign to the library's functions)"))
            try:
                traps = _guard.Traps(forbid, reference)
            except Exception as exc:  # our bug, not the student's
                return CheckResult(name, "error", [], f"the checker failed: {_exc_text(exc)} "
                                   "(a bug in animlib)")
            same = traps.identity(fn)
            if same:  # my_mul = quat.mul
                return CheckResult(name, "failed", [SubResult(
                    st.name, False, None, "", "", st.tol, st.unit or "", f"{same}") for st in
                    subtests], _guard.forbidden_message(same), [], None)
            return _run(name, fn, reference, subtests, picture, seed, time_limit, traps)
    except _guard.OuterAlarm:  # a grader's alarm fell due: its handler decides what follows
        _guard.deliver_outer_alarm()
        return CheckResult(name, "error", [], "stopped by an outer alarm (signal.alarm)")


def _run(name, fn, reference, subtests, picture, seed, time_limit, traps=None) -> CheckResult:
    if seed is None:
        seed = zlib.crc32(name.encode())
    rng = np.random.default_rng(seed)
    records: list[Record] = []
    results: list[SubResult] = []
    try:
        for st in subtests:
            recs, bug, stop = _run_subtest(st, fn, reference, rng, time_limit, traps)
            if bug:
                return CheckResult(name, "error", results, bug, records + recs, picture)
            records += recs
            results.append(_summarise(st, recs))
            if stop:
                return CheckResult(name, "error", results,
                                   f"{recs[-1].problem} on {recs[-1].case.label}",
                                   records, picture)
    except Exception as exc:  # anything else unexpected in the checker itself
        return CheckResult(name, "error", results,
                           f"the checker failed: {_exc_text(exc)} (a bug in animlib)",
                           records, picture)
    kinds = [r.kind for r in records]
    hit = next((r for r in records if r.kind == "forbidden"), None)
    if hit is not None:
        return CheckResult(name, "failed", results, _guard.forbidden_message(
            hit.problem.split(" (")[0]), records, picture)
    if kinds and all(k == "not attempted" for k in kinds):
        return CheckResult(name, "not attempted", results,
                           "not attempted yet: the function raises NotImplementedError "
                           "(write your solution in place of the `raise`)", records, picture)
    exc = next((r for r in records if r.kind in ("exception", "not attempted")), None)
    if exc is not None:
        return CheckResult(name, "error", results, f"{exc.problem} on {exc.case.label}",
                           records, picture)
    status = "passed" if all(s.passed for s in results) else "failed"
    msg = "" if status == "passed" else "failed: " + ", ".join(
        s.name for s in results if not s.passed)
    return CheckResult(name, status, results, msg, records, picture)


def checker(*, reference: Callable, subtests: Sequence[SubTest],
            picture: Callable | None = None, seed: int | None = None,
            name: str | None = None, time_limit: float = TIME_LIMIT,
            forbid: Sequence[str] | None = None):
    """Decorator: turn a documented stub into the checker ``check.<name>``.

    The decorated function's body is never run; its name becomes the checker's
    name and its docstring the checker's documentation (state the calling
    convention there: arguments, shapes, return). The checker is registered so
    that ``animlib.check.<name>`` finds it.

    Parameters
    ----------
    reference : callable
        The library function the student's answer is compared with; it is
        called with the same arguments (through each sub-test's ``call``).
    subtests : sequence of SubTest
        The named sub-tests, in the order the card lists them.
    picture : callable ``CheckResult -> Figure | ndarray | None``, optional
        Draws the reference as a ghost and the student's output coloured by
        error; see :mod:`animlib.check.pictures`.
    seed : int, optional
        Seed of the case generators (default: a hash of the name).
    name : str, optional
        Overrides the function's name.
    time_limit : float, optional
        Seconds one call of the student's function may take (default
        :data:`TIME_LIMIT`).
    forbid : sequence of str, optional
        What the exercise asks the student to write, so the answer must not be it or call it:
        public names (``"animlib.quaternion.mul"``), a class (its constructor), a method
        (``"animlib.clip.Track.sample"``), a module (everything defined in it), a constant
        (found by name in the student's code). A call from the student's code fails the check
        with "this exercise asks you to write it yourself: your function calls ..."; calls
        from inside the library are let through. Default: the public name of ``reference``
        when it is a library function, else nothing; ``()`` forbids nothing.
    """

    def wrap(stub: Callable) -> Callable:
        cname = name or stub.__name__
        old = registry.get(cname)
        if old is not None and old.__module__ != stub.__module__:
            raise ValueError(f"name: check.{cname} is already defined in {old.__module__}; "
                             f"choose another name for the checker in {stub.__module__}")

        @functools.wraps(stub)
        def run_checker(fn: Callable) -> CheckResult:
            return run(cname, fn, reference, subtests, picture, seed, time_limit, forbid)

        run_checker.reference = reference
        run_checker.forbid = None if forbid is None else tuple(forbid)
        run_checker.subtests = list(subtests)
        registry[cname] = run_checker
        return run_checker

    return wrap


def expect(result: CheckResult) -> CheckResult:
    """Return ``result`` if it passed or was not attempted; otherwise raise ``AssertionError``.

    This is the one line a lesson puts under an exercise,
    ``check.expect(check.mul(my_mul))``: the teacher copy (with solutions) must
    pass, the student copy (stubs) reports "not attempted" and runs on, and a
    wrong answer stops the notebook with the card's text (in Jupyter the card
    with its picture is displayed first).
    """
    if not isinstance(result, CheckResult):
        raise TypeError(f"check.expect: expected a CheckResult, got {type(result).__name__}")
    if result.status in ("passed", "not attempted"):
        return result
    try:  # show the card with its picture before the traceback
        from IPython import get_ipython
        from IPython.display import display

        if get_ipython() is not None:
            display(result)
    except Exception:  # noqa: S110 - display is a courtesy only
        pass
    raise AssertionError(str(result))
