"""One checker, run by the grader in a clean process of its own.

``python -m animlib.grade._checker --memory-mb N --folder DIR`` reads ``DIR/input.pickle``
(written by the grader: the checker's name, the student's function(s) as cloudpickle bytes,
literal arguments), confines itself (:func:`animlib.grade.sandbox.confine`: memory limit,
writing only beneath ``DIR``), imports :mod:`animlib.check` -- fresh, so nothing the notebook
did to the library or the checker in its own kernel is here -- looks the checker up, and only
then loads the student's function and calls ``check.<name>(fn, ...)``. The verdict, the failed
sub-tests, the message and the card's HTML (picture embedded) go to ``DIR/result.json``;
whatever the student's function prints goes to ``DIR/log.txt`` (its size capped by the
sandbox), never into the result.

What this does not stop: loading a function pickled by value runs code the student's kernel
chose (that is how cloudpickle rebuilds functions), so a student who builds an object whose
unpickling patches the checker's internals could still fool this process. Monkeypatching
``animlib`` in the notebook, the realistic cheat, does not travel: modules are pickled by
name and imported fresh here, and ``check`` puts the library's own functions back while a
check runs.
"""
from __future__ import annotations

import argparse
import json
import os
import pickle
import sys
import time
from pathlib import Path


def _write(folder: Path, result: dict) -> None:
    tmp = folder / "result.json.part"
    tmp.write_text(json.dumps(result), encoding="utf-8")
    os.replace(tmp, folder / "result.json")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m animlib.grade._checker")
    ap.add_argument("--memory-mb", type=int, required=True)
    ap.add_argument("--folder", required=True)
    args = ap.parse_args(argv)
    folder = Path(args.folder)
    job = pickle.loads((folder / "input.pickle").read_bytes())  # the grader's, plain data
    from .sandbox import confine

    confine(args.memory_mb, [folder])
    # the student's prints must not reach the grader's pipes
    log = os.open(folder / "log.txt", os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    os.dup2(log, 1)
    os.dup2(log, 2)
    from animlib import check

    checker = getattr(check, job["checker"])  # looked up before any student code exists
    try:
        fns = [pickle.loads(b) for b in job["functions"]]
    except BaseException as exc:  # noqa: BLE001 - anything the student's pickle raises
        _write(folder, {"status": "error", "failed": [], "seconds": 0.0, "card_html": "",
                        "message": "the function could not be loaded in a clean process: "
                                   f"{type(exc).__name__}: {exc}"[:2000]})
        return 0
    t0 = time.perf_counter()
    result = checker(*fns, *job.get("args", ()), **job.get("kwargs", {}))
    seconds = time.perf_counter() - t0
    try:
        card = result._repr_html_()
    except Exception as exc:  # noqa: BLE001 - the verdict stands without its card
        card = f"<pre>{type(exc).__name__} while drawing the card</pre>"
    _write(folder, {"status": result.status, "failed": list(result.failed),
                    "message": str(result.message), "seconds": seconds, "card_html": card})
    sys.stdout.flush()
    return 0


if __name__ == "__main__":
    code = main()
    sys.stdout.flush()
    os._exit(code)  # no atexit handler a student's function registered runs
