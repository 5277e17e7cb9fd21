"""--surface K_C,B_C|worst: one controller run on another surface, said so everywhere (issue 24).

Promises: the surface that ran is the one asked for (the JSON's ``surface`` and
``environment``, the text's note), the controller is the box's (or the file's)
whatever the surface, a surface outside the certificate is run with a warning,
``worst`` is the smallest margin of the box's grid, and every bad value is one
line and exit 2.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from hybridforce.cli.app import app
from hybridforce.config.load import config_from_mapping, load_config
from hybridforce.errors import UsageError
from hybridforce.studies.run import file_design
from hybridforce.synthesis.design import design
from hybridforce.synthesis.robust import robust_design, surface_margin, worst_surface

BOX = Path(__file__).parent / "data" / "box.yaml"  # k_c in [5, 50], b_c = 0.3
CONTROLLER = ("k_p", "k_d", "k_f", "x1_d", "gamma1", "gamma2")

runner = CliRunner()


def run(*args):
    return runner.invoke(app, [str(a) for a in args])


def doc_of(result) -> dict:
    assert result.exit_code in (0, 1), (result.exit_code, result.stderr)
    return json.loads(result.stdout)


@pytest.fixture(scope="module")
def box2(tmp_path_factory) -> Path:
    """A box in both axes: k_c in [5, 50], b_c in [0.2, 0.4]."""
    path = tmp_path_factory.mktemp("box") / "box2.yaml"
    path.write_text(
        yaml.safe_dump(
            {"environment": {"k_c": [5.0, 50.0], "b_c": [0.2, 0.4]}, "setpoint": {"f_c_d": 5.0}}
        )
    )
    return path


@pytest.fixture(scope="module")
def box_controller() -> dict:
    return robust_design(load_config(BOX)).controller


# ---------------------------------------------------------------------------
# the library: which surface, which controller


def test_worst_is_the_smallest_margin_of_the_grid(box2):
    cfg = load_config(box2)
    r = robust_design(cfg)
    k, b, m = worst_surface(r)
    margins = {(kk, bb): surface_margin(cs) for kk, bb, cs in r.surfaces}
    assert len(margins) == 25 and m == min(margins.values()) == margins[(k, b)]
    chosen = file_design(cfg, "worst")
    assert (chosen.design.k_c, chosen.design.b_c) == (k, b)
    assert chosen.surface == {"k_c": k, "b_c": b, "which": "worst", "covered": True}
    assert any("worst surface" in n for n in chosen.notes)


def test_a_surface_margin_has_the_sign_of_its_verdict():
    """The worked example's controller fixed on a box reaching stiffer surfaces: some surfaces fail."""
    cfg = config_from_mapping(
        {
            "environment": {"k_c": [10.0, 200.0], "b_c": 0.3},
            "setpoint": {"f_c_d": 5.0},
            "controller": {k: v for k, v in design(load_config(None)).controller_dict().items()},
        }
    )
    from hybridforce.studies.verify_box import verify_box

    r = verify_box(cfg, n=4, random=3, impacts=5, starts=5)
    verdicts = set()
    for _, _, checks in r.surfaces:
        m = surface_margin(checks)
        verdicts.add(all(c.passed for c in checks))
        if all(c.passed for c in checks):
            assert m >= 0
        else:
            assert m <= 0
    assert verdicts == {True, False}  # both kinds of surface were seen
    k, b, m = worst_surface(r)
    assert m < 0 and not all(
        c.passed for kk, bb, cs in r.surfaces if (kk, bb) == (k, b) for c in cs
    )


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(k=st.floats(0.0, 1.0), inside=st.booleans())
def test_any_surface_runs_the_box_controller_and_says_whether_it_is_covered(k, inside):
    cfg = load_config(BOX)
    box = robust_design(cfg)
    k_c = 5.0 * 10.0**k if inside else 50.0 * 1.2 * 10.0**k  # the box is [5, 50]
    chosen = file_design(cfg, (k_c, 0.3))
    assert chosen.design.k_c == pytest.approx(k_c, rel=1e-15)
    for key in CONTROLLER:
        assert chosen.design.controller_dict()[key] == pytest.approx(box.controller[key], rel=1e-12)
    assert chosen.surface["which"] == "given" and chosen.surface["covered"] is inside
    warned = any("does not cover" in n for n in chosen.notes)
    assert warned is not inside
    assert design(chosen.config).controller_dict() == chosen.design.controller_dict()


def test_one_surface_file_runs_its_own_controller_on_another_surface():
    d0 = design(load_config(None))
    chosen = file_design(load_config(None), (20.0, 0.5))
    assert (chosen.design.k_c, chosen.design.b_c) == (20.0, 0.5)
    for key in CONTROLLER:
        assert chosen.design.controller_dict()[key] == pytest.approx(d0.controller_dict()[key])
    assert chosen.surface == {"k_c": 20.0, "b_c": 0.5, "which": "given", "covered": False}
    assert any("does not cover" in n for n in chosen.notes)


def test_one_surface_file_on_its_own_surface_is_its_design():
    cfg = load_config(None)
    chosen = file_design(cfg, (cfg.environment.k_c, cfg.environment.b_c))
    assert chosen.surface["covered"] and not chosen.notes
    assert chosen.design.controller_dict() == design(cfg).controller_dict()


def test_worst_on_one_surface_needs_a_box():
    with pytest.raises(UsageError, match="expected a box of surfaces"):
        file_design(load_config(None), "worst")


# ---------------------------------------------------------------------------
# the commands: the JSON and the text say which surface ran


def test_simulate_worst_says_so_in_the_json_and_the_text(box_controller):
    r = run("simulate", BOX, "--surface", "worst", "--json", "--t-max", "2")
    doc = doc_of(r)
    k, b, _ = worst_surface(robust_design(load_config(BOX)))
    assert doc["surface"] == {"k_c": k, "b_c": b, "which": "worst", "covered": True}
    assert doc["environment"]["k_c"] == k
    assert doc["controller"]["gamma2"] == pytest.approx(box_controller["gamma2"], rel=1e-12)
    assert "worst surface" in r.stderr
    text = run("simulate", BOX, "--surface", "worst", "--t-max", "2")
    assert "the box's worst" in text.stdout


def test_simulate_without_surface_reports_the_nominal_one():
    doc = doc_of(run("simulate", "--json", "--t-max", "1"))
    assert doc["surface"] == {"k_c": 10.0, "b_c": 0.3, "which": "nominal", "covered": True}


def test_a_surface_outside_the_box_runs_with_a_warning():
    r = run("simulate", BOX, "--surface", "80,0.3", "--json", "--t-max", "2")
    doc = doc_of(r)
    assert doc["surface"] == {"k_c": 80.0, "b_c": 0.3, "which": "given", "covered": False}
    assert doc["environment"] == {"k_c": 80.0, "b_c": 0.3}
    assert "outside the box" in r.stderr and "does not cover" in r.stderr


def test_verify_on_one_surface_of_a_box_checks_that_surface_only(box_controller):
    r = run("verify", BOX, "--surface", "20,0.3", "--impacts", "5", "--starts", "5", "--json")
    doc = doc_of(r)
    assert "robust" not in doc  # one surface, not the box
    assert doc["environment"] == {"k_c": 20.0, "b_c": 0.3}
    assert doc["surface"]["which"] == "given" and doc["surface"]["covered"] is True
    assert doc["controller"]["x1_d"] == pytest.approx(box_controller["x1_d"], rel=1e-12)
    assert r.exit_code == (0 if doc["ok"] else 1)


def test_basin_and_noise_run_on_the_surface_asked_for():
    b = doc_of(run("basin", BOX, "--surface", "8,0.3", "--grid", "4", "--json"))
    assert b["surface"] == {"k_c": 8.0, "b_c": 0.3, "which": "given", "covered": True}
    n = run("noise", BOX, "--surface", "worst", "--runs", "2", "--sigma", "0,0.5", "--law",
            "hybrid", "--t-max", "2", "--json")  # fmt: skip
    assert doc_of(n)["surface"]["which"] == "worst"


def test_verify_suggest_with_surface_is_refused():
    r = run("verify", "--surface", "20,0.3", "--suggest")
    lines = r.stderr.strip().splitlines()
    assert r.exit_code == 2 and len(lines) == 1 and "--suggest" in lines[0]


def test_worst_on_a_one_surface_file_is_one_line_and_exit_2():
    r = run("simulate", "--surface", "worst")
    lines = r.stderr.strip().splitlines()
    assert r.exit_code == 2 and r.stdout == ""
    assert len(lines) == 1 and "--surface worst: expected a box of surfaces" in lines[0]
    assert "<defaults>" in lines[0]  # the file named


# ---------------------------------------------------------------------------
# bad values: one line, exit 2, naming the option, for every command that takes it


def _one_line(result, fragment: str) -> None:
    assert result.exit_code == 2, (result.exit_code, result.stdout, result.stderr)
    assert result.stdout == "" and "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("hforce: error: --surface: "), lines
    assert fragment in lines[0], lines[0]


@pytest.mark.parametrize("value", ["abc", "1,2,3", "5", "", "5;0.3", "worst,1"])
def test_surface_not_two_numbers(value):
    _one_line(run("simulate", "--surface", value), "expected 'worst' or two numbers K_C,B_C")


@pytest.mark.parametrize("value", ["nan,0.3", "5,inf", "-inf,1"])
def test_surface_not_finite(value):
    _one_line(run("simulate", "--surface", value), "expected finite numbers")


@pytest.mark.parametrize("value", ["0,0.3", "5,-0.3", "-1,-1"])
def test_surface_not_positive(value):
    _one_line(run("simulate", "--surface", value), "expected positive numbers")


@pytest.mark.parametrize(
    "command", [["simulate"], ["verify"], ["basin"], ["noise"], ["report", "-o", "{out}"]]
)
def test_every_command_checks_surface_the_same_way(command, tmp_path):
    args = [a.replace("{out}", str(tmp_path / "r.html")) for a in command]
    _one_line(run(*args, "--surface", "1,x"), "expected 'worst' or two numbers")
    assert not (tmp_path / "r.html").exists()


def test_the_library_refuses_bad_surfaces_too():
    for bad in ((0.0, 1.0), (math.nan, 1.0), "sideways", (1.0,)):
        with pytest.raises(UsageError, match="--surface"):
            file_design(load_config(None), bad)


def test_a_given_hunt_crossley_k_is_kept_and_said_so(tmp_path):
    path = tmp_path / "hc.yaml"
    path.write_text(
        yaml.safe_dump(
            {"environment": {"k_c": 10.0, "b_c": 0.3, "model": "hunt-crossley", "k": 12.0},
             "setpoint": {"f_c_d": 5.0}}
        )
    )  # fmt: skip
    chosen = file_design(load_config(path), (20.0, 0.3))
    assert dict(chosen.design.robot.contact_params)["k"] == 12.0
    assert any("environment.k = 12 is given" in n for n in chosen.notes)
    default_k = file_design(load_config(None), (20.0, 0.3))  # Kelvin-Voigt: no such note
    assert not any("environment.k" in n for n in default_k.notes)


def test_where_each_key_came_from_is_the_files_on_any_surface(tmp_path):
    """A box's raw file: the controller was synthesised (by the robust design), not given;
    the file 'design BOX -o' wrote gives it."""
    raw = run("verify", BOX, "--surface", "20,0.3", "--impacts", "3", "--starts", "3", "--json")
    doc = doc_of(raw)
    assert {"k_f", "x1_d", "gamma1", "gamma2", "rho"} <= set(doc["synthesised"])
    assert not {"k_f", "x1_d", "gamma1", "gamma2", "rho"} & set(doc["given"])
    written = tmp_path / "design.yaml"
    assert run("design", BOX, "-o", written).exit_code == 0
    out = doc_of(
        run("verify", written, "--surface", "20,0.3", "--impacts", "3", "--starts", "3", "--json")
    )
    assert {"k_f", "x1_d", "gamma1", "gamma2"} <= set(out["given"])
    assert out["controller"]["gamma2"] == pytest.approx(doc["controller"]["gamma2"], rel=1e-12)


def test_worst_on_a_box_that_admits_no_controller_is_exit_2(tmp_path):
    path = tmp_path / "wide.yaml"
    path.write_text(
        yaml.safe_dump(
            {"environment": {"k_c": [1.0, 500.0], "b_c": [0.01, 3.0]}, "setpoint": {"f_c_d": 5.0}}
        )
    )
    r = run("simulate", path, "--surface", "worst")
    lines = r.stderr.strip().splitlines()
    assert r.exit_code == 2 and r.stdout == ""
    assert len(lines) == 1 and "expected a box that admits a controller" in lines[0]
    # a given surface still runs: the nominal surface's own design, its controller moved there
    chosen = file_design(load_config(path), (20.0, 0.5))
    assert (chosen.design.k_c, chosen.design.b_c) == (20.0, 0.5) and chosen.surface["covered"]
