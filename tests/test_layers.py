"""The package's layers, read from the source: every import, at any depth, points down.

docs/architecture.md draws the layers. This test walks the AST of every module
(function-level imports and ``if TYPE_CHECKING:`` blocks included, since an
import that runs later is still a dependency) and enforces:

* each module imports only from its own layer or from layers below it;
* ``simulation`` and ``synthesis`` stand side by side: neither imports the other;
* no import circle between modules;
* no module imports another module's private (``_``) name;
* every module declares ``__all__``.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "hybridforce"

#: layer of each top-level part of the package, bottom first
LAYERS = {
    "errors": 0,
    "io": 0,
    "paper": 0,
    "core": 1,
    "config": 2,
    "simulation": 3,
    "synthesis": 3,
    "studies": 4,
    "output": 5,
    "cli": 6,
}
#: parts of one layer that must not import each other
SIDE_BY_SIDE = {("simulation", "synthesis"), ("synthesis", "simulation")}
#: the package's own entry points: the public API table and ``python -m``
TOP = {"hybridforce", "hybridforce.__main__"}


def _modules() -> dict[str, Path]:
    out = {}
    for f in sorted(PACKAGE.rglob("*.py")):
        rel = f.relative_to(PACKAGE.parent).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = f
    return out


MODULES = _modules()


def _resolve(name: str, current: str, is_package: bool, level: int) -> str:
    if level == 0:
        return name
    base = current.split(".") if is_package else current.split(".")[:-1]
    base = base[: len(base) - (level - 1)]
    return ".".join(base + ([name] if name else []))


def _imports(module: str) -> list[tuple[str, str | None, int]]:
    """(imported module, imported name or None, line) for every import in the module."""
    path = MODULES[module]
    tree = ast.parse(path.read_text(encoding="utf-8"))
    is_package = path.name == "__init__.py"
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(a.name, None, node.lineno) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            target = _resolve(node.module or "", module, is_package, node.level)
            for a in node.names:
                sub = f"{target}.{a.name}"
                if sub in MODULES:  # ``from package import module``
                    out.append((sub, None, node.lineno))
                else:
                    out.append((target, a.name, node.lineno))
    return [
        (m, n, line) for m, n, line in out if m == "hybridforce" or m.startswith("hybridforce.")
    ]


def _part(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else None


def _own(module: str) -> str:
    """The module an import refers to: the longest known module prefix."""
    while module not in MODULES and "." in module:
        module = module.rsplit(".", 1)[0]
    return module


def test_every_module_has_a_layer():
    unknown = {_part(m) for m in MODULES if m not in TOP and _part(m) not in LAYERS}
    assert not unknown, f"parts of the package with no layer in LAYERS: {sorted(unknown)}"


@pytest.mark.parametrize("module", sorted(set(MODULES) - TOP))
def test_imports_point_down(module: str):
    mine = _part(module)
    bad = []
    for target, _name, line in _imports(module):
        target = _own(target)
        theirs = _part(target)
        if target in TOP:
            if target == "hybridforce" and _name in (None, "__version__"):
                continue  # the version string is the package's own constant
            bad.append(f"line {line}: {target} (the public API, above every layer)")
            continue
        if theirs == mine:
            continue
        if (mine, theirs) in SIDE_BY_SIDE:
            bad.append(f"line {line}: {target} ({mine} and {theirs} stand side by side)")
        elif LAYERS[theirs] > LAYERS[mine]:
            bad.append(f"line {line}: {target} (layer {theirs} is above {mine})")
    assert not bad, f"{module} imports upward:\n  " + "\n  ".join(bad)


@pytest.mark.parametrize("module", sorted(MODULES))
def test_no_private_name_crosses_a_module(module: str):
    bad = [
        f"line {line}: {name} from {target}"
        for target, name, line in _imports(module)
        if name and name.startswith("_") and not name.startswith("__") and _own(target) != module
    ]
    assert not bad, f"{module} imports private names:\n  " + "\n  ".join(bad)


def test_no_import_circle():
    graph = {m: {_own(t) for t, _n, _l in _imports(m)} - {m} for m in MODULES}
    # a package's __init__ re-exporting its modules is not a circle with them
    for m in MODULES:
        graph[m] = {t for t in graph[m] if not m.startswith(t + ".")}
    seen: dict[str, int] = {}
    stack: list[str] = []
    circles: list[list[str]] = []

    def visit(m: str) -> None:
        seen[m] = 1
        stack.append(m)
        for t in sorted(graph.get(m, ())):
            if seen.get(t) == 1:
                circles.append(stack[stack.index(t) :] + [t])
            elif t not in seen:
                visit(t)
        stack.pop()
        seen[m] = 2

    for m in sorted(graph):
        if m not in seen:
            visit(m)
    assert not circles, "import circles:\n  " + "\n  ".join(" -> ".join(c) for c in circles)


@pytest.mark.parametrize("module", sorted(set(MODULES) - {"hybridforce.__main__"}))
def test_every_module_declares_all(module: str):
    tree = ast.parse(MODULES[module].read_text(encoding="utf-8"))
    names = {
        t.id
        for node in tree.body
        if isinstance(node, (ast.Assign, ast.AnnAssign))
        for t in (node.targets if isinstance(node, ast.Assign) else [node.target])
        if isinstance(t, ast.Name)
    }
    assert "__all__" in names, f"{module} has no __all__"


def test_the_layer_test_sees_an_upward_import(tmp_path):
    """The rules above can fail: an import of cli from core is caught."""
    fake = dict(MODULES)
    f = tmp_path / "bad.py"
    f.write_text("from hybridforce.cli.app import main\nfrom hybridforce.core.model import _x\n")
    fake["hybridforce.core.bad"] = f
    globals()["MODULES"] = fake
    try:
        with pytest.raises(AssertionError, match="layer cli is above core"):
            test_imports_point_down("hybridforce.core.bad")
        with pytest.raises(AssertionError, match="private names"):
            test_no_private_name_crosses_a_module("hybridforce.core.bad")
    finally:
        globals()["MODULES"] = MODULES_REAL


MODULES_REAL = MODULES
