"""Run a call in a forked child under a memory limit (``RLIMIT_AS``) and a time limit.

The test process itself is never limited: a loader that asks for gigabytes gets a
``MemoryError`` (or is killed) in the child, which the parent reports as a failure.
"""
from __future__ import annotations

import os
import pickle
import resource
import select
import signal
import time

#: Address space the child may add to what it inherited from the parent.
EXTRA_BYTES = 768 * 2 ** 20


def _vm_size() -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmSize:"):
                return int(line.split()[1]) * 1024
    return 0


def run_limited(fn, *args, timeout: float = 10.0, extra_bytes: int = EXTRA_BYTES):
    """``fn(*args)`` in a forked child; returns ``("ok", value)``, ``("raised", type name,
    message)``, ``("killed", signal)`` or ``("timeout", seconds)``.

    ``value`` is what ``fn`` returned (it must pickle); the child's address space is
    limited to its size at the fork plus ``extra_bytes``.
    """
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # child
        os.close(r)
        try:
            limit = _vm_size() + extra_bytes
            resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
            try:
                out = ("ok", fn(*args))
            except BaseException as exc:  # noqa: BLE001 - reported to the parent
                out = ("raised", type(exc).__name__, str(exc)[:500])
            data = pickle.dumps(out)
        except BaseException as exc:  # noqa: BLE001
            data = pickle.dumps(("raised", type(exc).__name__, "while reporting: " + str(exc)))
        with os.fdopen(w, "wb") as f:
            f.write(data)
        os._exit(0)
    os.close(w)
    chunks, deadline = [], time.monotonic() + timeout
    with os.fdopen(r, "rb") as f:
        while True:
            left = deadline - time.monotonic()
            ready, _, _ = select.select([f], [], [], max(left, 0))
            if not ready:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
                return ("timeout", timeout)
            chunk = os.read(f.fileno(), 1 << 16)
            if not chunk:
                break
            chunks.append(chunk)
    _, status = os.waitpid(pid, 0)
    if os.WIFSIGNALED(status):
        return ("killed", os.WTERMSIG(status))
    return pickle.loads(b"".join(chunks))
