"""The README and the index lesson stay true: every lesson is listed and every link resolves."""
from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
NOTEBOOKS = REPO / "notebooks"
LESSONS = sorted(p for p in NOTEBOOKS.glob("[0-9][0-9]_*.ipynb") if not p.name.startswith("00_"))
LINK = re.compile(r"\]\(([^)\s]+)\)")


def _markdown(nb: Path) -> str:
    cells = json.loads(nb.read_text())["cells"]
    return "\n".join("".join(c["source"]) for c in cells if c["cell_type"] == "markdown")


def test_there_are_lessons():
    assert (NOTEBOOKS / "00_index.ipynb").is_file()
    assert LESSONS, "no numbered lessons in notebooks/"


@pytest.mark.parametrize("lesson", LESSONS, ids=lambda p: p.name)
def test_lesson_is_listed(lesson):
    assert f"notebooks/{lesson.name}" in (REPO / "README.md").read_text(), "not in README.md"
    assert f"({lesson.name})" in _markdown(NOTEBOOKS / "00_index.ipynb"), "not linked from 00_index"


@pytest.mark.parametrize("nb", sorted(NOTEBOOKS.glob("*.ipynb")), ids=lambda p: p.name)
def test_links_resolve(nb):
    for target in LINK.findall(_markdown(nb)):
        if re.match(r"^[a-z]+://|^#|^mailto:", target):
            continue
        path = (nb.parent / target.split("#")[0]).resolve()
        assert path.exists(), f"{nb.name}: link to {target} does not resolve"


@pytest.mark.parametrize("nb", sorted(NOTEBOOKS.glob("*.ipynb")), ids=lambda p: p.name)
def test_committed_without_outputs(nb):
    cells = json.loads(nb.read_text())["cells"]
    dirty = [i for i, c in enumerate(cells) if c["cell_type"] == "code" and c.get("outputs")]
    assert not dirty, f"cells {dirty} carry outputs"


def test_readme_commands_exist():
    readme = (REPO / "README.md").read_text()
    for cmd in ("bash dev lessons", "bash dev test"):
        assert cmd in readme
    dev = (REPO / "dev").read_text()
    for sub in ("lessons)", "test)"):
        assert sub in dev


def _public_callables():
    """Every public function and method of the core (not viz/check/lessons), by ``__all__``."""
    import importlib
    import inspect
    import pkgutil

    import animlib

    for info in pkgutil.walk_packages(animlib.__path__, "animlib."):
        name = info.name
        if name.split(".")[1] in ("viz", "check", "lessons") or name.split(".")[-1].startswith("_"):
            continue
        mod = importlib.import_module(name)
        for attr in getattr(mod, "__all__", []):
            obj = getattr(mod, attr)
            if getattr(obj, "__module__", None) != name:
                continue                                  # re-exported: checked where defined
            if inspect.isclass(obj):
                for k, v in vars(obj).items():
                    if k.startswith("_"):
                        continue
                    if isinstance(v, (classmethod, staticmethod)):
                        yield f"{name}.{attr}.{k}", v.__func__, True
                    elif inspect.isfunction(v):
                        yield f"{name}.{attr}.{k}", v, True
            elif callable(obj):
                yield f"{name}.{attr}", obj, True


def test_public_api_docstrings_have_parameters_and_returns():
    """numpydoc sections on every public function of the core (issue 11 §3)."""
    import inspect

    missing = []
    count = 0
    for where, fn, needs_returns in _public_callables():
        count += 1
        doc = inspect.getdoc(fn) or ""
        try:
            params = [p for p in inspect.signature(fn).parameters if p not in ("self", "cls")]
        except (TypeError, ValueError):
            params = []
        lack = [s for s, need in (("Parameters", bool(params)), ("Returns", needs_returns))
                if need and s not in doc and not (s == "Returns" and "Yields" in doc)]
        if lack:
            missing.append(f"{where}: no {' / '.join(lack)} section")
    assert count > 150, f"only {count} public callables found: the discovery is broken"
    assert not missing, "\n".join(missing)
