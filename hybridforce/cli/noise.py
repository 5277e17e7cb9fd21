"""``hforce noise``: a Monte Carlo study of measurement noise (Theorem 6.4, Fig. 9)."""

from __future__ import annotations

import math
from pathlib import Path

import typer

from hybridforce.cli import options as opt
from hybridforce.cli.budget import (
    NOISE_PER_CELL,
    NOISE_PER_KEPT_RUN,
    NOISE_PER_RUN,
    PER_WORKER,
    PLOT_PER_SAMPLE,
    SAMPLED_PER_SAMPLE,
    Budget,
    executor,
    samples,
    workers,
)
from hybridforce.cli.console import closing, emit, fail, progress
from hybridforce.cli.files import check_outputs, load_design, read_config, write, write_plot

__all__ = ["noise_cmd"]


def _float_list(text: str, what: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise fail(
            f"hforce: error: {what}: expected comma-separated numbers, found {text!r}"
        ) from None


def noise_cmd(
    config: opt.Config = None,
    sigma: str = typer.Option(
        "0,0.01,0.5,1,2",
        "--sigma",
        help="Force-noise sds (N), comma-separated (Fig. 9 uses 0.01, 0.5, 1, 2).",
    ),
    runs: int = typer.Option(100, "--runs", help="Runs per (law, sigma)."),
    law: str = typer.Option(
        "hybrid,threshold,disc",
        "--law",
        help="Laws, comma-separated: hybrid, threshold (no hysteresis), disc, position-hysteresis.",
    ),
    sigma_x: float = opt.sigma_x("Position-noise sd (mm)."),
    seed: int = opt.seed(
        "Noise seed (>= 0): same seed, same result, on any machine and any --jobs."
    ),
    t_max: float = opt.t_max(10.0, "Length of each run (s), at most 1e4."),
    rate: float | None = opt.rate(
        "Controller rate (Hz, at most 1e6), zero-order hold.  "
        "[default: the file's controller.rate, else 1000]"
    ),
    x0: str | None = opt.x0("Initial state X1,X2 (mm, mm/s).  [default: -1,0]"),
    q0: int = opt.q0("Initial logic state."),
    jobs: int = opt.jobs("chunks of runs in parallel"),
    scheduler: opt.Scheduler = None,
    json_: opt.Json = False,
    csv_file: Path | None = opt.csv("Write the results as CSV."),
    plot_file: Path | None = opt.plot(
        "Bounces, false detections, impacts above x2* and switches against sigma, "
        "and a Fig. 9 phase portrait, as PNG.",
    ),
    max_memory: opt.MaxMemory = opt.DEFAULT_MAX_MEMORY,
    surface: str | None = opt.surface(),
) -> None:
    """Monte Carlo study of measurement noise (Theorem 6.4, Fig. 9): what hysteresis buys.

    The controller is sampled at --rate with a zero-order hold and sees the
    force (and position) plus Gaussian noise; the plant flows exactly between
    samples. For each law and sigma: bounce rate, switches, force error over
    the last second, peak force, the runs with a false detection (a switch to
    force control while x1 < 0) and the runs whose impact exceeds x2*. Exit
    code 1 when a hybrid run bounced.

    \b
    Examples:
      hforce noise --runs 200
      hforce noise --sigma 0,0.5,1 --law hybrid,threshold --runs 1000 --jobs 2 --json
      hforce noise configs/stiff.yaml --sigma-x 0.001 --plot noise.png
      hforce noise box.yaml --surface 40,0.3   # a box's controller on one surface of it
    """
    from hybridforce.core.laws import LAWS, law_parameters
    from hybridforce.output import formats, tables
    from hybridforce.studies import noise as nz

    where = opt.parse_surface(surface)
    sigmas = _float_list(sigma, "--sigma")
    laws = [v.strip() for v in law.split(",") if v.strip()]
    for v in laws:
        if v not in nz.SAMPLED_LAWS:
            raise fail(f"hforce: error: --law: expected one of {', '.join(LAWS)}, found {v!r}")
    if not sigmas or not laws:
        raise fail("hforce: error: --sigma and --law need at least one value each")
    if rate is None:  # the file's controller rate, else 1 kHz
        rate = read_config(config).robot.rate or 1000.0
    opt.check_noise(sigmas, sigma_x, rate, runs)
    n = samples(t_max, rate)
    cells = len(laws) * len(sigmas)
    jobs = workers(jobs, cells * len(nz.cell_chunks(runs)), scheduler)
    budget = Budget(max_memory)
    budget.add(
        min(runs, nz.CHUNK_RUNS) * NOISE_PER_RUN * jobs,
        f"--runs {runs}" + (f" in {jobs} workers" if jobs > 1 else ""),
    )
    budget.add(cells * runs * NOISE_PER_KEPT_RUN, f"--runs {runs}")
    budget.add(cells * NOISE_PER_CELL, f"{len(laws)} laws x {len(sigmas)} sigmas")
    budget.add(PER_WORKER * jobs * (jobs > 1), f"--jobs {jobs}")
    if plot_file is not None:
        traces = len(nz.traced_sigmas(sigmas, sigma_x)) + 1
        per = SAMPLED_PER_SAMPLE + PLOT_PER_SAMPLE
        budget.add(traces * n * per, f"--plot ({traces} traces of {n} samples)")
    budget.check()
    check_outputs(("--csv", csv_file), ("--plot", plot_file), inputs=[("CONFIG", config)])
    chosen = load_design(config, where)
    d = chosen.design
    p = d.loop_params()
    start = x0 if x0 is not None else (-1.0, 0.0)
    with executor(jobs, scheduler) as ex, closing(progress("noise", cells * runs)) as advance:
        res = nz.noise_study(
            p,
            sigmas,
            laws,
            runs=runs,
            x0=start,
            q0=q0,
            sigma_x=sigma_x,
            seed=seed,
            t_max=t_max,
            rate=rate,
            f_c_max=d.f_c_max,
            progress=advance,
            robot=None if d.robot.ideal else d.robot,
            executor=ex,
            x2_star=d.x2_star,
        )
    if csv_file is not None:
        keys = list(res[0].to_dict())
        write(
            csv_file, formats.csv_text(keys, [list(r.to_dict().values()) for r in res]), "results"
        )
    if plot_file is not None:
        from hybridforce.output import plots

        robot = None if d.robot.ideal else d.robot
        traces, clean = nz.noise_traces(p, sigmas, start, q0, t_max, rate, sigma_x, seed, robot)
        shown = nz.traced_sigmas(sigmas, sigma_x)  # the traces drawn, one per noisy sigma
        write_plot(
            plot_file,
            lambda path: plots.plot_noise(res, traces, clean, design=d, path=path, sigmas=shown),
        )

    def doc():
        return {
            "controller": {**d.controller_dict(), **law_parameters(d.loop_params(), laws)},
            "rate": rate,
            "seed": seed,
            "x0": list(start),
            "t_max": t_max,
            "x2_star": d.x2_star if math.isfinite(d.x2_star) else None,
            "results": [r.to_dict() for r in res],
            "surface": chosen.surface,
        }

    def render(plain: bool):
        title = f"hforce noise: {rate:g} Hz, sigma_x {sigma_x:g} mm, seed {seed}"
        if math.isfinite(d.x2_star):
            title += f", x2* = {formats.fmt(d.x2_star)} mm/s"
        if chosen.surface["which"] != "nominal":
            title += f"; surface {tables.surface_words(chosen.surface)}"
        return [tables.noise_table(res, title, plain=plain)]

    emit(json_, doc, render)
    raise typer.Exit(1 if any(r.failed for r in res) else 0)
