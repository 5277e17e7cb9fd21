"""Start-up: importing the package, ``hforce --version`` and ``hforce design`` load neither scipy nor matplotlib.

scipy (``scipy.optimize``, ``scipy.integrate``) and matplotlib are most of
the package's import time, and only some commands need them, so they are
imported inside the functions that use them. Each check runs in a fresh
interpreter (``sys.executable``), since this test process has long imported
both. No timing is asserted here: ``benchmarks/run.py`` measures start-up.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from hybridforce import __version__

REPO = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "PYTHONPATH": str(REPO), "OPENBLAS_NUM_THREADS": "1"}
HEAVY = ("scipy", "matplotlib")


def _python(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, *args], capture_output=True, text=True, env=ENV, timeout=60, cwd=REPO
    )


def _imported(importtime_stderr: str) -> set[str]:
    """Module names in ``python -X importtime`` output (``import time: self | cum | name``)."""
    out = set()
    for line in importtime_stderr.splitlines():
        if line.startswith("import time:") and line.count("|") == 2:
            out.add(line.rsplit("|", 1)[1].strip())
    return out


def _heavy(names: set[str]) -> list[str]:
    return sorted(n for n in names if n.split(".", 1)[0] in HEAVY)


@pytest.mark.parametrize("module", ["hybridforce", "hybridforce.cli.app"])
def test_import_loads_no_scipy_or_matplotlib(module: str) -> None:
    code = f"import sys, {module}; print(' '.join(sorted(sys.modules)))"
    proc = _python("-c", code)
    assert proc.returncode == 0, proc.stderr
    loaded = set(proc.stdout.split())
    assert module in loaded  # the check itself works
    assert not _heavy(loaded), f"import {module} loaded {_heavy(loaded)[:10]}"


def test_version_loads_no_scipy_or_matplotlib() -> None:
    proc = _python("-X", "importtime", "-m", "hybridforce", "--version")
    assert proc.returncode == 0, proc.stderr
    assert __version__ in proc.stdout
    imported = _imported(proc.stderr)
    assert "hybridforce.cli.app" in imported  # importtime output was read
    assert not _heavy(imported), f"hforce --version imported {_heavy(imported)[:10]}"
    assert "scipy" not in proc.stderr and "matplotlib" not in proc.stderr


@pytest.mark.parametrize("args", [[], ["configs/paper_example.yaml"], ["--json"]])
def test_design_loads_no_scipy_or_matplotlib(args: list[str]) -> None:
    """``hforce design`` synthesises with :mod:`hybridforce.core.roots`, not ``scipy.optimize``.

    The modules are read from ``sys.modules`` as the process exits (``-X importtime``
    does not list a module imported through ``importlib.import_module``).
    """
    code = (
        "import atexit, runpy, sys\n"
        "atexit.register(lambda: sys.stderr.write('\\nMODULES ' + ' '.join(sorted(sys.modules))))\n"
        f"sys.argv = ['hforce', 'design', *{args!r}]\n"
        "runpy.run_module('hybridforce', run_name='__main__')\n"
    )
    proc = _python("-c", code)
    assert proc.returncode == 0, proc.stderr
    assert "r_max" in proc.stdout  # the design was computed and printed
    loaded = set(proc.stderr.rsplit("MODULES ", 1)[1].split())
    assert {
        "hybridforce.synthesis.design",
        "hybridforce.synthesis.certify",
        "hybridforce.core.roots",
    } <= loaded
    assert not _heavy(loaded), f"hforce design loaded {_heavy(loaded)[:10]}"


@pytest.mark.parametrize(
    "first", ["", "import hybridforce.studies.verify", "import hybridforce.synthesis.design"]
)
def test_the_lazy_api_is_the_eager_one(first: str) -> None:
    """``hybridforce.design`` and ``hybridforce.simulate`` are the functions, whatever was imported first."""
    code = (
        f"{first}\n"
        "import hybridforce, hybridforce.synthesis.design as d, hybridforce.simulation.driver as s\n"
        "from hybridforce import *\n"
        "assert hybridforce.design is d.design is design, hybridforce.design\n"
        "assert hybridforce.simulate is s.simulate is simulate, hybridforce.simulate\n"
        "assert set(hybridforce.__all__) <= set(dir(hybridforce))\n"
        "assert all(getattr(hybridforce, n) is globals()[n] for n in hybridforce.__all__)\n"
        "print('ok')\n"
    )
    proc = _python("-c", code)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["ok"]


def test_ivp_method_still_dispatches_to_the_reference_module() -> None:
    """The lazy ``ivp`` entry of METHODS imports :mod:`hybridforce.simulation.ivp` on first use."""
    code = (
        "import sys\n"
        "from hybridforce.simulation.driver import METHODS, simulate\n"
        "from hybridforce.synthesis.design import design\n"
        "from hybridforce.config.model import default_config\n"
        "assert 'hybridforce.simulation.ivp' not in sys.modules\n"
        "p = design(default_config()).loop_params()\n"
        "r = simulate(p, (-1.0, 0.0), t_max=2.0, method='ivp', dense=False)\n"
        "print(r.method, 'hybridforce.simulation.ivp' in sys.modules)\n"
    )
    proc = _python("-c", code)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["ivp", "True"]


def test_design_loads_no_pydantic() -> None:
    """typer 0.2x coerces options with pydantic; ``hforce design`` defers that until needed."""
    proc = _python("-X", "importtime", "-m", "hybridforce", "design", "configs/paper_example.yaml")
    assert proc.returncode == 0, proc.stderr
    imported = _imported(proc.stderr)
    assert "hybridforce.synthesis.design" in imported
    assert not [n for n in imported if n.split(".", 1)[0] == "pydantic"]


def _design_params():
    """The design command's click parameters, its help option included, and a context."""
    import typer.main

    from hybridforce.cli.app import app

    group = typer.main.get_command(app)
    ctx = group.make_context("hforce", ["design"], resilient_parsing=True)
    cmd = group.get_command(ctx, "design")
    sub = cmd.make_context("design", [], parent=ctx, resilient_parsing=True)
    return cmd.get_params(sub), sub


@pytest.mark.parametrize("given", [None, "configs/paper_example.yaml", "", "x y.yaml", True, False])
def test_deferred_coercion_is_typers_coercion(given) -> None:
    """Each design parameter coerces a value (or raises) as typer's own coercion does."""
    import typer.core

    from hybridforce.cli.app import DeferredCoercion

    _TyperParameter = getattr(typer.core, "_TyperParameter", None)
    if not hasattr(_TyperParameter, "get_runtime_param"):
        pytest.skip("this typer coerces without pydantic: nothing is deferred")
    params, ctx = _design_params()
    checked = 0
    for param in params:
        if not isinstance(param, _TyperParameter):
            continue
        if (
            isinstance(given, bool) != (param.type_descriptor.annotation is bool)
            and given is not None
        ):
            continue
        outcomes = []
        for coercion in (DeferredCoercion(), None):
            param._runtime_param = coercion
            try:
                outcomes.append(("value", param.process_value(ctx, given)))
            except Exception as e:  # typer.BadParameter, from its vendored click
                outcomes.append(("error", type(e), str(e)))
        param._runtime_param = None
        assert outcomes[0] == outcomes[1], param.name
        checked += 1
    assert checked >= 2


RICH_RENDERING = ("rich.console", "rich.table", "rich.text")


@pytest.mark.parametrize("columns", [None, "80", "200"], ids=["100 columns", "80", "200"])
@pytest.mark.parametrize("fast", [True, False], ids=["plain", "through-rich"])
def test_design_off_a_terminal_loads_no_rich_console(fast: bool, columns: str | None) -> None:
    """Off a terminal ``hforce design`` writes its tables itself (``cli.console.PlainStdout``).

    Neither ``-X importtime`` nor ``sys.modules`` at exit shows rich's console,
    table or text (``output.tables``, imported through ``importlib``, is only in the
    latter), at the default width (100) and at ``COLUMNS`` 80 and 200, where the
    tables are split and wrapped. With ``TTY_COMPATIBLE=0`` rich decides "not a
    terminal" and prints, as before: then they are loaded (so this check can tell).
    """
    env = {k: v for k, v in ENV.items() if k not in ("FORCE_COLOR", "TTY_COMPATIBLE", "COLUMNS")}
    if columns is not None:
        env["COLUMNS"] = columns
    if not fast:
        env["TTY_COMPATIBLE"] = "0"
    code = (
        "import atexit, runpy, sys\n"
        "atexit.register(lambda: sys.stderr.write('\\nMODULES ' + ' '.join(sorted(sys.modules))))\n"
        "sys.argv = ['hforce', 'design', 'configs/paper_example.yaml']\n"
        "runpy.run_module('hybridforce', run_name='__main__')\n"
    )
    proc = subprocess.run(
        [sys.executable, "-X", "importtime", "-c", code],
        capture_output=True, text=True, env=env, timeout=60, cwd=REPO,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "| r_max " in proc.stdout and "checks: all pass" in proc.stdout
    width = int(columns or 100)
    # the worked example's table, 186 wide, is split at 80 and 100
    assert ("hforce design (continued)" in proc.stdout) is (width < 186)
    assert max(len(line) for line in proc.stdout.splitlines()) <= width
    imported = _imported(proc.stderr)
    loaded = set(proc.stderr.rsplit("MODULES ", 1)[1].split())
    assert "hybridforce.synthesis.design" in imported and "hybridforce.output.tables" in loaded
    assert "hybridforce.output.terminal" in loaded  # FitTable: the tables' rendering
    for name in RICH_RENDERING:
        assert (name in imported) is (not fast), name
        assert (name in loaded) is (not fast), name
