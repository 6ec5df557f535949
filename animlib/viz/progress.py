"""A progress bar for long computations: an ipywidgets bar in Jupyter, a text line otherwise.

The computations take a ``progress(done, total)`` callback and know nothing of
widgets (e.g. :func:`animlib.compress.report`); this module builds one::

    rep, clips = compress.report(items, progress=viz.progress_bar())
"""
from __future__ import annotations

import sys
from collections.abc import Callable

__all__ = ["progress_bar"]


def _in_jupyter_kernel() -> bool:
    try:
        from IPython import get_ipython
    except ImportError:
        return False
    ip = get_ipython()
    return ip is not None and "IPKernelApp" in ip.config


def progress_bar(*, description: str = "compress") -> Callable[[int, int], None]:
    """A ``progress(done, total)`` callback that shows how far a computation is.

    In a Jupyter kernel with ipywidgets, an ``IntProgress`` bar is displayed at
    the first call; elsewhere (or without ipywidgets) a line on stderr is
    rewritten, ending with a newline when ``done == total``.

    Parameters
    ----------
    description : str
        Label of the bar or line.

    Returns
    -------
    callable
        ``progress(done, total)`` with ``done`` in ``0 … total`` (ints).

    See Also
    --------
    animlib.compress.report : takes such a callback.
    """
    state: dict = {}

    def text(done: int, total: int) -> None:
        end = "" if done < total else "\n"
        print(f"\r{description} {done}/{total}   ", end=end, file=sys.stderr)

    def update(done: int, total: int) -> None:
        if "show" not in state:
            state["show"] = text
            if _in_jupyter_kernel():
                try:
                    import ipywidgets as widgets
                    from IPython.display import display
                except ImportError:   # no widgets: fall back to text
                    pass
                else:
                    bar = widgets.IntProgress(min=0, max=int(total), description=description)
                    display(bar)

                    def show(d: int, t: int) -> None:
                        bar.max = int(t)
                        bar.value = int(d)
                        bar.description = f"{d}/{t}"
                    state["show"] = show
        state["show"](int(done), int(total))

    return update
