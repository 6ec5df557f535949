"""environment.yml (conda) and pyproject.toml (pip) must name the same packages and lower bounds."""
from __future__ import annotations

import re
import tomllib
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]

# conda-forge names that differ from PyPI's
CONDA_TO_PYPI = {"quaternion": "numpy-quaternion"}
# what pyproject's extras of a dependency stand for in environment.yml
EXTRA_PACKAGES = {("pyvista", "jupyter"): {"trame", "trame-vtk", "trame-vuetify"},
                  ("dask", "distributed"): {"distributed"}}
NOT_PACKAGES = {"python", "pip", "-e ."}

_REQ = re.compile(r"^\s*([A-Za-z0-9_.\-]+)\s*(\[[^\]]*\])?\s*(.*)$")


def _norm(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def _parse(req: str) -> tuple[str, set[str], str]:
    m = _REQ.match(req)
    assert m, f"cannot parse requirement {req!r}"
    extras = {e.strip() for e in (m.group(2) or "[]")[1:-1].split(",") if e.strip()}
    return _norm(m.group(1)), extras, m.group(3).replace(" ", "")


def pyproject_requirements() -> dict[str, str]:
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    reqs = list(project["dependencies"])
    for extra in project.get("optional-dependencies", {}).values():
        reqs += extra
    out: dict[str, str] = {}
    for r in reqs:
        name, extras, spec = _parse(r)
        out[name] = spec
        for e in extras:
            for pkg in EXTRA_PACKAGES.get((name, e), set()):
                out[pkg] = ""
    return out


def conda_requirements() -> dict[str, str]:
    env = yaml.safe_load((REPO / "environment.yml").read_text())
    entries: list[str] = []
    for dep in env["dependencies"]:
        if isinstance(dep, dict):
            entries += dep.get("pip", [])
        else:
            entries.append(dep)
    out: dict[str, str] = {}
    for e in entries:
        e = e.split("#")[0].strip()
        if e in NOT_PACKAGES or e.startswith("python"):
            continue
        name, _, spec = _parse(e)
        out[CONDA_TO_PYPI.get(name, name)] = spec
    return out


def test_same_packages_and_bounds():
    pip, conda = pyproject_requirements(), conda_requirements()
    assert set(pip) - set(conda) == set(), "in pyproject.toml but not in environment.yml"
    assert set(conda) - set(pip) == set(), "in environment.yml but not in pyproject.toml"
    differ = {k: (pip[k], conda[k]) for k in pip if pip[k] != conda[k]}
    assert differ == {}, "version bounds differ (pyproject, environment.yml)"


def test_environment_installs_the_package_itself():
    env = yaml.safe_load((REPO / "environment.yml").read_text())
    pip = [d for d in env["dependencies"] if isinstance(d, dict)][0]["pip"]
    assert "-e ." in pip


def test_drift_is_detected(tmp_path, monkeypatch):
    """The comparison itself can fail: a package missing from environment.yml is reported."""
    lines = (REPO / "environment.yml").read_text().splitlines(keepends=True)
    text = "".join(line for line in lines if not line.strip().startswith("- scipy"))
    fake = tmp_path / "environment.yml"
    fake.write_text(text)
    (tmp_path / "pyproject.toml").write_text((REPO / "pyproject.toml").read_text())
    monkeypatch.setattr(__import__(__name__), "REPO", tmp_path)
    assert "scipy" in set(pyproject_requirements()) - set(conda_requirements())


# ----------------------------------------------------------------- a core that installs alone

CORE = {"numpy", "scipy", "pygltflib"}
#: what the lessons need and the core must not: tests/test_core_import.py blocks these
LESSONS = {"matplotlib", "pyvista", "ipywidgets", "ipympl", "jupyterlab", "nbval", "nbformat",
           "nbconvert", "nbclient"}


def _project() -> dict:
    return tomllib.loads((REPO / "pyproject.toml").read_text())["project"]


def test_core_dependencies_are_numpy_scipy_pygltflib_only():
    core = {_parse(r)[0] for r in _project()["dependencies"]}
    assert core == CORE, f"`pip install animlib` would also pull {sorted(core - CORE)}"


def test_lessons_extra_brings_figures_views_and_notebooks():
    extras = _project().get("optional-dependencies", {})
    assert "lessons" in extras, "no extra `lessons` in pyproject.toml"
    lessons = {_parse(r)[0] for r in extras["lessons"]}
    assert LESSONS <= lessons, f"missing from the extra lessons: {sorted(LESSONS - lessons)}"
    assert ("jupyter" in next(_parse(r)[1] for r in extras["lessons"]
                              if _parse(r)[0] == "pyvista")), "pyvista needs its jupyter extra"
    for name in ("dev", "bench"):
        assert name in extras, f"extra {name!r} is gone"


def _dev_script_extras(text: str) -> set[str]:
    m = re.search(r'pip install\b[^\n]*-e\s+"?\.\[([^\]]*)\]', text)
    assert m, "bash dev does not `pip install -e .[...]`"
    return {e.strip() for e in m.group(1).split(",")}


def test_dev_script_installs_every_extra():
    extras = set(_project().get("optional-dependencies", {}))
    installed = _dev_script_extras((REPO / "dev").read_text())
    assert installed == extras, (f"bash dev installs {sorted(installed)}, "
                                 f"pyproject has {sorted(extras)}")
    # and the check itself can fail
    assert _dev_script_extras('pip install -q -e ".[dev,bench]"') != extras
