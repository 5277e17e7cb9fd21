"""One controller for a box of surfaces: promises over the box, not digits."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from hybridforce.cli.app import app
from hybridforce.config.load import config_from_mapping
from hybridforce.config.model import default_config
from hybridforce.errors import ConfigError
from hybridforce.simulation.driver import simulate
from hybridforce.synthesis.design import design
from hybridforce.synthesis.robust import design_at, grid_surfaces, robust_design


def _cfg(k_c, b_c=0.3, **setpoint):
    return config_from_mapping(
        {"environment": {"k_c": k_c, "b_c": b_c}, "setpoint": {"f_c_d": 5.0, **setpoint}}
    )


@pytest.fixture(scope="module")
def foam_to_stiff():
    cfg = _cfg([5.0, 50.0])
    return cfg, robust_design(cfg)


def test_a_box_of_zero_width_is_the_nominal_design_exactly():
    r = robust_design(_cfg([10.0, 10.0]))
    d = design(default_config())
    assert r.ok and r.controller == d.controller_dict() and r.x2_star_worst == d.x2_star
    assert all(c.coverage == "grid:1" for c in r.checks)


def test_the_grid_includes_the_corners():
    pts = grid_surfaces(((5.0, 50.0), (0.1, 0.4)), 3)
    assert {(5.0, 0.1), (5.0, 0.4), (50.0, 0.1), (50.0, 0.4)} <= set(pts) and len(pts) == 9


def test_one_controller_for_a_decade_of_stiffness(foam_to_stiff):
    cfg, r = foam_to_stiff
    assert r.ok and r.x2_star_worst > 0
    assert {c.coverage for c in r.checks} == {"grid:5"}
    doc = json.loads(json.dumps(r.to_dict()))
    assert set(doc["robust"]) >= {"box", "objective", "x2_star_worst", "checks", "subrange"}
    assert all(set(c["worst"]) == {"k_c", "b_c", "value"} for c in doc["robust"]["checks"])


@settings(max_examples=12, deadline=None)
@given(k_c=st.floats(5.0, 50.0))
def test_surfaces_between_the_grid_points_pass_and_do_not_bounce(foam_to_stiff, k_c):
    """Checked independently: Section V with a P_f of its own, and certified starts simulated exactly."""
    cfg, r = foam_to_stiff
    d = design_at(cfg, r, k_c, 0.3)
    assert d.ok, [c.name for c in d.checks if not c.passed]
    assert d.x2_star >= r.x2_star_worst * (1 - 1e-6)
    p = d.loop_params()
    for x0 in [(0.0, d.x2_star), (0.0, 0.5 * d.x2_star), (-d.certified.distance, 0.0)]:
        m = simulate(p, x0, t_max=20.0, dense=False).metrics
        assert not m.bounced and m.final_q == 1
        assert math.isclose(m.final_force, 5.0, rel_tol=1e-2)


def test_an_infeasible_box_names_the_conflict_and_the_surfaces_and_a_sub_box_that_works():
    r = robust_design(_cfg([1.0, 500.0], [0.01, 3.0]))
    assert not r.ok and r.controller is None
    assert "gamma2" in r.conflict and "k_c =" in r.conflict and "b_c =" in r.conflict
    (k_lo, k_hi), (b_lo, b_hi) = r.subrange
    assert 1.0 <= k_lo < k_hi <= 500.0 and 0.01 <= b_lo < b_hi <= 3.0
    # the sub-box holds the nominal surface and admits a controller
    assert k_lo <= (1.0 * 500.0) ** 0.5 <= k_hi
    assert robust_design(_cfg([k_lo, k_hi], [b_lo, b_hi]), n=3).ok


def test_an_impossible_force_limit_is_named():
    r = robust_design(_cfg([5.0, 50.0], f_c_max=5.5))
    assert not r.ok and "f_c_max" in r.conflict


@pytest.mark.parametrize(
    "value, found",
    [
        ([5.0], "a list of 1 item"),
        ([50.0, 5.0], "[50.0, 5.0]"),
        (["soft", 5.0], "[soft, 5.0]"),
        ([0.0, 5.0], "[0.0, 5.0]"),
    ],
)
def test_bad_ranges_are_bad_input(value, found):
    with pytest.raises(ConfigError) as e:
        _cfg(value)
    (p,) = e.value.problems
    assert p.key == "environment.k_c" and p.found == found


def test_a_box_with_a_hand_made_p_f_is_exit_2(tmp_path):
    f = tmp_path / "box.yaml"
    f.write_text(
        "environment: {k_c: [5.0, 50.0], b_c: 0.3}\nsetpoint: {f_c_d: 5.0}\ncontroller: {rho: 0.01}\n",
        encoding="utf-8",
    )
    r = CliRunner().invoke(app, ["design", str(f)])
    assert r.exit_code == 2 and "rho" in r.output


def test_design_on_a_box_from_the_command_line(tmp_path):
    f = tmp_path / "box.yaml"
    f.write_text(
        "environment: {k_c: [5.0, 50.0], b_c: 0.3}\nsetpoint: {f_c_d: 5.0}\n", encoding="utf-8"
    )
    r = CliRunner().invoke(app, ["design", str(f), "--json"])
    assert r.exit_code == 0
    doc = json.loads(r.output)
    assert doc["ok"] and doc["robust"]["controller"]["k_f"] > 0


def test_verify_on_a_box_covers_grid_and_random_surfaces():
    from hybridforce.studies.verify_box import verify_box

    r = verify_box(_cfg([5.0, 50.0], [0.2, 0.4]), n=3, random=4, impacts=5, starts=5)
    assert r.ok
    names = [c.name for c in r.checks]
    assert any(n.startswith("K0:") for n in names) and any("impacts v <= x2*" in n for n in names)
    assert {c.coverage for c in r.checks} == {"grid:9+random:4"}


@pytest.mark.parametrize("law", ["hybrid", "position-hysteresis"])
def test_verify_on_a_box_is_the_same_batched_or_run_by_run(monkeypatch, law):
    """Every surface's evidence goes through verify's batched path; the box's JSON is the reference's."""
    import hybridforce.studies.evidence as V
    from hybridforce.studies.verify_box import verify_box

    calls = []
    run_batch = V.run_batch
    monkeypatch.setattr(V, "run_batch", lambda *a, **k: calls.append(1) or run_batch(*a, **k))
    cfg = _cfg([5.0, 50.0], [0.2, 0.4])
    batched = verify_box(cfg, n=2, random=2, impacts=11, starts=7, law=law).to_dict()
    # 6 surfaces x 2 families; position hysteresis names a peak: the scalar loop, no batch
    assert len(calls) == (12 if law == "hybrid" else 0)
    monkeypatch.setattr(V, "_spec", lambda d, tol, law: None)  # simulate, run by run
    reference = verify_box(cfg, n=2, random=2, impacts=11, starts=7, law=law).to_dict()
    assert json.dumps(batched) == json.dumps(reference)


def test_verify_on_a_box_finds_where_a_fixed_controller_stops_working():
    """The worked example's controller, fixed, on a box reaching stiffer surfaces: the worst one fails."""
    from hybridforce.studies.verify_box import verify_box

    d = design(default_config())
    fixed = {k: v for k, v in d.controller_dict().items()}
    cfg = config_from_mapping(
        {
            "environment": {"k_c": [10.0, 100.0], "b_c": 0.3},
            "setpoint": {"f_c_d": 5.0},
            "controller": fixed,
        }
    )
    r = verify_box(cfg, n=3, random=2, impacts=5, starts=5)
    assert not r.ok
    failing = [c for c in r.checks if not c.passed and "surfaces fail" in c.detail]
    assert failing and all(c.worst["k_c"] > 10.0 for c in failing)
    # the surfaces whose design fails are not simulated, and the checks say so
    assert any("not simulated" in c.detail for c in r.checks if not c.passed)


def test_sweep_with_one_fixed_controller_shows_where_it_stops_working(tmp_path):
    d = tmp_path / "d.yaml"
    assert CliRunner().invoke(app, ["design", "-o", str(d)]).exit_code == 0
    r = CliRunner().invoke(app, ["sweep", "--kc", "5,10,50", "--design", str(d), "--json"])
    rows = json.loads(r.output)["rows"]
    by_k = {row["k_c"]: row["fixed"] for row in rows}
    assert by_k[10.0]["design_ok"] and by_k[10.0]["hcl_certified"] == pytest.approx(
        rows[1]["hcl_certified"]
    )
    assert not by_k[50.0]["design_ok"] and by_k[50.0]["failed_checks"]
    assert all(row["fixed"]["hcl_simulated"] < 0 for row in rows)


def test_sweep_with_a_missing_design_file_is_exit_2(tmp_path):
    r = CliRunner().invoke(app, ["sweep", "--kc", "10", "--design", str(tmp_path / "none.yaml")])
    assert r.exit_code == 2


@settings(max_examples=6, deadline=None)
@given(
    k_lo=st.floats(2.0, 30.0),
    k_ratio=st.floats(1.0, 4.0),
    b_lo=st.floats(0.1, 0.4),
    b_ratio=st.floats(1.0, 2.0),
    k=st.floats(0.0, 1.0),
    b=st.floats(0.0, 1.0),
)
def test_random_boxes_hold_at_random_surfaces_inside(k_lo, k_ratio, b_lo, b_ratio, k, b):
    """On a random box, a robust design either names its conflict or holds at a random inner surface."""
    box_k, box_b = [k_lo, k_lo * k_ratio], [b_lo, b_lo * b_ratio]
    cfg = _cfg(box_k, box_b)
    r = robust_design(cfg, n=3)
    if r.controller is None:
        assert r.conflict
        return
    assert r.ok
    k_c = box_k[0] * k_ratio**k
    b_c = box_b[0] * b_ratio**b
    d = design_at(cfg, r, k_c, b_c)
    assert d.ok, [c.name for c in d.checks if not c.passed]
    for x0 in [(0.0, d.x2_star), (-d.certified.distance, 0.0)]:  # an impact at x2*, a K0 start
        m = simulate(d.loop_params(), x0, t_max=20.0, dense=False).metrics
        assert not m.bounced and m.final_q == 1


def test_a_box_design_is_first_class(tmp_path):
    """design BOX -o FILE writes the box's one controller; simulate and basin on the box or on FILE run it."""
    from typer.testing import CliRunner

    from hybridforce.cli.app import app

    box = Path(__file__).parent / "data" / "box.yaml"
    out = tmp_path / "box_design.yaml"
    runner = CliRunner()
    r = runner.invoke(app, ["design", str(box), "-o", str(out), "--json"])
    assert r.exit_code == 0, r.output
    robust = json.loads(r.stdout)["robust"]["controller"]
    written = yaml.safe_load(out.read_text())
    assert written["environment"]["k_c"] == [5.0, 50.0]
    for key, value in robust.items():
        assert written["controller"][key] == pytest.approx(value, rel=1e-12)
    for path in (box, out):
        sim = runner.invoke(app, ["simulate", str(path), "--json", "--t-max", "2"])
        ctl = json.loads(sim.stdout)["controller"]
        assert ctl["gamma1"] == pytest.approx(robust["gamma1"], rel=1e-12), path
        assert "box's robust controller" in sim.stderr or "box's robust controller" in sim.output
    v = runner.invoke(app, ["verify", str(out), "--impacts", "5", "--starts", "5", "--json"])
    assert v.exit_code == 0, v.output


def test_a_box_on_a_light_arm_reports_the_gains_it_checks(tmp_path):
    """On m != 1 the box's controller has the mass-following k_p, k_d its surfaces were checked with,
    and the file 'design -o' writes re-certifies (design and verify pass it)."""
    from typer.testing import CliRunner

    from hybridforce.cli.app import app

    cfg = config_from_mapping(
        {
            "environment": {"k_c": [4.99, 5.01], "b_c": [0.0495, 0.0502]},
            "setpoint": {"f_c_d": 5.0},
            "plant": {"mass": 0.002},
        }
    )
    r = robust_design(cfg)
    assert r.ok
    assert r.controller["k_p"] == pytest.approx(0.004) and r.controller["k_d"] == pytest.approx(
        0.001
    )
    designs = [item[-1] if isinstance(item, tuple) else item for item in r.designs]
    assert designs and all(d.k_p == r.controller["k_p"] for d in designs)
    src = tmp_path / "box.yaml"
    src.write_text(yaml.safe_dump(
        {"environment": {"k_c": [4.99, 5.01], "b_c": [0.0495, 0.0502]},
         "setpoint": {"f_c_d": 5.0}, "plant": {"mass": 0.002}}
    ))  # fmt: skip
    out = tmp_path / "design.yaml"
    runner = CliRunner()
    assert runner.invoke(app, ["design", str(src), "-o", str(out)]).exit_code == 0
    assert runner.invoke(app, ["design", str(out)]).exit_code == 0
    assert (
        runner.invoke(app, ["verify", str(out), "--impacts", "5", "--starts", "5"]).exit_code == 0
    )
