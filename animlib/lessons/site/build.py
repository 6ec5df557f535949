"""Build the site: execute the lessons (in parallel), publish their strips, write the pages.

:func:`build_site` runs in three stages, each with its bar (:class:`.progress.Progress`):

1. **lessons** -- every lesson executes top to bottom in its own fresh headless kernel
   (:func:`kernel_env`: off-screen VTK, pyvista's ``static`` backend, ``ANIMLIB_SITE=1``
   so slider views add their strips), ``workers`` of them at a time in a process pool;
   a finished lesson prints the seconds it took;
2. **frames** -- the strips' frames are palettised and written once each to
   ``site/assets/`` (the pool again);
3. **pages** -- widgets become static outputs (:mod:`.widgets`), strips and scenes
   become figures (:mod:`.strips`), formulas MathML (:mod:`.formulas`), and each page
   is exported and written atomically, links between lessons rewritten.
"""
from __future__ import annotations

import argparse
import concurrent.futures as cf
import copy
import multiprocessing
import os
import re
import shutil
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from animlib._atomic import check_destination, check_target, write_bytes, write_text

from . import strips
from .pages import (INDEX_STEM, check_links, exporter, find_lessons, page_name, rewrite_links,
                    title)
from .progress import Progress
from .widgets import staticise_widgets

__all__ = ["build_site", "kernel_env", "default_workers", "LessonFailed", "SiteReport", "main"]

#: A page with the assets it loads should stay under this many bytes (the command warns).
PAGE_WEIGHT_GOAL = 6_000_000


class LessonFailed(RuntimeError):
    """A lesson raised, timed out or killed its kernel while the site was built."""


def kernel_env(base: dict | None = None, wasm_dir: str | None = None, *,
               site: bool = False) -> dict:
    """Environment for a headless lesson kernel.

    Off-screen VTK through EGL, pyvista's ``static`` Jupyter backend (3D views
    become PNG images), an empty VTK WASM folder (so trame never downloads it) and
    no ``MPLBACKEND`` (an exported ``Agg`` would make ``plt.show()`` show nothing).
    Values already set in ``base`` win, except ``MPLBACKEND`` which is removed.
    ``site=True`` adds ``ANIMLIB_SITE=1``: views publish their strips and scenes.
    """
    from ...viz._headless import configure  # the standard library only

    env = dict(os.environ if base is None else base)
    env.pop("MPLBACKEND", None)
    if site:
        env["ANIMLIB_SITE"] = "1"
    return configure(env, off_screen=True, wasm_dir=wasm_dir)


def default_workers() -> int:
    """Lessons built at once by default: the usable cores, at most 4 (each kernel is large)."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        cores = os.cpu_count() or 1
    return max(1, min(4, cores))


@dataclass
class SiteReport:
    """What :func:`build_site` wrote."""

    site: Path
    pages: dict[str, str] = field(default_factory=dict)  # notebook name -> page name
    executed: list[str] = field(default_factory=list)
    seconds: dict[str, float] = field(default_factory=dict)  # notebook name -> execution time
    copied: list[str] = field(default_factory=list)
    notebooks: dict = field(default_factory=dict, repr=False)  # name -> notebook as exported
    strips: dict[str, int] = field(default_factory=dict)  # notebook name -> strips published
    assets: set[str] = field(default_factory=set)  # file names written to site/assets
    page_bytes: dict[str, int] = field(default_factory=dict)  # page + the assets it loads
    failed: dict[str, str] = field(default_factory=dict)  # notebook name -> why (keep_going)

    @property
    def total_bytes(self) -> int:
        """Every file of the site folder, in bytes."""
        return sum(p.stat().st_size for p in self.site.rglob("*") if p.is_file())

    def __str__(self) -> str:
        lines = [f"site written to {self.site}: {len(self.pages)} pages"]
        for nb, page in self.pages.items():
            t = f"executed in {self.seconds[nb]:.1f} s" if nb in self.seconds else \
                "FAILED" if nb in self.failed else "not executed"
            s = f", {self.strips[nb]} strips" if self.strips.get(nb) else ""
            lines.append(f"  {page:<32} from {nb} ({t}{s})")
        if self.copied:
            lines.append(f"  copied files: {', '.join(self.copied)}")
        if self.page_bytes:
            big = max(self.page_bytes, key=self.page_bytes.get)
            lines.append(f"  {sum(self.strips.values())} strips, {len(self.assets)} asset files; "
                         f"site {self.total_bytes / 1e6:.1f} MB, largest page {big} "
                         f"{self.page_bytes[big] / 1e6:.2f} MB with its assets")
        return "\n".join(lines)


def _lesson_list_cell(nbs: list[tuple[str, str]]):
    import nbformat

    items = "\n".join(f"1. [{t or name}]({name})" for name, t in nbs)
    # a fixed id (not a random one): the same lessons give the same index page
    return nbformat.v4.new_markdown_cell(f"## Every lesson in this site\n\n{items}\n",
                                         id="animlib-lesson-list")


def _execute(path: str, timeout: int, kernel_name: str, env: dict) -> tuple[str, float]:
    """Execute one lesson in a fresh kernel; return the notebook (JSON text) and seconds.

    A module-level function: it runs in the pool's worker processes.
    """
    import nbformat
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError, CellTimeoutError, DeadKernelError

    p = Path(path)
    nb = nbformat.read(p, as_version=4)
    t0 = time.perf_counter()
    client = NotebookClient(nb, timeout=timeout, kernel_name=kernel_name,
                            resources={"metadata": {"path": str(p.parent)}})
    try:
        client.execute(env=env, cwd=str(p.parent))
    except (CellExecutionError, CellTimeoutError, DeadKernelError) as exc:
        plain = re.sub(r"\x1b\[[0-9;]*m", "", str(exc))  # no terminal colours
        raise LessonFailed(f"{p.name} failed ({type(exc).__name__}):\n{plain}") from None
    # a display that failed (a view's strip raised) leaves an error output, not a failed cell
    for i, cell in enumerate(nb.cells):
        for o in cell.get("outputs", []) if cell.cell_type == "code" else []:
            if o.get("output_type") == "error" and \
                    "raises-exception" not in cell.metadata.get("tags", []):
                tb = re.sub(r"\x1b\[[0-9;]*m", "", "\n".join(o.get("traceback", [])))
                raise LessonFailed(f"{p.name} failed (cell {i} shows an error "
                                   f"{o.get('ename')}: {o.get('evalue')}):\n{tb}")
    return nbformat.writes(nb), time.perf_counter() - t0


def _optimise(b64: str) -> bytes:
    import base64

    return strips.optimise_png(base64.b64decode(b64))


def _pool(workers: int):
    # fresh interpreters (not forks of a process holding kernels' sockets and threads)
    return cf.ProcessPoolExecutor(max_workers=workers,
                                  mp_context=multiprocessing.get_context("spawn"))


def _run_lessons(paths, run, timeout, kernel_name, env, workers, bar, log,
                 failed: dict | None) -> dict:
    """Execute the lessons ``run`` of ``paths``; ``{name: (notebook JSON, seconds)}``.

    ``failed`` (a dict) collects the lessons that fail instead of raising.
    """
    todo = [p for p in paths if p.name in run]
    bar.stage("lessons", len(todo))
    done: dict = {}
    t0 = {p.name: time.perf_counter() for p in todo}

    def finished(name, call):
        try:
            result = call()
        except LessonFailed as exc:
            if failed is None:
                raise
            failed[name] = str(exc)
            bar.step(f"{name:<40} FAILED after {time.perf_counter() - t0[name]:.1f} s")
            return
        done[name] = result
        bar.step(f"{name:<40} {result[1]:6.1f} s")
        if log:
            log(f"executed {name} in {result[1]:.1f} s")

    if workers <= 1 or len(todo) <= 1:
        for p in todo:
            if log:
                log(f"executing {p.name} ...")
            t0[p.name] = time.perf_counter()
            finished(p.name, lambda p=p: _execute(str(p), timeout, kernel_name, env))
        return done
    with _pool(min(workers, len(todo))) as pool:
        futures = {pool.submit(_execute, str(p), timeout, kernel_name, env): p.name
                   for p in todo}
        pending = set(futures)
        try:
            while pending:
                ready, pending = cf.wait(pending, timeout=1.0, return_when=cf.FIRST_COMPLETED)
                for fut in ready:
                    finished(futures[fut], fut.result)
                bar.tick(", ".join(sorted(futures[f] for f in pending if f.running())))
        except BaseException:
            for fut in futures:
                fut.cancel()
            raise
    return done


def _write_frames(nbs: dict, assets: Path, workers: int, bar, scenes: bool) -> dict[str, str]:
    """Palettise and write every strip frame once; ``{base64 frame: asset file name}``."""
    unique = list(dict.fromkeys(f for nb in nbs.values()
                                for f in strips.strip_frames(nb, scenes=scenes)))
    bar.stage("frames", len(unique))
    files: dict[str, str] = {}
    if not unique:
        return files
    assets.mkdir(parents=True, exist_ok=True)
    chunk = max(1, len(unique) // 40)
    if workers <= 1 or len(unique) < 64:
        results = map(_optimise, unique)
        for frame, data in zip(unique, results, strict=True):
            files[frame] = strips.write_asset(assets, data)
            bar.step()
        return files
    with _pool(workers) as pool:
        for frame, data in zip(unique, pool.map(_optimise, unique, chunksize=chunk),
                               strict=True):
            files[frame] = strips.write_asset(assets, data)
            bar.step()
    return files


def _page_bytes(dst: Path, page: str) -> int:
    """A page's size plus the unique local files it loads (its assets)."""
    body = (dst / page).read_text(encoding="utf-8")
    used = set(re.findall(r'(?:src|href)="(assets/[^"#?]+)"', body))
    for m in re.finditer(r'data-frames="([^"]*)"', body):
        used |= set(re.findall(r"assets/[0-9a-f]+\.png", m.group(1)))
    return len(body.encode("utf-8")) + sum(
        (dst / u).stat().st_size for u in used if (dst / u).is_file())


def build_site(src, dst, *, execute=True, timeout: int = 600, kernel_name: str = "python3",
               workers: int = 1, progress: bool = False, keep_going: bool = False,
               log=None) -> SiteReport:
    """Execute the lessons of ``src`` and write them as a static HTML site to ``dst``.

    Parameters
    ----------
    src : path
        The lessons folder (``notebooks/``).
    dst : path
        Output folder; created if needed. Pages already there are overwritten;
        ``dst/assets/`` holds the strips' frames and the site's script.
    execute : bool or iterable of str, keyword-only
        ``True`` executes every lesson, ``False`` none (the committed notebooks have
        no outputs, so pages show only code and prose); a collection of notebook
        names executes only those (all pages are still written, so links resolve):
        a quick site of a few lessons.
    timeout : int, keyword-only
        Seconds allowed per cell.
    kernel_name : str, keyword-only
        Jupyter kernel to run the lessons in.
    workers : int, keyword-only
        Lessons executed at once, each in its own kernel (a process pool;
        ``1``: one after the other in this process).  The site is the same.
    progress : bool, keyword-only
        Show the stages' bars on stderr (lessons with their seconds, then frames).
    keep_going : bool, keyword-only
        A lesson that fails does not stop the build: its page is written without
        outputs and the failure goes to :attr:`SiteReport.failed`.
    log : callable, optional
        Called with a progress line per lesson (e.g. ``print``).

    Returns
    -------
    SiteReport
        Pages written, which were executed and how long each took, the strips,
        the assets and each page's weight.

    Raises
    ------
    ValueError
        ``src`` is not a folder or holds no notebook; ``execute`` names a
        notebook that is not in ``src``; ``workers`` is not a positive integer;
        ``dst`` is ``src`` or inside it; a page or file about to be written is a
        link (nothing is written through a link, and no file of ``src`` is
        overwritten); a formula of a lesson cannot be typeset (every such
        formula is named with its lesson and cell). Each page is replaced atomically.
    LessonFailed
        A lesson raised, a cell ran longer than ``timeout``, the kernel died or a
        display failed (unless ``keep_going``); the message names the notebook, the
        cell and the error.
    """
    import nbformat

    from .formulas import notebook_formula_errors  # nbconvert's markdown parser: on demand

    src, dst = Path(src).resolve(), Path(dst)
    notebooks = find_lessons(src)
    if not notebooks:
        raise ValueError(f"src: no notebooks (*.ipynb) in {str(src)!r}")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers: expected a positive integer, got {workers!r}")
    names = [p.name for p in notebooks]
    if isinstance(execute, str):
        execute = [execute]
    if execute is True:
        run = set(names)
    elif execute is False:
        run = set()
    else:
        run = set(execute)
        unknown = sorted(run - set(names))
        if unknown:
            raise ValueError(f"execute: {unknown[0]!r} is not a notebook in {str(src)!r}")
    check_destination(src, dst, what="dst")   # never the lessons folder or inside it
    loaded = {p.name: nbformat.read(p, as_version=4) for p in notebooks}
    bad = [e for n in names for e in notebook_formula_errors(loaded[n], n)]
    if bad:
        raise ValueError("formulas that cannot be typeset:\n  " + "\n  ".join(bad))
    dst.mkdir(parents=True, exist_ok=True)
    assets = dst / "assets"
    report = SiteReport(site=dst.resolve())
    report.pages = {n: page_name(n) for n in names}
    titles = [(n, title(loaded[n])) for n in names if Path(n).stem != INDEX_STEM]
    exp = exporter()
    bar = Progress(enabled=progress)
    render_scene = strips.scene_renderer()
    wasm_dir = tempfile.mkdtemp(prefix="animlib-site-vtk-wasm-")
    env = kernel_env(wasm_dir=wasm_dir, site=True)
    used_files: set[str] = set()
    try:
        ran = _run_lessons(notebooks, run, timeout, kernel_name, env, workers, bar, log,
                           report.failed if keep_going else None)
        executed = {}
        for name in names:                       # in the lessons' order, whoever finished first
            if name in ran:
                nb = nbformat.reads(ran[name][0], as_version=4)
                staticise_widgets(nb)
                executed[name] = nb
                report.seconds[name] = ran[name][1]
                report.executed.append(name)
        frame_files = _write_frames(executed, assets, workers, bar, render_scene is not None)
        report.assets |= set(frame_files.values())
        bar.stage("pages", len(notebooks))
        for path in notebooks:
            nb = executed.get(path.name) or copy.deepcopy(loaded[path.name])
            n = strips.publish_outputs(nb, assets, frame_files, render_scene=render_scene)
            if n:
                report.strips[path.name] = n
            if path.stem == INDEX_STEM:
                nb.cells.append(_lesson_list_cell(titles))
            report.notebooks[path.name] = nb
            body, _ = exp.from_notebook_node(
                nb, resources={"metadata": {"name": title(nb) or path.stem}})
            body, files = rewrite_links(body, report.pages)
            if n:
                body = body.replace("</body>", f'<script src="assets/{strips.SCRIPT_NAME}" '
                                    f'defer></script>\n</body>', 1)
            used_files |= files
            write_text(check_target(dst / report.pages[path.name], dst, src), body)
            bar.step()
            if log:
                log(f"wrote {report.pages[path.name]}")
        if report.strips:
            assets.mkdir(parents=True, exist_ok=True)
            write_text(check_target(assets / strips.SCRIPT_NAME, dst, src), strips.SITE_JS)
        if INDEX_STEM not in [p.stem for p in notebooks]:
            # no index notebook: the generated list alone is the index page
            head = nbformat.v4.new_markdown_cell("# Lessons", id="animlib-lessons")
            idx = nbformat.v4.new_notebook(cells=[head, _lesson_list_cell(titles)])
            body, _ = exp.from_notebook_node(idx, resources={"metadata": {"name": "Lessons"}})
            write_text(check_target(dst / "index.html", dst, src),
                       rewrite_links(body, report.pages)[0])
        # local files the pages use: copy them from inside src only
        for rel in sorted(used_files):
            source = (src / rel).resolve()
            if source.is_file() and source.is_relative_to(src) and source.suffix != ".ipynb":
                target = dst / source.relative_to(src)
                target.parent.mkdir(parents=True, exist_ok=True)
                write_bytes(check_target(target, dst, src), source.read_bytes())
                report.copied.append(str(source.relative_to(src)))
        report.page_bytes = {p: _page_bytes(dst, p) for p in sorted(set(report.pages.values()))}
    finally:
        shutil.rmtree(wasm_dir, ignore_errors=True)
    return report


def main(argv=None) -> int:
    """Command line: ``python -m animlib.lessons.site SRC DST [--workers N] [--no-execute]``."""
    ap = argparse.ArgumentParser(
        prog="python -m animlib.lessons.site",
        description="Execute every lesson and write a static HTML site (index.html + one page "
                    "per lesson, assets/ for the sliders' frames) for a teacher to publish.")
    ap.add_argument("src", help="lessons folder, e.g. notebooks/")
    ap.add_argument("dst", help="output folder, e.g. site/")
    ap.add_argument("--no-execute", action="store_true",
                    help="export the notebooks as they are (no outputs), for a quick look")
    ap.add_argument("--only", nargs="+", metavar="NOTEBOOK",
                    help="execute only these notebooks (every page is still written)")
    ap.add_argument("--timeout", type=int, default=600, help="seconds allowed per cell")
    ap.add_argument("--workers", type=int, default=None,
                    help=f"lessons executed at once (default {default_workers()}: the cores, "
                         "at most 4)")
    ap.add_argument("--quiet", action="store_true", help="no progress bars")
    ap.add_argument("--keep-going", action="store_true",
                    help="a failing lesson does not stop the build (its page has no outputs; "
                         "the exit code is still 1)")
    args = ap.parse_args(argv)
    execute = False if args.no_execute else (args.only or True)
    workers = default_workers() if args.workers is None else args.workers
    t0 = time.perf_counter()
    try:
        report = build_site(args.src, args.dst, execute=execute, timeout=args.timeout,
                            workers=workers, progress=not args.quiet,
                            keep_going=args.keep_going)
    except (ValueError, LessonFailed) as exc:
        print(f"animlib.lessons.site: {exc}", file=sys.stderr)
        return 1
    print(report)
    print(f"  built in {time.perf_counter() - t0:.1f} s with {workers} workers")
    broken = check_links(args.dst)
    for line in broken:
        print(f"broken link: {line}", file=sys.stderr)
    for page, size in report.page_bytes.items():    # the goal: no page over 6 MB
        if size > PAGE_WEIGHT_GOAL:
            print(f"animlib.lessons.site: {page} weighs {size / 1e6:.1f} MB with its assets "
                  f"(goal: under {PAGE_WEIGHT_GOAL / 1e6:.0f} MB)", file=sys.stderr)
    for message in report.failed.values():
        print(f"animlib.lessons.site: {message}", file=sys.stderr)
    return 1 if broken or report.failed else 0
