"""The checker's defences against the student's code (issue 14 §1).

- :func:`call_limited` runs one call of the student's function under a time limit that the
  student's ``except:`` cannot swallow, catches everything it raises except
  ``KeyboardInterrupt`` (``SystemExit`` too), and leaves an outer ``signal.alarm`` and its
  handler as they were;
- :func:`pristine` puts back the library's own functions while a check runs, so that
  ``animlib.quaternion.mul = my_mul`` cannot turn the student's answer into the reference;
- :func:`exc_text` and :func:`student_frame` describe an exception in words that point at the
  student's line, even when its ``__str__`` raises.

How the time limit is enforced: in the main thread (Unix) a repeating ``SIGALRM`` timer
raises :class:`TimeUp` in the student's code and switches on a trace function that raises it
again on the next line of each student frame that no ``try`` covers (the jump back of a retry
loop, the ``try:`` line itself), so the exception leaves that frame whatever its ``except:``
catches, and then the calling frame, and so on; a profile function switches tracing on again
as each frame is left (a trace function that raises is switched off). In any other thread
there are no signals: a watchdog thread sets the same trace function on the running frames
when the time is up; the call-level tracer and profiler that this needs are on during the
whole call, which slows pure-Python code in that thread somewhat. Neither can stop one long
call into C (``time.sleep(1e6)`` in a thread, a huge ``numpy`` product): that call ends
first. ``os._exit`` and signals the student sends cannot be stopped at all.
"""
from __future__ import annotations

import os
import signal
import sys
import threading
import time
import traceback
import types
from contextlib import contextmanager
from typing import Any, Callable

__all__ = ["TimeUp", "OuterAlarm", "call_limited", "pristine", "exc_text", "student_frame",
           "replaced", "Traps", "ForbiddenCall", "forbidden_message", "public_name"]

#: Seconds between repeated timeouts once the limit has passed.
_REPEAT = 0.05


class TimeUp(BaseException):
    """Raised in the student's call when it runs past the time limit (a BaseException, so that
    ``except Exception`` does not catch it; the tracer re-raises it against ``except:``)."""


class OuterAlarm(BaseException):
    """An outer ``signal.alarm`` (a grader's) fell due during the student's call: the check
    stops and :func:`deliver_outer_alarm` hands the signal to the handler set before it."""


class _Stop:
    """State of one limited call."""

    def __init__(self):
        self.active = True
        self.exc: type[BaseException] | None = None   # what to raise, once due
        self.stop_frame = None                         # the frame of _outcome

    def tracer(self, frame, event, arg):
        """Once due, raise on the next line of the student's code that no ``try`` of its
        frame covers (an ``except:`` handler's loop comes back to one), so the exception
        leaves that frame.

        (Raising switches tracing off; :meth:`profiler` switches it on again as the frame
        is left, for the frame that called it.)
        """
        if not self.active:
            return None
        if self.exc is not None and event == "line" and not _in_try(frame):
            raise self.exc()
        return self.tracer

    def profiler(self, frame, event, arg):
        """Once due, keep the tracer on (every call and return, C calls included)."""
        if self.active and self.exc is not None and sys.gettrace() is None:
            self.trace_stack(frame)
            sys.settrace(self.call_tracer)

    def call_tracer(self, frame, event, arg):
        """The global trace function during the call: nothing until due (it only keeps
        tracing on, so that :meth:`trace_stack` can take effect in running frames)."""
        return self.tracer(frame, event, arg) if self.exc is not None else None

    def trace_stack(self, frame) -> None:
        """Make every student frame from ``frame`` out to the call raise on its next line."""
        chain = []
        while frame is not None and frame is not self.stop_frame:
            chain.append(frame)
            frame = frame.f_back
        if frame is None or not self.active:  # not inside the student's call (any more)
            return
        for f in chain:
            f.f_trace = self.tracer
            f.f_trace_lines = True


_TRY_RANGES: dict = {}


def _in_try(frame) -> bool:
    """Whether the instruction ``frame`` is at lies in a ``try`` (or ``with``) block."""
    code = frame.f_code
    ranges = _TRY_RANGES.get(code)
    if ranges is None:
        try:
            import dis

            ranges = [(e.start, e.end) for e in dis._parse_exception_table(code)]
        except Exception:  # noqa: BLE001 - unknown layout: raise anywhere
            ranges = []
        if len(_TRY_RANGES) > 10_000:
            _TRY_RANGES.clear()
        _TRY_RANGES[code] = ranges
    off = frame.f_lasti
    return any(a <= off < b for a, b in ranges)


def call_limited(fn: Callable, args: tuple, kwargs: dict, seconds: float):
    """Call ``fn(*args, **kwargs)``; return ``("ok", value)``, ``("raised", exc)`` or
    ``("timeout", None)``. ``KeyboardInterrupt`` propagates; so does :class:`OuterAlarm`."""
    stop = _Stop()
    old_trace, old_profile = sys.gettrace(), sys.getprofile()
    try:
        if not seconds:
            return _outcome(fn, args, kwargs, stop)
        if hasattr(signal, "setitimer") and threading.current_thread() is threading.main_thread():
            return _with_alarm(fn, args, kwargs, seconds, stop)
        return _with_watchdog(fn, args, kwargs, seconds, stop)
    finally:
        stop.active = False
        sys.setprofile(old_profile)
        sys.settrace(old_trace)


def _outcome(fn, args, kwargs, stop):
    stop.stop_frame = sys._getframe()
    try:
        return "ok", fn(*args, **kwargs)
    except TimeUp:
        return "timeout", None
    except (OuterAlarm, KeyboardInterrupt):
        raise
    except BaseException as exc:  # SystemExit, GeneratorExit, ... are the student's errors
        return "raised", exc
    finally:
        stop.active = False


def _with_alarm(fn, args, kwargs, seconds, stop):
    start = time.monotonic()
    old_handler = signal.getsignal(signal.SIGALRM)
    old_delay, old_interval = signal.getitimer(signal.ITIMER_REAL)
    outer_due = start + old_delay if old_delay > 0 else None
    deadline = start + seconds

    def on_alarm(signum, frame):
        if not stop.active:
            return
        now = time.monotonic()
        stop.exc = (OuterAlarm if outer_due is not None and now >= outer_due - 1e-3
                    and now < deadline else TimeUp)
        stop.trace_stack(frame)
        sys.setprofile(stop.profiler)
        sys.settrace(stop.call_tracer)  # last: the handler's own lines must not be traced
        raise stop.exc()

    signal.signal(signal.SIGALRM, on_alarm)
    try:
        signal.setitimer(signal.ITIMER_REAL, min(seconds, old_delay) if old_delay > 0
                         else seconds, _REPEAT)
        try:
            return _outcome(fn, args, kwargs, stop)
        except TimeUp:  # raised in the last instant, outside the student's code
            return "timeout", None
    finally:
        stop.active = False
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old_handler)
        if stop.exc is OuterAlarm:  # due now: deliver_outer_alarm, once the check has stopped
            _outer["interval"] = old_interval
        elif outer_due is not None:  # put the grader's alarm back, with the time it has left
            left = outer_due - time.monotonic()
            signal.setitimer(signal.ITIMER_REAL, max(left, 1e-6), old_interval)


def _with_watchdog(fn, args, kwargs, seconds, stop):
    target = threading.get_ident()
    done = threading.Event()

    def watch():
        if done.wait(seconds):
            return
        stop.exc = TimeUp
        while not done.is_set():  # re-arm until the call has returned
            stop.trace_stack(sys._current_frames().get(target))
            done.wait(_REPEAT)

    watchdog = threading.Thread(target=watch, name="animlib.check time limit", daemon=True)
    sys.setprofile(stop.profiler)
    sys.settrace(stop.call_tracer)
    watchdog.start()
    try:
        try:
            return _outcome(fn, args, kwargs, stop)
        except TimeUp:
            return "timeout", None
    finally:
        stop.active = False
        done.set()
        sys.settrace(None)
        sys.setprofile(None)
        watchdog.join()


_outer = {"interval": 0.0}


def deliver_outer_alarm() -> None:
    """Hand an outer alarm that fell due during a check to its own handler, now (and re-arm
    it if it was a repeating timer)."""
    interval, _outer["interval"] = _outer["interval"], 0.0
    if interval > 0:
        signal.setitimer(signal.ITIMER_REAL, interval, interval)
    signal.raise_signal(signal.SIGALRM)


# -- words for an exception -----------------------------------------------------------------

def exc_text(exc: BaseException) -> str:
    """``"ValueError: message"``; never raises (a student's ``__str__`` may)."""
    name = type(exc).__name__
    try:
        msg = str(exc)
    except BaseException as err:  # noqa: BLE001 - anything the student's __str__ raises
        if isinstance(err, KeyboardInterrupt):
            raise
        msg = f"<its message could not be shown: str() raised {type(err).__name__}>"
    return f"{name}: {msg}" if msg else name


_ANIMLIB = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
_STDLIB = os.path.dirname(os.__file__)


def _is_library(filename: str) -> bool:
    f = os.path.abspath(filename) if not filename.startswith("<") else filename
    return (f.startswith(_ANIMLIB + os.sep) or f.startswith(_STDLIB + os.sep)
            or f"{os.sep}site-packages{os.sep}" in f or f"{os.sep}dist-packages{os.sep}" in f)


def student_frame(exc: BaseException, fn: Callable | None = None) -> str:
    """``' (line N in fn)'``: the innermost frame of the student's own code.

    Frames in animlib, numpy or the standard library are skipped, so an error raised by
    ``quat.normalize`` or ``np.cross`` is reported at the student's line that called it.
    When the student's function is itself library code, the innermost frame outside the
    checker is named.
    """
    try:
        tb = [fr for fr in traceback.extract_tb(exc.__traceback__)
              if "animlib/check/" not in fr.filename.replace("\\", "/")]
    except Exception:  # noqa: BLE001 - a traceback we cannot read names no line
        return ""
    for fr in reversed(tb):
        if not _is_library(fr.filename):
            return f" (line {fr.lineno} in {fr.name})"
    return f" (line {tb[-1].lineno} in {tb[-1].name})" if tb else ""


# -- the library as shipped ------------------------------------------------------------------

#: module name -> {attribute: the library's own value} (functions, classes, modules).
_snapshot: dict[str, dict[str, Any]] = {}
#: the same as (module namespace, attribute, value) triples, for a fast pass
_entries: list[tuple[dict, str, Any]] = []
#: "animlib.quaternion.mul (my_mul from __main__)": replaced before we saw it, and not found.
replaced: list[str] = []


def _tracked(v) -> bool:
    return isinstance(v, types.ModuleType) or callable(v)


def _own(v) -> bool:
    mod = getattr(v, "__module__", None) or ""
    return mod == "animlib" or mod.startswith("animlib.")


def _animlib_modules():
    return [(n, m) for n, m in list(sys.modules.items())
            if (n == "animlib" or n.startswith("animlib.")) and isinstance(m, types.ModuleType)]


def _original(name: str):
    """The library's function ``name`` from the module that defines it, or None."""
    found = {id(v): v for mname, m in _animlib_modules()
             for v in [vars(m).get(name)]
             if isinstance(v, (types.FunctionType, type)) and v.__module__ == mname
             and v.__name__ == name}
    return next(iter(found.values())) if len(found) == 1 else None


def refresh() -> None:
    """Record every animlib module not seen yet. A name in its ``__all__`` that holds a
    function defined outside animlib was replaced before: take the library's own instead."""
    for mname, m in _animlib_modules():
        if mname in _snapshot:
            continue
        d = vars(m)
        snap = {k: v for k, v in d.items() if not k.startswith("__") and _tracked(v)}
        for k in getattr(m, "__all__", ()):
            v = d.get(k)
            if isinstance(v, (types.FunctionType, type)) and not _own(v):
                orig = _original(k)
                if orig is None:
                    replaced.append(f"{mname}.{k} ({getattr(v, '__qualname__', v)!s} from "
                                    f"{getattr(v, '__module__', '?')})")
                else:
                    snap[k] = orig
        _snapshot[mname] = snap
        _entries.extend((d, k, v) for k, v in snap.items())


_MISSING = object()


@contextmanager
def pristine():
    """Inside the block every animlib module has its own functions back; afterwards the
    names the student had replaced (or deleted) are as the student left them before."""
    refresh()
    changed = []
    for d, k, v in _entries:
        cur = d.get(k, _MISSING)
        if cur is not v:
            changed.append((d, k, cur))
            d[k] = v
    try:
        yield
    finally:
        repair()
        for d, k, cur in changed:
            if cur is _MISSING:
                d.pop(k, None)
            else:
                d[k] = cur


def repair() -> None:
    """Undo whatever the student's call changed in the library (within :func:`pristine`)."""
    missing = _MISSING
    for d, k, v in _entries:
        if d.get(k, missing) is not v:
            d[k] = v


# -- what the exercise asks the student to write -----------------------------------------------
#
# ``checker(forbid=...)`` names library functions the student's answer must not use. While the
# student's function runs, each of them is a *trap*: its ``__code__`` is swapped for a stub that
# calls a copy of the function (so every way to reach it is caught: ``quat.mul``, the defining
# module, ``from animlib.quaternion import mul`` done before, a closure, ``np.vectorize``), and
# records the call when the caller is the student's code. A caller in animlib (another library
# function, the checker) is let through, and so are numpy and the standard library calling it on
# the student's behalf: the first frame out from the call that is not numpy or the standard
# library decides. The student's function *being* the library function is found by identity.

class ForbiddenCall(Exception):
    """Raised in the student's code where it calls a function the exercise forbids."""


def forbidden_message(what: str) -> str:
    """``"this exercise asks you to write it yourself: your function calls <name>"``."""
    return f"this exercise asks you to write it yourself: your function {what}"


def _trap(*args, **kwargs):
    """The code every trapped library function runs (it is in the library's globals, so it
    finds this module through ``__import__``)."""
    return __import__("animlib.check._guard", fromlist=["_"])._trapped(args, kwargs)


_TRAP_SRC = """
def _make({cells}):
    def _trap(*args, **kwargs):
        if 0:
            ({cells},)
        return __import__("animlib.check._guard", fromlist=["_"])._trapped(args, kwargs)
    return _trap
"""


def _trap_code(code: types.CodeType) -> types.CodeType:
    """A fresh trap code object with as many free variables as ``code`` (``super()`` cells)."""
    n = len(code.co_freevars)
    if n == 0:
        base = _trap.__code__
    else:
        ns: dict = {}
        exec(compile(_TRAP_SRC.format(cells=", ".join(f"c{i}" for i in range(n))), __file__,
                     "exec"), ns)
        base = ns["_make"](*range(n)).__code__
    return base.replace(co_name=code.co_name, co_firstlineno=code.co_firstlineno)


#: id(trap code) -> (the trap code, the original's copy, the forbidden name, the Traps)
_live: dict[int, tuple] = {}
#: traps taken out again, for a call that was already on its way (another thread): the last few
_retired: dict[int, tuple] = {}


def _in_animlib(filename: str) -> bool:
    return os.path.abspath(filename).startswith(_ANIMLIB + os.sep)


def _called_by_student(frame) -> bool:
    """Whether the call comes from the student's code: the first frame out from ``frame``
    that is not numpy or the standard library is outside animlib."""
    while frame is not None:
        f = frame.f_code.co_filename
        if not f.startswith("<") and _in_animlib(f):
            return False
        if not _is_library(f):
            return True
        frame = frame.f_back
    return False


def _trapped(args, kwargs):
    frame = sys._getframe(1)
    key = id(frame.f_code)
    trap_code, clone, name, traps = _live.get(key) or _retired[key]
    caller = frame.f_back
    del frame
    if traps.thread == threading.get_ident() and _called_by_student(caller):
        traps.hits.append(name)
        raise ForbiddenCall(forbidden_message(f"calls {name}"))
    return clone(*args, **kwargs)


def _targets(obj):
    """The Python functions that trapping ``obj`` means (a class: its own ``__init__``)."""
    if isinstance(obj, (staticmethod, classmethod)):
        obj = obj.__func__
    if isinstance(obj, types.MethodType):
        obj = obj.__func__
    if isinstance(obj, property):
        return [f for f in (obj.fget,) if isinstance(f, types.FunctionType)]
    if isinstance(obj, types.FunctionType):
        return [obj]
    if isinstance(obj, type):
        init = vars(obj).get("__init__")
        if isinstance(init, types.FunctionType):
            return [init]
        raise ValueError(f"forbid: class {obj.__qualname__} has no __init__ of its own; "
                         "name its methods instead")
    return []


def _resolve_name(name: str):
    """``"animlib.ik.ccd"`` -> the function (attributes first: a package's name shadows its
    submodule of the same name), importing submodules only where an attribute is missing."""
    import importlib

    parts = name.split(".")
    try:
        obj = importlib.import_module(parts[0])
        for i, p in enumerate(parts[1:], 2):
            try:
                obj = getattr(obj, p)
            except AttributeError:
                obj = importlib.import_module(".".join(parts[:i]))
    except (ImportError, AttributeError):
        raise ValueError(f"forbid: cannot find {name}") from None
    return obj


def public_name(obj) -> str | None:
    """The shortest public ``module.name`` under which animlib offers ``obj``, or None
    (a function of animlib.check, a lambda, a function from elsewhere)."""
    refresh()
    mod = getattr(obj, "__module__", "") or ""
    if not _own(obj) or mod.startswith("animlib.check"):
        return None
    names = [(m, k) for m, snap in _snapshot.items() for k, v in snap.items()
             if v is obj and not k.startswith("_") and not m.startswith("animlib.check")
             and not any(p.startswith("_") for p in m.split("."))]

    def rank(mk):  # exported (__all__) by a package it is defined in, then the shortest
        m, k = mk
        exported = k in getattr(sys.modules.get(m), "__all__", ())
        return (not exported, not (mod + ".").startswith(m + "."), len(m), m)
    if not names:
        return None
    m, k = min(names, key=rank)
    return f"{m}.{k}"


class Traps:
    """The library functions one check forbids (see :func:`forbidding`)."""

    def __init__(self, forbid, reference):
        self.entries: list[tuple[str, Any]] = []  # (name, function to trap)
        self.objects: list[tuple[str, Any]] = []  # (name, what was named): for identity
        if forbid is None:  # the default: the reference, if it is a public library function
            name = public_name(reference)
            forbid = () if name is None else (name,)
        for name in forbid:
            obj = _resolve_name(name)
            if isinstance(obj, types.ModuleType):  # every function and class defined there
                members = [(f"{name}.{k}", getattr(obj, k)) for k in
                           getattr(obj, "__all__", [k for k in dir(obj) if not k.startswith("_")])]
                members = [(n, v) for n, v in members if isinstance(v, (type, types.FunctionType))
                           and (getattr(v, "__module__", "") or "").startswith(obj.__name__)]
            else:
                members = [(name, obj)]
            for n, v in members:
                self.objects.append((n, v))
                try:
                    self.entries += [(n, f) for f in _targets(v)]
                except ValueError:  # a class of a module without an __init__ of its own
                    if v is obj:
                        raise
        self.thread = None
        self.hits: list[str] = []

    def __bool__(self) -> bool:
        return bool(self.objects)

    @property
    def names(self) -> list[str]:
        return [n for n, _ in self.objects]

    def identity(self, fn) -> str | None:
        """``"is <name>"`` / ``"uses <name>"`` when ``fn`` is a forbidden function (also
        through ``functools.partial``, a bound method, ``np.vectorize``, ``__wrapped__``) or
        its code names a forbidden constant (``curves.HERMITE_MATRIX``); else None."""
        codes = {id(t.__code__): n for n, t in self.entries}
        f = fn
        for f in _unwrapped(fn):
            for n, v in self.objects:
                if f is v:
                    return f"is {n}"
            code = getattr(f, "__code__", None)
            if code is not None and id(code) in codes:
                return f"is {codes[id(code)]}"
        consts = [(n, v) for n, v in self.objects if not callable(v)]
        code = getattr(f, "__code__", None)
        if consts and isinstance(code, types.CodeType):
            used = _code_names(code)
            glb = getattr(f, "__globals__", None) or {}
            for n, v in consts:
                if n.rsplit(".", 1)[-1] in used or any(glb.get(u) is v for u in used):
                    return f"uses {n}"
        return None

    @contextmanager
    def trapped(self):
        """Inside the block every forbidden function is a trap that records (and raises
        :class:`ForbiddenCall` at) a call from the student's code in this thread; after it,
        each is exactly as before. Yields the list of names called."""
        self.hits = []
        self.thread = threading.get_ident()
        done = []
        try:
            seen = set()
            for name, fn in self.entries:
                code = fn.__code__
                if id(fn) in seen or id(code) in _live:  # twice, or a check inside a check
                    continue
                seen.add(id(fn))
                clone = types.FunctionType(code, fn.__globals__, fn.__name__, fn.__defaults__,
                                           fn.__closure__)
                clone.__kwdefaults__ = fn.__kwdefaults__
                clone.__qualname__ = fn.__qualname__
                trap = _trap_code(code)
                _live[id(trap)] = (trap, clone, name, self)
                done.append((fn, code, trap))
                fn.__code__ = trap
            yield self.hits
        finally:
            for fn, code, trap in reversed(done):
                fn.__code__ = code
                _retired[id(trap)] = _live.pop(id(trap))
            while len(_retired) > 64:
                del _retired[next(iter(_retired))]
            self.thread = None


def _unwrapped(fn):
    """``fn``, then what it wraps: ``partial.func``, ``__func__``, ``vectorize.pyfunc``,
    ``__wrapped__`` (a student's object whose attributes raise simply ends the chain)."""
    f = fn
    for _ in range(20):
        yield f
        inner = None
        for attr in ("func", "__func__", "pyfunc", "__wrapped__"):
            try:
                inner = getattr(f, attr, None)
            except Exception:  # noqa: BLE001 - the student's __getattr__
                inner = None
            if inner is not None:
                break
        if inner is None or inner is f:
            return
        f = inner


def _code_names(code: types.CodeType) -> set:
    """Every global and attribute name ``code`` and the functions nested in it use."""
    names = set(code.co_names)
    for c in code.co_consts:
        if isinstance(c, types.CodeType):
            names |= _code_names(c)
    return names
