"""Docstrings of the public API: numpydoc sections where they are due.

For every module of ``hybridforce`` that defines ``__all__``, each name listed
there that is a function or class defined in ``hybridforce`` must have a
docstring. A function must also have a numpydoc ``Parameters`` section when it
takes parameters (other than ``self``/``cls``), and a ``Returns`` section (or
``Yields`` for a generator) unless its return annotation is ``None``. A class
needs a non-empty docstring (a dataclass may describe its fields in prose or
in an ``Attributes`` section).

A second test asks every module (except ``__main__`` and ``cli``) to define
``__all__``; it is expected to fail until the refactor in progress is done.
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
    info.name for info in pkgutil.iter_modules([str(PACKAGE_DIR)]) if info.name != "__main__"
)
# Modules that need not define __all__: the typer app is not an importable API.
NO_ALL_REQUIRED = {"cli"}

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


@pytest.mark.xfail(strict=False, reason="issue 10 refactor in progress")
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
