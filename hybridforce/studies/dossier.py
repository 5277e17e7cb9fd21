"""Everything a design report shows, computed once: the design, its runs and its studies.

:func:`build` runs the studies a reviewer needs (the Fig. 7 run, and on
request the basin map, a noise summary and the Table I comparison) and the
verification. It computes and never draws: the figures are
:func:`hybridforce.output.figures.with_figures`'s, the HTML
:func:`hybridforce.output.html.html_report`'s.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass, field, replace
from pathlib import Path

from hybridforce.config.load import load_config, read_bytes
from hybridforce.config.model import Config
from hybridforce.config.sweep_file import load_sweep_config
from hybridforce.studies import sweep as sw
from hybridforce.studies.basin import basins, default_grid
from hybridforce.studies.noise import noise_study, noise_traces, traced_sigmas
from hybridforce.studies.run import simulate_file
from hybridforce.studies.verify import verify
from hybridforce.studies.verify_box import verify_box
from hybridforce.synthesis.robust import (
    check_coverage,
    grid_surfaces,
    surface_margin,
    worst_surface,
)

__all__ = ["Dossier", "build"]


@dataclass(frozen=True, eq=False)
class Dossier:
    """The contents of one report.

    Attributes
    ----------
    source : str
        The input file (or ``<defaults>``).
    digest : str
        SHA-256 of the input file's bytes (``built-in defaults`` without one).
    design : Design
    run : SimulationResult
        The Fig. 7 run: the run ``hforce simulate FILE`` makes (the robot's
        sampled loop when the file has one), from the same start.
    run_method : str
        ``exact`` or ``sampled``: the loop that ran.
    run_notes : tuple of str
        What ``hforce simulate`` says about that run (a start outside the
        certified set, a box's nominal surface, a failing design).
    verify : VerifyReport
    basin, noise, sweep : list
        The studies asked for (empty when not).
    noise_traces : tuple
        (traces, noise-free run) for the noise figure, or None.
    surface : dict or None
        The surface the Fig. 7 run, verify, basin and noise ran on
        (:attr:`hybridforce.studies.run.FileDesign.surface`).
    box : RobustDesign or None
        A box file's verification over the box
        (:func:`hybridforce.studies.verify_box.verify_box`); None for one surface.
    box_coverage : tuple of CheckCoverage
        Every check's coverage over the box (:func:`hybridforce.synthesis.robust.check_coverage`).
    box_map : tuple of (float, float, float, bool, bool)
        Each surface checked: k_c, b_c, its worst margin
        (:func:`hybridforce.synthesis.robust.surface_margin`), whether every
        check passes there, and whether it is a grid surface (else a random one).
    box_worst : (float, float, float) or None
        The worst surface of the box's verification and its margin.
    nominal : (float, float)
        The file's nominal surface (k_c, b_c).
    figures : dict of str to bytes
        PNG images by section name, once drawn (:func:`hybridforce.output.figures.with_figures`).
    """

    source: str
    digest: str
    design: object
    run: object
    verify: object
    basin: list = field(default_factory=list)
    noise: list = field(default_factory=list)
    sweep: list = field(default_factory=list)
    run_method: str = "exact"
    run_notes: tuple = ()
    noise_traces: tuple | None = None
    noise_sigmas: tuple = ()
    surface: dict | None = None
    box: object = None
    box_coverage: tuple = ()
    box_map: tuple = ()
    box_worst: tuple | None = None
    nominal: tuple = ()
    figures: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """The design passes every check and its verification (a box: over the box too): exit 0."""
        return self.design.ok and self.verify.ok and (self.box is None or self.box.ok)


def _digest(raw: bytes | None) -> str:
    if raw is None:
        return "built-in defaults"
    return "sha256:" + hashlib.sha256(raw).hexdigest()


def build(
    config: Path | None,
    *,
    x0: tuple[float, float] = (-1.0, 0.0),
    basin_grid: int = 0,
    noise_runs: int = 0,
    sweep_file: Path | None = None,
    progress=None,
    surface=None,
    config_bytes: bytes | None = None,
    sweep_bytes: bytes | None = None,
) -> Dossier:
    """Compute every section of a design report.

    Parameters
    ----------
    config : Path or None
        The input file (None: the worked example).
    x0 : (float, float)
        Start of the Fig. 7 run (mm, mm/s).
    basin_grid : int
        Points per axis of the basin map, and as many columns again on the
        contact side x1 >= 0 (0: no basin section).
    noise_runs : int
        Runs per cell of the noise summary (0: no noise section).
    sweep_file : Path, optional
        A sweep file for the Table I section.
    progress : callable, optional
        ``progress(stage)`` before each stage.
    surface : None, ``"worst"`` or (float, float)
        The surface the file's controller runs on
        (:func:`hybridforce.studies.run.file_design`; None: its nominal one).
        A box file also gets its verification over the box, whatever the surface.
    config_bytes : bytes, optional
        The input file's bytes, already read (stdin can be read only once):
        the configuration and its SHA-256 come from them. Without them the
        file is read here, once, for both.
    sweep_bytes : bytes, optional
        The sweep file's bytes, already read.

    Returns
    -------
    Dossier
    """

    step = progress or (lambda stage: None)
    raw = config_bytes
    if raw is None and config is not None:
        raw = read_bytes(os.fsdecode(config))
    cfg: Config = load_config(config, raw)
    step("simulate")
    # what 'hforce simulate FILE [--surface S]' runs
    fig7 = simulate_file(cfg, x0, 0, t_max=10.0, surface=surface)
    run = fig7.result
    d = fig7.design  # on a box: the box's controller, as simulate runs it
    step("verify")
    # the surface that ran (a box: its controller there, not the nominal surface's own design)
    rep = verify(fig7.chosen.config, impacts=51, starts=51, with_rate_min=True)
    rep = replace(rep, design=d)  # the same numbers; where each key came from is the file's
    box = None
    box_map: tuple = ()
    box_worst = None
    box_cover: tuple = ()
    if cfg.box is not None:
        step("box")
        box = verify_box(cfg, impacts=51, starts=51, random=10)
        if box.surfaces:
            grid = len(grid_surfaces(box.box, box.grid))  # the grid first, then the random ones
            box_map = tuple(
                (k, b, surface_margin(cs), all(c.passed for c in cs), i < grid)
                for i, (k, b, cs) in enumerate(box.surfaces)
            )
            box_worst = worst_surface(box)
            box_cover = check_coverage(box)
    basin_results: list = []
    if basin_grid:
        step("basin")
        grid = default_grid(d, 0, basin_grid, basin_grid)  # the contact side: columns of its own
        basin_results = basins(d, grid, ["hybrid", "disc"], 0, t_max=20.0)
    noise_results: list = []
    traces = None
    sigmas = ()
    if noise_runs:
        step("noise")
        sigmas = (0.0, 0.5, 1.0)
        laws = ("hybrid", "threshold", "position-hysteresis")
        p = d.loop_params()
        noise_results = noise_study(
            p, sigmas, laws, runs=noise_runs, x0=x0, f_c_max=d.f_c_max, x2_star=d.x2_star
        )
        traces = noise_traces(p, sigmas, x0, 0, 10.0, 1000.0, 0.0, 0)
    sweep_rows: list = []
    if sweep_file is not None:
        step("sweep")
        spec = load_sweep_config(sweep_file, sweep_bytes)
        opts = sw.SweepOptions(**spec.options())
        if spec.k_c is None:
            k_cs = [r.k_c for r in sw.paper.TABLE_I]
        elif isinstance(spec.k_c, (list, tuple)):
            k_cs = list(spec.k_c)
        else:
            k_cs = sw.parse_kc(spec.k_c, spec.points)
        sweep_rows = sw.sweep(k_cs, opts)
    return Dossier(
        source=cfg.source, digest=_digest(raw), design=d, run=run, verify=rep,
        basin=basin_results, noise=noise_results, sweep=sweep_rows,
        run_method=fig7.method, run_notes=fig7.notes,
        noise_traces=traces, noise_sigmas=tuple(traced_sigmas(sigmas, 0.0)),
        surface=fig7.surface, box=box, box_coverage=box_cover, box_map=box_map,
        box_worst=box_worst, nominal=(cfg.environment.k_c, cfg.environment.b_c),
    )  # fmt: skip
