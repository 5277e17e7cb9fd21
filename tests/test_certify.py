"""The design can be trusted: design exit 0 implies verify exit 0 (issue: Remark 5.2 in the synthesis).

Promises tested here:
* every impact (0, v), 0 <= v <= x2*, of a passing design switches inside L_VF(r_max);
* a design that passes ``design`` passes ``verify`` (design => verify), over hundreds of
  designs across the supported ranges;
* a slow (overdamped) position loop certifies every start from rest;
* f_c_max is checked against the peak force over the certified impacts;
* values outside the supported ranges are input errors, not passes.
"""

from __future__ import annotations

import math
import random

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hybridforce.config.load import config_from_mapping
from hybridforce.errors import ConfigError
from hybridforce.simulation.driver import simulate
from hybridforce.studies.verify import CHECK_K0, verify
from hybridforce.synthesis.certify import (
    certified_distance,
    free_flight_impact,
    impact,
    impact_scan,
    impact_velocity_sup,
    lyapunov_value,
)
from hybridforce.synthesis.checks import CHECK_PEAK, CHECK_SWITCH
from hybridforce.synthesis.design import design

BASE = {"environment": {"k_c": 10.0, "b_c": 0.3}, "setpoint": {"f_c_d": 5.0}}


def _cfg(controller=None, setpoint=None, environment=None):
    m = {
        "environment": {**BASE["environment"], **(environment or {})},
        "setpoint": {**BASE["setpoint"], **(setpoint or {})},
    }
    if controller:
        m["controller"] = controller
    return config_from_mapping(m)


def _check(d, name):
    return next(c for c in d.checks if c.name == name)


# ---------------------------------------------------------------------------
# The examples, each a regression test


def test_stiff_position_gain_gets_a_gamma2_that_switches_inside():
    """k_p = 10000 used to pass design with V_F/r_max 1.04-1.06 at the switch; verify failed."""
    cfg = _cfg({"k_f": 40.0, "k_p": 10000.0})
    d = design(cfg)
    assert d.ok, [c for c in d.checks if not c.passed]
    assert d.gamma2_min < d.gamma2 <= d.gamma2_max_switch < d.gamma2_max
    assert d.impacts.worst_ratio <= 1.0
    # independent: simulate the fastest certified impact and read the state at the switch
    r = simulate(d.loop_params(), (0.0, d.x2_star), 0, t_max=5.0, dense=False)
    x = next(e.x for e in r.events if e.kind == "jump" and e.q == 1)
    assert lyapunov_value(d.P_f, d.x1_F, *x) <= d.r_max * (1 + 1e-9)
    assert verify(cfg, impacts=41, starts=21).ok


def test_the_default_gamma2_is_unchanged_where_remark_5_2_already_holds():
    """The worked example: gamma2 stays the midpoint of [gamma2_min, gamma2_max] (1.98 N, Sec. VII)."""
    d = design(_cfg())
    assert d.gamma2_max_switch == d.gamma2_max
    assert d.gamma2 == pytest.approx(0.5 * (d.gamma2_min + d.gamma2_max), rel=1e-12)
    assert d.gamma2 == pytest.approx(1.98, abs=0.005)


def test_slow_position_loop_certifies_every_start_from_rest():
    """k_d = 10 (overdamped kappa_P): free flight never reaches x2*, so K0 is unbounded, not a failure."""
    cfg = _cfg({"k_f": 40.0, "k_d": 10.0})
    d = design(cfg)
    assert d.ok
    assert d.certified.unbounded and "overdamped" in d.certified.reason
    doc = d.to_dict()["bounds"]["certified_start"]
    assert doc["unbounded"] is True and doc["distance"] is None and doc["reason"]
    rep = verify(cfg, impacts=21, starts=21)
    assert rep.ok, [c for c in rep.checks if not c.passed]
    assert "unbounded" in _check(rep, CHECK_K0).detail


def test_overdamped_free_flight_stays_below_its_supremum():
    """The supremum lambda x1_d is approached from below, never reached (impact_velocity_sup)."""
    p = design(_cfg({"k_d": 10.0})).loop_params()
    sup = impact_velocity_sup(p)
    v = [free_flight_impact(p, dist) for dist in np.geomspace(1e-3, 1e4, 15)]
    # increasing until rounding takes over, then equal to the supremum to the last digits
    assert all(a <= b * (1 + 1e-12) for a, b in zip(v, v[1:]))
    assert all(x <= sup * (1 + 1e-12) for x in v)
    assert v[0] < 0.5 * sup and v[-1] == pytest.approx(sup, rel=1e-12)


def test_underdamped_position_loop_has_no_supremum():
    p = design(_cfg()).loop_params()
    assert math.isinf(impact_velocity_sup(p))
    assert not certified_distance(p, 4.0).unbounded


def test_huge_damping_gain_is_an_input_error():
    """k_d = 1e308 used to pass design and then simulate non-finite."""
    with pytest.raises(ConfigError) as info:
        _cfg({"k_d": 1.0e308})
    (problem,) = info.value.problems
    assert problem.key == "controller.k_d" and "[1e-06, 1e+06]" in problem.expected


def test_f_c_max_is_checked_against_the_peak_over_certified_impacts():
    """f_c_max 6: the certified start (-1, 0) peaks at 6.82 N, so the design must fail, naming the check."""
    cfg = _cfg(setpoint={"f_c_max": 6.0})
    d = design(cfg)
    assert not d.ok
    peak = _check(d, CHECK_PEAK)
    assert not peak.passed and peak.value == d.to_dict()["bounds"]["peak_force_certified"]
    run = simulate(d.loop_params(), (-1.0, 0.0), 0, t_max=10.0, f_c_max=6.0)
    assert run.metrics.peak_force == pytest.approx(6.82, abs=0.01)
    assert run.metrics.peak_force <= peak.value  # (-1, 0) is certified: its impact is in the scan
    assert not verify(cfg, impacts=21, starts=21).ok


def test_f_c_max_above_the_peak_passes_and_every_certified_start_respects_it():
    d0 = design(_cfg())
    cfg = _cfg(setpoint={"f_c_max": d0.impacts.peak_force * 1.001})
    d = design(cfg)
    assert d.ok and _check(d, CHECK_PEAK).passed
    p = d.loop_params()
    for dist in np.linspace(0.01, d.certified.distance, 15):
        m = simulate(p, (-dist, 0.0), 0, t_max=10.0, dense=False, f_c_max=d.f_c_max).metrics
        assert not m.exceeds_f_c_max


def test_corner_where_remark_5_2_did_not_follow_from_items_a_to_e():
    """k_c 0.5, b_c 5, f_c_d 50, f_c_max 60: design passed but the switch came at V_F/r_max 1.0000012."""
    cfg = config_from_mapping(
        {"environment": {"k_c": 0.5, "b_c": 5.0}, "setpoint": {"f_c_d": 50.0, "f_c_max": 60.0}}
    )
    d = design(cfg)
    rep = verify(cfg, impacts=41, starts=21)
    assert d.ok == rep.ok
    assert d.impacts.worst_ratio <= 1.0 + 1e-9 or not d.ok


def test_design_and_verify_report_the_same_remark_5_2_numbers():
    """One implementation: verify's Remark 5.2 check is the design's, number for number."""
    cfg = _cfg({"k_f": 40.0, "k_p": 10000.0})
    d = design(cfg)
    rep = verify(cfg, impacts=41, starts=21)
    assert _check(rep, CHECK_SWITCH) == _check(d, CHECK_SWITCH)
    # and the sampled simulations find no switch worse than the refined scan
    assert rep.evidence["impacts"]["worst_switch_ratio"] <= d.impacts.worst_ratio * (1 + 1e-9)


def test_impact_scan_worst_is_an_upper_bound_on_a_fine_sample():
    d = design(_cfg({"k_f": 40.0, "k_p": 300.0}))
    p = d.loop_params()
    scan = impact_scan(p, d.P_f, d.r_max, d.x2_star)
    fine = [impact(p, d.P_f, d.r_max, float(v)).ratio for v in np.linspace(0, d.x2_star, 1001)]
    assert max(fine) <= scan.worst_ratio * (1 + 1e-12)


# ---------------------------------------------------------------------------
# design exit 0 => verify exit 0, across the supported ranges


def _log_uniform(rng: random.Random, lo: float, hi: float) -> float:
    return 10.0 ** rng.uniform(math.log10(lo), math.log10(hi))


def _draw(rng: random.Random) -> dict:
    """A random request: stiff to soft, over- and underdamped, k_f near or far from omega^2/k_c."""
    k_c = _log_uniform(rng, 1e-3, 1e5)
    ctl = {"k_p": _log_uniform(rng, 1e-3, 1e6), "k_d": _log_uniform(rng, 1e-3, 1e4)}
    if rng.random() < 0.7:
        ctl["k_f"] = (
            _log_uniform(rng, 1.0, 1e4) / k_c * rng.choice([1.0, _log_uniform(rng, 0.3, 3.0)])
        )
    f_c_d = _log_uniform(rng, 1e-2, 1e3)
    sp = {"f_c_d": f_c_d}
    if rng.random() < 0.3:
        sp["f_c_max"] = f_c_d * _log_uniform(rng, 1.01, 5.0)
    env = {"k_c": k_c, "b_c": _log_uniform(rng, 1e-4, 1e3)}
    return {"environment": env, "setpoint": sp, "controller": ctl}


def test_design_pass_implies_verify_pass_on_300_draws():
    """At least 200 passing designs across the ranges, and verify passes every one of them."""
    rng = random.Random(20261215)
    passed, failures = 0, []
    for _ in range(300):
        cfg = config_from_mapping(_draw(rng))
        d = design(cfg)
        if not d.ok:
            continue
        passed += 1
        rep = verify(cfg, impacts=21, starts=21)
        if not rep.ok:
            failures.append((cfg, [c.name for c in rep.checks if not c.passed]))
    assert passed >= 200
    assert failures == []


@settings(max_examples=40, deadline=None)
@given(st.integers(min_value=0, max_value=2**32 - 1))
def test_design_pass_implies_verify_pass_property(seed: int):
    cfg = config_from_mapping(_draw(random.Random(seed)))
    if design(cfg).ok:
        rep = verify(cfg, impacts=21, starts=21)
        assert rep.ok, [c for c in rep.checks if not c.passed]


def test_start_outside_names_why_and_agrees_with_k0():
    from hybridforce.synthesis.certify import start_outside

    d = design(_cfg())
    dc = d.certified.distance
    assert start_outside(d, (-0.5 * dc, 0.0), 0, "hybrid") is None
    assert "x the certified distance" in start_outside(d, (-2.0 * dc, 0.0), 0, "hybrid")
    assert start_outside(d, (0.0, 0.5 * d.x2_star), 0, "hybrid") is None
    assert "x2*" in start_outside(d, (0.0, 2.0 * d.x2_star), 0, "hybrid")
    assert start_outside(d, (d.x1_F, 0.0), 1, "hybrid") is None
    assert "no certified set" in start_outside(d, (-0.5 * dc, 0.0), 0, "disc")


def test_simulate_says_when_the_start_is_not_certified():
    from typer.testing import CliRunner

    from hybridforce.cli.app import app

    runner = CliRunner()
    from pathlib import Path

    stiff = Path(__file__).resolve().parents[1] / "configs" / "very_stiff.yaml"
    far = runner.invoke(app, ["simulate", str(stiff)])
    assert far.exit_code == 1
    assert "outside the certified set" in far.output and "exit 1 because" in far.output
    near = runner.invoke(app, ["simulate"])
    assert near.exit_code == 0 and "outside the certified set" not in near.output
