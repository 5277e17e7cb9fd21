"""The study figures (issue 13, part 3): ``noise --plot`` and ``basin --plot``, and the counts they show.

noise: sigma on a numeric axis; the bounce panel says when nothing bounced; false
detections (a switch to force control while x1 < 0) and impacts above x2* are
counted in the study, the JSON, the table and the figure. Every figure is
rendered and its layout checked (tests/layout_check.py).
"""

from __future__ import annotations

import dataclasses
import functools
import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

pytest.importorskip("matplotlib")

from layout_check import assert_clean_layout  # noqa: E402  (tests/ is on the path)
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402

from hybridforce import design, load_config, plots  # noqa: E402
from hybridforce import noise as nz  # noqa: E402
from hybridforce.cli import app  # noqa: E402

runner = CliRunner()
SIGMAS = (0.0, 0.01, 0.5, 1.0, 2.0)


@functools.cache
def worked():
    d = design(load_config(None))
    assert d.ok
    return d


@functools.cache
def study(runs: int = 8):
    """A small noise study of the worked example, its drawn traces and the noise-free run."""
    d = worked()
    p = d.loop_params()
    laws = ("hybrid", "threshold", "disc")
    res = nz.noise_study(p, SIGMAS, laws, runs=runs, t_max=3.0, x2_star=d.x2_star)
    traces, clean = nz.noise_traces(p, SIGMAS, (-1.0, 0.0), 0, 10.0, 1000.0, 0.0, 0)
    return res, traces, clean


def _axes(fig, label: str):
    found = [a for a in fig.axes if a.get_label() == label]
    assert found, [a.get_label() for a in fig.axes]
    return found[0]


def _noise_figure():
    res, traces, clean = study()
    return plots.plot_noise(
        res, traces, clean, design=worked(), sigmas=[s for s in SIGMAS if s > 0]
    )


# ---------------------------------------------------------------------------
# the counts, in the sampled loop


def test_a_switch_before_contact_is_a_false_detection():
    """gamma2 below zero: the hybrid law switches at the first sample, at x1 = -1 in free air."""
    d = worked()
    p = dataclasses.replace(d.loop_params(), gamma1=-2.0, gamma2=-1.0)
    r = nz.run_sampled(p, (-1.0, 0.0), 0, law="hybrid", runs=3, t_max=2.0)
    assert (r.free_air_switches >= 1).all()
    cell = nz.summarise("hybrid", 0.0, 0.0, r, None, d.x2_star)
    assert cell.false_detection_runs == 3
    assert cell.false_detections_mean >= 1.0


def test_position_hysteresis_switches_in_free_air_and_is_counted():
    """Its switch at |x1| <= phi1 happens before the surface: counted, noise-free, once per run."""
    d = worked()
    r = nz.run_sampled(d.loop_params(), (-1.0, 0.0), 0, law="position-hysteresis", runs=2)
    assert r.free_air_switches.tolist() == [1, 1]


def test_noise_free_runs_count_nothing():
    d = worked()
    for law in ("hybrid", "threshold", "disc"):
        r = nz.run_sampled(d.loop_params(), (-1.0, 0.0), 0, law=law, runs=2, t_max=5.0)
        cell = nz.summarise(law, 0.0, 0.0, r, None, d.x2_star)
        assert r.free_air_switches.tolist() == [0, 0], law
        assert (cell.false_detection_runs, cell.impacts_above_x2_star) == (0, 0), law
        assert cell.false_detections_mean == 0.0


def test_an_impact_faster_than_x2_star_is_counted():
    """A start moving at 2 x2* towards the surface, 0.01 mm from it: its impact exceeds x2*."""
    d = worked()
    v = 2.0 * d.x2_star
    r = nz.run_sampled(d.loop_params(), (-0.01, v), 0, law="hybrid", runs=2, t_max=1.0)
    assert (r.impact_velocity > d.x2_star).all()
    assert nz.summarise("hybrid", 0.0, 0.0, r, None, d.x2_star).impacts_above_x2_star == 2
    assert nz.summarise("hybrid", 0.0, 0.0, r, None, None).impacts_above_x2_star is None


@settings(max_examples=6)
@given(sigma=st.sampled_from([0.5, 1.0, 2.0]), seed=st.integers(0, 50))
def test_the_count_agrees_with_the_events_of_the_same_run(sigma, seed):
    """The study's count of one run equals the jumps to q = 1 at x1 < 0 among its events."""
    d = worked()
    p = d.loop_params()
    r = nz.run_sampled(p, (-1.0, 0.0), 0, law="hybrid", runs=1, t_max=2.0, sigma=sigma, seed=seed)
    one = nz.sampled_result(p, (-1.0, 0.0), 0, "hybrid", 2.0, 1000.0, sigma, 0.0, seed)
    jumps = [e for e in one.events if e.kind == "jump" and e.q == 1 and e.x[0] < 0.0]
    assert int(r.free_air_switches[0]) == len(jumps)


def test_noise_json_and_table_carry_the_counts():
    args = ["noise", "--runs", "4", "--t-max", "3", "--sigma", "0,2", "--law", "hybrid"]
    r = runner.invoke(app, args + ["--json"])
    doc = json.loads(r.stdout)
    assert doc["x2_star"] == pytest.approx(worked().x2_star)
    clean, noisy = doc["results"]
    assert (clean["false_detection_runs"], clean["impacts_above_x2_star"]) == (0, 0)
    assert noisy["false_detection_runs"] == 4  # sigma = 2 N, gamma2 = 1.98 N: every run
    assert 0 <= noisy["impacts_above_x2_star"] <= 4
    text = runner.invoke(app, args).stdout
    for word in ("false", "detection", "x2*"):  # the headers (wrapped at their spaces)
        assert word in text


# ---------------------------------------------------------------------------
# the noise figure


def test_sigma_axis_is_numeric():
    fig = _noise_figure()
    res = study()[0]
    for label in ("bounce rate", "false detections", "switches"):
        ax = _axes(fig, label)
        for line in ax.get_lines():
            xs = np.asarray(line.get_xdata(), dtype=float)
            if xs.size:
                assert xs.tolist() == sorted({r.sigma for r in res}), label
    ax = _axes(fig, "switches")
    FigureCanvasAgg(fig).draw()
    lo, hi = ax.get_xlim()
    assert lo < 0.0 and hi > 2.0
    shown = [(loc, lab.get_text()) for loc, lab in zip(ax.get_xticks(), ax.get_xticklabels())]
    shown = [(loc, t) for loc, t in shown if lo <= loc <= hi and t]
    assert len(shown) >= 3
    for loc, text in shown:  # each label says where it is: a real axis, not categories
        assert float(text.replace("\u2212", "-")) == pytest.approx(loc)


def test_bounce_panel_says_no_bounce_and_counts_are_drawn():
    fig = _noise_figure()
    res = study()[0]
    texts = [t.get_text() for t in _axes(fig, "bounce rate").texts]
    total = sum(r.runs for r in res)
    assert any(f"no bounce in {total} runs" in t for t in texts)
    axf = _axes(fig, "false detections")
    shares = sorted({round(100.0 * r.false_detection_runs / r.runs, 9) for r in res})
    drawn = sorted({round(float(y), 9) for line in axf.get_lines() for y in line.get_ydata()})
    assert set(shares) <= set(drawn)
    labels = [t.get_text() for t in axf.get_legend().get_texts()]
    assert any("false detection" in t for t in labels)
    assert any("above $x_2^*$" in t for t in labels)


def test_bounce_panel_without_the_note_when_something_bounced():
    res, traces, clean = study()
    bounced = [dataclasses.replace(res[0], bounce_rate=0.5)] + list(res[1:])
    fig = plots.plot_noise(bounced, traces, clean, design=worked())
    assert not any("no bounce" in t.get_text() for t in _axes(fig, "bounce rate").texts)


def test_header_names_switch_counts_false_detections_and_fast_impacts():
    fig = _noise_figure()
    head = fig._suptitle.get_text()
    assert "jumps 1-" not in head
    assert "switches of $q$ per run" in head
    assert "force control in free air" in head  # sigma = 2 N switches before the surface
    assert "impact above $x_2^*$" in head


def test_noise_figure_layout_is_clean():
    assert_clean_layout(_noise_figure())
    res, _, clean = study()
    assert_clean_layout(plots.plot_noise(res, [], clean, design=worked()))
