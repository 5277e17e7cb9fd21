"""hforce verify --suggest: the nearest design that passes verify (issue 23 §5)."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

from hybridforce.cli.app import app
from hybridforce.config.load import load_config
from hybridforce.studies.suggest import controller_mapping, suggest
from hybridforce.studies.verify import verify

ROOT = Path(__file__).resolve().parents[1]
FOLLOW_UP = ROOT / "configs" / "follow_up.yaml"
runner = CliRunner()
FAST = {"impacts": 21, "starts": 11}
FAST_ARGS = ["--impacts", "21", "--starts", "11"]


@pytest.fixture(scope="module")
def follow_up():
    cfg = load_config(FOLLOW_UP)
    rep = verify(cfg, **FAST)
    return cfg, rep, suggest(cfg, rep, **FAST)


def test_follow_up_fails_and_its_suggestion_passes_verify(follow_up):
    cfg, rep, s = follow_up
    assert not rep.ok
    assert {c.name for c in rep.checks if not c.passed} == {
        "gamma1 in [gamma1_min, gamma1_max]",
        "gamma2 in [gamma2_min, gamma2_max]",
        "ell_gamma1 misses L_VF(r_max)",
    }
    assert s is not None and s.ok
    assert all(c.passed for c in s.report.checks)
    # the thresholds change; the gains the file fixed (k_p, k_d) do not
    assert {c.key for c in s.changes} == {"gamma1", "gamma2"}
    assert all(c.given for c in s.changes)
    ctl = s.controller()
    assert ctl["k_p"] == 10.0 and ctl["k_d"] == 0.1
    assert ctl["gamma1"] < ctl["gamma2"]
    assert all(c.repairs for c in s.changes)
    assert set().union(*(c.repairs for c in s.changes)) == set(s.failed)


def test_changes_are_the_difference_of_the_controllers(follow_up):
    _, rep, s = follow_up
    was, now = controller_mapping(rep.design), s.controller()
    diff = {k for k in was.keys() | now.keys() if was.get(k) != now.get(k)}
    assert {c.key for c in s.changes} == diff
    for c in s.changes:
        assert (c.was, c.now) == (was[c.key], now[c.key])
    total = sum(c.relative for c in s.changes if c.given)
    assert math.isclose(total, s.relative_change)


def test_deterministic(follow_up):
    cfg, rep, s = follow_up
    again = suggest(cfg, rep, **FAST)
    assert json.dumps(again.to_dict()) == json.dumps(s.to_dict())


def test_printed_p_f_is_repaired_through_rho():
    cfg = load_config(ROOT / "configs" / "paper_printed.yaml")
    s = suggest(cfg, **FAST)
    assert s is not None and s.ok
    keys = {c.key for c in s.changes}
    assert "P_f" in keys and "k_f" not in keys
    assert "Q_f positive definite (Lemma 5.1, eq. (11))" in next(
        c.repairs for c in s.changes if c.key == "P_f"
    )


def test_passing_design_has_no_suggestion():
    cfg = load_config(None)
    assert suggest(cfg, **FAST) is None
    r = runner.invoke(app, ["verify", *FAST_ARGS, "--suggest", "--json"])
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["suggestion"] is None


def test_json_suggestion_null_without_the_flag():
    r = runner.invoke(app, ["verify", str(FOLLOW_UP), *FAST_ARGS, "--json"])
    assert r.exit_code == 1
    assert json.loads(r.stdout)["suggestion"] is None


def test_cli_writes_a_design_that_verify_passes(tmp_path):
    out = tmp_path / "fixed.yaml"
    r = runner.invoke(
        app, ["verify", str(FOLLOW_UP), *FAST_ARGS, "--suggest", "-o", str(out), "--json"]
    )
    assert r.exit_code == 1, r.output  # verify's own verdict on the input
    doc = json.loads(r.stdout)
    sug = doc["suggestion"]
    assert sug["ok"] is True
    assert {c["key"] for c in sug["changes"]} == {"gamma1", "gamma2"}
    assert {"controller", "changes", "ok"} <= set(sug)
    written = load_config(out)
    keys = {k.split(".", 1)[1] for k in written.given if k.startswith("controller.")}
    assert {"k_p", "k_d", "k_f", "x1_d", "gamma1", "gamma2", "P_f"} <= keys
    for key, value in sug["controller"].items():
        got = written.controller.P_f if key == "P_f" else getattr(written.controller, key)
        assert (list(map(list, got)) if key == "P_f" else got) == value
    r2 = runner.invoke(app, ["verify", str(out), *FAST_ARGS])
    assert r2.exit_code == 0, r2.output


def test_cli_table_names_changes_and_repairs():
    r = runner.invoke(app, ["verify", str(FOLLOW_UP), *FAST_ARGS, "--suggest"])
    assert r.exit_code == 1
    assert "suggestion: passes verify" in r.stdout
    assert "gamma2 in [gamma2_min, gamma2_max]" in r.stdout.split("suggestion:")[1]


def test_output_naming_the_input_is_refused(tmp_path):
    src = tmp_path / "in.yaml"
    shutil.copy(FOLLOW_UP, src)
    before = src.read_text()
    r = runner.invoke(app, ["verify", str(src), "--suggest", "-o", str(src)])
    assert r.exit_code == 2
    assert "CONFIG" in r.stderr
    assert src.read_text() == before


def test_output_without_suggest_is_refused(tmp_path):
    r = runner.invoke(app, ["verify", str(FOLLOW_UP), "-o", str(tmp_path / "x.yaml")])
    assert r.exit_code == 2
    assert "--suggest" in r.stderr
