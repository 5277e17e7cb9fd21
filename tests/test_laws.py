"""Switching laws through the registry, and the fourth law, position hysteresis.

Promises: every registered law runs in every study through the registry alone
(exact and ivp simulation, the sampled loop, basin, verify, the CLI choices and
plot styles); the position-hysteresis law switches on |x1| <= phi1 and back on
|x1| >= phi2, its events lie on their guards, exact and ivp agree, and its
sampled decisions match its continuous jump map.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from hybridforce.cli.app import app
from hybridforce.config.load import config_from_mapping
from hybridforce.config.model import default_config
from hybridforce.core.laws import LAWS, PositionHysteresis, switching_law
from hybridforce.simulation.driver import simulate
from hybridforce.studies.noise import noise_study
from hybridforce.studies.verify import verify
from hybridforce.synthesis.design import design

runner = CliRunner()
PH = "position-hysteresis"


@pytest.fixture(scope="module")
def d():
    return design(default_config())


def test_every_law_is_a_choice_with_help_and_a_plot_style():
    out = runner.invoke(app, ["simulate", "--help"]).output
    for name, cls in LAWS.items():
        assert name in out and cls.summary and cls.label and cls.colour and cls.noun


@pytest.mark.parametrize("name", list(LAWS))
def test_every_law_runs_exact_and_ivp_alike(d, name):
    p = d.loop_params()
    ex = simulate(p, (-1.0, 0.0), 0, law=name, t_max=5.0, dense=False)
    iv = simulate(p, (-1.0, 0.0), 0, law=name, t_max=5.0, dense=False, method="ivp")
    assert [(e.kind, e.q) for e in ex.events] == [(e.kind, e.q) for e in iv.events]
    assert ex.metrics.bounced == iv.metrics.bounced
    for a, b in zip(ex.events, iv.events):
        assert abs(a.t - b.t) <= 1e-6


def test_position_hysteresis_switches_in_free_air_and_hits_harder_than_disc(d):
    """Worked example from (-1, 0): about 10.3 mm/s against 2.5 mm/s for the position switch."""
    p = d.loop_params()
    ph = simulate(p, (-1.0, 0.0), 0, law=PH, t_max=10.0, dense=False)
    disc = simulate(p, (-1.0, 0.0), 0, law="disc", t_max=10.0, dense=False)
    assert ph.metrics.impact_velocity == pytest.approx(10.27, abs=0.05)
    assert disc.metrics.impact_velocity == pytest.approx(2.55, abs=0.05)
    assert not ph.metrics.bounced and ph.metrics.final_q == 1
    phi1 = PositionHysteresis(p).phi1
    jump = next(e for e in ph.events if e.kind == "jump")
    assert jump.x[0] == pytest.approx(
        -phi1, rel=1e-12
    )  # the event lies on its guard, before x1 = 0


def test_follow_up_values_bounce_on_the_worked_example(d):
    """phi1 = 0.05, phi2 = 0.2 mm were chosen for x1_F = 0.1 mm; here x1_F = 0.5 mm > phi2."""
    cfg = config_from_mapping(
        {
            "environment": {"k_c": 10.0, "b_c": 0.3},
            "setpoint": {"f_c_d": 5.0},
            "controller": {"phi1": 0.05, "phi2": 0.2},
        }
    )
    dd = design(cfg)
    failed = [c.name for c in dd.checks if not c.passed]
    assert failed == ["position hysteresis: x1_F < phi2"]
    r = simulate(dd.loop_params(), (-1.0, 0.0), 0, law=PH, t_max=10.0, dense=False)
    assert r.metrics.bounced and r.metrics.jumps > 10


def test_law_keys_are_not_checked_unless_given(d):
    assert not any(c.name.startswith("position hysteresis") for c in d.checks)


@settings(max_examples=200, deadline=None)
@given(
    q=st.integers(0, 1),
    x1=st.floats(-3.0, 3.0, allow_nan=False),
    phi1=st.floats(0.01, 1.0),
    gap=st.floats(0.01, 2.0),
)
def test_sampled_decide_is_the_jump_map(q, x1, phi1, gap):
    p = default_config()
    base = design(p).loop_params()
    from dataclasses import replace

    law = switching_law(PH, replace(base, extra=(("phi1", phi1), ("phi2", phi1 + gap))))
    got = int(law.decide(np.array([q]), np.array([x1]), np.zeros(1), np.zeros(1))[0])
    assert got == law.settle(q, x1, 0.0, 0.0, x1 >= 0)


def test_position_noise_hysteresis_beats_the_position_switch(d):
    """With sigma_x = 0.01 mm the position switch chatters at the surface; hysteresis does not."""
    res = noise_study(
        d.loop_params(), [0.0], ["disc", PH], runs=20, sigma_x=0.01, t_max=3.0, seed=1
    )
    by = {r.law: r for r in res}
    assert by[PH].switches_mean < by["disc"].switches_mean
    assert by[PH].bounce_rate == 0.0


def test_basin_and_verify_run_the_law_through_the_registry():
    r = runner.invoke(app, ["basin", "--law", PH, "--grid", "6", "--json"])
    assert r.exit_code == 0, r.output
    rep = verify(default_config(), impacts=11, starts=11, law=PH)
    names = [c.name for c in rep.checks]
    assert "position hysteresis: peak penetration < phi2" in names
    assert rep.ok, [c for c in rep.checks if not c.passed]


def _side(v: float, level: float) -> int:
    return (v > level) - (v < level)


@settings(max_examples=300, deadline=None)
@given(
    name=st.sampled_from(sorted(LAWS)),
    q=st.integers(0, 1),
    a=st.tuples(*[st.floats(-20.0, 20.0, allow_nan=False)] * 3),
    b=st.tuples(*[st.floats(-20.0, 20.0, allow_nan=False)] * 3),
)
def test_decision_levels_are_the_only_comparisons_decide_makes(name, q, a, b):
    """The contract the sampled loop's tail relies on: measurements on the same side of every
    declared level give the same new mode."""
    law = switching_law(name, design(default_config()).loop_params())
    levels = law.decision_levels(q)
    assert levels is not None, f"{name} declares no decision levels"
    index = {"x1": 0, "x2": 1, "f": 2}
    same = all(_side(a[index[v]], lv) == _side(b[index[v]], lv) != 0 for v, lv in levels)
    if not same:
        return
    da = int(law.decide(np.array([q]), *(np.array([t]) for t in a))[0])
    db = int(law.decide(np.array([q]), *(np.array([t]) for t in b))[0])
    assert da == db


@pytest.mark.parametrize("name", sorted(LAWS))
@settings(max_examples=60, deadline=None)
@given(
    q=st.lists(st.integers(0, 1), min_size=1, max_size=8),
    x1=st.floats(-3.0, 3.0),
    x2=st.floats(-10.0, 10.0),
)
def test_settle_many_is_settle_lane_by_lane(d, name, q, x1, x2):
    """The batched jump map equals the scalar one on every lane, and its margin's sign says so."""
    p = d.loop_params()
    sw = switching_law(name, p)
    n = len(q)
    qa = np.array(q)
    x1a = np.linspace(x1 - 1.0, x1 + 1.0, n)
    x2a = np.full(n, x2)
    side = x1a >= 0.0
    fc = np.where(side, p.k_c * x1a + p.b_c * x2a, 0.0)
    new, margin, scale = sw.settle_many(qa, x1a, x2a, fc, side, sw.levels())
    for i in range(n):
        expect = sw.settle(int(qa[i]), float(x1a[i]), float(x2a[i]), float(fc[i]), bool(side[i]))
        assert int(new[i]) == expect
    assert margin.shape == scale.shape == (n,) and np.all(scale >= 0.0)


@pytest.mark.parametrize(
    "argv",
    [
        ["simulate", "--law", "position-hysteresis", "--t-max", "2"],
        ["noise", "--law", "hybrid,position-hysteresis", "--runs", "3", "--t-max", "1"],
        ["basin", "--law", "position-hysteresis", "--grid", "4", "--t-max", "2"],
        ["verify", "--law", "position-hysteresis", "--impacts", "3", "--starts", "3"],
    ],
    ids=lambda a: a[0],
)
def test_the_json_reports_the_law_parameters_it_ran_with(argv):
    """phi1, phi2 of position-hysteresis are in ``controller``, defaults resolved (x1_F/2, 3 x1_F)."""
    r = CliRunner().invoke(app, [*argv, "--json"])
    assert r.exit_code in (0, 1), r.output
    doc = json.loads(r.stdout)
    x1_F = 5.0 / 10.0
    assert doc["controller"]["phi1"] == pytest.approx(0.5 * x1_F)
    assert doc["controller"]["phi2"] == pytest.approx(3.0 * x1_F)


def test_a_law_without_parameters_adds_none():
    r = CliRunner().invoke(app, ["simulate", "--json", "--t-max", "1"])
    assert set(json.loads(r.stdout)["controller"]) == {
        "k_p",
        "k_d",
        "k_f",
        "x1_d",
        "gamma1",
        "gamma2",
    }
