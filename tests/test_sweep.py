"""Tests of hybridforce.studies.sweep and ``hforce sweep``: Table I regenerated, row by row.

Range parsing (the 1-2-5 series, log-spaced points, bad ranges) is checked on
:func:`parse_kc` and through the command line, where bad input exits with
code 2 and one line on stderr. The JSON keys of a row are part of the
interface (issue 4) and are checked by name. ``--jobs`` must not change the
result: the JSON of ``--jobs 1`` and ``--jobs 2`` is compared exactly.
The frontier values themselves are checked by simulation in test_analysis.py.
"""

from __future__ import annotations

import csv
import functools
import io
import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from hybridforce import paper
from hybridforce.cli.app import app
from hybridforce.studies.sweep import SweepOptions, parse_kc, row_specs, series_125

ROOT = Path(__file__).resolve().parents[1]
ROW_KEYS = {
    "k_c", "b_c", "f_c_d", "k_f", "k_p", "k_d", "x1_d", "x2_star", "gamma1", "gamma2",
    "hcl_certified", "hcl_simulated", "hcl_first_bounce", "disc_simulated", "disc_first_bounce", "paper",
}  # fmt: skip
PAPER_KEYS = {"x1_d", "x2_star", "k_f", "hcl", "disc"}

runner = CliRunner()


def hforce(*args: str):
    return runner.invoke(app, list(args), catch_exceptions=False)


@functools.cache
def sweep_json(*args: str) -> dict:
    r = hforce("sweep", *args, "--json")
    assert r.exit_code == 0, r.stderr
    return json.loads(r.stdout)


# ---------------------------------------------------------------------------
# range parsing


def test_range_125_series():
    assert parse_kc("1..500") == [1, 2, 5, 10, 20, 50, 100, 200, 500]
    assert parse_kc("2..20") == [2, 5, 10, 20]
    assert parse_kc("0.1..1") == pytest.approx([0.1, 0.2, 0.5, 1.0])
    assert parse_kc("3..30") == [5, 10, 20]
    assert series_125(1, 1) == [1.0]


def test_range_points_log_spaced():
    vals = parse_kc("1..1000", points=4)
    assert vals == pytest.approx([1.0, 10.0, 100.0, 1000.0], rel=1e-12)
    assert parse_kc("5..5", points=1) == [5.0]


def test_list():
    assert parse_kc("1,5,10") == [1.0, 5.0, 10.0]
    assert parse_kc(" 2.5 , 7 ") == [2.5, 7.0]
    assert parse_kc("500") == [500.0]


@pytest.mark.parametrize(
    "text,points,fragment",
    [
        ("500..1", None, "reversed"),
        ("3..4", None, "1-2-5"),
        ("0..10", None, "positive"),
        ("-1..10", None, "positive"),
        ("-1,5", None, "positive"),
        ("0", None, "positive"),
        ("abc", None, "number"),
        ("1..x", None, "range"),
        ("1,,5", None, "number"),
        ("", None, "number"),
        ("nan", None, "positive"),
        ("1..inf", None, "positive"),
        ("1..10", 0, "--points"),
        ("1,5", 3, "range"),
    ],
)
def test_bad_kc(text, points, fragment):
    with pytest.raises(ValueError, match=fragment):
        parse_kc(text, points)


@pytest.mark.parametrize("kc", ["500..1", "3..4", "0..10", "-1,5", "garbage"])
def test_bad_kc_cli_exits_2(kc):
    r = hforce("sweep", "--kc", kc, "--json")
    assert r.exit_code == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("hforce: error: --kc:"), r.stderr
    assert r.stdout == ""


def test_points_without_range_cli_exits_2():
    r = hforce("sweep", "--kc", "1,5", "--points", "3")
    assert r.exit_code == 2
    assert len(r.stderr.strip().splitlines()) == 1


# ---------------------------------------------------------------------------
# rows and their k_f


def test_row_specs_paper_rows_and_others():
    """Table I rows take the paper's k_f (40, not 16, for k_c = 10); others omega^2/k_c."""
    specs = {s.k_c: s for s in row_specs([2.0, 10.0, 100.0], SweepOptions())}
    assert specs[10.0].k_f == 40.0 and specs[10.0].paper is paper.table_row(10.0)
    assert specs[100.0].k_f == 4.0
    assert specs[2.0].paper is None
    assert specs[2.0].k_f == pytest.approx(20.0**2 / 2.0)
    printed = row_specs([10.0], SweepOptions(printed_k_f=True))[0]
    assert printed.k_f == 16.0


# ---------------------------------------------------------------------------
# the command line


def test_jobs_do_not_change_the_result():
    """--jobs 1 and --jobs 2 give identical JSON (parsed, compared exactly)."""
    one = sweep_json("--kc", "5,10,20", "--jobs", "1")
    two = sweep_json("--kc", "5,10,20", "--jobs", "2")
    assert one == two
    assert [r["k_c"] for r in one["rows"]] == [5.0, 10.0, 20.0]


def test_json_row_keys():
    """The keys of a row are part of the interface; paper is null for a row Table I does not have."""
    doc = sweep_json("--kc", "2,10")
    rows = {r["k_c"]: r for r in doc["rows"]}
    for r in rows.values():
        assert ROW_KEYS <= set(r), ROW_KEYS - set(r)
    assert rows[2.0]["paper"] is None
    assert set(rows[10.0]["paper"]) == PAPER_KEYS
    pr = paper.table_row(10.0)
    assert rows[10.0]["paper"] == {
        "x1_d": pr.x1_d,
        "x2_star": pr.x2_star,
        "k_f": 16.0,
        "hcl": pr.hcl,
        "disc": pr.disc,
    }
    r = rows[10.0]
    assert r["k_f"] == 40.0
    # frontier values are starts x1^0 < 0 (mm), ordered: certified inside simulated, simulated short of the first bounce
    assert r["hcl_simulated"] <= r["hcl_certified"] < 0
    assert r["hcl_first_bounce"] < r["hcl_simulated"]
    assert r["disc_first_bounce"] < r["disc_simulated"] < 0
    # the design column matches Table I (k_c = 10, x2* = 4.4007) to its printed precision
    assert r["x2_star"] == pytest.approx(pr.x2_star, rel=3e-3)


def test_csv_and_markdown_files(tmp_path):
    c, m = tmp_path / "t.csv", tmp_path / "t.md"
    r = hforce("sweep", "--kc", "2,10", "--csv", str(c), "--markdown", str(m))
    assert r.exit_code == 0, r.stderr
    rows = list(csv.DictReader(io.StringIO(c.read_text())))
    assert [float(row["k_c"]) for row in rows] == [2.0, 10.0]
    assert {k for k in ROW_KEYS if k != "paper"} <= set(rows[0])
    assert float(rows[1]["k_f"]) == 40.0 and rows[0]["hcl_first_bounce"] == ""
    lines = [ln for ln in m.read_text().splitlines() if ln.startswith("|")]
    assert len(lines) == 4  # header, separator, two rows
    assert set(lines[1]) <= set("|-: ")
    assert lines[2].startswith("| 2 ") and lines[3].startswith("| 10 ")


def test_table1_yaml_runs():
    """configs/table1.yaml loads and regenerates the paper's eight rows."""
    r = hforce("sweep", str(ROOT / "configs" / "table1.yaml"), "--json")
    assert r.exit_code == 0, r.stderr
    doc = json.loads(r.stdout)
    assert [row["k_c"] for row in doc["rows"]] == [row.k_c for row in paper.TABLE_I]
    assert all(row["paper"] is not None for row in doc["rows"])
    assert doc["options"]["search_range"] == 100.0


def test_fig8_draws_the_papers_stiffnesses_from_certified_starts():
    """Fig. 8's default: k_c = 5, 10, 25, 50, each from inside K0; none bounces, every impact within x2*."""
    from hybridforce.studies.sweep import FIG8_K_C, run_sweep_trajectories

    runs = run_sweep_trajectories()
    assert len(runs) == len(FIG8_K_C) == 4
    for label, (r, d) in runs.items():
        assert not r.metrics.bounced, label
        assert r.metrics.impact_velocity <= d.x2_star * (1 + 1e-9), label
