"""Docstrings of the public API: numpydoc sections where they are due, every parameter by name.

For every module of ``hybridforce`` (sub-packages included), each name listed
in its ``__all__`` that is a function or class defined in ``hybridforce`` must
have a docstring. A function must also have a numpydoc ``Parameters`` section
when it takes parameters (other than ``self``/``cls``) that documents each of
them by name (``x1, x2 : float`` documents both; ``**changes`` as
``**changes`` or ``changes``), and a ``Returns`` section (or ``Yields`` for a
generator) unless its return annotation is ``None``. A class needs a
non-empty docstring (a dataclass may describe its fields in prose or in an
``Attributes`` section). The CLI's commands are documented by ``--help``
(tests/test_cli.py), not here.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re
from pathlib import Path

import pytest

PACKAGE = "hybridforce"
PACKAGE_DIR = Path(__file__).resolve().parents[1] / PACKAGE
# "__init__" stands for the package itself (its __all__ re-exports the API).
ALL_MODULES = ["__init__"] + sorted(
    info.name[len(PACKAGE) + 1 :]
    for info in pkgutil.walk_packages([str(PACKAGE_DIR)], prefix=f"{PACKAGE}.")
    if not info.name.endswith("__main__") and not info.name.startswith(f"{PACKAGE}.cli")
)
# Modules that need not define __all__ (tests/test_layers.py asks every module for one).
NO_ALL_REQUIRED: set[str] = set()

# Known gaps (December 2026): names whose docstrings lack a section, left for
# the modules' owners. A new gap fails the test; so does a gap that has been
# closed, so that this list only shrinks (delete the line then).
KNOWN_GAPS: dict[str, set[str]] = {}


def _section(doc: str, *names: str) -> bool:
    """True when ``doc`` has a numpydoc section headed by one of ``names``."""
    pattern = r"^[ \t]*(?:{})[ \t]*\n[ \t]*-{{3,}}[ \t]*$".format("|".join(names))
    return re.search(pattern, doc, flags=re.MULTILINE) is not None


def _returns_none(fn) -> bool:
    annotation = inspect.signature(fn).return_annotation
    return annotation in (None, type(None), "None")


def _takes_parameters(fn) -> bool:
    params = list(inspect.signature(fn).parameters)
    return any(name not in ("self", "cls") for name in params)


def _parameters(fn) -> list[str]:
    return [p for p in inspect.signature(fn).parameters if p not in ("self", "cls")]


def _documented(doc: str) -> set[str]:
    """The names a numpydoc ``Parameters`` section documents."""
    m = re.search(
        r"^[ \t]*Parameters[ \t]*\n[ \t]*-{3,}[ \t]*\n(.*?)(?=^[ \t]*\w[\w ]*\n[ \t]*-{3,}|\Z)",
        doc,
        flags=re.MULTILINE | re.DOTALL,
    )
    if m is None:
        return set()
    names: set[str] = set()
    for line in m.group(1).splitlines():
        if not line or line[0].isspace():
            continue  # a description line
        head = line.split(" : ")[0] if " : " in line else line
        for part in head.split(","):
            names.add(part.strip().lstrip("*"))
    return names


def _import(module_name: str):
    if module_name == "__init__":
        return importlib.import_module(PACKAGE)
    return importlib.import_module(f"{PACKAGE}.{module_name}")


def problems(module_name: str) -> list[str]:
    """What is missing from the docstrings of ``module_name``'s ``__all__``."""
    module = _import(module_name)
    found: list[str] = []
    for name in getattr(module, "__all__", ()):
        obj = getattr(module, name)
        if not (inspect.isfunction(obj) or inspect.isclass(obj)):
            continue
        if not getattr(obj, "__module__", "").startswith(PACKAGE):
            continue
        doc = inspect.getdoc(obj) or ""
        if not doc.strip():
            found.append(f"{name}: no docstring")
            continue
        if inspect.isclass(obj):
            continue
        if _takes_parameters(obj) and not _section(doc, "Parameters"):
            found.append(f"{name}: no Parameters section")
        elif _takes_parameters(obj):
            missing = [p for p in _parameters(obj) if p not in _documented(doc)]
            if missing:
                found.append(f"{name}: Parameters does not name {', '.join(missing)}")
        if inspect.isgeneratorfunction(obj):
            if not _section(doc, "Yields"):
                found.append(f"{name}: no Yields section")
        elif not _returns_none(obj) and not _section(doc, "Returns"):
            found.append(f"{name}: no Returns section")
    return found


def _defines_all(module_name: str) -> bool:
    return "__all__" in vars(_import(module_name))


@pytest.mark.parametrize("module_name", ALL_MODULES)
def test_public_names_have_numpydoc_docstrings(module_name: str):
    if not _defines_all(module_name):
        pytest.skip(f"{PACKAGE}.{module_name} defines no __all__")
    found = set(problems(module_name))
    known = KNOWN_GAPS.get(module_name, set())
    new = sorted(found - known)
    closed = sorted(known - found)
    assert not new, f"{PACKAGE}.{module_name}: docstrings lack\n" + "\n".join(new)
    assert not closed, f"{PACKAGE}.{module_name}: closed, delete from KNOWN_GAPS:\n" + "\n".join(
        closed
    )


def test_known_gaps_name_modules_that_exist():
    assert set(KNOWN_GAPS) <= set(ALL_MODULES)


def test_every_module_defines_all():
    missing = [
        name for name in ALL_MODULES if name not in NO_ALL_REQUIRED and not _defines_all(name)
    ]
    assert missing == []


def test_section_detection():
    doc = "Summary.\n\nParameters\n----------\nx : float\n\nReturns\n-------\nfloat\n"
    assert _section(doc, "Parameters") and _section(doc, "Returns")
    assert not _section("Summary mentioning Parameters and Returns.", "Parameters", "Returns")
    assert not _section(doc, "Yields")


def test_parameter_names_are_read_from_the_section():
    doc = "S.\n\nParameters\n----------\nx1, x2 : float\n    The state.\n**changes\n    More.\n\nReturns\n-------\nfloat\n"
    assert _documented(doc) == {"x1", "x2", "changes"}

    def f(x1, x2, y, **changes):
        pass

    assert [p for p in _parameters(f) if p not in _documented(doc)] == ["y"]
