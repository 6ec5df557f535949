"""The floor plan of ``animlib/`` (issue 11): four layers, imports pointing one way only.

    maths  <-  pipeline  <-  around the pipeline  <-  presentation

A module may import from its own layer or a lower one, never from a higher one. Every module
under ``animlib/`` is parsed with :mod:`ast` (nothing is imported, so this runs without the
lessons' dependencies) and classified by its path; every ``animlib`` import -- absolute or
relative, at module level or inside a function, and ``importlib.import_module("animlib...")``
-- is checked. No module is longer than ``MAX_LINES``.
"""
from __future__ import annotations

import ast
import fnmatch
from dataclasses import dataclass
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGE = REPO / "animlib"
MAX_LINES = 650

#: layer of a module, by the first component of its path under animlib/ (module or package name)
LAYERS = {
    "maths": ("_validate", "_atomic", "testing", "rotation", "quaternion*", "dualquat", "curves*"),
    "pipeline": ("skeleton", "clip", "motion", "blend*", "ik*", "skinning*", "rig"),
    "around": ("compress*", "dynamics", "mocap", "io*", "data*", "locomotion*"),
    "presentation": ("viz*", "check*", "lessons*", "grade*"),
}
ORDER = ("maths", "pipeline", "around", "presentation")
RANK = {name: i for i, name in enumerate(ORDER)}


def layer_of(parts: tuple[str, ...]) -> str | None:
    """Layer of the module ``animlib.<parts...>``; ``None`` when the floor plan has no place for it.

    ``parts == ()`` is ``animlib/__init__.py`` itself: the package's front door, above all
    layers (it may name any of them).
    """
    if not parts:
        return "root"
    head = parts[0].removesuffix(".py")
    for layer, patterns in LAYERS.items():
        if any(fnmatch.fnmatchcase(head, p) for p in patterns):
            return layer
    return None


def module_parts(path: Path, root: Path) -> tuple[str, ...]:
    """``animlib/io/bvh.py`` -> ``("io", "bvh")``; ``animlib/io/__init__.py`` -> ``("io",)``."""
    rel = path.relative_to(root).with_suffix("")
    parts = rel.parts
    return parts[:-1] if parts[-1] == "__init__" else parts


def modules(root: Path = PACKAGE) -> list[Path]:
    return sorted(p for p in root.rglob("*.py") if "__pycache__" not in p.parts)


@dataclass(frozen=True)
class Import:
    line: int
    target: tuple[str, ...]  # animlib.<target...>
    text: str


def animlib_imports(path: Path, root: Path) -> list[Import]:
    """Every import of an ``animlib`` module in the file (also inside functions)."""
    src = path.read_text(encoding="utf-8")
    tree = ast.parse(src, filename=str(path))
    here = module_parts(path, root)
    # the package a relative import starts from: the module's own package
    package = here if path.name == "__init__.py" else here[:-1]
    out: list[Import] = []

    def add(node, dotted: tuple[str, ...]):
        if dotted[:1] == ("animlib",):
            out.append(Import(node.lineno, dotted[1:], ast.get_source_segment(src, node) or ""))

    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                add(node, tuple(alias.name.split(".")))
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                up = node.level - 1
                if up > len(package):
                    raise AssertionError(f"{path}:{node.lineno}: relative import above animlib")
                base = ("animlib",) + package[:len(package) - up]
            else:
                base = ()
            mod = base + (tuple(node.module.split(".")) if node.module else ())
            if mod == ("animlib",) or (node.module is None and mod[:1] == ("animlib",)):
                # `from animlib import quaternion, ik` / `from . import bvh`: each name may be a
                # module; the layer check uses the first component below animlib either way
                for alias in node.names:
                    add(node, mod + (alias.name,))
            else:
                add(node, mod)
        elif (isinstance(node, ast.Call) and node.args
              and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str)
              and getattr(node.func, "attr", getattr(node.func, "id", None)) == "import_module"):
            add(node, tuple(node.args[0].value.split(".")))
    return out


def violations(root: Path = PACKAGE) -> list[str]:
    """``file:line: import`` for every import that points to a higher layer."""
    bad = []
    for path in modules(root):
        here = layer_of(module_parts(path, root))
        if here in (None, "root"):
            continue
        for imp in animlib_imports(path, root):
            if not imp.target:
                continue
            there = layer_of(imp.target)
            if there is None or there == "root":
                continue  # an unplaced target is reported by test_every_module_has_a_layer
            if RANK[there] > RANK[here]:
                rel = path.relative_to(root.parent)
                bad.append(f"{rel}:{imp.line}: {imp.text.strip()}  ({here} imports {there})")
    return bad


def unplaced(root: Path = PACKAGE) -> list[str]:
    return [str(p.relative_to(root.parent)) for p in modules(root)
            if layer_of(module_parts(p, root)) is None]


def too_long(root: Path = PACKAGE, limit: int = MAX_LINES) -> list[str]:
    out = []
    for p in modules(root):
        n = len(p.read_text(encoding="utf-8").splitlines())
        if n > limit:
            out.append(f"{p.relative_to(root.parent)}: {n} lines")
    return out


# --------------------------------------------------------------------------- the repository


def test_every_module_has_a_layer():
    missing = unplaced()
    assert not missing, ("modules outside the floor plan (maths / pipeline / around / "
                         "presentation, see LAYERS):\n  " + "\n  ".join(missing))


def test_imports_point_down_the_layers():
    bad = violations()
    assert not bad, ("imports from a higher layer (maths <- pipeline <- around <- "
                     "presentation):\n  " + "\n  ".join(bad))


def test_no_module_is_too_long():
    long = too_long()
    assert not long, f"modules over {MAX_LINES} lines:\n  " + "\n  ".join(long)


# --------------------------------------------------------------------------- the checker itself


@pytest.fixture
def fake_package(tmp_path) -> Path:
    root = tmp_path / "animlib"
    files = {
        "__init__.py": "from animlib import viz  # the front door may name anything\n",
        "rotation.py": "import numpy as np\n",
        "quaternion/__init__.py": "from .algebra import mul\nfrom .. import rotation\n",
        "quaternion/algebra.py": "def mul(p, q):\n    return p\n",
        "skeleton.py": "from animlib import quaternion as quat\n",
        "io/__init__.py": "",
        "io/bvh.py": "from ..skeleton import Skeleton\nfrom . import gltf\n",
        "io/gltf.py": ("def view(m):\n"
                       "    from ..viz import show  # inside a function\n"
                       "    return show(m)\n"),
        "compress/__init__.py": "from .metric import error\n",
        "compress/metric.py": ("import importlib\n\n"
                               "def bar():\n"
                               "    return importlib.import_module('animlib.viz.progress')\n"),
        "rig.py": "import animlib.mocap\n",
        "viz/__init__.py": "from animlib.skeleton import Pose\nfrom animlib import check\n",
        "models.py": "x = 1\n" * 5,
    }
    for name, text in files.items():
        p = root / name
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text)
    return root


def test_upward_imports_are_found_with_file_and_line(fake_package):
    bad = violations(fake_package)
    assert len(bad) == 3, bad
    assert bad[0].startswith("animlib/compress/metric.py:4: importlib.import_module"), bad
    assert "(around imports presentation)" in bad[0]
    assert bad[1].startswith("animlib/io/gltf.py:2: from ..viz import show"), bad
    assert bad[2].startswith("animlib/rig.py:1: import animlib.mocap"), bad
    assert "(pipeline imports around)" in bad[2]


def test_relative_imports_resolve_to_their_package(fake_package):
    imps = animlib_imports(fake_package / "io" / "bvh.py", fake_package)
    assert [i.target for i in imps] == [("skeleton",), ("io", "gltf")]
    imps = animlib_imports(fake_package / "quaternion" / "__init__.py", fake_package)
    assert [i.target for i in imps] == [("quaternion", "algebra"), ("rotation",)]


def test_unplaced_and_long_modules_are_named(fake_package):
    assert unplaced(fake_package) == ["animlib/models.py"]
    assert too_long(fake_package, limit=4) == ["animlib/models.py: 5 lines"]
