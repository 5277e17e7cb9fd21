"""The shape of :mod:`hybridforce.cli` (issue 22, "a thin CLI"), read from its source.

Each module stays small; no module reaches for another's ``_private`` name;
the modules import each other without a circle (imports inside functions
count); and a command module imports the library only inside its command's
body, so that ``hforce --version`` and ``hforce design`` load only what they
use (tests/test_startup.py checks the result in a fresh interpreter).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

CLI = Path(__file__).resolve().parents[1] / "hybridforce" / "cli"
MODULES = sorted(p.stem for p in CLI.glob("*.py") if p.stem != "__init__")
COMMAND_MODULES = {
    "design", "simulate", "sweep", "noise", "verify", "report", "basin", "tune", "export",
    "identify",
}  # fmt: skip
MAX_LINES = 800


def _tree(name: str) -> ast.Module:
    return ast.parse((CLI / f"{name}.py").read_text(), filename=f"{name}.py")


def _cli_imports(tree: ast.AST):
    """(cli module imported, names taken from it or None, node) for every import, at any depth."""
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            if node.module == "hybridforce.cli":
                for alias in node.names:
                    yield alias.name, None, node
            elif node.module.startswith("hybridforce.cli."):
                yield node.module.rsplit(".", 1)[1], [a.name for a in node.names], node
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.startswith("hybridforce.cli."):
                    yield alias.name.rsplit(".", 1)[1], None, node


def test_the_command_modules_are_all_there() -> None:
    assert COMMAND_MODULES | {"app", "budget", "console", "files", "options"} == set(MODULES)


@pytest.mark.parametrize("name", MODULES)
def test_each_module_is_small(name: str) -> None:
    lines = (CLI / f"{name}.py").read_text().count("\n")
    assert lines <= MAX_LINES, f"cli/{name}.py has {lines} lines"


@pytest.mark.parametrize("name", MODULES)
def test_no_module_uses_another_modules_private_names(name: str) -> None:
    tree = _tree(name)
    aliases = {}
    for other, names, node in _cli_imports(tree):
        for n in names or ():
            assert not n.startswith("_"), f"cli/{name}.py imports {n} from cli/{other}.py"
        if names is None:
            for alias in node.names:
                aliases[alias.asname or alias.name.rsplit(".", 1)[-1]] = other
    for node in ast.walk(tree):
        if (
            isinstance(node, ast.Attribute)
            and isinstance(node.value, ast.Name)
            and node.value.id in aliases
        ):
            assert not node.attr.startswith("_"), (
                f"cli/{name}.py uses {node.value.id}.{node.attr} of cli/{aliases[node.value.id]}.py"
            )


def test_the_modules_import_each_other_without_a_circle() -> None:
    graph = {name: {other for other, _, _ in _cli_imports(_tree(name))} for name in MODULES}
    done: set[str] = set()

    def visit(name: str, path: tuple[str, ...]) -> None:
        assert name not in path, "import circle: " + " -> ".join((*path, name))
        if name in done:
            return
        for other in sorted(graph[name]):
            visit(other, (*path, name))
        done.add(name)

    for name in MODULES:
        visit(name, ())


@pytest.mark.parametrize("name", sorted(COMMAND_MODULES))
def test_a_command_module_imports_the_library_in_its_body(name: str) -> None:
    for node in _tree(name).body:
        if isinstance(node, ast.ImportFrom) and node.module:
            modules = [node.module]
        elif isinstance(node, ast.Import):
            modules = [a.name for a in node.names]
        else:
            continue
        for module in modules:
            if module.split(".")[0] == "hybridforce":
                assert module == "hybridforce.cli" or module.startswith("hybridforce.cli."), (
                    f"cli/{name}.py imports {module} at module level"
                )
