"""The grader's kernel launcher: confine this process, then become an IPython kernel.

``python -m animlib.grade._kernel --memory-mb N --writable DIR [--writable DIR ...] -- ARGS``
calls :func:`animlib.grade.sandbox.confine` (memory limit, writing only beneath the ``DIR``s)
and then starts ``ipykernel`` in this same process with ``ARGS`` (``-f CONNECTION_FILE``), so
the limits are in force before the first line of the student's notebook runs. The grader names
this command in the kernel spec it writes for each notebook (:mod:`animlib.grade.run`).
"""
from __future__ import annotations

import argparse
import sys


def cap_output(limit: int) -> None:
    """Let ``print`` and the streams send at most ``limit`` characters in all, then one note.

    A courtesy to the notebook: its flood of output is cut where it is made rather than
    dropped by the grader's connection (a notebook can undo this; the grader's own caps stay).
    """
    from ipykernel.iostream import OutStream

    write = OutStream.write
    state = {"left": int(limit), "noted": False}

    def capped(self, string):
        if not isinstance(string, str) or state["left"] >= len(string):
            if isinstance(string, str):
                state["left"] -= len(string)
            return write(self, string)
        part, state["left"] = string[:max(state["left"], 0)], 0
        if not state["noted"]:
            state["noted"] = True
            part += f"\n[output cut after {limit} characters by the grader]\n"
        if part:
            write(self, part)
        return len(string)

    OutStream.write = capped


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    if "--" in argv:
        cut = argv.index("--")
        ours, rest = argv[:cut], argv[cut + 1:]
    else:
        ours, rest = argv, []
    ap = argparse.ArgumentParser(prog="python -m animlib.grade._kernel")
    ap.add_argument("--memory-mb", type=int, required=True)
    ap.add_argument("--writable", action="append", default=[])
    ap.add_argument("--output-bytes", type=int, default=None)
    args = ap.parse_args(ours)
    from .sandbox import confine

    confine(args.memory_mb, args.writable)
    if args.output_bytes is not None:
        cap_output(args.output_bytes)
    from ipykernel import kernelapp

    sys.argv = [sys.argv[0], *rest]
    kernelapp.launch_new_instance(argv=rest)


if __name__ == "__main__":
    main()
