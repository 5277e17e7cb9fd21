"""Every figure the package draws, rendered and checked: no text outside the figure, no two texts overlapping.

One test per figure and situation: the Fig. 7 run (single, far start with a
zoom inset, a stiff surface with a zoom panel, a start in force control, no
design, a robot with a filter, a delay and an actuator limit), the noisy runs
(`simulate --sigma`, with the switch zoom), several runs in one plot, the
Fig. 8 phase portraits and the frontier panel of `sweep --plot`, the noise
and basin figures, and the figures of `hforce report` as it draws them.
The checker itself is tested too: it must find a collision and a clipped label.
"""

from __future__ import annotations

from pathlib import Path

import pytest

pytest.importorskip("matplotlib")

from layout_check import assert_clean_layout, layout_problems
from matplotlib.figure import Figure

from hybridforce.config.load import load_config
from hybridforce.config.model import default_config
from hybridforce.output.plots import (
    plot_basin,
    plot_frontiers,
    plot_noise,
    plot_phase_portraits,
    plot_simulation,
)
from hybridforce.simulation.driver import simulate
from hybridforce.simulation.robot_loop import simulate_robot
from hybridforce.synthesis.design import design

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


@pytest.fixture(scope="module")
def worked():
    return design(default_config())


def _cli_run(d, robot, start=(-1.0, 0.0), q0=0, law="hybrid", sigma=None, rate=1000.0):
    """The runs `hforce simulate` draws: (run, noise-free run or None), as cli.simulate.simulate_cmd makes them."""
    p = d.loop_params()
    if sigma is None and robot.rate is None:
        return simulate(p, start, q0, law=law, t_max=10.0, f_c_max=d.f_c_max), None
    clean = None
    if sigma is not None:
        clean = simulate(p, start, q0, law=law, t_max=10.0, f_c_max=d.f_c_max)
    r = simulate_robot(
        p, robot.at_rate(robot.rate or rate), start, q0, law=law, t_max=10.0,
        f_c_max=d.f_c_max, sigma=sigma or 0.0, seed=0,
    )  # fmt: skip
    return r, clean


def _simulate_figure(d, robot, **kw) -> Figure:
    r, clean = _cli_run(d, robot, **kw)
    return plot_simulation(r, design=d, noise_free=clean)


# ---------------------------------------------------------------------------
# hforce simulate --plot (Fig. 7)


def test_fig7_default_run(worked):
    assert_clean_layout(_simulate_figure(worked, worked.robot))


def test_fig7_far_start_disc_law_with_zoom_inset(worked):
    # `simulate --x0 -20,0 --law disc`: x1^F and the surface 0.5 mm apart on a 20 mm axis
    assert_clean_layout(_simulate_figure(worked, worked.robot, start=(-20.0, 0.0), law="disc"))


def test_fig7_very_stiff_surface_bounces(tmp_path):
    # k_c = 500: gamma1, gamma2 ~ 0.001 N against forces of 30 N; a zoom panel beside
    d = design(load_config(CONFIGS / "very_stiff.yaml"))
    assert_clean_layout(_simulate_figure(d, d.robot))


def test_fig7_stiff_config():
    d = design(load_config(CONFIGS / "stiff.yaml"))
    assert_clean_layout(_simulate_figure(d, d.robot))


def test_fig7_start_in_force_control(worked):
    assert_clean_layout(_simulate_figure(worked, worked.robot, start=(0.3, 2.0), q0=1))


def test_fig7_without_design(worked):
    r, _ = _cli_run(worked, worked.robot)
    assert_clean_layout(plot_simulation(r))


def test_fig7_robot_loop_filter_delay_and_actuator_limit():
    # configs/robot_foam.yaml: 500 Hz, one sample of delay, a low-pass sensor, u_max = 50 N
    d = design(load_config(CONFIGS / "robot_foam.yaml"))
    assert_clean_layout(_simulate_figure(d, d.robot))


def test_fig7_noisy_threshold_law_with_switch_zoom(worked):
    # `simulate --sigma 0.5 --law threshold`: 9 noisy switches within 20 ms
    assert_clean_layout(_simulate_figure(worked, worked.robot, law="threshold", sigma=0.5))


def test_fig7_noisy_hybrid_law(worked):
    assert_clean_layout(_simulate_figure(worked, worked.robot, sigma=0.5))


def test_fig7_many_runs(worked):
    p = worked.loop_params()
    runs = [simulate(p, (x, 0.0), 0) for x in (-0.6, -1.0, -1.4, -1.8)]
    assert_clean_layout(plot_simulation(runs, design=worked))
    assert_clean_layout(plot_simulation(runs[1:], design=worked, noise_free=runs[0]))


# ---------------------------------------------------------------------------
# hforce sweep --plot: Fig. 8 and the frontier panel


def test_fig8_phase_portraits():
    from hybridforce.studies.sweep import run_sweep_trajectories

    pairs = run_sweep_trajectories()
    results = {k: v[0] for k, v in pairs.items()}
    designs = {k: v[1] for k, v in pairs.items()}
    assert_clean_layout(plot_phase_portraits(results, designs, title="Fig. 8"))


def test_sweep_frontier_panel():
    from hybridforce.studies.sweep import SweepOptions, compute_row, row_specs

    opts = SweepOptions(search_range=5.0)
    rows = [compute_row(s, opts) for s in row_specs([1.0, 10.0, 100.0], opts)]
    assert_clean_layout(plot_frontiers(rows))


# ---------------------------------------------------------------------------
# hforce noise --plot and hforce basin --plot


def test_noise_figure(worked):
    from hybridforce.studies.noise import noise_study, noise_traces

    p = worked.loop_params()
    sigmas = (0.0, 0.5, 1.0)
    res = noise_study(p, sigmas, ("hybrid", "threshold"), runs=4, x0=(-1.0, 0.0))
    traces, clean = noise_traces(p, sigmas, (-1.0, 0.0), 0, 10.0, 1000.0, 0.0, 0)
    fig = plot_noise(res, traces, clean, design=worked, sigmas=[s for s in sigmas if s > 0])
    assert_clean_layout(fig)


def test_basin_figure(worked):
    from hybridforce.studies.basin import basins, default_grid

    res = basins(worked, default_grid(worked, 0, 12), ["hybrid", "disc"], 0, t_max=20.0)
    assert_clean_layout(plot_basin(res, design=worked))


# ---------------------------------------------------------------------------
# hforce report: its Fig. 7 is plot_simulation of the default run (the basin and
# noise figures are the ones above, drawn with the same arguments)


def test_report_run_figure(worked):
    r = simulate(worked.loop_params(), (-1.0, 0.0), 0, t_max=10.0, f_c_max=worked.f_c_max)
    assert_clean_layout(plot_simulation(r, design=worked))


# ---------------------------------------------------------------------------
# The checker finds what it is for


def test_checker_finds_overlap_and_text_outside():
    fig = Figure(figsize=(4, 3))
    ax = fig.add_subplot()
    ax.text(0.5, 0.5, "first label", transform=ax.transAxes)
    ax.text(0.52, 0.5, "second label", transform=ax.transAxes)
    ax.annotate("clipped", (1.0, 0.5), xycoords="axes fraction", xytext=(120, 0),
                textcoords="offset points", annotation_clip=False)  # fmt: skip
    problems = layout_problems(fig)
    assert any("'first label' overlaps 'second label'" in s for s in problems)
    assert any("'clipped' is outside the figure" in s for s in problems)
    with pytest.raises(AssertionError, match="layout problems"):
        assert_clean_layout(fig)


def test_checker_passes_a_clean_figure():
    fig = Figure(figsize=(4, 3), layout="constrained")
    ax = fig.add_subplot()
    ax.plot([0, 1], [0, 1], label="line")
    ax.set_title("title")
    ax.set_xlabel("x")
    ax.legend(loc="lower right")
    assert layout_problems(fig) == []


def test_checker_finds_a_legend_over_an_axis_label():
    fig = Figure(figsize=(4, 3))
    fig.subplots_adjust(bottom=0.35)
    ax = fig.add_subplot()
    ax.plot([0, 1], [0, 1], label="a line with a long name")
    ax.set_xlabel("x label")
    ax.legend(loc="upper left", bbox_to_anchor=(0.3, -0.05))  # hangs over the x label
    problems = layout_problems(fig)
    assert any("'x label' overlaps legend" in s for s in problems), problems
    assert not any("outside" in s for s in problems)


def test_noise_figure_of_a_robot():
    """`hforce noise configs/robot_foam.yaml --plot`: the robot's loop in the study and the traces, a longer header."""
    from hybridforce.studies.noise import noise_study, noise_traces

    d = design(load_config(CONFIGS / "robot_foam.yaml"))
    p = d.loop_params()
    sigmas = (0.0, 1.0)
    rate = d.robot.rate
    res = noise_study(p, sigmas, ("hybrid",), runs=4, x0=(-1.0, 0.0), rate=rate, robot=d.robot)
    traces, clean = noise_traces(p, sigmas, (-1.0, 0.0), 0, 10.0, rate, 0.0, 0, d.robot)
    assert clean.method == "sampled"
    assert_clean_layout(plot_noise(res, traces, clean, design=d, sigmas=[1.0]))


# ---------------------------------------------------------------------------
# hforce report on a box: the coverage map (issue 24)


def _box_file(tmp_path, env, controller=None) -> Path:
    import yaml

    doc = {"environment": env, "setpoint": {"f_c_d": 5.0}}
    if controller:
        doc["controller"] = controller
    path = tmp_path / "box.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def _coverage_figure(path, surface=None):
    from hybridforce.output.plots import plot_box_coverage
    from hybridforce.studies.dossier import build

    doc = build(path, surface=surface)
    fig = plot_box_coverage(
        doc.box_map, doc.box.box, worst=doc.box_worst, nominal=doc.nominal, ran=doc.surface
    )
    return doc, fig


def _assert_marked(fig, doc) -> None:
    """The worst surface is circled and labelled with its numbers; the nominal one is labelled."""
    import numpy as np

    from hybridforce.output.plots.layout import num

    ax = next(a for a in fig.axes if a.get_label() == "coverage map")
    k, b, m = doc.box_worst
    texts = [t.get_text() for t in ax.texts]
    assert any(t.startswith("worst:") and num(k) in t and num(m) in t for t in texts), texts
    assert "nominal" in texts
    at = [c for c in ax.collections if np.allclose(c.get_offsets(), [[k, b]])]
    assert at, "a marker on the worst surface"
    bar = next(a for a in fig.axes if a.get_label() == "colourbar")
    assert "margin" in bar.get_ylabel()
    lo, hi = ax.collections[0].norm.vmin, ax.collections[0].norm.vmax
    assert lo == -hi  # diverging, centred at 0


def test_box_coverage_figure_over_both_axes(tmp_path):
    doc, fig = _coverage_figure(_box_file(tmp_path, {"k_c": [5.0, 50.0], "b_c": [0.2, 0.4]}))
    assert len(doc.box_map) == 35 and doc.box.ok
    assert_clean_layout(fig)
    _assert_marked(fig, doc)


def test_box_coverage_figure_of_a_stiffness_range_run_elsewhere(tmp_path):
    """A box in k_c only, the report run on a surface outside it: that surface is marked too."""
    doc, fig = _coverage_figure(
        _box_file(tmp_path, {"k_c": [5.0, 50.0], "b_c": 0.3}), surface=(80.0, 0.3)
    )
    assert doc.surface["covered"] is False
    assert_clean_layout(fig)
    _assert_marked(fig, doc)
    ax = next(a for a in fig.axes if a.get_label() == "coverage map")
    assert ax.get_xlim()[1] > 80.0  # the surface that ran is inside the view


def test_box_coverage_figure_where_the_controller_fails(tmp_path, worked):
    """The worked example's controller on stiffer surfaces: failing surfaces, a red title."""
    doc, fig = _coverage_figure(
        _box_file(tmp_path, {"k_c": [10.0, 200.0], "b_c": 0.3}, worked.controller_dict())
    )
    assert not doc.box.ok and doc.box_worst[2] < 0
    assert fig._suptitle.get_color() == "#b3261e" and "FAIL" in fig._suptitle.get_text()
    assert_clean_layout(fig)
    _assert_marked(fig, doc)
