"""hforce export: the exported controller's u equals the sampled loop's, sample by sample."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest
from typer.testing import CliRunner

from hybridforce.cli.app import app
from hybridforce.config.load import load_config
from hybridforce.core.laws import LAWS
from hybridforce.core.robot import SensorFilter
from hybridforce.output.export import LAW_CODES, python_source, render
from hybridforce.studies.export_check import (
    c_compiler,
    check_export,
    exported_controller,
    replay_cases,
)
from hybridforce.synthesis.design import design

REPO = Path(__file__).resolve().parents[1]
FOAM = REPO / "configs" / "robot_foam.yaml"

try:
    RUNNER = CliRunner(mix_stderr=False)  # type: ignore[call-arg]
except TypeError:
    RUNNER = CliRunner()


@pytest.fixture(scope="module")
def foam():
    return design(load_config(FOAM))


FILTERS = {
    "none": SensorFilter(),
    "lowpass-cutoff": SensorFilter("lowpass", cutoff=30.0),
    "lowpass-coefficient": SensorFilter("lowpass", coefficient=0.2),
    "moving-average": SensorFilter("moving-average", samples=5),
}


def _variant(d, flt, u_max=40.0, k_v=0.05, delay=0.003, bias=0.3):
    """The foam design with a filter, u_max, k_v, a delay (1.5 samples) and a bias."""
    robot = replace(d.robot, filter=flt, u_max=u_max, delay=delay, delay_samples=None, bias=bias)
    return replace(d, robot=robot, controller=replace(d.controller, k_v=k_v))


def _short(d):
    return [(n, x0, q0, min(t, 1.5)) for n, x0, q0, t in replay_cases(d)][:4] + [
        c for c in replay_cases(d) if c[2] == 1
    ]


def test_every_law_of_the_registry_is_exported():
    assert set(LAWS) == set(LAW_CODES)


@pytest.mark.parametrize("law", list(LAWS))
@pytest.mark.parametrize("flt", list(FILTERS))
def test_python_export_equals_the_sampled_loop(foam, law, flt):
    d = _variant(foam, FILTERS[flt])
    e = exported_controller(d, law)
    res = check_export(d, render(e, "python"), "python", law=law, cases=_short(d))
    assert res.ok, res.to_dict()
    assert res.max_rel_diff <= 1e-12
    assert sum(r.samples for r in res.runs) > 1000


@pytest.mark.parametrize("law", list(LAWS))
@pytest.mark.parametrize("flt", ["none", "lowpass-cutoff", "moving-average"])
def test_c_export_equals_the_sampled_loop(foam, law, flt):
    if c_compiler() is None:
        pytest.skip("no C compiler (cc, gcc, clang) on PATH: the C export is not checked")
    d = _variant(foam, FILTERS[flt])
    e = exported_controller(d, law)
    res = check_export(d, render(e, "c"), "c", law=law, cases=_short(d))
    assert res.skipped is None
    assert res.ok, res.to_dict()


def test_moving_average_resums_past_1024_samples(foam):
    """The moving average re-sums every 1024 samples (math.fsum): both exports follow."""
    d = _variant(foam, FILTERS["moving-average"])
    cases = [("long", (-0.5, 0.0), 0, 6.0)]  # 3000 samples at 500 Hz
    e = exported_controller(d, "hybrid")
    assert check_export(d, render(e, "python"), "python", cases=cases).ok
    if c_compiler() is not None:
        assert check_export(d, render(e, "c"), "c", cases=cases).ok


def test_the_delay_and_bias_are_the_plants(foam):
    """A delay and a bias change the run, not the controller: the export has neither."""
    d = _variant(foam, FILTERS["none"], delay=0.0, bias=0.0)
    late = _variant(foam, FILTERS["none"], delay=0.005, bias=1.0)
    assert (
        python_source(exported_controller(d)).split('"""', 2)[2]
        == python_source(exported_controller(late)).split('"""', 2)[2]
    )
    assert check_export(late, render(exported_controller(late), "python"), "python").ok


def test_units_si_equals_mm_after_conversion(foam):
    d = _variant(foam, FILTERS["lowpass-cutoff"])
    ns_mm: dict = {}
    ns_si: dict = {}
    exec(python_source(exported_controller(d, units="mm")), ns_mm)
    exec(python_source(exported_controller(d, units="si")), ns_si)
    a, b = ns_mm["HybridForceController"](), ns_si["HybridForceController"]()
    for k in range(400):
        x1, x2, f = -1.0 + 0.01 * k, 30.0 * math.cos(0.05 * k), 10.0 * math.sin(0.03 * k) ** 2
        ua, ub = a.step(f, x1, x2), b.step(f, x1 / 1000.0, x2 / 1000.0)
        assert a.mode == b.mode
        assert ub == pytest.approx(ua, rel=1e-12, abs=1e-12)
    res = check_export(d, render(exported_controller(d, units="si"), "python"), "python", "si")
    assert res.ok and res.max_rel_diff <= 1e-12


def test_python_file_imports_without_hybridforce(foam, tmp_path):
    path = tmp_path / "controller.py"
    path.write_text(render(exported_controller(foam), "python"), encoding="utf-8")
    code = (
        "import sys; sys.path.insert(0, sys.argv[1]); import controller;"
        "assert 'hybridforce' not in sys.modules and 'numpy' not in sys.modules;"
        "c = controller.HybridForceController(); c.reset(0);"
        "print(c.step(0.0, -1.0, 0.0), c.mode, controller.__doc__.count('SHA-256'))"
    )
    out = subprocess.run(
        [sys.executable, "-I", "-c", code, str(tmp_path)],
        capture_output=True, text=True, timeout=60, cwd=tmp_path,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    u, mode, sha = out.stdout.split()
    assert float(u) == pytest.approx(min(foam.robot.u_max, foam.k_p * (1.0 + foam.x1_d)))
    assert mode == "0" and sha == "1"


@pytest.mark.parametrize("law", ["hybrid", "position-hysteresis"])
def test_ros2_round_trip_through_from_parameters(foam, tmp_path, law):
    d = _variant(foam, FILTERS["moving-average"], u_max=math.inf)
    e = exported_controller(d, law)
    params = render(e, "ros2")
    assert (
        params.splitlines()[
            [ln.strip() for ln in params.splitlines()].index("ros__parameters:") - 1
        ]
        == "hybrid_force_controller:"
    )
    for key in ("k_p", "k_d", "k_f", "k_v", "x1_d", "gamma1", "gamma2", "phi1", "phi2", "samples"):
        assert any(ln.strip().startswith(f"{key}:") and "#" in ln for ln in params.splitlines())
    path = tmp_path / "params.yaml"
    path.write_text(params, encoding="utf-8")
    ns: dict = {}
    exec(python_source(e), ns)
    cls = ns["HybridForceController"]
    assert cls.from_parameters(path).parameters == cls().parameters
    res = check_export(d, python_source(e), "ros2", law=law, cases=_short(d), parameters=params)
    assert res.ok, res.to_dict()


def test_cli_writes_and_checks(tmp_path):
    out = tmp_path / "h.h"
    r = RUNNER.invoke(app, ["export", str(FOAM), "--lang", "c", "-o", str(out)])
    assert r.exit_code == 0, r.stderr
    assert "hforce_controller_step" in out.read_text()
    r = RUNNER.invoke(app, ["export", str(FOAM), "--lang", "python", "--check", "--json"])
    assert r.exit_code == 0, r.stderr
    doc = json.loads(r.stdout)
    assert set(doc) == {"lang", "method", "tolerance", "max_rel_diff", "runs", "skipped", "ok"}
    assert doc["ok"] and doc["lang"] == "python" and doc["max_rel_diff"] <= 1e-12
    assert {"name", "x0", "q0", "t_max", "samples", "switches", "max_rel_diff", "ok"} == set(
        doc["runs"][0]
    )
    r = RUNNER.invoke(app, ["export", str(FOAM), "--lang", "ros2"])
    assert r.exit_code == 0 and "ros__parameters:" in r.stdout


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["--lang", "java"], "--lang"),
        ([], "--lang"),
        (["--lang", "c", "--units", "furlong"], "--units"),
        (["--lang", "c", "--json"], "--json"),
        (["--lang", "c", "--law", "nope"], "--law"),
    ],
)
def test_bad_arguments_exit_2(args, fragment):
    r = RUNNER.invoke(app, ["export", str(FOAM), *args])
    assert r.exit_code == 2
    assert fragment in r.stderr
    if fragment != "--law":  # typer's own choice check is its usage block
        assert len(r.stderr.strip().splitlines()) == 1, r.stderr


def test_help_has_an_example():
    r = RUNNER.invoke(app, ["export", "--help"])
    assert r.exit_code == 0 and "Example" in r.stdout and "hforce export" in r.stdout
