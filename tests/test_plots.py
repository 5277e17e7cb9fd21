"""Tests of hybridforce.plots: files are written whole, inputs are checked, every layout draws."""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from matplotlib.figure import Figure  # noqa: E402

from hybridforce.config import Config, ControllerSpec, Environment, Setpoint, default_config  # noqa: E402
from hybridforce.design import design  # noqa: E402
from hybridforce.plots import (  # noqa: E402
    level_set_ellipse,
    plot_noise,
    plot_phase_portraits,
    plot_simulation,
    plot_sweep,
    save_figure,
)
from hybridforce.simulate import simulate  # noqa: E402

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
    from hybridforce.sweep import SweepOptions, compute_row, row_specs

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
    assert any("0.5, 2 N" in t for t in _legend_texts(fig))
    plot_noise(cells, [], clean)  # no traces: just the noise-free run
