"""Execute a student's notebook in a confined kernel and take the exercise functions from it.

The second step of :func:`animlib.grade.run.grade_unit` (see its module docstring): nbclient
drives a kernel started through :mod:`animlib.grade._kernel` (confined by
:mod:`animlib.grade.sandbox`) over Unix sockets; the outputs are capped, each cell has a time
limit and the notebook one in all; after each cell that binds an exercise's function name the
grader runs its own snapshot cell, which sends the functions back cloudpickled (by value).
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .run import Limits

__all__ = ["Run", "execute", "SNAPSHOT_MIME", "MAX_PICKLE_BYTES", "MAX_MESSAGE_BYTES",
           "GRACE_SECONDS", "SNAPSHOT_SECONDS"]

#: MIME type of the grader's own output cell that carries the pickled functions
SNAPSHOT_MIME = "application/vnd.animlib.grade-snapshot+json"
#: the largest pickle of one function the grader accepts, bytes
MAX_PICKLE_BYTES = 16 * 2**20
#: the largest message the grader takes from a kernel, bytes (ZeroMQ drops the connection on a
#: larger one: a single huge print cannot fill the grader's memory)
MAX_MESSAGE_BYTES = 64 * 2**20
#: seconds a kernel has to answer after a timed-out cell was interrupted
GRACE_SECONDS = 10.0
#: seconds the grader's snapshot of the functions may take (not part of the notebook's time)
SNAPSHOT_SECONDS = 60.0
KERNEL_NAME = "animlib-grade"

_SNAPSHOT_CODE = """\
def __animlib_grade_snapshot(names, limit):
    import base64, cloudpickle
    from IPython.display import display
    out = {}
    g = globals()
    for n in names:
        if n not in g:
            out[n] = {"missing": True}
            continue
        try:
            b = cloudpickle.dumps(g[n], protocol=4)
        except BaseException as e:
            out[n] = {"error": (type(e).__name__ + ": " + str(e))[:500]}
            continue
        if len(b) > limit:
            out[n] = {"error": "its pickle has %d bytes, more than the grader takes (%d): does "
                               "it use a large global?" % (len(b), limit)}
            continue
        out[n] = {"pickle": base64.b64encode(b).decode("ascii")}
    for n, entry in out.items():  # one message each: none larger than the grader accepts
        display({__MIME__: {n: entry}}, raw=True)
try:
    __animlib_grade_snapshot(__NAMES__, __LIMIT__)
finally:
    del __animlib_grade_snapshot
"""


def _client_class():
    import zmq.asyncio
    from jupyter_client import AsyncKernelManager
    from jupyter_client.kernelspec import KernelSpecManager
    from nbclient import NotebookClient

    class Manager(AsyncKernelManager):
        """A kernel manager whose clients refuse messages over a size."""

        max_message: int = MAX_MESSAGE_BYTES
        contexts: list = []

        def client(self, **kw):
            ctx = zmq.asyncio.Context()
            ctx.setsockopt(zmq.MAXMSGSIZE, int(self.max_message))
            self.contexts.append(ctx)
            kw["context"] = ctx
            return super().client(**kw)

    class Client(NotebookClient):
        """nbclient with our kernel spec, capped outputs and a timeout flag."""

        def __init__(self, nb, *, spec_dir: Path, connection_file: Path, output_bytes: int,
                     **kw):
            super().__init__(nb, **kw)
            self._spec_dir, self._connection_file = spec_dir, connection_file
            self.contexts: list = []          # the clients' ZeroMQ contexts, closed at the end
            self.output_cap, self.output_kept, self.truncated = output_bytes, 0, False
            self.ours, self.timed_out, self.cell_timeout = False, False, None
            self.errors: list[tuple[int, str]] = []
            self.timeout_func = lambda cell: self.cell_timeout
            self.on_cell_error = self._on_error

        def create_kernel_manager(self):
            ksm = KernelSpecManager(kernel_dirs=[str(self._spec_dir)], ensure_native_kernel=False)
            # ZeroMQ over Unix sockets in the kernel's own folder: the kernel needs no TCP
            # port, so the sandbox can refuse it every TCP connection
            self.km = Manager(kernel_name=KERNEL_NAME, kernel_spec_manager=ksm,
                              connection_file=str(self._connection_file), transport="ipc",
                              ip=str(self._connection_file.with_name("zmq")))
            self.km.contexts = self.contexts
            self.km.max_message = max(MAX_MESSAGE_BYTES, 2 * self.output_cap)
            return self.km

        def _on_error(self, cell, cell_index, execute_reply):
            if not self.ours:
                c = execute_reply.get("content", {})
                self.errors.append((cell_index, f"{c.get('ename', '?')}: {c.get('evalue', '')}"))

        def output(self, outs, msg, display_id, cell_index):
            if not self.ours:
                content = msg.get("content", {})
                if "[output cut after " in str(content.get("text", "")):  # by the kernel
                    self.truncated = True
                size = len(json.dumps(content, default=str))
                if self.output_kept + size > self.output_cap:
                    self.truncated = True
                    return None
                self.output_kept += size
            return super().output(outs, msg, display_id, cell_index)

        async def _async_handle_timeout(self, timeout, cell=None):
            self.timed_out = True
            return await super()._async_handle_timeout(timeout, cell)

    return Client


@dataclass
class Run:
    """What executing the notebook left: the functions' snapshots and what went wrong."""

    snapshots: dict = field(default_factory=dict)   # name -> {"pickle"|"missing"|"error"}
    problems: list = field(default_factory=list)    # lines of the notebook_error
    stopped: str = ""                               # why the notebook did not run to the end
    unreadable: bool = False                        # ... because it could not even be read


def _write_spec(spec_dir: Path, limits: Limits, writable: list[Path]) -> None:
    argv = [sys.executable, "-m", "animlib.grade._kernel", "--memory-mb", str(limits.memory_mb),
            "--output-bytes", str(limits.output_bytes)]
    for w in writable:
        argv += ["--writable", str(w)]
    argv += ["--", "-f", "{connection_file}", "--HistoryManager.enabled=False"]
    d = spec_dir / KERNEL_NAME
    d.mkdir(parents=True)
    (d / "kernel.json").write_text(json.dumps({
        "argv": argv, "display_name": "animlib grader", "language": "python",
        "interrupt_mode": "signal"}), encoding="utf-8")


def execute(cells: list[str], numbers: list[int], names: tuple[str, ...], tmp: Path,
             limits: Limits) -> Run:
    """Run ``cells`` in a fresh confined kernel, snapshot ``names`` as they are defined.

    Parameters
    ----------
    cells : list of str
        The student's code cells, in notebook order.
    numbers : list of int
        The cells' indices in the student's notebook (for the messages), ``len(cells)``.
    names : tuple of str
        The exercise functions to carry out of the kernel (cloudpickle, by value), each
        snapshotted right after the cell that binds it.
    tmp : Path
        The unit's private folder: the kernel works in ``tmp/work`` with ``HOME`` in ``tmp/home``.
    limits : Limits
        Time per cell and per notebook, memory and output caps.

    Returns
    -------
    Run
        What happened: a snapshot per name (the pickled function, or why there is none), the
        problems met, and why the notebook stopped early (if it did).
    """
    import nbformat
    from jupyter_core.utils import run_sync
    from nbclient.exceptions import DeadKernelError

    from .exercises import top_level_names
    from .sandbox import child_env

    work, home = tmp / "work", tmp / "home"
    run = Run()
    env = child_env(home)
    _write_spec(tmp / "kernels", limits, [work, home])
    # the cells, then one slot where the grader's own code cells go (nbclient stores each cell
    # it runs back into the notebook by index)
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(s) for s in cells + [""]])
    client = _client_class()(
        nb, spec_dir=tmp / "kernels", connection_file=home / "connection.json",
        output_bytes=limits.output_bytes, allow_errors=True, interrupt_on_timeout=True,
        error_on_timeout={"ename": "CellTimeoutError", "evalue": "time limit", "traceback": []},
        iopub_timeout=GRACE_SECONDS, shutdown_kernel="immediate", kernel_name=KERNEL_NAME,
        startup_timeout=max(60, int(limits.cell_seconds)))
    deadline = time.monotonic() + limits.notebook_seconds
    lost = (f"(no answer from the kernel: an output over "
            f"{max(MAX_MESSAGE_BYTES, 2 * limits.output_bytes)} bytes cuts its channel)")
    pgid = None
    alive = True

    def ours(source: str, seconds: float):
        """Run the grader's own code in the kernel; the cell, or None if it timed out."""
        cell = nbformat.v4.new_code_cell(source)
        client.ours, client.timed_out, client.cell_timeout = True, False, seconds
        try:
            client.execute_cell(cell, len(cells), store_history=False)
        finally:
            client.ours = False
        return None if client.timed_out else cell

    def snapshot(wanted) -> bool:
        code = (_SNAPSHOT_CODE.replace("__MIME__", repr(SNAPSHOT_MIME))
                .replace("__NAMES__", repr(tuple(wanted)))
                .replace("__LIMIT__", str(MAX_PICKLE_BYTES)))
        cell = ours(code, SNAPSHOT_SECONDS)
        if cell is None:
            return False
        got = set()
        for out in cell.outputs:
            data = out.get("data", {}).get(SNAPSHOT_MIME)
            if isinstance(data, dict):
                for n in wanted:
                    entry = data.get(n)
                    if isinstance(entry, dict):
                        got.add(n)
                        if not (entry.get("missing") and n in run.snapshots):
                            run.snapshots[n] = dict(entry)
        return got >= set(wanted)   # all came through: the output channel works

    try:
        with client.setup_kernel(env=env, cwd=str(work), stdout=subprocess.DEVNULL,
                                 stderr=subprocess.DEVNULL, stdin=subprocess.DEVNULL):
            pgid = getattr(client.km.provisioner, "pgid", None)
            for k, src in enumerate(cells):
                at = numbers[k]
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    run.stopped = (f"the notebook's time limit ({limits.notebook_seconds:g} s) "
                                   f"was reached before cell {at}")
                    break
                client.timed_out = False
                client.cell_timeout = min(limits.cell_seconds, remaining)
                try:
                    client.execute_cell(nb.cells[k], k)
                except DeadKernelError:
                    alive = False
                    run.stopped = (f"the kernel died in cell {at} (sys.exit in a thread, "
                                   "os._exit, a crash, or memory exhausted)")
                    break
                if client.timed_out:
                    why = ("the notebook's time limit" if client.cell_timeout < limits.cell_seconds
                           else "the cell time limit")
                    run.problems.append(f"cell {at}: stopped after {client.cell_timeout:.3g} s "
                                        f"({why})")
                    if ours("pass", GRACE_SECONDS) is None:  # the interrupt did not stop it
                        alive = False
                        run.stopped = (f"cell {at} did not stop when interrupted after "
                                       f"{client.cell_timeout:.3g} s; the kernel was ended")
                        break
                    if why == "the notebook's time limit":
                        run.stopped = (f"the notebook's time limit "
                                       f"({limits.notebook_seconds:g} s) was reached in cell {at}")
                        break
                if not client.kc or not run_sync(client.km.is_alive)():
                    alive = False
                    run.stopped = f"the kernel ended in cell {at} (exit() or quit()?)"
                    break
                bound = top_level_names(src)
                wanted = [n for n in names if bound is None or n in bound]
                if wanted and not snapshot(wanted):
                    alive = False
                    run.stopped = f"the grader could not read the functions after cell {at} {lost}"
                    break
            if alive and not snapshot(names):
                run.stopped = run.stopped or (
                    f"the grader could not read the functions at the end of the notebook {lost}")
            if not alive:
                try:
                    run_sync(client.km.shutdown_kernel)(now=True)
                except Exception:  # noqa: BLE001, S110 - already gone
                    pass
    except DeadKernelError:
        run.stopped = run.stopped or "the kernel died"
    except Exception as exc:  # noqa: BLE001 - kernel failed to start, ...: the unit's error
        run.stopped = run.stopped or f"the notebook could not be run: {type(exc).__name__}: {exc}"
    finally:
        if pgid:
            try:
                os.killpg(pgid, signal.SIGKILL)  # whatever the notebook started, with it
            except (ProcessLookupError, PermissionError):
                pass
        for ctx in client.contexts:
            ctx.destroy(linger=0)
    if client.truncated:
        run.problems.append(f"its output was cut at {limits.output_bytes} bytes")
    for k, text in [(numbers[i] if i < len(numbers) else i, t) for i, t in client.errors[:3]]:
        run.problems.append(f"cell {k} raised {text.splitlines()[0][:300] if text else '?'}")
    if len(client.errors) > 3:
        run.problems.append(f"... and {len(client.errors) - 3} more cells raised")
    return run
