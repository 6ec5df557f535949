"""Pytest set-up for every test: headless rendering, the baseline-refresh option.

Real data (CMU takes, glTF characters) comes from the package itself: ``animlib.data``.
"""
from __future__ import annotations

import os
from pathlib import Path

from animlib.viz._headless import configure  # the standard library only: no VTK yet

# Off-screen VTK through EGL (Mesa software rendering), every 3D view a picture, and an
# empty VTK WASM folder (pyvista's trame backend would download it at run time).
configure(off_screen=True)

import matplotlib  # noqa: E402

matplotlib.use("Agg")  # unit tests only; notebook kernels choose their own backend

REPO = Path(__file__).resolve().parents[1]


def pytest_addoption(parser):
    parser.addoption(
        "--refresh-baselines",
        action="store_true",
        default=False,
        help="image regression: overwrite tests/baseline/*.png with the images drawn now; "
        "every figure test then fails (refreshed, nothing compared): re-run to compare",
    )


def pytest_configure(config):
    if config.getoption("--refresh-baselines", default=False):
        os.environ["ANIMLIB_REFRESH_BASELINES"] = "1"
