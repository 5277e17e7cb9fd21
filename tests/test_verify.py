"""hforce verify: design checks plus simulation evidence for Remark 5.2 (issue 6)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from hybridforce.cli.app import app
from hybridforce.config.load import config_from_mapping, load_config
from hybridforce.core.laws import law_names
from hybridforce.studies.verify import CHECK_IMPACT, CHECK_K0, CHECK_SWITCH, verify
from hybridforce.synthesis.design import design

ROOT = Path(__file__).resolve().parents[1]
PRINTED = ROOT / "configs" / "paper_printed.yaml"
runner = CliRunner()

ENV = {"environment": {"k_c": 10.0, "b_c": 0.3}, "setpoint": {"f_c_d": 5.0}}


def _invoke(*args):
    return runner.invoke(app, list(args))


@pytest.mark.parametrize("cfg", [None, ROOT / "configs" / "stiff.yaml"])
def test_synthesised_designs_pass(cfg):
    rep = verify(load_config(cfg), impacts=41, starts=21)
    assert rep.ok, [c for c in rep.checks if not c.passed]
    names = [c.name for c in rep.checks]
    assert {CHECK_SWITCH, CHECK_IMPACT, CHECK_K0} <= set(names)
    sw = next(c for c in rep.checks if c.name == CHECK_SWITCH)
    # the worst switch is inside L_VF(r_max), and the detail says what was tried
    assert 0.0 < sw.value <= 1.0 + 1e-9
    assert "65 impact velocities" in sw.detail and "worst V_F/r_max" in sw.detail


def test_every_design_check_is_included():
    cfg = load_config(None)
    rep = verify(cfg, impacts=11, starts=11)
    assert [c.name for c in rep.checks[: len(design(cfg).checks)]] == [
        c.name for c in design(cfg).checks
    ]


def test_paper_printed_fails_naming_q_f():
    rep = verify(load_config(PRINTED), impacts=11, starts=11)
    assert not rep.ok
    failed = [c.name for c in rep.checks if not c.passed]
    assert any("Q_f" in n for n in failed)
    assert any("gamma1" in n for n in failed)
    # every controller key is given in the printed example
    assert set(rep.given) >= {"k_f", "P_f", "gamma1", "gamma2", "x1_d"}
    assert rep.synthesised == ()


def test_given_and_synthesised_reported():
    cfg = config_from_mapping({**ENV, "controller": {"k_f": 40.0, "gamma2": 2.0}})
    rep = verify(cfg, impacts=11, starts=11)
    assert "gamma2" in rep.given and "k_f" in rep.given
    assert "gamma1" in rep.synthesised and "P_f" in rep.synthesised
    assert rep.design.gamma2 == 2.0


def test_broken_design_fails_without_crashing():
    # P_f not positive definite: the evidence cannot be computed, and says why
    cfg = config_from_mapping({**ENV, "controller": {"k_f": 40.0, "P_f": [[1.0, 2.0], [2.0, 1.0]]}})
    rep = verify(cfg, impacts=11, starts=11)
    assert not rep.ok
    for name in (CHECK_SWITCH, CHECK_IMPACT, CHECK_K0):
        c = next(c for c in rep.checks if c.name == name)
        assert not c.passed and "not computed" in c.detail
    json.dumps(rep.to_dict(), allow_nan=True)


def test_cli_design_output_passes(tmp_path):
    out = tmp_path / "d.yaml"
    r = _invoke("design", "-o", str(out))
    assert r.exit_code == 0, r.output
    r = _invoke("verify", str(out), "--json", "--impacts", "21", "--starts", "11")
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert doc["ok"] is True
    assert {"checks", "ok", "given", "synthesised", "controller"} <= set(doc)
    assert set(doc["checks"][0]) == {"name", "passed", "value", "bound", "detail"}
    # a complete design from 'design -o' has every controller key given
    assert {"k_f", "P_f", "gamma1", "gamma2", "x1_d"} <= set(doc["given"])


def test_cli_paper_printed_exit_1_json():
    r = _invoke("verify", str(PRINTED), "--json", "--impacts", "11", "--starts", "11")
    assert r.exit_code == 1, r.output
    doc = json.loads(r.stdout)
    assert doc["ok"] is False
    assert any("Q_f" in c["name"] and not c["passed"] for c in doc["checks"])


def test_cli_table_lists_given_and_checks():
    r = _invoke("verify", str(PRINTED), "--impacts", "11", "--starts", "11")
    assert r.exit_code == 1
    assert "given" in r.stdout and "Q_f positive definite" in r.stdout and "FAIL" in r.stdout
    assert "Remark 5.2" in r.stdout


@pytest.mark.parametrize(
    "args",
    [
        ["verify", str(ROOT / "tests" / "data" / "bad_negative.yaml")],
        ["verify", "/nonexistent/file.yaml"],
        ["verify", "--impacts", "1"],
        ["verify", "--t-max", "-1"],
    ],
)
def test_cli_bad_input_exit_2(args):
    r = _invoke(*args)
    assert r.exit_code == 2, r.output


def test_slow_force_loop_counts_certified_set():
    # k_c = 500: the force loop decays slowly (k_f b_c / 2 = 0.12 1/s), so f_c is not
    # within 1e-3 of f_c_d by 20 s; convergence is then certified by the invariant set
    rep = verify(load_config(ROOT / "configs" / "very_stiff.yaml"), impacts=11, starts=11)
    c = next(c for c in rep.checks if c.name == CHECK_IMPACT)
    assert c.passed and "certified invariant set" in c.detail
    assert math.isfinite(rep.evidence["impacts"]["worst_force_error"])


# ---------------------------------------------------------------------------
# The evidence on the batched engine equals the evidence run by run (issue 14)


def _reference(monkeypatch):
    """Make verify's evidence take the reference path (``simulate`` run by run)."""
    import hybridforce.studies.evidence as V

    monkeypatch.setattr(V, "_spec", lambda d, tol, law: None)


def _evidence_json(fn, d, n, law, reference):
    checks, ev = fn(d, n, 20.0, 1e-3, law, reference=reference)
    return json.dumps([[c.to_dict() for c in checks], ev], allow_nan=True)


@settings(max_examples=30, deadline=None)
@given(
    k_c=st.floats(1.0, 300.0),
    b_c=st.floats(0.03, 2.0),
    f_c_d=st.floats(1.0, 10.0),
    law=st.sampled_from(law_names()),
)
def test_batched_evidence_equals_the_reference_on_random_designs(k_c, b_c, f_c_d, law):
    """Checks and evidence JSON, impacts and K0 starts: the batch (with its reruns) is the reference, bit for bit."""
    from hybridforce.studies.evidence import blocked, impact_checks, k0_check

    cfg = config_from_mapping(
        {"environment": {"k_c": k_c, "b_c": b_c}, "setpoint": {"f_c_d": f_c_d}}
    )
    d = design(cfg)
    assume(blocked(d) is None)
    for fn, n in ((impact_checks, 31), (k0_check, 21)):
        assert _evidence_json(fn, d, n, law, False) == _evidence_json(fn, d, n, law, True)


@settings(max_examples=15, deadline=None)
@given(k_c=st.floats(1.0, 300.0), b_c=st.floats(0.03, 2.0), law=st.sampled_from(law_names()))
def test_a_lane_left_to_the_batch_is_within_its_bound_of_the_scalar_run(k_c, b_c, law):
    """The final x1, x2, f_c of every batched lane lie within their bounds of the scalar run's (equal where 0)."""
    from hybridforce.core.laws import switching_law
    from hybridforce.simulation.batch import run_batch
    from hybridforce.simulation.exact import ExactLoop
    from hybridforce.studies.evidence import blocked, certified_loop, final_uncertainty

    d = design(
        config_from_mapping({"environment": {"k_c": k_c, "b_c": b_c}, "setpoint": {"f_c_d": 5.0}})
    )
    assume(blocked(d) is None)
    p = certified_loop(d)
    x0 = np.array(
        [(0.0, v) for v in np.linspace(0.0, d.x2_star, 25)] + [(-s, 0.0) for s in (0.1, 1.0, 10.0)]
    )
    T = np.linspace(1.0, 20.0, len(x0))
    b = run_batch(p, x0, 0, law=law, t_max=T)
    u1, u2, uf = final_uncertainty(p, switching_law(law, p), b, T)
    for i in range(len(x0)):
        run = ExactLoop.start(p, tuple(x0[i]), 0, law, "kelvin-voigt", float(T[i]), 1000, None)
        if run.termination != "t_max":
            continue
        f = run.model.force(run.x1, run.x2, run.contact)
        x1, x2 = b.final_x[i]
        fb = p.k_c * x1 + p.b_c * x2 if b.final_contact[i] else 0.0
        for got, want, u in ((x1, run.x1, u1[i]), (x2, run.x2, u2[i]), (fb, f, uf[i])):
            assert abs(got - want) <= u, (x0[i].tolist(), got, want, u)


@pytest.mark.parametrize(
    "config,law",
    [(c, "hybrid") for c in ("paper_example", "stiff", "very_stiff", "robot_steel")]
    + [("paper_example", law) for law in ("disc", "threshold", "position-hysteresis")],
)
def test_cli_verify_json_is_the_reference_byte_for_byte(monkeypatch, config, law):
    """``hforce verify --json`` (default counts) prints the same bytes as with the evidence run by run."""
    args = ("verify", str(ROOT / "configs" / f"{config}.yaml"), "--law", law, "--json")
    batched = _invoke(*args)
    _reference(monkeypatch)
    reference = _invoke(*args)
    assert batched.exit_code == reference.exit_code
    assert batched.stdout == reference.stdout


def test_cli_verify_on_a_box_is_the_reference_byte_for_byte(monkeypatch, tmp_path):
    """A box with a fixed controller (one surface fails): the same bytes, batched or run by run."""
    f = tmp_path / "box.yaml"
    f.write_text(
        "environment: {k_c: [8.0, 40.0], b_c: [0.2, 0.4]}\nsetpoint: {f_c_d: 5.0}\n"
        "controller: {k_f: 40.0, x1_d: 1.58, gamma1: 0.61, gamma2: 1.98}\n"
    )
    args = ("verify", str(f), "--json", "--impacts", "15", "--starts", "11")
    batched = _invoke(*args)
    _reference(monkeypatch)
    reference = _invoke(*args)
    assert batched.exit_code == reference.exit_code == 1
    assert batched.stdout == reference.stdout
