"""The study figures (issue 13, part 3): ``noise --plot`` and ``basin --plot``, and what they show.

noise: sigma on a numeric axis; the bounce panel says when nothing bounced; false
detections (a switch to force control while x1 < 0) and impacts above x2* are
counted in the study, the JSON, the table and the figure. basin: the contact side
x1 >= 0 has columns (and a panel) of its own; K0 is drawn as the exact free-flight
orbit through (0, x2*), L_VF(r_max) as its ellipse. Every figure is rendered and
its layout checked (tests/layout_check.py).
"""

from __future__ import annotations

import dataclasses
import functools
import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

pytest.importorskip("matplotlib")

from layout_check import assert_clean_layout
from matplotlib.backends.backend_agg import FigureCanvasAgg

from hybridforce import design, load_config
from hybridforce.cli.app import app
from hybridforce.output import plots
from hybridforce.studies import basin as bs
from hybridforce.studies import noise as nz
from hybridforce.synthesis import certify
from hybridforce.synthesis.certify import certified_distance, k0_boundary, lyapunov_value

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
    assert any("first impact $> x_2^*$" in t for t in labels)
    fast = sorted({round(100.0 * r.impacts_above_x2_star / r.runs, 9) for r in res})
    assert set(fast) <= set(drawn)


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


def test_noise_figure_of_a_robot_whose_every_run_lands_too_fast_stays_inside():
    """robot_foam from (-1, 0): every drawn run hits above x2*; the header still fits the figure."""
    d = design(load_config(Path(__file__).parents[1] / "configs" / "robot_foam.yaml"))
    p = d.loop_params()
    laws = ("hybrid", "threshold", "disc", "position-hysteresis")
    res = nz.noise_study(p, SIGMAS, laws, runs=3, t_max=1.0, rate=500.0, x2_star=d.x2_star)
    traces, clean = nz.noise_traces(p, SIGMAS, (-1.0, 0.0), 0, 3.0, 500.0, 0.0, 0)
    fig = plots.plot_noise(res, traces, clean, design=d, sigmas=[s for s in SIGMAS if s > 0])
    assert (
        "impact above $x_2^*$ at $\\sigma$ = 0.01, 0.5, 1, 2 N (up to" in fig._suptitle.get_text()
    )
    assert_clean_layout(fig)


# ---------------------------------------------------------------------------
# basin: the contact side's own columns, K0 exactly


def test_grid_gives_the_contact_side_its_own_columns():
    g = bs.Grid((-4.0, 1.0), (-2.0, 2.0), 8, 5)
    x1, x2 = g.axes()
    assert g.split and g.columns == 13 and x1.size == 13 and x2.size == 8
    free, contact = x1[x1 < 0.0], x1[x1 >= 0.0]
    assert free.size == 8 and contact.size == 5
    assert free[0] == -4.0 and contact[0] == 0.0 and contact[-1] == 1.0
    assert np.allclose(np.diff(free), 0.5) and np.allclose(np.diff(contact), 0.25)
    assert g.to_dict()["n_contact"] == 5


def test_grid_without_contact_columns_or_not_crossing_the_surface_is_even():
    for g in (bs.Grid((-4.0, 1.0), (-2.0, 2.0), 8), bs.Grid((-4.0, -1.0), (-2.0, 2.0), 8, 5)):
        x1, _ = g.axes()
        assert not g.split and x1.size == 8 and np.allclose(np.diff(x1), np.diff(x1)[0])
        assert g.to_dict()["n_contact"] == 0


@pytest.mark.parametrize("m", [1, -2, 2.5])
def test_grid_refuses_a_bad_contact_column_count(m):
    with pytest.raises(ValueError, match="n_contact"):
        bs.Grid((-4.0, 1.0), (-2.0, 2.0), 8, m)


@pytest.mark.parametrize("value", ["1", "-3"])
def test_cli_contact_grid_bad_value_exits_2(value):
    r = runner.invoke(app, ["basin", "--grid", "4", "--contact-grid", value])
    assert r.exit_code == 2
    assert "--contact-grid" in r.output and "Traceback" not in r.output


def test_cli_contact_grid_zero_keeps_the_even_grid():
    r = runner.invoke(
        app, ["basin", "--grid", "5", "--contact-grid", "0", "--t-max", "2", "--json"]
    )
    assert json.loads(r.stdout)["grid"]["n_contact"] == 0


def _on_boundary(p, x2s, pts):
    """Every point strictly in x1 < 0 reaches the surface at exactly x2* (the K0 boundary equation)."""
    inner = pts[pts[:, 0] < -1e-9 * max(1.0, abs(pts[:, 0]).max())]
    assert len(inner) > 20
    for x1, x2 in inner:
        v = certify.impact_velocity(p, float(x1), float(x2))
        assert v == pytest.approx(x2s, rel=1e-7, abs=1e-12), (x1, x2)


def test_k0_boundary_points_satisfy_the_boundary_equation():
    d = worked()
    p = d.loop_params()
    b = k0_boundary(p, d.x2_star)
    _on_boundary(p, d.x2_star, b)
    assert tuple(b[0]) == (0.0, d.x2_star)
    assert b[-1, 0] == 0.0 and b[-1, 1] < 0.0  # back on the surface, moving away from it
    # it crosses the x1 axis at -d_cert, where K0 along the axis ends
    i = np.nonzero(np.diff(np.sign(b[:, 1])))[0][0]
    x_cross = b[i, 0] - b[i, 1] * (b[i + 1, 0] - b[i, 0]) / (b[i + 1, 1] - b[i, 1])
    assert x_cross == pytest.approx(-certified_distance(p, d.x2_star).distance, rel=1e-3)


def test_k0_boundary_encloses_exactly_the_starts_in_K0():
    """Random starts: in_K0 (the definition) agrees with inside the closed curve, off the curve."""
    from matplotlib.path import Path as MPath

    d = worked()
    p = d.loop_params()
    b = k0_boundary(p, d.x2_star)
    poly = MPath(np.vstack([b, b[:1]]))
    rng = np.random.default_rng(1)
    pts = np.column_stack([rng.uniform(-3.5, -1e-3, 300), rng.uniform(-8.0, 6.0, 300)])
    dist = np.min(np.hypot(*(pts[:, None, :] - b[None, :, :]).transpose(2, 0, 1)), axis=1)
    checked = 0
    for (x1, x2), dd in zip(pts, dist):
        if dd < 0.05:  # too close to the polyline to tell by a point-in-polygon test
            continue
        checked += 1
        assert poly.contains_point((x1, x2)) == certify.in_K0(p, d.x2_star, x1, x2), (x1, x2)
    assert checked > 250


@settings(max_examples=25)
@given(
    k_p=st.floats(0.5, 20.0),
    k_d=st.floats(0.05, 3.0),
    x1_d=st.floats(0.2, 5.0),
    mass=st.sampled_from([1.0, 0.002]),
    x2s=st.floats(0.1, 20.0),
)
def test_k0_boundary_equation_holds_for_any_position_loop(k_p, k_d, x1_d, mass, x2s):
    p = dataclasses.replace(
        worked().loop_params(), k_p=k_p * mass, k_d=k_d * mass, x1_d=x1_d, mass=mass
    )
    b = k0_boundary(p, x2s, x1_min=-200.0)
    _on_boundary(p, x2s, b)
    assert b[-1, 0] == 0.0 or b[-1, 0] < -200.0


def test_k0_boundary_of_an_unbounded_K0_needs_a_stop():
    """Overdamped kappa_P with x2* above lambda x1_d: the orbit never comes back."""
    d = worked()
    p = dataclasses.replace(d.loop_params(), k_d=5.0)
    with pytest.raises(ValueError, match="x1_min"):
        k0_boundary(p, d.x2_star)
    b = k0_boundary(p, d.x2_star, x1_min=-20.0)
    assert b[-1, 0] < -20.0 and (b[:-1, 0] >= -20.0).all()
    _on_boundary(p, d.x2_star, b)


@functools.cache
def basin_runs(q0: int = 0, n_contact: int = 14):
    d = worked()
    return bs.basins(d, bs.default_grid(d, q0, 14, n_contact), ["hybrid", "disc"], q0, t_max=10.0)


def _orange_lines(ax):
    return [ln for ln in ax.get_lines() if ln.get_color() == plots.layout.ELLIPSE_COLOUR]


def test_basin_plot_split_panels_with_their_own_scales():
    res = basin_runs()
    fig = plots.plot_basin(res, design=worked())
    axes = [a for a in fig.axes if a.get_xlabel()]
    assert len(axes) == 4  # two laws, a free and a contact panel each
    free = [a for a in axes if "free space" in a.get_xlabel()]
    contact = [a for a in axes if "in contact" in a.get_xlabel()]
    g = res[0].grid
    for a in free:
        assert a.get_xlim()[0] < g.x1[0] and a.get_xlim()[1] == 0.0
    for a in contact:
        assert a.get_xlim()[0] == 0.0 and a.get_xlim()[1] > g.x1[1]
    # the contact side has as many columns as the free side, not a few squeezed ones
    mesh = [c for c in contact[0].collections if hasattr(c, "get_array")][0]
    assert mesh.get_array().shape[1] == g.n_contact


def test_basin_plot_draws_K0_exactly_not_as_a_contour():
    d = worked()
    res = basin_runs()
    fig = plots.plot_basin(res, design=d)
    free = [a for a in fig.axes if "free space" in a.get_xlabel()]
    assert not any(type(c).__name__ == "QuadContourSet" for a in fig.axes for c in a.collections)
    for a in free:  # hybrid: certified, solid; disc.: K0 of H_c for comparison, dashed
        (line,) = _orange_lines(a)
        _on_boundary(d.loop_params(), d.x2_star, np.asarray(line.get_xydata()))


def test_basin_plot_draws_L_VF_as_its_ellipse():
    d = worked()
    res = basin_runs(q0=1)
    fig = plots.plot_basin(res, design=d)
    contact = [a for a in fig.axes if "in contact" in a.get_xlabel()]
    for a in contact:
        (line,) = _orange_lines(a)
        xy = np.asarray(line.get_xydata())
        v = [lyapunov_value(d.P_f, d.x1_F, x1, x2) for x1, x2 in xy]
        assert np.allclose(v, d.r_max, rtol=1e-9)


@pytest.mark.parametrize("q0, n_contact, laws", [(0, 14, 2), (0, 14, 1), (1, 14, 2), (0, 0, 1)])
def test_basin_figure_layout_is_clean(q0, n_contact, laws):
    fig = plots.plot_basin(basin_runs(q0, n_contact)[:laws], design=worked())
    assert_clean_layout(fig)


def test_fig8_follows_the_sweep_and_draws_the_fixed_controller():
    """Fig. 8's stiffnesses come from the sweep's range; --design runs the fixed controller there."""
    from hybridforce.studies import sweep as sw

    rows_k = [1.0, 3.0, 10.0, 30.0, 100.0, 300.0, 1000.0]

    class _R:
        def __init__(self, k):
            self.k_c = k

    picks = sw.fig8_stiffnesses([_R(k) for k in rows_k])
    assert picks[0] == 1.0 and picks[-1] == 1000.0 and len(picks) == 4
    assert sw.fig8_stiffnesses([]) == list(sw.FIG8_K_C)
    assert sw.fig8_stiffnesses([_R(7.0), _R(70.0)]) == [7.0, 70.0]
    fixed = (2.0, 0.5, 2.0, 0.1, 0.05, 0.2)
    opts = sw.SweepOptions(fixed=fixed, t_max=2.0)
    traj = sw.run_sweep_trajectories([_R(20.0), _R(200.0)], opts=opts)
    for _label, (r, d) in traj.items():
        assert (d.k_p, d.k_d, d.k_f, d.x1_d, d.gamma1, d.gamma2) == fixed
        assert r.params.gamma2 == 0.2


def test_a_basin_on_a_robot_file_says_it_ran_the_sampled_loop():
    from pathlib import Path

    from hybridforce import design, load_config
    from hybridforce.studies.basin import basin, default_grid

    d = design(load_config(Path(__file__).resolve().parents[1] / "configs" / "robot_foam.yaml"))
    r = basin(d, default_grid(d, 0, 4, 4), "hybrid", 0, t_max=2.0, robot=d.robot)
    assert r.method == "sampled at 500 Hz"
    fig = plots.plot_basin([r], design=d)
    assert any("sampled at 500 Hz" in ax.get_title(loc="left") for ax in fig.axes)


# ---------------------------------------------------------------------------
# issue 24: each noisy run its own colour, named by its sigma


def _run_lines(fig):
    """The noisy runs' lines of the phase plane (one colour each) and the legend naming them."""
    ax = _axes(fig, "phase")
    inner = ax.get_legend()
    assert inner is not None, "the phase plane names each noisy run in a legend of its own"
    return ax, inner


def test_each_noisy_run_has_its_own_colour_named_by_its_sigma():
    from matplotlib.colors import to_hex

    fig = _noise_figure()
    ax, inner = _run_lines(fig)
    shown = [s for s in SIGMAS if s > 0]
    labels = [t.get_text() for t in inner.get_texts()]
    assert labels == [rf"$\sigma$ = {plots_num(s)} N" for s in shown]
    colours = [to_hex(h.get_color()) for h in inner.legend_handles]
    assert len(set(colours)) == len(shown)  # one colour per run
    drawn = {to_hex(line.get_color()) for line in ax.get_lines()}
    assert set(colours) <= drawn  # each named colour is a line of the phase plane


def test_noisy_run_colours_follow_sigma_on_a_sequential_map():
    """Darkest for the least noise: the colours' lightness grows with sigma, whatever their order."""
    from matplotlib.colors import to_rgb

    res, traces, clean = study()
    shown = [s for s in SIGMAS if s > 0]
    order = list(reversed(range(len(shown))))
    fig = plots.plot_noise(
        res, [traces[i] for i in order], clean, design=worked(), sigmas=[shown[i] for i in order]
    )
    _, inner = _run_lines(fig)
    by_sigma = {}
    for text, h in zip(inner.get_texts(), inner.legend_handles):
        r, g, b = to_rgb(h.get_color())
        by_sigma[text.get_text()] = 0.2126 * r + 0.7152 * g + 0.0722 * b
    light = [by_sigma[rf"$\sigma$ = {plots_num(s)} N"] for s in shown]
    assert light == sorted(light)


def test_a_position_noise_study_draws_and_names_its_noisy_run():
    """--sigma 0 --sigma-x 0.002: the one noisy run is drawn, and named by sigma_x."""
    d = worked()
    p = d.loop_params()
    res = nz.noise_study(p, [0.0], ("hybrid",), runs=2, t_max=2.0, sigma_x=0.002)
    traces, clean = nz.noise_traces(p, [0.0], (-1.0, 0.0), 0, 3.0, 1000.0, 0.002, 0)
    assert len(traces) == 1 and nz.traced_sigmas([0.0], 0.002) == [0.0]
    fig = plots.plot_noise(res, traces, clean, design=d, sigmas=nz.traced_sigmas([0.0], 0.002))
    _, inner = _run_lines(fig)
    assert [t.get_text() for t in inner.get_texts()] == [r"$\sigma$ = 0 N, $\sigma_x$ = 0.002 mm"]
    assert_clean_layout(fig)


def plots_num(x: float) -> str:
    from hybridforce.output.plots.layout import num

    return num(x)
