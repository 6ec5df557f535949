"""The builder's progress on a terminal: a bar per stage (lessons, then frames).

On a terminal the bar line is rewritten in place and each finished lesson prints
a line above it with the seconds it took; elsewhere (a log file, CI) each step
prints one plain line.  :func:`animlib.viz.progress_bar` is the notebook-side
counterpart (a widget in a kernel); the builder runs outside any kernel and wants
the per-lesson lines, hence this small one.
"""
from __future__ import annotations

import sys
import time

__all__ = ["Progress"]


class Progress:
    """A stage's bar: ``stage(name, total)``, then ``step(text)`` per finished item.

    ``tick(note)`` redraws it between steps (the clock, what is running).

    Parameters
    ----------
    stream : file, optional
        Default ``sys.stderr``.
    width : int
        Characters of the bar.
    enabled : bool
        ``False``: print nothing.
    """

    def __init__(self, stream=None, *, width: int = 28, enabled: bool = True):
        self.stream = sys.stderr if stream is None else stream
        self.width = int(width)
        self.enabled = bool(enabled)
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.name, self.total, self.done, self.t0 = "", 0, 0, time.perf_counter()
        self.note = ""

    def stage(self, name: str, total: int) -> None:
        """Start a stage of ``total`` items (a bar at 0)."""
        self.name, self.total, self.done, self.t0 = name, int(total), 0, time.perf_counter()
        self.note = ""
        self._bar()

    def _line(self) -> str:
        frac = self.done / self.total if self.total else 1.0
        full = int(round(frac * self.width))
        note = f"  {self.note}" if self.note else ""
        return (f"{self.name:<8} [{'#' * full}{'.' * (self.width - full)}] "
                f"{self.done}/{self.total}  {time.perf_counter() - self.t0:6.1f} s{note}")[:160]

    def _bar(self) -> None:
        if self.enabled and self.tty:
            print(f"\r\x1b[K{self._line()}", end="", file=self.stream, flush=True)

    def tick(self, note: str = "") -> None:
        """Redraw the bar (the clock moves) with ``note`` (e.g. what is running now)."""
        self.note = note
        self._bar()

    def step(self, text: str | None = None, n: int = 1) -> None:
        """``n`` more items done; ``text`` (e.g. ``"03_hermite.ipynb  21.4 s"``) is printed."""
        self.done = min(self.total, self.done + int(n))
        if not self.enabled:
            return
        if self.tty:
            if text:
                print(f"\r\x1b[K  {text}", file=self.stream)
            self._bar()
            if self.done >= self.total:
                print(file=self.stream, flush=True)
        elif text or self.done >= self.total:
            extra = f"  {text}" if text else ""
            print(f"{self.name} {self.done}/{self.total}{extra}", file=self.stream, flush=True)
