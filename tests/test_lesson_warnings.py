"""Matplotlib warnings must not reach the student's screen.

The curve lessons (03–05) draw many 2D figures with an equal aspect ratio; fixing both axis
limits on such axes makes matplotlib print "Ignoring fixed x limits to fulfill fixed data
aspect …" when the figure is drawn. This test runs the code cells of those lessons in this
process (matplotlib's Agg backend, no kernel, nothing shown), draws every figure, and fails
on any warning or log message from matplotlib, naming the lesson and the cell.
"""
from __future__ import annotations

import json
import logging
import os
import warnings
from contextlib import redirect_stdout
from io import StringIO
from pathlib import Path

import pytest

NOTEBOOKS = Path(__file__).resolve().parent.parent / "notebooks"
LESSONS = ["03_hermite.ipynb", "04_catmull_rom_kochanek_bartels.ipynb", "05_arc_length.ipynb"]


class _Collect(logging.Handler):
    def __init__(self):
        super().__init__(logging.WARNING)
        self.records = []

    def emit(self, record):
        self.records.append(record.getMessage())


def _run(code_cells, cwd):
    """Execute cells in one namespace; return [(cell index, message)] of matplotlib warnings."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    handler = _Collect()
    log = logging.getLogger("matplotlib")
    log.addHandler(handler)
    found = []
    namespace = {"__name__": "__lesson__"}
    old = os.getcwd()
    os.chdir(cwd)
    try:
        for index, source in code_cells:
            handler.records.clear()
            with warnings.catch_warnings(record=True) as caught, redirect_stdout(StringIO()):
                warnings.simplefilter("always")
                exec(compile(source, f"cell {index}", "exec"), namespace)
                for num in plt.get_fignums():
                    plt.figure(num).canvas.draw()
                plt.close("all")
            messages = list(handler.records)
            messages += [str(w.message) for w in caught
                         if "matplotlib" in (w.filename or "")
                         or "matplotlib" in str(w.category.__module__)]
            found += [(index, m) for m in messages]
    finally:
        os.chdir(old)
        log.removeHandler(handler)
        plt.close("all")
    return found


def test_the_check_catches_the_aspect_warning():
    cell = ("import matplotlib.pyplot as plt\n"
            "fig, ax = plt.subplots()\n"
            "ax.plot([0, 1], [0, 2]); ax.set_aspect('equal', adjustable='datalim')\n"
            "ax.set(xlim=(0, 1), ylim=(0, 1))\n")
    found = _run([(0, cell)], NOTEBOOKS)
    assert any("Ignoring fixed" in m for _, m in found), found


@pytest.mark.parametrize("name", LESSONS)
def test_no_matplotlib_warnings(name):
    pytest.importorskip("ipywidgets")
    cells = json.loads((NOTEBOOKS / name).read_text(encoding="utf-8"))["cells"]
    code = [(i, "".join(c["source"])) for i, c in enumerate(cells) if c["cell_type"] == "code"]
    found = _run(code, NOTEBOOKS)
    assert not found, "\n".join(f"{name} cell {i}: {m}" for i, m in found)
