"""Serve notebooks with JupyterLab on 127.0.0.1 and drive Debian's chromium (for the browser tests).

JupyterLab runs with a free port, a random token and throwaway config, runtime, settings and
workspace folders, so nothing of a person's set-up leaks in and nothing is written back.
Chromium is Debian's ``/usr/bin/chromium`` driven by the ``playwright`` package (never
``playwright install``), started with the flags this machine needs (no background networking,
a fresh profile).
"""
from __future__ import annotations

import contextlib
import os
import secrets
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
CHROMIUM = Path("/usr/bin/chromium")
LAUNCH_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
               "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def require_browser() -> None:
    """Skip the calling test when chromium or the playwright package is missing."""
    if not CHROMIUM.exists():
        pytest.skip(f"real-browser check needs Debian's chromium at {CHROMIUM} "
                    "(apt-get install chromium)")
    pytest.importorskip("playwright.sync_api", reason="the playwright pip package is missing")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def jupyterlab(root: Path, tmp: Path, env: dict[str, str]):
    """Run JupyterLab on ``root``; yields ``(base_url, token)`` once it answers.

    ``env`` is the server's (and so the kernels') environment; the repository is put on
    ``PYTHONPATH`` and Jupyter's folders are pointed into ``tmp``.
    """
    env = dict(env)
    for var, sub in [("JUPYTER_CONFIG_DIR", "config"), ("JUPYTER_RUNTIME_DIR", "runtime"),
                     ("JUPYTERLAB_SETTINGS_DIR", "settings"),
                     ("JUPYTERLAB_WORKSPACES_DIR", "workspaces")]:
        env[var] = str(tmp / sub)
    # no "Would you like to get notified about Jupyter news?" toast over the outputs
    notes = tmp / "settings" / "@jupyterlab" / "apputils-extension"
    notes.mkdir(parents=True, exist_ok=True)
    (notes / "notification.jupyterlab-settings").write_text(
        '{"fetchNews": "false", "checkForUpdates": false}')
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO), env.get("PYTHONPATH")]))
    port, token = free_port(), secrets.token_hex(16)
    log_path = tmp / "jupyterlab.log"
    with open(log_path, "w") as log:
        server = subprocess.Popen(
            [sys.executable, "-m", "jupyter", "lab", "--allow-root", "--no-browser",
             "--ServerApp.ip=127.0.0.1", f"--ServerApp.port={port}",
             f"--IdentityProvider.token={token}", f"--ServerApp.root_dir={root}",
             "--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate"],
            env=env, stdout=log, stderr=subprocess.STDOUT, cwd=root)
        base = f"http://127.0.0.1:{port}"
        try:
            deadline = time.monotonic() + 60
            while True:
                try:
                    urllib.request.urlopen(f"{base}/api/status?token={token}", timeout=2)
                    break
                except OSError:
                    if server.poll() is not None or time.monotonic() > deadline:
                        pytest.fail("JupyterLab did not start: " + log_path.read_text()[-2000:])
                    time.sleep(0.3)
            yield base, token
        finally:
            server.terminate()
            try:
                server.wait(15)
            except subprocess.TimeoutExpired:
                server.kill()


def chromium(playwright, profile: Path):
    """A persistent headless chromium context with a fresh profile in ``profile``."""
    return playwright.chromium.launch_persistent_context(
        str(profile), executable_path=str(CHROMIUM), headless=True, args=LAUNCH_ARGS,
        viewport={"width": 1280, "height": 1000})
