"""hforce basin: grids of initial states against the certified sets (issue 6)."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from hybridforce.cli.app import app
from hybridforce.config.load import load_config
from hybridforce.simulation.driver import simulate
from hybridforce.studies.basin import Grid, basin, default_grid, parse_range
from hybridforce.studies.frontier import stop_for
from hybridforce.synthesis.certify import certified_distance, in_K0
from hybridforce.synthesis.design import design

ROOT = Path(__file__).resolve().parents[1]
runner = CliRunner()


@pytest.fixture(scope="module")
def d():
    return design(load_config(None))


@pytest.mark.parametrize("law,q0", [("hybrid", 0), ("hybrid", 1), ("disc", 0), ("disc", 1)])
def test_small_grid_fractions_and_no_certified_bounce(d, law, q0):
    r = basin(d, default_grid(d, q0, 12), law, q0)
    assert r.bounced.shape == (12, 12)
    for f in (r.no_bounce_fraction, r.certified_fraction, r.success_fraction):
        assert 0.0 <= f <= 1.0
    assert r.certified_bounced == 0 and r.certified_not_converged == 0 and not r.defect
    if law == "hybrid" or q0 == 1:
        assert r.certified.any()
    else:
        assert (
            not r.certified.any() and r.reference_mask.any()
        )  # disc, q0 = 0: K0 for comparison only


def test_verdicts_match_simulate(d):
    # basin runs the simulator's event loop without metrics; the verdicts must be simulate's
    g = Grid((-3.0, 0.8), (-6.0, 6.0), 7)
    r = basin(d, g, "hybrid", 0)
    stop = stop_for(d, "hybrid")
    for k, x2 in enumerate(r.x2):
        for i, x1 in enumerate(r.x1):
            s = simulate(d.loop_params(), (x1, x2), 0, t_max=20.0, dense=False, stop=stop)
            assert s.metrics.bounced == r.bounced[k, i]
            assert s.metrics.jumps == r.jumps[k, i]


def test_k0_on_axis_is_certified_distance(d):
    dc = certified_distance(d.loop_params(), d.x2_star).distance
    p = d.loop_params()
    assert in_K0(p, d.x2_star, -0.999 * dc, 0.0)
    assert not in_K0(p, d.x2_star, -1.001 * dc, 0.0)
    assert in_K0(p, d.x2_star, 0.0, 0.0) and not in_K0(p, d.x2_star, 0.1, 0.0)


def test_jobs_do_not_change_result(d):
    g = Grid((-3.0, 0.8), (-6.0, 6.0), 10)
    a, b = basin(d, g, "hybrid", 0, jobs=1), basin(d, g, "hybrid", 0, jobs=2)
    for f in ("bounced", "jumps", "converged", "certified"):
        assert np.array_equal(getattr(a, f), getattr(b, f))


def test_cli_json_jobs_identical_and_csv(tmp_path):
    docs = []
    for j in ("1", "2"):
        out = tmp_path / f"b{j}.csv"
        r = runner.invoke(app, ["basin", "--grid", "12", "--jobs", j, "--json", "--csv", str(out)])
        assert r.exit_code == 0, r.output
        docs.append(r.stdout)
    assert docs[0] == docs[1]
    doc = json.loads(docs[0])
    assert {
        "controller",
        "grid",
        "no_bounce_fraction",
        "certified_fraction",
        "certified_bounced",
    } <= set(doc)
    assert set(doc["controller"]) == {"k_p", "k_d", "k_f", "x1_d", "gamma1", "gamma2"}
    assert doc["grid"]["n"] == 12 and len(doc["grid"]["x1"]) == 2
    assert doc["grid"]["n_contact"] == 12  # the default range crosses the surface: 12 more columns
    assert doc["certified_bounced"] == 0
    rows = list(csv.DictReader(io.StringIO((tmp_path / "b1.csv").read_text())))
    assert len(rows) == 12 * (12 + 12)
    assert {"x1", "x2", "bounced", "jumps", "converged"} <= set(rows[0])
    assert (tmp_path / "b1.csv").read_text() == (tmp_path / "b2.csv").read_text()


def test_cli_both_laws_and_plot(tmp_path):
    png = tmp_path / "b.png"
    r = runner.invoke(
        app,
        [
            "basin",
            "--grid",
            "8",
            "--law",
            "both",
            "--q0",
            "1",
            "--x1",
            "-1..1",
            "--x2",
            "-9..9",
            "--json",
            "--plot",
            str(png),
        ],
    )
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert set(doc["by_law"]) == {"hybrid", "disc"}
    assert doc["grid"]["x1"] == [-1.0, 1.0]
    assert png.stat().st_size > 0


@pytest.mark.parametrize(
    "args",
    [
        ["--x1", "1..-1"],
        ["--x1", "0..0"],
        ["--x2", "abc"],
        ["--x2", "1..2..3"],
        ["--x1", "nan..1"],
        ["--grid", "1"],
        ["--grid", "x"],
        ["--law", "bang-bang"],
        ["--q0", "2"],
        ["--plot", "b.pdf"],
    ],
)
def test_cli_bad_values_exit_2(args):
    r = runner.invoke(app, ["basin", *args])
    assert r.exit_code == 2, r.output


def test_parse_range():
    assert parse_range("-4.5..1e-1", "--x1") == (-4.5, 0.1)
    with pytest.raises(ValueError, match="--x2"):
        parse_range("3..2", "--x2")


def test_certified_bounce_is_a_loud_defect(monkeypatch):
    # pretend every start is certified: the bouncing ones must be reported, exit code 1
    import hybridforce.studies.basin as bs

    monkeypatch.setattr(bs, "in_K0", lambda *a: True)
    monkeypatch.setattr(bs, "in_K0_array", lambda p, x2s, x1, x2: np.ones(np.shape(x1), bool))
    r = runner.invoke(app, ["basin", "--grid", "10", "--json"])
    assert r.exit_code == 1
    assert "DEFECT" in r.stderr
    doc = json.loads(r.stdout)
    assert doc["certified_bounced"] > 0 and doc["defect"] is True


def test_failing_design_has_no_certified_set():
    d = design(load_config(ROOT / "configs" / "paper_printed.yaml"))
    r = basin(d, Grid((-2.0, 1.0), (-5.0, 5.0), 6), "hybrid", 0)
    assert not r.certified.any() and r.certificate.startswith("none")
