"""Tests of hybridforce.output.plots: files are written whole, inputs are checked, every layout draws."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from matplotlib.figure import Figure

from hybridforce.config.model import Config, ControllerSpec, Environment, Setpoint, default_config
from hybridforce.output.plots import (
    level_set_ellipse,
    plot_noise,
    plot_phase_portraits,
    plot_simulation,
    plot_sweep,
    save_figure,
)
from hybridforce.simulation.driver import simulate
from hybridforce.synthesis.design import design

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def worked():
    """The paper's worked example (Section VII, Fig. 7): design and the run from (-1, 0), q = 0."""
    d = design(default_config())
    return d, simulate(d.loop_params(), (-1.0, 0.0), 0)


def _leftovers(directory) -> list[str]:
    return [n for n in os.listdir(directory) if n.endswith(".tmp")]


def test_writes_png_and_leaves_no_temp_file(worked, tmp_path):
    d, r = worked
    out = tmp_path / "fig7.png"
    fig = plot_simulation(r, out, design=d)
    assert isinstance(fig, Figure)
    data = out.read_bytes()
    assert len(data) > 10_000 and data.startswith(PNG_MAGIC)
    assert _leftovers(tmp_path) == []
    assert sorted(os.listdir(tmp_path)) == ["fig7.png"]


def _tiny() -> Figure:
    fig = Figure(figsize=(1, 1))
    fig.add_subplot().plot([0, 1], [0, 1])
    return fig


def test_replaces_existing_file_whole(tmp_path):
    out = tmp_path / "fig.png"
    out.write_bytes(b"old")
    os.chmod(out, 0o640)
    save_figure(_tiny(), str(out))
    assert out.read_bytes().startswith(PNG_MAGIC)
    assert (os.stat(out).st_mode & 0o777) == 0o640  # an existing file keeps its permission bits
    assert _leftovers(tmp_path) == []


def test_failed_save_keeps_old_file_and_no_temp(tmp_path):
    out = tmp_path / "fig.notaformat"
    out.write_bytes(b"old")
    with pytest.raises(ValueError):
        save_figure(_tiny(), out)
    assert out.read_bytes() == b"old"
    assert _leftovers(tmp_path) == []


def test_empty_dense_data_is_a_clear_error(worked):
    d, _ = worked
    r = simulate(d.loop_params(), (-1.0, 0.0), 0, dense=False)
    with pytest.raises(ValueError, match="no dense samples.*dense=True"):
        plot_simulation(r, design=d)
    with pytest.raises(ValueError, match=r"result\[1\] has no dense samples"):
        plot_simulation([simulate(d.loop_params(), (-1.0, 0.0), 0), r])
    with pytest.raises(ValueError, match="noise_free has no dense samples"):
        plot_simulation(simulate(d.loop_params(), (-1.0, 0.0), 0), noise_free=r)
    with pytest.raises(ValueError, match="empty list"):
        plot_simulation([])


def _axes(fig, label: str):
    """The axes (or inset) of a figure with the given label: phase, zoom, legend, time:x1, ..."""
    found = [
        a for a in fig.axes + [c for a in fig.axes for c in a.child_axes] if a.get_label() == label
    ]
    assert found, f"no axes labelled {label!r}"
    return found[0]


def _legend_texts(fig) -> list[str]:
    return [t.get_text() for t in _axes(fig, "legend").get_legend().get_texts()]


def _suptitle(fig) -> str:
    return " ".join(t.get_text() for t in fig.texts)


def test_without_design_draws_no_level_set(worked):
    d, r = worked
    with_d = plot_simulation(r, design=d)
    without = plot_simulation(r, design=None)
    legend_with = _legend_texts(with_d)
    legend_without = _legend_texts(without)
    assert any("L_{V_F}" in t for t in legend_with)
    assert not any("L_{V_F}" in t for t in legend_without)
    assert any(r"\gamma_2" in t for t in legend_without)


def test_list_of_results_with_noise_free(worked):
    d, r = worked
    runs = [simulate(d.loop_params(), (x, 0.0), 0) for x in (-0.8, -1.2)]
    fig = plot_simulation(runs, design=d, noise_free=r, title="Fig. 9 look")
    assert "Fig. 9 look" in _suptitle(fig)
    assert "2 runs" in _suptitle(fig)
    # noise-free dashed on top of solid, transparent runs in the phase plane
    styles = {(ln.get_linestyle(), ln.get_alpha()) for ln in _axes(fig, "phase").get_lines()}
    assert any(ls == "--" for ls, _ in styles)
    assert any(ls == "-" and a is not None and a < 1 for ls, a in styles)
    plot_simulation(runs)  # a plain list works too


def test_level_set_ellipse_is_on_the_level(worked):
    d, _ = worked
    e = level_set_ellipse(d.P_f, (d.x1_F, 0.0), d.r_max)
    z = e - np.array([d.x1_F, 0.0])
    v = np.einsum("ni,ij,nj->n", z, d.P_f, z)
    np.testing.assert_allclose(v, d.r_max, rtol=1e-10)
    # L_VF(r_max) touches x1 = 0 from the right (Section V): min x1 is ~0, never below
    assert e[:, 0].min() > -1e-9 * d.x1_F and e[:, 0].min() < 1e-3 * d.x1_F
    with pytest.raises(ValueError, match="positive definite"):
        level_set_ellipse(-d.P_f, (0.0, 0.0), 1.0)


def test_zoom_when_surface_region_is_small():
    # far start: the contact region is a few % of the x1 range, so a zoom appears
    d = design(default_config())
    far = simulate(d.loop_params(), (-20.0, 0.0), 0)
    fig = plot_simulation(far, design=d)
    _axes(fig, "zoom")
    # stiff environment (Table I row k_c = 100, k_f = 4): bounces, still draws
    d2 = design(Config(Environment(100.0, 0.3), Setpoint(5.0), ControllerSpec(k_f=4.0)))
    r2 = simulate(d2.loop_params(), (-1.0, 0.0), 0)
    fig2 = plot_simulation(r2, design=d2)
    assert "bounced" in _suptitle(fig2)


def test_phase_portraits(tmp_path):
    res, ds = {}, {}
    for kc in (5.0, 25.0):
        d = design(Config(Environment(kc, 0.3), Setpoint(5.0)))
        res[f"k_c = {kc:g}"] = simulate(d.loop_params(), (-1.0, 0.0), 0)
        ds[f"k_c = {kc:g}"] = d
    out = tmp_path / "fig8.png"
    fig = plot_phase_portraits(res, ds, out, title="Fig. 8")
    assert out.read_bytes().startswith(PNG_MAGIC)
    assert _leftovers(tmp_path) == []
    legend = _legend_texts(fig)
    assert any(t.startswith("k_c = 5") for t in legend) and any(
        t.startswith("k_c = 25") for t in legend
    )
    plot_phase_portraits(res, None)
    with pytest.raises(ValueError, match="no results"):
        plot_phase_portraits({}, None)


def test_plot_sweep_takes_result_design_pairs(tmp_path):
    pairs = {}
    for kc in (1.0, 100.0):
        d = design(Config(Environment(kc, 0.3), Setpoint(5.0)))
        pairs[f"k_c = {kc:g} N/mm"] = (simulate(d.loop_params(), (-1.0, 0.0), 0), d)
    from hybridforce.studies.sweep import SweepOptions, compute_row, row_specs

    rows = [
        compute_row(s, SweepOptions(search_range=5.0))
        for s in row_specs([1.0, 100.0], SweepOptions(search_range=5.0))
    ]
    out = tmp_path / "sweep.png"
    fig = plot_sweep(rows, pairs, path=out)
    assert "2 stiffnesses" in _suptitle(fig)
    # k_c = 1 and k_c = 100 differ 100x in scale: the small run gets a zoom
    _axes(fig, "zoom")
    # one PNG holds Fig. 8 above the frontiers against k_c
    assert out.read_bytes().startswith(PNG_MAGIC)
    assert _leftovers(tmp_path) == []


@dataclass(frozen=True)
class _Cell:
    """The fields of a noise-study cell that plot_noise reads."""

    law: str
    sigma: float
    runs: int
    bounce_rate: float
    switches_mean: float
    switches_max: int
    false_detection_runs: int = 0
    impacts_above_x2_star: int | None = None


def test_plot_noise(worked):
    d, clean = worked
    traces = [simulate(d.loop_params(), (x, 0.0), 0) for x in (-0.9, -1.1)]
    cells = [
        _Cell(law, s, 10, b, m, int(3 * m))
        for law, b in (("hybrid", 0.0), ("threshold", 0.3))
        for s, m in ((0.0, 1.0), (0.5, 4.0), (2.0, 40.0))
    ]
    fig = plot_noise(cells, traces, clean, design=d, sigmas=[0.5, 2.0])
    # each noisy run named by its own sigma, in the phase plane (issue 24: one colour each)
    texts = [t.get_text() for t in _axes(fig, "phase").get_legend().get_texts()]
    assert r"$\sigma$ = 0.5 N" in texts and r"$\sigma$ = 2 N" in texts
    plot_noise(cells, [], clean)  # no traces: just the noise-free run


# ---------------------------------------------------------------------------
# Fig. 7: what a control engineer looks for (#13 part 3)


def _lines_data(ax):
    return [ln for ln in ax.get_lines() if len(np.asarray(ln.get_xdata())) > 2]


def _time_labels(fig) -> list[str]:
    return [a.get_label() for a in fig.axes if a.get_label().startswith("time:")]


def test_fig7_has_u_and_lyapunov_panels(worked):
    d, r = worked
    fig = plot_simulation(r, design=d)
    assert _time_labels(fig) == [
        "time:x1", "time:x2", "time:f_c", "time:u", "time:V_F", "time:q",
    ]  # fmt: skip
    # u(t) is kappa_q(x, f_c): kappa_P before the jump, kappa_F after it
    from hybridforce.core.model import kappa_F, kappa_P

    axu = _axes(fig, "time:u")
    x, q, f = r.arc.dense_x, r.arc.dense_q, r.arc.dense_f_c
    want = np.where(
        q == 0, kappa_P(r.params)(x[:, 0], x[:, 1], f), kappa_F(r.params)(x[:, 0], x[:, 1], f)
    )
    got = np.full(len(x), np.nan)
    for ln in _lines_data(axu):
        y = np.asarray(ln.get_ydata(), dtype=float)
        got = np.where(np.isfinite(y), y, got)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
    # V_F / r_max on a log axis, with the line 1 (the edge of L_VF(r_max)) and its label
    axv = _axes(fig, "time:V_F")
    assert axv.get_yscale() == "log"
    assert any(np.allclose(ln.get_ydata(), 1.0) for ln in axv.get_lines())
    assert any("r_{\\max}" in t.get_text() for t in axv.texts)
    # without a design there is no certified level: no V_F panel
    assert "time:V_F" not in _time_labels(plot_simulation(r))


def test_fig7_draws_the_certified_level_set_of_V_P(worked):
    d, r = worked
    from hybridforce.synthesis.certify import position_level

    fig = plot_simulation(r, design=d)
    c_P = position_level(d.loop_params(), d.x2_star)
    assert any("V_P" in t and _g3(c_P) in t for t in _legend_texts(fig))
    arcs = [
        np.column_stack([ln.get_xdata(), ln.get_ydata()])
        for ln in _axes(fig, "phase").get_lines()
        if ln.get_color() == "#3f6fb5"
    ]
    assert len(arcs) == 1
    arc = arcs[0]
    assert arc[:, 0].max() <= 0.0  # x1 <= 0 only: the part the design certifies
    np.testing.assert_allclose(arc[[0, -1], 1], [d.x2_star, -d.x2_star], rtol=1e-9)


def _g3(x: float) -> str:
    return f"{x:.3g}"


def _noisy(d, law: str, sigma: float = 0.5):
    from hybridforce.simulation.robot_loop import simulate_robot

    p = d.loop_params()
    clean = simulate(p, (-1.0, 0.0), 0, law=law, t_max=10.0)
    noisy = simulate_robot(
        p, d.robot.at_rate(1000.0), (-1.0, 0.0), 0, law=law, t_max=10.0, sigma=sigma
    )
    return noisy, clean


def test_noisy_run_draws_measured_force_behind_the_true_one(worked):
    d, _ = worked
    noisy, clean = _noisy(d, "hybrid")
    assert noisy.arc.dense_f_meas is not None and noisy.arc.dense_u is not None
    fig = plot_simulation(noisy, design=d, noise_free=clean)
    axf = _axes(fig, "time:f_c")
    meas = [
        ln
        for ln in axf.get_lines()
        if np.array_equal(np.asarray(ln.get_ydata()), noisy.arc.dense_f_meas)
    ]
    assert len(meas) == 1
    true_z = [ln.get_zorder() for ln in _lines_data(axf) if ln is not meas[0]]
    assert meas[0].get_linewidth() < 1.0 and meas[0].get_zorder() < min(true_z)
    assert any("measured" in t.get_text() for t in axf.get_legend().get_texts())
    # u of a sampled run is what it applied, not kappa of the true force
    axu = _axes(fig, "time:u")
    u = noisy.arc.dense_u
    got = np.full(len(u), np.nan)
    for ln in _lines_data(axu):
        y = np.asarray(ln.get_ydata(), dtype=float)
        if len(y) == len(u):
            got = np.where(np.isfinite(y), y, got)
    np.testing.assert_array_equal(got, u)
    # a noise-free run has no measured trace and no legend for it
    assert _axes(plot_simulation(clean, design=d), "time:f_c").get_legend() is None


def test_noisy_threshold_switches_are_shown(worked):
    # `simulate --sigma 0.5 --law threshold`: 9 switches within 20 ms of a 10 s run
    d, _ = worked
    noisy, clean = _noisy(d, "threshold")
    jumps = [e.t for e in noisy.events if e.kind == "jump"]
    assert len(jumps) >= 3
    fig = plot_simulation(noisy, design=d, noise_free=clean)
    axq = _axes(fig, "time:q")
    lo, hi = axq.get_xlim()
    assert hi < 0.5 * noisy.t_max  # not the whole run
    assert hi >= max(jumps) and hi >= clean.metrics.settling_time  # every switch and the settling
    zoom = _axes(fig, "time:q zoom")
    zlo, zhi = zoom.get_xlim()
    assert zlo < min(jumps) and max(jumps) < zhi and zhi - zlo < 0.1 * (hi - lo)
    assert f"{len(jumps)} switches of the noisy run" in zoom.get_xlabel()
    # the noise-free q is behind the noisy one, thinner and lighter
    from matplotlib.colors import to_rgb

    noisy_q = [ln for ln in axq.get_lines() if np.array_equal(ln.get_xdata(), noisy.arc.t)]
    clean_q = [ln for ln in axq.get_lines() if np.array_equal(ln.get_xdata(), clean.arc.t)]
    assert len(noisy_q) == len(clean_q) == 1
    n, c = noisy_q[0], clean_q[0]
    assert c.get_zorder() < n.get_zorder() and c.get_linewidth() <= n.get_linewidth()
    assert sum(to_rgb(c.get_color())) > sum(to_rgb(n.get_color()))  # lighter


def test_a_run_passed_as_its_own_noise_free_run_is_one_run(worked):
    # `hforce simulate` (no --sigma) passes the run as noise_free too: "1 runs" in the header
    d, r = worked
    head = _suptitle(plot_simulation(r, design=d, noise_free=r))
    assert "1 runs" not in head and "noise-free" not in head
    two = _suptitle(
        plot_simulation([r], design=d, noise_free=simulate(d.loop_params(), (-1.2, 0.0), 0))
    )
    assert "1 run: " in two and "1 runs" not in two


def _label_rows(ax) -> dict[str, float]:
    """Right-margin labels of an axes: text -> y in axes fraction."""
    return {t.get_text(): t.xy[1] for t in ax.texts}


def test_reference_line_labels_sit_at_their_lines():
    # configs/very_stiff.yaml: gamma1 = 0.0003 N and gamma2 = 0.001 N on a 0-30 N axis
    from hybridforce.config.load import load_config

    d = design(
        load_config(os.path.join(os.path.dirname(__file__), "..", "configs", "very_stiff.yaml"))
    )
    r = simulate(d.loop_params(), (-1.0, 0.0), 0)
    fig = plot_simulation(r, design=d)
    axf = _axes(fig, "time:f_c")
    lo, hi = axf.get_ylim()
    rows = _label_rows(axf)
    merged = [k for k in rows if r"\gamma_1" in k and r"\gamma_2" in k]
    assert len(merged) == 1  # one label for two lines that coincide at this scale
    assert (
        abs(rows[merged[0]] - (d.gamma2 - lo) / (hi - lo)) < 0.05
    )  # beside the lines, not at 2.5 N
    # `--x0 -20,0 --law disc`: x1^F and the surface share a label inside the axes' height
    d0 = design(default_config())
    fig = plot_simulation(simulate(d0.loop_params(), (-20.0, 0.0), 0, law="disc"), design=d0)
    rows = _label_rows(_axes(fig, "time:x1"))
    assert list(rows) == ["$x_1^F$, surface"]
    assert 0.0 < rows["$x_1^F$, surface"] < 1.0


def test_gamma_labels_are_not_on_the_trajectory(worked):
    d, r = worked
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig = plot_simulation(r, design=d)
    FigureCanvasAgg(fig).draw()
    ax = _axes(fig, "phase")
    rend = fig.canvas.get_renderer()
    pts = ax.transData.transform(r.arc.dense_x)
    labels = [t for t in ax.texts if r"\ell_{\gamma" in t.get_text()]
    assert len(labels) == 2
    for t in labels:
        bb = t.get_window_extent(rend)
        inside = (
            (pts[:, 0] > bb.x0) & (pts[:, 0] < bb.x1) & (pts[:, 1] > bb.y0) & (pts[:, 1] < bb.y1)
        )
        assert not inside.any(), t.get_text()


def test_a_failing_design_is_drawn_as_not_certified():
    """configs/paper_printed.yaml fails its checks: the figure says so, and its sets are 'not certified'."""
    from hybridforce import design, load_config, simulate
    from hybridforce.output import plots

    repo = Path(__file__).resolve().parents[1]
    d = design(load_config(repo / "configs" / "paper_printed.yaml"))
    assert not d.ok
    fig = plots.plot_simulation(simulate(d.loop_params(), (-1.0, 0.0)), design=d)
    titles = [ax.get_title() for ax in fig.axes]
    assert any("FAILS its checks" in t for t in titles)
    texts = [
        t.get_text() for ax in fig.axes for leg in [ax.get_legend()] if leg for t in leg.get_texts()
    ]
    texts += [t.get_text() for leg in fig.legends for t in leg.get_texts()]
    assert any("not certified" in t for t in texts)
    ok = design(load_config(None))
    fig = plots.plot_simulation(simulate(ok.loop_params(), (-1.0, 0.0)), design=ok)
    assert not any("FAILS" in ax.get_title() for ax in fig.axes)


def test_a_sampled_run_says_so_in_its_title():
    from hybridforce import simulate_file
    from hybridforce.output import plots

    repo = Path(__file__).resolve().parents[1]
    run = simulate_file(repo / "configs" / "robot_foam.yaml")
    fig = plots.plot_simulation(run.result, design=run.design)
    assert "sampled at 500 Hz" in fig._suptitle.get_text()
