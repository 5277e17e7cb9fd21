"""``hforce tune``: deterministic for a seed, the tuned design passes verify, honest failures.

Small budgets keep these quick; the search's answer is the same whatever the machine.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from hybridforce.cli.app import app
from hybridforce.config.load import load_config
from hybridforce.studies.tune import settling_run, tune
from hybridforce.synthesis.design import design

FOAM = """# a 10 kg arm at 1 kHz on foam
environment:
  k_c: 2.0
  b_c: 0.1
setpoint:
  f_c_d: 5.0
plant:
  mass: 0.01
controller:
  rate: 1000.0
"""


def _runner() -> CliRunner:
    try:
        return CliRunner(mix_stderr=False)  # type: ignore[call-arg]
    except TypeError:
        return CliRunner()


RUNNER = _runner()


def run(*args):
    return RUNNER.invoke(app, [str(a) for a in args])


@pytest.fixture(scope="module")
def foam(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("tune") / "foam.yaml"
    path.write_text(FOAM, encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def tuned_foam(foam, tmp_path_factory):
    out = tmp_path_factory.mktemp("tuned") / "tuned.yaml"
    r = run("tune", foam, "--budget", "60", "--seed", "3", "-o", out, "--json")
    return r, out


def test_tune_json_is_deterministic_for_a_seed(foam, tuned_foam) -> None:
    first, _ = tuned_foam
    assert first.exit_code == 0, first.stderr
    again = run("tune", foam, "--budget", "60", "--seed", "3", "--json")
    assert again.exit_code == 0, again.stderr
    assert json.loads(again.stdout) == json.loads(first.stdout)


def test_tune_json_has_the_design_and_the_tune(tuned_foam) -> None:
    doc = json.loads(tuned_foam[0].stdout)
    assert doc["ok"] is True and "controller" in doc and "checks" in doc
    t = doc["tune"]
    assert t["objective"] == "distance" and t["ok"] is True and t["binding"] is None
    assert t["evaluations"] == 60
    assert t["constraints"] == {"settling_time": 1.0, "damping_min": 0.5, "rate_max": 500.0}
    assert t["pareto"] and all(p["settling_time"] <= 1.0 for p in t["pareto"])
    assert t["tuned"]["rate_min"] <= 500.0


def test_tuned_design_passes_verify_and_settles_on_the_robot(tuned_foam) -> None:
    _, out = tuned_foam
    text = out.read_text(encoding="utf-8")
    assert "foam.yaml" not in text.split("\n", 2)[2]  # the header names the source; no key does
    v = run("verify", out, "--impacts", "21", "--starts", "11")
    assert v.exit_code == 0, v.stdout + v.stderr
    d = design(load_config(out))
    t, bounced = settling_run(d, 2.5)
    assert not bounced and t is not None and t <= 1.0


def test_library_tune_without_a_robot_passes_and_beats_the_baseline() -> None:
    r = tune(load_config(None), budget=40, seed=1)
    assert r.ok and r.tuned.design.ok
    assert r.tuned.zeta_F >= 0.5 and r.tuned.settling_time <= 1.0
    assert r.value >= r.baseline_value or r.baseline.stage < 6
    assert r.constraints["rate_max"] is None


def test_infeasible_request_names_the_binding_constraint(foam) -> None:
    r = run("tune", foam, "--budget", "20", "--settling-time", "0.001", "--json")
    assert r.exit_code == 1
    doc = json.loads(r.stdout)
    assert doc["tune"]["ok"] is False
    assert doc["tune"]["binding"].startswith("settling time <= 0.001 s")
    assert "settling time <= 0.001 s" in r.stderr and "shortest reached" in r.stderr


@pytest.mark.parametrize(
    "args, flag",
    [
        (["--budget", "3"], "--budget"),
        (["--settling-time", "-1"], "--settling-time"),
        (["--settling-time", "nan"], "--settling-time"),
        (["--damping-min", "0"], "--damping-min"),
        (["--plot", "front.pdf"], "--plot"),
    ],
)
def test_bad_arguments_are_exit_2_with_one_line(foam, args, flag) -> None:
    r = run("tune", foam, *args)
    assert r.exit_code == 2
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith(f"hforce: error: {flag}"), lines


def test_an_unknown_objective_is_typers_usage_error(foam) -> None:
    r = run("tune", foam, "--objective", "speed")
    assert r.exit_code == 2 and "--objective" in r.stderr


def test_a_box_of_surfaces_is_refused(tmp_path) -> None:
    path = tmp_path / "box.yaml"
    path.write_text(FOAM.replace("k_c: 2.0", "k_c: [1.0, 4.0]"), encoding="utf-8")
    r = run("tune", path)
    assert r.exit_code == 2 and "expected one surface, found a box" in r.stderr


def test_output_may_not_overwrite_the_input(foam) -> None:
    r = run("tune", foam, "-o", foam)
    assert r.exit_code == 2
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "the input" in lines[0]


def test_help_has_an_example() -> None:
    r = run("tune", "--help")
    assert r.exit_code == 0
    assert "Examples:" in r.stdout and "hforce tune configs/" in r.stdout


def test_json_page_documents_every_tune_key(tuned_foam) -> None:
    import re

    doc = json.loads(tuned_foam[0].stdout)
    text = (Path(__file__).resolve().parents[1] / "docs" / "json.md").read_text(encoding="utf-8")
    [section] = [p for p in text.split("\n## ")[1:] if p.startswith("`hforce tune --json`")]
    words = {w for span in re.findall(r"`([^`]*)`", section) for w in re.findall(r"\w+", span)}
    keys = list(doc) + list(doc["tune"]) + list(doc["tune"]["pareto"][0])
    keys += list(doc["tune"]["constraints"]) + list(doc["tune"]["tuned"]["gains"])
    keys += list(doc["tune"]["baseline"]["gains"])
    assert not [k for k in keys if k not in words]


def test_plot_draws_the_front(tmp_path) -> None:
    pytest.importorskip("matplotlib")
    from hybridforce.output.plots import plot_tune

    r = tune(load_config(None), budget=30, seed=2)
    path = tmp_path / "front.png"
    plot_tune(r, path=path)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
