"""Shared pytest set-up: headless rendering and the path to the third-party assets."""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

import pytest

# Off-screen VTK through EGL (Mesa software rendering); skip VTK's X11 attempt.
os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
os.environ.setdefault("PYVISTA_OFF_SCREEN", "true")
# pyvista's trame backends would try to download VTK WASM at run time.
os.environ.setdefault("VTK_WASM_DIR_OVERRIDE", tempfile.mkdtemp(prefix="vtk-wasm-"))

import matplotlib  # noqa: E402

matplotlib.use("Agg")  # unit tests only; notebook kernels choose their own backend

REPO = Path(__file__).resolve().parents[1]
ASSETS = REPO.parent / "shared" / "assets"


@pytest.fixture(scope="session")
def assets() -> Path:
    """The third-party assets folder (``../shared/assets``); skip when it is absent."""
    if not ASSETS.is_dir():
        pytest.skip(f"third-party assets not found at {ASSETS}")
    return ASSETS


def pytest_addoption(parser):
    parser.addoption(
        "--refresh-baselines",
        action="store_true",
        default=False,
        help="image regression: overwrite tests/baseline/*.png with the images drawn now",
    )


def pytest_configure(config):
    if config.getoption("--refresh-baselines", default=False):
        os.environ["ANIMLIB_REFRESH_BASELINES"] = "1"
